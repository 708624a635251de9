"""CVAE settings and the two guidance mechanisms (all off by default)."""

import dataclasses
from typing import ClassVar, Literal


@dataclasses.dataclass(frozen=True, kw_only=True)
class CVAEConfig:
    """The conditional VAE p(a | s, g) and how it guides the learner."""

    enabled: bool = False
    """Train a CVAE beside the critic and actor (needed by either guidance)."""
    latent_dim: int | None = None
    """Latent size; None means 2 x action_dim (BCQ's choice)."""
    hidden_sizes: tuple[int, ...] = (256, 256)
    """Hidden widths of the encoder, prior and decoder MLPs."""
    learning_rate: float = 1e-3
    """Adam learning rate of the CVAE."""
    batch_size: int | None = None
    """Rows of each SGD batch that the CVAE trains on and the KL term is estimated on (the
    first rows of the random HER batch, so a random subset); None: the whole batch. Cuts the
    CVAE's share of the learner's FLOPs in proportion."""
    train_rows: Literal["first", "kept"] = "first"
    """Which `batch_size` rows the CVAE trains on: the first (the rows of the KL, a random
    subset); or `kept`, those the data filter keeps, chosen from the whole batch in random
    order (the rest of the rows where fewer are kept), so that a CVAE on a quarter of the rows
    sees the kept actions of all of them. The data filter then runs on every row; the KL's
    rows stay the first."""
    update_every: int = 1
    """The CVAE trains on one SGD step in this many (the others use it as it stands): cuts the
    CVAE's share of the learner's cost in proportion; `agent.n_batches` must be a multiple."""
    beta: float = 1.0
    """Weight of KL(q(z | a, s, g) || p(z | s, g)) in the ELBO."""
    objective: Literal["elbo", "iwae"] = "elbo"
    """Training bound: the ELBO, or the importance-weighted bound with `iwae_samples`."""
    iwae_samples: int = 8
    """K of the IWAE bound (training and log p(a | s, g) estimates)."""
    data: Literal["unmet_then_reached", "reached", "all_weighted"] = "unmet_then_reached"
    """Training data: transitions whose goal is not met at their step and is met at a later
    one (the action was part of getting there; original and hindsight goals alike); `reached`:
    every transition whose goal is met later (nearly all `future` hindsight goals, exploration
    noise included: the setting before this option existed); or every transition weighted by
    normalised exp(weight_temperature x return-to-go) (the dense-reward variant)."""
    time_decay: float = 0.0
    """Weight exp(-time_decay x steps until the goal is reached): favour fast successes."""
    hindsight_weight: float = 1.0
    """Weight of the transitions whose goal HER relabelled, against 1 for those of the
    episode's own goal; 0: the task's own goals only (the actions that met the goals the task
    set, not those the behaviour happened to reach), as a prior that acts toward the task's
    goals needs where most hindsight goals are reached by chance."""
    actions: Literal["behaviour", "actor"] = "behaviour"
    """Which actions of the kept transitions the CVAE learns: the behaviour's, as stored in the
    replay (exploration noise and uniform random actions included); or `actor`, the actor's own
    deterministic action at the same state and goal (before the step's update), so that the
    prior is the policy distilled into what the CVAE sees (the default policy of KL-regularised
    RL, Galashov et al. 2019) and not the noisy behaviour, whose random share pulls its mean
    toward 0: on the hand its actions were the actor's times 0.4-0.5 (docs/results)."""
    weight_temperature: float = 1.0
    """Temperature of the return-to-go weights of `data=all_weighted`, in units of the
    batch's standard deviation of returns (a row one deviation higher weighs e^T times more)."""
    frozen: bool = False
    """Keep the CVAE's parameters fixed (a CVAE carried over from another run)."""
    init_from: tuple[str, ...] = ()
    """Load the CVAE from a run directory or checkpoint (transfer across goal settings/tasks);
    several: fuse them (`fusion`)."""
    fusion: Literal["ensemble", "distilled"] = "ensemble"
    """How several `init_from` CVAEs become one (agents/cvae/fusion.py): their equal-weight
    mixture, or one CVAE with a task embedding distilled from their samples on their own
    tasks' states."""
    distill_steps: int = 2000
    """SGD steps of the distillation (`fusion distilled`), each of `batch_size` (or 256) rows
    per member."""

    condition_on: tuple[str, ...] = ()
    """What the CVAE sees: these named parts of the task's observation and goal
    (`GoalSpec.observation_fields`, `goal_fields`) and `goal_minus_achieved` (desired minus
    achieved goal, in the goal's normalised scale), in this order; empty: the whole observation
    and goal. A prior that sees less, and sees goals relative to where the object is, is made
    to learn what is shared across goal settings (Galashov et al. 2019; Salter et al. 2022)."""

    # Guidance 1: exploration noise scaled by the CVAE's action variance.
    variance_exploration: bool = False
    """Scale the exploration noise by the spread of M actions sampled from p(a | s, g)."""
    exploration_samples: int = 16
    """M, the samples whose per-dimension variance sets the noise scale."""
    noise_scale_range: tuple[float, float] = (0.25, 2.0)
    """Clip of the noise scale sqrt(variance / running mean variance)."""
    scale_random_eps: bool = False
    """Also scale the random-action probability by the mean noise scale."""
    prior_eps: float = 0.0
    """The prior as an explorer: the probability that a behaviour action, whatever the
    policy's own exploration made it, is replaced by one sample of p(a | s, g). The replay then
    holds the prior's successes for the critic to learn from (as Nair et al. 2018 learnt from
    demonstrations), at no SGD cost."""

    # Guidance 2: alpha * KL(pi~(a | s, g) || p(a | s, g)) in the actor loss.
    kl_weight: float = 0.0
    """alpha; 0 disables the term. With `kl_target` set it is the initial alpha."""
    kl_estimator: Literal["moment", "monte_carlo"] = "moment"
    """KL estimate: closed form against a moment-matched Gaussian of CVAE samples, or Monte
    Carlo from samples of pi~ with log p(a | s, g) from the IWAE bound."""
    kl_samples: int = 16
    """Samples of the KL estimate (CVAE samples or pi~ samples)."""
    kl_min_std: float = 1e-3
    """Floor of the moment-matched Gaussian's per-dimension std (`kl_estimator moment`). The
    KL's pull on mu is (mu - m) / std^2, so the states where the CVAE is narrow set the actor's
    direction; toward a strong carried CVAE on pick-and-place, 0.2 (pi~'s own std) kept the
    actor from saturating where 1e-3 did not (README, "The KL's floor")."""
    policy_std: float = 0.2
    """Std of pi~ = N(mu(s, g), policy_std^2) (default: the exploration noise)."""
    kl_target: float | None = None
    """Tune alpha automatically toward this KL (as SPiRL tunes its prior weight)."""
    q_filter: bool = False
    """Count the KL on a state only where the critic rates the CVAE's mean action above the
    actor's, Q(s, g, a_cvae) > Q(s, g, mu(s, g)) (Nair et al. 2018's Q-filter); the share of
    states where it applies is logged as `cvae/q_filter_fraction`."""
    kl_weight_decay_cycles: int | None = None
    """Schedule: alpha decays linearly to 0 over this many training cycles."""
    kl_weight_start: float | None = None
    """A carried prior's jump start: where the CVAE is carried (`init_from`), alpha starts
    at this weight and falls linearly to `kl_weight` over `kl_weight_start_cycles` training
    cycles, so that the actor first follows the prior (whose mean action already does the
    task in part, on a new goal setting) while the critic learns; a CVAE learnt from nothing
    has nothing to follow yet, so without `init_from` alpha is `kl_weight` throughout."""
    kl_weight_start_cycles: int = 100
    """The cycles over which a jump-started alpha falls to `kl_weight`."""
    hold_cycles: int = 0
    """A carried CVAE (`init_from`) keeps its parameters for this many training cycles before
    it learns on this run's data: on a new goal setting, the actions that first get a goal met
    (mostly hindsight goals of an actor that cannot do the task yet) teach it what that actor
    does: on pick-and-place's setting 1 (seed 0) its success alone fell from 0.38 to 0.22 over
    the first 50 cycles (docs/results). 0: it learns from the start."""

    CARRIED_ONLY: ClassVar[tuple[str, ...]] = (
        "kl_weight_start",
        "kl_weight_start_cycles",
        "hold_cycles",
    )
    """The settings that change nothing in a run without a carried CVAE."""

    @property
    def guides(self) -> bool:
        return self.variance_exploration or self.kl_weight > 0 or self.prior_eps > 0

    def validate(self) -> "CVAEConfig":
        """Returns self, or raises ValueError naming the first bad setting."""
        if self.guides and not self.enabled:
            raise ValueError("CVAE guidance needs --agent.cvae.enabled")
        positive = (
            "learning_rate",
            "iwae_samples",
            "exploration_samples",
            "kl_samples",
            "kl_min_std",
        )
        for name in positive:
            if not getattr(self, name) > 0:
                raise ValueError(f"agent.cvae.{name} must be positive, got {getattr(self, name)}")
        for name in ("beta", "kl_weight", "time_decay", "policy_std", "hindsight_weight"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"agent.cvae.{name} must be >= 0, got {getattr(self, name)}")
        if not 0 <= self.prior_eps <= 1:
            raise ValueError(f"agent.cvae.prior_eps must be in [0, 1], got {self.prior_eps}")
        low, high = self.noise_scale_range
        if not 0 < low <= high:
            raise ValueError(
                f"agent.cvae.noise_scale_range must be 0 < low <= high, got {low, high}"
            )
        if self.batch_size is not None and not (
            int(self.batch_size) == self.batch_size and self.batch_size > 0
        ):
            raise ValueError(
                f"agent.cvae.batch_size must be a positive integer, got {self.batch_size}"
            )
        if self.actions not in ("behaviour", "actor"):
            raise ValueError(
                f"agent.cvae.actions must be 'behaviour' or 'actor', got {self.actions!r}"
            )
        if self.train_rows not in ("first", "kept"):
            raise ValueError(
                f"agent.cvae.train_rows must be 'first' or 'kept', got {self.train_rows!r}"
            )
        if not (int(self.update_every) == self.update_every and self.update_every >= 1):
            raise ValueError(
                f"agent.cvae.update_every must be a positive integer, got {self.update_every}"
            )
        if self.latent_dim is not None and self.latent_dim < 1:
            raise ValueError(f"agent.cvae.latent_dim must be positive, got {self.latent_dim}")
        if self.q_filter and self.kl_weight <= 0:
            raise ValueError("agent.cvae.q_filter filters the KL term: it needs kl_weight > 0")
        if self.kl_weight_start is not None:
            if not (self.kl_weight > 0 and self.kl_weight_start >= 0):
                raise ValueError(
                    "agent.cvae.kl_weight_start needs kl_weight > 0 (the alpha it falls to) and "
                    f"a weight >= 0, got kl_weight {self.kl_weight}, start {self.kl_weight_start}"
                )
            if self.kl_target is not None or self.kl_weight_decay_cycles:
                raise ValueError(
                    "agent.cvae.kl_weight_start is a schedule of its own: not with kl_target "
                    "or kl_weight_decay_cycles"
                )
            if not self.kl_weight_start_cycles >= 1:
                raise ValueError(
                    "agent.cvae.kl_weight_start_cycles must be positive, got "
                    f"{self.kl_weight_start_cycles}"
                )
        if not (int(self.hold_cycles) == self.hold_cycles and self.hold_cycles >= 0):
            raise ValueError(f"agent.cvae.hold_cycles must be >= 0, got {self.hold_cycles}")
        if self.kl_target is not None and self.kl_weight <= 0:
            raise ValueError("agent.cvae.kl_target needs an initial agent.cvae.kl_weight > 0")
        if isinstance(self.init_from, str):
            raise ValueError("agent.cvae.init_from is a tuple of paths, got one string")
        if len(set(self.condition_on)) < len(self.condition_on):
            raise ValueError(f"agent.cvae.condition_on names a part twice: {self.condition_on}")
        if self.condition_on and len(self.init_from) > 1:
            raise ValueError(
                "agent.cvae.condition_on: fusing several CVAEs conditioned on named parts is "
                "not supported; carry one"
            )
        if self.distill_steps < 1:
            raise ValueError(f"agent.cvae.distill_steps must be positive, got {self.distill_steps}")
        return self
