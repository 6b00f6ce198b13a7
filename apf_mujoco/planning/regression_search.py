"""Regression search (RS): shortening the APF point sequence (Section 3.4, Fig. 9).

The paper's algorithm (steps 6-21 of Section 3.4), greedily: from the current
anchor, connect to ever later APF points while the segment stays feasible --
it crosses no obstacle and keeps a C-space clearance of at least ``D0`` from
every obstacle; the last
feasible point becomes the next anchor, until the goal is an anchor. That is
the Fig. 9 prose ("T_i is the terminative point", Fig. 9(g)-(h)); step 12 read
literally would restart from T_j, the first infeasible point, and keep a
segment that crosses the obstacle. The
segment from an anchor to the very next APF point is always kept, even when it
is closer than ``D0`` to an obstacle (the APF itself went there safely), so RS
never fails and never makes the path longer.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from apf_mujoco.planning.geometry import segment_clearance
from apf_mujoco.planning.world import WorldView


@njit(cache=True)
def regression_search_indices(path, D0, w):
    """Indices into ``path`` (n, 2) of the RS anchors, first 0 and last n-1."""
    n = path.shape[0]
    idx = np.empty(max(n, 1), dtype=np.int64)
    idx[0] = 0
    m = 1
    a = 0
    while a < n - 1:
        j = a + 1
        while j + 1 < n:
            c = segment_clearance(path[a, 0], path[a, 1], path[j + 1, 0], path[j + 1, 1], w)
            if c < D0:
                break
            j += 1
        idx[m] = j
        m += 1
        a = j
    return idx[:m]


def regression_search(path: np.ndarray, world: WorldView, D0: float) -> np.ndarray:
    """The RS path: the anchors of :func:`regression_search_indices` as an (m, 2) array."""
    p = np.ascontiguousarray(path, dtype=np.float64)
    if len(p) < 2:
        return p.copy()
    return p[regression_search_indices(p, float(D0), world.kernel)]
