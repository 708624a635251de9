"""Encoder q(z | a, s, g), conditional prior p(z | s, g) and decoder p(a | z, s, g) in dm-haiku.

Each returns a diagonal Gaussian (distrax). Log standard deviations are clipped to [-5, 2] so a
collapsing variance cannot produce infinite log densities.
"""

from typing import NamedTuple

import distrax
import haiku as hk
import jax
import jax.numpy as jnp

LOG_STD_RANGE = (-5.0, 2.0)


class CVAENetworks(NamedTuple):
    """Pure functions; `condition` is the normalised [s, g] of the actor, [B, O + G].

    Attributes:
        init: `(key, condition [B, C], action [B, A]) -> params`.
        encode: `(params, condition, action) -> (mean [B, Z], std [B, Z])`.
        prior: `(params, condition) -> (mean [B, Z], std [B, Z])`.
        decode: `(params, condition, z [B, Z]) -> (mean [B, A], std [B, A])`.
    """

    init: callable
    encode: callable
    prior: callable
    decode: callable
    latent_dim: int
    action_dim: int


def _gaussian_head(hidden_sizes, size, name):
    def head(inputs):
        out = hk.nets.MLP(list(hidden_sizes) + [2 * size], activation=jax.nn.relu, name=name)(
            inputs
        )
        mean, log_std = jnp.split(out, 2, axis=-1)
        return mean, jnp.exp(jnp.clip(log_std, *LOG_STD_RANGE))

    return head


def make_cvae_networks(hidden_sizes, latent_dim: int, action_dim: int) -> CVAENetworks:
    """Builds the three Gaussian networks of the CVAE."""

    def forward():
        encoder = _gaussian_head(hidden_sizes, latent_dim, "encoder")
        prior = _gaussian_head(hidden_sizes, latent_dim, "prior")
        decoder_head = _gaussian_head(hidden_sizes, action_dim, "decoder")

        def encode(condition, action):
            return encoder(jnp.concatenate([condition, action], axis=-1))

        def decode(condition, z):
            mean, std = decoder_head(jnp.concatenate([condition, z], axis=-1))
            return jnp.tanh(mean), std  # actions live in [-1, 1]

        def init(condition, action):
            mean, _ = encode(condition, action)
            prior(condition)
            return decode(condition, mean)

        return init, (encode, prior, decode)

    transformed = hk.without_apply_rng(hk.multi_transform(forward))
    encode, prior, decode = transformed.apply
    return CVAENetworks(transformed.init, encode, prior, decode, latent_dim, action_dim)


def gaussian(mean, std) -> distrax.MultivariateNormalDiag:
    return distrax.MultivariateNormalDiag(mean, std)
