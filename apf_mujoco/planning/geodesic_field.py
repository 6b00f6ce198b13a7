"""The geodesic field of one goal: distances on the grid, searched on demand.

A :class:`GeodesicField` holds one search from the goal over the geodesic grid
(:mod:`apf_mujoco.planning.geodesic_grid`) and answers, for the cells asked
about, their geodesic distance to the goal and the way there, searching only
as far as the question needs (Dijkstra's order,
:mod:`apf_mujoco.planning.grid_search`, kept to a corridor on big known maps,
:mod:`apf_mujoco.planning.corridor`; or A*'s order with a work budget,
:mod:`apf_mujoco.planning.focused_search`). Its per-cell arrays come from the
grid's pool (:mod:`apf_mujoco.planning.search_arrays`).
"""

from __future__ import annotations

import math

import numpy as np

from apf_mujoco.planning.corridor import CoarseGraph, Corridor
from apf_mujoco.planning.focused_search import _focused_search, _rekey
from apf_mujoco.planning.geodesic_grid import _MOVES, _PAD, _move_tables, _near_cells
from apf_mujoco.planning.grid_search import _SLOTS, _search
from apf_mujoco.planning.search_arrays import _Scratch, _ScratchPool
from apf_mujoco.planning.world import WorldView

#: The piece labels and corridor of a search without a corridor (never read).
_NO_CORRIDOR = (np.zeros(1, dtype=np.int32), np.zeros(1, dtype=np.bool_))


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
        (:func:`~apf_mujoco.planning.geodesic_grid._clearance_grid`); ``seeds``:
        the cells that see the goal, at ``seed_dist``; ``D0``, ``cost``: the cost
        factor (:func:`~apf_mujoco.planning.geodesic_grid._cost_factor`);
        ``graph``: the map's :class:`~apf_mujoco.planning.corridor.CoarseGraph`
        of this grid, to keep each search to a corridor (``None``: the whole grid);
        ``pool``: the grid's per-cell arrays, shared by the fields of its goals;
        ``focused``: search in A*'s order towards the cells asked about
        (:func:`~apf_mujoco.planning.focused_search._focused_search`: the same
        distances, fewer cells where the way is mostly open)."""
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
        """:meth:`settle` by
        :func:`~apf_mujoco.planning.focused_search._focused_search`, keyed towards
        ``targets``."""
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
