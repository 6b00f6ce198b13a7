"""The table of world families: one :class:`~apf_mujoco.bench.families.family.Family`
per module, by name, in the order they are reported.

A new family is a module with a builder and its ``FAMILY`` record, added to
:data:`REGISTRY`; :data:`FAMILIES`, :data:`OBSTACLE_RANGES`,
:func:`family_defaults` and the command line follow.
"""

from __future__ import annotations

import inspect
import math

from apf_mujoco.bench.families import (
    cave,
    city,
    dense_grid,
    forest,
    grid,
    maze,
    paper_like,
    rooms,
    warehouse,
)
from apf_mujoco.bench.families.family import Family
from apf_mujoco.bench.families.options import COMMON_OPTIONS
from apf_mujoco.bench.world_generation import GenerationError

__all__ = [
    "FAMILIES",
    "OBSTACLE_RANGES",
    "REGISTRY",
    "check_family",
    "expected_obstacles",
    "family_defaults",
]

#: Every family by name, in the order they are reported.
#: New families go last: a family's random stream is seeded with its index here,
#: so appending one leaves every other family's worlds as they were.
REGISTRY: dict[str, Family] = {
    f.name: f
    for f in (
        maze.FAMILY,
        rooms.FAMILY,
        grid.FAMILY,
        forest.FAMILY,
        paper_like.FAMILY,
        warehouse.FAMILY,
        city.FAMILY,
        cave.FAMILY,
        dense_grid.FAMILY,
    )
}
#: The world families, in the order they are reported.
FAMILIES: tuple[str, ...] = tuple(REGISTRY)

#: Documented obstacle counts with the default options: per family, ``(lo, hi)``
#: per 100 m^2 of world (a 20 m world is 4 x 100 m^2); :func:`expected_obstacles`
#: turns them into counts. Grid counts grow with ``density`` and shrink with
#: ``cell_size``; those of the other families follow their options too.
OBSTACLE_RANGES: dict[str, tuple[float, float]] = {
    name: f.obstacle_range for name, f in REGISTRY.items()
}


def check_family(family: object) -> str:
    """``family`` if it names a family, else :class:`GenerationError`."""
    if not isinstance(family, str) or family not in FAMILIES:
        raise GenerationError(f"family must be one of {', '.join(FAMILIES)}, got {family!r}")
    return family


def expected_obstacles(family: str, size: float) -> tuple[int, int]:
    """The documented ``(lo, hi)`` obstacle count of ``family`` at ``size`` (default options)."""
    lo, hi = OBSTACLE_RANGES[check_family(family)]
    area = float(size) ** 2 / 100.0
    return math.floor(lo * area), math.ceil(hi * area) + 4


def family_defaults(family: str) -> dict[str, object]:
    """The options ``family`` takes, with their defaults (common ones included;
    ``None`` means a default derived from the robot radius or the world's size)."""
    sig = inspect.signature(REGISTRY[check_family(family)].build)
    own = {k: p.default for k, p in list(sig.parameters.items())[2:]}
    return {**own, **COMMON_OPTIONS}
