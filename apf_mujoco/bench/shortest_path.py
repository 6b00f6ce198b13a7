"""The true shortest path in free configuration space: the optimum we compare to.

Computed with ``extremitypathfinder`` (visibility graph over the free-space
polygon, A*). Circles and the rounded corners of grown boxes become polygons
whose vertices lie *on* the true boundary, so the polygonal obstacles sit
inside the true ones: the length returned is a lower bound of the true optimum
(within 0.1 % for the 16 segments per quarter circle used), and any path that
avoids the true C-space obstacles is at least this long. Ratios
``planned / shortest`` are therefore >= 1 up to round-off.

:func:`bounded_shortest_path` gives the same result much faster in cluttered
worlds, by searching only a focal ellipse around start and goal.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon
from shapely.geometry.base import BaseGeometry

from apf_mujoco.extras import require
from apf_mujoco.planning.world import WorldView

if TYPE_CHECKING:  # the `bench` extra, imported when a path is computed
    from extremitypathfinder import PolygonEnvironment

__all__ = ["ShortestPath", "bounded_shortest_path", "shortest_path"]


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
    cache = world.memo("shortest_path_environments")
    key = comp.wkb
    if key not in cache:
        epf = require("extremitypathfinder", "bench", "the exact shortest path")
        env = epf.PolygonEnvironment()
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


# ------------------------------------------------------------ fast shortest paths

#: Bounds tried by :func:`bounded_shortest_path`, as multiples of the straight distance.
_ELLIPSE_FACTORS = (1.02, 1.05, 1.1, 1.2, 1.35, 1.5, 1.75, 2.0, 2.5, 3.0)


def _ellipse_polygon(a: np.ndarray, b: np.ndarray, bound: float, n: int = 64) -> Polygon:
    """A polygon containing every point p with |a-p| + |p-b| <= bound (focal ellipse)."""
    c = float(np.hypot(*(b - a))) / 2.0
    semi_major = bound / 2.0
    semi_minor = math.sqrt(max(semi_major**2 - c**2, 0.0)) + 1e-9
    u = (b - a) / (2.0 * c) if c > 0.0 else np.array([1.0, 0.0])
    v = np.array([-u[1], u[0]])
    th = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    k = 1.0 / math.cos(math.pi / n)  # circumscribed, not inscribed
    pts = (
        (a + b) / 2.0
        + (k * semi_major * np.cos(th))[:, None] * u
        + (k * semi_minor * np.sin(th))[:, None] * v
    )
    return Polygon(pts)


class _ClippedWorld:
    """Duck-typed stand-in for :class:`WorldView` in :func:`shortest_path`: the
    world's free space intersected with a region (only polygons kept)."""

    def __init__(self, world: WorldView, region: BaseGeometry) -> None:
        self._world = world
        self._region = region
        self._memo: dict[str, dict] = {}

    def memo(self, name: str) -> dict:
        return self._memo.setdefault(name, {})

    def free_space(self, offset: float = 0.0) -> MultiPolygon:
        clipped = self._world.free_space(offset).intersection(self._region)
        parts = [g for g in shapely.get_parts(clipped) if isinstance(g, Polygon) and not g.is_empty]
        return MultiPolygon(parts)


def _clipped_shortest_path(
    world: WorldView, s: np.ndarray, g: np.ndarray, bound: float
) -> ShortestPath:
    clipped: Any = _ClippedWorld(world, _ellipse_polygon(s, g, bound))
    return shortest_path(clipped, s, g)


def bounded_shortest_path(
    world: WorldView,
    start: Sequence[float],
    goal: Sequence[float],
    upper: float | None = None,
) -> ShortestPath:
    """:func:`~apf_mujoco.bench.shortest_path.shortest_path` (clearance 0), the same
    result, computed much faster in cluttered worlds.

    Building the visibility graph of the whole free space costs seconds with
    hundreds of obstacle vertices. But every point p of a path of length <= U
    from ``start`` to ``goal`` has |start-p| + |p-goal| <= U, so such a path
    lies inside that focal ellipse; the shortest path in free space clipped to
    a polygon containing the ellipse is therefore the true shortest path as soon
    as it is no longer than U. Bounds U grow from just above the straight-line
    distance (:data:`_ELLIPSE_FACTORS`) until a path is found; its length (or
    ``upper``, the length of any known collision-free path, or the size of the
    whole world) bounds the last ellipse.
    """
    s = np.asarray(start, dtype=np.float64)
    g = np.asarray(goal, dtype=np.float64)
    if not world.connected(s, g):
        return shortest_path(world, s, g)  # quick: no visibility graph needed
    straight = float(np.hypot(*(g - s)))
    w, h = world.size
    corners = np.array([(0.0, 0.0), (w, 0.0), (0.0, h), (w, h)])
    # the ellipse with this bound holds the whole world: clipping changes nothing
    whole = float(np.max(np.hypot(*(corners - s).T) + np.hypot(*(corners - g).T)))
    cap = whole if upper is None else min(whole, float(upper) * (1.0 + 1e-9) + 1e-9)
    for factor in _ELLIPSE_FACTORS:
        bound = straight * factor + 1e-6
        if bound >= cap:
            break
        res = _clipped_shortest_path(world, s, g, bound)
        if res.reachable:
            if res.length <= bound:
                return res
            # a path of this length exists, so the optimum lies in its ellipse
            cap = min(cap, res.length * (1.0 + 1e-9) + 1e-9)
            break
    if cap >= whole:
        return shortest_path(world, s, g)
    res = _clipped_shortest_path(world, s, g, cap)
    return res if res.reachable else shortest_path(world, s, g)
