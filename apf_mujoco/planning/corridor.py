"""The corridor of the geodesic search: a coarse graph of the grid, built once per map.

The geodesic escape of the rules ``ours`` (:mod:`apf_mujoco.planning.geodesic`)
measures the way to the goal by Dijkstra's search on a grid of 0.1 m cells. On
a 100-200 m map that grid has a million cells, and the way from a stop to a
far goal settles most of them: tens to hundreds of milliseconds a plan.
Nothing in the paper asks for that grid (its Section 3.3 follows walls); it is
our way of choosing the side, and this module makes it cost about what the way
costs, not what the map costs (rules ``ours`` only: the paper's rules never
build a grid).

**Once per map** (:func:`coarse_graph`, memoised on the world view): the grid
is cut into blocks of :data:`BLOCK` x :data:`BLOCK` cells, and the free cells
of each block into their connected pieces (4-neighbours: the fine search's
diagonal and knight's moves need the cells they pass through free, so they
connect nothing that 4-neighbours do not). Each piece is a node at the mean of
its cells' centres. Two pieces are joined where a cell of one borders a cell
of the other, or meets it diagonally at a block corner (so that open space is
measured like an 8-neighbour grid, not block by block). The pieces connect
exactly as the free cells do: the coarse graph never cuts a passage the grid
has, nor opens one it does not. An edge costs the distance between the two
centres times the mean clearance cost factor of its pieces, each taken at its
most open cell: the coarse twin of the fine search's cost.

**Once per goal and stop** (:class:`Corridor`): Dijkstra's search on the
coarse graph from the goal's pieces, then from the pieces of the cells asked
about (the stop, the APF track). The corridor is every piece on a coarse way
from those to the goal at most :data:`CORRIDOR_SLACK` longer than the best,
plus :data:`CORRIDOR_MARGIN_BLOCKS` block sides, widened by
:data:`CORRIDOR_RINGS` rings of neighbours. The fine search keeps to the cells
of those pieces. It is exact inside the corridor; it can miss a way that only
a detour outside it would find shorter, which the slack makes rare: over the
maze, rooms, grid and paper-like families at 100 m (24 cases) the plans were
0.9994 x as long on average as without the corridor (at most 1.0005 x), for a
sixth of the cells (``geodesic_corridor`` switches it off).

**The tube** (mechanism ``corridor_tube``, on by default): in open space that
slack is an ellipse some ``sqrt(slack)`` times the way wide -- 15 m for a 60 m
way. The tube instead follows each asked piece's coarse way down the
distances from the goal, pulls it taut over the pieces' centres where the
straight line between them crosses only free cells, and keeps the blocks
within :data:`TUBE_BLOCKS` of it and within :data:`TUBE_TURN_BLOCKS` of each
of its turns. It may miss a door the slack holds (a raw way 1.2 % longer once
in the tests); where the fine search runs dry in it with the way unsettled (a
taut line over cells the fine moves do not join), the search starts over in
the slack's corridor. Over 36 cases of seven families at 60 and 200 m (seed
5, not tuned on) the plans were 0.9999 x as long as with the slack on average
(0.96-1.014 x), median plan 17.7 -> 11.5 ms (a tube two blocks wide
everywhere: 0.9996 x, 0.70 x the slack's time instead of 0.65 x).

**Stopping short.** The coarse search from the goal goes only as far as the
asked pieces need, in A*'s order towards them (:func:`_astar`: keyed by the
distance plus the straight distance to the nearest of a few boxes round the
asked pieces, :func:`target_boxes`). Once the last of them is settled, ``d``
the farthest, it goes on until the least key passes ``(1 + CORRIDOR_SLACK) d``
plus :data:`CORRIDOR_MARGIN_BLOCKS` block sides, and stops: every piece the
tube's descent and the slack's corridor read is then exact (a piece on a way
to an asked piece, or within the slack of one, has a distance plus bound
within that). It is made again when a later question asks about other
pieces. A plan to a goal 15 m away on a 200 m office floor, 11 -> 4 ms
(stopping short); an ellipse round the way instead of a disc round the goal
(A*'s order). Until this release the search was Dijkstra's, its limit a
guess: twice the farthest piece's straight-line distance, doubled while short.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from apf_mujoco.planning.binary_heap import grown, heap_pop, heap_push

__all__ = [
    "BLOCK",
    "CORRIDOR_MARGIN_BLOCKS",
    "CORRIDOR_SLACK",
    "TUBE_BLOCKS",
    "TUBE_TURN_BLOCKS",
    "CoarseGraph",
    "Corridor",
    "coarse_graph",
]

#: Cells on a side of one block of the coarse graph.
BLOCK = 8
#: The corridor holds the coarse ways up to this fraction longer than the best ...
CORRIDOR_SLACK = 0.02
#: ... plus this many block sides.
CORRIDOR_MARGIN_BLOCKS = 1.0
#: Rings of neighbouring pieces added round it (the centres' metric is approximate).
CORRIDOR_RINGS = 1
#: The tube (mechanism ``corridor_tube``): the blocks within this many blocks
#: (Chebyshev) of the pulled-taut coarse way, and within this many of each of
#: its turns (where the fine way may cut a corner the coarse centres do not).
TUBE_BLOCKS = 1
TUBE_TURN_BLOCKS = 2


@njit(cache=True)
def _label_pieces(clr, margin, pad, s, h):
    """The free cells' pieces per block: the piece of every padded cell (-1:
    not free) and, per piece, its centre (m) and best clearance."""
    Hp, Wp = clr.shape
    ny = Hp - 2 * pad
    nx = Wp - 2 * pad
    flat = clr.ravel()
    label = np.full(Hp * Wp, -1, dtype=np.int32)
    nbx = (nx + s - 1) // s
    nby = (ny + s - 1) // s
    cap = max(16, nbx * nby * 2)
    cx = np.empty(cap)
    cy = np.empty(cap)
    best = np.empty(cap)
    stack = np.empty(s * s, dtype=np.int64)
    n = 0
    for bj in range(nby):
        j0 = bj * s
        j1 = min(ny, j0 + s)
        for bi in range(nbx):
            i0 = bi * s
            i1 = min(nx, i0 + s)
            for j in range(j0, j1):
                for i in range(i0, i1):
                    p = (j + pad) * Wp + i + pad
                    if not flat[p] >= margin or label[p] >= 0:
                        continue
                    if n == cap:
                        cap *= 2
                        cx2 = np.empty(cap)
                        cy2 = np.empty(cap)
                        b2 = np.empty(cap)
                        cx2[:n] = cx[:n]
                        cy2[:n] = cy[:n]
                        b2[:n] = best[:n]
                        cx, cy, best = cx2, cy2, b2
                    label[p] = n
                    stack[0] = p
                    top = 1
                    sx = 0.0
                    sy = 0.0
                    cnt = 0
                    top_c = -np.inf
                    while top > 0:
                        top -= 1
                        c = stack[top]
                        cj = c // Wp - pad
                        ci = c % Wp - pad
                        sx += ci
                        sy += cj
                        cnt += 1
                        if flat[c] > top_c:
                            top_c = flat[c]
                        for k in range(4):
                            ii = ci + (1 if k == 0 else (-1 if k == 1 else 0))
                            jj = cj + (1 if k == 2 else (-1 if k == 3 else 0))
                            if ii < i0 or ii >= i1 or jj < j0 or jj >= j1:
                                continue
                            q = (jj + pad) * Wp + ii + pad
                            if flat[q] >= margin and label[q] < 0:
                                label[q] = n
                                stack[top] = q
                                top += 1
                    cx[n] = (sx / cnt + 0.5) * h
                    cy[n] = (sy / cnt + 0.5) * h
                    best[n] = top_c
                    n += 1
    return label, cx[:n].copy(), cy[:n].copy(), best[:n].copy()


@njit(cache=True)
def _border_pairs(label, Hp, Wp, pad, s):
    """The pairs of pieces whose cells border each other across a block side,
    or meet diagonally at a block corner (where that move is free)."""
    ny = Hp - 2 * pad
    nx = Wp - 2 * pad
    cap = 1024
    a = np.empty(cap, dtype=np.int64)
    b = np.empty(cap, dtype=np.int64)
    m = 0
    for j in range(ny):
        for i in range(nx):
            p = (j + pad) * Wp + i + pad
            la = label[p]
            if la < 0:
                continue
            for k in range(4):
                if k == 0:
                    if i % s != s - 1 or i + 1 >= nx:
                        continue
                    q = p + 1
                elif k == 1:
                    if j % s != s - 1 or j + 1 >= ny:
                        continue
                    q = p + Wp
                else:
                    # across a block corner, where the diagonal move is free: p is
                    # the corner's lower-left cell (k = 2) or lower-right (k = 3)
                    if j % s != s - 1 or j + 1 >= ny:
                        continue
                    if k == 2:
                        if i % s != s - 1 or i + 1 >= nx:
                            continue
                        q = p + Wp + 1
                        if label[p + 1] < 0 or label[p + Wp] < 0:
                            continue
                    else:
                        if i % s != 0 or i == 0:
                            continue
                        q = p + Wp - 1
                        if label[p - 1] < 0 or label[p + Wp] < 0:
                            continue
                lb = label[q]
                if lb < 0 or lb == la:
                    continue
                if m > 0 and a[m - 1] == la and b[m - 1] == lb:
                    continue  # the same pair as the cell before (runs along a side)
                if m == cap:
                    cap *= 2
                    a2 = np.empty(cap, dtype=np.int64)
                    b2 = np.empty(cap, dtype=np.int64)
                    a2[:m] = a[:m]
                    b2[:m] = b[:m]
                    a, b = a2, b2
                a[m] = la
                b[m] = lb
                m += 1
    return a[:m].copy(), b[:m].copy()


@njit(cache=True, inline="always")
def _to_boxes(x, y, boxes):
    """The straight distance from ``(x, y)`` to the nearest of ``boxes``
    (rows ``[x0, y0, x1, y1]``; 0 inside one)."""
    best = np.inf
    for k in range(boxes.shape[0]):
        dx = max(boxes[k, 0] - x, 0.0, x - boxes[k, 2])
        dy = max(boxes[k, 1] - y, 0.0, y - boxes[k, 3])
        best = min(best, math.sqrt(dx * dx + dy * dy))
    return best


@njit(cache=True, inline="always")
def _seeded_queue(n, m, sources, source_d, cx, cy, boxes):
    """The distances, settled flags and heap (room for ``m`` edges) of a search
    from ``sources`` at ``source_d`` over ``n`` pieces; keyed by the distance
    plus :func:`_to_boxes` of the centres ``cx``, ``cy`` when there are ``boxes``."""
    dist = np.full(n, np.inf)
    done = np.zeros(n, dtype=np.bool_)
    cap = max(16, m + sources.shape[0] + 1)
    hk = np.empty(cap)
    hv = np.empty(cap, dtype=np.int64)
    size = 0
    for k in range(sources.shape[0]):
        v = sources[k]
        if source_d[k] < dist[v]:
            dist[v] = source_d[k]
            key = source_d[k]
            if boxes.shape[0]:
                key += _to_boxes(cx[v], cy[v], boxes)
            heap_push(hk, hv, size, key, v)
            size += 1
    return dist, done, hk, hv, size


@njit(cache=True, inline="always")
def _relax(indptr, indices, weights, v, d, dist, hk, hv, size, cx, cy, boxes):
    """Relax the edges of the piece ``v`` settled at ``d``: each neighbour made
    nearer is pushed, keyed as in :func:`_seeded_queue`. Returns the heap's size.
    The heap has room for every push: a piece is settled once, so a search
    pushes at most its sources and each edge once (and a call that may
    allocate in the search's loop would keep its arrays out of registers)."""
    for e in range(indptr[v], indptr[v + 1]):
        u = indices[e]
        nd = d + weights[e]
        if nd < dist[u]:
            dist[u] = nd
            key = nd
            if boxes.shape[0]:
                key += _to_boxes(cx[u], cy[u], boxes)
            heap_push(hk, hv, size, key, u)
            size += 1
    return size


@njit(cache=True)
def _dijkstra(indptr, indices, weights, sources, source_d, other, limit):
    """Dijkstra's search on the coarse graph (CSR) from ``sources`` at
    ``source_d``; a node is expanded only while its distance plus ``other`` of
    it (empty: 0) is at most ``limit``, and without ``other`` the search stops
    at the first node beyond it. Returns the distances (``inf``: not reached;
    exact up to the limit, at least the limit beyond it) and the limit
    (``inf`` if the search ran out of nodes: every distance is exact)."""
    n = indptr.shape[0] - 1
    none = np.zeros(0)
    nob = np.zeros((0, 4))
    dist, done, hk, hv, size = _seeded_queue(
        n, indices.shape[0], sources, source_d, none, none, nob
    )
    while size > 0:
        d, v = heap_pop(hk, hv, size)
        size -= 1
        if done[v] or d > dist[v]:
            continue
        if other.shape[0] == 0 and d > limit:
            return dist, limit  # everything nearer than the limit is settled
        done[v] = True
        if d + (other[v] if other.shape[0] else 0.0) > limit:
            continue
        size = _relax(indptr, indices, weights, v, d, dist, hk, hv, size, none, none, nob)
    return dist, np.inf


@njit(cache=True)
def _astar(indptr, indices, weights, cx, cy, sources, source_d, targets, boxes, slack, margin):
    """:func:`_dijkstra` towards the pieces ``targets`` (a mask) in A*'s order:
    keyed by the distance plus the straight distance from the piece's centre
    to the nearest of ``boxes``, which hold every target's centre. An edge is
    at least as long as the straight line between its centres (its cost
    factor is >= 1), so that bound never falls by more than an edge's cost: a
    settled piece's distance is exact. Once every target is settled, ``d`` the
    farthest, the search goes on until the least key passes
    ``(1 + slack) d + margin``: every piece whose distance plus bound is within
    that is then exact. Returns the distances and that limit (``inf``: the
    search ran out of pieces, every distance is exact)."""
    n = indptr.shape[0] - 1
    dist, done, hk, hv, size = _seeded_queue(n, indices.shape[0], sources, source_d, cx, cy, boxes)
    left = 0
    for v in range(n):
        if targets[v]:
            left += 1
    far = 0.0
    limit = np.inf
    while size > 0:
        f, v = heap_pop(hk, hv, size)
        size -= 1
        if f > limit:
            return dist, limit
        if done[v]:
            continue
        done[v] = True
        d = dist[v]
        if left > 0 and targets[v]:
            left -= 1
            far = max(far, d)
            if left == 0:
                limit = (1.0 + slack) * far + margin
        size = _relax(indptr, indices, weights, v, d, dist, hk, hv, size, cx, cy, boxes)
    return dist, np.inf


#: :func:`target_boxes`: at most this many boxes bound the targets of an A* search.
TARGET_BOXES = 16


def target_boxes(points: np.ndarray, most: int = TARGET_BOXES) -> np.ndarray:
    """Boxes ``[x0, y0, x1, y1]`` holding every one of ``points`` (n, 2): each
    point its own when there are at most ``most``, else ``most`` runs of them
    in order along the longer side of their bounds (so the bound of
    :func:`_astar` stays near the straight distance to the nearest point for
    a long run of them, at ``most`` tests a key)."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(p) <= most:
        return np.hstack([p, p])
    axis = int(np.ptp(p[:, 1]) > np.ptp(p[:, 0]))
    p = p[np.argsort(p[:, axis], kind="stable")]
    starts = (np.arange(most) * len(p)) // most
    return np.hstack([np.minimum.reduceat(p, starts), np.maximum.reduceat(p, starts)])


@njit(cache=True)
def _line_free(clr, Wp, pad, h, margin, ax, ay, bx, by):
    """Whether every cell the segment ``(ax, ay)``-``(bx, by)`` (m) passes through,
    sampled every half cell, is free (``clr >= margin``, padded and flat)."""
    n = int(math.hypot(bx - ax, by - ay) / (0.5 * h)) + 1
    for k in range(n + 1):
        t = k / n
        i = int((ax + (bx - ax) * t) // h)
        j = int((ay + (by - ay) * t) // h)
        if not clr[(j + pad) * Wp + i + pad] >= margin:
            return False
    return True


@njit(cache=True)
def _mark_segment(mark, nbx, nby, ax, ay, bx, by, side, r):
    """Mark every block within ``r`` blocks (Chebyshev) of the segment
    ``(ax, ay)``-``(bx, by)`` (m; blocks of ``side`` m, ``nbx`` x ``nby``)."""
    n = int(math.hypot(bx - ax, by - ay) / (0.5 * side)) + 1
    for k in range(n + 1):
        t = k / n
        bi = int((ax + (bx - ax) * t) / side)
        bj = int((ay + (by - ay) * t) / side)
        for jj in range(max(0, bj - r), min(nby, bj + r + 1)):
            for ii in range(max(0, bi - r), min(nbx, bi + r + 1)):
                mark[jj * nbx + ii] = True


@njit(cache=True)
def _tube_blocks(
    indptr, indices, weights, dg, reach, stop_at, cx, cy, clr, Wp, pad, h, margin,
    nbx, nby, side, r, r_turn,
):  # fmt: skip
    """The blocks of the tube: from each piece of ``reach``, the coarse way down
    the distances ``dg`` (each piece on to its neighbour with the least
    ``dg + weight``) until a piece of ``stop_at`` (the goal's, then those of the
    ways traced before); each way pulled taut over its pieces' centres where the
    straight line between two of them crosses only free cells
    (:func:`_line_free`), and every block within ``r`` blocks of the taut way
    and within ``r_turn`` of each of its turns marked (:func:`_mark_segment`)."""
    seen = stop_at.copy()
    mark = np.zeros(nbx * nby, dtype=np.bool_)
    chain = np.empty(64, dtype=np.int64)
    for s in range(reach.shape[0]):
        v = reach[s]
        if seen[v] or not math.isfinite(dg[v]):
            continue
        m = 0
        while True:
            chain = grown(chain, m)
            chain[m] = v
            m += 1
            if seen[v]:
                break
            seen[v] = True
            best = -1
            best_d = np.inf
            for e in range(indptr[v], indptr[v + 1]):
                u = indices[e]
                if dg[u] < dg[v] and dg[u] + weights[e] < best_d:
                    best = u
                    best_d = dg[u] + weights[e]
            if best < 0:  # a goal piece
                break
            v = best
        a = 0
        k = 1
        while k < m:
            if k + 1 < m and _line_free(
                clr, Wp, pad, h, margin, cx[chain[a]], cy[chain[a]],
                cx[chain[k + 1]], cy[chain[k + 1]],
            ):  # fmt: skip
                k += 1
                continue
            pa, pk = chain[a], chain[k]
            _mark_segment(mark, nbx, nby, cx[pa], cy[pa], cx[pk], cy[pk], side, r)
            _mark_segment(mark, nbx, nby, cx[pk], cy[pk], cx[pk], cy[pk], side, r_turn)
            a = k
            k += 1
        if m == 1:
            p0 = chain[0]
            _mark_segment(mark, nbx, nby, cx[p0], cy[p0], cx[p0], cy[p0], side, r_turn)
    return mark


@dataclass(frozen=True, eq=False)
class CoarseGraph:
    """The pieces of the grid's blocks and how they join (see the module docstring)."""

    #: The piece of every cell of the padded grid, flat (-1: not free).
    label: np.ndarray
    #: Per piece: its centre (m), ``(n, 2)``.
    centres: np.ndarray
    #: The graph, CSR: the neighbours of piece ``v`` are
    #: ``indices[indptr[v]:indptr[v + 1]]``, at ``weights`` (m, cost-weighted).
    indptr: np.ndarray
    indices: np.ndarray
    weights: np.ndarray
    #: The piece each edge of ``indices`` starts from.
    sources: np.ndarray
    #: Cells on a side of a block, and the cell size (m).
    block: int
    h: float
    #: Blocks across and up the grid.
    blocks_shape: tuple[int, int]

    @functools.cached_property
    def piece_blocks(self) -> np.ndarray:
        """The block of every piece (``j * nbx + i``: a piece lies in one block,
        and so does its centre)."""
        nbx, nby = self.blocks_shape
        side = self.block * self.h
        i = np.clip((self.centres[:, 0] / side).astype(np.int64), 0, nbx - 1)
        j = np.clip((self.centres[:, 1] / side).astype(np.int64), 0, nby - 1)
        return j * nbx + i

    @functools.cached_property
    def _cx(self) -> np.ndarray:
        return np.ascontiguousarray(self.centres[:, 0])

    @functools.cached_property
    def _cy(self) -> np.ndarray:
        return np.ascontiguousarray(self.centres[:, 1])

    @property
    def n_pieces(self) -> int:
        return int(self.centres.shape[0])

    def pieces_of(self, padded_cells: np.ndarray) -> np.ndarray:
        """The pieces of the free ones of ``padded_cells`` (unique)."""
        lab = self.label[np.asarray(padded_cells, dtype=np.int64)]
        return np.unique(lab[lab >= 0]).astype(np.int64)

    def distances_from(
        self, sources: np.ndarray, source_d: np.ndarray | None = None, limit: float = math.inf
    ) -> tuple[np.ndarray, float]:
        """Coarse distances of every piece from ``sources``: exact up to the
        limit returned; beyond it at least that limit (``inf``: not reached;
        a limit of ``inf``: the search ran out of pieces, all of it is exact)."""
        sources = np.asarray(sources, dtype=np.int64)
        d0 = np.zeros(len(sources)) if source_d is None else np.asarray(source_d, np.float64)
        dist, reached = _dijkstra(
            self.indptr, self.indices, self.weights, sources, d0, np.zeros(0), float(limit)
        )
        return dist, float(reached)

    def distances_towards(
        self,
        sources: np.ndarray,
        source_d: np.ndarray,
        targets: np.ndarray,
        slack: float = 0.0,
        margin: float = 0.0,
    ) -> tuple[np.ndarray, float]:
        """Coarse distances from ``sources`` by the search in A*'s order towards
        the pieces ``targets`` (:func:`_astar`): exact for every piece whose
        distance plus its straight distance to the targets' boxes is within the
        limit returned (``inf``: every distance is exact), at least as large
        as the true one everywhere else."""
        sources = np.asarray(sources, dtype=np.int64)
        targets = np.asarray(targets, dtype=np.int64)
        if not len(targets):  # nothing asked: the sources' own surroundings
            return self.distances_from(sources, source_d, limit=margin)
        mask = np.zeros(self.n_pieces, dtype=np.bool_)
        mask[targets] = True
        boxes = target_boxes(self.centres[targets])
        dist, reached = _astar(
            self.indptr, self.indices, self.weights, self._cx, self._cy, sources,
            np.asarray(source_d, np.float64), mask, boxes, float(slack), float(margin),
        )  # fmt: skip
        return dist, float(reached)


def coarse_graph(
    clr: np.ndarray, margin: float, pad: int, h: float, D0: float, cost: float, block: int = BLOCK
) -> CoarseGraph:
    """The coarse graph of the padded clearance grid ``clr`` (cells free where
    ``clr >= margin``), its edges weighted like the fine search's moves
    (clearance cost ``1 + cost * (D0 - c) / D0`` below ``D0``)."""
    label, cx, cy, best = _label_pieces(clr, float(margin), pad, block, float(h))
    a, b = _border_pairs(label, clr.shape[0], clr.shape[1], pad, block)
    n = len(cx)
    if len(a):
        key = np.unique(np.minimum(a, b) * n + np.maximum(a, b))
        a, b = np.divmod(key, n)
    # the clearance cost factor of each piece at its best cell (that of the fine search)
    f = np.where(best >= D0, 1.0, 1.0 + cost * np.minimum((D0 - best) / D0, 1.0))
    w = np.hypot(cx[a] - cx[b], cy[a] - cy[b]) * 0.5 * (f[a] + f[b])
    src = np.concatenate([a, b])
    dst = np.concatenate([b, a])
    ww = np.concatenate([w, w])
    order = np.argsort(src, kind="stable")
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.add.at(indptr, src + 1, 1)
    indptr = np.cumsum(indptr)
    return CoarseGraph(
        label,
        np.column_stack([cx, cy]),
        indptr,
        dst[order].astype(np.int64),
        ww[order].astype(np.float64),
        src[order].astype(np.int64),
        int(block),
        float(h),
        (-(-(clr.shape[1] - 2 * pad) // block), -(-(clr.shape[0] - 2 * pad) // block)),
    )


@dataclass(frozen=True, eq=False)
class FreeCells:
    """The fine grid the tube is pulled taut on: clearances (padded, flat),
    the padded row length, the padding and the free margin."""

    clr: np.ndarray
    width: int
    pad: int
    margin: float


class Corridor:
    """The pieces the fine search may use on its way from the goal to the
    cells asked about (see the module docstring); grown as more are asked.

    With ``free`` (mechanism ``corridor_tube``) it is a *tube*: the blocks
    within :data:`TUBE_BLOCKS` of each asked piece's coarse way to the goal,
    pulled taut on the free cells, and within :data:`TUBE_TURN_BLOCKS` of its
    turns -- a band of a few metres along the way
    however far the goal, where the slack's ellipse is ``sqrt(slack)`` times
    the way wide in open space. :meth:`fall_back` makes it the slack's
    corridor, for a search that finds the tube cut (a taut line drawn through
    cells the fine moves do not join)."""

    def __init__(
        self,
        graph: CoarseGraph,
        goal_pieces: np.ndarray,
        goal_d: np.ndarray,
        free: FreeCells | None = None,
    ) -> None:
        self.graph = graph
        self._goal_pieces = np.asarray(goal_pieces, dtype=np.int64)
        self._goal_d = np.asarray(goal_d, dtype=np.float64)
        self._from_goal: np.ndarray | None = None
        #: :attr:`_from_goal` is exact for every piece whose distance plus its
        #: straight distance to the pieces searched for is within this (and at
        #: least the true distance elsewhere; ``inf``: all of it is exact) ...
        self._searched_to = -math.inf
        #: ... the pieces searched for: every piece asked about so far.
        self._searched_for = np.zeros(graph.n_pieces, dtype=np.bool_)
        #: Which pieces the search may enter (none until something is asked).
        self.allowed = np.zeros(graph.n_pieces, dtype=np.bool_)
        self._asked = np.zeros(0, dtype=np.int64)
        self._free = free
        #: Whether the corridor is a tube (until :meth:`fall_back`).
        self.tube = free is not None

    @property
    def from_goal(self) -> np.ndarray:
        """Coarse distance of every piece from the goal (the whole graph)."""
        return self._distances_for(np.zeros(0, dtype=np.int64), whole=True)

    def _distances_for(self, pieces: np.ndarray, whole: bool = False) -> np.ndarray:
        """Coarse distances from the goal, exact for ``pieces`` and for every
        piece within the slack's limit of the farthest of them (what
        :meth:`widen` reads; the distances beyond it are at least the true
        ones, ``inf`` or not). The search from the goal runs in A*'s order
        towards the pieces asked so far and stops there (see the module
        docstring), not at the far side of the map; it is made again when a
        later question asks about other pieces."""
        dg = self._from_goal
        pieces = np.asarray(pieces, dtype=np.int64)
        if dg is not None and (
            self._searched_to == math.inf or (not whole and self._searched_for[pieces].all())
        ):
            return dg
        g = self.graph
        if whole:
            dg, reached = g.distances_from(self._goal_pieces, self._goal_d)
        else:
            self._searched_for[pieces] = True
            margin = CORRIDOR_MARGIN_BLOCKS * g.block * g.h
            dg, reached = g.distances_towards(
                self._goal_pieces, self._goal_d, np.flatnonzero(self._searched_for),
                CORRIDOR_SLACK, margin,
            )  # fmt: skip
        self._from_goal, self._searched_to = dg, reached
        return dg

    def covers(self, pieces: np.ndarray) -> bool:
        return bool(self.allowed[pieces].all()) if len(pieces) else True

    def reachable(self, pieces: np.ndarray) -> bool:
        """Whether any of ``pieces`` is joined to the goal at all (coarse graph)."""
        if not len(pieces):
            return False
        return bool(np.isfinite(self._distances_for(np.asarray(pieces, np.int64))[pieces]).any())

    def fall_back(self) -> None:
        """Make the tube the slack's corridor, for every piece asked so far."""
        self.tube = False
        self.widen(np.zeros(0, dtype=np.int64))

    def widen(self, pieces: np.ndarray) -> None:
        """Make the corridor hold the coarse ways from ``pieces`` (and from every
        piece asked about before) to the goal."""
        self._asked = np.union1d(self._asked, np.asarray(pieces, dtype=np.int64))
        dg = self._distances_for(self._asked)
        reach = self._asked[np.isfinite(dg[self._asked])]
        allowed = self._tube(reach) if self.tube else self._slack(reach)
        allowed[self._asked] = True
        allowed[self._goal_pieces] = True
        self.allowed = allowed

    def _tube(self, reach: np.ndarray) -> np.ndarray:
        g, f, dg = self.graph, self._free, self._from_goal
        assert f is not None and dg is not None
        stop_at = np.zeros(g.n_pieces, dtype=np.bool_)
        stop_at[self._goal_pieces] = True
        nbx, nby = g.blocks_shape
        cx, cy = g.centres[:, 0], g.centres[:, 1]
        marked = _tube_blocks(
            g.indptr, g.indices, g.weights, dg, reach[np.argsort(dg[reach], kind="stable")],
            stop_at, cx, cy, f.clr, f.width, f.pad, g.h, f.margin, nbx, nby,
            g.block * g.h, TUBE_BLOCKS, TUBE_TURN_BLOCKS,
        )  # fmt: skip
        return marked[g.piece_blocks]

    def _slack(self, reach: np.ndarray) -> np.ndarray:
        g, dg = self.graph, self._from_goal
        assert dg is not None
        allowed = np.zeros(g.n_pieces, dtype=np.bool_)
        best = float(dg[reach].min()) if len(reach) else math.inf
        if math.isfinite(best):
            limit = (1.0 + CORRIDOR_SLACK) * best + CORRIDOR_MARGIN_BLOCKS * g.block * g.h
            dt, _ = _dijkstra(
                g.indptr, g.indices, g.weights, reach, np.zeros(len(reach)), dg, limit
            )
            allowed = dt + dg <= limit
            for _ in range(CORRIDOR_RINGS):
                allowed[g.indices[allowed[g.sources]]] = True
        return allowed
