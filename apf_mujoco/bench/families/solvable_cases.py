"""Solvable cases by construction: start and goal pairs in one component of free C-space.

Start and goal keep a C-space clearance of at least ``margin`` from every
obstacle and the border, are at least ``separation`` x ``size`` apart, and lie
in the same connected component of free C-space -- chosen from the components
of :meth:`WorldView.free_space` and confirmed with :meth:`WorldView.connected`
in the final world.
"""

from __future__ import annotations

import numpy as np

from apf_mujoco.bench.families.family import Common
from apf_mujoco.bench.world_generation import component_labels, free_components
from apf_mujoco.planning.world import WorldView

__all__ = ["place_cases"]


def place_cases(
    rng: np.random.Generator,
    world: WorldView,
    candidates: np.ndarray,
    common: Common,
    n_cases: int,
) -> list[tuple[np.ndarray, np.ndarray]] | None:
    """``n_cases`` (start, goal) pairs from ``candidates`` (in their order), or None.

    Start and goal keep ``margin`` clearance, are ``separation * size`` apart and
    share a component of free C-space; no point serves twice.
    """
    cand = candidates[world.clearances(candidates) >= common.margin]
    if len(cand) < 2:
        return None
    labels = component_labels(cand, free_components(world))
    free = labels >= 0
    sep = common.separation * common.size
    cases: list[tuple[np.ndarray, np.ndarray]] = []
    for si in range(len(cand)):
        if len(cases) == n_cases:
            break
        if not free[si]:
            continue
        start = cand[si]
        ok = free & (labels == labels[si]) & (np.hypot(*(cand - start).T) >= sep)
        ok[si] = False
        hits = np.flatnonzero(ok)
        if not len(hits):
            continue
        gi = int(hits[rng.integers(len(hits))])
        free[si] = free[gi] = False
        cases.append((start.copy(), cand[gi].copy()))
    if len(cases) < n_cases:
        return None
    for s, g in cases:  # the final word: the world view's own connectivity test
        if not world.connected(s, g):
            return None
    return cases
