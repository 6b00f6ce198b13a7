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

:func:`visibility_shortest_path` needs no ``extremitypathfinder``: A* over the
tangent visibility graph of the same free-space polygon, built lazily as nodes
are expanded (the optimum of the known-map benchmarks,
:mod:`apf_mujoco.bench.family_benchmark`). It finds the same lengths, in
0.01-1 s per case of a 20 m world, where building the whole visibility graph
of the world takes 30-250 s.
"""

from __future__ import annotations

import heapq
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import shapely
from numba import njit
from shapely.geometry import MultiPolygon, Polygon
from shapely.geometry.base import BaseGeometry
from shapely.geometry.polygon import orient

from apf_mujoco.extras import require
from apf_mujoco.planning.world import CIRCLE_QUAD_SEGS, WorldView

if TYPE_CHECKING:  # the `bench` extra, imported when a path is computed
    from extremitypathfinder import PolygonEnvironment

__all__ = [
    "ShortestPath",
    "bounded_shortest_path",
    "shortest_path",
    "visibility_shortest_path",
]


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


# ------------------------------------------------- the tangent visibility graph, lazily


#: Polygon vertices closer than this (m) are one.
_SAME_POINT = 1e-9


def _rings(poly: Polygon) -> list[np.ndarray]:
    """The rings of ``poly``, free space on the left (exterior CCW, holes CW), open."""
    poly = orient(poly, 1.0)
    out = []
    for ring in (poly.exterior, *poly.interiors):
        pts = np.asarray(ring.coords, dtype=np.float64)[:-1]
        if len(pts) < 3:
            continue
        # drop (near) repeats: a neighbour at the same place makes no tangent
        keep = np.hypot(*(pts - np.roll(pts, 1, axis=0)).T) > _SAME_POINT
        pts = pts[keep]
        if len(pts) >= 3:
            out.append(pts)
    return out


def _reflex_vertices(poly: Polygon) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vertices where the free space turns right (convex obstacle corners): the only
    places a shortest path bends; with their ring neighbours (prev, next)."""
    vs, ps, ns = [], [], []
    for pts in _rings(poly):
        prev = np.roll(pts, 1, axis=0)
        nxt = np.roll(pts, -1, axis=0)
        a, b = pts - prev, nxt - pts
        turn = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
        scale = np.hypot(*a.T) * np.hypot(*b.T)
        reflex = turn < -1e-9 * scale  # collinear points are no corners
        vs.append(pts[reflex])
        ps.append(prev[reflex])
        ns.append(nxt[reflex])
    if not vs:
        z = np.zeros((0, 2))
        return z, z, z
    return np.concatenate(vs), np.concatenate(ps), np.concatenate(ns)


class _Visibility:
    """Which segments keep clear of every C-space obstacle, by the world view's exact
    compiled clearance (:meth:`WorldView.path_clearances`): visible when the
    segment's clearance is at least ``-sag``, the most the chords of the
    free-space polygon's arcs (:data:`~apf_mujoco.planning.world.CIRCLE_QUAD_SEGS`
    per quarter circle) cut into the true rounded obstacles. Every segment in the
    polygon passes, so the shortest path found is at most the polygon's one: a
    lower bound of the true optimum."""

    def __init__(self, world: WorldView) -> None:
        radii = [world.robot_radius] + [c.radius + world.robot_radius for c in world.circles]
        half_step = math.pi / (4.0 * CIRCLE_QUAD_SEGS)
        self.sag = max(radii) * (1.0 - math.cos(half_step)) + 1e-9
        self.world = world

    def visible(self, a: np.ndarray, targets: np.ndarray) -> np.ndarray:
        star = np.empty((2 * len(targets), 2))
        star[0::2] = a
        star[1::2] = targets
        return self.world.path_clearances(star)[0::2] >= -self.sag


def _visibility(world: WorldView) -> _Visibility:
    memo = world.memo("visibility_shortest_path")
    if "visibility" not in memo:
        memo["visibility"] = _Visibility(world)
    return memo["visibility"]


