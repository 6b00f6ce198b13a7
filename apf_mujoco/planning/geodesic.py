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

from apf_mujoco.planning.geometry import _box_feature, segment_clearance
from apf_mujoco.planning.scenario import Params, Tuning
from apf_mujoco.planning.world import WorldView

__all__ = ["GeodesicField", "geodesic_escape", "geodesic_field", "geodesic_way"]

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


#: Slots of the bucket queue's ring: a move spans at most 5 buckets (see :func:`_search`).
_SLOTS = 8


@njit(cache=True)
def _search(
    clr, margin, D0, cost, dist, nxt, done, head, e_node, e_next, state, delta, via1, via2,
    length, h, mark, stamp, targets, allowed, bound,
):  # fmt: skip
    """Go on with Dijkstra's search from the goal until at most ``allowed`` of
    the ``targets`` (padded cells) are unsettled, or every cell within ``bound``
    of the goal is settled, or nothing is left. A settled cell's ``dist`` is its
    geodesic distance to the goal and ``nxt`` the cell one move closer; a
    search stopped and resumed settles the cells in the order one search would.

    A cell is free where its clearance ``clr`` (padded, flat) is at least
    ``margin``; a move costs its length times the mean :func:`_cost_factor` of its
    two cells (>= 1); a diagonal or knight's move needs the cells it passes
    through free as well.
    The queue is a ring of buckets of width ``h``, the least move cost: a move
    from a cell of bucket b lands in bucket b + 1 or later, so the cells of one
    bucket cannot improve each other and settling bucket after bucket is exact.
    A move costs at most ``0.5 h sqrt(5) * 4 < 5 h``: it spans at most 5 buckets.
    ``state`` holds [current bucket, entries in use, live entries]. Returns the
    entry lists (grown if needed)."""
    cur, n_entries, live = state[0], state[1], state[2]
    left = 0
    for t in targets:
        if not done[t] and mark[t] != stamp:
            mark[t] = stamp
            left += 1
    cap = e_node.shape[0]
    nm = delta.shape[0]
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
            if mark[c] == stamp:
                left -= 1
            d = dist[c]
            fc = _cost_factor(clr[c], D0, cost)
            for mv in range(nm):
                cc = c + delta[mv]
                if done[cc] or not (
                    clr[cc] >= margin
                    and clr[c + via1[mv]] >= margin
                    and clr[c + via2[mv]] >= margin
                ):
                    continue
                nd = d + length[mv] * (fc + _cost_factor(clr[cc], D0, cost))
                if nd < dist[cc]:
                    dist[cc] = nd
                    nxt[cc] = c
                    b = max(int(nd / h), cur + 1)
                    if n_entries == cap:
                        cap *= 2
                        grown = np.empty(cap, dtype=np.int64)
                        grown[:n_entries] = e_node[:n_entries]
                        e_node = grown
                        grown = np.empty(cap, dtype=np.int64)
                        grown[:n_entries] = e_next[:n_entries]
                        e_next = grown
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
    return e_node, e_next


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


