"""SAC's actor and twin critics in dm-haiku: ReLU MLPs with the sizes of the shared settings
(Xavier init, as the DDPG networks), a tanh-squashed diagonal Gaussian policy (distrax)."""

from typing import NamedTuple

import distrax
import haiku as hk
import jax
import jax.numpy as jnp

_XAVIER = hk.initializers.VarianceScaling(1.0, "fan_avg", "uniform")


class Networks(NamedTuple):
    """Pure network functions.

    Attributes:
        actor_init, actor_apply: `(params, inputs [B, O + G]) -> (mean [B, A], log_std [B, A])`
            of the Gaussian before the tanh.
        critic_init, critic_apply: `(params, inputs [B, O + G], action [B, A]) -> q [2, B]`,
            the two critics.
    """

    actor_init: callable
    actor_apply: callable
    critic_init: callable
    critic_apply: callable


def _mlp(hidden_sizes, output_size, name):
    return hk.nets.MLP(
        list(hidden_sizes) + [output_size], w_init=_XAVIER, activation=jax.nn.relu, name=name
    )


def make_networks(config, action_dim: int) -> Networks:
    """Builds the actor (mean and clipped log std) and the twin critics `MLP(o, g, a / max_u)`."""
    low, high = config.sac.log_std_range

    def actor(inputs):
        mean, log_std = jnp.split(_mlp(config.hidden_sizes, 2 * action_dim, "mlp")(inputs), 2, -1)
        return mean, jnp.clip(log_std, low, high)

    def critic(inputs, action):
        features = jnp.concatenate([inputs, action / config.max_u], axis=-1)
        return jnp.stack(
            [_mlp(config.hidden_sizes, 1, f"q{i}")(features)[..., 0] for i in range(2)]
        )

    actor_t = hk.without_apply_rng(hk.transform(actor))
    critic_t = hk.without_apply_rng(hk.transform(critic))
    return Networks(actor_t.init, actor_t.apply, critic_t.init, critic_t.apply)


def policy_distribution(mean, log_std, max_u: float) -> distrax.Distribution:
    """pi(a | s, g) = max_u * tanh(N(mean, exp(log_std)^2)), over the last axis (distrax's
    Tanh bijector has the numerically stable log-determinant)."""
    squash = distrax.Block(
        distrax.Chain([distrax.ScalarAffine(shift=0.0, scale=max_u), distrax.Tanh()]), ndims=1
    )
    return distrax.Transformed(distrax.MultivariateNormalDiag(mean, jnp.exp(log_std)), squash)
