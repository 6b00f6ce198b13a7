"""Distance and clearance queries against the planner's view of the world.

The robot is a disc of radius ``r``; we plan for its centre in configuration
space (C-space), where every obstacle is grown by ``r``. All distances returned
here are **C-space clearances**: the workspace distance from the robot centre
to the obstacle minus ``r`` (negative inside an obstacle). Paper quantities
``rho`` (eq. (6)), ``rho0``, ``d_ob`` and ``D0`` are measured this way, so a
clearance of ``D0`` means the robot's rim keeps ``D0`` from the obstacle.

The queries are compiled (numba) and take the world view packed flat, a
:class:`KernelWorld`. This module is their one import path; the code is in

=======================  ======================================================
``shape_features``       distance, direction and feature kind of one box or
                         circle (from a point or a segment)
``spatial_index``        the uniform grids over shapes and sensed points
``packed_world``         :class:`KernelWorld` and :func:`kernel_world`, the
                         index's switch ``USE_INDEX``, :func:`candidates_visited`
``feature_rows``         per-obstacle rows of the APF step, eqs. (6)-(10)
``clearance``            clearance of a point, a segment, a path (Section 3.4)
=======================  ======================================================

(all in :mod:`apf_mujoco.planning`). The index is switched where it is read,
``apf_mujoco.planning.packed_world.USE_INDEX``, and only there: this module does
not re-export the switch, since setting a copy of it here would do nothing.
"""

from __future__ import annotations

import numpy as np

from apf_mujoco.planning.clearance import (
    clearance,
    path_clearances,
    point_clearances,
    segment_clearance,
    segment_clearance_below,
)
from apf_mujoco.planning.feature_rows import near_features, nearest_feature, obstacle_features
from apf_mujoco.planning.packed_world import (
    INDEX_MIN_ITEMS,
    KernelWorld,
    candidates_visited,
    kernel_world,
)
from apf_mujoco.planning.shape_features import FACE, ROUND, SENSED_FACE_SPAN, VERTEX
from apf_mujoco.planning.spatial_index import (
    INDEX_CELL,
    INDEX_CELLS_PER_ITEM,
    INDEX_MAX_CELLS,
    INDEX_MAX_ENTRIES,
    INDEX_REACH,
    Grid,
)

__all__ = [
    "BOUNDARY_TOL",
    "FACE",
    "INDEX_CELL",
    "INDEX_CELLS_PER_ITEM",
    "INDEX_MAX_CELLS",
    "INDEX_MAX_ENTRIES",
    "INDEX_MIN_ITEMS",
    "INDEX_REACH",
    "ROUND",
    "SENSED_FACE_SPAN",
    "VERTEX",
    "Grid",
    "KernelWorld",
    "candidates_visited",
    "clearance",
    "kernel_world",
    "near_features",
    "nearest_feature",
    "obstacle_features",
    "path_clearances",
    "point_clearances",
    "polyline_length",
    "segment_clearance",
    "segment_clearance_below",
]

#: A C-space clearance within this (m) of 0 is on the boundary: round-off of a
#: start or goal placed exactly ``robot.radius`` from an obstacle or the border,
#: which SCENARIO.md allows.
BOUNDARY_TOL = 1e-9


def polyline_length(path: np.ndarray) -> float:
    """Euclidean length of a polyline given as an (n, 2) array."""
    p = np.asarray(path, dtype=float)
    if len(p) < 2:
        return 0.0
    return float(np.hypot(*np.diff(p, axis=0).T).sum())
