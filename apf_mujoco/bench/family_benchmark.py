"""Benchmark planners on the seeded world families, OMPL side by side, against the optimum.

For every family x size x seed (:func:`~apf_mujoco.bench.families.family_scenario`)
each case is planned

* with our planners (:func:`~apf_mujoco.planning.planners.plan_case`; default
  ``improved-apf-rs``), under every rule set of
  :attr:`~apf_mujoco.planning.scenario.Tuning.rules` when the installed
  :class:`~apf_mujoco.planning.scenario.Tuning` has that field (labels
  ``improved-apf-rs/ours``, ``improved-apf-rs/paper``), else under its one
  rule set (label ``improved-apf-rs``);
* with OMPL's RRTConnect and RRT*, each followed by ``simplifyMax``
  (:func:`~apf_mujoco.bench.peers.plan_ompl`; labels ``RRTConnect+simplify``,
  ``RRTstar+simplify``), keeping the RS margin ``D0`` as ``reproduce`` does --
  or, where start and goal are connected only through passages narrower than
  that, the largest of ``D0/2``, ``D0/4``, ``0`` that connects them (recorded
  as ``ompl_clearance_m``). RRTConnect runs until its first solution (capped
  by ``ompl_time_limit``), RRT* for the whole ``ompl_time_limit``. Without the
  OMPL bindings the peers are reported as unavailable.

Every path found is checked independently of the planners' own kernels
(:func:`path_clearance`: shapely distances from the path to each box and
disc, minus the robot radius, and to the border); a path that comes closer
than ``-1e-6`` (a collision), or that does not run from the start to the goal,
counts as a failure (``reason`` ``collision`` / ``bad_path``).

The optimum is the shortest collision-free path of the robot centre on the
free-space polygon of the world view (:meth:`WorldView.free_space`, arcs as
inscribed polygons, so its length is a lower bound of the true optimum within
0.1 %, as in :mod:`apf_mujoco.bench.shortest_path`). ``optimum="visibility"``
(default) computes it with :func:`visibility_shortest_path` (A* over the
tangent visibility graph, built lazily; given the shortest path any planner
found as an upper bound). ``"exact"`` uses
:func:`~apf_mujoco.bench.shortest_path.bounded_shortest_path`
(``extremitypathfinder``): the same lengths where it finishes, but it builds
the visibility graph of every polygon vertex, which we measured at 30-250 s
per 20 m world (after a 20 s compilation) and hours for a 20 m forest, so it
is for small worlds only. ``"none"`` skips the optimum. An optimum not found
within ``optimum_time_limit`` is skipped (``optimum_status`` ``timeout``), and
so are the ratios it would give -- never replaced by an estimate.

Output (:func:`run_family_benchmark`): one record per (family, size, seed,
case, planner), one per world, and a summary per (family, size, planner):
successes / solvable cases, mean and max length / optimal over the successes
that have an optimum, median and max plan time. :func:`family_markdown` is
that summary as a Markdown table. Command line::

    python -m apf_mujoco.bench.family_benchmark --out DIR [--families maze rooms]
        [--sizes 20 50] [--seeds 0 1] [--cases 3] [--planners improved-apf-rs]
        [--ompl-time-limit 1] [--workers 2]

writes ``DIR/families.json`` and ``DIR/families.md``. Worlds are independent
jobs run by a :class:`~concurrent.futures.ProcessPoolExecutor` (``workers=1``:
in this process) and gathered in order, so the results do not depend on
``workers`` -- except what is measured on a clock (plan times, RRT*, and
optima near their time limit).
"""

from __future__ import annotations

import argparse
import dataclasses
import heapq
import math
import os
import platform
import signal
import statistics
import sys
import time
import zlib
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from numba import njit
from shapely.geometry import Polygon
from shapely.geometry.polygon import orient

