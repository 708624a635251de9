"""Which transitions the CVAE learns from, and with what weight (one mechanism with HER).

`unmet_then_reached` (the default) keeps a transition (s_t, a_t, g) when g is not yet met at
step t and the episode's achieved goal meets it at a later step t' in [t + 1, T] (by the task's
own `success_fn`): the action was part of getting there. `reached` drops the first condition:
it keeps every transition whose goal is met later, which for a `future` hindsight goal holds by
construction (t' = the relabelling step), so it keeps nearly every transition, exploration
noise included; on Push most hindsight goals are the block's unmoved position, met whatever the
arm did. The dense-reward variant weights every transition by normalised exp(temperature x
the discounted return-to-go standardised over the batch) under the task's `reward_fn`.
"""

import jax
import jax.numpy as jnp

from agents.types import Episodes


def reached_later(episodes: Episodes, episode, step, goal, success_fn):
    """Whether and when the transition's goal is reached later in its episode.

    Args:
        episodes: stored episodes [N, ...].
        episode, step: [B] indices of the transitions.
        goal: [B, G] their (relabelled) goals.
        success_fn: the task's `(achieved [..., G], desired [..., G]) -> [...]`.

    Returns:
        `(reached [B] bool, steps_to_goal [B] int32)`, the steps from t to the first t' > t
        where the goal is met (0 where never).
    """
    achieved = episodes.achieved_goal[episode]  # [B, T + 1, G]
    success = success_fn(achieved, goal[:, None, :]) > 0  # [B, T + 1]
    later = jnp.arange(achieved.shape[1])[None, :] > step[:, None]
    hits = success & later
    reached = hits.any(axis=-1)
    first = jnp.argmax(hits, axis=-1)
    return reached, jnp.where(reached, first - step, 0).astype(jnp.int32)


def met_now(episodes: Episodes, episode, step, goal, success_fn):
    """Whether the transition's goal is already met at its own step t, [B] bool."""
    achieved = episodes.achieved_goal[episode, step]  # [B, G]
    return success_fn(achieved, goal) > 0


def return_to_go(episodes: Episodes, episode, step, goal, reward_fn, discount: float):
    """Discounted return from step t on, for the transition's goal, [B]."""
    achieved = episodes.achieved_goal[episode][:, 1:]  # rewards r_t' = r(ag_{t'+1}, g)
    rewards = reward_fn(achieved, goal[:, None, :])  # [B, T]
    steps = jnp.arange(rewards.shape[1])[None, :]
    exponent = jnp.maximum(steps - step[:, None], 0)
    mask = steps >= step[:, None]
    return jnp.sum(jnp.where(mask, rewards * discount**exponent, 0.0), axis=-1)


def return_weights(returns, temperature: float):
    """Softmax weights [B] (mean 1) of returns [B], standardised over the batch first.

    Returns of tens of units (sparse or distance rewards over 50 steps) would put nearly all
    the weight on a few rows at temperature 1; in units of the batch's standard deviation the
    temperature means the same on every task and reward scale: a row one standard deviation
    above another weighs exp(temperature) times as much.
    """
    spread = jnp.std(returns)
    scaled = (returns - jnp.mean(returns)) / jnp.maximum(spread, 1e-6)
    return jax.nn.softmax(temperature * scaled) * returns.shape[0]


def transition_weights(
    config, episodes, episode, step, goal, success_fn, reward_fn, discount, relabelled=None
):
    """CVAE weights [B], by `config.data`, those of hindsight goals (`relabelled` [B] bool)
    times `config.hindsight_weight`."""
    weights = _data_weights(config, episodes, episode, step, goal, success_fn, reward_fn, discount)
    if config.hindsight_weight != 1.0:
        if relabelled is None:
            raise ValueError("agent.cvae.hindsight_weight needs to know which goals are relabelled")
        weights = jnp.where(relabelled, config.hindsight_weight * weights, weights)
    return weights


def _data_weights(config, episodes, episode, step, goal, success_fn, reward_fn, discount):
    if config.data in ("reached", "unmet_then_reached"):
        reached, steps_to_goal = reached_later(episodes, episode, step, goal, success_fn)
        if config.data == "unmet_then_reached":
            reached = reached & ~met_now(episodes, episode, step, goal, success_fn)
        weights = reached.astype(jnp.float32)
        if config.time_decay > 0:
            weights = weights * jnp.exp(-config.time_decay * (steps_to_goal - 1))
        return weights
    if config.data == "all_weighted":
        returns = return_to_go(episodes, episode, step, goal, reward_fn, discount)
        return return_weights(returns, config.weight_temperature)
    raise ValueError(f"unknown CVAE data setting {config.data!r}")


def kept_fractions(weights, relabelled) -> dict:
    """The share of transitions the CVAE keeps (weight > 0), by goal kind.

    Args:
        weights: [B] CVAE weights. relabelled: [B] bool, HER replaced the goal.

    Returns:
        `cvae/kept_fraction_original` and `cvae/kept_fraction_hindsight` (0 where a batch
        holds none of a kind).
    """
    kept = (weights > 0).astype(jnp.float32)
    hindsight = relabelled.astype(jnp.float32)
    original = 1.0 - hindsight
    return {
        "cvae/kept_fraction_original": jnp.sum(kept * original) / jnp.maximum(original.sum(), 1),
        "cvae/kept_fraction_hindsight": jnp.sum(kept * hindsight) / jnp.maximum(hindsight.sum(), 1),
    }
