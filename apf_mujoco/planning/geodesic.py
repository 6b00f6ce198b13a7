"""The way to the goal on a known map: the geodesic escape (rules ``"ours"``).

The paper escapes a local minimum by following the blocking wall on its
*shorter side* -- the side with the shorter way round to where the line
robot->goal leaves that obstacle (Section 3.3, Fig. 7) -- and leaves it "until
it escapes from the local minima". On the maps users bring (mazes, rooms,
dense grids) that side is measured on the wrong thing: the shorter way round
one obstacle is often the longer way to the goal, and the walls that touch the
border form one ring whose far end is the far side of the map.

With a known map we measure the side on the map itself. The *geodesic* -- the
shortest way from the stop to the goal that keeps the wall clearance -- runs
along the walls on the side that is shorter to the goal, and it leaves each
wall where the way to the goal leaves it. The escape follows it, and hands
back to the APF where the way leaves its last wall: from there the way to the
goal is the straight line, which is what the APF follows. The geodesic is
measured on a grid (:func:`geodesic_field`: clearances of the cell centres,
then Dijkstra from the goal over 16 neighbours, which keeps the metric within
3 % of Euclidean) and pulled taut on the exact geometry (the regression search
of Section 3.4, with ``tuning.rs_tolerance_fraction``), so its points are
checked against the true obstacles, never against the grid. Where the grid
does not connect the stop to the goal (a passage narrower than its cells) the
escape is the paper's wall-following.

``--rules paper`` never calls this module.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numba import njit

from apf_mujoco.planning.binary_heap import grown, heap_pop, heap_push, heapify
from apf_mujoco.planning.corridor import CoarseGraph, Corridor, coarse_graph
from apf_mujoco.planning.geometry import _box_feature, segment_clearance
from apf_mujoco.planning.scenario import Params, Tuning
from apf_mujoco.planning.world import WorldView

__all__ = ["GeodesicField", "geodesic_escape", "geodesic_field", "geodesic_way", "way_on"]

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
def _to_box(c, W, pad, h, box):
    """Distance (m) from the centre of the padded cell ``c`` (grid ``W`` cells
    wide) to the rectangle ``box`` = [x0, y0, x1, y1] (0 inside it)."""
    x = (c % W - pad + 0.5) * h
    y = (c // W - pad + 0.5) * h
    dx = max(box[0] - x, 0.0, x - box[2])
    dy = max(box[1] - y, 0.0, y - box[3])
    return math.sqrt(dx * dx + dy * dy)


@njit(cache=True)
def _rekey(hk, hv, size, dist, W, pad, h, box):
    """Key the heap's entries for a new target ``box``, and heapify."""
    for k in range(size):
        hk[k] = dist[hv[k]] + _to_box(hv[k], W, pad, h, box)
    heapify(hk, hv, size)


@njit(cache=True)
def _focused_search(
    clr, margin, D0, cost, dist, nxt, done, hk, hv, state, touched, delta, via1, via2,
    length, h, W, pad, mark, stamp, targets, allowed, bound, box, max_settled,
):  # fmt: skip
    """:func:`_search` in A*'s order: the queue is a binary heap keyed by the
    distance from the goal plus the straight distance on to the bounding
    ``box`` of the targets. That is a lower bound of the way on (a move costs
    at least its length) which changes by at most a move's length from cell to
    cell, so a settled cell's distance is exact, as in Dijkstra's order; the
    search stops once the least key passes ``bound``, or after ``max_settled``
    cells (a work budget; negative: none). ``state`` holds [heap
    entries, cells touched]; ``touched`` lists every cell whose distance was
    set. Returns the heap, ``touched`` (grown if needed) and how many cells it
    settled."""
    size, n_touched = state[0], state[1]
    left = _mark_targets(targets, done, mark, stamp)
    nm = delta.shape[0]
    settled = 0
    while size > 0 and left > allowed and hk[0] <= bound and settled != max_settled:
        _, c = heap_pop(hk, hv, size)
        size -= 1
        if done[c]:
            continue
        done[c] = True
        settled += 1
        if mark[c] == stamp:
            left -= 1
        d = dist[c]
        fc = _cost_factor(clr[c], D0, cost)
        for mv in range(nm):
            cc = c + delta[mv]
            if done[cc]:
                continue
            nd = d + _move_cost(clr, margin, D0, cost, c, cc, via1[mv], via2[mv], length[mv], fc)
            if nd < dist[cc]:
                if dist[cc] == np.inf:
                    touched = grown(touched, n_touched)
                    touched[n_touched] = cc
                    n_touched += 1
                dist[cc] = nd
                nxt[cc] = c
                hk = grown(hk, size)
                hv = grown(hv, size)
                heap_push(hk, hv, size, nd + _to_box(cc, W, pad, h, box), cc)
                size += 1
    state[0], state[1] = size, n_touched
    return hk, hv, touched, settled


