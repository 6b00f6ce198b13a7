"""The data types of a scenario: one world, its robot, parameters and cases.

All are immutable: frozen dataclasses, tuples and plain Python floats.
:class:`Params` holds the seed paper's Table 1; :class:`Scenario` gathers the
world, its obstacles (:mod:`~apf_mujoco.planning.scenario.shapes`), the
:class:`~apf_mujoco.planning.scenario.tuning.Tuning` and the planning cases.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal, get_args

from apf_mujoco.planning.scenario.errors import ScenarioError, _short
from apf_mujoco.planning.scenario.fields import _FieldChecker
from apf_mujoco.planning.scenario.limits import (
    MAX_MAGNITUDE,
    MAX_PERIMETER_STEPS,
    MAX_PLAN_STEPS,
)
from apf_mujoco.planning.scenario.shapes import MovingObstacle, Obstacle, PathMotion, Point
from apf_mujoco.planning.scenario.tuning import Tuning

Knowledge = Literal["known", "partial", "unknown"]

KNOWLEDGE_LEVELS: tuple[str, ...] = get_args(Knowledge)


@dataclass(frozen=True)
class Robot:
    """The disc robot."""

    radius: float = 0.2
    max_speed: float = 1.0


@dataclass(frozen=True)
class Params:
    """Planner parameters; the defaults are the seed paper's Table 1."""

    k: float = 0.3  # attractive gain
    d: float = 3.0  # attractive saturation distance
    eta: float = 2.0  # repulsive gain
    rho0: float = 0.5  # repulsive influence distance
    d_ob: float = 0.4  # goal-to-obstacle distance that triggers "repulsion vanishes"
    d_gr: float = 0.6  # robot-to-goal distance that triggers "repulsion vanishes"
    D0: float = 0.2  # clearance that a regression-search shortcut must keep
    step: float = 0.1  # APF step length


@dataclass(frozen=True)
class Sensing:
    """The robot's rangefinder ring."""

    range: float = 3.0
    rays: int = 72


@dataclass(frozen=True)
class World:
    """The world rectangle ``[0, w] x [0, h]`` and where it lies in a map frame.

    ``origin`` (the scenario file's ``world.origin``, our extension; default
    ``(0, 0)``) is the map-frame position of the world's lower-left corner, the
    world's (0, 0): an imported ROS map keeps its ``map`` frame this way. The
    map frame is the world frame shifted by ``origin`` (no rotation, no scale).
    """

    size: Point
    origin: Point = (0.0, 0.0)

    def to_map(self, point: Sequence[float]) -> Point:
        """The map-frame position of the world point ``point``."""
        return (float(point[0]) + self.origin[0], float(point[1]) + self.origin[1])

    def to_world(self, point: Sequence[float]) -> Point:
        """The world position of the map-frame point ``point``."""
        return (float(point[0]) - self.origin[0], float(point[1]) - self.origin[1])


@dataclass(frozen=True)
class Case:
    """One planning query: drive from ``start`` to ``goal`` (the target's start)."""

    name: str
    start: Point
    goal: Point
    knowledge: Knowledge = "known"
    target_motion: PathMotion | None = None
    time_limit: float = 120.0


@dataclass(frozen=True)
class Scenario:
    """One world with its obstacles and the planning cases in it."""

    name: str
    world_size: Point
    robot: Robot
    params: Params
    sensing: Sensing
    obstacles: tuple[Obstacle, ...]
    moving_obstacles: tuple[MovingObstacle, ...]
    cases: tuple[Case, ...]
    source: str = "<data>"
    tuning: Tuning = Tuning()  # noqa: RUF009  (frozen: one shared default is safe)
    #: ``world.origin``: the map-frame position of the world's (0, 0) (see :class:`World`).
    origin: Point = (0.0, 0.0)

    @property
    def world(self) -> World:
        """The world's size and its ``origin`` in the map frame."""
        return World(size=self.world_size, origin=self.origin)

    def case(self, name: str) -> Case:
        """The case called ``name``; :class:`ScenarioError` if there is none."""
        for c in self.cases:
            if c.name == name:
                return c
        shown = 20
        available = ", ".join(c.name for c in self.cases[:shown])
        if len(self.cases) > shown:
            available += f", ... ({len(self.cases) - shown} more)"
        raise ScenarioError(
            self.source, "cases", f"no case named {_short(name)}; available: {available}"
        )

    def select_cases(self, names: Sequence[str] | None) -> tuple[Case, ...]:
        """The named cases in the order given (duplicates dropped); all when empty/None."""
        if not names:
            return self.cases
        if isinstance(names, str):
            names = [names]
        return tuple(self.case(n) for n in dict.fromkeys(names))

    def with_knowledge(self, knowledge: str, names: Sequence[str] | None = None) -> Scenario:
        """A copy in which every case (only those in ``names`` when given) has the
        knowledge level ``knowledge`` (``known``, ``partial`` or ``unknown``);
        :class:`ScenarioError` naming ``knowledge`` for another value."""
        if not isinstance(knowledge, str) or knowledge not in KNOWLEDGE_LEVELS:
            raise ScenarioError(
                self.source,
                "knowledge",
                f"must be one of {', '.join(KNOWLEDGE_LEVELS)}, got {_short(knowledge)}",
            )
        chosen = None if names is None else {c.name for c in self.select_cases(names)}
        cases = tuple(
            dataclasses.replace(c, knowledge=knowledge)  # type: ignore[arg-type]
            if chosen is None or c.name in chosen
            else c
            for c in self.cases
        )
        return dataclasses.replace(self, cases=cases)

    def with_params(self, **changes: float) -> Scenario:
        """A copy with some planner parameters changed (each finite and > 0)."""
        allowed = [f.name for f in dataclasses.fields(Params)]
        checked: dict[str, float] = {}
        for key, value in changes.items():
            field = f"params.{key}"
            if key not in allowed:
                raise ScenarioError(
                    self.source, field, f"unknown parameter (allowed: {', '.join(allowed)})"
                )
            checked[key] = _FieldChecker(self.source).positive(value, field, MAX_MAGNITUDE)
        params = dataclasses.replace(self.params, **checked)
        _check_work(self.source, self.world_size, params, self.tuning)
        return dataclasses.replace(self, params=params)


def _check_work(source: str, world: Point, params: Params, tuning: Tuning) -> None:
    """One plan's step counts stay within MAX_PERIMETER_STEPS and MAX_PLAN_STEPS."""
    perimeter = 2.0 * (world[0] + world[1])
    steps = perimeter / params.step
    if steps > MAX_PERIMETER_STEPS:
        raise ScenarioError(
            source,
            "params.step",
            f"{params.step:g} m is too small for this world: its perimeter "
            f"({perimeter:g} m) would be {steps:.3g} steps, at most {MAX_PERIMETER_STEPS} "
            f"allowed (a step of at least about {perimeter / MAX_PERIMETER_STEPS:.4g} m)",
        )
    for key in ("budget_perimeters", "replan_budget_perimeters"):
        perimeters = getattr(tuning, key)
        if perimeters * steps > MAX_PLAN_STEPS:
            raise ScenarioError(
                source,
                f"tuning.{key}",
                f"{perimeters:g} world perimeters would be {perimeters * steps:.3g} steps "
                f"of {params.step:g} m in one plan, at most {MAX_PLAN_STEPS} allowed",
            )