from apf_mujoco.bench._cli import Parser, int_at_least, parse_args
from apf_mujoco.bench.families import FAMILIES, MAX_SIZE, MIN_SIZE, family_scenario
from apf_mujoco.bench.shortest_path import ShortestPath
from apf_mujoco.output import OutputError, atomic_path, write_json
from apf_mujoco.planning.scenario import Box, Cylinder, Scenario, Tuning
from apf_mujoco.planning.world import CIRCLE_QUAD_SEGS, MERGES, WorldView

__all__ = [
    "COLLISION_TOLERANCE",
    "OMPL_LABELS",
    "OPTIMUM_METHODS",
    "FamilyBenchConfig",
    "build_parser",
    "family_markdown",
    "main",
    "path_clearance",
    "rule_sets",
    "run_family_benchmark",
    "summarize",
    "visibility_shortest_path",
]

#: A path closer than this (m, C-space clearance) to an obstacle or the border collides.
COLLISION_TOLERANCE = 1e-6
#: A path must start and end within this distance (m) of the case's start and goal.
END_TOLERANCE = 1e-6
#: Labels of the OMPL peers in records and tables.
OMPL_LABELS: dict[str, str] = {"RRTConnect": "RRTConnect+simplify", "RRTstar": "RRTstar+simplify"}
#: How the optimum is computed (see the module documentation).
OPTIMUM_METHODS: tuple[str, ...] = ("visibility", "exact", "none")


# --------------------------------------------------------------------- configuration


@dataclass(frozen=True)
class FamilyBenchConfig:
    """What :func:`run_family_benchmark` runs. ``rules=None``: every rule set the
    installed :class:`Tuning` has (:func:`rule_sets`). ``family_options`` maps a
    family to options for :func:`family_scenario`."""

    families: tuple[str, ...] = FAMILIES
    sizes: tuple[float, ...] = (20.0,)
    seeds: tuple[int, ...] = (0, 1)
    cases: int = 3
    planners: tuple[str, ...] = ("improved-apf-rs",)
    rules: tuple[str, ...] | None = None
    ompl: bool = True
    ompl_planners: tuple[str, ...] = ("RRTConnect", "RRTstar")
    ompl_time_limit: float = 1.0
    optimum: str = "visibility"
    optimum_time_limit: float = 300.0
    workers: int = 1
    seed: int = 0
    #: Compile every planner's kernels (and load OMPL) before the first timed plan.
    warm_up: bool = True
    family_options: tuple[tuple[str, tuple[tuple[str, Any], ...]], ...] = ()

    def __post_init__(self) -> None:
        for name in ("families", "sizes", "seeds", "planners", "ompl_planners"):
            object.__setattr__(self, name, tuple(getattr(self, name)))
        if self.rules is not None:
            object.__setattr__(self, "rules", tuple(self.rules))
        if isinstance(self.family_options, Mapping):
            object.__setattr__(
                self,
                "family_options",
                tuple(
                    (f, tuple(sorted(dict(o).items())))
                    for f, o in sorted(self.family_options.items())
                ),
            )
        self.check()

    def check(self) -> None:
        """Raise ``ValueError`` naming the first bad field."""
        from apf_mujoco.bench.peers import PEER_PLANNERS
        from apf_mujoco.planning.planners import PLANNERS

        def bad(field: str, what: str) -> ValueError:
            return ValueError(f"{field}: {what}")

        if not self.families or any(f not in FAMILIES for f in self.families):
            raise bad("families", f"each one of {', '.join(FAMILIES)}, got {self.families!r}")
        if not self.sizes or not all(
            isinstance(s, (int, float)) and MIN_SIZE <= s <= MAX_SIZE for s in self.sizes
        ):
            raise bad("sizes", f"each in {MIN_SIZE:g}..{MAX_SIZE:g} m, got {self.sizes!r}")
        if not self.seeds or not all(isinstance(s, int) and s >= 0 for s in self.seeds):
            raise bad("seeds", f"integers >= 0, got {self.seeds!r}")
        if not (isinstance(self.cases, int) and self.cases >= 1):
            raise bad("cases", f"an integer >= 1, got {self.cases!r}")
        if any(p not in PLANNERS for p in self.planners):
            raise bad("planners", f"each one of {', '.join(PLANNERS)}, got {self.planners!r}")
        if self.rules is not None:
            known = rule_sets()
            if not self.rules or any(r not in known for r in self.rules):
                shown = ", ".join(known) if known[0] is not None else "none (no Tuning.rules)"
                raise bad("rules", f"each one of {shown}, got {self.rules!r}")
        if any(p not in PEER_PLANNERS for p in self.ompl_planners):
            raise bad("ompl_planners", f"each one of {', '.join(PEER_PLANNERS)}")
        if not (math.isfinite(self.ompl_time_limit) and self.ompl_time_limit > 0):
            raise bad("ompl_time_limit", f"a number > 0, got {self.ompl_time_limit!r}")
        if self.optimum not in OPTIMUM_METHODS:
            raise bad("optimum", f"one of {', '.join(OPTIMUM_METHODS)}, got {self.optimum!r}")
        if not (math.isfinite(self.optimum_time_limit) and self.optimum_time_limit > 0):
            raise bad("optimum_time_limit", f"a number > 0, got {self.optimum_time_limit!r}")
        if not (isinstance(self.workers, int) and self.workers >= 1):
            raise bad("workers", f"an integer >= 1, got {self.workers!r}")

    def options_of(self, family: str) -> dict[str, Any]:
        return dict(dict(self.family_options).get(family, ()))


