"""The seen map's clearance grid, patched where the sensed points changed.

The geodesic grid's cell clearances
(:func:`~apf_mujoco.planning.geodesic_grid.clearance_grid`) are built whole for
each world view: on a 100 m seen map a million cells, 1.5 ms, and once more
for every way the replanner makes (:mod:`apf_mujoco.planning.seen_map`). But
from one view to the next only the sensed points near the robot change.
:class:`SeenGrid` keeps one grid and patches it: the points of the old and the
new view are bucketed in square tiles (:func:`_tile_index`); a tile whose
points differ in any way (:func:`_dirty_tiles`: their count, or the points
themselves, compared exactly) has every cell a point of it can reach
recomputed from the map's static part (border and shapes, built once) and the
new points of its 3 x 3 tiles, which hold every point that reaches those
cells (:func:`_patch`). Each recomputed value is the whole build's to the bit:
the same distances, and a minimum does not depend on the order it is taken in
(``tests/test_search_update.py`` checks the patched grid against a fresh one).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from apf_mujoco.planning.binary_heap import grown
from apf_mujoco.planning.geodesic_grid import _clearance_grid
from apf_mujoco.planning.spatial_index import _csr

__all__ = ["SeenGrid", "reserve_grid", "static_clearances"]


@njit(cache=True)
def _tile_index(pts, tile, ntx, nty):
    """The points of each tile, CSR by a counting sort: ``start`` (ntx * nty + 1)
    and ``order`` (point indices, ascending within a tile)."""
    n = pts.shape[0]
    ti = np.empty(n, dtype=np.int64)
    tj = np.empty(n, dtype=np.int64)
    for p in range(n):
        ti[p] = min(max(math.floor(pts[p, 0] / tile), 0), ntx - 1)
        tj[p] = min(max(math.floor(pts[p, 1] / tile), 0), nty - 1)
    return _csr(ti, ti, tj, tj, ntx, nty)


@njit(cache=True)
def _sorted_tile(pts, order, a, b):
    """The points ``pts[order[a:b]]`` sorted by (x, y) (few: an insertion sort)."""
    out = np.empty((b - a, 2))
    for k in range(b - a):
        out[k, 0] = pts[order[a + k], 0]
        out[k, 1] = pts[order[a + k], 1]
    for k in range(1, b - a):
        x, y = out[k, 0], out[k, 1]
        m = k - 1
        while m >= 0 and (out[m, 0] > x or (out[m, 0] == x and out[m, 1] > y)):
            out[m + 1, 0] = out[m, 0]
            out[m + 1, 1] = out[m, 1]
            m -= 1
        out[m + 1, 0] = x
        out[m + 1, 1] = y
    return out


@njit(cache=True)
def _dirty_tiles(old, s_old, o_old, new, s_new, o_new):
    """Which tiles hold different points in ``old`` and ``new`` (as multisets, exactly)."""
    nt = s_old.shape[0] - 1
    dirty = np.zeros(nt, dtype=np.bool_)
    for t in range(nt):
        a0, b0 = s_old[t], s_old[t + 1]
        a1, b1 = s_new[t], s_new[t + 1]
        if b0 - a0 != b1 - a1:
            dirty[t] = True
            continue
        if b0 == a0:
            continue
        p = _sorted_tile(old, o_old, a0, b0)
        q = _sorted_tile(new, o_new, a1, b1)
        for k in range(b0 - a0):
            if p[k, 0] != q[k, 0] or p[k, 1] != q[k, 1]:
                dirty[t] = True
                break
    return dirty


@njit(cache=True)
def _patch(clr, static, pts, start, order, dirty, tile, ntx, nty, h, r, cap, pad):
    """Recompute the cells of ``clr`` (padded, as :func:`_clearance_grid` builds
    it) that the points of each ``dirty`` tile can reach, from ``static`` and
    the points ``pts`` of the 3 x 3 tiles round it; the padded flat indices of
    the cells whose value changed, and their values before."""
    Hp, Wp = clr.shape
    nx, ny = Wp - 2 * pad, Hp - 2 * pad
    e = cap + r + h  # a point changes the cells of its box [c - e, c + e]
    changed = np.empty(1024, dtype=np.int64)
    was = np.empty(1024)
    n_changed = 0
    for t in range(ntx * nty):
        if not dirty[t]:
            continue
        ti, tj = t % ntx, t // ntx
        i0 = max(0, int((ti * tile - e) // h) - 1)
        i1 = min(nx - 1, int(((ti + 1) * tile + e) // h) + 1)
        j0 = max(0, int((tj * tile - e) // h) - 1)
        j1 = min(ny - 1, int(((tj + 1) * tile + e) // h) + 1)
        if i1 < i0 or j1 < j0:
            continue
        buf = np.empty((j1 - j0 + 1, i1 - i0 + 1))
        for j in range(j0, j1 + 1):
            for i in range(i0, i1 + 1):
                buf[j - j0, i - i0] = static[j + pad, i + pad]
        for sj in range(max(0, tj - 1), min(nty, tj + 2)):
            for si in range(max(0, ti - 1), min(ntx, ti + 2)):
                s = sj * ntx + si
                for a in range(start[s], start[s + 1]):
                    p = order[a]
                    cx, cy = pts[p, 0], pts[p, 1]
                    pi0 = max(i0, max(0, int((cx - e) // h)))
                    pi1 = min(i1, min(nx - 1, int((cx + e) // h)))
                    pj0 = max(j0, max(0, int((cy - e) // h)))
                    pj1 = min(j1, min(ny - 1, int((cy + e) // h)))
                    for j in range(pj0, pj1 + 1):
                        y = (j + 0.5) * h
                        for i in range(pi0, pi1 + 1):
                            x = (i + 0.5) * h
                            d = math.sqrt((x - cx) ** 2 + (y - cy) ** 2) - 0.0 - r
                            if d < buf[j - j0, i - i0]:
                                buf[j - j0, i - i0] = d
        for j in range(j0, j1 + 1):
            for i in range(i0, i1 + 1):
                v = buf[j - j0, i - i0]
                if v != clr[j + pad, i + pad]:
                    changed = grown(changed, n_changed)
                    was = grown(was, n_changed)
                    changed[n_changed] = (j + pad) * Wp + i + pad
                    was[n_changed] = clr[j + pad, i + pad]
                    clr[j + pad, i + pad] = v
                    n_changed += 1
    return changed[:n_changed].copy(), was[:n_changed].copy()


#: Static parts of recent maps' grids: ``(key, boxes, circles, grid)``, the newest last.
_STATIC: list[tuple[tuple, np.ndarray, np.ndarray, np.ndarray]] = []
_STATIC_KEPT = 2


def static_clearances(
    boxes: np.ndarray,
    circles: np.ndarray,
    size: tuple[float, float],
    radius: float,
    h: float,
    cap: float,
    pad: int,
) -> np.ndarray:
    """The clearance grid of the border and the static shapes alone (no sensed
    points), built once per map and kept for the next views (read only)."""
    ny = math.ceil(size[1] / h)
    nx = math.ceil(size[0] / h)
    key = (float(size[0]), float(size[1]), float(radius), float(h), float(cap), int(pad))
    for k, b, c, grid in _STATIC:
        if k == key and np.array_equal(b, boxes) and np.array_equal(c, circles):
            return grid
    grid = _clearance_grid(
        boxes, circles, float(size[0]), float(size[1]), float(radius), float(h), nx, ny,
        float(cap), int(pad),
    )  # fmt: skip
    grid.setflags(write=False)
    _STATIC.append((key, boxes.copy(), circles.copy(), grid))
    del _STATIC[:-_STATIC_KEPT]
    return grid


#: Grid arrays of seen grids no longer used, by shape, for the next ones: a
#: fresh million-cell array costs more to fault in (10 ms) than to fill.
_SPARE: dict[tuple[int, ...], list[np.ndarray]] = {}
_SPARE_KEPT = 2


def _buffer(shape: tuple[int, ...]) -> np.ndarray:
    """An array of ``shape`` for a new grid: a spare one, or a new one."""
    spare = _SPARE.get(shape)
    return spare.pop() if spare else np.empty(shape)


def reserve_grid(shape: tuple[int, ...]) -> None:
    """Fault in a spare grid array of ``shape`` now (a sensed episode's preparation)."""
    spare = _SPARE.setdefault(tuple(shape), [])
    if not spare:
        spare.append(np.zeros(shape))


class SeenGrid:
    """One clearance grid of a seen map, moved on from view to view by patching
    (module docstring). Made from the grid of a first view; :meth:`patch` gives
    it the points of the next view and returns the cells whose value changed."""

    def __init__(
        self,
        clr: np.ndarray,
        points: np.ndarray,
        boxes: np.ndarray,
        circles: np.ndarray,
        size: tuple[float, float],
        radius: float,
        h: float,
        cap: float,
        pad: int,
    ) -> None:
        self.clr = _buffer(clr.shape)
        np.copyto(self.clr, clr)
        self.h, self.cap, self.pad, self.radius = float(h), float(cap), int(pad), float(radius)
        self._boxes, self._circles, self._size = boxes, circles, size
        self._static = static_clearances(boxes, circles, size, radius, h, cap, pad)
        if self._static.shape != clr.shape:
            raise ValueError(f"SeenGrid: a grid of shape {clr.shape}, not {self._static.shape}")
        e = self.cap + self.radius + self.h
        # a tile's cells and the points that reach them lie in its 3 x 3 tiles
        self._tile = max(1.0, 2.0 * (e + 2.0 * self.h))
        self._ntx = max(1, math.ceil(size[0] / self._tile))
        self._nty = max(1, math.ceil(size[1] / self._tile))
        self._points = self._contiguous(points)
        self._index = _tile_index(self._points, self._tile, self._ntx, self._nty)
        #: Which tiles the last :meth:`patch` found changed.
        self.dirty = np.zeros(self._ntx * self._nty, dtype=np.bool_)

    def __del__(self) -> None:  # its array serves the next grid of its shape
        spare = _SPARE.setdefault(self.clr.shape, []) if isinstance(_SPARE, dict) else None
        if spare is not None and len(spare) < _SPARE_KEPT:  # (not at interpreter exit)
            spare.append(self.clr)

    @staticmethod
    def _contiguous(points: np.ndarray) -> np.ndarray:
        return np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 2))

    def fits(self, boxes: np.ndarray, circles: np.ndarray, size, radius: float) -> bool:
        """Whether a view of these static shapes, world size and robot radius is of this grid."""
        return (
            tuple(size) == tuple(self._size)
            and float(radius) == self.radius
            and np.array_equal(boxes, self._boxes)
            and np.array_equal(circles, self._circles)
        )

    def patch(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Move the grid on to the sensed ``points``; the padded flat indices of the
        cells whose clearance changed, and their clearances before."""
        pts = self._contiguous(points)
        index = _tile_index(pts, self._tile, self._ntx, self._nty)
        dirty = _dirty_tiles(self._points, *self._index, pts, *index)
        changed, was = _patch(
            self.clr, self._static, pts, index[0], index[1], dirty, self._tile, self._ntx,
            self._nty, self.h, self.radius, self.cap, self.pad,
        )  # fmt: skip
        self._points, self._index, self.dirty = pts, index, dirty
        return changed, was

    def unchanged_near(self, x: float, y: float, radius: float) -> bool:
        """Whether the last :meth:`patch` changed no sensed point within ``radius``
        of ``(x, y)`` (nor, so, any cell clearance there)."""
        t = self._tile
        i0, i1 = math.floor((x - radius) / t), math.floor((x + radius) / t)
        j0, j1 = math.floor((y - radius) / t), math.floor((y + radius) / t)
        i0, i1 = max(0, min(i0, self._ntx - 1)), max(0, min(i1, self._ntx - 1))
        j0, j1 = max(0, min(j0, self._nty - 1)), max(0, min(j1, self._nty - 1))
        near = self.dirty.reshape(self._nty, self._ntx)[j0 : j1 + 1, i0 : i1 + 1]
        return not bool(near.any())