@njit(cache=True, inline="always")
def _mark_targets(targets, done, mark, stamp):
    """Mark the unsettled ``targets`` with ``stamp``; how many there are."""
    left = 0
    for t in targets:
        if not done[t] and mark[t] != stamp:
            mark[t] = stamp
            left += 1
    return left


@njit(cache=True, inline="always")
def _move_cost(clr, margin, D0, cost, c, cc, via1, via2, length, fc):
    """The cost of the move ``c -> cc`` (through ``c + via1`` and ``c + via2``)
    of ``length``: ``inf`` unless all three cells are free (``clr >= margin``),
    else the length times the mean cost factor of ``c`` (``fc``) and ``cc``."""
    if not (clr[cc] >= margin and clr[c + via1] >= margin and clr[c + via2] >= margin):
        return np.inf
    return length * (fc + _cost_factor(clr[cc], D0, cost))


#: Slots of the bucket queue's ring: a move spans at most 5 buckets (see :func:`_search`).
_SLOTS = 8


@njit(cache=True)
def _search(
    clr, margin, D0, cost, dist, nxt, done, head, e_node, e_next, state, delta, via1, via2,
    length, h, mark, stamp, targets, allowed, bound, in_corridor, piece, corridor,
):  # fmt: skip
    """Go on with Dijkstra's search from the goal until at most ``allowed`` of
    the ``targets`` (padded cells) are unsettled, or every cell within ``bound``
    of the goal is settled, or nothing is left. A settled cell's ``dist`` is its
    geodesic distance to the goal and ``nxt`` the cell one move closer; a
    search stopped and resumed settles the cells in the order one search would.

    A cell is free where its clearance ``clr`` (padded, flat) is at least
    ``margin``; a move costs its length times the mean :func:`_cost_factor` of its
    two cells (>= 1); a diagonal or knight's move needs the cells it passes
    through free as well. With ``in_corridor``, only cells whose ``piece`` is
    in the ``corridor`` (:mod:`apf_mujoco.planning.corridor`) are entered.
    The queue is a ring of buckets of width ``h``, the least move cost: a move
    from a cell of bucket b lands in bucket b + 1 or later, so the cells of one
    bucket cannot improve each other and settling bucket after bucket is exact.
    A move costs at most ``0.5 h sqrt(5) * 4 < 5 h``: it spans at most 5 buckets.
    ``state`` holds [current bucket, entries in use, live entries]. Returns the
    entry lists (grown if needed) and how many cells it settled."""
    cur, n_entries, live = state[0], state[1], state[2]
    left = _mark_targets(targets, done, mark, stamp)
    nm = delta.shape[0]
    settled = 0
    while live > 0 and left > allowed and cur * h <= bound:
        slot = cur % _SLOTS
        e = head[slot]
        head[slot] = -1
        while e >= 0 and left > allowed:
            c = e_node[e]
            e = e_next[e]
            live -= 1
            if done[c]:
                continue
            done[c] = True
            settled += 1
            if mark[c] == stamp:
                left -= 1
            d = dist[c]
            fc = _cost_factor(clr[c], D0, cost)
            for mv in range(nm):
                cc = c + delta[mv]
                if done[cc] or (in_corridor and not corridor[piece[cc]]):
                    continue
                nd = d + _move_cost(
                    clr, margin, D0, cost, c, cc, via1[mv], via2[mv], length[mv], fc
                )
                if nd < dist[cc]:
                    dist[cc] = nd
                    nxt[cc] = c
                    b = max(int(nd / h), cur + 1)
                    e_node = grown(e_node, n_entries)
                    e_next = grown(e_next, n_entries)
                    s2 = b % _SLOTS
                    e_node[n_entries] = cc
                    e_next[n_entries] = head[s2]
                    head[s2] = n_entries
                    n_entries += 1
                    live += 1
        if e >= 0:  # stopped inside the bucket: keep the rest of it for later
            head[slot] = e
            break
        cur += 1
    state[0], state[1], state[2] = cur, n_entries, live
    return e_node, e_next, settled


