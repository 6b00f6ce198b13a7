"""The cases of an imported map: ``.scen`` problems, explicit pairs and random solvable ones.

* ``.scen`` problems: start and goal at the cell centres, named ``scen-<line>``;
  ``max_cases`` and ``bucket`` select some; a pair whose start or goal is not
  valid under SCENARIO.md -- a blocked cell, or one too close to an obstacle for
  the robot -- is skipped and counted.
* explicit start/goal pairs (``case-<i>``, world coordinates, or map-frame ones
  shifted by ``world.origin``; an invalid one is an error).
* random solvable ones (``random-<i>``, deterministic under ``seed``: start and
  goal are cell centres in one connected component of free C-space,
  :mod:`apf_mujoco.maps.free_space`).

Every case gets a time limit long enough to drive the world (:func:`_time_limit`).
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from typing import Any

import numpy as np

from apf_mujoco.maps.errors import MapImportError, _fail
from apf_mujoco.maps.free_space import _components, _valid_cells
from apf_mujoco.maps.grid import GridMap, cell_center
from apf_mujoco.maps.movingai import read_scen
from apf_mujoco.planning.scenario import MAX_TIME_LIMIT
from apf_mujoco.planning.world import WorldView

#: Random cases: start and goal at least this far apart, as a fraction of the
#: world's smaller side (when the component allows it).
RANDOM_SEPARATION = 0.25
#: Random cases keep this much C-space clearance (m) beyond the robot radius.
RANDOM_MARGIN = 1e-6
#: Random cases: the most cells the robot radius may span (the validity test of
#: a cell costs time in proportion).
MAX_REACH_CELLS = 256
#: Case points with a C-space clearance down to this (m, negative) are valid:
#: well within the scenario loader's tolerance for a point exactly robot.radius away.
POINT_TOLERANCE = 1e-10


def _time_limit(world: tuple[float, float], optimal: float = 0.0) -> float:
    """Simulated seconds a case gets: the default 120 s, or longer in a large
    world: twice its width plus height (or three times a known optimal path
    length) at the default top speed of 1 m/s; at most MAX_TIME_LIMIT."""
    need = max(2.0 * (world[0] + world[1]), 3.0 * optimal) / 1.0
    if not need <= MAX_TIME_LIMIT:  # also an infinite (or NaN) need: no ceil of it
        return float(MAX_TIME_LIMIT)
    return float(max(120.0, math.ceil(need)))


def _scen_cases(
    scen: str | os.PathLike[str],
    grid: GridMap,
    world: WorldView,
    cs: float,
    knowledge: str,
    max_cases: int | None,
    bucket: int | None,
) -> tuple[list[dict[str, Any]], tuple[int, ...]]:
    """The cases of the valid ``.scen`` problems (of ``bucket``, at most ``max_cases``)
    and the lines of the invalid ones skipped on the way."""
    pairs = read_scen(scen, grid)
    if bucket is not None:
        chosen = [p for p in pairs if p.bucket == bucket]
        if not chosen:
            have = sorted({p.bucket for p in pairs})
            shown = f"{have[0]}..{have[-1]}" if have else "none"
            raise _fail(scen, f"no problem in bucket {bucket} (buckets: {shown})")
        pairs = chosen
    if not pairs:
        raise _fail(scen, "no problems in the file")
    rows = grid.shape[0]
    starts = [cell_center(*p.start, rows, cs) for p in pairs]
    goals = [cell_center(*p.goal, rows, cs) for p in pairs]
    ok = world.clearances(np.array(starts + goals, dtype=np.float64)) >= -POINT_TOLERANCE
    ok = ok[: len(pairs)] & ok[len(pairs) :]
    out: list[dict[str, Any]] = []
    skipped: list[int] = []
    for p, s, g, good in zip(pairs, starts, goals, ok, strict=True):
        if max_cases is not None and len(out) >= max_cases:
            break
        if not good:
            skipped.append(p.line)
            continue
        limit = _time_limit(world.size, p.optimal_length * cs)
        out.append(_case(f"scen-{p.line}", s, g, knowledge, limit))
    if not out:
        raise _fail(
            scen,
            f"none of its {len(pairs)} problems is valid: every start or goal is blocked "
            f"or closer than the robot radius ({world.robot_radius:g} m) to an obstacle",
        )
    return out, tuple(skipped)


def _explicit_cases(
    cases: Sequence[Sequence[float]],
    world: WorldView,
    knowledge: str,
    shift: Sequence[float] = (0.0, 0.0),
) -> list[dict[str, Any]]:
    """Cases ``case-<i>`` of explicit start/goal pairs; an invalid point is an error.

    The pairs are given in a frame whose points are world points plus ``shift``
    (the map frame: ``shift`` is ``world.origin``); errors quote them as given.
    """
    out = []
    sx, sy = float(shift[0]), float(shift[1])
    where = "" if (sx, sy) == (0.0, 0.0) else " (map frame)"
    for i, pair in enumerate(cases, 1):
        given = _explicit_pair(i, pair)
        start, goal = ((p[0] - sx, p[1] - sy) for p in given)
        for label, p, shown in (("start", start, given[0]), ("goal", goal, given[1])):
            if world.clearance(p) < -POINT_TOLERANCE:
                raise MapImportError(
                    f"case {i} ({_xy(given[0])} -> {_xy(given[1])}{where}): the {label} "
                    f"{_xy(shown)} is " + _why_invalid(p, world, (sx, sy))
                )
        out.append(_case(f"case-{i}", start, goal, knowledge, _time_limit(world.size)))
    return out


def _random_cases(
    grid: GridMap, world: WorldView, cs: float, knowledge: str, n: int, seed: int
) -> list[dict[str, Any]]:
    """Cases ``random-<i>``: solvable start/goal pairs at cell centres (seeded)."""
    rows = grid.shape[0]
    pairs = _random_pairs(grid.occupied, cs, world.robot_radius, n, seed, grid.source)
    out = []
    for i, (s, g) in enumerate(pairs, 1):
        start, goal = cell_center(*s, rows, cs), cell_center(*g, rows, cs)
        out.append(_case(f"random-{i}", start, goal, knowledge, _time_limit(world.size)))
    return out


def _case(
    name: str, start: Sequence[float], goal: Sequence[float], knowledge: str, time_limit: float
) -> dict[str, Any]:
    return {
        "name": name,
        "start": [float(start[0]), float(start[1])],
        "goal": [float(goal[0]), float(goal[1])],
        "knowledge": knowledge,
        "time_limit": time_limit,
    }


def _explicit_pair(
    i: int, pair: Sequence[float]
) -> tuple[tuple[float, float], tuple[float, float]]:
    try:
        x0, y0, x1, y1 = (float(v) for v in pair)
    except (TypeError, ValueError):
        raise MapImportError(
            f"case {i}: expected four numbers x0, y0, x1, y1, got {pair!r}"
        ) from None
    if not all(math.isfinite(v) for v in (x0, y0, x1, y1)):
        raise MapImportError(f"case {i}: coordinates must be finite, got {pair!r}")
    return (x0, y0), (x1, y1)


def _xy(p: Sequence[float]) -> str:
    return f"({p[0]:g}, {p[1]:g})"


def _why_invalid(p: Sequence[float], world: WorldView, shift: Sequence[float] = (0.0, 0.0)) -> str:
    w, h = world.size
    radius = world.robot_radius
    if not (0.0 <= p[0] <= w and 0.0 <= p[1] <= h):
        if tuple(shift) != (0.0, 0.0):
            x0, y0 = shift
            box = f"[{x0:g}, {x0 + w:g}] x [{y0:g}, {y0 + h:g}]"
            return f"outside the world, {box} in the map frame"
        return f"outside the {w:g} x {h:g} m world"
    if min(p[0], w - p[0], p[1], h - p[1]) < radius:
        return f"closer than the robot radius ({radius:g} m) to the world border"
    return f"inside or closer than the robot radius ({radius:g} m) to an obstacle"


def _random_pairs(
    occupied: np.ndarray, cell_size: float, radius: float, n: int, seed: int, source: str
) -> list[tuple[tuple[int, int], tuple[int, int]]]:
    """``n`` start/goal cells ``((col, row), (col, row))``, each pair in one component.

    A cell is valid when its centre keeps the robot radius (plus
    :data:`RANDOM_MARGIN`) from every occupied cell and the border. Two valid
    cells next to each other are joined by a straight segment that keeps that
    clearance too (its clearance from any cell square is least at an end), so
    cells of one 4-connected component of valid cells are connected in free
    C-space: every pair is solvable. Starts are uniform over the valid cells of
    components of two cells or more; the goal is the farthest of a few cells
    drawn from the start's component, redrawn (a few times) until it is at
    least :data:`RANDOM_SEPARATION` of the map's smaller side away.
    """
    reach = (radius + RANDOM_MARGIN) / cell_size
    if reach > MAX_REACH_CELLS:
        raise _fail(
            source,
            f"random cases: the robot radius ({radius:g} m) spans {reach:.0f} cells of "
            f"{cell_size:g} m, at most {MAX_REACH_CELLS} supported; give the cases instead",
        )
    valid = _valid_cells(occupied, reach)
    labels, members, first = _components(valid)
    sizes = np.diff(first)
    starts = members[sizes[labels[members]] >= 2]
    if not len(starts):
        raise _fail(
            source,
            f"no two connected free cells keep the robot radius ({radius:g} m) from the "
            "obstacles: no random case can be made (use a smaller robot radius or a larger "
            "cell size)",
        )
    rows, cols = occupied.shape
    sep = RANDOM_SEPARATION * min(rows, cols)  # in cells
    rng = np.random.default_rng(seed)
    pairs = []
    for _ in range(n):
        best = (-1.0, -1, -1)
        for _try in range(64):
            s = int(starts[rng.integers(len(starts))])
            group = members[first[labels[s]] : first[labels[s] + 1]]
            goals = group[rng.integers(len(group), size=8)]
            goals = goals[goals != s]
            if len(goals):
                d = np.hypot(goals // cols - s // cols, goals % cols - s % cols)
                j = int(np.argmax(d))
                if d[j] > best[0]:
                    best = (float(d[j]), s, int(goals[j]))
                if best[0] >= sep:
                    break
        if best[1] < 0:  # only two-cell components, every draw the start itself
            s = int(starts[0])
            group = members[first[labels[s]] : first[labels[s] + 1]]
            best = (0.0, s, int(group[group != s][0]))
        _, s, g = best
        pairs.append(((s % cols, s // cols), (g % cols, g // cols)))
    return pairs
