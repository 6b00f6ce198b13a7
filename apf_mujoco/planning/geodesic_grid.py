"""The grid of the geodesic search: cell clearances, the 16 moves and their cost.

The geodesic (:mod:`apf_mujoco.planning.geodesic`) is measured on a grid of
cell size ``h`` over the world: the C-space clearance of every cell centre
(:func:`clearance_grid`, capped at ``D0`` and padded so that no move needs a
bounds check), and moves to 16 neighbours, which keep the metric within 3 % of
Euclidean. A move costs its length times the mean :func:`_cost_factor` of its
two cells; a diagonal or knight's move needs the cells it passes through free
as well. :func:`_near_cells` joins a point off the grid to the cells it sees.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from apf_mujoco.planning.clearance import segment_clearance_below
from apf_mujoco.planning.scenario import Tuning
from apf_mujoco.planning.shape_features import _box_feature
from apf_mujoco.planning.world import WorldView

#: The padding of the search grid (a knight's move reaches 2 cells out): no bounds checks.
_PAD = 2

#: The 16 moves of the grid search: (di, dj), and the two cells a knight's move
#: passes through (which must be free too).
_MOVES = np.array(
    [
        (1, 0),
        (-1, 0),
        (0, 1),
        (0, -1),
        (1, 1),
        (1, -1),
        (-1, 1),
        (-1, -1),
        (2, 1),
        (2, -1),
        (-2, 1),
        (-2, -1),
        (1, 2),
        (1, -2),
        (-1, 2),
        (-1, -2),
    ],
    dtype=np.int64,
)


@njit(cache=True)
def _clearance_grid(boxes, circles, W, H, r, h, nx, ny, cap, pad):
    """C-space clearance of every cell centre, capped at ``cap`` (only obstacles
    within ``cap`` of a cell are looked at: time in proportion to their area),
    in a grid padded by ``pad`` cells of clearance ``-inf`` on every side.
    Sensed points (rangefinder hits) come as circles of radius 0."""
    clr = np.full((ny + 2 * pad, nx + 2 * pad), -np.inf)
    for j in range(ny):
        y = (j + 0.5) * h
        for i in range(nx):
            x = (i + 0.5) * h
            clr[j + pad, i + pad] = min(min(min(x, W - x), min(y, H - y)) - r, cap)
    reach = cap + r + h
    for b in range(boxes.shape[0]):
        c = abs(boxes[b, 4])
        s = abs(boxes[b, 5])
        ex = c * boxes[b, 2] + s * boxes[b, 3] + reach
        ey = s * boxes[b, 2] + c * boxes[b, 3] + reach
        i0 = max(0, int((boxes[b, 0] - ex) // h))
        i1 = min(nx - 1, int((boxes[b, 0] + ex) // h))
        j0 = max(0, int((boxes[b, 1] - ey) // h))
        j1 = min(ny - 1, int((boxes[b, 1] + ey) // h))
        for j in range(j0, j1 + 1):
            y = (j + 0.5) * h
            for i in range(i0, i1 + 1):
                d, _, _, _ = _box_feature((i + 0.5) * h, y, boxes[b])
                if d - r < clr[j + pad, i + pad]:
                    clr[j + pad, i + pad] = d - r
    for k in range(circles.shape[0]):
        cx = circles[k, 0]
        cy = circles[k, 1]
        R = circles[k, 2]
        e = R + reach
        i0 = max(0, int((cx - e) // h))
        i1 = min(nx - 1, int((cx + e) // h))
        j0 = max(0, int((cy - e) // h))
        j1 = min(ny - 1, int((cy + e) // h))
        for j in range(j0, j1 + 1):
            y = (j + 0.5) * h
            for i in range(i0, i1 + 1):
                x = (i + 0.5) * h
                d = math.sqrt((x - cx) ** 2 + (y - cy) ** 2) - R - r
                if d < clr[j + pad, i + pad]:
                    clr[j + pad, i + pad] = d
    return clr


def _move_tables(W: int, h: float, moves: np.ndarray):
    """Flat offsets of the moves in a padded grid ``W`` cells wide, of the two
    cells each passes through, and half their lengths (m)."""
    di, dj = moves[:, 0], moves[:, 1]
    delta = dj * W + di
    si, sj = np.sign(di), np.sign(dj)
    diag = (np.abs(di) == 1) & (np.abs(dj) == 1)
    knight_i = np.abs(di) == 2
    knight_j = np.abs(dj) == 2
    via1 = np.where(diag, di, np.where(knight_i, si, np.where(knight_j, sj * W, 0)))
    via2 = np.where(
        diag, dj * W, np.where(knight_i, si + dj * W, np.where(knight_j, sj * W + di, 0))
    )
    length = 0.5 * h * np.hypot(di, dj)
    return (
        delta.astype(np.int64),
        via1.astype(np.int64),
        via2.astype(np.int64),
        length.astype(np.float64),
    )


@njit(cache=True, inline="always")
def _cost_factor(c, D0, cost):
    """The cost factor of a cell of clearance ``c``: ``1 + cost * (D0 - c) / D0``
    below ``D0`` (at most ``1 + cost``), else 1."""
    if c >= D0:
        return 1.0
    return 1.0 + cost * min((D0 - c) / D0, 1.0)


@njit(cache=True, inline="always")
def _move_cost(clr, margin, D0, cost, c, cc, via1, via2, length, fc):
    """The cost of the move ``c -> cc`` (through ``c + via1`` and ``c + via2``)
    of ``length``: ``inf`` unless all three cells are free (``clr >= margin``),
    else the length times the mean cost factor of ``c`` (``fc``) and ``cc``."""
    if not (clr[cc] >= margin and clr[c + via1] >= margin and clr[c + via2] >= margin):
        return np.inf
    return length * (fc + _cost_factor(clr[cc], D0, cost))


@njit(cache=True)
def _near_cells(px, py, radius, clr, pad, margin, h, w, min_clear):
    """Free cells (clearance ``clr`` >= ``margin``; ``clr`` padded by ``pad``)
    within ``radius`` of ``p`` whose centre ``p`` reaches by a straight segment of
    clearance >= ``min_clear``; and their distances."""
    ny = clr.shape[0] - 2 * pad
    nx = clr.shape[1] - 2 * pad
    i0 = max(0, int((px - radius) // h))
    i1 = min(nx - 1, int((px + radius) // h))
    j0 = max(0, int((py - radius) // h))
    j1 = min(ny - 1, int((py + radius) // h))
    cells = np.empty(max(0, (i1 - i0 + 1) * (j1 - j0 + 1)), dtype=np.int64)
    dists = np.empty(cells.shape[0])
    m = 0
    for j in range(j0, j1 + 1):
        for i in range(i0, i1 + 1):
            if not clr[j + pad, i + pad] >= margin:
                continue
            cx = (i + 0.5) * h
            cy = (j + 0.5) * h
            dd = math.sqrt((cx - px) ** 2 + (cy - py) ** 2)
            if dd > radius or segment_clearance_below(px, py, cx, cy, w, min_clear) < min_clear:
                continue
            cells[m] = j * nx + i
            dists[m] = dd
            m += 1
    return cells[:m], dists[:m]


def _grid_shape(world: WorldView, tuning: Tuning) -> tuple[float, int, int]:
    W, H = world.size
    h = max(tuning.geodesic_cell, math.sqrt(W * H / tuning.geodesic_max_cells))
    return h, math.ceil(W / h), math.ceil(H / h)


def _grid_clearances(world: WorldView, h: float, cap: float, pad: int) -> np.ndarray:
    k = world.kernel
    circles = k.circles
    if len(k.points):  # sensed points: circles of radius 0
        circles = np.vstack([circles, np.column_stack([k.points, np.zeros(len(k.points))])])
    W, H = world.size
    nx, ny = math.ceil(W / h), math.ceil(H / h)
    return _clearance_grid(k.boxes, circles, k.width, k.height, k.radius, h, nx, ny, cap, pad)


def cell_clearances(world: WorldView, h: float, cap: float) -> np.ndarray:
    """The C-space clearance of the centre ``((i + 0.5) h, (j + 0.5) h)`` of every
    cell of an ``h`` grid over ``world``, capped at ``cap``, as ``(ny, nx)``
    (not memoised; for grid peers and tools)."""
    return _grid_clearances(world, float(h), float(cap), 0)


def clearance_grid(world: WorldView, h: float, D0: float) -> np.ndarray:
    """The C-space clearance of every cell centre of the ``h`` grid, capped at
    ``D0`` and padded by ``_PAD`` cells of ``-inf`` (:func:`_clearance_grid`):
    built once per world view, shared by the fields of every goal."""
    memo = world.memo("clearance_grid")
    key = (h, D0)
    if key not in memo:
        memo[key] = _grid_clearances(world, h, D0, _PAD)
    return memo[key]
