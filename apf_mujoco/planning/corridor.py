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
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from apf_mujoco.planning.binary_heap import grown, heap_pop, heap_push

__all__ = [
    "BLOCK",
    "CORRIDOR_MARGIN_BLOCKS",
    "CORRIDOR_SLACK",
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


@njit(cache=True)
def _dijkstra(indptr, indices, weights, sources, source_d, other, limit):
    """Dijkstra's search on the coarse graph (CSR) from ``sources`` at
    ``source_d``; a node is expanded only while its distance plus ``other`` of it
    is at most ``limit``. Returns the distances (``inf``: not reached)."""
    n = indptr.shape[0] - 1
    dist = np.full(n, np.inf)
    done = np.zeros(n, dtype=np.bool_)
    cap = max(16, indices.shape[0] + sources.shape[0] + 1)
    hk = np.empty(cap)
    hv = np.empty(cap, dtype=np.int64)
    size = 0
    for k in range(sources.shape[0]):
        v = sources[k]
        if source_d[k] < dist[v]:
            dist[v] = source_d[k]
            heap_push(hk, hv, size, source_d[k], v)
            size += 1
    while size > 0:
        d, v = heap_pop(hk, hv, size)
        size -= 1
        if done[v] or d > dist[v]:
            continue
        done[v] = True
        if d + other[v] > limit:
            continue
        for e in range(indptr[v], indptr[v + 1]):
            u = indices[e]
            nd = d + weights[e]
            if nd < dist[u]:
                dist[u] = nd
                hk = grown(hk, size)
                hv = grown(hv, size)
                heap_push(hk, hv, size, nd, u)
                size += 1
    return dist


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

    @property
    def n_pieces(self) -> int:
        return int(self.centres.shape[0])

    def pieces_of(self, padded_cells: np.ndarray) -> np.ndarray:
        """The pieces of the free ones of ``padded_cells`` (unique)."""
        lab = self.label[np.asarray(padded_cells, dtype=np.int64)]
        return np.unique(lab[lab >= 0]).astype(np.int64)

    def distances_from(self, sources: np.ndarray, source_d: np.ndarray | None = None) -> np.ndarray:
        """Coarse distances of every piece from ``sources`` (a whole search)."""
        sources = np.asarray(sources, dtype=np.int64)
        d0 = np.zeros(len(sources)) if source_d is None else np.asarray(source_d, np.float64)
        zero = np.zeros(self.n_pieces)
        return _dijkstra(self.indptr, self.indices, self.weights, sources, d0, zero, math.inf)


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
    )


class Corridor:
    """The pieces the fine search may use on its way from the goal to the
    cells asked about (see the module docstring); grown as more are asked."""

    def __init__(self, graph: CoarseGraph, goal_pieces: np.ndarray, goal_d: np.ndarray) -> None:
        self.graph = graph
        self._goal_pieces = np.asarray(goal_pieces, dtype=np.int64)
        self._goal_d = np.asarray(goal_d, dtype=np.float64)
        self._from_goal: np.ndarray | None = None
        #: Which pieces the search may enter (none until something is asked).
        self.allowed = np.zeros(graph.n_pieces, dtype=np.bool_)
        self._asked = np.zeros(0, dtype=np.int64)

    @property
    def from_goal(self) -> np.ndarray:
        """Coarse distance of every piece from the goal (searched once)."""
        if self._from_goal is None:
            self._from_goal = self.graph.distances_from(self._goal_pieces, self._goal_d)
        return self._from_goal

    def covers(self, pieces: np.ndarray) -> bool:
        return bool(self.allowed[pieces].all()) if len(pieces) else True

    def widen(self, pieces: np.ndarray) -> None:
        """Make the corridor hold the coarse ways from ``pieces`` (and from every
        piece asked about before) to the goal."""
        g = self.graph
        self._asked = np.union1d(self._asked, np.asarray(pieces, dtype=np.int64))
        dg = self.from_goal
        best = float(dg[self._asked].min()) if len(self._asked) else math.inf
        allowed = np.zeros(g.n_pieces, dtype=np.bool_)
        if math.isfinite(best):
            limit = (1.0 + CORRIDOR_SLACK) * best + CORRIDOR_MARGIN_BLOCKS * g.block * g.h
            reach = self._asked[np.isfinite(dg[self._asked])]
            dt = _dijkstra(g.indptr, g.indices, g.weights, reach, np.zeros(len(reach)), dg, limit)
            allowed = dt + dg <= limit
            for _ in range(CORRIDOR_RINGS):
                allowed[g.indices[allowed[g.sources]]] = True
        allowed[self._asked] = True
        allowed[self._goal_pieces] = True
        self.allowed = allowed
