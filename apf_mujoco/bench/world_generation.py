"""What the seeded world generators share: their error, random obstacles, free space, file data.

The random worlds (:mod:`apf_mujoco.bench.random_worlds`) and the world families
(:mod:`apf_mujoco.bench.families`) both raise :class:`GenerationError`, draw
boxes and cylinders of the sizes :data:`BOX_SIDE` and :data:`CYLINDER_RADIUS`
(:func:`random_obstacles`) and walls in a turned frame (:func:`boxes_in_frame`),
label candidate starts and goals by the connected component of free C-space
holding them (:func:`free_components`, :func:`component_labels`), and hand
their world to
:func:`~apf_mujoco.planning.scenario.scenario_from_dict` as v1 file data
(:func:`scenario_data`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon

from apf_mujoco.bench.scenario_writer import shape_to_dict
from apf_mujoco.planning.scenario import Box, Cylinder, Obstacle
from apf_mujoco.planning.world import WorldView

__all__ = [
    "BOX_SIDE",
    "CYLINDER_RADIUS",
    "GenerationError",
    "boxes_in_frame",
    "component_labels",
    "free_components",
    "random_obstacles",
    "scenario_data",
]

#: Range of box side lengths (m), each side drawn uniformly.
BOX_SIDE: tuple[float, float] = (0.3, 4.0)
#: Range of cylinder radii (m).
CYLINDER_RADIUS: tuple[float, float] = (0.2, 1.5)


class GenerationError(ValueError):
    """Bad generator arguments, or no world met the constraints within ``max_tries``."""


def random_obstacles(rng: np.random.Generator, n: int, size: tuple[float, float]) -> list[Obstacle]:
    """``n`` boxes and cylinders (half each, on average) centred anywhere in the world."""
    out: list[Obstacle] = []
    w, h = size
    for _ in range(n):
        center = (float(rng.uniform(0.0, w)), float(rng.uniform(0.0, h)))
        if rng.random() < 0.5:
            sides = rng.uniform(*BOX_SIDE, size=2)
            yaw = float(rng.uniform(-math.pi / 2, math.pi / 2))
            out.append(Box(center, (float(sides[0]), float(sides[1])), yaw))
        else:
            out.append(Cylinder(center, float(rng.uniform(*CYLINDER_RADIUS))))
    return out


def boxes_in_frame(
    center: Sequence[float],
    yaw: float,
    parts: Sequence[tuple[tuple[float, float], tuple[float, float]]],
) -> list[Box]:
    """Boxes ``(offset, size)`` of a local frame at ``center`` turned by ``yaw``, each
    box turned with it."""
    c, s = math.cos(yaw), math.sin(yaw)
    boxes = []
    for (lx, ly), dims in parts:
        cx = float(center[0] + c * lx - s * ly)
        cy = float(center[1] + s * lx + c * ly)
        boxes.append(Box((cx, cy), dims, yaw))
    return boxes


def free_components(world: WorldView) -> list[Polygon]:
    """The connected components of the world's free C-space, as polygons."""
    free = world.free_space(0.0)
    if free.is_empty:
        return []
    return list(free.geoms) if isinstance(free, MultiPolygon) else [free]


def component_labels(points: np.ndarray, components: Sequence[Polygon]) -> np.ndarray:
    """Index of the free-space component holding each point (-1 for none)."""
    labels = np.full(len(points), -1, dtype=np.int64)
    if not len(points) or not components:
        return labels
    tree = shapely.STRtree(components)
    pi, ci = tree.query(shapely.points(points), predicate="within")
    labels[pi[::-1]] = ci[::-1]  # a point on two components' boundary: the first
    return labels


def scenario_data(
    name: str,
    size: tuple[float, float],
    robot_radius: float,
    obstacles: Sequence[Obstacle],
    cases: Sequence[tuple[np.ndarray, np.ndarray]],
    knowledge: str,
    moving: Sequence[dict[str, Any]] = (),
) -> dict[str, Any]:
    """The v1 file data of a generated world (defaults for everything not drawn):
    cases ``c1..cN`` from the (start, goal) pairs, ``moving`` the
    ``moving_obstacles`` entries (left out when there are none)."""
    return {
        "format": 1,
        "name": name,
        "world": {"size": [size[0], size[1]]},
        "robot": {"radius": robot_radius},
        "obstacles": [shape_to_dict(o) for o in obstacles],
        **({"moving_obstacles": list(moving)} if moving else {}),
        "cases": [
            {
                "name": f"c{i + 1}",
                "start": [float(s[0]), float(s[1])],
                "goal": [float(g[0]), float(g[1])],
                "knowledge": knowledge,
            }
            for i, (s, g) in enumerate(cases)
        ],
    }
