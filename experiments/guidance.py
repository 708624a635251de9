"""The CVAE guidance of the transfer studies' guided conditions, one set of options that
the goal- and task-transfer studies (`experiments/studies/`) share.

The default is what the single-setting studies measured best (README, "The KL's floor"): the KL
term (alpha 0.05, moment estimate of 8 samples) with the moment-matched CVAE std floored at
pi~'s own 0.2, and no Q-filter. Toward a strong carried CVAE on fetch_pick_and_place, the
1e-3 floor saturated the actor and left it at the null policy's success in 3 of 3 seeds, the
Q-filter prevented that in 1 of 3; the 0.2 floor learnt in 3 of 3 (0.5 at 380k [380k, 475k]
steps against vanilla HER's 1.14M, 0.90-0.96 best).
"""

import dataclasses
from typing import Literal

from agents.cvae.config import CVAEConfig


@dataclasses.dataclass(frozen=True, kw_only=True)
class GuidanceOptions:
    """How the guided conditions use their CVAE."""

    guidance: Literal["kl", "variance", "both"] = "kl"
    """The CVAE guidance of the guided conditions."""
    q_filter: bool = False
    """Q-filter the KL (`--agent.cvae.q-filter`; guidance kl or both)."""
    kl_weight: float = 0.05
    """alpha of the KL guidance."""
    kl_samples: int = 8
    """Samples of the KL estimate."""
    kl_min_std: float = 0.2
    """Floor of the moment-matched CVAE std of the KL (`--agent.cvae.kl-min-std`; the
    fetch_reach grid ran with 1e-3 and the Q-filter)."""

    def cvae_config(self, guided: bool, init_from: tuple[str, ...] = ()) -> CVAEConfig:
        """The CVAE settings of one run: off where not `guided`."""
        kl = guided and self.guidance in ("kl", "both")
        return CVAEConfig(
            enabled=guided,
            variance_exploration=guided and self.guidance in ("variance", "both"),
            kl_weight=self.kl_weight if kl else 0.0,
            kl_samples=self.kl_samples,
            kl_min_std=self.kl_min_std,
            q_filter=kl and self.q_filter,
            init_from=init_from if guided else (),
        )
