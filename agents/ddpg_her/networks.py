"""Actor and critic MLPs in dm-haiku (baselines `actor_critic.py`: ReLU, Xavier init, tanh)."""

from typing import NamedTuple

import haiku as hk
import jax
import jax.numpy as jnp

# Xavier/Glorot uniform, as tf.contrib.layers.xavier_initializer in baselines.
_XAVIER = hk.initializers.VarianceScaling(1.0, "fan_avg", "uniform")


class Networks(NamedTuple):
    """Pure network functions.

    Attributes:
        actor_init, actor_apply: `(params, actor_input [B, O + G]) -> action [B, A]`.
        critic_init, critic_apply: `(params, actor_input [B, O + G], action [B, A]) -> q [B]`.
    """

    actor_init: callable
    actor_apply: callable
    critic_init: callable
    critic_apply: callable


def _mlp(hidden_sizes, output_size):
    return hk.nets.MLP(
        list(hidden_sizes) + [output_size], w_init=_XAVIER, activation=jax.nn.relu, name="mlp"
    )


def make_networks(config, action_dim: int) -> Networks:
    """Builds the actor `max_u * tanh(MLP(o, g))` and critic `MLP(o, g, a / max_u)` of the
    `AgentConfig`'s `hidden_sizes` and `max_u`."""

    def actor(inputs):
        return config.max_u * jnp.tanh(_mlp(config.hidden_sizes, action_dim)(inputs))

    def critic(inputs, action):
        features = jnp.concatenate([inputs, action / config.max_u], axis=-1)
        return _mlp(config.hidden_sizes, 1)(features)[..., 0]

    actor_t = hk.without_apply_rng(hk.transform(actor))
    critic_t = hk.without_apply_rng(hk.transform(critic))
    return Networks(actor_t.init, actor_t.apply, critic_t.init, critic_t.apply)
