"""The ``grid`` family: a random occupancy grid, centred in the world.

Cells of ``cell_size`` (0.5), each blocked with probability ``density`` (0.2;
0-0.5 accepted, 0.1-0.3 meant); blocked cells are merged into few boxes
(:func:`apf_mujoco.planning.occupancy.cells_to_boxes`). Its free C-space may
fall apart: a world without the cases asked for is redrawn.
"""

from __future__ import annotations

import numpy as np

from apf_mujoco.bench.families.family import CANDIDATES, Common, Family, random_points
from apf_mujoco.bench.families.options import number
from apf_mujoco.bench.world_generation import GenerationError
from apf_mujoco.planning.scenario import Box, Obstacle

__all__ = ["FAMILY", "build"]


def _cells_to_boxes(
    occupied: np.ndarray, cell_size: float, origin: tuple[float, float]
) -> list[Box]:
    from apf_mujoco.planning.occupancy import cells_to_boxes

    return list(cells_to_boxes(occupied, cell_size, origin=origin))


def build(
    rng: np.random.Generator,
    common: Common,
    cell_size: float = 0.5,
    density: float = 0.2,
) -> tuple[list[Obstacle], np.ndarray]:
    """The grid's blocked cells as boxes, and uniform candidate points."""
    size, r = common.size, common.robot_radius
    cell = number("cell_size", cell_size, 0.0, size / 2.0, lo_open=True)
    density = number("density", density, 0.0, 0.5)
    n = int(size // cell)
    if n * n > 4_000_000:
        raise GenerationError(
            f"cell_size {cell:g} m gives {n} x {n} cells in the {size:g} m world, "
            "more than 2000 x 2000; use a larger cell_size"
        )
    off = (size - n * cell) / 2.0
    occupied = rng.random((n, n)) < density
    boxes = _cells_to_boxes(occupied, cell, (off, off))
    return list(boxes), random_points(rng, size, r, CANDIDATES)


FAMILY = Family("grid", build, connected=False, obstacle_range=(45.0, 70.0))