@njit(cache=True)
def _pull_taut(pts, clr, D0, keep_fraction, w):
    """Greedy shortcuts of the grid way ``pts`` (RS, Section 3.4): a chord may
    replace a stretch of the way when it keeps ``keep_fraction`` of the clearance
    the stretch had (at most ``D0``; ``clr`` per point). Indices of the kept points."""
    n = pts.shape[0]
    idx = np.empty(max(n, 1), dtype=np.int64)
    idx[0] = 0
    m = 1
    a = 0
    while a < n - 1:
        j = a + 1
        low = min(D0, clr[a], clr[j])
        while j + 1 < n:
            need = min(low, clr[j + 1])
            c = segment_clearance(pts[a, 0], pts[a, 1], pts[j + 1, 0], pts[j + 1, 1], w)
            if c < keep_fraction * need:
                break
            low = need
            j += 1
        idx[m] = j
        m += 1
        a = j
    return idx[:m]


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
            if dd > radius or segment_clearance(px, py, cx, cy, w) < min_clear:
                continue
            cells[m] = j * nx + i
            dists[m] = dd
            m += 1
    return cells[:m], dists[:m]


#: The piece labels and corridor of a search without a corridor (never read).
_NO_CORRIDOR = (np.zeros(1, dtype=np.int32), np.zeros(1, dtype=np.bool_))

#: The padding of the search grid (a knight's move reaches 2 cells out): no bounds checks.
_PAD = 2


class _Scratch:
    """The per-cell arrays of one search: distances, next cells, settled flags
    and the marks of the cells asked about (compared with ``stamp``)."""

    def __init__(self, n: int) -> None:
        # filled, not np.zeros/np.empty: every page is touched now, not in a search
        self.dist = np.full(n, np.inf)
        self.nxt = np.full(n, -1, dtype=np.int64)  # written before it is read
        self.done = np.full(n, False)
        self.mark = np.full(n, 0, dtype=np.int64)
        self.stamp = 0
        self.owner: GeodesicField | None = None

    def clear(self, touched: np.ndarray) -> None:
        """Undo a search that set the distances of ``touched`` (and no others)."""
        self.dist[touched] = np.inf
        self.done[touched] = False


#: Cells of search arrays a pool keeps per grid size (some 25 bytes each).
_POOL_CELLS = 2_000_000


