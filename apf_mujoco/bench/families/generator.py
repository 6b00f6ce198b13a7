"""One seeded world of a family with ``n_cases`` solvable cases: :func:`family_scenario`.

The family's builder draws the obstacles and candidate points, the cases are
placed (:mod:`~apf_mujoco.bench.families.solvable_cases`), the movers added
(:mod:`~apf_mujoco.bench.families.movers`), and the world is built through
:func:`~apf_mujoco.planning.scenario.scenario_from_dict`, so it satisfies
every validity rule of ``SCENARIO.md``. A world in which no such cases are
found (possible only for the families whose free C-space may fall apart) is
redrawn, at most ``max_tries`` times, then :class:`GenerationError` is raised.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from apf_mujoco.bench.families.family import Common
from apf_mujoco.bench.families.movers import MAX_MOVERS, movers
from apf_mujoco.bench.families.options import COMMON_OPTIONS, MAX_SIZE, MIN_SIZE, integer, number
from apf_mujoco.bench.families.registry import FAMILIES, REGISTRY, check_family, family_defaults
from apf_mujoco.bench.families.solvable_cases import place_cases
from apf_mujoco.bench.world_generation import GenerationError, scenario_data
from apf_mujoco.planning.scenario import (
    KNOWLEDGE_LEVELS,
    MAX_CASES,
    MAX_OBSTACLES,
    Obstacle,
    Scenario,
    scenario_from_dict,
)
from apf_mujoco.planning.world import WorldView

__all__ = ["family_scenario"]


def family_scenario(
    family: str,
    *,
    size: float = 20.0,
    seed: int = 0,
    n_cases: int = 5,
    robot_radius: float = 0.2,
    **family_options: Any,
) -> Scenario:
    """A ``size`` x ``size`` m world of ``family`` with ``n_cases`` solvable cases.

    The same arguments give the same scenario. See the documentation of
    :mod:`apf_mujoco.bench.families` for the families and their
    ``family_options``. Raises :class:`GenerationError` (a ``ValueError``
    naming the argument) for bad arguments, or when no world with such cases
    was found in ``max_tries`` draws.
    """
    family = check_family(family)
    size = number("size", size, MIN_SIZE, MAX_SIZE)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise GenerationError(f"seed must be an integer >= 0, got {seed!r}")
    n_cases = integer("n_cases", n_cases, 1, MAX_CASES)
    r = number("robot_radius", robot_radius, 0.0, size / 8.0, lo_open=True)
    opts = dict(family_options)
    _check_option_names(family, opts)
    common = _common(size, r, opts)
    n_movers = integer("movers", opts.pop("movers", COMMON_OPTIONS["movers"]), 0, MAX_MOVERS)
    rng = np.random.default_rng([int(seed), FAMILIES.index(family)])
    for _ in range(common.max_tries):
        obstacles, candidates = REGISTRY[family].build(rng, common, **opts)
        if len(obstacles) > MAX_OBSTACLES:
            raise GenerationError(
                f"{family} world of {len(obstacles)} obstacles, more than {MAX_OBSTACLES} "
                "(the most a scenario holds); use a smaller size or other options"
            )
        world = WorldView.from_shapes((size, size), r, obstacles)
        cases = place_cases(rng, world, candidates, common, n_cases)
        if cases is not None:
            mover_rng = np.random.default_rng([int(seed), FAMILIES.index(family), 1])
            moving = movers(mover_rng, world, cases, n_movers)
            return _scenario(family, int(seed), common, obstacles, cases, family_options, moving)
        if REGISTRY[family].connected:
            break  # a redraw would not help: the constraints are too tight
    raise GenerationError(
        f"no {family} world with {n_cases} case(s) {common.separation:g} x size apart found "
        f"in {common.max_tries} tries (seed {seed}, {size:g} m); use fewer cases, a smaller "
        "separation or margin, or other options"
    )


def _check_option_names(family: str, opts: Mapping[str, Any]) -> None:
    allowed = set(family_defaults(family))
    unknown = sorted(k for k in opts if k not in allowed)
    if unknown:
        raise GenerationError(
            f"unknown option {unknown[0]!r} for family {family!r}; "
            f"options: {', '.join(sorted(allowed))}"
        )


def _common(size: float, r: float, opts: dict[str, Any]) -> Common:
    """The options every family takes (but ``movers``), checked and popped off ``opts``."""
    knowledge = opts.pop("knowledge", COMMON_OPTIONS["knowledge"])
    if knowledge not in KNOWLEDGE_LEVELS:
        raise GenerationError(
            f"knowledge must be one of {', '.join(KNOWLEDGE_LEVELS)}, got {knowledge!r}"
        )
    return Common(
        size=size,
        robot_radius=r,
        margin=number("margin", opts.pop("margin", COMMON_OPTIONS["margin"]), 0.0, size / 4.0),
        separation=number(
            "separation", opts.pop("separation", COMMON_OPTIONS["separation"]), 0.0, 1.0
        ),
        max_tries=integer("max_tries", opts.pop("max_tries", COMMON_OPTIONS["max_tries"]), 1, 1000),
        knowledge=str(knowledge),
    )


def _scenario(
    family: str,
    seed: int,
    common: Common,
    obstacles: Sequence[Obstacle],
    cases: Sequence[tuple[np.ndarray, np.ndarray]],
    options: Mapping[str, Any],
    moving: Sequence[dict[str, Any]] = (),
) -> Scenario:
    size = common.size
    name = f"{family}-{size:g}m-seed{seed}"
    data = scenario_data(
        name, (size, size), common.robot_radius, obstacles, cases, common.knowledge, moving
    )
    shown = ", ".join(f"{k}={v!r}" for k, v in sorted(options.items()))
    source = f"<{family} seed {seed}, {size:g} m{', ' + shown if shown else ''}>"
    return scenario_from_dict(data, source=source)
