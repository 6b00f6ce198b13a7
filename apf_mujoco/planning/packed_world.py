"""The world view the compiled kernels take, packed flat: :class:`KernelWorld`.

The world view is packed into one :class:`KernelWorld` (a named tuple of flat
arrays and scalars) so that the per-step hot path (closest obstacle point for
every obstacle, eqs. (6)-(10)) runs as compiled loops (numba) without Python
overhead:

``boxes``   (nb, 6) ``[cx, cy, hx, hy, cos(yaw), sin(yaw)]`` (half sizes)
``circles`` (nc, 3) ``[cx, cy, R]``
``points``  (np, 2) sensed obstacle points (rangefinder hits), with
``groups``  (np,) an obstacle id per point (hits of one contiguous run of rays)
``width``, ``height``, ``border``  the world rectangle, and whether its border
            is a wall the planner knows
``radius``  the robot radius (obstacles are grown by it: C-space)
``indexed``, ``ints``, ``reals``  the spatial index
            (:mod:`apf_mujoco.planning.spatial_index`) and the queries'
            working memory, packed flat

Obstacle indices used throughout the planner: boxes ``0..nb-1``, circles
``nb..nb+nc-1``, the four border walls (west, east, south, north) next, then
one per point group; ``n_obstacles`` of them in all.

The working memory (stamps marking the items a query has visited) makes the
kernels of one world non-reentrant: they hold the GIL, so Python threads
cannot interleave them. :func:`candidates_visited` counts the items whose
distance the kernels computed (a test hook showing the index at work). The
compiled helpers at the end read the packed index for the queries.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from apf_mujoco.planning.spatial_index import (
    Grid,
    _cell,
    _empty_grid,
    _grid,
    _margins,
    _shape_grid,
    _slack,
)

#: Build the spatial index into new kernel worlds (a switch for comparisons and
#: tests: without it every query loops over all obstacles, as before the index).
USE_INDEX = True
#: Worlds with fewer shapes plus points than this get no index (nothing to gain).
INDEX_MIN_ITEMS = 16
#: Queries with a coordinate beyond this (m) loop over everything.
_FAR = 1e12

# KernelWorld.ints: this header, then the two grids' CSR arrays and the working
# memory of the queries (offsets in the header)
_SNX, _SNY, _PNX, _PNY = 0, 1, 2, 3  # cells of the shape grid and the point grid
_S_START, _S_ITEMS, _P_START, _P_ITEMS = 4, 5, 6, 7
_EPOCH = 8  # 8, 9, 10: query counters (shapes, points, groups) for the stamps
_VISITS = 11  # distances computed (candidates_visited)
_S_STAMP, _P_STAMP, _S_CAND, _P_CAND = 12, 13, 14, 15
_G_STAMP, _G_NEAR, _G_SIDE, _TOUCHED, _ROWS = 16, 17, 18, 19, 20
_INTS = 21
# KernelWorld.reals: this header, then per point group its least distance and
# its direction (x, y)
_SX0, _SY0, _SCELL, _SMARGIN, _PX0, _PY0, _PCELL, _PMARGIN, _SLACK = range(9)
_REALS = 9


class KernelWorld(NamedTuple):
    """What the compiled kernels know of the world (see the module docstring).

    The spatial index and the queries' working memory are packed into two flat
    arrays, ``ints`` and ``reals``: every array of this tuple costs each
    compiled call that passes the tuple a reference count.
    """

    boxes: np.ndarray
    circles: np.ndarray
    points: np.ndarray
    groups: np.ndarray
    n_groups: int
    width: float
    height: float
    border: bool
    radius: float
    n_obstacles: int
    #: Whether the queries use the index (else: loops over everything).
    indexed: bool
    ints: np.ndarray
    reals: np.ndarray

    def _unpacked_grid(self, which: int) -> Grid:
        i, r = self.ints, self.reals
        nx, ny = int(i[_SNX + 2 * which]), int(i[_SNY + 2 * which])
        o_start, o_items = int(i[_S_START + 2 * which]), int(i[_S_ITEMS + 2 * which])
        start = i[o_start : o_start + nx * ny + 1] if nx else np.zeros(1, np.int64)
        items = i[o_items + start[0] : o_items + start[-1]]
        x0, y0, cell, margin = (float(r[k + 4 * which]) for k in range(4))
        return Grid(x0, y0, cell, nx, ny, margin, start, items)

    @property
    def shape_grid(self) -> Grid:
        """The grid of the shapes (boxes ``0..nb-1``, circles ``nb..``)."""
        return self._unpacked_grid(0)

    @property
    def point_grid(self) -> Grid:
        """The grid of the sensed points."""
        return self._unpacked_grid(1)

    @property
    def slack(self) -> float:
        """Round-off allowance (m) of the index, from the size of the coordinates."""
        return float(self.reals[_SLACK])


def _pack(shapes: Grid, points: Grid, slack, n_shapes, n_points, n_groups, n_obstacles):
    """``ints`` and ``reals`` of a :class:`KernelWorld` (see the layout above)."""
    sizes = [
        ("s_start", len(shapes.start)),
        ("s_items", len(shapes.items)),
        ("p_start", len(points.start)),
        ("p_items", len(points.items)),
        ("s_stamp", n_shapes),
        ("p_stamp", n_points),
        ("s_cand", n_shapes),
        ("p_cand", n_points),
        ("g_stamp", n_groups),
        ("g_near", n_groups),
        ("g_side", n_groups),
        ("touched", n_groups),
        ("rows", n_obstacles),
    ]
    at, o = {}, _INTS
    for name, n in sizes:
        at[name] = o
        o += n
    ints = np.zeros(o, np.int64)
    ints[_SNX], ints[_SNY], ints[_PNX], ints[_PNY] = shapes.nx, shapes.ny, points.nx, points.ny
    for slot, name in (
        (_S_START, "s_start"),
        (_S_ITEMS, "s_items"),
        (_P_START, "p_start"),
        (_P_ITEMS, "p_items"),
        (_S_STAMP, "s_stamp"),
        (_P_STAMP, "p_stamp"),
        (_S_CAND, "s_cand"),
        (_P_CAND, "p_cand"),
        (_G_STAMP, "g_stamp"),
        (_G_NEAR, "g_near"),
        (_G_SIDE, "g_side"),
        (_TOUCHED, "touched"),
        (_ROWS, "rows"),
    ):
        ints[slot] = at[name]
    for name, a in (
        ("s_start", shapes.start),
        ("s_items", shapes.items),
        ("p_start", points.start),
        ("p_items", points.items),
    ):
        ints[at[name] : at[name] + len(a)] = a
    reals = np.zeros(_REALS + 3 * n_groups)
    reals[:_REALS] = (
        shapes.x0,
        shapes.y0,
        shapes.cell,
        shapes.margin,
        points.x0,
        points.y0,
        points.cell,
        points.margin,
        slack,
    )
    return ints, reals


def kernel_world(
    boxes: np.ndarray,
    circles: np.ndarray,
    points: np.ndarray,
    groups: np.ndarray,
    size: tuple[float, float],
    border: bool,
    radius: float,
    *,
    index: bool | None = None,
) -> KernelWorld:
    """Pack the arrays of a world view; ``n_obstacles`` counts boxes, circles,
    the four border walls and the point groups.

    ``index`` (default :data:`USE_INDEX`) builds the spatial index
    (:mod:`apf_mujoco.planning.spatial_index`); worlds with fewer than
    :data:`INDEX_MIN_ITEMS` shapes and points get none. The shape grid of the
    same ``boxes`` and ``circles`` arrays is reused (recent ones are kept).
    """
    n_groups = int(groups.max()) + 1 if len(groups) else 0
    n_shapes = boxes.shape[0] + circles.shape[0]
    n_points = points.shape[0]
    n_obstacles = n_shapes + 4 + n_groups
    if index is None:
        index = USE_INDEX
    indexed = bool(index) and n_shapes + n_points >= INDEX_MIN_ITEMS
    # the shapes' own allowance (so that views with other points share their grid)
    shape_slack = _slack(boxes[:, :4], circles, size=size)
    slack = max(shape_slack, _slack(points, size=size))
    shape_grid = point_grid = _empty_grid()
    if indexed:
        shape_margin, _ = _margins(float(radius), shape_slack)
        _, point_margin = _margins(float(radius), slack)
        if n_shapes:
            shape_grid = _shape_grid(boxes, circles, shape_margin, shape_slack)
        if n_points:
            point_grid = _grid(points, points, point_margin)
    ints, reals = _pack(shape_grid, point_grid, slack, n_shapes, n_points, n_groups, n_obstacles)
    return KernelWorld(
        boxes,
        circles,
        points,
        groups,
        n_groups,
        float(size[0]),
        float(size[1]),
        bool(border),
        float(radius),
        n_obstacles,
        indexed,
        ints,
        reals,
    )


def candidates_visited(w: KernelWorld, reset: bool = False) -> int:
    """How many obstacle items (shapes and sensed points) the kernels computed a
    distance to in world ``w`` so far (``reset``: and start counting afresh)."""
    n = int(w.ints[_VISITS])
    if reset:
        w.ints[_VISITS] = 0
    return n


@njit(cache=True)
def _count(ints, n):
    ints[_VISITS] += n


@njit(cache=True)
def _next_epoch(ints, which):
    ints[_EPOCH + which] += 1
    return ints[_EPOCH + which]


@njit(cache=True)
def _grid_of(ints, reals, which):
    """``(x0, y0, cell, nx, ny, margin, o_start, o_items)`` of grid ``which``
    (0: shapes, 1: points); ``ints[o_start + c]`` starts cell ``c``'s items,
    which are ``ints[o_items + t]``."""
    k = 2 * which
    f = 4 * which
    return (
        reals[_SX0 + f],
        reals[_SY0 + f],
        reals[_SCELL + f],
        ints[_SNX + k],
        ints[_SNY + k],
        reals[_SMARGIN + f],
        ints[_S_START + k],
        ints[_S_ITEMS + k],
    )


@njit(cache=True)
def _queryable(w, a, b, c, d):
    """Whether the index answers a query with these coordinates (finite, not absurd)."""
    return w.indexed and abs(a) < _FAR and abs(b) < _FAR and abs(c) < _FAR and abs(d) < _FAR


@njit(cache=True)
def _query_slack(reals, a, b, c, d):
    """Round-off allowance of one query: the world's, and its own coordinates'."""
    return reals[_SLACK] + 1e-9 * (abs(a) + abs(b) + abs(c) + abs(d))


@njit(cache=True)
def _sort_range(a, lo, hi):
    """Sort ``a[lo:hi]`` in place (heapsort: numba's own sort is slow to compile)."""
    n = hi - lo
    for start in range(n // 2 - 1, -1, -1):
        _sift(a, lo, start, n)
    for end in range(n - 1, 0, -1):
        a[lo], a[lo + end] = a[lo + end], a[lo]
        _sift(a, lo, 0, end)


@njit(cache=True)
def _sift(a, lo, root, n):
    while True:
        child = 2 * root + 1
        if child >= n:
            return
        if child + 1 < n and a[lo + child + 1] > a[lo + child]:
            child += 1
        if a[lo + root] >= a[lo + child]:
            return
        a[lo + root], a[lo + child] = a[lo + child], a[lo + root]
        root = child


@njit(cache=True)
def _near_items(qx, qy, ints, reals, which, need, e):
    """The items of grid ``which`` within ``need`` (workspace) of ``q``, and
    maybe more, ascending, as ``(base, n)``: they are ``ints[base:base + n]``.
    That is the list of ``q``'s cell when ``need`` is within the grid's margin,
    else those of the cells round it, each once (stamps), sorted."""
    x0, y0, cell, nx, ny, margin, o_start, o_items = _grid_of(ints, reals, which)
    if nx == 0:
        return 0, 0
    if need <= margin:
        ci = _cell(qx, x0, cell, nx)
        cj = _cell(qy, y0, cell, ny)
        if ci < 0 or ci >= nx or cj < 0 or cj >= ny:
            return 0, 0  # outside every registered range
        c = o_start + cj * nx + ci
        return o_items + ints[c], ints[c + 1] - ints[c]
    o_stamp = ints[_S_STAMP + which]
    o_cand = ints[_S_CAND + which]
    epoch = _next_epoch(ints, which)
    ext = need - margin + e
    i0 = max(_cell(qx - ext, x0, cell, nx), 0)
    i1 = min(_cell(qx + ext, x0, cell, nx), nx - 1)
    j0 = max(_cell(qy - ext, y0, cell, ny), 0)
    j1 = min(_cell(qy + ext, y0, cell, ny), ny - 1)
    k = 0
    for j in range(j0, j1 + 1):
        for i in range(i0, i1 + 1):
            c = o_start + j * nx + i
            for t in range(o_items + ints[c], o_items + ints[c + 1]):
                it = ints[t]
                if ints[o_stamp + it] != epoch:
                    ints[o_stamp + it] = epoch
                    ints[o_cand + k] = it
                    k += 1
    _sort_range(ints, o_cand, o_cand + k)
    return o_cand, k
