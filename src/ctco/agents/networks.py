"""Networks and squashed Gaussians shared by the SAC-family agents (flax.linen, pure functions).

Log-densities of the squashings (thesis 4.2; docs/design.md), measured in the *normalized* box:

- tanh into a box ``[low, high]``: ``x = scale * tanh(u) + centre``, ``u ~ N(mu, sigma)``. The
  density is that of the normalized action ``tanh(u)`` in ``[-1, 1]``:
  ``log p = log N(u) - sum log(1 - tanh(u)^2)``.
- sigmoid into ``(d_min, d_max)``: ``d = d_min + span * sigmoid(v)``, ``v ~ N(mu, sigma)``
  (eq. 4.8), the density of the normalized duration ``sigmoid(v)`` in ``(0, 1)``:
  ``log p = log N(v) - log(sigmoid(v) * (1 - sigmoid(v)))``.

The density in the task's own units is ``log p - sum log(scale)`` (or ``- log(span)``): a
constant per task, so it changes no gradient of the actor, but the temperatures aim at target
entropies (``-dim``, SAC's convention), and measured in task units such a target would mean a
different spread on a box of +-0.29 m than on one of +-1. In the normalized box (the convention
of Stable-Baselines3 and SBX, which rescale actions to [-1, 1]) the target is independent of the
box's size. Both log-Jacobians are written with softplus so that they stay finite far into the
tails.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import flax.linen as nn
import jax
import jax.numpy as jnp

LOG_STD_MIN = -5.0
LOG_STD_MAX = 2.0
_LOG_SQRT_2PI = 0.5 * jnp.log(2.0 * jnp.pi)


class MLP(nn.Module):
    """Multilayer perceptron (ReLU hidden layers unless told otherwise), linear output layer."""

    hidden: Sequence[int]
    out: int
    activation: Callable[[jax.Array], jax.Array] = nn.relu

    @nn.compact
    def __call__(self, x: jax.Array) -> jax.Array:
        for width in self.hidden:
            x = self.activation(nn.Dense(width)(x))
        return nn.Dense(self.out)(x)


def spatial_softmax(features: jax.Array) -> jax.Array:
    """Expected image coordinates in [-1, 1] of each channel's softmax over positions.

    ``(..., H, W, C) -> (..., 2 C)``: for channel ``c``, ``p = softmax(features[..., c])`` over
    the ``H x W`` positions and the output holds ``(sum p x, sum p y)``.
    """
    *batch, h, w, c = features.shape
    p = jax.nn.softmax(features.reshape(*batch, h * w, c), axis=-2)
    ys, xs = jnp.meshgrid(jnp.linspace(-1.0, 1.0, h), jnp.linspace(-1.0, 1.0, w), indexing="ij")
    x = jnp.einsum("...pc,p->...c", p, xs.reshape(-1))
    y = jnp.einsum("...pc,p->...c", p, ys.reshape(-1))
    return jnp.concatenate([x, y], axis=-1)


class ImageEncoder(nn.Module):
    """uint8 images ``(..., H, W, 3)`` -> keypoints ``(..., 2 * channels)``: ``layers`` 3x3
    ReLU convolutions of ``channels`` channels (the first with stride 2), then a spatial
    softmax (the encoder of the thesis' visual reacher: 4 layers of 32 channels)."""

    channels: int = 32
    layers: int = 4

    @nn.compact
    def __call__(self, image: jax.Array) -> jax.Array:
        x = image.astype(jnp.float32) / 255.0
        for i in range(self.layers):
            x = nn.Conv(self.channels, (3, 3), strides=2 if i == 0 else 1, padding="VALID")(x)
            x = nn.relu(x) if i < self.layers - 1 else x
        return spatial_softmax(x)


class ImageObservation(nn.Module):
    """Runs ``network`` on ``[ImageEncoder(image), rest]`` for observations whose first
    ``prod(image_shape)`` entries are an image's pixel values (0-255, row by row).

    Every network that sees images has its own encoder (the actor's, each critic pair's and so
    the target's): no loss reaches into another network's features, which keeps each update
    the plain SAC one (the choice of the thesis' original code, and of SAC from pixels without
    auxiliary losses)."""

    network: nn.Module
    image_shape: tuple[int, ...]
    channels: int = 32
    layers: int = 4

    @nn.compact
    def __call__(self, obs: jax.Array, *args: jax.Array) -> Any:
        pixels = math.prod(self.image_shape)
        image = obs[..., :pixels].reshape(*obs.shape[:-1], *self.image_shape)
        keypoints = ImageEncoder(self.channels, self.layers)(image)
        features = jnp.concatenate([keypoints, obs[..., pixels:]], axis=-1)
        return self.network(features, *args)


class GaussianHeads(nn.Module):
    """A torso and, per output, a mean and a log-std in [LOG_STD_MIN, LOG_STD_MAX]."""

    hidden: Sequence[int]
    out: int

    @nn.compact
    def __call__(self, obs: jax.Array) -> tuple[jax.Array, jax.Array]:
        h = MLP(self.hidden, 2 * self.out)(obs)
        mean, raw = jnp.split(h, 2, axis=-1)
        log_std = LOG_STD_MIN + 0.5 * (LOG_STD_MAX - LOG_STD_MIN) * (jnp.tanh(raw) + 1.0)
        return mean, log_std


class GaussianCategoricalHeads(nn.Module):
    """One torso with Gaussian heads (mean, log-std) for ``out`` numbers and the logits of a
    categorical over ``categories`` values."""

    hidden: Sequence[int]
    out: int
    categories: int

    @nn.compact
    def __call__(self, obs: jax.Array) -> tuple[jax.Array, jax.Array, jax.Array]:
        h = MLP(self.hidden, 2 * self.out + self.categories)(obs)
        mean, raw, logits = jnp.split(h, [self.out, 2 * self.out], axis=-1)
        log_std = LOG_STD_MIN + 0.5 * (LOG_STD_MAX - LOG_STD_MIN) * (jnp.tanh(raw) + 1.0)
        return mean, log_std, logits


class TwinQ(nn.Module):
    """Two independent critics ``Q_i(obs, action)``: shape ``(2, ...)``, or ``(2, ..., outputs)``
    when each critic has several outputs (one per value of a discrete part of the decision)."""

    hidden: Sequence[int]
    outputs: int = 1

    @nn.compact
    def __call__(self, obs: jax.Array, action: jax.Array) -> jax.Array:
        x = jnp.concatenate([obs, action], axis=-1)
        q = jnp.stack([MLP(self.hidden, self.outputs)(x), MLP(self.hidden, self.outputs)(x)])
        return q[..., 0] if self.outputs == 1 else q


def normal_log_prob(x: jax.Array, mean: jax.Array, log_std: jax.Array) -> jax.Array:
    """Elementwise log-density of N(mean, exp(log_std)^2) at x."""
    z = (x - mean) * jnp.exp(-log_std)
    return -0.5 * z**2 - log_std - _LOG_SQRT_2PI


def log_one_minus_tanh_squared(u: jax.Array) -> jax.Array:
    """``log(1 - tanh(u)^2)``, finite for any u."""
    return 2.0 * (jnp.log(2.0) - u - jax.nn.softplus(-2.0 * u))


def log_sigmoid_derivative(v: jax.Array) -> jax.Array:
    """``log(sigmoid(v) * (1 - sigmoid(v)))``, finite for any v."""
    return -jax.nn.softplus(-v) - jax.nn.softplus(v)


def tanh_box(u: jax.Array, low: jax.Array, high: jax.Array) -> tuple[jax.Array, jax.Array]:
    """``x = scale * tanh(u) + centre`` and ``log |d tanh(u) / du|`` summed over the last axis:
    the log-Jacobian into the normalized box [-1, 1] (see the module's docstring)."""
    scale = 0.5 * (high - low)
    x = scale * jnp.tanh(u) + 0.5 * (high + low)
    return x, jnp.sum(log_one_minus_tanh_squared(u), axis=-1)


def sigmoid_interval(v: jax.Array, lower: float, upper: float) -> tuple[jax.Array, jax.Array]:
    """``d = lower + (upper - lower) * sigmoid(v)`` (eq. 4.8) and ``log |d sigmoid(v) / dv|``:
    the log-Jacobian into the normalized interval (0, 1)."""
    d = lower + (upper - lower) * jax.nn.sigmoid(v)
    return d, log_sigmoid_derivative(v)


def polyak(target: jax.Array, online: jax.Array, tau: float) -> jax.Array:
    """``tau * online + (1 - tau) * target`` for every leaf."""
    return jax.tree.map(lambda t, o: (1.0 - tau) * t + tau * o, target, online)


def tanh_gaussian(
    mean: jax.Array, log_std: jax.Array, key: jax.Array, low: jax.Array, high: jax.Array
) -> tuple[jax.Array, jax.Array]:
    """A reparameterized draw of ``scale * tanh(u) + centre``, ``u ~ N(mean, std)``, and its
    log-density in the normalized box (summed over the last axis)."""
    u = mean + jnp.exp(log_std) * jax.random.normal(key, mean.shape)
    x, log_det = tanh_box(u, low, high)
    return x, normal_log_prob(u, mean, log_std).sum(-1) - log_det


def to_unit_box(x: jax.Array, low: jax.Array, high: jax.Array) -> jax.Array:
    """Maps the box ``[low, high]`` to ``[-1, 1]`` (how critics see actions)."""
    return (x - 0.5 * (high + low)) / (0.5 * (high - low))
