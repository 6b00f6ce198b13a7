"""Distance and clearance queries against the planner's view of the world.

The robot is a disc of radius ``r``; we plan for its centre in configuration
space (C-space), where every obstacle is grown by ``r``. All distances returned
here are **C-space clearances**: the workspace distance from the robot centre
to the obstacle minus ``r`` (negative inside an obstacle). Paper quantities
``rho`` (eq. (6)), ``rho0``, ``d_ob`` and ``D0`` are measured this way, so a
clearance of ``D0`` means the robot's rim keeps ``D0`` from the obstacle.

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
``indexed``, ``ints``, ``reals``  the spatial index (below) and the queries'
            working memory, packed flat

Obstacle indices used throughout the planner: boxes ``0..nb-1``, circles
``nb..nb+nc-1``, the four border walls (west, east, south, north) next, then
one per point group; ``n_obstacles`` of them in all.

Spatial index
-------------
So that a query costs time in proportion to the obstacles near it, a world
with more than a few shapes or points carries two uniform grids (:class:`Grid`:
per cell the ascending indices of the items registered there, CSR-packed into
``KernelWorld.ints``), one for the shapes (boxes and circles, indices
``0..nb+nc-1``) and one for the sensed points, built once per world view (the
shape grid is shared by views of the same shapes). An item is registered in
every cell its bounding box, grown by the grid's ``margin``, overlaps; so one
cell lists every item within ``margin`` (workspace) of any point in it. The
answers are exactly those of the plain loops over all items (kept as the
fallback, and used for worlds built without index, :data:`USE_INDEX`):

* :func:`near_features` (the APF step, eqs. (6)-(10)) reads the one cell of
  ``q`` -- in ascending obstacle order, so the forces add up the same terms in
  the same order -- and returns the features of every obstacle within the
  requested reach; an obstacle it leaves out is farther than that reach;
* :func:`clearance` and :func:`segment_clearance` (minima, order-free) visit
  the cells within a radius ``rho`` of the query (for a segment: the cells of
  a corridor round it), and grow ``rho`` until the least distance found (or
  the border's, which bounds it) is below it: an item not visited is farther
  than ``rho``, so the minimum is exact; once the corridor covers the grid
  everything has been visited.

The working memory (stamps marking the items a query has visited) makes the
kernels of one world non-reentrant: they hold the GIL, so Python threads
cannot interleave them. :func:`candidates_visited` counts the items whose
distance the kernels computed (a test hook showing the index at work).
"""

from __future__ import annotations

import math
from collections import OrderedDict
from typing import NamedTuple

import numpy as np
from numba import njit

# Feature kinds of the closest point (used by the tangential repulsion, Figs. 5-6).
FACE = 0
VERTEX = 1  # closest point is a polygon corner
ROUND = 2  # circle, or a sensed point at an end of what was seen of its obstacle

#: A sensed point with more of its obstacle's outline within this distance (m) on
#: both sides is on a face; otherwise it is an end of the outline (a corner).
SENSED_FACE_SPAN = 0.4


#: A C-space clearance within this (m) of 0 is on the boundary: round-off of a
#: start or goal placed exactly ``robot.radius`` from an obstacle or the border,
#: which SCENARIO.md allows.
BOUNDARY_TOL = 1e-9

#: Build the spatial index into new kernel worlds (a switch for comparisons and
#: tests: without it every query loops over all obstacles, as before the index).
USE_INDEX = True
#: Worlds with fewer shapes plus points than this get no index (nothing to gain).
INDEX_MIN_ITEMS = 16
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
#: Queries with a coordinate beyond this (m) loop over everything.
_FAR = 1e12


@njit(cache=True, inline="always")
def _box_feature(qx, qy, b):
    """Workspace distance, outward unit normal and feature kind for one box."""
    dx0 = qx - b[0]
    dy0 = qy - b[1]
    c = b[4]
    s = b[5]
    lx = c * dx0 + s * dy0
    ly = -s * dx0 + c * dy0
    sx = 1.0 if lx >= 0.0 else -1.0
    sy = 1.0 if ly >= 0.0 else -1.0
    ex = abs(lx) - b[2]
    ey = abs(ly) - b[3]
    if ex > 0.0 and ey > 0.0:
        dist = math.sqrt(ex * ex + ey * ey)
        nlx = sx * ex / dist
        nly = sy * ey / dist
        kind = VERTEX
    elif ex >= ey:
        dist = ex
        nlx = sx
        nly = 0.0
        kind = FACE
    else:
        dist = ey
        nlx = 0.0
        nly = sy
        kind = FACE
    return dist, c * nlx - s * nly, s * nlx + c * nly, kind


