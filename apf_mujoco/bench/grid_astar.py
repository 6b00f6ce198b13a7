"""Grid A* on a known map: what a user of occupancy grids would plan with.

The peer of the map speed benchmark (:mod:`apf_mujoco.bench.map_speed`). The
map is rasterised once into a grid of ``cell`` m cells (:func:`cspace_free`: a
cell is free where the C-space clearance of its centre is >= 0, so the robot
is a point on the grid), then every query is one A* search on it with
`pyastar2d <https://github.com/hjweide/pyastar2d>`_ (H. Weideman's C++ A* on
a 2-D weight array, Python bindings; 8-connected here, every move costing the
weight of the cell it enters, and an L-infinity heuristic), and the cell path
is post-smoothed by line of sight on the exact geometry (:func:`los_smooth`).

What is compared with our planner (:func:`~apf_mujoco.planning.planners.plan`,
``improved-apf-rs``) is then: the time of a query (the search, plus the
smoothing) once the grid is built, the grid's build time (once per map, as our
:func:`~apf_mujoco.planning.planners.prepare`), and the lengths of the raw and
smoothed paths. The grid path is only checked at cell centres: a diagonal
move can cut the corner of an obstacle, so the smoothed path is checked again
on the true geometry by the benchmark. A passage narrower than a cell in
C-space may be closed on the grid (the cell's centre collides), and a start or
goal whose cell is blocked is moved to the nearest free cell (discretisation).

pyastar2d is an optional dependency (the ``bench`` extra; wheels for Linux
x86_64): it is imported inside the functions that need it, and
:func:`grid_astar_available` says whether it is there. Run this module to plan
one case of a family world and print the figures::

    python -m apf_mujoco.bench.grid_astar [--family maze] [--size 20] [--seed 0] [--cell 0.05]
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from apf_mujoco.extras import require
from apf_mujoco.planning.geometry import polyline_length
from apf_mujoco.planning.world import WorldView

__all__ = [
    "GridPath",
    "astar_weights",
    "cspace_free",
    "grid_astar",
    "grid_astar_available",
    "los_smooth",
    "main",
]


def grid_astar_available() -> bool:
    """Whether pyastar2d can be imported."""
    try:
        import pyastar2d  # noqa: F401
    except ImportError:
        return False
    return True


def cspace_free(world: WorldView, cell: float) -> np.ndarray:
    """Free cells of a ``cell`` m grid over ``world``, as a bool array (ny, nx):
    rows are y (``j``), columns x (``i``); cell ``(j, i)`` is free where the
    C-space clearance of its centre ``((i + 0.5) cell, (j + 0.5) cell)`` is >= 0.
    Computed by the package's compiled kernel (capped at 0: only obstacles
    within a robot radius and a cell of a centre are looked at)."""
    h = float(cell)
    if not (math.isfinite(h) and h > 0.0):
        raise ValueError(f"cell must be a number > 0, got {cell!r}")
    from apf_mujoco.planning.geodesic import cell_clearances

    return cell_clearances(world, h, 0.0) >= 0.0


def astar_weights(free: np.ndarray) -> np.ndarray:
    """pyastar2d's weights of a free mask: float32 1 where free, inf where blocked
    (built once per grid; :func:`grid_astar` builds them when not given)."""
    w = np.full(free.shape, np.inf, dtype=np.float32)
    w[free] = 1.0
    return w


@dataclass(frozen=True)
class GridPath:
    """A grid A* path: ``path`` (n, 2) in metres, from the exact start to the exact
    goal through the centres of the cells found (empty when ``found`` is False),
    ``length`` its length (m; ``inf`` when not found), ``query_ms`` the wall time
    of the query (the cells of start and goal, the search, the conversion)."""

    path: np.ndarray
    length: float
    query_ms: float
    found: bool


def _cell_of(free: np.ndarray, h: float, p: np.ndarray) -> tuple[int, int] | None:
    """``(j, i)`` of the cell containing ``p``, or of the free cell whose centre is
    nearest to ``p`` when that one is blocked; ``None`` when no cell is free."""
    ny, nx = free.shape
    i = min(max(int(p[0] // h), 0), nx - 1)
    j = min(max(int(p[1] // h), 0), ny - 1)
    if free[j, i]:
        return j, i
    reach = 0
    # the first ring of cells (Chebyshev distance) holding a free cell ...
    while True:
        reach += 1
        if reach > max(nx, ny):
            return None
        win = free[max(j - reach, 0) : j + reach + 1, max(i - reach, 0) : i + reach + 1]
        if win.any():
            break
    # ... and the nearest free centre within sqrt(2) times that
    reach = math.ceil(reach * math.sqrt(2.0)) + 1
    j0, i0 = max(j - reach, 0), max(i - reach, 0)
    win = free[j0 : j + reach + 1, i0 : i + reach + 1]
    jj, ii = np.nonzero(win)
    d = np.hypot((ii + i0 + 0.5) * h - p[0], (jj + j0 + 0.5) * h - p[1])
    k = int(np.argmin(d))
    return int(jj[k] + j0), int(ii[k] + i0)


def grid_astar(
    world: WorldView,
    free: np.ndarray,
    cell: float,
    start: Sequence[float],
    goal: Sequence[float],
    *,
    weights: np.ndarray | None = None,
) -> GridPath:
    """A* (pyastar2d, 8-connected) on the ``cell`` m grid ``free`` of ``world``
    (:func:`cspace_free`) from the cell of ``start`` to that of ``goal`` (or the
    nearest free cells when those are blocked). ``weights``: the grid's
    :func:`astar_weights`, when already built (else built here, in the query's
    time)."""
    pyastar2d = require("pyastar2d", "bench", "the grid A* peer")
    h = float(cell)
    W, H = world.size
    if free.shape != (math.ceil(H / h), math.ceil(W / h)):
        raise ValueError(f"free: a grid of {free.shape} cells is not the {h:g} m grid of {W}x{H}")
    s = np.asarray(start, dtype=np.float64)
    g = np.asarray(goal, dtype=np.float64)
    t0 = time.perf_counter()
    if weights is None:
        weights = astar_weights(free)
    a, b = _cell_of(free, h, s), _cell_of(free, h, g)
    cells = None
    if a is not None and b is not None:
        cells = pyastar2d.astar_path(weights, a, b, allow_diagonal=True)
    if cells is None:
        ms = (time.perf_counter() - t0) * 1e3
        return GridPath(np.zeros((0, 2)), math.inf, ms, False)
    pts = np.empty((len(cells) + 2, 2))
    pts[0] = s
    pts[1:-1, 0] = (cells[:, 1] + 0.5) * h
    pts[1:-1, 1] = (cells[:, 0] + 0.5) * h
    pts[-1] = g
    ms = (time.perf_counter() - t0) * 1e3
    return GridPath(pts, polyline_length(pts), ms, True)


def _in_sight(world: WorldView, a: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """Whether each segment ``a``-``targets[k]`` keeps a C-space clearance >= 0
    (the compiled segment clearance, all segments in one call)."""
    star = np.empty((2 * len(targets), 2))
    star[0::2] = a
    star[1::2] = targets
    return world.path_clearances(star)[0::2] >= 0.0


def los_smooth(
    world: WorldView, path: np.ndarray, *, exhaustive: bool = False
) -> tuple[np.ndarray, float]:
    """Greedy line-of-sight post-smoothing of ``path``: ``(smoothed, ms)``.

    From the current point the path jumps to the farthest later point in sight
    (segment clearance >= 0, :meth:`WorldView.segment_clearance`), and goes on
    from there; when no later point but the next is in sight it keeps the next
    (so the result is a subsequence of ``path``, never longer, and only as valid
    as the segments it keeps). The later points are scanned forward in chunks
    of doubling size, and the scan stops at the first point out of sight: the
    classic string pulling, a few segment checks per point of ``path``.
    ``exhaustive=True`` checks every later point instead (the farthest in sight
    even beyond a point out of sight): the same or fewer vertices, but a segment
    check per later point at every vertex, which is seconds to minutes on the
    grid paths of a 100-200 m map.
    """
    pts = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    t0 = time.perf_counter()
    n = len(pts)
    if n < 3:
        return pts.copy(), (time.perf_counter() - t0) * 1e3
    keep = [0]
    i = 0
    while i < n - 1:
        if exhaustive:
            seen = np.flatnonzero(_in_sight(world, pts[i], pts[i + 1 :]))
            j = i + 1 + int(seen[-1]) if len(seen) else i + 1
        else:
            j = i + 1
            lo, size = i + 1, 16
            while lo < n:
                hi = min(n, lo + size)
                out = np.flatnonzero(~_in_sight(world, pts[i], pts[lo:hi]))
                if len(out):
                    j = max(j, lo + int(out[0]) - 1)
                    break
                j = hi - 1
                lo, size = hi, 2 * size
        keep.append(j)
        i = j
    return pts[keep].copy(), (time.perf_counter() - t0) * 1e3


# ------------------------------------------------------------------------------ demo


def main(argv: Sequence[str] | None = None) -> int:
    """Plan one case of a family world with grid A* and ours; print the figures."""
    from apf_mujoco.bench.families import FAMILIES, family_scenario
    from apf_mujoco.bench.family_benchmark import path_clearance
    from apf_mujoco.planning.planners import plan, prepare, warm_up

    ap = argparse.ArgumentParser(description="Grid A* (pyastar2d) on one family world.")
    ap.add_argument("--family", choices=FAMILIES, default="maze")
    ap.add_argument("--size", type=float, default=20.0, help="world side (m)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--cell", type=float, default=0.05, help="grid cell (m)")
    args = ap.parse_args(argv)
    if not grid_astar_available():
        print("pyastar2d is not installed (pip install 'apf-mujoco[bench]')", file=sys.stderr)
        return 1
    warm_up()  # the compiled kernels, loaded before anything is timed
    scn = family_scenario(args.family, size=args.size, seed=args.seed, n_cases=1)
    case = scn.cases[0]
    world = WorldView.from_shapes(scn.world_size, scn.robot.radius, scn.obstacles)
    print(f"{scn.name}: {len(scn.obstacles)} obstacles, {args.size:g} m, case {case.name}")
    print(f"  start {tuple(case.start)}  goal {tuple(case.goal)}")

    t0 = time.perf_counter()
    free = cspace_free(world, args.cell)
    weights = astar_weights(free)
    build_ms = (time.perf_counter() - t0) * 1e3
    print(
        f"grid A*: {free.shape[1]} x {free.shape[0]} cells of {args.cell:g} m "
        f"({100.0 * free.mean():.0f} % free), built in {build_ms:.1f} ms"
    )
    res = grid_astar(world, free, args.cell, case.start, case.goal, weights=weights)
    if not res.found:
        print(f"  no path ({res.query_ms:.1f} ms)")
    else:
        smooth, smooth_ms = los_smooth(world, res.path)
        clear = path_clearance(scn, smooth)
        verdict = "valid" if clear >= -1e-6 else "COLLIDES"
        print(
            f"  raw path:      {len(res.path):6d} points, {res.length:8.2f} m, "
            f"{res.query_ms:.1f} ms"
        )
        print(
            f"  smoothed path: {len(smooth):6d} points, {polyline_length(smooth):8.2f} m, "
            f"{smooth_ms:.1f} ms, clearance {clear:+.3f} m ({verdict})"
        )

    prep_ms = prepare(world, scn.params, scn.tuning)
    ours = plan(world, case.start, case.goal, scn.params, "improved-apf-rs", scn.tuning)
    status = "ok" if ours.success else ours.reason
    print(f"ours (improved-apf-rs): prepared in {prep_ms:.1f} ms")
    print(
        f"  path:          {len(ours.path):6d} points, {ours.path_length:8.2f} m, "
        f"{ours.plan_time_ms:.1f} ms ({status})"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
