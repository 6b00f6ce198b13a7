"""The spatial index of the compiled kernels: uniform grids over the obstacles.

So that a query costs time in proportion to the obstacles near it, a world
with more than a few shapes or points carries two uniform grids (:class:`Grid`:
per cell the ascending indices of the items registered there, CSR-packed into
``KernelWorld.ints``, :mod:`apf_mujoco.planning.packed_world`), one for the
shapes (boxes and circles, indices ``0..nb-1``) and one for the sensed points,
built once per world view (the shape grid is shared by views of the same
shapes). An item is registered in every cell its bounding box, grown by the
grid's ``margin``, overlaps; so one cell lists every item within ``margin``
(workspace) of any point in it. The answers are exactly those of the plain
loops over all items (kept as the fallback, and used for worlds built without
index, :data:`~apf_mujoco.planning.packed_world.USE_INDEX`):

* :func:`~apf_mujoco.planning.feature_rows.near_features` (the APF step, eqs.
  (6)-(10)) reads the one cell of ``q`` -- in ascending obstacle order, so the
  forces add up the same terms in the same order -- and returns the features
  of every obstacle within the requested reach; an obstacle it leaves out is
  farther than that reach;
* :func:`~apf_mujoco.planning.clearance.clearance` and
  :func:`~apf_mujoco.planning.clearance.segment_clearance` (minima, order-free)
  visit the cells within a radius ``rho`` of the query (for a segment: the
  cells of a corridor round it), and grow ``rho`` until the least distance
  found (or the border's, which bounds it) is below it: an item not visited is
  farther than ``rho``, so the minimum is exact; once the corridor covers the
  grid everything has been visited.

This module builds the grids; :mod:`apf_mujoco.planning.packed_world` packs
them into a world view.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from typing import NamedTuple

import numpy as np
from numba import njit

from apf_mujoco.planning.shape_features import SENSED_FACE_SPAN

#: C-space reach (m) that one cell of the index answers for: the APF step needs
#: ``max(rho0, step)`` (Table 1: 0.5 m); a larger reach reads several cells.
INDEX_REACH = 0.6
#: Smallest cell side (m) of the index, and cells per item it aims at (more in a
#: world too large for that: a cell then holds only what is near it anyway).
INDEX_CELL = 1.0
INDEX_CELLS_PER_ITEM = 2.0
#: Most cells, and most cell entries, of one grid (cells grow until they fit).
INDEX_MAX_CELLS = 1 << 22
INDEX_MAX_ENTRIES = 1 << 24


class Grid(NamedTuple):
    """A uniform grid over a set of items, CSR-packed: the items of cell
    ``c = j * nx + i`` are ``items[start[c]:start[c + 1]]`` (ascending). An item
    is registered in every cell its bounding box grown by ``margin`` overlaps.
    ``nx == 0``: no grid (no items). (Packed into :attr:`KernelWorld.ints`.)"""

    x0: float
    y0: float
    cell: float
    nx: int
    ny: int
    margin: float
    start: np.ndarray
    items: np.ndarray


def _empty_grid() -> Grid:
    return Grid(0.0, 0.0, 1.0, 0, 0, 0.0, np.zeros(1, np.int64), np.zeros(0, np.int64))


def _shape_bounds(boxes: np.ndarray, circles: np.ndarray, slack: float):
    """Bounding boxes ``lo``, ``hi`` (n, 2) of the shapes, widened by ``slack``."""
    c = np.abs(boxes[:, 4])
    s = np.abs(boxes[:, 5])
    ext = np.concatenate(
        [
            np.column_stack([c * boxes[:, 2] + s * boxes[:, 3], s * boxes[:, 2] + c * boxes[:, 3]]),
            np.repeat(circles[:, 2:3], 2, axis=1),
        ]
    )
    centres = np.concatenate([boxes[:, :2], circles[:, :2]])
    return centres - (ext + slack), centres + (ext + slack)


@njit(cache=True)
def _cell(v, v0, cell, n):
    """Column (row) of coordinate ``v``: ``-1`` before the grid, ``n`` after it.
    Monotone in ``v``, so an item whose registered range holds ``v`` is listed
    in the cell of ``v``."""
    f = (v - v0) / cell
    if f < 0.0:
        return -1
    if f >= n:
        return n
    return int(f)


def _cells(v: np.ndarray, v0: float, cell: float, n: int) -> np.ndarray:
    """:func:`_cell` of every ``v`` (the same arithmetic), clipped to the grid."""
    return np.clip(np.floor((v - v0) / cell), 0, n - 1).astype(np.int64)


def _grid(lo: np.ndarray, hi: np.ndarray, margin: float) -> Grid:
    """The CSR grid of the items with bounding boxes ``lo``, ``hi`` (n, 2), each
    registered where its box grown by ``margin`` lies; cells of at least
    :data:`INDEX_CELL`, about :data:`INDEX_CELLS_PER_ITEM` per item, larger when
    :data:`INDEX_MAX_CELLS` or :data:`INDEX_MAX_ENTRIES` would be exceeded."""
    n = len(lo)
    if n == 0:
        return _empty_grid()
    rlo = lo - margin  # the registered ranges, computed as the kernels' _cell sees them
    rhi = hi + margin
    x0, y0 = float(rlo[:, 0].min()), float(rlo[:, 1].min())
    x1, y1 = float(rhi[:, 0].max()), float(rhi[:, 1].max())
    cell = max(INDEX_CELL, math.sqrt((x1 - x0) * (y1 - y0) / (INDEX_CELLS_PER_ITEM * n + 16.0)))
    while True:
        nx = int((x1 - x0) / cell) + 1
        ny = int((y1 - y0) / cell) + 1
        if nx * ny <= INDEX_MAX_CELLS:
            i0, i1 = _cells(rlo[:, 0], x0, cell, nx), _cells(rhi[:, 0], x0, cell, nx)
            j0, j1 = _cells(rlo[:, 1], y0, cell, ny), _cells(rhi[:, 1], y0, cell, ny)
            wide, high = i1 - i0 + 1, j1 - j0 + 1
            if int((wide * high).sum()) <= INDEX_MAX_ENTRIES:
                break
        cell *= 2.0
    start, items = _csr(i0, i1, j0, j1, nx, ny)
    return Grid(x0, y0, float(cell), nx, ny, float(margin), start, items)


@njit(cache=True)
def _csr(i0, i1, j0, j1, nx, ny):
    """Every item ``k`` listed in the cells ``[i0[k], i1[k]] x [j0[k], j1[k]]``,
    CSR-packed by cell, items ascending within a cell (a counting sort: time in
    proportion to the entries, not to their logarithm)."""
    start = np.zeros(nx * ny + 1, dtype=np.int64)
    for k in range(i0.shape[0]):
        for j in range(j0[k], j1[k] + 1):
            for i in range(i0[k], i1[k] + 1):
                start[j * nx + i + 1] += 1
    for c in range(nx * ny):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    items = np.empty(start[nx * ny], dtype=np.int64)
    for k in range(i0.shape[0]):
        for j in range(j0[k], j1[k] + 1):
            for i in range(i0[k], i1[k] + 1):
                c = j * nx + i
                items[fill[c]] = k
                fill[c] += 1
    return start, items


def _slack(*arrays: np.ndarray, size: tuple[float, float]) -> float:
    """Round-off allowance of the index: far above the error of any distance
    computed from coordinates of this magnitude (1e-9 relative)."""
    scale = max(abs(float(size[0])), abs(float(size[1])))
    for a in arrays:
        if a.size:
            scale = max(scale, float(np.abs(a).max()))
    return 1e-9 * (1.0 + scale)


def _margins(radius: float, slack: float) -> tuple[float, float]:
    """Registration margins (workspace) of the shape and the point grid: one
    cell answers a C-space reach of :data:`INDEX_REACH` (points: plus the span
    of the sensed-face test, ``_mark_sensed_faces`` of
    :mod:`apf_mujoco.planning.feature_rows`)."""
    shape = radius + INDEX_REACH + 1e-6 + 16.0 * slack
    return shape, shape + SENSED_FACE_SPAN


#: Shape grids of recent worlds, keyed by the packed arrays (a replanner builds a
#: view per control step with the same shapes and new points).
_SHAPE_GRIDS: OrderedDict = OrderedDict()
_SHAPE_GRIDS_KEPT = 16


def _shape_grid(boxes: np.ndarray, circles: np.ndarray, margin: float, slack: float) -> Grid:
    key = (id(boxes), id(circles), margin, slack)
    hit = _SHAPE_GRIDS.get(key)
    if hit is not None and hit[0] is boxes and hit[1] is circles:
        _SHAPE_GRIDS.move_to_end(key)
        return hit[2]
    lo, hi = _shape_bounds(boxes, circles, slack)
    grid = _grid(lo, hi, margin)
    _SHAPE_GRIDS[key] = (boxes, circles, grid)  # holding the arrays keeps their ids unique
    while len(_SHAPE_GRIDS) > _SHAPE_GRIDS_KEPT:
        _SHAPE_GRIDS.popitem(last=False)
    return grid
