"""Seeded random worlds: scenarios for property tests and benchmarks.

:func:`random_scenario` builds a world of randomly placed boxes and cylinders
with random planning cases in it, deterministically from an integer seed (a
:class:`numpy.random.Generator`). The result is built through
:func:`~apf_mujoco.planning.scenario.scenario_from_dict`, so it satisfies every validity
rule of ``SCENARIO.md``. The ``solvable`` switch asks for worlds whose goal is
(``True``) or is not (``False``) in the start's connected component of free
C-space, as decided by :meth:`WorldView.connected`; an unsolvable case that
does not occur naturally is made by walling the goal in with a ring of four
boxes.

:func:`scenarios` is a Hypothesis strategy, and :func:`main` is the command
line, which writes the world with
:func:`~apf_mujoco.bench.scenario_writer.write_scenario`::

    python -m apf_mujoco.bench.random_worlds OUT.yaml --seed 3 --obstacles 5-40 --cases 2

With ``--family`` it writes a world of :mod:`apf_mujoco.bench.families` instead
(this module sits on top of that one). What both generators share -- the
error, the random shapes, the free-space labels -- is in
:mod:`apf_mujoco.bench.world_generation`.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from apf_mujoco.bench._cli import Parser, int_at_least, parse_args, positive_number
from apf_mujoco.bench.families import FAMILIES, write_family
from apf_mujoco.bench.scenario_writer import SCENARIO_SUFFIXES, write_scenario
from apf_mujoco.bench.world_generation import (
    BOX_SIDE,
    CYLINDER_RADIUS,
    GenerationError,
    boxes_in_frame,
    component_labels,
    free_components,
    random_obstacles,
    scenario_data,
)
from apf_mujoco.output import OutputError, check_writable
from apf_mujoco.planning.scenario import (
    KNOWLEDGE_LEVELS,
    MAX_CASES,
    MAX_OBSTACLES,
    Box,
    Obstacle,
    Scenario,
    scenario_from_dict,
)
from apf_mujoco.planning.world import WorldView

if TYPE_CHECKING:
    from hypothesis.strategies import SearchStrategy

__all__ = [
    "BOX_SIDE",
    "CYLINDER_RADIUS",
    "GenerationError",
    "build_parser",
    "main",
    "random_scenario",
    "scenarios",
]

#: Start and goal keep at least this C-space clearance (m) beyond ``robot.radius``.
POINT_MARGIN = 1e-3
#: Candidate points drawn per world when looking for starts and goals.
_CANDIDATES = 2048


# ------------------------------------------------------------------------ helpers


def _count_range(n_obstacles: int | tuple[int, int]) -> tuple[int, int]:
    if isinstance(n_obstacles, (int, np.integer)) and not isinstance(n_obstacles, bool):
        lo = hi = int(n_obstacles)
    else:
        try:
            lo, hi = (int(v) for v in n_obstacles)  # type: ignore[union-attr]
        except (TypeError, ValueError):
            raise GenerationError(
                f"n_obstacles must be an integer or a (lo, hi) pair, got {n_obstacles!r}"
            ) from None
    if lo < 0 or hi < lo:
        raise GenerationError(f"n_obstacles must satisfy 0 <= lo <= hi, got ({lo}, {hi})")
    if hi > MAX_OBSTACLES:
        raise GenerationError(
            f"n_obstacles: at most {MAX_OBSTACLES} (the most a scenario file may hold), got {hi}"
        )
    return lo, hi


def _ring(rng: np.random.Generator, center: np.ndarray, robot_radius: float) -> list[Box]:
    """Four overlapping boxes walling in ``center`` (a closed square ring, random yaw)."""
    inner = robot_radius + float(rng.uniform(0.15, 1.0))  # centre to the ring's inside
    t = float(rng.uniform(0.3, 0.6))  # wall thickness
    yaw = float(rng.uniform(-math.pi / 4, math.pi / 4))
    long = 2.0 * (inner + t)
    off = inner + t / 2.0
    parts = (
        ((0.0, off), (long, t)),
        ((0.0, -off), (long, t)),
        ((off, 0.0), (t, long)),
        ((-off, 0.0), (t, long)),
    )
    return boxes_in_frame(center, yaw, parts)


def _candidates(
    rng: np.random.Generator, world: WorldView, size: tuple[float, float], r: float
) -> np.ndarray:
    """Uniform random points of the world that are valid starts/goals, in draw order."""
    w, h = size
    pts = np.column_stack((rng.uniform(r, w - r, _CANDIDATES), rng.uniform(r, h - r, _CANDIDATES)))
    return pts[world.clearances(pts) >= POINT_MARGIN]


def _valid_point(world: WorldView, p: np.ndarray) -> bool:
    return world.clearance(p) >= POINT_MARGIN


# ---------------------------------------------------------------------- generator


def random_scenario(
    seed: int,
    *,
    n_obstacles: int | tuple[int, int] = (5, 40),
    size: tuple[float, float] = (20.0, 20.0),
    n_cases: int = 1,
    solvable: bool | None = True,
    knowledge: str = "known",
    max_tries: int = 200,
    robot_radius: float = 0.2,
    min_separation: float | None = None,
) -> Scenario:
    """A random world with ``n_cases`` random cases, the same for the same arguments.

    Obstacles: ``n_obstacles`` (an exact count or an inclusive ``(lo, hi)``
    range drawn once per world) boxes with sides in :data:`BOX_SIDE` and random
    yaw, and cylinders with radii in :data:`CYLINDER_RADIUS`, half each on
    average, centred uniformly in the world (they may stick out of it).
    Cases ``c1..cN``: start and goal are uniform over the valid points (inside
    the world with ``robot_radius`` to spare and at least ``robot_radius`` +
    :data:`POINT_MARGIN` from every obstacle), at least ``min_separation``
    apart (default a quarter of the world's smaller side).

    ``solvable``: ``True`` -- every goal is connected to its start in free
    C-space (:meth:`WorldView.connected`); ``False`` -- none is (a goal that is
    not cut off naturally is walled in by a ring of four extra boxes, so the
    world then holds more than ``n_obstacles`` obstacles); ``None`` -- no
    constraint. A world that cannot satisfy this is redrawn, at most
    ``max_tries`` times, then :class:`GenerationError` is raised.
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise GenerationError(f"seed must be an integer >= 0, got {seed!r}")
    w, h = _check_size(size)
    lo, hi = _count_range(n_obstacles)
    _check_choices(n_cases, solvable, knowledge, max_tries)
    r, sep = _check_lengths(robot_radius, min_separation, (w, h))

    rng = np.random.default_rng(int(seed))
    for _ in range(int(max_tries)):
        n = int(rng.integers(lo, hi + 1))
        obstacles = random_obstacles(rng, n, (w, h))
        found = _place_cases(rng, obstacles, (w, h), r, int(n_cases), solvable, sep)
        if found is None:
            continue
        data = scenario_data(f"random-{int(seed)}", (w, h), r, *found, knowledge)
        return scenario_from_dict(data, source=f"<random seed {int(seed)}>")
    what = {True: "solvable", False: "unsolvable", None: "valid"}[solvable]
    raise GenerationError(
        f"no {what} world with {n_cases} case(s) found in {max_tries} tries "
        f"(seed {seed}, {lo}-{hi} obstacles in {w:g} x {h:g} m); "
        "use fewer obstacles, a larger world or more tries"
    )


def _check_size(size: Sequence[float]) -> tuple[float, float]:
    try:
        w, h = (float(v) for v in size)
    except (TypeError, ValueError):
        raise GenerationError(f"size must be two numbers (width, height), got {size!r}") from None
    if not (math.isfinite(w) and math.isfinite(h) and w > 0.0 and h > 0.0):
        raise GenerationError(f"size must be finite and > 0, got {size!r}")
    return w, h


def _check_choices(n_cases: int, solvable: bool | None, knowledge: str, max_tries: int) -> None:
    if isinstance(n_cases, bool) or not isinstance(n_cases, (int, np.integer)) or n_cases < 1:
        raise GenerationError(f"n_cases must be an integer >= 1, got {n_cases!r}")
    if solvable not in (True, False, None):
        raise GenerationError(f"solvable must be true, false or none, got {solvable!r}")
    if knowledge not in KNOWLEDGE_LEVELS:
        raise GenerationError(
            f"knowledge must be one of {', '.join(KNOWLEDGE_LEVELS)}, got {knowledge!r}"
        )
    if not (isinstance(max_tries, (int, np.integer)) and max_tries >= 1):
        raise GenerationError(f"max_tries must be an integer >= 1, got {max_tries!r}")


def _check_lengths(
    robot_radius: float, min_separation: float | None, size: tuple[float, float]
) -> tuple[float, float]:
    """The robot radius and the start-goal separation (default a quarter of the smaller side)."""
    r = float(robot_radius)
    if not (math.isfinite(r) and 0.0 < r < min(size) / 2.0):
        raise GenerationError(f"robot_radius must be > 0 and fit the world, got {robot_radius!r}")
    sep = min(size) / 4.0 if min_separation is None else float(min_separation)
    if not (math.isfinite(sep) and sep >= 0.0):
        raise GenerationError(f"min_separation must be finite and >= 0, got {min_separation!r}")
    return r, sep


def _place_cases(
    rng: np.random.Generator,
    obstacles: list[Obstacle],
    size: tuple[float, float],
    r: float,
    n_cases: int,
    solvable: bool | None,
    sep: float,
) -> tuple[list[Obstacle], list[tuple[np.ndarray, np.ndarray]]] | None:
    """Starts and goals for every case in this obstacle set (plus rings), or None."""
    obstacles = list(obstacles)
    world = WorldView.from_shapes(size, r, obstacles)
    cand = _candidates(rng, world, size, r)
    if len(cand) < 2:
        return None
    labels = component_labels(cand, free_components(world))
    valid = np.ones(len(cand), dtype=bool)
    cases: list[tuple[np.ndarray, np.ndarray]] = []
    used = 0  # candidates are consumed in draw order, so the result is deterministic
    while len(cases) < n_cases:
        if used >= len(cand):
            return None
        si = used
        start = cand[si]
        used += 1
        if not valid[si]:
            continue
        far = valid & (np.hypot(*(cand - start).T) >= sep)
        far[: si + 1] = False
        if solvable is True:
            ok = far & (labels == labels[si]) & (labels[si] >= 0)
        elif solvable is False:
            ok = far & (labels != labels[si])
        else:
            ok = far
        hits = np.flatnonzero(ok)
        if len(hits):
            goal = cand[hits[0]]
        elif solvable is False and np.any(far):
            # wall a goal in: a ring of boxes around it that leaves every point valid
            goal = cand[np.flatnonzero(far)[0]]
            ring = _ring(rng, goal, r)
            trial = WorldView.from_shapes(size, r, [*obstacles, *ring])
            points = [start, goal, *(p for c in cases for p in c)]
            if not all(_valid_point(trial, p) for p in points):
                continue
            obstacles.extend(ring)
            world = trial
            # the ring covers some candidates and splits components: relabel
            valid = world.clearances(cand) >= POINT_MARGIN
            labels = component_labels(cand, free_components(world))
        else:
            continue
        cases.append((start.copy(), goal.copy()))
    # the final word on connectivity is WorldView.connected in the final world
    world = WorldView.from_shapes(size, r, obstacles)
    for s, g in cases:
        if not _valid_point(world, s) or not _valid_point(world, g):
            return None
        if solvable is not None and world.connected(s, g) != solvable:
            return None
    return obstacles, cases


# --------------------------------------------------------------------- hypothesis


def scenarios(**kw: Any) -> SearchStrategy[Scenario]:
    """Hypothesis strategy of :func:`random_scenario` worlds (keyword args passed on).

    Shrinks towards seed 0. Hypothesis is imported here, so this module does
    not need it otherwise.
    """
    from hypothesis import strategies as st

    return st.integers(0, 2**31 - 1).map(lambda s: random_scenario(s, **kw))


# ---------------------------------------------------------------------------- CLI


def _obstacle_count(text: str) -> int | tuple[int, int]:
    """``K`` or ``LO-HI``, at most MAX_OBSTACLES (the most a scenario file may hold)."""
    try:
        if "-" in text.strip()[1:]:
            lo, hi = text.split("-", 1)
            lo_i, hi_i = int(lo), int(hi)
            if lo_i < 0 or hi_i < lo_i:
                raise ValueError
            count: int | tuple[int, int] = (lo_i, hi_i)
        else:
            count = hi_i = int(text)
            if hi_i < 0:
                raise ValueError
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a count K >= 0 or a range LO-HI, got {text!r}"
        ) from None
    if hi_i > MAX_OBSTACLES:
        raise argparse.ArgumentTypeError(
            f"at most {MAX_OBSTACLES} obstacles (the most a scenario file may hold), "
            f"got {text.strip()[:40]!r}"
        )
    return count


