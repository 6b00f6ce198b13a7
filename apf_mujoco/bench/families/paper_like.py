"""The ``paper_like`` family: the sparse world of the paper, scaled to the size.

As ``apf_mujoco/scenarios/paper_like.yaml``: ``density`` obstacles per 100 m^2
(3.0, as the 12 obstacles of the 20 m world), boxes with sides in
:data:`~apf_mujoco.bench.world_generation.BOX_SIDE` at random yaw and cylinders
with radii in :data:`~apf_mujoco.bench.world_generation.CYLINDER_RADIUS`, half
each, plus ``u_traps`` U-shaped traps (default one per 400 m^2). Its free
C-space may fall apart: a world without the cases asked for is redrawn.
"""

from __future__ import annotations

import math

import numpy as np

from apf_mujoco.bench.families.family import CANDIDATES, Common, Family, random_points
from apf_mujoco.bench.families.options import integer, number
from apf_mujoco.bench.world_generation import GenerationError, boxes_in_frame, random_obstacles
from apf_mujoco.planning.scenario import MAX_OBSTACLES, Obstacle

__all__ = ["FAMILY", "build"]


def _u_trap(rng: np.random.Generator, center: np.ndarray) -> list[Obstacle]:
    """Three boxes: a U open to a random side (inside 2.4-3.6 m wide, 2.5-4 m deep)."""
    width = float(rng.uniform(2.4, 3.6))
    depth = float(rng.uniform(2.5, 4.0))
    t = 0.6
    yaw = float(rng.uniform(-math.pi, math.pi))
    # local frame: the opening faces +x; back wall at x = -depth / 2
    parts = (
        ((-depth / 2.0 - t / 2.0, 0.0), (t, width + 2.0 * t)),
        ((0.0, width / 2.0 + t / 2.0), (depth, t)),
        ((0.0, -width / 2.0 - t / 2.0), (depth, t)),
    )
    return list(boxes_in_frame(center, yaw, parts))


def build(
    rng: np.random.Generator,
    common: Common,
    density: float = 3.0,
    u_traps: int | None = None,
) -> tuple[list[Obstacle], np.ndarray]:
    """The traps and the random boxes and cylinders, and uniform candidate points."""
    size, r = common.size, common.robot_radius
    density = number("density", density, 0.0, 50.0)
    area = size * size / 100.0
    traps = round(area / 4.0) if u_traps is None else u_traps
    traps = integer("u_traps", traps, 0, MAX_OBSTACLES // 3)
    n = round(density * area)
    if n + 3 * traps > MAX_OBSTACLES:
        raise GenerationError(
            f"density {density:g} and u_traps {traps} give more than {MAX_OBSTACLES} obstacles"
        )
    out: list[Obstacle] = []
    for _ in range(traps):
        out.extend(_u_trap(rng, rng.uniform(3.0, size - 3.0, size=2)))
    out.extend(random_obstacles(rng, n, (size, size)))
    return out, random_points(rng, size, r, CANDIDATES)


FAMILY = Family("paper_like", build, connected=False, obstacle_range=(3.0, 5.0))