class _ScratchPool:
    """A grid's per-cell arrays, reused by the fields of its goals: a million
    cells take some 25 MB, and filling fresh memory costs more than a search
    in a corridor. The fields of the ``size`` goals used last keep theirs
    (default: as many as :data:`_POOL_CELLS` cells hold, 2 to 16)."""

    def __init__(self, n: int, size: int | None = None) -> None:
        self.n = n
        self.size = size if size is not None else max(2, min(16, _POOL_CELLS // max(n, 1)))
        self.sets: list[_Scratch] = []

    def reserve(self) -> None:
        """Allocate two sets now (a map's preparation), not at the first searches."""
        while len(self.sets) < min(self.size, 2):
            self.sets.append(_Scratch(self.n))

    def acquire(self, field: GeodesicField) -> _Scratch:
        """A cleared set of arrays for ``field`` (taken from the field used longest ago)."""
        free = [s for s in self.sets if s.owner is None]
        if free:
            s = free[0]
            self.sets.remove(s)
        elif len(self.sets) < self.size:
            s = _Scratch(self.n)
        else:
            s = self.sets.pop(0)
            if s.owner is not None:
                s.clear(s.owner._touched())
                s.owner._release()
        s.owner = field
        self.sets.append(s)
        return s

    def used(self, s: _Scratch) -> None:
        """``s`` was used now (the last to be taken back)."""
        self.sets.remove(s)
        self.sets.append(s)


class GeodesicField:
    """Geodesic distances to ``goal`` on a grid of cell size ``h``, and each
    cell's next cell towards it, found on demand: :meth:`settle` goes on with one
    search from the goal, stopped as soon as the cells asked about are settled
    and resumed by the next question, so a question costs the cells nearer the
    goal than those asked about, not the whole map. ``clearance`` is the C-space
    clearance of each cell centre (capped at ``D0``); cells below ``margin`` are
    not free.

    Cells are numbered row by row, ``j * nx + i`` (``free`` is ``(ny, nx)``).
    """

    def __init__(
        self,
        goal: np.ndarray,
        h: float,
        margin: float,
        D0: float,
        cost: float,
        clearance: np.ndarray,
        seeds: np.ndarray,
        seed_dist: np.ndarray,
        graph: CoarseGraph | None = None,
        pool: _ScratchPool | None = None,
        focused: bool = False,
    ) -> None:
        """``clearance``: of the cell centres, padded by ``_PAD`` cells of ``-inf``
        (:func:`_clearance_grid`); ``seeds``: the cells that see the goal, at
        ``seed_dist``; ``D0``, ``cost``: the cost factor (:func:`_cost_factor`);
        ``graph``: the map's :class:`~apf_mujoco.planning.corridor.CoarseGraph`
        of this grid, to keep each search to a corridor (``None``: the whole grid);
        ``pool``: the grid's per-cell arrays, shared by the fields of its goals;
        ``focused``: search in A*'s order towards the cells asked about
        (:func:`_focused_search`: the same distances, fewer cells where the way is
        mostly open)."""
        self.goal, self.h, self.margin = goal, h, margin
        self._D0, self._cost = float(D0), float(cost)
        self._clr = clearance
        self._clr_flat = clearance.ravel()
        self._W = W = clearance.shape[1]
        self.shape = (clearance.shape[0] - 2 * _PAD, W - 2 * _PAD)
        self._tables = _move_tables(W, h, _MOVES)
        self._seeds = self._padded(seeds)
        self._seed_dist = np.asarray(seed_dist, dtype=np.float64)
        self.corridor: Corridor | None = None
        if graph is not None:
            pieces = graph.label[self._seeds]
            ok = pieces >= 0
            centres = graph.centres[pieces[ok]]
            # the seeds' pieces, at the way through their nearest seed cell
            d = self._seed_dist[ok] + np.hypot(*(centres - self.centres(seeds[ok])).T)
            self.corridor = Corridor(graph, pieces[ok].astype(np.int64), d)
        self.focused = bool(focused) and graph is None
        #: Focused searches: cells the search may still settle before it stops
        #: for now (``None``: no budget), and whether it stopped so, unfinished
        #: (asked again, it goes on where it stopped).
        self.budget: int | None = None
        self.exhausted = False
        self._pool = pool if pool is not None else _ScratchPool(self._clr_flat.shape[0])
        self._scratch: _Scratch | None = None
        self._e_node = np.zeros(0, dtype=np.int64)
        self._state = np.zeros(3, dtype=np.int64)

    def _arrays(self) -> _Scratch:
        """The per-cell arrays of this search, from the grid's pool; taken back
        from another goal's field (which then starts over when asked again), the
        search starts over from the seeds."""
        s = self._scratch
        if s is None or s.owner is not self:
            s = self._scratch = self._pool.acquire(self)
            self._start()
        elif self._pool.sets[-1] is not s:
            self._pool.used(s)
        return s

    def _release(self) -> None:
        """Give the per-cell arrays back (another field took them), and the queue
        with them: the next question starts the search over."""
        self._scratch = None
        self._e_node = np.zeros(0, dtype=np.int64)
        self._e_next = self._hk = self._hv = None
        self._state = np.zeros(3, dtype=np.int64)

    def _touched(self) -> np.ndarray:
        """Every cell whose distance this search has set (the queue's entries)."""
        return self._e_node[: self._state[1]]

    def _reset(self) -> None:
        """Nothing settled any more (this field holds its arrays): the seeds in the queue."""
        self._scratch.clear(self._touched())
        self._start()

    def _start(self) -> None:
        s = self._scratch
        h = self.h
        p = self._seeds
        np.minimum.at(s.dist, p, self._seed_dist)
        s.nxt[p] = -1
        p = np.unique(p)
        self._settled = 0
        if self.focused:
            self._box = np.full(4, np.nan)  # keyed for the first targets asked about
            cap = max(1024, 8 * len(p))
            self._hk = np.zeros(cap)
            self._hv = np.zeros(cap, dtype=np.int64)
            self._hv[: len(p)] = p
            self._e_node = np.empty(cap, dtype=np.int64)
            self._e_node[: len(p)] = p
            self._state = np.array([len(p), len(p), 0], dtype=np.int64)
            return
        cur = int(s.dist[p].min() / h)
        slots = np.minimum(s.dist[p] / h, cur + _SLOTS - 1).astype(np.int64) % _SLOTS
        self._head = np.full(_SLOTS, -1, dtype=np.int64)
        cap = max(1024, 8 * len(p))
        self._e_node = np.empty(cap, dtype=np.int64)
        self._e_next = np.empty(cap, dtype=np.int64)
        for k, (c, slot) in enumerate(zip(p, slots, strict=True)):
            self._e_node[k] = c
            self._e_next[k] = self._head[slot]
            self._head[slot] = k
        self._state = np.array([cur, len(p), len(p)], dtype=np.int64)

    def focus(self, cells: np.ndarray) -> None:
        """Widen the corridor to hold the ways from ``cells`` to the goal; the
        search begins anew when it had settled cells in a narrower one (a no-op
        without a corridor, or when it holds them already)."""
        if self.corridor is None:
            return
        pieces = self.corridor.graph.pieces_of(self._padded(cells))
        if self.corridor.covers(pieces):
            return
        self.corridor.widen(pieces)
        if self._scratch is not None and self._scratch.owner is self and self._settled:
            self._reset()

    @property
    def clearance(self) -> np.ndarray:
        """The C-space clearance of each cell centre, ``(ny, nx)`` (capped at ``D0``)."""
        return self._clr[_PAD:-_PAD, _PAD:-_PAD]

    @property
    def free(self) -> np.ndarray:
        """Which cells are free (clearance >= ``margin``), ``(ny, nx)``."""
        return self.clearance >= self.margin

    @property
    def settled(self) -> int:
        """How many cells are settled so far (the work done: for the benchmarks)."""
        if self._scratch is None or self._scratch.owner is not self:
            return 0
        return self._settled

    def _padded(self, cells: np.ndarray) -> np.ndarray:
        j, i = np.divmod(np.asarray(cells, dtype=np.int64), self.shape[1])
        return (j + _PAD) * self._W + i + _PAD

    def _unpadded(self, p: np.ndarray) -> np.ndarray:
        j, i = np.divmod(np.asarray(p, dtype=np.int64), self._W)
        return (j - _PAD) * self.shape[1] + i - _PAD

    def centres(self, cells: np.ndarray) -> np.ndarray:
        """The centres (m) of the cells numbered ``cells``."""
        nx = self.shape[1]
        j, i = np.divmod(np.asarray(cells, dtype=np.int64), nx)
        return np.column_stack([(i + 0.5) * self.h, (j + 0.5) * self.h])

    def settle(self, cells: np.ndarray, *, bound: float = math.inf, allowed: int = 0) -> None:
        """Search on until at most ``allowed`` of ``cells`` are unsettled, or every
        unsettled one is farther than ``bound`` from the goal, or none is reachable."""
        cells = np.unique(np.asarray(cells, dtype=np.int64))
        if len(cells) == 0:
            return
        self.focus(cells)
        sc = self._arrays()
        targets = self._padded(cells)
        if int(np.count_nonzero(~sc.done[targets])) <= allowed:
            return
        sc.stamp += 1
        if self.focused:
            self._settled += self._settle_focused(sc, targets, allowed, bound)
            return
        delta, via1, via2, length = self._tables
        if self.corridor is None:
            piece, corridor = _NO_CORRIDOR
        else:
            piece, corridor = self.corridor.graph.label, self.corridor.allowed
        self._e_node, self._e_next, settled = _search(
            self._clr_flat, self.margin, self._D0, self._cost, sc.dist, sc.nxt, sc.done,
            self._head, self._e_node, self._e_next, self._state, delta, via1, via2, length,
            self.h, sc.mark, sc.stamp, targets, allowed, float(bound),
            self.corridor is not None, piece, corridor,
        )  # fmt: skip
        self._settled += int(settled)

    def _settle_focused(self, sc: _Scratch, targets: np.ndarray, allowed: int, bound) -> int:
        """:meth:`settle` by :func:`_focused_search`, keyed towards ``targets``."""
        cx, cy = self.centres(self._unpadded(targets)).T
        box = np.array([cx.min(), cy.min(), cx.max(), cy.max()])
        size = int(self._state[0])
        if not np.array_equal(box, self._box):
            self._box = box
            _rekey(self._hk, self._hv, size, sc.dist, self._W, _PAD, self.h, box)
        delta, via1, via2, length = self._tables
        self._hk, self._hv, self._e_node, settled = _focused_search(
            self._clr_flat, self.margin, self._D0, self._cost, sc.dist, sc.nxt, sc.done,
            self._hk, self._hv, self._state, self._e_node, delta, via1, via2, length, self.h,
            self._W, _PAD, sc.mark, sc.stamp, targets, allowed, float(bound), box,
            -1 if self.budget is None else self.budget,
        )  # fmt: skip
        if self.budget is not None:
            self.budget -= int(settled)
            if self.budget <= 0 and int(np.count_nonzero(~sc.done[targets])) > allowed:
                self.exhausted = self._state[0] > 0 and self._hk[0] <= bound
        return int(settled)

    def distances(self, cells: np.ndarray) -> np.ndarray:
        """The geodesic distance of each cell to the goal where it is settled,
        else ``inf`` (:meth:`settle` them first)."""
        sc = self._arrays()
        p = self._padded(cells)
        return np.where(sc.done[p], sc.dist[p], np.inf)

    def entry(self, world: WorldView, q: np.ndarray) -> int:
        """The cell through which ``q`` joins the grid: of the free cells ``q``
        reaches in a straight line, the one with the shortest way on; -1 if none."""
        reach = 2.5 * self.h + max(0.0, self.margin - world.clearance(q))
        qx, qy = float(q[0]), float(q[1])
        cells, d = _near_cells(
            qx, qy, reach, self._clr, _PAD, self.margin, self.h, world.kernel, 0.0
        )
        if len(cells) == 0:
            return -1
        self.settle(cells, allowed=len(np.unique(cells)) - 1)  # the first one reached
        total = d + self.distances(cells)
        best = float(total.min())
        if math.isfinite(best) and not self.exhausted:  # then every one that may beat it
            self.settle(cells, bound=best)
            total = d + self.distances(cells)
        if self.exhausted:
            return -1
        k = int(np.argmin(total))
        return int(cells[k]) if math.isfinite(total[k]) else -1

    def cells_to_goal(self, c: int) -> np.ndarray:
        """The cells from the settled cell ``c`` to the goal, one move apart."""
        nxt = self._arrays().nxt
        p = int(self._padded(np.array([c]))[0])
        out = [p]
        while nxt[out[-1]] >= 0:
            out.append(int(nxt[out[-1]]))
        return self._unpadded(np.asarray(out, dtype=np.int64))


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


def _pool(n: int) -> _ScratchPool:
    """The pool of per-cell search arrays for grids of ``n`` cells, shared by
    every view of that grid size: the known map's cases, and the views a
    replanner makes of its seen map step after step."""
    pool = _POOLS.pop(n, None) or _ScratchPool(n)
    _POOLS[n] = pool  # the most recently used last
    while len(_POOLS) > _POOLS_KEPT:
        _POOLS.pop(next(iter(_POOLS)))
    return pool


#: Pools of search arrays by grid size (the most recently used last), at most
#: :data:`_POOLS_KEPT` of them.
_POOLS: dict[int, _ScratchPool] = {}
_POOLS_KEPT = 2


def _big_grid(world: WorldView, tuning: Tuning) -> bool:
    """A grid of more than ``tuning.geodesic_corridor_cells`` cells: there the
    searches are shaped for speed (a corridor on known maps, A*'s order on
    seen maps); smaller grids keep the plain search, and their ways."""
    _, nx, ny = _grid_shape(world, tuning)
    return nx * ny > tuning.geodesic_corridor_cells


def uses_focused_search(world: WorldView, tuning: Tuning) -> bool:
    """Whether the geodesic searches of ``world`` run in A*'s order
    (:func:`_focused_search`): on big grids of views with sensed points."""
    return len(world.points) > 0 and _big_grid(world, tuning)


def uses_corridor(world: WorldView, tuning: Tuning) -> bool:
    """Whether the geodesic searches of ``world`` keep to a corridor
    (:mod:`apf_mujoco.planning.corridor`): on known maps whose grid has more
    than ``tuning.geodesic_corridor_cells`` cells, unless ``geodesic_corridor``
    is switched off."""
    if not tuning.enabled("geodesic_corridor") or len(world.points):
        return False
    return _big_grid(world, tuning)


def map_graph(world: WorldView, params: Params, tuning: Tuning) -> CoarseGraph:
    """The coarse graph of ``world``'s geodesic grid (built once per view)."""
    h, _, _ = _grid_shape(world, tuning)
    margin = max(tuning.min_wall_offset, 0.0)
    key = (h, params.D0, margin, tuning.clearance_cost)
    memo = world.memo("coarse_graph")
    if key not in memo:
        clr = clearance_grid(world, h, params.D0)
        memo[key] = coarse_graph(clr, margin, _PAD, h, params.D0, tuning.clearance_cost)
    return memo[key]


def prepare_geodesic(world: WorldView, params: Params, tuning: Tuning) -> None:
    """Build the map's part of every geodesic search now: the grid's clearances
    and, where the searches keep to a corridor, its coarse graph."""
    h, _, _ = _grid_shape(world, tuning)
    _pool(clearance_grid(world, h, params.D0).size).reserve()
    if uses_corridor(world, tuning):
        map_graph(world, params, tuning)


def geodesic_field(
    world: WorldView, goal: Sequence[float], params: Params, tuning: Tuning
) -> GeodesicField | None:
    """The :class:`GeodesicField` to ``goal`` (memoised per world view), or
    ``None`` when no free cell sees the goal.

    A move costs its length times ``1 + tuning.clearance_cost * (D0 - c) / D0``
    where its clearance ``c`` is below ``D0``: the way keeps ``D0`` from the walls
    where that is cheap, and goes closer -- down to ``tuning.min_wall_offset`` --
    where keeping it would be a detour (gaps narrower than the robot plus ``2 D0``).
    On large known maps (:func:`uses_corridor`) each search keeps to a corridor.
    """
    g = np.asarray(goal, dtype=np.float64)
    h, _, _ = _grid_shape(world, tuning)
    D0 = params.D0
    margin = max(tuning.min_wall_offset, 0.0)
    corridor = uses_corridor(world, tuning)
    key = (float(g[0]), float(g[1]), h, D0, margin, tuning.clearance_cost, corridor)
    memo = world.memo("geodesic")
    if key in memo:
        return memo[key]
    clr = clearance_grid(world, h, D0)
    reach = 2.5 * h + D0
    seeds, seed_d = _near_cells(
        float(g[0]), float(g[1]), reach, clr, _PAD, margin, h, world.kernel, 0.0
    )
    field = None
    if len(seeds):
        graph = map_graph(world, params, tuning) if corridor else None
        # big seen maps (mostly unseen, so open, space) in A*'s order
        field = GeodesicField(
            g, h, margin, D0, tuning.clearance_cost, clr, seeds, seed_d, graph,
            _pool(clr.size), focused=uses_focused_search(world, tuning),
        )  # fmt: skip
    memo[key] = field
    while len(memo) > _FIELDS_KEPT:  # small: the per-cell arrays are the pool's
        memo.pop(next(iter(memo)))
    return field


#: Fields (goals) kept per world view.
_FIELDS_KEPT = 16


def geodesic_way(
    world: WorldView, q: Sequence[float], goal: Sequence[float], params: Params, tuning: Tuning
) -> np.ndarray | None:
    """The geodesic from ``q`` to ``goal`` as a taut polyline (its vertices where
    the way turns round a wall), or ``None`` when the grid does not connect them."""
    field = geodesic_field(world, goal, params, tuning)
    return None if field is None else way_on(field, world, q, params, tuning)


def way_on(
    field: GeodesicField, world: WorldView, q: Sequence[float], params: Params, tuning: Tuning
) -> np.ndarray | None:
    """:func:`geodesic_way` on ``field`` (its grid may be of an earlier view of
    the world than ``world``, on which the way is pulled taut): ``None`` when
    the grid does not connect ``q`` to the goal, or the field's work budget ran
    out first (then ``field.exhausted``)."""
    qa = np.asarray(q, dtype=np.float64)
    g = field.goal
    field.exhausted = False
    c = field.entry(world, qa)
    if c < 0:
        return None
    cells = field.cells_to_goal(c)
    pts = np.vstack([qa[None], field.centres(cells), g[None]])
    j, i = np.divmod(cells, field.shape[1])
    clr = np.concatenate([[world.clearance(qa)], field.clearance[j, i], [world.clearance(g)]])
    keep = 1.0 - tuning.rs_tolerance_fraction
    return pts[_pull_taut(pts, clr, params.D0, keep, world.kernel)]


@dataclass(frozen=True)
class GeodesicEscape:
    """Points of one geodesic escape (from the first step after the stop), and
    whether it ended by leaving the way (else it reached the goal)."""

    points: np.ndarray
    left: bool


def geodesic_escape(
    world: WorldView,
    q: Sequence[float],
    goal: Sequence[float],
    params: Params,
    tuning: Tuning,
    avoid: np.ndarray,
    track: np.ndarray | None = None,
) -> GeodesicEscape | None:
    """Follow the geodesic from the stop ``q`` in steps of ``params.step`` and
    leave where it leaves its last wall: past its last turning point, where the
    way to the goal is a straight line out of every obstacle's repulsion
    (clearance >= ``rho0``, eq. (8)), so the APF follows exactly that line. Never
    leaves within ``tuning.avoid_radius`` of an earlier leave point (``avoid``);
    then it follows the way to the goal itself. ``None``: the grid does not
    connect ``q`` to the goal (use the paper's wall-following).

    ``track``, the APF run that ended at ``q`` (first point first): where the
    way to the goal from an earlier point of it is shorter than going on from
    ``q`` -- the APF walked into a pocket -- the escape walks back along the
    track to that point first (the loop erasure before RS then cuts the spur).
    """
    back = _walk_back(world, q, goal, params, tuning, track)
    start = back[-1] if len(back) else np.asarray(q, dtype=np.float64)
    way = geodesic_way(world, start, goal, params, tuning)
    if way is None:
        return None
    pts = _walk(way, params.step)
    if len(back):
        pts = np.vstack([np.asarray(q, dtype=np.float64)[None], back[:-1], pts])
    if len(pts) < 2 or world.path_clearances(pts).min() <= 0.0:
        return None
    # index in ``pts`` of the last turning point of the way
    last_turn = _last_vertex_index(way, params.step) + len(back)
    g = np.asarray(goal, dtype=np.float64)
    for i in range(max(1, last_turn), len(pts) - 1):
        p = pts[i]
        if float(np.hypot(*(p - g))) <= params.step:
            break
        if len(avoid) and float(np.hypot(*(avoid - p).T).min()) <= tuning.avoid_radius:
            continue
        if world.segment_clearance(p, g) >= params.rho0:
            return GeodesicEscape(pts[1 : i + 1], True)
    return GeodesicEscape(pts[1:], True)


#: Walk back along the track only when that saves more than this fraction of the way.
_WALK_BACK_GAIN = 0.02


def _walk_back(
    world: WorldView,
    q: Sequence[float],
    goal: Sequence[float],
    params: Params,
    tuning: Tuning,
    track: np.ndarray | None,
) -> np.ndarray:
    """The track from ``q`` back to the point of it with the shortest way to the
    goal counted from the track's start (``track[k]`` ... ``track[0]``, reversed
    order, ending at that point); empty when going on from ``q`` is as short."""
    if track is None or len(track) < 3 or not tuning.enabled("walk_back"):
        return np.zeros((0, 2))
    field = geodesic_field(world, goal, params, tuning)
    if field is None:
        return np.zeros((0, 2))
    ny, nx = field.shape
    i = np.clip((track[:, 0] / field.h).astype(np.int64), 0, nx - 1)
    j = np.clip((track[:, 1] / field.h).astype(np.int64), 0, ny - 1)
    cells = j * nx + i
    qa = np.asarray(q, dtype=np.float64)
    field.focus(np.concatenate([cells, _cells_near(field, qa)]))  # one corridor for all
    off = np.hypot(*(track - field.centres(cells)).T)
    walked = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(track, axis=0).T))])
    # only the cells whose way may save the gain need their distance: those
    # nearer the goal than going on from q (all of them if q is cut off)
    c = field.entry(world, qa)  # going on from q: the way through its entry cell
    last = math.inf
    if c >= 0:
        last = walked[-1] + float(np.hypot(*(qa - field.centres([c])[0])))
        last += float(field.distances(np.array([c]))[0])
    field.settle(cells, bound=(1.0 - _WALK_BACK_GAIN) * last)
    total = walked + off + field.distances(cells)
    total[-1] = last
    k = int(np.argmin(total))
    if not math.isfinite(total[-1]):
        return np.zeros((0, 2)) if not math.isfinite(total[k]) else track[k:-1][::-1]
    if k >= len(track) - 2 or total[k] >= (1.0 - _WALK_BACK_GAIN) * total[-1]:
        return np.zeros((0, 2))
    return track[k:-1][::-1]