@njit(cache=True)
def _tangent_candidates(
    u, p, X, PX, NX, is_vertex, h, dist, closed, active, bound, out_idx, out_reach
):
    """Nodes of ``active`` that an edge from ``u`` (reached from ``p``) could improve:
    open, shorter than they are reached now and than ``bound`` with the heuristic,
    tangent at both ends, and taut at ``u``. Writes them to ``out_idx`` with their
    new distances in ``out_reach``; returns how many."""
    ux, uy = X[u, 0], X[u, 1]
    du = dist[u]
    vert = is_vertex[u]
    pux, puy, nux, nuy = PX[u, 0], PX[u, 1], NX[u, 0], NX[u, 1]
    inx, iny = 0.0, 0.0
    in_len = 0.0
    if vert and p >= 0:
        inx, iny = ux - X[p, 0], uy - X[p, 1]
        in_len = math.hypot(inx, iny)
    k = 0
    for j in range(active.shape[0]):
        w = active[j]
        if w == u or closed[w]:
            continue
        dx, dy = X[w, 0] - ux, X[w, 1] - uy
        length = math.hypot(dx, dy)
        reach = du + length
        if reach >= dist[w] or reach + h[w] > bound:
            continue
        tol = 1e-9 * length
        if vert:
            s1 = dx * puy - dy * pux
            s2 = dx * nuy - dy * nux
            left = s1 >= -tol and s2 >= -tol  # the corner lies left of u -> w
            right = s1 <= tol and s2 <= tol
            if not (left or right):
                continue  # not tangent at u
            if in_len > 0.0:  # taut: bend round the corner at u, never away from it
                turn = inx * dy - iny * dx
                ttol = 1e-9 * in_len * length
                if (turn > ttol and not left) or (turn < -ttol and not right):
                    continue
        if is_vertex[w]:  # tangent at w
            t1 = -dx * PX[w, 1] + dy * PX[w, 0]
            t2 = -dx * NX[w, 1] + dy * NX[w, 0]
            if not ((t1 >= -tol and t2 >= -tol) or (t1 <= tol and t2 <= tol)):
                continue
        out_idx[k] = w
        out_reach[k] = reach
        k += 1
    return k


@dataclass(frozen=True)
class _TangentGraph:
    """The nodes of the tangent visibility graph of one search.

    Nodes ``0..n-1`` are the reflex vertices (within the focal ellipse of
    ``bound``), node ``n`` the start, ``n + 1`` the goal. ``PX``/``NX`` are the unit
    directions to each vertex's ring neighbours (zero for start and goal: they
    are always tangent), ``h`` the distances to the goal, ``hs`` from the start.
    """

    X: np.ndarray
    PX: np.ndarray
    NX: np.ndarray
    is_vertex: np.ndarray
    h: np.ndarray
    hs: np.ndarray
    n: int
    bound: float


def _tangent_graph(
    comp: Polygon, s: np.ndarray, g: np.ndarray, upper: float | None
) -> _TangentGraph:
    """The nodes of a search from ``s`` to ``g`` in the free-space component ``comp``;
    ``upper`` (the length of a known path) keeps only those in its focal ellipse."""
    V, P, N = _reflex_vertices(comp)
    bound = math.inf
    if upper is not None and math.isfinite(upper):  # any path of this length exists
        bound = float(upper) * (1.0 + 1e-9) + 1e-3
        inside = np.hypot(*(V - s).T) + np.hypot(*(V - g).T) <= bound
        V, P, N = V[inside], P[inside], N[inside]
    n = len(V)
    # nodes 0..n-1: vertices; n: start; n + 1: goal
    X = np.concatenate((V, s[None], g[None]))
    # tangency needs the directions to the ring neighbours; start and goal have none
    # (they are always tangent)
    PX = np.zeros_like(X)
    NX = np.zeros_like(X)
    PX[:n] = (P - V) / np.hypot(*(P - V).T)[:, None]
    NX[:n] = (N - V) / np.hypot(*(N - V).T)[:, None]
    is_vertex = np.zeros(n + 2, dtype=bool)
    is_vertex[:n] = True
    h = np.hypot(*(X - g).T)
    hs = np.hypot(*(X - s).T)
    return _TangentGraph(X, PX, NX, is_vertex, h, hs, n, bound)


