"""The ``warehouse`` family: a hall of shelf rows, narrow aisles and cross aisles.

The hall's walls (``wall_thickness``, 0.3) run along the world border. Inside,
a free perimeter aisle (``cross_aisle_width``, default 4 robot widths, plus
what the rows leave over) surrounds the racking: rows of shelves
``shelf_depth`` (1.0) deep, parallel to x or to y (drawn per world), with an
aisle between every two rows whose width is drawn per aisle from
``aisle_width`` (default 1.25-3 robot widths, ``2 robot_radius`` each; a
number gives every aisle that width, a pair ``(lo, hi)`` a range; every aisle
must be wider than the robot). Every ``cross_every`` (3) shelf lengths
(``shelf_length``, 4.0) a cross aisle of ``cross_aisle_width`` cuts through
all rows; the runs of shelves between cross aisles are stretched to fill the
hall, and each is one long box. The cases go from one aisle to another far one
(candidate points on the centre lines of the aisles that give the start and
goal ``margin``; the cross and perimeter aisles only when no aisle does). Its
free C-space is one component (every aisle opens onto the perimeter aisle):
never redrawn.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np

from apf_mujoco.bench.families.family import CANDIDATES, Common, Family, random_points
from apf_mujoco.bench.families.options import integer, number, pair
from apf_mujoco.bench.world_generation import GenerationError
from apf_mujoco.planning.scenario import MAX_OBSTACLES, Box, Obstacle

__all__ = ["FAMILY", "build"]


def _aisle_range(
    aisle_width: float | Sequence[float] | None, r: float, size: float
) -> tuple[float, float]:
    """``(lo, hi)`` of the aisle widths; every one must exceed the robot's width."""
    if aisle_width is None:
        return 2.5 * r, 6.0 * r
    if isinstance(aisle_width, (int, float, np.integer, np.floating)) and not isinstance(
        aisle_width, bool
    ):
        a = number("aisle_width", aisle_width, 2.0 * r, size / 4.0, lo_open=True)
        return a, a
    return pair("aisle_width", aisle_width, 2.0 * r, size / 4.0)


def _rows(
    rng: np.random.Generator, lo: float, hi: float, depth: float, aisles: tuple[float, float]
) -> list[float]:
    """Lower edges of the shelf rows from ``lo`` up to ``hi`` (a drawn aisle between
    two rows), shifted so the span left over is split between both ends."""
    if hi - lo < depth:
        return []
    edges = [lo]
    while True:
        a = float(rng.uniform(*aisles)) if aisles[1] > aisles[0] else aisles[0]
        nxt = edges[-1] + depth + a
        if nxt + depth > hi:
            break
        edges.append(nxt)
    shift = (hi - (edges[-1] + depth)) / 2.0
    return [e + shift for e in edges]


def _runs(lo: float, hi: float, run: float, cross: float) -> list[tuple[float, float]]:
    """The shelf runs between cross aisles of width ``cross`` over ``[lo, hi]``:
    as many as the nominal ``run`` length suggests, stretched to fill the span."""
    span = hi - lo
    k = max(1, round((span + cross) / (run + cross)))
    length = (span - (k - 1) * cross) / k
    while k > 1 and length <= 0.0:
        k -= 1
        length = (span - (k - 1) * cross) / k
    return [(lo + i * (length + cross), lo + i * (length + cross) + length) for i in range(k)]


def _candidates(
    rng: np.random.Generator,
    rows: list[float],
    depth: float,
    runs: list[tuple[float, float]],
    need: float,
) -> np.ndarray:
    """Points on the centre lines of the aisles at least ``need`` wide (x along the
    rows, y across), in random order; empty when there are none."""
    centres = [
        (a + depth + b) / 2.0 for a, b in itertools.pairwise(rows) if b - (a + depth) >= need
    ]
    if not centres:
        return np.empty((0, 2))
    x0, x1 = runs[0][0], runs[-1][1]
    ys = np.asarray(centres)[rng.integers(len(centres), size=CANDIDATES)]
    xs = rng.uniform(x0, x1, size=CANDIDATES)
    return np.column_stack([xs, ys])


def build(
    rng: np.random.Generator,
    common: Common,
    aisle_width: float | Sequence[float] | None = None,
    shelf_depth: float = 1.0,
    shelf_length: float = 4.0,
    cross_every: int = 3,
    cross_aisle_width: float | None = None,
    wall_thickness: float = 0.3,
) -> tuple[list[Obstacle], np.ndarray]:
    """The hall's walls and shelf runs, and candidate points in the aisles."""
    size, r, m = common.size, common.robot_radius, common.margin
    aisles = _aisle_range(aisle_width, r, size)
    depth = number("shelf_depth", shelf_depth, 0.0, size / 4.0, lo_open=True)
    shelf = number("shelf_length", shelf_length, 0.0, size, lo_open=True)
    every = integer("cross_every", cross_every, 1, 1000)
    cw = 8.0 * r if cross_aisle_width is None else cross_aisle_width
    cw = number("cross_aisle_width", cw, 2.0 * r, size / 2.0, lo_open=True)
    t = number("wall_thickness", wall_thickness, 0.0, 1.0, lo_open=True)
    along_y = bool(rng.random() < 0.5)  # rows parallel to y instead of x
    lo, hi = t + cw, size - t - cw
    if hi - lo < max(depth, shelf):
        raise GenerationError(
            f"the {size:g} m hall leaves {hi - lo:g} m for shelves inside walls of {t:g} m and "
            f"a perimeter aisle of {cw:g} m; use a smaller cross_aisle_width, shelf_depth or "
            "shelf_length, or a larger size"
        )
    rows = _rows(rng, lo, hi, depth, aisles)
    runs = _runs(lo, hi, every * shelf, cw)
    if len(rows) * len(runs) + 4 > MAX_OBSTACLES:
        raise GenerationError(
            f"{len(rows)} rows of {len(runs)} shelf runs are more than {MAX_OBSTACLES} "
            "obstacles (the most a scenario holds); use a larger cross_every or shelf_length, "
            "wider aisles or a smaller size"
        )
    boxes = [Box(((a + b) / 2.0, y + depth / 2.0), (b - a, depth)) for y in rows for a, b in runs]
    walls = [
        Box((size / 2.0, t / 2.0), (size, t)),
        Box((size / 2.0, size - t / 2.0), (size, t)),
        Box((t / 2.0, size / 2.0), (t, size)),
        Box((size - t / 2.0, size / 2.0), (t, size)),
    ]
    points = _candidates(rng, rows, depth, runs, 2.0 * (r + m))
    if not len(points):  # no aisle takes a start: the cross and perimeter aisles do
        points = random_points(rng, size, r, CANDIDATES)
    if along_y:
        boxes = [Box((b.center[1], b.center[0]), (b.size[1], b.size[0])) for b in boxes]
        points = points[:, ::-1].copy()
    return walls + boxes, points


#: Obstacles per 100 m^2 with the default options: measured 3.0-4.2 on seeds 0-4 at
#: 20, 50, 100 and 200 m (12-13, 100-104, 357-375, 1564-1624 boxes).
FAMILY = Family("warehouse", build, connected=True, obstacle_range=(2.8, 4.3))
