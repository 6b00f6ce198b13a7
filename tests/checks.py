"""Independent path checks with shapely, sharing no code with the planner's geometry."""

from __future__ import annotations

import math

import numpy as np
import shapely
from shapely.geometry import LineString, Point, Polygon

from apf_mujoco.planning.scenario import Box, Cylinder, Scenario


def _box_polygon(b: Box) -> Polygon:
    c, s = math.cos(b.yaw), math.sin(b.yaw)
    hx, hy = b.size[0] / 2, b.size[1] / 2
    pts = [
        (b.center[0] + c * x - s * y, b.center[1] + s * x + c * y)
        for x, y in ((-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy))
    ]
    return Polygon(pts)


def workspace_distance(geom, shape: Box | Cylinder) -> float:
    """Exact workspace distance from a shapely geometry to an (ungrown) obstacle."""
    if isinstance(shape, Cylinder):
        return geom.distance(Point(shape.center)) - shape.radius
    return geom.distance(_box_polygon(shape))


def border_distance(geom, size: tuple[float, float]) -> float:
    xmin, ymin, xmax, ymax = geom.bounds
    return min(xmin, ymin, size[0] - xmax, size[1] - ymax)


def segment_cspace_clearance(a, b, scenario: Scenario, shapes=None) -> float:
    """C-space clearance of segment a-b: distance to every obstacle and the border minus r."""
    seg = LineString([a, b]) if tuple(a) != tuple(b) else Point(a)
    shapes = scenario.obstacles if shapes is None else shapes
    d = min(
        [workspace_distance(seg, s) for s in shapes] + [border_distance(seg, scenario.world_size)]
    )
    return d - scenario.robot.radius


def path_segment_clearances(path: np.ndarray, scenario: Scenario, shapes=None) -> np.ndarray:
    p = np.asarray(path, dtype=float)
    return np.array(
        [segment_cspace_clearance(p[i], p[i + 1], scenario, shapes) for i in range(len(p) - 1)]
    )


def length(path: np.ndarray) -> float:
    p = np.asarray(path, dtype=float)
    return float(np.hypot(*np.diff(p, axis=0).T).sum()) if len(p) > 1 else 0.0


__all__ = ["length", "path_segment_clearances", "segment_cspace_clearance", "shapely"]