def _case_count(text: str) -> int:
    """``--cases``: 1..MAX_CASES, the most a scenario file may hold."""
    value = int_at_least(1)(text)
    if value > MAX_CASES:
        raise argparse.ArgumentTypeError(
            f"at most {MAX_CASES} cases (the most a scenario file may hold), got {value}"
        )
    return value


def build_parser(prog: str | None = None) -> argparse.ArgumentParser:
    """The argument parser of :func:`main` (errors raise instead of exiting)."""
    ap = Parser(
        prog=prog or "python -m apf_mujoco.bench.random_worlds",
        description="Write a seeded random scenario file (boxes, cylinders, random cases).",
    )
    ap.add_argument("out", metavar="OUT.yaml", help="scenario file to write")
    ap.add_argument("--seed", type=int_at_least(0), default=0, help="random seed")
    ap.add_argument(
        "--obstacles",
        type=_obstacle_count,
        default="5-40",  # a string default goes through ``type`` too: (5, 40)
        metavar="K|LO-HI",
        help=f"number of obstacles, or an inclusive range to draw it from; at most "
        f"{MAX_OBSTACLES} (the most a scenario file holds; a world of that many takes about "
        "a second a try)",
    )
    ap.add_argument(
        "--cases",
        type=_case_count,
        default=1,
        help=f"number of cases, at most {MAX_CASES} (the most a scenario file holds)",
    )
    ap.add_argument(
        "--size",
        type=positive_number,
        nargs=2,
        default=(20.0, 20.0),
        metavar=("W", "H"),
        help="world width and height in m",
    )
    ap.add_argument(
        "--solvable",
        choices=("yes", "no", "any"),
        default="yes",
        help="goals connected to their starts (yes), cut off (no), or either (any)",
    )
    ap.add_argument(
        "--knowledge",
        choices=KNOWLEDGE_LEVELS,
        default="known",
        help="what the robot knows of the map in each case (SCENARIO.md)",
    )
    ap.add_argument("--max-tries", type=int_at_least(1), default=200, help="worlds to draw at most")
    ap.add_argument(
        "--family",
        choices=FAMILIES,
        default=None,
        help="a world of this family instead (apf_mujoco.bench.families: solvable cases far "
        "apart, a square world W = H; --obstacles and --solvable do not apply)",
    )
    return ap