def _cells_near(field: GeodesicField, q: np.ndarray) -> np.ndarray:
    """The cells of the 5 x 5 block round ``q`` (those its entry is chosen from)."""
    ny, nx = field.shape
    i0, j0 = int(q[0] / field.h), int(q[1] / field.h)
    i = np.clip(np.arange(i0 - 2, i0 + 3), 0, nx - 1)
    j = np.clip(np.arange(j0 - 2, j0 + 3), 0, ny - 1)
    return (j[:, None] * nx + i[None, :]).ravel()


def _walk(way: np.ndarray, step: float) -> np.ndarray:
    """Points every ``step`` along the polyline ``way``, keeping its vertices."""
    out = [way[:1]]
    for a, b in itertools.pairwise(way):
        L = float(np.hypot(*(b - a)))
        k = max(1, math.ceil(L / step - 1e-9))
        t = (np.arange(1, k + 1) / k)[:, None]
        out.append(a + (b - a) * t)
    return np.vstack(out)


def _last_vertex_index(way: np.ndarray, step: float) -> int:
    """Index in :func:`_walk` ``(way, step)`` of the way's last interior vertex (0 if none)."""
    if len(way) <= 2:
        return 0
    idx = 0
    for a, b in itertools.pairwise(way[:-1]):
        L = float(np.hypot(*(b - a)))
        idx += max(1, math.ceil(L / step - 1e-9))
    return idx