def rule_sets() -> tuple[str | None, ...]:
    """The rule sets of ``Tuning.rules`` (``(None,)`` when Tuning has no such field)."""
    if "rules" not in {f.name for f in dataclasses.fields(Tuning)}:
        return (None,)
    from apf_mujoco.planning import scenario as scenario_module

    return tuple(getattr(scenario_module, "RULE_SETS", ("ours", "paper")))


def _as_config(config: FamilyBenchConfig | Mapping[str, Any] | None) -> FamilyBenchConfig:
    if config is None:
        return FamilyBenchConfig()
    if isinstance(config, FamilyBenchConfig):
        return config
    return FamilyBenchConfig(**dict(config))


# ------------------------------------------------------------------- path checking


def path_clearance(scenario: Scenario, path: np.ndarray) -> float:
    """Least C-space clearance (m) along the polyline ``path`` in the static world of
    ``scenario``, computed with shapely, independently of the planners' kernels:
    the distance from the path to each box polygon and each disc, less the robot
    radius, and to the border, less the robot radius. Negative: a collision.
    """
    pts = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    if not len(pts):
        return -math.inf
    r = float(scenario.robot.radius)
    W, H = (float(v) for v in scenario.world_size)
    border = float(
        np.min(np.concatenate((pts[:, 0] - r, W - r - pts[:, 0], pts[:, 1] - r, H - r - pts[:, 1])))
    )
    if not scenario.obstacles:
        return border
    line = shapely.LineString(pts) if len(pts) > 1 else shapely.Point(pts[0])
    geoms, extra, tree = _shapes(scenario.obstacles)
    best = border
    reach = max(0.0, best) + r + float(np.max(extra)) + 1e-9
    near = tree.query(line, predicate="dwithin", distance=reach)
    if len(near):
        d = shapely.distance(line, geoms[near]) - extra[near] - r
        best = min(best, float(np.min(d)))
    return best


@lru_cache(maxsize=4)
def _shapes(obstacles: tuple[Box | Cylinder, ...]) -> tuple[np.ndarray, np.ndarray, Any]:
    """Box polygons and disc centres, with what to subtract from a distance (the
    radius), and their STR tree."""
    geoms, extra = [], []
    for o in obstacles:
        if isinstance(o, Box):
            geoms.append(Polygon(o.corners()))
            extra.append(0.0)
        else:
            assert isinstance(o, Cylinder)
            geoms.append(shapely.Point(o.center))
            extra.append(float(o.radius))
    arr = np.array(geoms, dtype=object)
    return arr, np.array(extra, dtype=np.float64), shapely.STRtree(arr)