def main(argv: Sequence[str] | None = None, prog: str | None = None) -> int:
    """Command line: write one random scenario; 0 on success, 2 on bad arguments."""
    ap = build_parser(prog)
    name = ap.prog
    args = parse_args(ap, argv, prefix=f"error: {name}")
    if isinstance(args, int):
        return args
    if Path(args.out).suffix.lower() not in SCENARIO_SUFFIXES:
        print(
            f"error: {name}: {args.out}: a scenario file ends in " + ", ".join(SCENARIO_SUFFIXES),
            file=sys.stderr,
        )
        return 2
    try:  # before any world is drawn
        check_writable(args.out, "scenario")
    except OutputError as err:
        print(f"error: {name}: {err}", file=sys.stderr)
        return 2
    if args.family is not None:
        return _main_family(args, name)
    solvable = {"yes": True, "no": False, "any": None}[args.solvable]
    try:
        scn = random_scenario(
            args.seed,
            n_obstacles=args.obstacles,
            size=tuple(args.size),
            n_cases=args.cases,
            solvable=solvable,
            knowledge=args.knowledge,
            max_tries=args.max_tries,
        )
        count = (
            "-".join(map(str, args.obstacles))
            if isinstance(args.obstacles, tuple)
            else args.obstacles
        )
        header = (
            f"random world: seed {args.seed}, obstacles {count}, cases {args.cases}, "
            f"size {args.size[0]:g} x {args.size[1]:g}, solvable {args.solvable}"
        )
        path = write_scenario(scn, args.out, header=header)
    except ValueError as err:  # GenerationError, OutputError, ScenarioError
        print(f"error: {name}: {err}", file=sys.stderr)
        return 2
    print(f"wrote {path} ({len(scn.obstacles)} obstacles, {len(scn.cases)} case(s))")
    return 0


def _main_family(args: argparse.Namespace, name: str) -> int:
    """``--family``: a world of that family (:func:`~apf_mujoco.bench.families.family_scenario`)."""
    problem = None
    if args.size[0] != args.size[1]:
        problem = (
            f"--family worlds are square: give --size S S, got {args.size[0]:g} {args.size[1]:g}"
        )
    elif args.solvable != "yes":
        problem = "--family worlds are solvable by construction: --solvable must be yes"
    elif args.obstacles != (5, 40):
        problem = "--obstacles does not apply to --family worlds (each family sets its own)"
    if problem:
        print(f"error: {name}: {problem}", file=sys.stderr)
        return 2
    return write_family(
        args.out,
        args.family,
        size=float(args.size[0]),
        seed=args.seed,
        n_cases=args.cases,
        name=name,
        knowledge=args.knowledge,
        max_tries=args.max_tries,
    )


if __name__ == "__main__":
    sys.exit(main())
