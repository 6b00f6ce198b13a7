"""Seeded world families: mazes, office floors, occupancy grids, forests, paper-like worlds.

:func:`family_scenario` builds one world of a family with ``n_cases`` hard cases
in it, deterministically from an integer seed (a :class:`numpy.random.Generator`),
through :func:`~apf_mujoco.planning.scenario.scenario_from_dict`, so the result
satisfies every validity rule of ``SCENARIO.md``. Worlds are square, ``size`` m
on a side (meant for 20-100 m; anything from :data:`MIN_SIZE` to
:data:`MAX_SIZE` is accepted).

Every case is **solvable by construction**: its start and goal keep a C-space
clearance of at least ``margin`` (default 0.2 m, the RS margin ``D0``) from every
obstacle and the border, they are at least ``separation`` x ``size`` apart
(default half the side, so the cases are hard), and they lie in the same
connected component of free C-space -- chosen from the components of
:meth:`WorldView.free_space` and confirmed with :meth:`WorldView.connected` in
the final world. A world in which no such cases are found (possible only for the
random families ``grid`` and ``paper_like``) is redrawn, at most ``max_tries``
times, then :class:`GenerationError` is raised.

Families and their options (``family_options``; all lengths in metres):

``maze``        a perfect maze (randomised depth-first search, the "recursive
                backtracker", on a square cell grid) filling the world, its
                outer wall the world border; thin box walls, collinear wall
                pieces merged into one box. ``corridor_width`` (default 4 robot
                diameters; the cells are stretched to fill the world, so
                corridors are at least this wide), ``wall_thickness`` (0.15),
                ``loops`` (0.0: a fraction of the remaining inner walls knocked
                out, giving several routes).
``rooms``       an office floor: a grid of square rooms (``room_size``, 5.0,
                stretched to fill the world) separated by thin walls
                (``wall_thickness``, 0.15); every wall between two rooms has a
                door (``door_width``, default 3 robot diameters) at a random
                place; up to ``furniture`` (2) boxes per room, kept at least
                ``2 (robot_radius + margin) + 0.2`` from the walls, so they never
                block a door nor cut a room in two.
``grid``        a random occupancy grid of ``cell_size`` (0.5) cells, each
                blocked with probability ``density`` (0.2; 0-0.5 accepted,
                0.1-0.3 meant), centred in the world; blocked cells are merged
                into few boxes (:func:`apf_mujoco.planning.occupancy.cells_to_boxes`).
``forest``      cylinders of radii drawn from ``radius`` ((0.1, 0.5)), ``density``
                trees per 100 m^2 (10), dart-throwing with a spatial hash: every
                two trees, and every tree and the border, are at least
                ``min_gap`` apart (default ``2 (robot_radius + margin)``, which
                must exceed the robot's diameter), so the forest is passable
                everywhere (free C-space is one component).
``paper_like``  the sparse world of the paper (``apf_mujoco/scenarios/paper_like.yaml``)
                scaled to the size: ``density`` obstacles per 100 m^2 (3.0, as
                the 12 obstacles of the 20 m world), boxes with sides in
                :data:`~apf_mujoco.bench.random_worlds.BOX_SIDE` at random yaw
                and cylinders with radii in
                :data:`~apf_mujoco.bench.random_worlds.CYLINDER_RADIUS`, half
                each, plus ``u_traps`` U-shaped traps (default one per 400 m^2).

Options every family takes: ``margin`` (0.2), ``separation`` (0.5), ``max_tries``
(20), ``knowledge`` (``"known"``) of the cases, and ``movers`` (0): moving
cylinders (radius :data:`MOVER_RADIUS`, :data:`MOVER_SPEED` m/s, back and forth)
that cross the cases' ways -- the shortest way of case ``i % cases`` -- at a
random point of its middle half, across it from wall to wall: across the
corridor, the door or the gap between trees that the way takes there. They are
drawn from their own random stream, so ``movers`` never changes the static
world or the cases.

Obstacle counts with the default options, measured on seeds 0-2 at 20 / 50 /
100 m (:data:`OBSTACLE_RANGES` gives the documented range per 100 m^2): maze
46-53 / 364-387 / 1542-1597, rooms 43-50 / 276-295 / 1179-1210, grid 219-248 /
1381-1414 / 5595-5679 (density 0.2; 0.3 gives about 7400 at 100 m), forest 80 /
500 / 2000 (``density=50, radius=(0.1, 0.3), min_gap=0.5``: 5000 at 100 m),
paper_like 15 / 93 / 375. Generation, case placement and its connectivity
check included, takes well under a second at 20 m and 0.2-3.5 s at 100 m (grid
the slowest: the free-space polygons of 5600 boxes).

:func:`main` writes one world with
:func:`~apf_mujoco.bench.scenario_writer.write_scenario`::

    python -m apf_mujoco.bench.families --family maze --size 20 --seed 1 --out maze.yaml
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import shapely
import yaml
from shapely.geometry import MultiPolygon

from apf_mujoco.bench._cli import Parser, int_at_least, parse_args
from apf_mujoco.bench.random_worlds import BOX_SIDE, CYLINDER_RADIUS, GenerationError
from apf_mujoco.bench.scenario_writer import SCENARIO_SUFFIXES, shape_to_dict, write_scenario
from apf_mujoco.output import OutputError, check_writable
from apf_mujoco.planning.scenario import (
    KNOWLEDGE_LEVELS,
    MAX_CASES,
    MAX_OBSTACLES,
    Box,
    Cylinder,
    Obstacle,
    Scenario,
    scenario_from_dict,
)
from apf_mujoco.planning.world import WorldView

__all__ = [
    "FAMILIES",
    "MAX_SIZE",
    "MIN_SIZE",
    "OBSTACLE_RANGES",
    "GenerationError",
    "build_parser",
    "expected_obstacles",
    "family_defaults",
    "family_scenario",
    "main",
]

#: The world families, in the order they are reported.
FAMILIES: tuple[str, ...] = ("maze", "rooms", "grid", "forest", "paper_like")
#: Accepted world sides (m); the families are meant for 20-100 m.
MIN_SIZE = 5.0
MAX_SIZE = 1000.0
#: Random candidate points per world drawn when looking for starts and goals.
_CANDIDATES = 4096

#: Documented obstacle counts with the default options: per family, ``(lo, hi)``
#: per 100 m^2 of world (a 20 m world is 4 x 100 m^2); :func:`expected_obstacles`
#: turns them into counts. Grid counts grow with ``density`` and shrink with
#: ``cell_size``; those of the other families follow their options too.
OBSTACLE_RANGES: dict[str, tuple[float, float]] = {
    "maze": (10.0, 18.0),
    "rooms": (8.0, 14.0),
    "grid": (45.0, 70.0),
    "forest": (19.0, 21.0),
    "paper_like": (3.0, 5.0),
}


def expected_obstacles(family: str, size: float) -> tuple[int, int]:
    """The documented ``(lo, hi)`` obstacle count of ``family`` at ``size`` (default options)."""
    lo, hi = OBSTACLE_RANGES[_check_family(family)]
    area = float(size) ** 2 / 100.0
    return math.floor(lo * area), math.ceil(hi * area) + 4


# ------------------------------------------------------------------- validation


def _check_family(family: object) -> str:
    if not isinstance(family, str) or family not in FAMILIES:
        raise GenerationError(f"family must be one of {', '.join(FAMILIES)}, got {family!r}")
    return family


def _number(name: str, value: object, lo: float, hi: float, *, lo_open: bool = False) -> float:
    """A finite real in [lo, hi] (or (lo, hi] with ``lo_open``); errors name ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise GenerationError(f"{name} must be a number, got {value!r}")
    v = float(value)
    ok = math.isfinite(v) and (v > lo if lo_open else v >= lo) and v <= hi
    if not ok:
        interval = f"{'(' if lo_open else '['}{lo:g}, {hi:g}]"
        raise GenerationError(f"{name} must be in {interval}, got {value!r}")
    return v


