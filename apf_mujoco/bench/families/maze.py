"""The ``maze`` family: a perfect maze filling the world, its outer wall the border.

A randomised depth-first search (the "recursive backtracker") on a square
cell grid; thin box walls, collinear wall pieces merged into one box. Options:
``corridor_width`` (default 4 robot diameters; the cells are stretched to fill
the world, so corridors are at least this wide), ``wall_thickness`` (0.15),
``loops`` (0.0: a fraction of the remaining inner walls knocked out, giving
several routes). Its free C-space is one component: never redrawn.
"""

from __future__ import annotations

import numpy as np

from apf_mujoco.bench.families.family import Common, Family
from apf_mujoco.bench.families.options import number
from apf_mujoco.bench.world_generation import GenerationError
from apf_mujoco.planning.scenario import Box, Obstacle

__all__ = ["FAMILY", "build"]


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


def build(
    rng: np.random.Generator,
    common: Common,
    corridor_width: float | None = None,
    wall_thickness: float = 0.15,
    loops: float = 0.0,
) -> tuple[list[Obstacle], np.ndarray]:
    """The maze's walls, and one candidate point per cell (jittered, shuffled)."""
    size, r = common.size, common.robot_radius
    t = number("wall_thickness", wall_thickness, 0.0, size / 4.0, lo_open=True)
    cw = 8.0 * r if corridor_width is None else corridor_width
    cw = number("corridor_width", cw, 2.0 * (r + common.margin), size / 2.0, lo_open=True)
    loops = number("loops", loops, 0.0, 1.0)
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


FAMILY = Family("maze", build, connected=True, obstacle_range=(10.0, 18.0))
