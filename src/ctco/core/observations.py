"""Observations as the agents read them: one flat float vector, an image's pixels first.

A task may observe a flat vector (a 1-D ``Box``), an image (a ``(H, W, C)`` uint8 ``Box``), or
a gymnasium ``Dict`` of those (visual_reacher's ``{"image": uint8 (60, 80, 3), "proprio":
float32 (14,)}``, the way other libraries' multi-input policies take images). The agents
learn from one vector per observation: `ObservationLayout.flatten` puts the image's pixel
values first, row by row (0-255), then every other entry in the ``Dict``'s key order; the
agent's networks run the pixels through an image encoder (`ctco.agents.networks`) and its
replay stores them back as uint8 frames (`ctco.agents.replay`).

At most one image per observation: a ``Dict`` with two images (two cameras) is refused by name.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import gymnasium
import numpy as np
from numpy.typing import NDArray


def is_image(space: gymnasium.Space) -> bool:
    """Whether ``space`` is an image: a uint8 ``Box`` of shape ``(H, W, C)``."""
    return (
        isinstance(space, gymnasium.spaces.Box)
        and space.dtype == np.uint8
        and len(space.shape) == 3
    )


@dataclass(frozen=True)
class ObservationLayout:
    """Where each part of an observation goes in the agent's flat vector.

    Attributes:
        parts: ``(key, shape)`` per part in the vector's order, the image first (key None
            for a plain ``Box``).
        image_shape: ``(H, W, C)`` of the image at the vector's front, or None.
    """

    parts: tuple[tuple[str | None, tuple[int, ...]], ...]
    image_shape: tuple[int, ...] | None = None

    @property
    def size(self) -> int:
        """Length of the flat vector."""
        return sum(math.prod(shape) for _, shape in self.parts)

    @property
    def is_dict(self) -> bool:
        return self.parts[0][0] is not None

    @classmethod
    def of(cls, space: gymnasium.Space, name: str = "the env") -> ObservationLayout:
        """The layout of observations from ``space``; a clear error for one the agents cannot
        read (a discrete space, a Dict of non-Box entries, two images)."""
        if isinstance(space, gymnasium.spaces.Box):
            shape = tuple(int(n) for n in space.shape)
            return cls(((None, shape),), shape if is_image(space) else None)
        if not isinstance(space, gymnasium.spaces.Dict) or not space.spaces:
            raise ValueError(
                f"{name}: ctco's agents read observations that are a Box or a Dict of Boxes, "
                f"got {space}; wrap the env in a gymnasium ObservationWrapper that gives one"
            )
        for key, sub in space.spaces.items():
            if not isinstance(sub, gymnasium.spaces.Box):
                raise ValueError(
                    f"{name}: observation key {key!r} must be a Box, got {sub}; ctco's agents "
                    "read a Dict of Boxes"
                )
        images = [key for key, sub in space.spaces.items() if is_image(sub)]
        if len(images) > 1:
            raise ValueError(
                f"{name}: ctco's agents read at most one image per observation, got the image "
                f"keys {images}; drop or stack the others with a gymnasium ObservationWrapper"
            )
        order = images + [key for key in space.spaces if key not in images]
        parts = tuple((key, _shape(space[key])) for key in order)
        return cls(parts, parts[0][1] if images else None)

    def batch_size(self, observation: Any) -> int | None:
        """``n`` when ``observation`` holds ``n`` observations (a vectorized env's), else None."""
        key, shape = self.parts[0]
        if isinstance(observation, dict):
            if key not in observation:
                return None  # `flatten` says what is missing
            observation = observation[key]
        first = np.asarray(observation)
        if first.ndim == len(shape) + 1 and first.shape[1:] == shape:
            return int(first.shape[0])
        return None

    def flatten(self, observation: Any) -> NDArray[np.float64]:
        """The flat float vector of one observation (an already flat one is returned as is)."""
        if isinstance(observation, dict):
            if not self.is_dict:
                raise ValueError(
                    f"the observation is a dict with keys {sorted(observation)}, but this "
                    f"task's observations are arrays of shape {self.parts[0][1]}"
                )
            missing = [key for key, _ in self.parts if key not in observation]
            if missing:
                raise ValueError(
                    f"the observation lacks the keys {missing}; it has {sorted(observation)}"
                )
            flat = np.concatenate(
                [np.asarray(observation[key], dtype=np.float64).ravel() for key, _ in self.parts]
            )
        else:
            flat = np.asarray(observation, dtype=np.float64).reshape(-1)
        if flat.shape != (self.size,):
            raise ValueError(
                f"the observation must have {self.size} entries ({self}), got {flat.shape[0]}"
            )
        return flat

    def flatten_batch(self, observations: Any, n: int) -> NDArray[np.float64]:
        """``(n, size)`` flat vectors of ``n`` stacked observations."""
        if isinstance(observations, dict):
            return np.stack(
                [self.flatten({k: v[i] for k, v in observations.items()}) for i in range(n)]
            )
        return np.stack([self.flatten(row) for row in np.asarray(observations)])

    def __str__(self) -> str:
        def describe(key: str | None, shape: tuple[int, ...]) -> str:
            text = "x".join(map(str, shape))
            return f"shape {shape}" if key is None else f"{key}: {text}"

        return ", ".join(describe(key, shape) for key, shape in self.parts)


def _shape(space: gymnasium.Space) -> tuple[int, ...]:
    return tuple(int(n) for n in space.shape or ())