def judge_path(
    scenario: Scenario, start: Sequence[float], goal: Sequence[float], path: np.ndarray
) -> tuple[bool, str, float]:
    """``(ok, reason, clearance)`` of a path a planner reports as found."""
    pts = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    if len(pts) < 1 or not np.all(np.isfinite(pts)):
        return False, "bad_path", math.nan
    ends = (float(np.hypot(*(pts[0] - start))), float(np.hypot(*(pts[-1] - goal))))
    clear = path_clearance(scenario, pts)
    if clear < -COLLISION_TOLERANCE:
        return False, "collision", clear
    if max(ends) > END_TOLERANCE:
        return False, "bad_path", clear
    return True, "", clear


# ------------------------------------------------------------------------ optimum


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
    memo = world.memo("family_benchmark")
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
    V, P, N = _reflex_vertices(comp)
    vis = _visibility(world)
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
    if not math.isfinite(dist[goal_i]):
        return ShortestPath(math.inf, np.zeros((0, 2)))
    chain = [goal_i]
    while chain[-1] != n:
        chain.append(int(parent[chain[-1]]))
    return ShortestPath(float(dist[goal_i]), X[chain[::-1]].copy())


def _optimum(
    cfg: FamilyBenchConfig, world: WorldView, start: Any, goal: Any, upper: float | None
) -> tuple[float, str, float]:
    """``(length, status, ms)``: status ``ok``, ``timeout``, ``unreachable`` or ``skipped``."""
    if cfg.optimum == "none":
        return math.nan, "skipped", 0.0
    t0 = time.perf_counter()
    try:
        if cfg.optimum == "visibility":
            res = visibility_shortest_path(
                world, start, goal, upper=upper, time_limit=cfg.optimum_time_limit
            )
        else:
            from apf_mujoco.bench.shortest_path import bounded_shortest_path

            with _alarm(cfg.optimum_time_limit):
                res = bounded_shortest_path(world, start, goal, upper=upper)
    except TimeoutError:
        return math.nan, "timeout", (time.perf_counter() - t0) * 1e3
    ms = (time.perf_counter() - t0) * 1e3
    if not res.reachable:
        return math.nan, "unreachable", ms
    return res.length, "ok", ms


class _alarm:  # noqa: N801
    """Raise ``TimeoutError`` after ``seconds`` (SIGALRM; main thread, POSIX only)."""

    def __init__(self, seconds: float) -> None:
        self.seconds = seconds
        self.old: Any = None

    def __enter__(self) -> None:
        if not hasattr(signal, "setitimer"):
            return

        def fire(*_: Any) -> None:
            raise TimeoutError

        self.old = signal.signal(signal.SIGALRM, fire)
        signal.setitimer(signal.ITIMER_REAL, self.seconds)

    def __exit__(self, *exc: Any) -> None:
        if not hasattr(signal, "setitimer"):
            return
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, self.old)


# ------------------------------------------------------------------------- one world


def _seed(*parts: object) -> int:
    return zlib.crc32(repr(parts).encode()) & 0x7FFFFFFF


def _ompl_clearance(world: WorldView, start: Any, goal: Any, D0: float) -> float:
    """The largest of D0, D0/2, D0/4, 0 at which start and goal share a free component."""
    for c in (D0, D0 / 2.0, D0 / 4.0):
        free = world.free_space(c)
        parts = getattr(free, "geoms", [free])
        ps, pg = shapely.Point(start), shapely.Point(goal)
        if any(p.distance(ps) <= 1e-9 and p.distance(pg) <= 1e-9 for p in parts):
            return c
    return 0.0


def _labels(cfg: FamilyBenchConfig) -> list[tuple[str, str | None, str]]:
    """``(planner, rules, label)`` of our planners."""
    rules = cfg.rules if cfg.rules is not None else rule_sets()
    out = []
    for p in cfg.planners:
        for r in rules:
            out.append((p, r, p if r is None else f"{p}/{r}"))
    return out


