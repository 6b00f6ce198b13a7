"""The per-cell arrays of the geodesic searches, pooled per grid size.

A search (:class:`~apf_mujoco.planning.geodesic_field.GeodesicField`) needs,
per cell of its grid, a distance, a next cell, a settled flag and a mark: a
million cells take some 25 MB, and filling fresh memory costs more than a
search in a corridor. So the arrays are pooled per grid size and reused by the
fields of the goals used last; a field whose set is taken by another gives it
back cleared, and starts over when asked again.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np


class _Owner(Protocol):
    """What a pool needs of the field holding a set of arrays (a
    :class:`~apf_mujoco.planning.geodesic_field.GeodesicField`)."""

    def _touched(self) -> np.ndarray: ...

    def _release(self) -> None: ...


class _Scratch:
    """The per-cell arrays of one search: distances, next cells, settled flags,
    the marks of the cells asked about (compared with ``stamp``) and the links
    of the distance bands of settled cells."""

    def __init__(self, n: int) -> None:
        # filled, not np.zeros/np.empty: every page is touched now, not in a search
        self.dist = np.full(n, np.inf)
        self.nxt = np.full(n, -1, dtype=np.int64)  # written before it is read
        self.done = np.full(n, False)
        self.mark = np.full(n, 0, dtype=np.int64)
        self.stamp = 0
        self.owner: _Owner | None = None
        self._band_next: np.ndarray | None = None
        self._listed: np.ndarray | None = None

    @property
    def band_next(self) -> np.ndarray:
        """A*-order searches (made on first use): the next settled cell of the same
        distance band (written when a cell is settled, read only then)."""
        if self._band_next is None:
            self._band_next = np.full(self.dist.shape[0], -1, dtype=np.int64)
        return self._band_next

    @property
    def listed(self) -> np.ndarray:
        """A*-order searches (made on first use): whether the cell is in the
        search's list of cells whose distance was set (once, even when forgotten
        and set again)."""
        if self._listed is None:
            self._listed = np.full(self.dist.shape[0], False)
        return self._listed

    def clear(self, touched: np.ndarray) -> None:
        """Undo a search that set the distances of ``touched`` (and no others)."""
        self.dist[touched] = np.inf
        self.done[touched] = False
        if self._listed is not None:
            self._listed[touched] = False


#: Cells of search arrays a pool keeps per grid size (some 25 bytes each; 34 in
#: A*-order searches).
_POOL_CELLS = 2_000_000
#: ... of which a map's preparation allocates this many (at least two sets).
_RESERVE_CELLS = 1_000_000


class _ScratchPool:
    """A grid's per-cell arrays, reused by the fields of its goals: a million
    cells take some 25 MB, and filling fresh memory costs more than a search
    in a corridor. The fields of the ``size`` goals used last keep theirs
    (default: as many as :data:`_POOL_CELLS` cells hold, 2 to 16)."""

    def __init__(self, n: int, size: int | None = None) -> None:
        self.n = n
        self.size = size if size is not None else max(2, min(16, _POOL_CELLS // max(n, 1)))
        self.sets: list[_Scratch] = []

    def reserve(self, focused: bool = False) -> None:
        """Allocate the sets now (a map's preparation), not at the first searches:
        two, or as many as :data:`_RESERVE_CELLS` cells hold (a small map's
        goals each get theirs without filling fresh memory in a plan); with
        ``focused`` also their A*-order arrays (``band_next``, ``listed``)."""
        while len(self.sets) < min(self.size, max(2, _RESERVE_CELLS // max(self.n, 1))):
            self.sets.append(_Scratch(self.n))
        if focused:
            for s in self.sets:
                s.band_next, s.listed  # noqa: B018 (made now, on first use)

    def acquire(self, field: _Owner) -> _Scratch:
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

    def drop(self) -> None:
        """Take every set back from its field (which starts over when asked
        again), so that the arrays are freed with the pool."""
        for s in self.sets:
            if s.owner is not None:
                s.owner._release()
                s.owner = None
        self.sets.clear()

    def used(self, s: _Scratch) -> None:
        """``s`` was used now (the last to be taken back)."""
        self.sets.remove(s)
        self.sets.append(s)


#: Pools of search arrays by grid size (the most recently used last), at most
#: :data:`_POOLS_KEPT` of them: a known map's grid and the finer grids of its
#: narrow passages (:func:`~apf_mujoco.planning.geodesic.finer_way`: 0.05 m and
#: 0.025 m) are used plan after plan, and a pool dropped while its fields keep
#: their arrays frees nothing -- each plan then filled fresh ones (some 90 % of
#: a plan's time on a dense grid).
_POOLS: dict[int, _ScratchPool] = {}
_POOLS_KEPT = 4


def _pool(n: int) -> _ScratchPool:
    """The pool of per-cell search arrays for grids of ``n`` cells, shared by
    every view of that grid size: the known map's cases, and the views a
    replanner makes of its seen map step after step."""
    pool = _POOLS.pop(n, None) or _ScratchPool(n)
    _POOLS[n] = pool  # the most recently used last
    while len(_POOLS) > _POOLS_KEPT:
        _POOLS.pop(next(iter(_POOLS))).drop()
    return pool
