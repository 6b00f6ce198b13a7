"""What a world family is: a builder of obstacles and candidate points, and what the
generator knows of it (:class:`Family`); what every builder gets (:class:`Common`).

A builder ``build(rng, common, **options)`` returns the world's obstacles and
candidate starts and goals (in the order they are tried); its keyword
parameters after ``rng`` and ``common`` are the family's own options, their
defaults the documented ones (:func:`~apf_mujoco.bench.families.family_defaults`
reads them off the signature).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from apf_mujoco.planning.scenario import Obstacle

__all__ = ["CANDIDATES", "Builder", "Common", "Family", "random_points"]

#: Random candidate points per world drawn when looking for starts and goals.
CANDIDATES = 4096


@dataclass(frozen=True)
class Common:
    """What every family gets: the world and the case constraints."""

    size: float
    robot_radius: float
    margin: float
    separation: float
    max_tries: int
    knowledge: str


Builder = Callable[..., tuple[list[Obstacle], np.ndarray]]


@dataclass(frozen=True)
class Family:
    """A registered family: its name, builder, whether its worlds are connected by
    construction (never redrawn then), and its documented obstacle count with the
    default options, ``(lo, hi)`` per 100 m^2 of world."""

    name: str
    build: Builder
    connected: bool
    obstacle_range: tuple[float, float]


def random_points(rng: np.random.Generator, size: float, r: float, n: int) -> np.ndarray:
    """``n`` uniform points of the square world, ``r`` from its border."""
    return rng.uniform(r, size - r, size=(n, 2))