@njit(cache=True, inline="always")
def _circle_feature(qx, qy, cx, cy, R):
    dx = qx - cx
    dy = qy - cy
    h = math.sqrt(dx * dx + dy * dy)
    if h < 1e-12:
        return -R, 1.0, 0.0
    return h - R, dx / h, dy / h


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
    # every (item, cell) pair, items ascending: a stable sort by cell keeps them so
    per = wide * high
    item = np.repeat(np.arange(n, dtype=np.int64), per)
    k = np.arange(len(item), dtype=np.int64) - np.repeat(np.cumsum(per) - per, per)
    w = np.repeat(wide, per)
    cells = (np.repeat(j0, per) + k // w) * nx + np.repeat(i0, per) + k % w
    order = np.argsort(cells, kind="stable")
    start = np.zeros(nx * ny + 1, dtype=np.int64)
    np.cumsum(np.bincount(cells, minlength=nx * ny), out=start[1:])
    return Grid(x0, y0, float(cell), nx, ny, float(margin), start, item[order])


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
    of the sensed-face test, :func:`_mark_sensed_faces`)."""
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

    ``index`` (default :data:`USE_INDEX`) builds the spatial index (see the
    module docstring); worlds with fewer than :data:`INDEX_MIN_ITEMS` shapes and
    points get none. The shape grid of the same ``boxes`` and ``circles``
    arrays is reused (recent ones are kept).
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
def obstacle_features(qx, qy, w, out):
    """Fill ``out`` (n_obstacles, 4) with ``[clearance, nx, ny, kind]`` per obstacle.

    ``clearance`` is the C-space distance rho of eq. (6) from ``q`` to that
    obstacle, ``(nx, ny)`` the unit vector from its closest point towards ``q``
    (the direction of the repulsive force, eq. (8)). Border walls and point
    groups that do not exist get clearance ``inf``.
    """
    boxes = w.boxes
    circles = w.circles
    points = w.points
    groups = w.groups
    n_groups = w.n_groups
    r = w.radius
    nb = boxes.shape[0]
    nc = circles.shape[0]
    k = 0
    for i in range(nb):
        d, nx, ny, kind = _box_feature(qx, qy, boxes[i])
        out[k, 0] = d - r
        out[k, 1] = nx
        out[k, 2] = ny
        out[k, 3] = kind
        k += 1
    for i in range(nc):
        d, nx, ny = _circle_feature(qx, qy, circles[i, 0], circles[i, 1], circles[i, 2])
        out[k, 0] = d - r
        out[k, 1] = nx
        out[k, 2] = ny
        out[k, 3] = ROUND
        k += 1
    W = w.width
    H = w.height
    walls_on = w.border
    # west, east, south, north
    wd = (qx, W - qx, qy, H - qy)
    wn = ((1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0))
    for j in range(4):
        out[k, 0] = (wd[j] - r) if walls_on else np.inf
        out[k, 1] = wn[j][0]
        out[k, 2] = wn[j][1]
        out[k, 3] = FACE
        k += 1
    for g in range(n_groups):
        out[k + g, 0] = np.inf
        out[k + g, 1] = 1.0
        out[k + g, 2] = 0.0
        out[k + g, 3] = ROUND
    nearest = np.full(n_groups, -1, dtype=np.int64)
    for p in range(points.shape[0]):
        dx = qx - points[p, 0]
        dy = qy - points[p, 1]
        h = math.sqrt(dx * dx + dy * dy)
        g = k + groups[p]
        if h - r < out[g, 0]:
            out[g, 0] = h - r
            nearest[groups[p]] = p
            if h > 1e-12:
                out[g, 1] = dx / h
                out[g, 2] = dy / h
    _count(w.ints, nb + nc + points.shape[0])
    if points.shape[0] > 0:
        _mark_sensed_faces(points, groups, n_groups, nearest, k, out)


@njit(cache=True)
def _mark_sensed_faces(points, groups, n_groups, nearest, k, out):
    """A sensed point is a face when the outline seen around it continues on both
    sides along the tangent; otherwise it is an end of what was seen (a corner).
    ``nearest[g]`` is the point of group ``g`` nearest the robot, ``out[k + g]``
    its feature row."""
    before = np.zeros(n_groups, dtype=np.bool_)
    after = np.zeros(n_groups, dtype=np.bool_)
    for p in range(points.shape[0]):
        gi = groups[p]
        c = nearest[gi]
        ex = points[p, 0] - points[c, 0]
        ey = points[p, 1] - points[c, 1]
        if p == c or ex * ex + ey * ey > SENSED_FACE_SPAN * SENSED_FACE_SPAN:
            continue
        t = -out[k + gi, 2] * ex + out[k + gi, 1] * ey
        if t > 0.0:
            after[gi] = True
        elif t < 0.0:
            before[gi] = True
    for gi in range(n_groups):
        if before[gi] and after[gi]:
            out[k + gi, 3] = FACE


@njit(cache=True)
def _shape_row(qx, qy, boxes, circles, r, i, out, m):
    """Row ``m`` of ``out``: the feature of shape ``i``, as :func:`obstacle_features`."""
    nb = boxes.shape[0]
    if i < nb:
        d, nx, ny, kind = _box_feature(qx, qy, boxes[i])
        out[m, 0] = d - r
        out[m, 1] = nx
        out[m, 2] = ny
        out[m, 3] = kind
    else:
        c = circles[i - nb]
        d, nx, ny = _circle_feature(qx, qy, c[0], c[1], c[2])
        out[m, 0] = d - r
        out[m, 1] = nx
        out[m, 2] = ny
        out[m, 3] = ROUND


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


@njit(cache=True)
def _group_rows(qx, qy, points, groups, r, ints, reals, n_groups, base, n, first, idx, out, m):
    """Rows of the point groups seen among the points ``ints[base:base + n]``
    (ascending), appended from row ``m`` in group order (obstacle index
    ``first + g``); returns the new row count, or -1 when ``q`` sits on a sensed
    point (then only the loop over all points gives :func:`obstacle_features`'
    direction)."""
    g_stamp = ints[_G_STAMP]
    g_near = ints[_G_NEAR]
    g_side = ints[_G_SIDE]
    touched = ints[_TOUCHED]
    g_best = _REALS
    g_dir = _REALS + n_groups
    epoch = _next_epoch(ints, 2)
    nt = 0
    for t in range(base, base + n):
        p = ints[t]
        dx = qx - points[p, 0]
        dy = qy - points[p, 1]
        h = math.sqrt(dx * dx + dy * dy)
        gi = groups[p]
        if ints[g_stamp + gi] != epoch:
            ints[g_stamp + gi] = epoch
            reals[g_best + gi] = np.inf
            ints[g_near + gi] = -1
            ints[g_side + gi] = 0
            ints[touched + nt] = gi
            nt += 1
        if h - r < reals[g_best + gi]:
            if not h > 1e-12:
                return -1
            reals[g_best + gi] = h - r
            ints[g_near + gi] = p
            reals[g_dir + 2 * gi] = dx / h
            reals[g_dir + 2 * gi + 1] = dy / h
    _count(ints, n)
    span2 = SENSED_FACE_SPAN * SENSED_FACE_SPAN
    for t in range(base, base + n):  # _mark_sensed_faces on the points seen
        p = ints[t]
        gi = groups[p]
        c = ints[g_near + gi]
        ex = points[p, 0] - points[c, 0]
        ey = points[p, 1] - points[c, 1]
        if p == c or ex * ex + ey * ey > span2:
            continue
        s = -reals[g_dir + 2 * gi + 1] * ex + reals[g_dir + 2 * gi] * ey
        if s > 0.0:
            ints[g_side + gi] |= 2
        elif s < 0.0:
            ints[g_side + gi] |= 1
    _sort_range(ints, touched, touched + nt)
    for a in range(nt):
        gi = ints[touched + a]
        out[m, 0] = reals[g_best + gi]
        out[m, 1] = reals[g_dir + 2 * gi]
        out[m, 2] = reals[g_dir + 2 * gi + 1]
        out[m, 3] = FACE if ints[g_side + gi] == 3 else ROUND
        idx[m] = first + gi
        m += 1
    return m


@njit(cache=True)
def _all_rows(qx, qy, w, idx, out):
    obstacle_features(qx, qy, w, out)
    for i in range(w.n_obstacles):
        idx[i] = i
    return w.n_obstacles


@njit(cache=True)
def near_features(qx, qy, w, reach, idx, out):
    """The rows of :func:`obstacle_features` of the obstacles near ``q``.

    Fills ``out[:m]`` (``out`` at least (n_obstacles, 4)) with ``[clearance,
    nx, ny, kind]`` rows and ``idx[:m]`` with their obstacle indices,
    ascending, and returns ``m``. Every obstacle with C-space clearance
    ``<= reach`` has its row, equal to :func:`obstacle_features`' row; an
    obstacle without a row is farther than ``reach``, and a row farther than
    ``reach`` may be inexact (a point group only partly looked at). The four
    border walls always have their rows. With the index, the time is in
    proportion to the obstacles within about ``reach`` (one grid cell for a
    reach up to :data:`INDEX_REACH`).
    """
    if not _queryable(w, qx, qy, 0.0, 0.0):
        return _all_rows(qx, qy, w, idx, out)
    ints = w.ints
    reals = w.reals
    e = _query_slack(reals, qx, qy, 0.0, 0.0)
    r = w.radius
    boxes = w.boxes
    circles = w.circles
    need = reach + r + e
    ns = boxes.shape[0] + circles.shape[0]
    base, n = _near_items(qx, qy, ints, reals, 0, need, e)
    m = 0
    for t in range(base, base + n):
        _shape_row(qx, qy, boxes, circles, r, ints[t], out, m)
        idx[m] = ints[t]
        m += 1
    _count(ints, n)
    W = w.width
    H = w.height
    walls_on = w.border
    wd = (qx, W - qx, qy, H - qy)
    wn = ((1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0))
    for j in range(4):
        out[m, 0] = (wd[j] - r) if walls_on else np.inf
        out[m, 1] = wn[j][0]
        out[m, 2] = wn[j][1]
        out[m, 3] = FACE
        idx[m] = ns + j
        m += 1
    points = w.points
    if points.shape[0] > 0:
        base, n = _near_items(qx, qy, ints, reals, 1, need + SENSED_FACE_SPAN, e)
        m = _group_rows(
            qx, qy, points, w.groups, r, ints, reals, w.n_groups, base, n, ns + 4, idx, out, m
        )
        if m < 0:
            return _all_rows(qx, qy, w, idx, out)
    return m


@njit(cache=True)
def nearest_feature(qx, qy, w, feats):
    """``(clearance, nx, ny)`` of the obstacle nearest ``q``: the first least
    row of :func:`obstacle_features` (``feats``, (n_obstacles, 4), is working
    memory). With the index, only the obstacles near ``q`` are looked at unless
    none is within :data:`INDEX_REACH`."""
    if w.indexed:
        o = w.ints[_ROWS]
        m = near_features(qx, qy, w, INDEX_REACH, w.ints[o : o + w.n_obstacles], feats)
        k = 0
        for i in range(1, m):
            if feats[i, 0] < feats[k, 0]:
                k = i
        if feats[k, 0] <= INDEX_REACH:
            return feats[k, 0], feats[k, 1], feats[k, 2]
    obstacle_features(qx, qy, w, feats)
    k = 0
    for i in range(1, feats.shape[0]):
        if feats[i, 0] < feats[k, 0]:
            k = i
    return feats[k, 0], feats[k, 1], feats[k, 2]


@njit(cache=True)
def _clearance_all(qx, qy, w):
    """:func:`clearance` by the loop over every obstacle (no index)."""
    boxes = w.boxes
    circles = w.circles
    points = w.points
    r = w.radius
    best = np.inf
    for i in range(boxes.shape[0]):
        d, _, _, _ = _box_feature(qx, qy, boxes[i])
        best = min(best, d)
    for i in range(circles.shape[0]):
        d, _, _ = _circle_feature(qx, qy, circles[i, 0], circles[i, 1], circles[i, 2])
        best = min(best, d)
    for p in range(points.shape[0]):
        dx = qx - points[p, 0]
        dy = qy - points[p, 1]
        best = min(best, math.sqrt(dx * dx + dy * dy))
    _count(w.ints, boxes.shape[0] + circles.shape[0] + points.shape[0])
    if w.border:
        best = min(best, qx, w.width - qx, qy, w.height - qy)
    return best - r


@njit(cache=True)
def _point_round(qx, qy, boxes, circles, points, ints, reals, rho, e, epochs, best):
    """One round of :func:`clearance`: the least workspace distance from ``q``
    to the items not visited yet (``epochs``: shapes, points) in the cells
    within ``rho`` (Chebyshev) of ``q`` (each grid's range narrower by its
    registration margin), and ``best``; whether those cells are both whole
    grids; and how many items were new."""
    nb = boxes.shape[0]
    n = 0
    whole_all = True
    for which in range(2):
        x0, y0, cell, nx, ny, margin, o_start, o_items = _grid_of(ints, reals, which)
        if nx == 0:
            continue
        ext = max(rho - margin, 0.0) + e
        o_stamp = ints[_S_STAMP + which]
        epoch = epochs[which]
        i0 = _cell(qx - ext, x0, cell, nx)
        i1 = _cell(qx + ext, x0, cell, nx)
        j0 = _cell(qy - ext, y0, cell, ny)
        j1 = _cell(qy + ext, y0, cell, ny)
        whole_all = whole_all and i0 <= 0 and i1 >= nx - 1 and j0 <= 0 and j1 >= ny - 1
        for j in range(max(j0, 0), min(j1, ny - 1) + 1):
            for i in range(max(i0, 0), min(i1, nx - 1) + 1):
                c = o_start + j * nx + i
                for t in range(o_items + ints[c], o_items + ints[c + 1]):
                    it = ints[t]
                    if ints[o_stamp + it] == epoch:
                        continue
                    ints[o_stamp + it] = epoch
                    n += 1
                    if which == 1:
                        dx = qx - points[it, 0]
                        dy = qy - points[it, 1]
                        d = math.sqrt(dx * dx + dy * dy)
                    elif it < nb:
                        d, _, _, _ = _box_feature(qx, qy, boxes[it])
                    else:
                        k = it - nb
                        d, _, _ = _circle_feature(
                            qx, qy, circles[k, 0], circles[k, 1], circles[k, 2]
                        )
                    best = min(best, d)
    return best, whole_all, n


@njit(cache=True)
def _first_radius(ints, reals):
    """The search radius (workspace) of a query's first round: the smaller
    registration margin, so that it reads the cells at the query itself."""
    rho = np.inf
    if ints[_SNX] > 0:
        rho = reals[_SMARGIN]
    if ints[_PNX] > 0:
        rho = min(rho, reals[_PMARGIN])
    return rho


@njit(cache=True)
def clearance(qx, qy, w):
    """C-space clearance of point ``q``: min over all obstacles (negative inside)."""
    if not _queryable(w, qx, qy, 0.0, 0.0):
        return _clearance_all(qx, qy, w)
    ints = w.ints
    reals = w.reals
    boxes = w.boxes
    circles = w.circles
    points = w.points
    e = _query_slack(reals, qx, qy, 0.0, 0.0)
    bound = np.inf  # what the border gives: nothing farther matters
    if w.border:
        bound = min(qx, w.width - qx, qy, w.height - qy)
    epochs = (_next_epoch(ints, 0), _next_epoch(ints, 1))
    best = np.inf
    rho = _first_radius(ints, reals)
    n = 0
    while True:
        # every item within rho of q is in the cells read: exact once best <= rho
        best, whole, k = _point_round(
            qx, qy, boxes, circles, points, ints, reals, rho, e, epochs, best
        )
        n += k
        target = min(best, bound)
        if target <= rho - e or whole:
            break
        rho = target + 2.0 * e if target < np.inf else 2.0 * rho
    _count(ints, n)
    if w.border:
        best = min(best, qx, w.width - qx, qy, w.height - qy)
    return best - w.radius


@njit(cache=True, inline="always")
def _point_segment_distance(px, py, ax, ay, bx, by):
    vx = bx - ax
    vy = by - ay
    L2 = vx * vx + vy * vy
    t = 0.0
    if L2 > 0.0:
        t = ((px - ax) * vx + (py - ay) * vy) / L2
        t = min(1.0, max(0.0, t))
    dx = px - (ax + t * vx)
    dy = py - (ay + t * vy)
    return math.sqrt(dx * dx + dy * dy)


@njit(cache=True, inline="always")
def _segment_box_distance(ax, ay, bx, by, b):
    """Workspace distance between segment AB and a box (0 if they intersect)."""
    c = b[4]
    s = b[5]
    hx = b[2]
    hy = b[3]
    # segment in the box frame
    a_x = c * (ax - b[0]) + s * (ay - b[1])
    a_y = -s * (ax - b[0]) + c * (ay - b[1])
    b_x = c * (bx - b[0]) + s * (by - b[1])
    b_y = -s * (bx - b[0]) + c * (by - b[1])
    # Liang-Barsky clip: does the segment touch the rectangle?
    t0 = 0.0
    t1 = 1.0
    dx = b_x - a_x
    dy = b_y - a_y
    hit = True
    for p, q in ((-dx, a_x + hx), (dx, hx - a_x), (-dy, a_y + hy), (dy, hy - a_y)):
        if p == 0.0:
            if q < 0.0:
                hit = False
                break
        else:
            t = q / p
            if p < 0.0:
                if t > t1:
                    hit = False
                    break
                t0 = max(t0, t)
            else:
                if t < t0:
                    hit = False
                    break
                t1 = min(t1, t)
    if hit:
        return 0.0
    best = np.inf
    for px, py in ((a_x, a_y), (b_x, b_y)):
        ex = max(abs(px) - hx, 0.0)
        ey = max(abs(py) - hy, 0.0)
        best = min(best, math.sqrt(ex * ex + ey * ey))
    for cx, cy in ((hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy)):
        best = min(best, _point_segment_distance(cx, cy, a_x, a_y, b_x, b_y))
    return best


@njit(cache=True)
def _segment_clearance_all(ax, ay, bx, by, w):
    """:func:`segment_clearance` by the loop over every obstacle (no index)."""
    boxes = w.boxes
    circles = w.circles
    points = w.points
    r = w.radius
    best = np.inf
    for i in range(boxes.shape[0]):
        best = min(best, _segment_box_distance(ax, ay, bx, by, boxes[i]))
    for i in range(circles.shape[0]):
        d = _point_segment_distance(circles[i, 0], circles[i, 1], ax, ay, bx, by) - circles[i, 2]
        best = min(best, d)
    for p in range(points.shape[0]):
        best = min(best, _point_segment_distance(points[p, 0], points[p, 1], ax, ay, bx, by))
    _count(w.ints, boxes.shape[0] + circles.shape[0] + points.shape[0])
    if w.border:
        # the free region of the border is convex: the minimum is at an endpoint
        W = w.width
        H = w.height
        best = min(best, ax, W - ax, ay, H - ay, bx, W - bx, by, H - by)
    return best - r


@njit(cache=True)
def _row_span(x0, y0, cell, nx, j, ax, ay, bx, by, rc, e):
    """Columns ``(i0, i1)`` (not clipped to the grid) of row ``j`` of a grid
    that hold points within ``rc`` (Chebyshev) of segment AB, widened by ``e``
    (``i0 > i1``: none)."""
    ylo = y0 + j * cell - rc - e
    yhi = y0 + (j + 1) * cell + rc + e
    if ay <= by:
        xa, ya, xb, yb = ax, ay, bx, by
    else:
        xa, ya, xb, yb = bx, by, ax, ay
    lo = max(ylo, ya)
    hi = min(yhi, yb)
    if lo > hi:
        return nx, -1
    dy = yb - ya
    dx = xb - xa
    if dy == 0.0 or dy * 1e6 <= abs(dx):  # (nearly) along the row: all of it
        xl = min(xa, xb)
        xh = max(xa, xb)
    else:
        t0 = min(1.0, max(0.0, (lo - ya) / dy))
        t1 = min(1.0, max(0.0, (hi - ya) / dy))
        xs = xa + t0 * dx
        xt = xa + t1 * dx
        xl = min(xs, xt)
        xh = max(xs, xt)
    return _cell(xl - rc - e, x0, cell, nx), _cell(xh + rc + e, x0, cell, nx)


@njit(cache=True)
def _segment_round(ax, ay, bx, by, boxes, circles, points, ints, reals, rho, e, epochs, best):
    """One round of :func:`segment_clearance`: the least workspace distance from
    segment AB to the items not visited yet (``epochs``: shapes, points) in the
    cells of the corridors within ``rho`` of AB (each grid's corridor narrower
    by its registration margin), and ``best``; whether both corridors are their
    whole grids; and how many items were new."""
    nb = boxes.shape[0]
    n = 0
    whole_all = True
    for which in range(2):
        x0, y0, cell, nx, ny, margin, o_start, o_items = _grid_of(ints, reals, which)
        if nx == 0:
            continue
        rc = max(rho - margin, 0.0)
        o_stamp = ints[_S_STAMP + which]
        epoch = epochs[which]
        j0 = _cell(min(ay, by) - rc - e, y0, cell, ny)
        j1 = _cell(max(ay, by) + rc + e, y0, cell, ny)
        whole = j0 <= 0 and j1 >= ny - 1
        for j in range(max(j0, 0), min(j1, ny - 1) + 1):
            i0, i1 = _row_span(x0, y0, cell, nx, j, ax, ay, bx, by, rc, e)
            if i0 > 0 or i1 < nx - 1:
                whole = False
            for i in range(max(i0, 0), min(i1, nx - 1) + 1):
                c = o_start + j * nx + i
                for t in range(o_items + ints[c], o_items + ints[c + 1]):
                    it = ints[t]
                    if ints[o_stamp + it] == epoch:
                        continue
                    ints[o_stamp + it] = epoch
                    n += 1
                    if which == 1:
                        d = _point_segment_distance(points[it, 0], points[it, 1], ax, ay, bx, by)
                    elif it < nb:
                        d = _segment_box_distance(ax, ay, bx, by, boxes[it])
                    else:
                        k = it - nb
                        d = (
                            _point_segment_distance(circles[k, 0], circles[k, 1], ax, ay, bx, by)
                            - circles[k, 2]
                        )
                    best = min(best, d)
        whole_all = whole_all and whole
    return best, whole_all, n


@njit(cache=True)
def segment_clearance(ax, ay, bx, by, w):
    """C-space clearance of the segment AB: the least clearance of any of its points.

    This is the feasibility test of regression search (Section 3.4): a shortcut
    is feasible when this is >= D0. A value <= 0 means the segment enters or
    crosses a C-space obstacle.
    """
    if not _queryable(w, ax, ay, bx, by):
        return _segment_clearance_all(ax, ay, bx, by, w)
    ints = w.ints
    reals = w.reals
    boxes = w.boxes
    circles = w.circles
    points = w.points
    e = _query_slack(reals, ax, ay, bx, by)
    W = w.width
    H = w.height
    bound = np.inf  # what the border gives: nothing farther matters
    if w.border:
        bound = min(ax, W - ax, ay, H - ay, bx, W - bx, by, H - by)
    epochs = (_next_epoch(ints, 0), _next_epoch(ints, 1))
    best = np.inf
    rho = _first_radius(ints, reals)
    n = 0
    while True:
        # every item within rho of AB is in the corridor read: exact once best <= rho
        best, whole, k = _segment_round(
            ax, ay, bx, by, boxes, circles, points, ints, reals, rho, e, epochs, best
        )
        n += k
        target = min(best, bound)
        if target <= rho - e or whole:
            break
        rho = target + 2.0 * e if target < np.inf else 2.0 * rho
    _count(ints, n)
    if w.border:
        # the free region of the border is convex: the minimum is at an endpoint
        best = min(best, ax, W - ax, ay, H - ay, bx, W - bx, by, H - by)
    return best - w.radius


@njit(cache=True)
def path_clearances(path, w):
    """Clearance of every segment of a polyline ``path`` (n, 2) -> (n-1,)."""
    n = path.shape[0]
    out = np.empty(max(n - 1, 0))
    for i in range(n - 1):
        out[i] = segment_clearance(path[i, 0], path[i, 1], path[i + 1, 0], path[i + 1, 1], w)
    return out


@njit(cache=True)
def point_clearances(pts, w):
    """Clearance of each point of ``pts`` (n, 2) -> (n,)."""
    out = np.empty(pts.shape[0])
    for i in range(pts.shape[0]):
        out[i] = clearance(pts[i, 0], pts[i, 1], w)
    return out


def polyline_length(path: np.ndarray) -> float:
    """Euclidean length of a polyline given as an (n, 2) array."""
    p = np.asarray(path, dtype=float)
    if len(p) < 2:
        return 0.0
    return float(np.hypot(*np.diff(p, axis=0).T).sum())
