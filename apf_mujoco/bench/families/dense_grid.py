"""The ``dense_grid`` family: a random occupancy grid of cells one robot diameter wide.

Cells of ``cell_size`` (default ``2.25 robot_radius``: one robot diameter and
an eighth, 0.45 m for the 0.2 m robot), each blocked with probability
``density`` (0.25; 0-0.5 accepted, 0.2-0.3 meant), the grid centred in the
world; blocked cells are merged into few boxes
(:func:`apf_mujoco.planning.occupancy.cells_to_boxes`). A free cell between two
blocked ones is a squeeze of ``cell_size - 2 robot_radius`` (0.05 m) in
C-space, and two blocked cells touching at a corner close the diagonal: the
free C-space is held together by one-cell squeezes and may fall apart, so a
world without the cases asked for is redrawn. (Cells of exactly one robot
diameter would leave every squeeze zero wide: the free space would then hang
together only by slivers of rounding, and fall apart into pockets of a few
square metres once those are closed.) A world whose boxes are more than a
scenario holds raises :class:`GenerationError` naming ``cell_size`` (with the
default cells, from about 110 m at ``density`` 0.25).
"""

from __future__ import annotations

import math

import numpy as np

from apf_mujoco.bench.families import grid
from apf_mujoco.bench.families.family import Common, Family
from apf_mujoco.bench.world_generation import GenerationError
from apf_mujoco.planning.scenario import MAX_OBSTACLES, Obstacle

__all__ = ["FAMILY", "build"]


def build(
    rng: np.random.Generator,
    common: Common,
    cell_size: float | None = None,
    density: float = 0.25,
) -> tuple[list[Obstacle], np.ndarray]:
    """The grid's blocked cells as boxes, and uniform candidate points: the
    ``grid`` family's world (:func:`apf_mujoco.bench.families.grid.build`, the
    same random draws) at this family's cell and density, refused when it needs
    more boxes than a scenario holds."""
    cell = 2.25 * common.robot_radius if cell_size is None else cell_size
    boxes, points = grid.build(rng, common, cell_size=cell, density=density)
    if len(boxes) > MAX_OBSTACLES:
        fit = float(cell) * math.sqrt(len(boxes) / MAX_OBSTACLES) * 1.05
        raise GenerationError(
            f"cell_size {cell:g} m and density {density:g} give {len(boxes)} boxes in the "
            f"{common.size:g} m world, more than {MAX_OBSTACLES} (the most a scenario holds); "
            f"use a larger cell_size (about {fit:.2g} m or more), a lower density or a "
            "smaller size"
        )
    return boxes, points


#: Obstacles per 100 m^2 with the default options: measured 75.7-81.0 on seeds 0-4 at
#: 20, 50 and 100 m (303-324, 1967-2017, 7956-8020 boxes; 200 m: about 32 000, too many).
FAMILY = Family("dense_grid", build, connected=False, obstacle_range=(74.0, 83.0))
