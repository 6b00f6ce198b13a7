"""An independent check of the paths the planners report as found.

The benchmarks never trust a planner's own kernels to say that its path is
collision-free: :func:`path_clearance` measures it with shapely, from the
path to each box polygon and each disc, minus the robot radius, and to the
border; :func:`judge_path` turns that into a verdict. A path that comes closer
than ``-COLLISION_TOLERANCE`` (a collision), or that does not run from the
start to the goal, is a failure (``reason`` ``collision`` / ``bad_path``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import lru_cache
from typing import Any

import numpy as np
import shapely
from shapely.geometry import Polygon

from apf_mujoco.planning.scenario import Box, Cylinder, Scenario

__all__ = ["COLLISION_TOLERANCE", "END_TOLERANCE", "judge_path", "path_clearance"]

#: A path closer than this (m, C-space clearance) to an obstacle or the border collides.
COLLISION_TOLERANCE = 1e-6
#: A path must start and end within this distance (m) of the case's start and goal.
END_TOLERANCE = 1e-6


def path_clearance(scenario: Scenario, path: np.ndarray) -> float:
    """Least C-space clearance (m) along the polyline ``path`` in the static world of
    ``scenario``, computed with shapely, independently of the planners' kernels:
    the distance from the path to each box polygon and each disc, less the robot
    radius, and to the border, less the robot radius. Negative: a collision.
    """
    pts = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    if not len(pts):
        return -math.inf
    r = float(scenario.robot.radius)
    W, H = (float(v) for v in scenario.world_size)
    border = float(
        np.min(np.concatenate((pts[:, 0] - r, W - r - pts[:, 0], pts[:, 1] - r, H - r - pts[:, 1])))
    )
    if not scenario.obstacles:
        return border
    line = shapely.LineString(pts) if len(pts) > 1 else shapely.Point(pts[0])
    geoms, extra, tree = _shapes(scenario.obstacles)
    best = border
    reach = max(0.0, best) + r + float(np.max(extra)) + 1e-9
    near = tree.query(line, predicate="dwithin", distance=reach)
    if len(near):
        d = shapely.distance(line, geoms[near]) - extra[near] - r
        best = min(best, float(np.min(d)))
    return best


@lru_cache(maxsize=4)
def _shapes(obstacles: tuple[Box | Cylinder, ...]) -> tuple[np.ndarray, np.ndarray, Any]:
    """Box polygons and disc centres, with what to subtract from a distance (the
    radius), and their STR tree."""
    geoms, extra = [], []
    for o in obstacles:
        if isinstance(o, Box):
            geoms.append(Polygon(o.corners()))
            extra.append(0.0)
        else:
            assert isinstance(o, Cylinder)
            geoms.append(shapely.Point(o.center))
            extra.append(float(o.radius))
    arr = np.array(geoms, dtype=object)
    return arr, np.array(extra, dtype=np.float64), shapely.STRtree(arr)


def judge_path(
    scenario: Scenario, start: Sequence[float], goal: Sequence[float], path: np.ndarray
) -> tuple[bool, str, float]:
    """``(ok, reason, clearance)`` of a path a planner reports as found."""
    pts = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    if len(pts) < 1 or not np.all(np.isfinite(pts)):
        return False, "bad_path", math.nan
    ends = (float(np.hypot(*(pts[0] - start))), float(np.hypot(*(pts[-1] - goal))))
    clear = path_clearance(scenario, pts)
    if clear < -COLLISION_TOLERANCE:
        return False, "collision", clear
    if max(ends) > END_TOLERANCE:
        return False, "bad_path", clear
    return True, "", clear
