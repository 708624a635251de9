"""What a learner is: the interface `experiments` sees, and `bind`, which builds it.

A learner is a set of pure functions over its own state (a NamedTuple of arrays), built for one
task's `GoalSpec` by `agents.registry.make_learner(name, config, goal_spec)`:

- `init(key) -> state`; `policy_params(state) -> PolicyParams` (what acting needs);
- `behaviour_action(params, observation, goal, key)`: the collection policy, exploration and
  the CVAE's variance scaling included; `evaluation_action(...)`: the deterministic policy;
  `cvae_action(...)`: the CVAE alone as a policy;
- `train_cycle(state, replay) -> (state, metrics)`: one cycle of HER sampling and SGD steps,
  jitted once by the loop; `sgd_step(state, batch)`, `target_update(state)` its parts;
- `update_normalizer(state, episodes)`: the normaliser from relabelled samples;
- `policy_fields`: the state fields that `--init-from` copies from a saved run.

`experiments` sees only this interface: collection, the replay, the HER sampler, evaluation,
checkpoints (the whole state is saved and restored as a tree), `--init-from`, the CVAE and its
guidance are the same for every learner (their shared parts: `agents.her`). The state of every
learner carries `actor_params`, `observation_stats`, `goal_stats`, `key`, `steps` (SGD steps),
`cvae_state`, `kl_log_alpha` and `cvae_stats`. This module imports no learner; the learners
import it.
"""

import dataclasses
import functools
from collections.abc import Callable
from typing import NamedTuple

import jax

from agents.her import normalization
from agents.her.cvae_policy import cvae_action
from agents.her.preprocessing import cvae_condition, preprocess
from agents.her.training import train_cycle, update_normalizer


class PolicyParams(NamedTuple):
    """What acting needs: the actor, the normaliser statistics and (if it guides) the CVAE."""

    actor_params: dict
    observation_stats: normalization.RunningStatistics
    goal_stats: normalization.RunningStatistics
    cvae_params: dict | None = None
    cvae_variance_mean: jax.Array | None = None
    cvae_stats: tuple | None = None


@dataclasses.dataclass(frozen=True)
class Learner:
    """A learner's pure functions (see the module's docstring), bound to one run's parts.

    Attributes:
        name: "ddpg" or "sac".
        policy: the deterministic policy `(PolicyParams, observation [B, O], goal [B, G]) ->
            action [B, A]` (the evaluation action without its key).
        preprocess: `(params, observation, goal) -> inputs [B, O + G]`, normalised.
        cvae_condition: as `preprocess`, with a carried-over CVAE's own statistics.
        parts: the learner's fixed parts (networks, optimisers, CVAE, settings).
    """

    name: str
    init: Callable
    policy_params: Callable
    behaviour_action: Callable
    evaluation_action: Callable
    cvae_action: Callable
    policy: Callable
    preprocess: Callable
    cvae_condition: Callable
    sgd_step: Callable
    train_cycle: Callable
    target_update: Callable
    update_normalizer: Callable
    policy_fields: tuple[str, ...]
    config: object
    goal_spec: object
    cvae: object = None
    parts: object = None


def bind(
    name: str,
    parts,
    policy_fields,
    *,
    init,
    behaviour_action,
    evaluation_action,
    sgd_step,
    target_update,
) -> Learner:
    """A `Learner` of a learner's top-level functions bound to its `parts`, with the shared
    ones (preprocessing, the normaliser, the training cycle, the CVAE as a policy)."""
    bound = functools.partial
    return Learner(
        name=name,
        init=bound(init, parts),
        policy_params=policy_params,
        behaviour_action=bound(behaviour_action, parts),
        evaluation_action=bound(evaluation_action, parts),
        cvae_action=bound(cvae_action, parts),
        policy=bound(evaluation_action, parts),
        preprocess=bound(preprocess, parts),
        cvae_condition=bound(cvae_condition, parts),
        sgd_step=bound(sgd_step, parts),
        train_cycle=bound(train_cycle, parts, sgd_step, target_update),
        target_update=bound(target_update, parts),
        update_normalizer=bound(update_normalizer, parts),
        policy_fields=policy_fields,
        config=parts.config,
        goal_spec=parts.goal_spec,
        cvae=parts.cvae,
        parts=parts,
    )


def policy_params(state) -> PolicyParams:
    """The `PolicyParams` of any learner's state."""
    cvae = state.cvae_state
    return PolicyParams(
        state.actor_params,
        state.observation_stats,
        state.goal_stats,
        None if cvae is None else cvae.params,
        None if cvae is None else cvae.variance_mean,
        state.cvae_stats,
    )
