"""The agent settings of every learner (`TrainConfig.agent`, `--agent.*`), with DDPG + HER's
published defaults (OpenAI baselines her/; agents/ddpg_her/README.md)."""

import dataclasses
from typing import Literal

from agents.cvae.config import CVAEConfig
from agents.sac_her.config import SACConfig

STRATEGIES = ("future", "final", "episode", "none")


@dataclasses.dataclass(frozen=True, kw_only=True)
class AgentConfig:
    """The learner's hyper-parameters (baselines `her/experiment/config.py`).

    Both learners read every setting except: `action_l2`, `noise_eps` and `random_eps`, which
    only DDPG + HER reads (`DDPG_ONLY`: SAC + HER refuses other values than their defaults),
    and `sac`, which only SAC + HER reads. `cvae` is the CVAE and its guidance of either.
    """

    hidden_sizes: tuple[int, ...] = (256, 256, 256)
    """Hidden layer widths of the actor and the critic (ReLU)."""
    actor_learning_rate: float = 1e-3
    """Adam learning rate of the actor (pi_lr)."""
    critic_learning_rate: float = 1e-3
    """Adam learning rate of the critic (Q_lr)."""
    polyak: float = 0.95
    """Target <- polyak * target + (1 - polyak) * main, once per training cycle."""
    action_l2: float = 1.0
    """DDPG: weight of mean((pi / max_u)^2) in the actor loss."""
    gamma: float | None = None
    """Discount; None means 1 - 1/T (0.98 for 50-step episodes)."""
    clip_return: bool = True
    """Clip critic targets to [-1/(1 - gamma), 0]."""
    batch_size: int = 256
    """Transitions per SGD step (the 19-worker run's effective batch is 19 x 256)."""
    n_batches: int = 40
    """SGD steps per training cycle."""
    buffer_size: int = 1_000_000
    """Replay capacity in transitions (stored as whole episodes)."""
    noise_eps: float = 0.2
    """DDPG: std of the Gaussian exploration noise, times max_u."""
    random_eps: float = 0.3
    """DDPG: probability of a uniform random action during training rollouts."""
    replay_strategy: Literal["future", "final", "episode", "none"] = "future"
    """HER relabelling strategy."""
    replay_k: int = 4
    """Relabelled-to-original ratio: a fraction 1 - 1/(1 + k) of goals is replaced."""
    norm_eps: float = 0.01
    """Smallest standard deviation of the normaliser."""
    norm_clip: float = 5.0
    """Normalised inputs are clipped to +-norm_clip."""
    clip_obs: float = 200.0
    """Observations and goals are clipped to +-clip_obs before normalisation."""
    max_u: float = 1.0
    """Largest absolute action."""
    cvae: CVAEConfig = dataclasses.field(default_factory=CVAEConfig)
    """The CVAE over actions and its guidance (off by default: vanilla DDPG + HER)."""
    sac: SACConfig = dataclasses.field(default_factory=SACConfig)
    """SAC + HER's own settings (with --learner sac)."""

    # Settings only DDPG + HER reads: SAC + HER refuses other values than these defaults.
    DDPG_ONLY = ("action_l2", "noise_eps", "random_eps")

    @property
    def future_p(self) -> float:
        return 0.0 if self.replay_strategy == "none" else 1.0 - 1.0 / (1.0 + self.replay_k)

    def discount(self, episode_length: int) -> float:
        return 1.0 - 1.0 / episode_length if self.gamma is None else self.gamma

    def validate(self) -> "AgentConfig":
        """Returns self, or raises ValueError naming the first bad setting."""
        positive = {
            "actor_learning_rate": self.actor_learning_rate,
            "critic_learning_rate": self.critic_learning_rate,
            "batch_size": self.batch_size,
            "n_batches": self.n_batches,
            "buffer_size": self.buffer_size,
            "norm_eps": self.norm_eps,
            "norm_clip": self.norm_clip,
            "clip_obs": self.clip_obs,
            "max_u": self.max_u,
        }
        for name, value in positive.items():
            if not value > 0:
                raise ValueError(f"agent.{name} must be positive, got {value}")
        for name in ("batch_size", "n_batches", "buffer_size", "replay_k"):
            if int(getattr(self, name)) != getattr(self, name):
                raise ValueError(f"agent.{name} must be an integer, got {getattr(self, name)}")
        if self.n_batches % self.cvae.update_every:
            raise ValueError(
                f"agent.n_batches ({self.n_batches}) must be a multiple of "
                f"agent.cvae.update_every ({self.cvae.update_every})"
            )
        if self.cvae.batch_size is not None and self.cvae.batch_size > self.batch_size:
            raise ValueError(
                f"agent.cvae.batch_size ({self.cvae.batch_size}) exceeds agent.batch_size "
                f"({self.batch_size})"
            )
        if not 0.0 <= self.polyak <= 1.0:
            raise ValueError(f"agent.polyak must be in [0, 1], got {self.polyak}")
        if self.gamma is not None and not 0.0 <= self.gamma < 1.0:
            raise ValueError(f"agent.gamma must be in [0, 1), got {self.gamma}")
        for name in ("noise_eps", "action_l2"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"agent.{name} must be non-negative, got {getattr(self, name)}")
        if not 0.0 <= self.random_eps <= 1.0:
            raise ValueError(f"agent.random_eps must be in [0, 1], got {self.random_eps}")
        if self.replay_strategy not in STRATEGIES:
            raise ValueError(
                f"agent.replay_strategy must be one of {STRATEGIES}, got {self.replay_strategy!r}"
            )
        if self.replay_k < 0:
            raise ValueError(f"agent.replay_k must be non-negative, got {self.replay_k}")
        if not self.hidden_sizes or any(h < 1 for h in self.hidden_sizes):
            raise ValueError(f"agent.hidden_sizes must be positive widths, got {self.hidden_sizes}")
        self.cvae.validate()
        self.sac.validate()
        return self

    def validate_for(self, learner: str) -> "AgentConfig":
        """`validate`, and for SAC + HER a ValueError for a DDPG-only setting that was changed
        (it would be ignored) or a DDPG-only CVAE estimator."""
        self.validate()
        if learner == "sac":
            for name in self.DDPG_ONLY:
                default = getattr(AgentConfig, name)
                if getattr(self, name) != default:
                    raise ValueError(f"agent.{name} is a DDPG setting; --learner sac has none")
            cvae = self.cvae
            if (cvae.kl_estimator, cvae.policy_std) != (
                CVAEConfig.kl_estimator,
                CVAEConfig.policy_std,
            ):
                raise ValueError(
                    "agent.cvae.kl_estimator and policy_std shape DDPG's KL; --learner sac "
                    "always takes the exact KL of its own policy (Monte Carlo, IWAE log p)"
                )
        return self
