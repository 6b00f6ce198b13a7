"""A binary min-heap of (key, item) in two arrays, for the compiled searches.

The geodesic searches (:mod:`apf_mujoco.planning.geodesic`) and the coarse
graph's (:mod:`apf_mujoco.planning.corridor`) keep their queues in numba
arrays: ``hk`` the keys, ``hv`` the items, the first ``size`` entries a heap.
Entries are never decreased in place: a better key is pushed again and the
stale entry skipped when it comes up (lazy deletion).
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["grown", "heap_pop", "heap_push", "heapify", "sift_down", "with_room"]


@njit(cache=True, inline="always")
def sift_down(hk, hv, size, i):
    """Move the entry at ``i`` down the heap of ``size`` entries to its place."""
    key = hk[i]
    v = hv[i]
    while True:
        c = 2 * i + 1
        if c >= size:
            break
        if c + 1 < size and hk[c + 1] < hk[c]:
            c += 1
        if hk[c] >= key:
            break
        hk[i] = hk[c]
        hv[i] = hv[c]
        i = c
    hk[i] = key
    hv[i] = v


@njit(cache=True, inline="always")
def heap_push(hk, hv, size, key, v):
    """Add ``(key, v)`` to the heap of ``size`` entries (``hk`` has room for one more)."""
    i = size
    while i > 0:
        par = (i - 1) // 2
        if hk[par] <= key:
            break
        hk[i] = hk[par]
        hv[i] = hv[par]
        i = par
    hk[i] = key
    hv[i] = v


@njit(cache=True, inline="always")
def heap_pop(hk, hv, size):
    """Remove and return the least ``(key, item)`` of the heap of ``size`` entries
    (``size - 1`` remain)."""
    key = hk[0]
    v = hv[0]
    if size > 1:
        hk[0] = hk[size - 1]
        hv[0] = hv[size - 1]
        sift_down(hk, hv, size - 1, 0)
    return key, v


@njit(cache=True)
def heapify(hk, hv, size):
    """Make the first ``size`` entries a heap (after their keys changed)."""
    for i in range(size // 2 - 1, -1, -1):
        sift_down(hk, hv, size, i)


@njit(cache=True, inline="always")
def grown(a, n):
    """``a`` with room for more than ``n`` entries: :func:`with_room` for one."""
    return with_room(a, n, 1)


@njit(cache=True, inline="always")
def with_room(a, n, k):
    """``a`` with room for ``k`` more entries after its first ``n``: itself, or
    a copy of those ``n`` twice as long as ``n + k``. The geodesic searches'
    kernels never call it: a call that may allocate in a search's loop keeps
    the compiler from holding the loop's arrays in registers (it cost them
    1.5-2 x their time per cell), so they return when full and their caller
    gives them room (:meth:`~apf_mujoco.planning.geodesic_field.GeodesicField.settle`)."""
    if n + k <= a.shape[0]:
        return a
    b = np.empty(2 * (n + k), dtype=a.dtype)
    b[:n] = a[:n]
    return b