#: The padding of the search grid (a knight's move reaches 2 cells out): no bounds checks.
_PAD = 2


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
    ) -> None:
        """``clearance``: of the cell centres, padded by ``_PAD`` cells of ``-inf``
        (:func:`_clearance_grid`); ``seeds``: the cells that see the goal, at
        ``seed_dist``; ``D0``, ``cost``: the cost factor (:func:`_cost_factor`)."""
        self.goal, self.h, self.margin = goal, h, margin
        self._D0, self._cost = float(D0), float(cost)
        self._clr = clearance
        self._clr_flat = clearance.ravel()
        self._W = W = clearance.shape[1]
        self.shape = (clearance.shape[0] - 2 * _PAD, W - 2 * _PAD)
        n = self._clr_flat.shape[0]
        self._dist = np.full(n, np.inf)
        # written before it is read: a cell's next cell once it is reached (-1 at the seeds)
        self._nxt = np.empty(n, dtype=np.int64)
        self._done = np.zeros(n, dtype=np.bool_)
        self._mark = np.zeros(n, dtype=np.int64)
        self._stamp = 0
        self._tables = _move_tables(W, h, _MOVES)
        # the seeds (cells that see the goal, within 2.5 cells of the first one)
        p = self._padded(seeds)
        np.minimum.at(self._dist, p, seed_dist)
        self._nxt[p] = -1
        p = np.unique(p)
        cur = int(self._dist[p].min() / h)
        slots = np.minimum(self._dist[p] / h, cur + _SLOTS - 1).astype(np.int64) % _SLOTS
        self._head = np.full(_SLOTS, -1, dtype=np.int64)
        cap = max(1024, 8 * len(p))
        self._e_node = np.empty(cap, dtype=np.int64)
        self._e_next = np.empty(cap, dtype=np.int64)
        for k, (c, slot) in enumerate(zip(p, slots, strict=True)):
            self._e_node[k] = c
            self._e_next[k] = self._head[slot]
            self._head[slot] = k
        self._state = np.array([cur, len(p), len(p)], dtype=np.int64)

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
        return int(np.count_nonzero(self._done))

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
        targets = self._padded(cells)
        if int(np.count_nonzero(~self._done[targets])) <= allowed:
            return
        self._stamp += 1
        delta, via1, via2, length = self._tables
        self._e_node, self._e_next = _search(
            self._clr_flat, self.margin, self._D0, self._cost, self._dist, self._nxt,
            self._done, self._head, self._e_node, self._e_next, self._state, delta, via1,
            via2, length, self.h, self._mark, self._stamp, targets, allowed, float(bound),
        )  # fmt: skip

    def distances(self, cells: np.ndarray) -> np.ndarray:
        """The geodesic distance of each cell to the goal where it is settled,
        else ``inf`` (:meth:`settle` them first)."""
        p = self._padded(cells)
        return np.where(self._done[p], self._dist[p], np.inf)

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
        if math.isfinite(best):  # then every one that may beat it
            self.settle(cells, bound=best)
            total = d + self.distances(cells)
        k = int(np.argmin(total))
        return int(cells[k]) if math.isfinite(total[k]) else -1

    def cells_to_goal(self, c: int) -> np.ndarray:
        """The cells from the settled cell ``c`` to the goal, one move apart."""
        nxt = self._nxt
        p = int(self._padded(np.array([c]))[0])
        out = [p]
        while nxt[out[-1]] >= 0:
            out.append(int(nxt[out[-1]]))
        return self._unpadded(np.asarray(out, dtype=np.int64))


def _grid_shape(world: WorldView, tuning: Tuning) -> tuple[float, int, int]:
    W, H = world.size
    h = max(tuning.geodesic_cell, math.sqrt(W * H / tuning.geodesic_max_cells))
    return h, math.ceil(W / h), math.ceil(H / h)


def geodesic_field(
    world: WorldView, goal: Sequence[float], params: Params, tuning: Tuning
) -> GeodesicField | None:
    """The :class:`GeodesicField` to ``goal`` (memoised per world view), or
    ``None`` when no free cell sees the goal.

    A move costs its length times ``1 + tuning.clearance_cost * (D0 - c) / D0``
    where its clearance ``c`` is below ``D0``: the way keeps ``D0`` from the walls
    where that is cheap, and goes closer -- down to ``tuning.min_wall_offset`` --
    where keeping it would be a detour (gaps narrower than the robot plus ``2 D0``).
    """
    g = np.asarray(goal, dtype=np.float64)
    h, nx, ny = _grid_shape(world, tuning)
    D0 = params.D0
    margin = max(tuning.min_wall_offset, 0.0)
    key = (float(g[0]), float(g[1]), h, D0, margin, tuning.clearance_cost)
    memo = world.memo("geodesic")
    if key in memo:
        return memo[key]
    k = world.kernel
    circles = k.circles
    if len(k.points):  # sensed points: circles of radius 0
        circles = np.vstack([circles, np.column_stack([k.points, np.zeros(len(k.points))])])
    clr = _clearance_grid(k.boxes, circles, k.width, k.height, k.radius, h, nx, ny, D0, _PAD)
    reach = 2.5 * h + D0
    seeds, seed_d = _near_cells(float(g[0]), float(g[1]), reach, clr, _PAD, margin, h, k, 0.0)
    field = None
    if len(seeds):
        field = GeodesicField(g, h, margin, D0, tuning.clearance_cost, clr, seeds, seed_d)
    memo[key] = field
    return field


def geodesic_way(
    world: WorldView, q: Sequence[float], goal: Sequence[float], params: Params, tuning: Tuning
) -> np.ndarray | None:
    """The geodesic from ``q`` to ``goal`` as a taut polyline (its vertices where
    the way turns round a wall), or ``None`` when the grid does not connect them."""
    qa = np.asarray(q, dtype=np.float64)
    g = np.asarray(goal, dtype=np.float64)
    field = geodesic_field(world, g, params, tuning)
    if field is None:
        return None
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
    off = np.hypot(*(track - field.centres(cells)).T)
    walked = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(track, axis=0).T))])
    # only the cells whose way may save the gain need their distance: those
    # nearer the goal than going on from q (all of them if q is cut off)
    qa = np.asarray(q, dtype=np.float64)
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