def _search(
    graph: _TangentGraph, vis: _Visibility, t_end: float | None, time_limit: float | None
) -> tuple[np.ndarray, np.ndarray]:
    """A* from the start to the goal of ``graph``, edges found as nodes are expanded:
    ``(dist, parent)`` of every node. Raises ``TimeoutError`` after ``t_end``."""
    X, PX, NX, is_vertex, h, hs = graph.X, graph.PX, graph.NX, graph.is_vertex, graph.h, graph.hs
    n, bound = graph.n, graph.bound
    dist = np.full(n + 2, math.inf)
    parent = np.full(n + 2, -1, dtype=np.int64)
    closed = np.zeros(n + 2, dtype=bool)
    dist[n] = 0.0
    heap: list[tuple[float, int]] = [(h[n], n)]
    goal_i = n + 1
    # the nodes that can still be on a path shorter than the bound (focal ellipse),
    # recomputed when the bound (a path found to the goal) has shrunk enough
    active = np.flatnonzero(hs + h <= bound)
    active_bound = bound
    buf_idx = np.empty(n + 2, dtype=np.int64)
    buf_reach = np.empty(n + 2)
    while heap:
        f, u = heapq.heappop(heap)
        if closed[u] or f > dist[u] + h[u] + 1e-12:
            continue
        if u == goal_i:
            break
        closed[u] = True
        if t_end is not None and time.perf_counter() > t_end:
            raise TimeoutError(f"shortest path not found within {time_limit:g} s")
        bound = min(bound, dist[goal_i])
        if bound < 0.9 * active_bound:
            active = active[(hs[active] + h[active] <= bound) & ~closed[active]]
            active_bound = bound
        p = parent[u]
        k_found = _tangent_candidates(
            u, p, X, PX, NX, is_vertex, h, dist, closed, active, bound, buf_idx, buf_reach
        )
        if not k_found:
            continue
        idx = buf_idx[:k_found]
        reach = buf_reach[:k_found]
        xu = X[u]
        for k in np.flatnonzero(vis.visible(xu, X[idx])):
            w = int(idx[k])
            d = float(reach[k])
            if d < dist[w]:
                dist[w] = d
                parent[w] = u
                heapq.heappush(heap, (d + h[w], w))
    return dist, parent


def visibility_shortest_path(
    world: WorldView,
    start: Sequence[float],
    goal: Sequence[float],
    *,
    upper: float | None = None,
    time_limit: float | None = None,
) -> ShortestPath:
    """Shortest path from ``start`` to ``goal`` in ``world.free_space(0)`` (clearance 0).

    A* (Euclidean heuristic) over the tangent visibility graph, built lazily: the
    nodes are the polygon vertices where the free space turns away from the free
    side (convex obstacle corners: the only places a shortest path bends); from
    each expanded node an edge goes to every node where the segment is tangent
    to the boundary at both ends (their ring neighbours on one side), taut at the
    expanded one (the path bends round the corner, never away from it), and
    clear of the obstacles (:class:`_Visibility`). Nothing a shortest path needs
    is pruned, so the length is the polygon's optimum, that of
    :func:`~apf_mujoco.bench.shortest_path.shortest_path` (equal to 1e-3 m on the
    worlds where we compared them), found in 0.01-1 s at 20 m and 1-40 s at
    100 m. ``upper``, the length of any known collision-free path, prunes every
    node outside its focal ellipse (the grid family at 100 m needs one: 10-20 s
    with, 2-3 min without). Raises ``TimeoutError`` after ``time_limit`` seconds.
    """
    t_end = None if time_limit is None else time.perf_counter() + float(time_limit)
    s = np.asarray(start, dtype=np.float64)
    g = np.asarray(goal, dtype=np.float64)
    comp = world.component_of(s)
    if comp is None or comp.distance(shapely.Point(g)) > 1e-9:
        return ShortestPath(math.inf, np.zeros((0, 2)))
    if comp.covers(shapely.LineString([s, g])):
        return ShortestPath(float(np.hypot(*(g - s))), np.array([s, g]))
    graph = _tangent_graph(comp, s, g, upper)
    dist, parent = _search(graph, _visibility(world), t_end, time_limit)
    n, goal_i = graph.n, graph.n + 1
    if not math.isfinite(dist[goal_i]):
        return ShortestPath(math.inf, np.zeros((0, 2)))
    chain = [goal_i]
    while chain[-1] != n:
        chain.append(int(parent[chain[-1]]))
    return ShortestPath(float(dist[goal_i]), graph.X[chain[::-1]].copy())
