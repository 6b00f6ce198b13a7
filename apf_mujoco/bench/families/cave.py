"""The ``cave`` family: irregular game-map walls grown by a cellular automaton.

A square grid of cells at least ``cell_size`` wide (default 4 robot radii: the
narrowest passage, one cell, is two robot widths; the cells are stretched to
fill the world), its outer ring wall, every other cell a wall with probability
``fill`` (0.45); then ``steps`` (4) smoothing steps of the 4-5 rule (a cell is
a wall next step when at least 5 of the 9 cells of its 3 x 3 neighbourhood,
itself included, are walls; cells beyond the grid count as walls). Only the
largest 4-connected free region is kept, the others are filled. The wall cells
are merged into few boxes (:func:`apf_mujoco.planning.occupancy.cells_to_boxes`).
As ``cell_size`` exceeds the robot's diameter, edge-adjacent free cells are
joined in C-space and cells touching only at a corner are not: the free
C-space is one component. (A small world's cave may still be too small for
cases ``separation`` apart: such a world is redrawn.) The candidate starts
and goals are the free cells' centres, jittered, in random order.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from apf_mujoco.bench.families.family import CANDIDATES, Common, Family
from apf_mujoco.bench.families.options import integer, number
from apf_mujoco.bench.world_generation import GenerationError
from apf_mujoco.planning.scenario import MAX_OBSTACLES, Box, Obstacle

__all__ = ["FAMILY", "build", "largest_region", "smooth"]


def smooth(walls: np.ndarray) -> np.ndarray:
    """One step of the 4-5 rule: a wall where at least 5 of the 3 x 3 cells round a
    cell (itself included) are walls; cells beyond the grid are walls."""
    padded = np.pad(walls, 1, constant_values=True).astype(np.int8)
    n, m = walls.shape
    count = sum(padded[a : a + n, b : b + m] for a in range(3) for b in range(3))
    return count >= 5


def largest_region(walls: np.ndarray) -> np.ndarray:
    """``walls`` with every 4-connected free region but the largest filled (the
    first found in reading order among the largest)."""
    n, m = walls.shape
    free = (~walls.ravel()).tolist()
    label = [-1] * (n * m)
    sizes: list[int] = []
    for start in np.flatnonzero(~walls.ravel()).tolist():
        if label[start] >= 0:
            continue
        k = len(sizes)
        label[start] = k
        todo, count = deque([start]), 0
        while todo:
            c = todo.popleft()
            count += 1
            i, j = divmod(c, m)
            for nb, ok in ((c - m, i > 0), (c + m, i < n - 1), (c - 1, j > 0), (c + 1, j < m - 1)):
                if ok and free[nb] and label[nb] < 0:
                    label[nb] = k
                    todo.append(nb)
        sizes.append(count)
    if not sizes:
        return walls.copy()
    keep = int(np.argmax(sizes))
    return (np.asarray(label) != keep).reshape(n, m)


def _cells_to_boxes(walls: np.ndarray, cell: float) -> list[Box]:
    from apf_mujoco.planning.occupancy import cells_to_boxes

    return list(cells_to_boxes(walls, cell, origin=(0.0, 0.0)))


def build(
    rng: np.random.Generator,
    common: Common,
    cell_size: float | None = None,
    fill: float = 0.45,
    steps: int = 4,
) -> tuple[list[Obstacle], np.ndarray]:
    """The cave's walls as boxes, and the free cells' centres as candidate points."""
    size, r = common.size, common.robot_radius
    c = 4.0 * r if cell_size is None else cell_size
    c = number("cell_size", c, 2.0 * r, size / 8.0, lo_open=True)
    fill = number("fill", fill, 0.0, 0.75)
    steps = integer("steps", steps, 0, 20)
    n = int(size // c)
    if n * n > 4_000_000:
        raise GenerationError(
            f"cell_size {c:g} m gives {n} x {n} cells in the {size:g} m world, "
            "more than 2000 x 2000; use a larger cell_size"
        )
    cell = size / n  # stretched to fill the world
    walls = rng.random((n, n)) < fill
    walls[0, :] = walls[-1, :] = walls[:, 0] = walls[:, -1] = True
    for _ in range(steps):
        walls = smooth(walls)
    walls = largest_region(walls)
    if walls.all():
        raise GenerationError(f"fill {fill:g} leaves the cave no free cell; use a lower fill")
    boxes = _cells_to_boxes(walls, cell)
    if len(boxes) > MAX_OBSTACLES:
        raise GenerationError(
            f"cell_size {c:g} m gives a {size:g} m cave of {len(boxes)} boxes, more than "
            f"{MAX_OBSTACLES} (the most a scenario holds); use a larger cell_size"
        )
    rows, cols = np.nonzero(~walls)  # row 0 at the top (cells_to_boxes' convention)
    centres = np.column_stack([(cols + 0.5) * cell, (n - rows - 0.5) * cell])
    order = rng.permutation(len(centres))[:CANDIDATES]
    jitter = rng.uniform(-0.25, 0.25, size=(len(order), 2)) * cell
    return list(boxes), centres[order] + jitter


#: Obstacles per 100 m^2 with the default options: measured 4.75-9.0 on seeds 0-4 at
#: 20, 50, 100 and 200 m (19-36, 171-191, 724-767, 2879-3027 boxes).
FAMILY = Family("cave", build, connected=False, obstacle_range=(4.5, 9.5))
