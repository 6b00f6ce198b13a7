"""The ``forest`` family: cylinder trees thrown as darts, every gap passable.

Cylinders of radii drawn from ``radius`` ((0.1, 0.5)), ``density`` trees per
100 m^2 (20), dart-throwing with a spatial hash: every two trees, and every
tree and the border, are at least ``min_gap`` apart (default ``2 (robot_radius
+ margin)``, which must exceed the robot's diameter), so the forest is passable
everywhere (free C-space is one component: never redrawn).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from apf_mujoco.bench.families.family import CANDIDATES, Common, Family, random_points
from apf_mujoco.bench.families.options import number, pair
from apf_mujoco.bench.world_generation import GenerationError
from apf_mujoco.planning.scenario import MAX_OBSTACLES, Cylinder, Obstacle

__all__ = ["FAMILY", "build"]


def build(
    rng: np.random.Generator,
    common: Common,
    density: float = 20.0,
    radius: Sequence[float] = (0.1, 0.5),
    min_gap: float | None = None,
) -> tuple[list[Obstacle], np.ndarray]:
    """The forest's trees, and uniform candidate points."""
    size, r, m = common.size, common.robot_radius, common.margin
    density = number("density", density, 0.0, 100.0)
    r_lo, r_hi = pair("radius", radius, 0.0, size / 8.0)
    gap = 2.0 * (r + m) if min_gap is None else min_gap
    gap = number("min_gap", gap, 2.0 * r, size / 4.0, lo_open=True)
    target = round(density * size * size / 100.0)
    if target > MAX_OBSTACLES:
        raise GenerationError(
            f"density {density:g} gives {target} trees, more than {MAX_OBSTACLES} "
            "(the most a scenario holds); use a lower density"
        )
    lo_c, hi_c = r_lo + gap, size - r_lo - gap
    if hi_c <= lo_c and target:
        raise GenerationError(f"radius {radius!r} with min_gap {gap:g} leaves no room for trees")
    xs, ys, rs = _throw_darts(rng, size, target, (r_lo, r_hi), gap)
    if len(rs) < target:
        raise GenerationError(
            f"only {len(rs)} of {target} trees fit with min_gap {gap:g} m and radius "
            f"{r_lo:g}-{r_hi:g} m (density {density:g}); use a lower density, smaller "
            "trees or a smaller min_gap"
        )
    trees: list[Obstacle] = [Cylinder((x, y), rr) for x, y, rr in zip(xs, ys, rs, strict=True)]
    return trees, random_points(rng, size, r, CANDIDATES)


def _throw_darts(
    rng: np.random.Generator,
    size: float,
    target: int,
    radius: tuple[float, float],
    gap: float,
) -> tuple[list[float], list[float], list[float]]:
    """Centres and radii of up to ``target`` trees ``gap`` apart (and off the border),
    drawn in batches until ``60 target + 1000`` darts are spent."""
    r_lo, r_hi = radius
    reach = 2.0 * r_hi + gap  # farthest centre distance that can conflict
    cells = max(1, int(size // reach))
    hash_size = size / cells
    grid: dict[tuple[int, int], list[int]] = {}
    xs: list[float] = []
    ys: list[float] = []
    rs: list[float] = []
    attempts, budget = 0, 60 * target + 1000
    while len(rs) < target and attempts < budget:
        batch = 1024
        attempts += batch
        rad = rng.uniform(r_lo, r_hi, batch)
        px = rng.uniform(0.0, 1.0, batch)
        py = rng.uniform(0.0, 1.0, batch)
        for k in range(batch):
            rk = float(rad[k])
            lo, hi = rk + gap, size - rk - gap
            if hi <= lo:
                continue
            x = lo + float(px[k]) * (hi - lo)
            y = lo + float(py[k]) * (hi - lo)
            ci, cj = int(x // hash_size), int(y // hash_size)
            if _clashes(grid, (xs, ys, rs), (ci, cj), (x, y, rk), gap):
                continue
            grid.setdefault((ci, cj), []).append(len(rs))
            xs.append(x)
            ys.append(y)
            rs.append(rk)
            if len(rs) == target:
                break
    return xs, ys, rs


def _clashes(
    grid: dict[tuple[int, int], list[int]],
    trees: tuple[list[float], list[float], list[float]],
    cell: tuple[int, int],
    tree: tuple[float, float, float],
    gap: float,
) -> bool:
    """Whether ``tree`` (x, y, radius) comes closer than ``gap`` to one of ``trees``
    hashed into ``cell`` or a cell next to it."""
    xs, ys, rs = trees
    ci, cj = cell
    x, y, rk = tree
    for a in (ci - 1, ci, ci + 1):
        for b in (cj - 1, cj, cj + 1):
            for q in grid.get((a, b), ()):
                need = rk + rs[q] + gap
                dx, dy = x - xs[q], y - ys[q]
                if dx * dx + dy * dy < need * need:
                    return True
    return False


FAMILY = Family("forest", build, connected=True, obstacle_range=(19.0, 21.0))