def _world_job(cfg: FamilyBenchConfig, family: str, size: float, seed: int) -> dict[str, Any]:
    """Everything for one world: its record and one record per case and planner."""
    from apf_mujoco.planning.planners import plan_case

    t0 = time.perf_counter()
    scn = family_scenario(
        family, size=float(size), seed=int(seed), n_cases=cfg.cases, **cfg.options_of(family)
    )
    gen_ms = (time.perf_counter() - t0) * 1e3
    world = WorldView.from_shapes(scn.world_size, scn.robot.radius, scn.obstacles)
    t0 = time.perf_counter()
    # the free-space polygons of both rule sets' reachability checks and the optimum's, untimed
    for merge in MERGES:
        world.free_space(0.0, merge=merge)
    prep_ms = (time.perf_counter() - t0) * 1e3
    base = {"family": family, "size": float(size), "seed": int(seed), "world": scn.name}
    ompl = cfg.ompl and _ompl_ok()
    records: list[dict[str, Any]] = []
    cases: list[dict[str, Any]] = []
    variants = []
    for planner, rules, label in _labels(cfg):
        s = scn
        if rules is not None:
            s = dataclasses.replace(scn, tuning=dataclasses.replace(scn.tuning, rules=rules))
        variants.append((planner, rules, label, s))
    for case in scn.cases:
        start = np.asarray(case.start, dtype=np.float64)
        goal = np.asarray(case.goal, dtype=np.float64)
        solvable = bool(world.connected(start, goal))
        case_recs: list[dict[str, Any]] = []
        for planner, rules, label, s in variants:
            res = plan_case(s, case, planner, world=world)
            rec = _record(base, case.name, label, "ours", planner, rules, scn, start, goal)
            _judge(rec, scn, start, goal, bool(res.success), res.reason, res.path)
            rec["plan_time_ms"] = float(res.plan_time_ms)
            rec["wall_follows"] = int(res.wall_follows)
            case_recs.append(rec)
        if ompl:
            from apf_mujoco.bench.peers import plan_ompl

            c = _ompl_clearance(world, start, goal, scn.params.D0)
            for planner in cfg.ompl_planners:
                peer = plan_ompl(
                    world,
                    start,
                    goal,
                    planner=planner,
                    clearance=c,
                    time_limit=cfg.ompl_time_limit,
                    seed=_seed(cfg.seed, family, float(size), int(seed), case.name, planner),
                )
                rec = _record(
                    base, case.name, OMPL_LABELS[planner], "ompl", planner, None, scn, start, goal
                )
                reason = "" if peer.success else str(peer.status).lower().replace(" ", "_")
                _judge(rec, scn, start, goal, bool(peer.success), reason, peer.path)
                rec["plan_time_ms"] = float(peer.plan_time_ms)
                rec["ompl_clearance_m"] = c
                case_recs.append(rec)
        ok = [r["length_m"] for r in case_recs if r["success"]]
        opt, status, opt_ms = _optimum(cfg, world, start, goal, min(ok) if ok else None)
        for rec in case_recs:
            rec["optimal_m"] = opt
            rec["ratio"] = rec["length_m"] / opt if rec["success"] and opt > 0 else math.nan
        records.extend(case_recs)
        cases.append(
            {
                "case": case.name,
                "start": start.tolist(),
                "goal": goal.tolist(),
                "straight_m": float(np.hypot(*(goal - start))),
                "solvable": solvable,
                "optimal_m": opt,
                "optimum_status": status,
                "optimum_ms": opt_ms,
            }
        )
    world_rec = {
        **base,
        "obstacles": len(scn.obstacles),
        "generation_ms": gen_ms,
        "free_space_ms": prep_ms,
        "cases": cases,
    }
    return {"world": world_rec, "records": records}


def _record(
    base: dict[str, Any],
    case: str,
    label: str,
    kind: str,
    planner: str,
    rules: str | None,
    scn: Scenario,
    start: np.ndarray,
    goal: np.ndarray,
) -> dict[str, Any]:
    return {
        **base,
        "case": case,
        "planner": label,
        "kind": kind,
        "base_planner": planner,
        "rules": rules,
        "obstacles": len(scn.obstacles),
        "straight_m": float(np.hypot(*(goal - start))),
    }


