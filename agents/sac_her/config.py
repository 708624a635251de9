"""SAC + HER's own settings (`--agent.sac.*`, used with `--learner sac`). Everything else (networks'
sizes, learning rates, batch, SGD steps per cycle, Polyak, gamma, the HER sampler, the
normaliser, the CVAE and its guidance) is the shared `agent` settings (`agents/config.py`);
README.md here says where each value comes from."""

import dataclasses


@dataclasses.dataclass(frozen=True, kw_only=True)
class SACConfig:
    """The entropy temperature and the policy's log-std range of SAC + HER."""

    initial_temperature: float = 0.1
    """Entropy temperature at the start. Stable-Baselines3's `ent_coef="auto"` starts at 1,
    but under HER's target clip to [-1/(1 - gamma), 0] a bonus temperature x entropy above
    the -1 reward per step clips every target to 0 and the critic learns nothing until the
    temperature has fallen (README.md here: 0.8 success after 4 fetch_reach epochs from 1,
    1.0 after 1 from 0.1)."""
    tune_temperature: bool = True
    """Tune the temperature toward `target_entropy` (Haarnoja et al. 2018b); off: fixed."""
    target_entropy: float | None = None
    """Entropy the temperature is tuned toward; None means -action_dim (Haarnoja et al.)."""
    temperature_learning_rate: float | None = None
    """Adam learning rate of log(temperature); None means the actor's (as Stable-Baselines3)."""
    log_std_range: tuple[float, float] = (-20.0, 2.0)
    """Clip of the Gaussian's log std before the tanh (Stable-Baselines3, Haarnoja et al.)."""

    def validate(self) -> "SACConfig":
        """Returns self, or raises ValueError naming the first bad setting."""
        if not self.initial_temperature > 0:
            raise ValueError(
                f"agent.sac.initial_temperature must be positive, got {self.initial_temperature}"
            )
        rate = self.temperature_learning_rate
        if rate is not None and not rate > 0:
            raise ValueError(f"agent.sac.temperature_learning_rate must be positive, got {rate}")
        low, high = self.log_std_range
        if not low < high:
            raise ValueError(f"agent.sac.log_std_range must be low < high, got {low, high}")
        return self