def _integer(name: str, value: object, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise GenerationError(f"{name} must be an integer, got {value!r}")
    if not lo <= int(value) <= hi:
        raise GenerationError(f"{name} must be an integer in [{lo}, {hi}], got {value!r}")
    return int(value)


def _pair(name: str, value: object, lo: float, hi: float) -> tuple[float, float]:
    """``(a, b)`` with lo < a <= b <= hi."""
    try:
        a, b = value  # type: ignore[misc]
    except (TypeError, ValueError):
        raise GenerationError(f"{name} must be a pair (lo, hi), got {value!r}") from None
    a_f = _number(f"{name}[0]", a, lo, hi, lo_open=True)
    b_f = _number(f"{name}[1]", b, lo, hi, lo_open=True)
    if b_f < a_f:
        raise GenerationError(f"{name} must satisfy lo <= hi, got {value!r}")
    return a_f, b_f


@dataclass(frozen=True)
class _Common:
    """What every family gets: the world and the case constraints."""

    size: float
    robot_radius: float
    margin: float
    separation: float
    max_tries: int
    knowledge: str


#: Options every family takes, with their defaults.
COMMON_OPTIONS: dict[str, object] = {
    "margin": 0.2,
    "separation": 0.5,
    "max_tries": 20,
    "knowledge": "known",
    "movers": 0,
}

#: ``movers``: radius (m) and speed (m/s) of the moving cylinders ...
MOVER_RADIUS = 0.25
MOVER_SPEED = 0.4
#: ... the longest stretch (m) either side of the way each patrols, and the most of them.
MOVER_REACH = 3.0
MAX_MOVERS = 20


# ------------------------------------------------------------------ case placement


def _components(world: WorldView) -> list[Any]:
    free = world.free_space(0.0)
    if free.is_empty:
        return []
    return list(free.geoms) if isinstance(free, MultiPolygon) else [free]


def _labels(points: np.ndarray, components: Sequence[Any]) -> np.ndarray:
    """Index of the free-space component holding each point (-1 for none)."""
    labels = np.full(len(points), -1, dtype=np.int64)
    if not len(points) or not components:
        return labels
    tree = shapely.STRtree(components)
    pi, ci = tree.query(shapely.points(points), predicate="within")
    labels[pi[::-1]] = ci[::-1]  # a point on two components' boundary: the first
    return labels


def _place_cases(
    rng: np.random.Generator,
    world: WorldView,
    candidates: np.ndarray,
    common: _Common,
    n_cases: int,
) -> list[tuple[np.ndarray, np.ndarray]] | None:
    """``n_cases`` (start, goal) pairs from ``candidates`` (in their order), or None.

    Start and goal keep ``margin`` clearance, are ``separation * size`` apart and
    share a component of free C-space; no point serves twice.
    """
    cand = candidates[world.clearances(candidates) >= common.margin]
    if len(cand) < 2:
        return None
    labels = _labels(cand, _components(world))
    free = labels >= 0
    sep = common.separation * common.size
    cases: list[tuple[np.ndarray, np.ndarray]] = []
    for si in range(len(cand)):
        if len(cases) == n_cases:
            break
        if not free[si]:
            continue
        start = cand[si]
        ok = free & (labels == labels[si]) & (np.hypot(*(cand - start).T) >= sep)
        ok[si] = False
        hits = np.flatnonzero(ok)
        if not len(hits):
            continue
        gi = int(hits[rng.integers(len(hits))])
        free[si] = free[gi] = False
        cases.append((start.copy(), cand[gi].copy()))
    if len(cases) < n_cases:
        return None
    for s, g in cases:  # the final word: the world view's own connectivity test
        if not world.connected(s, g):
            return None
    return cases


def _random_points(rng: np.random.Generator, size: float, r: float, n: int) -> np.ndarray:
    return rng.uniform(r, size - r, size=(n, 2))


# ----------------------------------------------------------------------------- maze


def _merge_runs(present: np.ndarray) -> list[tuple[int, int]]:
    """Runs ``(first, last)`` of consecutive True entries of a 1-D array."""
    runs = []
    start = None
    for k, v in enumerate(present):
        if v and start is None:
            start = k
        elif not v and start is not None:
            runs.append((start, k - 1))
            start = None
    if start is not None:
        runs.append((start, len(present) - 1))
    return runs


def _wall_boxes(
    vertical: np.ndarray, horizontal: np.ndarray, pitch: float, t: float, size: float
) -> list[Obstacle]:
    """Boxes of the inner walls of a cell grid, collinear pieces merged.

    ``vertical[i, j]``: the wall between cells (i, j) and (i + 1, j) (x index i,
    y index j), on the line x = (i + 1) pitch; ``horizontal[i, j]`` between (i, j)
    and (i, j + 1). Each merged wall runs ``t / 2`` past its ends, so walls meeting
    at a corner overlap (no gap) -- clipped to the world.
    """
    out: list[Obstacle] = []

    def span(a: int, b: int) -> tuple[float, float]:
        lo = max(0.0, a * pitch - t / 2.0)
        hi = min(size, (b + 1) * pitch + t / 2.0)
        return (lo + hi) / 2.0, hi - lo

    for i in range(vertical.shape[0]):
        x = (i + 1) * pitch
        for a, b in _merge_runs(vertical[i]):
            c, length = span(a, b)
            out.append(Box((x, c), (t, length), 0.0))
    for j in range(horizontal.shape[1]):
        y = (j + 1) * pitch
        for a, b in _merge_runs(horizontal[:, j]):
            c, length = span(a, b)
            out.append(Box((c, y), (length, t), 0.0))
    return out


def _perfect_maze(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Inner walls of a perfect ``n`` x ``n`` maze (randomised DFS, iterative)."""
    vertical = np.ones((n - 1, n), dtype=bool)
    horizontal = np.ones((n, n - 1), dtype=bool)
    visited = np.zeros((n, n), dtype=bool)
    i0, j0 = (int(v) for v in rng.integers(n, size=2))
    visited[i0, j0] = True
    stack = [(i0, j0)]
    steps = ((1, 0), (-1, 0), (0, 1), (0, -1))
    while stack:
        i, j = stack[-1]
        nbrs = [
            (i + di, j + dj)
            for di, dj in steps
            if 0 <= i + di < n and 0 <= j + dj < n and not visited[i + di, j + dj]
        ]
        if not nbrs:
            stack.pop()
            continue
        a, b = nbrs[int(rng.integers(len(nbrs)))]
        if a != i:
            vertical[min(a, i), j] = False
        else:
            horizontal[i, min(b, j)] = False
        visited[a, b] = True
        stack.append((a, b))
    return vertical, horizontal


def _maze(
    rng: np.random.Generator,
    common: _Common,
    corridor_width: float | None = None,
    wall_thickness: float = 0.15,
    loops: float = 0.0,
) -> tuple[list[Obstacle], np.ndarray]:
    size, r = common.size, common.robot_radius
    t = _number("wall_thickness", wall_thickness, 0.0, size / 4.0, lo_open=True)
    cw = 8.0 * r if corridor_width is None else corridor_width
    cw = _number("corridor_width", cw, 2.0 * (r + common.margin), size / 2.0, lo_open=True)
    loops = _number("loops", loops, 0.0, 1.0)
    n = int(size // (cw + t))
    if n < 2:
        raise GenerationError(
            f"corridor_width {cw:g} m with walls of {t:g} m leaves fewer than 2 cells "
            f"across the {size:g} m world; use a smaller corridor_width or a larger size"
        )
    pitch = size / n
    vertical, horizontal = _perfect_maze(rng, n)
    if loops > 0.0:
        vertical &= rng.random(vertical.shape) >= loops
        horizontal &= rng.random(horizontal.shape) >= loops
    obstacles = _wall_boxes(vertical, horizontal, pitch, t, size)
    centres = (np.arange(n) + 0.5) * pitch
    cells = np.array([(x, y) for x in centres for y in centres])
    jitter = rng.uniform(-0.25, 0.25, size=cells.shape) * (pitch - t - 2.0 * r)
    return obstacles, (cells + jitter)[rng.permutation(len(cells))]


# ---------------------------------------------------------------------------- rooms


def _rooms(
    rng: np.random.Generator,
    common: _Common,
    room_size: float = 5.0,
    door_width: float | None = None,
    wall_thickness: float = 0.15,
    furniture: int = 2,
) -> tuple[list[Obstacle], np.ndarray]:
    size, r, m = common.size, common.robot_radius, common.margin
    t = _number("wall_thickness", wall_thickness, 0.0, 1.0, lo_open=True)
    dw = 6.0 * r if door_width is None else door_width
    dw = _number("door_width", dw, 2.0 * (r + m), size, lo_open=True)
    room = _number("room_size", room_size, 0.0, size, lo_open=True)
    k_max = _integer("furniture", furniture, 0, 20)
    n = max(1, round(size / room))
    pitch = size / n
    post = max(t, 0.3)  # wall left beside each end of a door
    if n > 1 and pitch < dw + t + 2.0 * post:
        raise GenerationError(
            f"door_width {dw:g} m does not fit the walls of rooms {pitch:g} m wide; "
            "use a smaller door_width or a larger room_size"
        )
    obstacles: list[Obstacle] = []
    for k in range(1, n):
        line = k * pitch
        for vertical in (True, False):
            lo = t / 2.0 + post + dw / 2.0  # door centre within its segment
            doors = [
                a * pitch + float(rng.uniform(lo, pitch - lo)) for a in range(n)
            ]  # one door per room-to-room wall
            edges = [0.0]
            for d in doors:
                edges.extend((d - dw / 2.0, d + dw / 2.0))
            edges.append(size)
            for a, b in zip(edges[::2], edges[1::2], strict=True):
                c, length = (a + b) / 2.0, b - a
                if vertical:
                    obstacles.append(Box((line, c), (t, length), 0.0))
                else:
                    obstacles.append(Box((c, line), (length, t), 0.0))
    keep = 2.0 * (r + m) + 0.2  # free strip along every wall: doors stay connected
    for i in range(n):
        for j in range(n):
            x0, y0 = i * pitch + t / 2.0 + keep, j * pitch + t / 2.0 + keep
            inner = pitch - t - 2.0 * keep
            if inner <= 0.4 or k_max == 0:
                continue
            for _ in range(int(rng.integers(k_max + 1))):
                sx, sy = rng.uniform(0.4, min(1.6, inner), size=2)
                yaw = float(rng.uniform(-math.pi / 2, math.pi / 2))
                c, s = abs(math.cos(yaw)), abs(math.sin(yaw))
                hx, hy = (c * sx + s * sy) / 2.0, (s * sx + c * sy) / 2.0
                if 2.0 * hx > inner or 2.0 * hy > inner:
                    continue
                cx = x0 + float(rng.uniform(hx, inner - hx))
                cy = y0 + float(rng.uniform(hy, inner - hy))
                obstacles.append(Box((cx, cy), (float(sx), float(sy)), yaw))
    return obstacles, _random_points(rng, size, r, _CANDIDATES)


# ----------------------------------------------------------------------------- grid


def _cells_to_boxes(
    occupied: np.ndarray, cell_size: float, origin: tuple[float, float]
) -> list[Box]:
    from apf_mujoco.planning.occupancy import cells_to_boxes

    return list(cells_to_boxes(occupied, cell_size, origin=origin))


def _grid(
    rng: np.random.Generator,
    common: _Common,
    cell_size: float = 0.5,
    density: float = 0.2,
) -> tuple[list[Obstacle], np.ndarray]:
    size, r = common.size, common.robot_radius
    cell = _number("cell_size", cell_size, 0.0, size / 2.0, lo_open=True)
    density = _number("density", density, 0.0, 0.5)
    n = int(size // cell)
    if n * n > 4_000_000:
        raise GenerationError(
            f"cell_size {cell:g} m gives {n} x {n} cells in the {size:g} m world, "
            "more than 2000 x 2000; use a larger cell_size"
        )
    off = (size - n * cell) / 2.0
    occupied = rng.random((n, n)) < density
    boxes = _cells_to_boxes(occupied, cell, (off, off))
    return list(boxes), _random_points(rng, size, r, _CANDIDATES)


# --------------------------------------------------------------------------- forest


def _forest(
    rng: np.random.Generator,
    common: _Common,
    density: float = 20.0,
    radius: Sequence[float] = (0.1, 0.5),
    min_gap: float | None = None,
) -> tuple[list[Obstacle], np.ndarray]:
    size, r, m = common.size, common.robot_radius, common.margin
    density = _number("density", density, 0.0, 100.0)
    r_lo, r_hi = _pair("radius", radius, 0.0, size / 8.0)
    gap = 2.0 * (r + m) if min_gap is None else min_gap
    gap = _number("min_gap", gap, 2.0 * r, size / 4.0, lo_open=True)
    target = round(density * size * size / 100.0)
    if target > MAX_OBSTACLES:
        raise GenerationError(
            f"density {density:g} gives {target} trees, more than {MAX_OBSTACLES} "
            "(the most a scenario holds); use a lower density"
        )
    lo_c, hi_c = r_lo + gap, size - r_lo - gap
    if hi_c <= lo_c and target:
        raise GenerationError(f"radius {radius!r} with min_gap {gap:g} leaves no room for trees")
    reach = 2.0 * r_hi + gap  # farthest centre distance that can conflict
    cells = max(1, int(size // reach))
    hash_size = size / cells
    grid: dict[tuple[int, int], list[int]] = {}
    xs: list[float] = []
    ys: list[float] = []
    rs: list[float] = []
    attempts, budget = 0, 60 * target + 1000
    while len(rs) < target and attempts < budget:
        batch = 1024
        attempts += batch
        rad = rng.uniform(r_lo, r_hi, batch)
        px = rng.uniform(0.0, 1.0, batch)
        py = rng.uniform(0.0, 1.0, batch)
        for k in range(batch):
            rk = float(rad[k])
            lo, hi = rk + gap, size - rk - gap
            if hi <= lo:
                continue
            x = lo + float(px[k]) * (hi - lo)
            y = lo + float(py[k]) * (hi - lo)
            ci, cj = int(x // hash_size), int(y // hash_size)
            clash = False
            for a in (ci - 1, ci, ci + 1):
                for b in (cj - 1, cj, cj + 1):
                    for q in grid.get((a, b), ()):
                        need = rk + rs[q] + gap
                        dx, dy = x - xs[q], y - ys[q]
                        if dx * dx + dy * dy < need * need:
                            clash = True
                            break
                    if clash:
                        break
                if clash:
                    break
            if clash:
                continue
            grid.setdefault((ci, cj), []).append(len(rs))
            xs.append(x)
            ys.append(y)
            rs.append(rk)
            if len(rs) == target:
                break
    if len(rs) < target:
        raise GenerationError(
            f"only {len(rs)} of {target} trees fit with min_gap {gap:g} m and radius "
            f"{r_lo:g}-{r_hi:g} m (density {density:g}); use a lower density, smaller "
            "trees or a smaller min_gap"
        )
    trees: list[Obstacle] = [Cylinder((x, y), rr) for x, y, rr in zip(xs, ys, rs, strict=True)]
    return trees, _random_points(rng, size, r, _CANDIDATES)


# ----------------------------------------------------------------------- paper_like


def _u_trap(rng: np.random.Generator, center: np.ndarray) -> list[Obstacle]:
    """Three boxes: a U open to a random side (inside 2.4-3.6 m wide, 2.5-4 m deep)."""
    width = float(rng.uniform(2.4, 3.6))
    depth = float(rng.uniform(2.5, 4.0))
    t = 0.6
    yaw = float(rng.uniform(-math.pi, math.pi))
    c, s = math.cos(yaw), math.sin(yaw)
    # local frame: the opening faces +x; back wall at x = -depth / 2
    parts = (
        ((-depth / 2.0 - t / 2.0, 0.0), (t, width + 2.0 * t)),
        ((0.0, width / 2.0 + t / 2.0), (depth, t)),
        ((0.0, -width / 2.0 - t / 2.0), (depth, t)),
    )
    out: list[Obstacle] = []
    for (lx, ly), dims in parts:
        out.append(
            Box((float(center[0] + c * lx - s * ly), float(center[1] + s * lx + c * ly)), dims, yaw)
        )
    return out


def _paper_like(
    rng: np.random.Generator,
    common: _Common,
    density: float = 3.0,
    u_traps: int | None = None,
) -> tuple[list[Obstacle], np.ndarray]:
    size, r = common.size, common.robot_radius
    density = _number("density", density, 0.0, 50.0)
    area = size * size / 100.0
    traps = round(area / 4.0) if u_traps is None else u_traps
    traps = _integer("u_traps", traps, 0, MAX_OBSTACLES // 3)
    n = round(density * area)
    if n + 3 * traps > MAX_OBSTACLES:
        raise GenerationError(
            f"density {density:g} and u_traps {traps} give more than {MAX_OBSTACLES} obstacles"
        )
    out: list[Obstacle] = []
    for _ in range(traps):
        out.extend(_u_trap(rng, rng.uniform(3.0, size - 3.0, size=2)))
    for _ in range(n):
        center = (float(rng.uniform(0.0, size)), float(rng.uniform(0.0, size)))
        if rng.random() < 0.5:
            sides = rng.uniform(*BOX_SIDE, size=2)
            yaw = float(rng.uniform(-math.pi / 2, math.pi / 2))
            out.append(Box(center, (float(sides[0]), float(sides[1])), yaw))
        else:
            out.append(Cylinder(center, float(rng.uniform(*CYLINDER_RADIUS))))
    return out, _random_points(rng, size, r, _CANDIDATES)


# ----------------------------------------------------------------------- generator

_Builder = Callable[..., tuple[list[Obstacle], np.ndarray]]
_BUILDERS: dict[str, _Builder] = {
    "maze": _maze,
    "rooms": _rooms,
    "grid": _grid,
    "forest": _forest,
    "paper_like": _paper_like,
}
#: Families whose worlds are connected by construction: never redrawn.
_CONNECTED = frozenset({"maze", "rooms", "forest"})


def family_defaults(family: str) -> dict[str, object]:
    """The options ``family`` takes, with their defaults (common ones included;
    ``None`` means a default derived from the robot radius)."""
    import inspect

    sig = inspect.signature(_BUILDERS[_check_family(family)])
    own = {k: p.default for k, p in list(sig.parameters.items())[2:]}
    return {**own, **COMMON_OPTIONS}


def family_scenario(
    family: str,
    *,
    size: float = 20.0,
    seed: int = 0,
    n_cases: int = 5,
    robot_radius: float = 0.2,
    **family_options: Any,
) -> Scenario:
    """A ``size`` x ``size`` m world of ``family`` with ``n_cases`` solvable cases.

    The same arguments give the same scenario. See the module documentation for
    the families and their ``family_options``. Raises :class:`GenerationError`
    (a ``ValueError`` naming the argument) for bad arguments, or when no world
    with such cases was found in ``max_tries`` draws.
    """
    family = _check_family(family)
    size = _number("size", size, MIN_SIZE, MAX_SIZE)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise GenerationError(f"seed must be an integer >= 0, got {seed!r}")
    n_cases = _integer("n_cases", n_cases, 1, MAX_CASES)
    r = _number("robot_radius", robot_radius, 0.0, size / 8.0, lo_open=True)
    opts = dict(family_options)
    allowed = _allowed_options(family)
    unknown = sorted(k for k in opts if k not in allowed)
    if unknown:
        raise GenerationError(
            f"unknown option {unknown[0]!r} for family {family!r}; "
            f"options: {', '.join(sorted(allowed))}"
        )
    knowledge = opts.pop("knowledge", COMMON_OPTIONS["knowledge"])
    if knowledge not in KNOWLEDGE_LEVELS:
        raise GenerationError(
            f"knowledge must be one of {', '.join(KNOWLEDGE_LEVELS)}, got {knowledge!r}"
        )
    common = _Common(
        size=size,
        robot_radius=r,
        margin=_number("margin", opts.pop("margin", COMMON_OPTIONS["margin"]), 0.0, size / 4.0),
        separation=_number(
            "separation", opts.pop("separation", COMMON_OPTIONS["separation"]), 0.0, 1.0
        ),
        max_tries=_integer(
            "max_tries", opts.pop("max_tries", COMMON_OPTIONS["max_tries"]), 1, 1000
        ),
        knowledge=str(knowledge),
    )
    movers = _integer("movers", opts.pop("movers", COMMON_OPTIONS["movers"]), 0, MAX_MOVERS)
    rng = np.random.default_rng([int(seed), FAMILIES.index(family)])
    for _ in range(common.max_tries):
        obstacles, candidates = _BUILDERS[family](rng, common, **opts)
        if len(obstacles) > MAX_OBSTACLES:
            raise GenerationError(
                f"{family} world of {len(obstacles)} obstacles, more than {MAX_OBSTACLES} "
                "(the most a scenario holds); use a smaller size or other options"
            )
        world = WorldView.from_shapes((size, size), r, obstacles)
        cases = _place_cases(rng, world, candidates, common, n_cases)
        if cases is not None:
            mover_rng = np.random.default_rng([int(seed), FAMILIES.index(family), 1])
            moving = _movers(mover_rng, world, cases, movers)
            return _scenario(family, int(seed), common, obstacles, cases, family_options, moving)
        if family in _CONNECTED:
            break  # a redraw would not help: the constraints are too tight
    raise GenerationError(
        f"no {family} world with {n_cases} case(s) {common.separation:g} x size apart found "
        f"in {common.max_tries} tries (seed {seed}, {size:g} m); use fewer cases, a smaller "
        "separation or margin, or other options"
    )


def _allowed_options(family: str) -> set[str]:
    return set(family_defaults(family))


def _movers(
    rng: np.random.Generator,
    world: WorldView,
    cases: Sequence[tuple[np.ndarray, np.ndarray]],
    n: int,
) -> list[dict[str, Any]]:
    """``n`` moving cylinders across the cases' shortest ways (module doc), as
    scenario-file entries."""
    if n == 0:
        return []
    from apf_mujoco.planning.geodesic import geodesic_way
    from apf_mujoco.planning.scenario import Params, Tuning

    out: list[dict[str, Any]] = []
    R, r = MOVER_RADIUS, world.robot_radius
    for i in range(n):
        s, g = cases[i % len(cases)]
        way = geodesic_way(world, s, g, Params(), Tuning())
        if way is None:
            continue
        seg = np.hypot(*np.diff(way, axis=0).T)
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        for _ in range(20):  # a point of the middle half away from start and goal
            at = float(rng.uniform(0.25, 0.75)) * cum[-1]
            k = min(int(np.searchsorted(cum, at, side="right")) - 1, len(seg) - 1)
            tangent = (way[k + 1] - way[k]) / max(seg[k], 1e-12)
            p = way[k] + tangent * (at - cum[k])
            if min(np.hypot(*(p - s)), np.hypot(*(p - g))) > 2.0 * (R + r) + 0.5:
                break
        else:
            continue
        normal = np.array([-tangent[1], tangent[0]])
        ends = []
        for sign in (1.0, -1.0):
            d = 0.0  # out along the normal while the cylinder keeps 0.05 m off every wall
            while (
                d < MOVER_REACH and world.clearance(p + sign * (d + 0.05) * normal) > R - r + 0.05
            ):
                d += 0.05
            ends.append(p + sign * d * normal)
        a, b = ends
        if float(np.hypot(*(a - b))) < 0.1:
            continue
        keep = 2.0 * (R + r) + 0.3  # never across a start or a goal
        if any(_segment_distance(np.asarray(x), a, b) < keep for c in cases for x in c):
            continue
        out.append(
            {
                "type": "cylinder",
                "radius": R,
                "path": [[float(a[0]), float(a[1])], [float(b[0]), float(b[1])]],
                "speed": MOVER_SPEED,
                "loop": True,
            }
        )
    return out


def _segment_distance(x: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """Distance from ``x`` to the segment ``a``-``b``."""
    ab = b - a
    t = float(np.clip(np.dot(x - a, ab) / max(float(np.dot(ab, ab)), 1e-18), 0.0, 1.0))
    return float(np.hypot(*(a + t * ab - x)))


def _scenario(
    family: str,
    seed: int,
    common: _Common,
    obstacles: Sequence[Obstacle],
    cases: Sequence[tuple[np.ndarray, np.ndarray]],
    options: Mapping[str, Any],
    moving: Sequence[dict[str, Any]] = (),
) -> Scenario:
    size = common.size
    data = {
        "format": 1,
        "name": f"{family}-{size:g}m-seed{seed}",
        "world": {"size": [size, size]},
        "robot": {"radius": common.robot_radius},
        "obstacles": [shape_to_dict(o) for o in obstacles],
        **({"moving_obstacles": list(moving)} if moving else {}),
        "cases": [
            {
                "name": f"c{i + 1}",
                "start": [float(s[0]), float(s[1])],
                "goal": [float(g[0]), float(g[1])],
                "knowledge": common.knowledge,
            }
            for i, (s, g) in enumerate(cases)
        ],
    }
    shown = ", ".join(f"{k}={v!r}" for k, v in sorted(options.items()))
    source = f"<{family} seed {seed}, {size:g} m{', ' + shown if shown else ''}>"
    return scenario_from_dict(data, source=source)


# ---------------------------------------------------------------------------- CLI


def _option(text: str) -> tuple[str, object]:
    """``KEY=VALUE``; the value is read as YAML (``0.3``, ``[0.1, 0.4]``, ``null``)."""
    key, sep, value = text.partition("=")
    if not sep or not key.strip():
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    try:
        parsed = yaml.safe_load(value)
    except yaml.YAMLError:
        raise argparse.ArgumentTypeError(f"{key}: cannot read value {value!r}") from None
    if isinstance(parsed, list):
        parsed = tuple(parsed)
    return key.strip(), parsed


def _size(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        v = math.nan
    if not (math.isfinite(v) and MIN_SIZE <= v <= MAX_SIZE):
        raise argparse.ArgumentTypeError(
            f"expected a world side in {MIN_SIZE:g}..{MAX_SIZE:g} m, got {text!r}"
        )
    return v


def build_parser(prog: str | None = None) -> argparse.ArgumentParser:
    """The argument parser of :func:`main` (errors raise instead of exiting)."""
    ap = Parser(
        prog=prog or "python -m apf_mujoco.bench.families",
        description="Write a seeded world of a family (maze, rooms, grid, forest, paper_like) "
        "with solvable cases as a scenario file.",
    )
    ap.add_argument("--family", choices=FAMILIES, required=True, help="world family")
    ap.add_argument("--out", required=True, metavar="OUT.yaml", help="scenario file to write")
    ap.add_argument("--size", type=_size, default=20.0, help="world side in m (square world)")
    ap.add_argument("--seed", type=int_at_least(0), default=0, help="random seed")
    ap.add_argument(
        "--cases", type=int_at_least(1), default=5, help=f"number of cases, at most {MAX_CASES}"
    )
    ap.add_argument("--robot-radius", type=float, default=0.2, help="robot radius in m")
    ap.add_argument(
        "--option",
        "-o",
        type=_option,
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a family option (e.g. loops=0.1, density=0.3, radius=[0.1,0.3]); repeatable",
    )
    return ap


def write_family(
    out: str, family: str, *, size: float, seed: int, n_cases: int, name: str, **kw: Any
) -> int:
    """Generate and write one family world; 0, or 2 after printing one error line."""
    if Path(out).suffix.lower() not in SCENARIO_SUFFIXES:
        print(
            f"error: {name}: {out}: a scenario file ends in " + ", ".join(SCENARIO_SUFFIXES),
            file=sys.stderr,
        )
        return 2
    try:
        check_writable(out, "scenario")
        scn = family_scenario(family, size=size, seed=seed, n_cases=n_cases, **kw)
        header = f"{family} world: seed {seed}, size {size:g} x {size:g}, cases {n_cases}"
        path = write_scenario(scn, out, header=header)
    except (ValueError, OutputError) as err:  # GenerationError, ScenarioError
        print(f"error: {name}: {err}", file=sys.stderr)
        return 2
    print(f"wrote {path} ({len(scn.obstacles)} obstacles, {len(scn.cases)} case(s))")
    return 0


def main(argv: Sequence[str] | None = None, prog: str | None = None) -> int:
    """Command line: write one family world; 0 on success, 2 on bad arguments."""
    ap = build_parser(prog)
    args = parse_args(ap, argv, prefix=f"error: {ap.prog}")
    if isinstance(args, int):
        return args
    return write_family(
        args.out,
        args.family,
        size=args.size,
        seed=args.seed,
        n_cases=args.cases,
        name=ap.prog,
        robot_radius=args.robot_radius,
        **dict(args.option),
    )


if __name__ == "__main__":
    sys.exit(main())