def _judge(
    rec: dict[str, Any],
    scn: Scenario,
    start: np.ndarray,
    goal: np.ndarray,
    claimed: bool,
    reason: str,
    path: np.ndarray,
) -> None:
    """Fill success/reason/length/clearance of ``rec`` from what the planner returned."""
    rec["claimed_success"] = claimed
    rec["collided"] = False
    rec["min_clearance_m"] = math.nan
    rec["length_m"] = math.nan
    rec["success"] = False
    rec["reason"] = reason or "failed"
    if not claimed:
        return
    ok, why, clear = judge_path(scn, start, goal, path)
    rec["min_clearance_m"] = clear
    rec["collided"] = why == "collision"
    if not ok:
        rec["reason"] = why
        return
    pts = np.asarray(path, dtype=np.float64)
    rec["success"] = True
    rec["reason"] = ""
    rec["length_m"] = float(np.sum(np.hypot(*np.diff(pts, axis=0).T))) if len(pts) > 1 else 0.0


_OMPL: bool | None = None


def _ompl_ok() -> bool:
    global _OMPL
    if _OMPL is None:
        from apf_mujoco.bench.peers import ompl_available

        _OMPL = ompl_available()
    return _OMPL


def _warm_up() -> None:
    """Compile the kernels (and load OMPL) so that no timed plan pays for it."""
    from apf_mujoco.planning.planners import warm_up

    warm_up()
    world = WorldView.from_shapes((6.0, 6.0), 0.2, [Box((3.0, 3.0), (0.4, 2.0))])
    visibility_shortest_path(world, (1.0, 3.0), (5.0, 3.0))
    if _ompl_ok():
        from apf_mujoco.bench.peers import plan_ompl

        plan_ompl(world, (1.0, 3.0), (5.0, 3.0), clearance=0.2, seed=0)


def _worker_ignore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent stops the pool


def _worker_init() -> None:
    _worker_ignore_sigint()
    _warm_up()


def _run_job(args: tuple[FamilyBenchConfig, str, float, int]) -> dict[str, Any]:
    return _world_job(*args)


# ---------------------------------------------------------------------------- summary


def _median(xs: Sequence[float]) -> float:
    return float(statistics.median(xs)) if xs else math.nan


