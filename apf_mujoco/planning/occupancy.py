"""Occupancy grids as few axis-aligned boxes (MuJoCo-free, numpy and numba only).

:func:`merge_cells` covers the occupied cells of a 2-D boolean grid exactly
with disjoint rectangles of cells; :func:`cells_to_boxes` turns them into
scenario :class:`~apf_mujoco.planning.scenario.Box` obstacles.

Grid convention (as in images and MovingAI maps): ``occupied[row, col]``,
row 0 is the **top** row of the map, column 0 the left one. The world's y axis
points up, so row ``r`` spans ``y`` from ``origin[1] + (rows - r - 1) * cell_size``
to ``origin[1] + (rows - r) * cell_size``, and column ``c`` spans ``x`` from
``origin[0] + c * cell_size`` to ``origin[0] + (c + 1) * cell_size``: the map's
lower-left corner is at ``origin``.

The cover is greedy, in one pass over the grid in reading order (compiled with
numba, linear in the number of cells): at the first occupied cell not yet
covered, take its maximal run of uncovered occupied cells to the right and
extend it downwards row by row while the row holds the whole run -- but stop
before a row where the extension would cut through a run of occupied cells
that goes on on both sides (so a wall under a perpendicular wall is taken
whole, not in two pieces). Both the grid and its transpose are covered and the
cover with fewer rectangles is kept. Measured against the exact minimum (an
integer program, on 40 x 40 grids) this cover was optimal on every maze-like
grid tried and within 0.1 % of it on random 30 % noise, where the classic
greedy without the stop (runs extended while they fit) needs 9 % and 1 % more
boxes; see ``README.md``, "Importing maps", for the figures and timings.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numba import njit

from apf_mujoco.planning.scenario import Box

__all__ = ["cells_to_boxes", "merge_cells", "rasterize"]

#: ``(row0, col0, n_rows, n_cols)``: a rectangle of cells, row 0 at the top.
CellRect = tuple[int, int, int, int]


@njit(cache=True)
def _grow(out: np.ndarray) -> np.ndarray:
    bigger = np.empty((2 * out.shape[0], 4), dtype=np.int64)
    bigger[: out.shape[0]] = out
    return bigger


@njit(cache=True)
def _cover(occ: np.ndarray, keep_runs: bool) -> np.ndarray:
    """Rectangles ``(row0, col0, n_rows, n_cols)`` covering the True cells of ``occ``.

    In reading order, at the first uncovered occupied cell: its maximal run of
    uncovered occupied cells to the right, extended downwards while the next
    row holds the whole run uncovered. With ``keep_runs`` the extension also
    stops before a row where it would cut through a run of uncovered occupied
    cells that goes on on both sides (a horizontal wall under a vertical one:
    the wall is then taken whole, instead of in two pieces).
    """
    rows, cols = occ.shape
    taken = np.zeros((rows, cols), dtype=np.bool_)
    out = np.empty((64, 4), dtype=np.int64)
    n = 0
    for r in range(rows):
        c = 0
        while c < cols:
            if not occ[r, c] or taken[r, c]:
                c += 1
                continue
            c1 = c
            while c1 < cols and occ[r, c1] and not taken[r, c1]:
                c1 += 1
            h = 1
            while r + h < rows:
                i = r + h
                full = True
                for k in range(c, c1):
                    if not occ[i, k] or taken[i, k]:
                        full = False
                        break
                if not full:
                    break
                if keep_runs:
                    left = c > 0 and occ[i, c - 1] and not taken[i, c - 1]
                    right = c1 < cols and occ[i, c1] and not taken[i, c1]
                    if left and right:
                        break
                h += 1
            for i in range(r, r + h):
                for k in range(c, c1):
                    taken[i, k] = True
            if n == out.shape[0]:
                out = _grow(out)
            out[n, 0], out[n, 1], out[n, 2], out[n, 3] = r, c, h, c1 - c
            n += 1
            c = c1
    return out[:n].copy()


def _as_grid(occupied: np.ndarray) -> np.ndarray:
    grid = np.asarray(occupied)
    if grid.ndim != 2:
        raise ValueError(f"occupied must be a 2-D array (rows, cols), got shape {grid.shape}")
    if grid.dtype != np.bool_:
        if not (np.issubdtype(grid.dtype, np.integer) or np.issubdtype(grid.dtype, np.bool_)):
            raise ValueError(f"occupied must be a boolean array, got dtype {grid.dtype}")
        grid = grid != 0
    return np.ascontiguousarray(grid)


def _to_tuples(rects: np.ndarray) -> list[CellRect]:
    return list(zip(*rects.T.tolist(), strict=True))


def merge_cells(occupied: np.ndarray) -> list[CellRect]:
    """Disjoint rectangles ``(row0, col0, n_rows, n_cols)`` covering exactly the
    True cells of the 2-D grid ``occupied`` (rows, cols), row 0 at the top.

    The greedy cover of this module's docstring, of the grid and of its
    transpose; the one with fewer rectangles is kept, in reading order of the
    rectangles' top-left cells. An empty or all-free grid gives ``[]``.
    """
    grid = _as_grid(occupied)
    if grid.size == 0 or not grid.any():
        return []
    rects = _cover(grid, True)
    flipped = _cover(np.ascontiguousarray(grid.T), True)
    if len(flipped) < len(rects):
        rects = flipped[:, [1, 0, 3, 2]]
        rects = rects[np.lexsort((rects[:, 1], rects[:, 0]))]
    return _to_tuples(rects)


def rasterize(rects: Sequence[CellRect], shape: tuple[int, int]) -> np.ndarray:
    """The grid of ``shape`` with the cells of ``rects`` set (how many rects hold each
    cell, as integers: 1 everywhere for a disjoint cover). For checks and figures."""
    grid = np.zeros(shape, dtype=np.int64)
    for r0, c0, nr, nc in rects:
        grid[r0 : r0 + nr, c0 : c0 + nc] += 1
    return grid


def cells_to_boxes(
    occupied: np.ndarray,
    cell_size: float,
    origin: tuple[float, float] = (0.0, 0.0),
) -> list[Box]:
    """The occupied cells of ``occupied`` as few axis-aligned boxes (yaw 0), in metres.

    ``cell_size`` is the side of one (square) cell in metres; row 0 is the top
    row of the map and the map's lower-left corner is at ``origin`` (see the
    module docstring). Each box edge is computed from its integer cell index, so
    boxes that touch share their edges exactly.
    """
    cs = float(cell_size)
    if not (math.isfinite(cs) and cs > 0.0):
        raise ValueError(f"cell_size must be a finite number > 0, got {cell_size!r}")
    ox, oy = (float(v) for v in origin)
    if not (math.isfinite(ox) and math.isfinite(oy)):
        raise ValueError(f"origin must be two finite numbers, got {origin!r}")
    grid = _as_grid(occupied)
    rows = grid.shape[0]
    boxes = []
    for r0, c0, nr, nc in merge_cells(grid):
        x0, x1 = ox + c0 * cs, ox + (c0 + nc) * cs
        y0, y1 = oy + (rows - r0 - nr) * cs, oy + (rows - r0) * cs
        boxes.append(Box(center=((x0 + x1) / 2.0, (y0 + y1) / 2.0), size=(x1 - x0, y1 - y0)))
    return boxes
