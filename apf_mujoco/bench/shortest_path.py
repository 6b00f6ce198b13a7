"""The true shortest path in free configuration space: the optimum we compare to.

Computed with ``extremitypathfinder`` (visibility graph over the free-space
polygon, A*). Circles and the rounded corners of grown boxes become polygons
whose vertices lie *on* the true boundary, so the polygonal obstacles sit
inside the true ones: the length returned is a lower bound of the true optimum
(within 0.1 % for the 16 segments per quarter circle used), and any path that
avoids the true C-space obstacles is at least this long. Ratios
``planned / shortest`` are therefore >= 1 up to round-off.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from extremitypathfinder import PolygonEnvironment

from apf_mujoco.planning.world import WorldView


@dataclass(frozen=True)
class ShortestPath:
    """``length`` is ``inf`` and ``path`` empty when the goal is unreachable."""

    length: float
    path: np.ndarray

    @property
    def reachable(self) -> bool:
        return math.isfinite(self.length)


def _ring(coords: np.ndarray, ccw: bool) -> list[tuple[float, float]]:
    ring = shapely.LinearRing(coords)
    if ring.is_ccw != ccw:
        coords = coords[::-1]
    pts = [tuple(map(float, p)) for p in coords[:-1]]
    # drop consecutive duplicates (the environment refuses them)
    out = [p for i, p in enumerate(pts) if i == 0 or p != pts[i - 1]]
    if len(out) > 1 and out[0] == out[-1]:
        out.pop()
    return out


def _environment(world: WorldView, comp) -> PolygonEnvironment:
    """The prepared visibility environment of one free-space component, cached
    on the world view (building it dominates the cost of a query)."""
    cache = world.__dict__.setdefault("_shortest_path_envs", {})
    key = comp.wkb
    if key not in cache:
        env = PolygonEnvironment()
        boundary = _ring(np.asarray(comp.exterior.coords), ccw=True)
        holes = [_ring(np.asarray(r.coords), ccw=False) for r in comp.interiors]
        env.store(boundary, holes, validate=False)
        cache[key] = env
    return cache[key]


def shortest_path(
    world: WorldView, start: Sequence[float], goal: Sequence[float], clearance: float = 0.0
) -> ShortestPath:
    """Shortest collision-free path of the robot centre keeping ``clearance``."""
    free = world.free_space(clearance)
    parts = getattr(free, "geoms", [free])
    s = shapely.Point(start)
    g = shapely.Point(goal)
    comp = min(parts, key=lambda p: p.distance(s), default=None)
    if comp is None or comp.distance(s) > 1e-9 or comp.distance(g) > 1e-9:
        return ShortestPath(math.inf, np.zeros((0, 2)))
    if comp.covers(shapely.LineString([start, goal])):
        p = np.array([start, goal], dtype=float)
        return ShortestPath(float(np.hypot(*(p[1] - p[0]))), p)
    env = _environment(world, comp)
    path, length = env.find_shortest_path(tuple(map(float, start)), tuple(map(float, goal)))
    if length is None or not path:
        return ShortestPath(math.inf, np.zeros((0, 2)))
    return ShortestPath(float(length), np.asarray(path, dtype=float))