def summarize(records: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """One row per (family, size, planner), in the order they first appear."""
    groups: dict[tuple[str, float, str], list[Mapping[str, Any]]] = {}
    for rec in records:
        groups.setdefault((rec["family"], rec["size"], rec["planner"]), []).append(rec)
    rows = []
    for (family, size, planner), recs in groups.items():
        ok = [r for r in recs if r["success"]]
        ratios = [
            r["ratio"] for r in ok if r.get("ratio") is not None and math.isfinite(r["ratio"])
        ]
        times = [r["plan_time_ms"] for r in recs]
        rows.append(
            {
                "family": family,
                "size": size,
                "planner": planner,
                "kind": recs[0]["kind"],
                "cases": len(recs),
                "solvable": sum(1 for r in recs if r.get("solvable", True)),
                "successes": len(ok),
                "collisions": sum(1 for r in recs if r["collided"]),
                "ratios": len(ratios),
                "mean_ratio": float(np.mean(ratios)) if ratios else math.nan,
                "max_ratio": float(np.max(ratios)) if ratios else math.nan,
                "median_plan_ms": _median(times),
                "max_plan_ms": float(max(times)) if times else math.nan,
            }
        )
    return rows


def _fmt(v: float, spec: str) -> str:
    return "-" if v is None or not math.isfinite(v) else format(v, spec)


def family_markdown(data: Mapping[str, Any]) -> str:
    """The summary of :func:`run_family_benchmark` as a Markdown table (with notes)."""
    rows = data["summary"]
    lines = [
        "| family | size (m) | planner | success / solvable | length / optimal: mean | max "
        "| plan time (ms): median | max |",
        "|---|---:|---|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        ratio_note = "" if r["ratios"] == r["successes"] else f" ({r['ratios']} with optimum)"
        collided = f" ({r['collisions']} collided)" if r["collisions"] else ""
        lines.append(
            f"| {r['family']} | {r['size']:g} | {r['planner']} | {r['successes']} / "
            f"{r['solvable']}{collided}"
            f" | {_fmt(r['mean_ratio'], '.3f')}{ratio_note} | {_fmt(r['max_ratio'], '.3f')} "
            f"| {_fmt(r['median_plan_ms'], '.1f')} | {_fmt(r['max_plan_ms'], '.1f')} |"
        )
    meta = data.get("meta", {})
    notes = []
    if not meta.get("ompl_available", True):
        notes.append("OMPL peers: unavailable (the `ompl` bindings are not installed).")
    skipped = [
        f"{w['family']} {w['size']:g} m seed {w['seed']} {c['case']}: {c['optimum_status']}"
        for w in data.get("worlds", [])
        for c in w["cases"]
        if c["optimum_status"] != "ok"
    ]
    if skipped:
        notes.append("No optimum (ratios skipped): " + "; ".join(skipped) + ".")
    return "\n".join(lines) + ("\n\n" + "\n".join(notes) if notes else "") + "\n"


# ----------------------------------------------------------------------------- runner


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}"


def run_family_benchmark(
    config: FamilyBenchConfig | Mapping[str, Any] | None = None, *, progress: bool = False
) -> dict[str, Any]:
    """Run the benchmark of ``config`` (a :class:`FamilyBenchConfig` or its fields);
    ``{"config", "meta", "worlds", "records", "summary"}``."""
    cfg = _as_config(config)
    jobs = [(cfg, f, float(s), int(k)) for f in cfg.families for s in cfg.sizes for k in cfg.seeds]
    t0 = time.perf_counter()
    results: list[dict[str, Any]] = []
    if cfg.workers == 1 or len(jobs) == 1:
        if cfg.warm_up:
            _warm_up()
        for i, job in enumerate(jobs):
            results.append(_run_job(job))
            _progress(progress, i + 1, len(jobs), job, t0)
    else:
        init = _worker_init if cfg.warm_up else _worker_ignore_sigint
        with ProcessPoolExecutor(max_workers=cfg.workers, initializer=init) as pool:
            futures = [pool.submit(_run_job, job) for job in jobs]
            try:
                for i, (job, fut) in enumerate(zip(jobs, futures, strict=True)):
                    results.append(fut.result())
                    _progress(progress, i + 1, len(jobs), job, t0)
            except BaseException:
                pool.shutdown(wait=False, cancel_futures=True)
                raise
    records = [r for res in results for r in res["records"]]
    worlds = [res["world"] for res in results]
    solvable = {(w["family"], w["size"], w["seed"], c["case"]): c["solvable"] for w in worlds
                for c in w["cases"]}  # fmt: skip
    for r in records:
        r["solvable"] = solvable[(r["family"], r["size"], r["seed"], r["case"])]
    config_dict = dataclasses.asdict(cfg)
    config_dict["family_options"] = {f: dict(o) for f, o in cfg.family_options}
    return {
        "config": config_dict,
        "meta": {
            "machine": machine(),
            "ompl_available": _ompl_ok(),
            "rule_sets": [r for r in rule_sets() if r is not None],
            "wall_time_s": time.perf_counter() - t0,
        },
        "worlds": worlds,
        "records": records,
        "summary": summarize(records),
    }


def _progress(on: bool, done: int, total: int, job: tuple[Any, ...], t0: float) -> None:
    if on:
        _, family, size, seed = job
        print(
            f"[{done}/{total}] {family} {size:g} m seed {seed} ({time.perf_counter() - t0:.0f} s)",
            file=sys.stderr,
            flush=True,
        )


# ---------------------------------------------------------------------------- CLI


def _size(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        v = math.nan
    if not (math.isfinite(v) and MIN_SIZE <= v <= MAX_SIZE):
        raise argparse.ArgumentTypeError(f"expected a size in {MIN_SIZE:g}..{MAX_SIZE:g} m")
    return v


def _positive(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        v = math.nan
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}")
    return v


def build_parser(prog: str | None = None) -> argparse.ArgumentParser:
    from apf_mujoco.planning.planners import PLANNERS

    d = FamilyBenchConfig()
    ap = Parser(
        prog=prog or "python -m apf_mujoco.bench.family_benchmark",
        description="Benchmark planners (ours under each rule set, OMPL RRTConnect and RRT*) "
        "on seeded world families against the shortest path.",
    )
    ap.add_argument("--out", required=True, metavar="DIR", help="folder for families.json/.md")
    ap.add_argument(
        "--families", nargs="+", choices=FAMILIES, default=list(d.families), help="world families"
    )
    ap.add_argument("--sizes", nargs="+", type=_size, default=list(d.sizes), help="world sides, m")
    ap.add_argument(
        "--seeds", nargs="+", type=int_at_least(0), default=list(d.seeds), help="world seeds"
    )
    ap.add_argument("--cases", type=int_at_least(1), default=d.cases, help="cases per world")
    ap.add_argument(
        "--planners", nargs="+", choices=PLANNERS, default=list(d.planners), help="our planners"
    )
    ap.add_argument(
        "--rules",
        nargs="+",
        default=None,
        help="rule sets of our planners (default: every one Tuning has)",
    )
    ap.add_argument("--no-ompl", action="store_true", help="leave the OMPL peers out")
    ap.add_argument(
        "--ompl-time-limit",
        type=_positive,
        default=d.ompl_time_limit,
        help="s: the cap of RRTConnect, the budget of RRT*",
    )
    ap.add_argument(
        "--optimum",
        choices=OPTIMUM_METHODS,
        default=d.optimum,
        help="how the shortest path is computed (none: no ratios)",
    )
    ap.add_argument(
        "--optimum-time-limit", type=_positive, default=d.optimum_time_limit, help="s per case"
    )
    ap.add_argument("--workers", type=int_at_least(1), default=2, help="worker processes")
    ap.add_argument("--seed", type=int_at_least(0), default=d.seed, help="seed of the OMPL runs")
    ap.add_argument("--quiet", action="store_true", help="no progress lines")
    return ap


def main(argv: Sequence[str] | None = None, prog: str | None = None) -> int:
    """Command line: run, write ``families.json`` and ``families.md``, print the table."""
    ap = build_parser(prog)
    args = parse_args(ap, argv, prefix=f"error: {ap.prog}")
    if isinstance(args, int):
        return args
    out = Path(args.out)
    try:
        if out.exists() and not out.is_dir():
            raise OutputError(f"{out}: exists and is not a folder")
        cfg = FamilyBenchConfig(
            families=tuple(dict.fromkeys(args.families)),
            sizes=tuple(dict.fromkeys(args.sizes)),
            seeds=tuple(dict.fromkeys(args.seeds)),
            cases=args.cases,
            planners=tuple(dict.fromkeys(args.planners)),
            rules=None if args.rules is None else tuple(args.rules),
            ompl=not args.no_ompl,
            ompl_time_limit=args.ompl_time_limit,
            optimum=args.optimum,
            optimum_time_limit=args.optimum_time_limit,
            workers=args.workers,
            seed=args.seed,
        )
    except ValueError as err:
        print(f"error: {ap.prog}: {err}", file=sys.stderr)
        return 2
    try:
        data = run_family_benchmark(cfg, progress=not args.quiet)
    except KeyboardInterrupt:
        print(f"error: {ap.prog}: interrupted; no output written", file=sys.stderr)
        return 130
    text = family_markdown(data)
    try:
        out.mkdir(parents=True, exist_ok=True)
        write_json(out / "families.json", data)
        with atomic_path(out / "families.md", "Markdown") as tmp:
            tmp.write_text(
                f"# Planners on world families\n\n{data['meta']['machine']}; "
                f"{data['meta']['wall_time_s']:.0f} s\n\n{text}",
                encoding="utf-8",
            )
    except (OSError, OutputError) as err:
        print(f"error: {ap.prog}: {err}", file=sys.stderr)
        return 2
    print(text, end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
