"""Scenario files: load, validate and represent one 2-D world and its planning cases.

The file format (v1) is described in ``SCENARIO.md``. A scenario is YAML (JSON is
accepted too); :func:`load_scenario` reads a file and :func:`scenario_from_dict`
validates already-parsed data. Every violation of the format raises one
:class:`ScenarioError` naming the file, the field (``cases[2].goal``) and what is
wrong; nothing else escapes. All returned objects are immutable: frozen
dataclasses, tuples and plain Python floats.

Conventions: lengths in metres, angles in radians, speeds in m/s; the world frame
has its origin at the lower-left corner of the world, x to the right, y up.
"""

from __future__ import annotations

import bisect
import dataclasses
import json
import math
import os
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from itertools import pairwise
from pathlib import Path
from typing import Any, Literal, TypeVar, get_args

import yaml

from apf_mujoco.planning.mechanisms import MECHANISMS, unknown_mechanisms

__all__ = [
    "Box",
    "Case",
    "Cylinder",
    "Knowledge",
    "MovingObstacle",
    "Obstacle",
    "Params",
    "PathMotion",
    "Point",
    "Robot",
    "Scenario",
    "ScenarioError",
    "Sensing",
    "Tuning",
    "TuningError",
    "load_scenario",
    "scenario_from_dict",
]

Point = tuple[float, float]
Knowledge = Literal["known", "partial", "unknown"]

KNOWLEDGE_LEVELS: tuple[str, ...] = get_args(Knowledge)
FORMAT_VERSION = 1
# Geometric comparisons (start/goal clearance, target path start) tolerate this much
# floating-point noise, so a point exactly robot.radius away is not rejected.
_EPS = 1e-9


class ScenarioError(ValueError):
    """A bad scenario: one clear message naming the file, the field and the problem.

    ``str(err)`` is ``"{source}: {field}: {problem}"`` (or ``"{source}: {problem}"``
    when the problem concerns the whole file and ``field`` is empty).
    """

    def __init__(self, source: str, field: str, problem: str) -> None:
        self.source = source
        self.field = field
        self.problem = problem
        message = f"{source}: {field}: {problem}" if field else f"{source}: {problem}"
        super().__init__(message)

    def __reduce__(self) -> tuple[Any, ...]:
        return (type(self), (self.source, self.field, self.problem))


# --------------------------------------------------------------------------- geometry


@dataclass(frozen=True)
class Box:
    """A rectangle with full side lengths ``size`` rotated by ``yaw`` about its center."""

    center: Point
    size: Point
    yaw: float = 0.0

    @property
    def kind(self) -> Literal["box"]:
        return "box"

    def corners(self) -> tuple[Point, Point, Point, Point]:
        """The four corners, counter-clockwise, starting at local (-x, -y)."""
        hx, hy = self.size[0] / 2.0, self.size[1] / 2.0
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        cx, cy = self.center
        local = ((-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy))
        p0, p1, p2, p3 = ((cx + c * x - s * y, cy + s * x + c * y) for x, y in local)
        return (p0, p1, p2, p3)


@dataclass(frozen=True)
class Cylinder:
    """A disc (a vertical cylinder in MuJoCo) of ``radius`` around ``center``."""

    center: Point
    radius: float

    @property
    def kind(self) -> Literal["cylinder"]:
        return "cylinder"


Obstacle = Box | Cylinder


def _distance_to(shape: Obstacle, p: Point) -> tuple[float, bool]:
    """Exact Euclidean distance from ``p`` to ``shape`` and whether ``p`` is in it.

    Points on the boundary count as inside (distance 0).
    """
    dx, dy = p[0] - shape.center[0], p[1] - shape.center[1]
    if isinstance(shape, Cylinder):
        dist = math.hypot(dx, dy) - shape.radius
        return max(dist, 0.0), dist <= 0.0
    c, s = math.cos(shape.yaw), math.sin(shape.yaw)
    lx, ly = c * dx + s * dy, -s * dx + c * dy  # p in the box frame
    ox = abs(lx) - shape.size[0] / 2.0
    oy = abs(ly) - shape.size[1] / 2.0
    inside = ox <= 0.0 and oy <= 0.0
    return math.hypot(max(ox, 0.0), max(oy, 0.0)), inside


# ----------------------------------------------------------------------------- motion


@dataclass(frozen=True)
class PathMotion:
    """Constant-speed motion along a polyline, starting at ``path[0]`` at t = 0.

    ``loop=True`` goes back and forth along the path forever (ping-pong);
    ``loop=False`` stops at the last point.
    """

    path: tuple[Point, ...]
    speed: float
    loop: bool

    @cached_property
    def _cumulative(self) -> tuple[float, ...]:
        acc = [0.0]
        for a, b in pairwise(self.path):
            acc.append(acc[-1] + math.dist(a, b))
        return tuple(acc)

    @property
    def length(self) -> float:
        """Total length of the polyline in metres."""
        return self._cumulative[-1]

    def position_at(self, t: float) -> Point:
        """Position at time ``t`` seconds; ``path[0]`` for t <= 0."""
        total = self.length
        travelled = self.speed * t
        if not travelled > 0.0 or total <= 0.0:  # also catches NaN
            return self.path[0]
        if self.loop:
            if not math.isfinite(travelled):
                return self.path[0]
            travelled = math.fmod(travelled, 2.0 * total)
            if travelled > total:
                travelled = 2.0 * total - travelled
        elif travelled >= total:
            return self.path[-1]
        return self._point_at_distance(travelled)

    def _point_at_distance(self, s: float) -> Point:
        cum = self._cumulative
        i = min(max(bisect.bisect_right(cum, s) - 1, 0), len(self.path) - 2)
        seg = cum[i + 1] - cum[i]
        (ax, ay), (bx, by) = self.path[i], self.path[i + 1]
        if seg <= 0.0:
            return (bx, by)
        f = min(max((s - cum[i]) / seg, 0.0), 1.0)
        return (ax + f * (bx - ax), ay + f * (by - ay))


@dataclass(frozen=True)
class MovingObstacle:
    """An obstacle ``shape`` (centered at ``motion.path[0]``) that follows ``motion``."""

    shape: Box | Cylinder
    motion: PathMotion

    def shape_at(self, t: float) -> Box | Cylinder:
        """A copy of ``shape`` centered where the obstacle is at time ``t``."""
        return dataclasses.replace(self.shape, center=self.motion.position_at(t))


# ----------------------------------------------------------------------- the scenario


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


class TuningError(ValueError):
    """A tuning value out of its range; the message names ``tuning.<field>``."""


@dataclass(frozen=True)
class Tuning:
    """The implementation's own constants: what the paper leaves open.

    Table 1 (:class:`Params`) fixes the fields and RS; everything else a
    planner needs to decide -- when it is stuck, how it follows and leaves a
    wall, what it remembers of earlier escapes -- is here, with the values we
    measured as good defaults. Set them in a scenario file's ``tuning:`` block,
    or pass a :class:`Tuning` to :func:`~apf_mujoco.planning.planners.plan` and
    the replanner. Lengths are metres unless the name says ``_steps`` (a
    multiple of ``params.step``) or ``_fraction`` (of the wall clearance).
    """

    # Stuck tests (Section 3.1, eq. (14); the oscillation and no-progress tests are ours).
    #: Eq. (14): ``|F| <= force_eps`` is a local minimum.
    force_eps: float = 1e-3
    #: Oscillation: net displacement over this many steps ...
    oscillation_window: int = 12
    #: ... below this fraction of the distance those steps could cover.
    oscillation_fraction: float = 0.25
    #: No progress: the best goal distance of this many steps ago ...
    progress_window: int = 60
    #: ... is not beaten by this much (m).
    progress_min: float = 0.1

    # Wall-following (Section 3.3, Figs. 7-8).
    #: Leaving needs the straight line to the goal free for this far (m); a goal
    #: within it and in plain sight is approached straight (the final approach).
    leave_lookahead: float = 1.0
    #: The leave line keeps this fraction of the wall clearance.
    leave_clearance_fraction: float = 0.5
    #: A contour-following step (sensed worlds) keeps this fraction of the wall clearance.
    contour_clearance_fraction: float = 0.25
    #: Contour following counts a lap when back within ``lap_radius_steps`` of
    #: its start after at least ``lap_min_steps`` steps.
    lap_min_steps: int = 30
    lap_radius_steps: float = 1.5
    #: Most steps of one contour-following plan in a sensed world.
    contour_max_steps: int = 400
    #: A lapped known wall is retried this many times at half the clearance.
    narrower_walls: int = 2
    #: Sensed rule (d): a moving tendency within this angle (degrees) of the wall
    #: normal counts as perpendicular to the wall.
    perpendicular_deg: float = 10.0

    # The escape memory (:mod:`apf_mujoco.planning.escape`).
    #: A stop within this many steps of an earlier one keeps that one's wall direction.
    repeat_stop_steps: float = 3.0
    #: The robot never leaves a wall again within this distance (m) of an earlier leave point.
    avoid_radius: float = 0.3
    #: Stuck closer to an obstacle than D0, the wall is followed at this
    #: fraction of the clearance there ...
    close_wall_fraction: float = 0.9
    #: ... but never closer than this (m).
    min_wall_offset: float = 0.02
    #: A wall blocked at that clearance is followed again at this fraction of it.
    blocked_wall_fraction: float = 0.5

    # Replanning every control step (Sections 4.4-4.6).
    #: Control steps without ``progress_min`` of progress that force wall-following.
    stall_steps: int = 60
    #: The APF counts as stuck where the robot is when it stops within this many steps.
    stuck_here_steps: float = 2.0
    #: Step budget of one replanned APF sequence, in world perimeters.
    replan_budget_perimeters: float = 2.0
    #: Partial worlds: a rangefinder hit farther than this (m) from every mapped
    #: obstacle is something the map does not explain (a moving obstacle).
    partial_map_tolerance: float = 0.05

    #: Step budget of one plan, in world perimeters.
    budget_perimeters: float = 25.0

    #: Mechanisms switched off (ablation studies): names of
    #: :data:`apf_mujoco.planning.mechanisms.MECHANISMS`.
    without: frozenset[str] = frozenset()

    def __post_init__(self) -> None:
        self._check_without()
        for f in dataclasses.fields(self):
            if f.name == "without":
                continue
            v = getattr(self, f.name)
            name = f"tuning.{f.name}"
            if f.type in ("int", int):
                if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                    raise TuningError(f"{name}: must be an integer >= 1, got {v!r}")
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise TuningError(f"{name}: must be a finite number, got {v!r}")
            if v <= 0:
                raise TuningError(f"{name}: must be > 0, got {v!r}")
            if f.name.endswith("_fraction") and v > 1:
                raise TuningError(f"{name}: must be a fraction in (0, 1], got {v!r}")
            object.__setattr__(self, f.name, float(v))

    def _check_without(self) -> None:
        v = self.without
        if isinstance(v, str) or not isinstance(v, (list, tuple, set, frozenset)):
            raise TuningError(
                f"tuning.without: must be a list of mechanism names, got {_describe(v)}"
            )
        bad = [n for n in v if not isinstance(n, str)]
        bad += unknown_mechanisms(n for n in v if isinstance(n, str))
        if bad:
            raise TuningError(
                f"tuning.without: unknown mechanism {bad[0]!r}; choose from: "
                + ", ".join(MECHANISMS)
            )
        object.__setattr__(self, "without", frozenset(v))

    def enabled(self, mechanism: str) -> bool:
        """Whether ``mechanism`` (a name of :data:`MECHANISMS`) is switched on."""
        return mechanism not in self.without

    def as_dict(self) -> dict[str, float | int | list[str]]:
        """Every value by name (for results files)."""
        out: dict[str, float | int | list[str]] = dataclasses.asdict(self)
        out["without"] = sorted(self.without)
        return out


@dataclass(frozen=True)
class Sensing:
    """The robot's rangefinder ring."""

    range: float = 3.0
    rays: int = 72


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
    tuning: Tuning = Tuning()

    def case(self, name: str) -> Case:
        """The case called ``name``; :class:`ScenarioError` if there is none."""
        for c in self.cases:
            if c.name == name:
                return c
        available = ", ".join(c.name for c in self.cases)
        raise ScenarioError(self.source, "cases", f"no case named {name!r}; available: {available}")

    def select_cases(self, names: Sequence[str] | None) -> tuple[Case, ...]:
        """The named cases in the order given (duplicates dropped); all when empty/None."""
        if not names:
            return self.cases
        if isinstance(names, str):
            names = [names]
        return tuple(self.case(n) for n in dict.fromkeys(names))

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
            checked[key] = _Checker(self.source).positive(value, field)
        return dataclasses.replace(self, params=dataclasses.replace(self.params, **checked))


# ------------------------------------------------------------------------- validation

_T = TypeVar("_T")
_MISSING: Any = object()


def _join(prefix: str, key: str) -> str:
    return f"{prefix}.{key}" if prefix else key


def _describe(value: object) -> str:
    """A short description of a wrong value for error messages."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return f"boolean {str(value).lower()}"
    if isinstance(value, str):
        return f"string {value!r}"
    if isinstance(value, Mapping):
        return "a mapping"
    if isinstance(value, (list, tuple)):
        text = repr(list(value))
        return f"list {text if len(text) <= 60 else text[:57] + '...'}"
    return f"{type(value).__name__} {value!r}"


class _Checker:
    """Validates parsed data, raising :class:`ScenarioError` that names ``source``."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, field: str, problem: str) -> ScenarioError:
        return ScenarioError(self.source, field, problem)

    # -- containers
    def mapping(
        self,
        value: object,
        field: str,
        required: Sequence[str],
        optional: Sequence[str] = (),
    ) -> dict[str, Any]:
        """Check ``value`` is a mapping with only the allowed keys and all required ones."""
        if not isinstance(value, Mapping):
            raise self.fail(field, f"must be a mapping, got {_describe(value)}")
        allowed = [*required, *optional]
        for key in value:
            if not isinstance(key, str) or key not in allowed:
                raise self.fail(
                    _join(field, str(key)), f"unknown key (allowed: {', '.join(allowed)})"
                )
        for key in required:
            if key not in value:
                raise self.fail(_join(field, key), "missing required key")
        return dict(value)

    def section(self, data: Mapping[str, Any], key: str) -> Any:
        """An optional sub-mapping or list; absent or null means 'use the defaults'."""
        value = data.get(key)
        return _MISSING if value is None else value

    def items(self, value: object, field: str) -> list[Any]:
        if not isinstance(value, (list, tuple)):
            raise self.fail(field, f"must be a list, got {_describe(value)}")
        return list(value)

    # -- scalars
    def number(self, value: object, field: str) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(field, f"must be a number, got {_describe(value)}")
        try:
            result = float(value)
        except OverflowError:
            raise self.fail(field, f"must be finite, got {value!r}") from None
        if not math.isfinite(result):
            raise self.fail(field, f"must be finite, got {result!r}")
        return result

    def positive(self, value: object, field: str) -> float:
        result = self.number(value, field)
        if result <= 0.0:
            raise self.fail(field, f"must be > 0, got {result!r}")
        return result

    def integer(self, value: object, field: str, minimum: int) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(field, f"must be an integer, got {_describe(value)}")
        if value < minimum:
            raise self.fail(field, f"must be an integer >= {minimum}, got {value}")
        return int(value)

    def boolean(self, value: object, field: str) -> bool:
        if not isinstance(value, bool):
            raise self.fail(field, f"must be true or false, got {_describe(value)}")
        return value

    def name(self, value: object, field: str) -> str:
        if not isinstance(value, str):
            raise self.fail(field, f"must be a string, got {_describe(value)}")
        if not value.strip():
            raise self.fail(field, "must be a non-empty string")
        return value

    def point(self, value: object, field: str, positive: bool = False) -> Point:
        """A list of exactly two finite numbers (both > 0 when ``positive``)."""
        what = "two finite numbers > 0" if positive else "two finite numbers"
        if not isinstance(value, (list, tuple)) or len(value) != 2:
            raise self.fail(field, f"must be a list of {what} [x, y], got {_describe(value)}")
        check = self.positive if positive else self.number
        try:
            x, y = (check(v, field) for v in value)
        except ScenarioError as err:
            raise self.fail(
                field, f"must be a list of {what} [x, y], got {_describe(value)}"
            ) from err
        return (x, y)

    def path(self, value: object, field: str) -> tuple[Point, ...]:
        points = self.items(value, field)
        if len(points) < 2:
            raise self.fail(field, f"must have at least 2 points, got {len(points)}")
        return tuple(self.point(p, f"{field}[{i}]") for i, p in enumerate(points))

    def optional(
        self,
        data: Mapping[str, Any],
        key: str,
        field: str,
        check: Callable[[object, str], _T],
        default: _T,
    ) -> _T:
        if key not in data:
            return default
        return check(data[key], _join(field, key))

    # -- the parts of a scenario
    def robot(self, value: object) -> Robot:
        if value is _MISSING:
            return Robot()
        data = self.mapping(value, "robot", (), ("radius", "max_speed"))
        d = Robot()
        return Robot(
            radius=self.optional(data, "radius", "robot", self.positive, d.radius),
            max_speed=self.optional(data, "max_speed", "robot", self.positive, d.max_speed),
        )

    def params(self, value: object) -> Params:
        if value is _MISSING:
            return Params()
        names = [f.name for f in dataclasses.fields(Params)]
        data = self.mapping(value, "params", (), names)
        return Params(**{k: self.positive(v, f"params.{k}") for k, v in data.items()})

    def tuning(self, value: object) -> Tuning:
        if value is _MISSING:
            return Tuning()
        names = [f.name for f in dataclasses.fields(Tuning)]
        data = self.mapping(value, "tuning", (), names)
        for key, v in data.items():
            if key == "without":
                continue  # a list of names, checked by Tuning
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise self.fail(f"tuning.{key}", f"must be a number, got {_describe(v)}")
        try:
            return Tuning(**data)
        except TuningError as err:
            field, _, problem = str(err).partition(": ")
            raise self.fail(field, problem) from None

    def sensing(self, value: object) -> Sensing:
        if value is _MISSING:
            return Sensing()
        data = self.mapping(value, "sensing", (), ("range", "rays"))
        d = Sensing()
        return Sensing(
            range=self.optional(data, "range", "sensing", self.positive, d.range),
            rays=self.optional(data, "rays", "sensing", lambda v, f: self.integer(v, f, 4), d.rays),
        )

    def shape(self, value: object, field: str, moving: bool) -> tuple[Obstacle, dict[str, Any]]:
        """A box or cylinder; moving ones have path/speed/loop instead of a center."""
        if not isinstance(value, Mapping):
            raise self.fail(field, f"must be a mapping, got {_describe(value)}")
        if "type" not in value:
            raise self.fail(_join(field, "type"), "missing required key")
        kind = value["type"]
        if kind not in ("box", "cylinder"):
            raise self.fail(
                _join(field, "type"), f"must be 'box' or 'cylinder', got {_describe(kind)}"
            )
        shape_keys = ("size",) if kind == "box" else ("radius",)
        optional = ("yaw",) if kind == "box" else ()
        if moving:
            data = self.mapping(
                value, field, ("type", *shape_keys, "path", "speed"), (*optional, "loop")
            )
            center = self.path(data["path"], _join(field, "path"))[0]
        else:
            data = self.mapping(value, field, ("type", "center", *shape_keys), optional)
            center = self.point(data["center"], _join(field, "center"))
        shape: Obstacle
        if kind == "box":
            size = self.point(data["size"], _join(field, "size"), positive=True)
            yaw = self.optional(data, "yaw", field, self.number, 0.0)
            shape = Box(center=center, size=size, yaw=yaw)
        else:
            shape = Cylinder(
                center=center, radius=self.positive(data["radius"], _join(field, "radius"))
            )
        return shape, data

    def motion(self, data: Mapping[str, Any], field: str) -> PathMotion:
        return PathMotion(
            path=self.path(data["path"], _join(field, "path")),
            speed=self.positive(data["speed"], _join(field, "speed")),
            loop=self.optional(data, "loop", field, self.boolean, False),
        )

    def moving_obstacle(self, value: object, field: str) -> MovingObstacle:
        shape, data = self.shape(value, field, moving=True)
        return MovingObstacle(shape=shape, motion=self.motion(data, field))

    def clearance(
        self,
        p: Point,
        field: str,
        world: Point,
        robot: Robot,
        obstacles: Sequence[Obstacle],
    ) -> None:
        """``p`` must be in the world and at least robot.radius from its border and obstacles."""
        r = robot.radius
        w, h = world
        if not (0.0 <= p[0] <= w and 0.0 <= p[1] <= h):
            raise self.fail(field, f"outside the world [0, {w:g}] x [0, {h:g}]: {list(p)}")
        border = min(p[0], w - p[0], p[1], h - p[1])
        if border < r - _EPS:
            raise self.fail(
                field,
                f"closer than robot.radius ({r:g} m) to the world border ({border:.3g} m)",
            )
        for i, obstacle in enumerate(obstacles):
            dist, inside = _distance_to(obstacle, p)
            if inside:
                raise self.fail(field, f"inside obstacle obstacles[{i}]")
            if dist < r - _EPS:
                raise self.fail(
                    field,
                    f"closer than robot.radius ({r:g} m) to obstacles[{i}] ({dist:.3g} m)",
                )

    def case(
        self,
        value: object,
        field: str,
        world: Point,
        robot: Robot,
        obstacles: Sequence[Obstacle],
    ) -> Case:
        data = self.mapping(
            value, field, ("name", "start", "goal"), ("knowledge", "target_motion", "time_limit")
        )
        name = self.name(data["name"], _join(field, "name"))
        start = self.point(data["start"], _join(field, "start"))
        goal = self.point(data["goal"], _join(field, "goal"))
        self.clearance(start, _join(field, "start"), world, robot, obstacles)
        self.clearance(goal, _join(field, "goal"), world, robot, obstacles)
        knowledge = data.get("knowledge", "known")
        if knowledge not in KNOWLEDGE_LEVELS:
            raise self.fail(
                _join(field, "knowledge"),
                f"must be one of {', '.join(KNOWLEDGE_LEVELS)}, got {_describe(knowledge)}",
            )
        target_motion = None
        if data.get("target_motion") is not None:
            tm_field = _join(field, "target_motion")
            tm = self.mapping(data["target_motion"], tm_field, ("path", "speed"), ("loop",))
            target_motion = self.motion(tm, tm_field)
            first = target_motion.path[0]
            if abs(first[0] - goal[0]) > _EPS or abs(first[1] - goal[1]) > _EPS:
                raise self.fail(
                    f"{tm_field}.path[0]",
                    f"must equal goal {list(goal)} (the target starts at the goal), "
                    f"got {list(first)}",
                )
        time_limit = self.optional(data, "time_limit", field, self.positive, 120.0)
        return Case(
            name=name,
            start=start,
            goal=goal,
            knowledge=knowledge,
            target_motion=target_motion,
            time_limit=time_limit,
        )

    def scenario(self, data: object) -> Scenario:
        if data is None:
            raise self.fail(
                "", "empty document (expected a mapping with format, name, world, cases)"
            )
        if not isinstance(data, Mapping):
            raise self.fail("", f"top level must be a mapping, got {_describe(data)}")
        top = self.mapping(
            data,
            "",
            ("format", "name", "world", "cases"),
            ("robot", "params", "tuning", "sensing", "obstacles", "moving_obstacles"),
        )
        fmt = top["format"]
        if isinstance(fmt, bool) or not isinstance(fmt, int) or fmt != FORMAT_VERSION:
            raise self.fail("format", f"must be the integer {FORMAT_VERSION}, got {_describe(fmt)}")
        name = self.name(top["name"], "name")
        world = self.mapping(top["world"], "world", ("size",))
        world_size = self.point(world["size"], "world.size", positive=True)
        robot = self.robot(self.section(top, "robot"))
        params = self.params(self.section(top, "params"))
        tuning = self.tuning(self.section(top, "tuning"))
        sensing = self.sensing(self.section(top, "sensing"))

        raw_obstacles = self.section(top, "obstacles")
        obstacles = tuple(
            self.shape(o, f"obstacles[{i}]", moving=False)[0]
            for i, o in enumerate(
                [] if raw_obstacles is _MISSING else self.items(raw_obstacles, "obstacles")
            )
        )
        raw_moving = self.section(top, "moving_obstacles")
        moving = tuple(
            self.moving_obstacle(o, f"moving_obstacles[{i}]")
            for i, o in enumerate(
                [] if raw_moving is _MISSING else self.items(raw_moving, "moving_obstacles")
            )
        )

        raw_cases = self.items(top["cases"], "cases")
        if not raw_cases:
            raise self.fail("cases", "must contain at least one case")
        cases: list[Case] = []
        seen: dict[str, int] = {}
        for i, raw in enumerate(raw_cases):
            case = self.case(raw, f"cases[{i}]", world_size, robot, obstacles)
            if case.name in seen:
                raise self.fail(
                    f"cases[{i}].name",
                    f"duplicate case name {case.name!r} (also cases[{seen[case.name]}])",
                )
            seen[case.name] = i
            cases.append(case)

        return Scenario(
            name=name,
            world_size=world_size,
            robot=robot,
            params=params,
            sensing=sensing,
            obstacles=obstacles,
            moving_obstacles=moving,
            cases=tuple(cases),
            source=self.source,
            tuning=tuning,
        )


def scenario_from_dict(data: object, source: str = "<data>") -> Scenario:
    """Validate parsed scenario data (as from YAML/JSON) and build a :class:`Scenario`."""
    return _Checker(source).scenario(data)


# ---------------------------------------------------------------------------- parsing


class _StrictLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that rejects duplicate keys and reads ``1e3`` as a float.

    PyYAML follows YAML 1.1, where a float needs a dot; JSON writers emit ``1e-05``.
    """

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: set[tuple[str, str]] = set()
        for key_node, _ in node.value:
            if isinstance(key_node, yaml.ScalarNode) and key_node.tag != "tag:yaml.org,2002:merge":
                key = (key_node.tag, key_node.value)
                if key in seen:
                    raise yaml.constructor.ConstructorError(
                        "while constructing a mapping",
                        node.start_mark,
                        f"found duplicate key {key_node.value!r}",
                        key_node.start_mark,
                    )
                seen.add(key)
        return super().construct_mapping(node, deep=deep)


_StrictLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)


def _yaml_problem(err: yaml.YAMLError) -> str:
    mark = getattr(err, "problem_mark", None)
    problem = getattr(err, "problem", None) or str(err)
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
    kind = (
        "YAML error" if isinstance(err, yaml.constructor.ConstructorError) else "YAML syntax error"
    )
    return f"{kind}{where}: {problem}"


def _parse_json(text: str, source: str) -> object:
    def no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
        result: dict[str, Any] = {}
        for key, value in pairs:
            if key in result:
                raise ScenarioError(source, "", f"JSON error: duplicate key {key!r}")
            result[key] = value
        return result

    try:
        return json.loads(text, object_pairs_hook=no_duplicates)
    except json.JSONDecodeError as err:
        raise ScenarioError(
            source, "", f"JSON syntax error at line {err.lineno}, column {err.colno}: {err.msg}"
        ) from None


def packaged_scenario(name: str) -> Path | None:
    """The scenario file shipped with the package under ``name``, if any.

    Only a bare name (no folder) counts: ``paper_like`` or ``paper_like.yaml``.
    """
    if not name or Path(name).name != name:
        return None
    from apf_mujoco import scenarios

    return scenarios.path(name)


def load_scenario(path: str | os.PathLike[str]) -> Scenario:
    """Read and validate a scenario file (``.json`` as JSON, anything else as YAML).

    A ``path`` that names no existing file but the name of a packaged example
    (``"paper_like"``, see :mod:`apf_mujoco.scenarios`) loads that example.
    """
    source = os.fspath(path)
    file = Path(source)
    if not file.exists() and (packaged := packaged_scenario(source)) is not None:
        file = packaged
    try:
        text = file.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        from apf_mujoco import scenarios

        known = ", ".join(scenarios.names()) or "none"
        raise ScenarioError(
            source, "", f"file not found (nor a packaged scenario name; packaged: {known})"
        ) from None
    except IsADirectoryError:
        raise ScenarioError(source, "", "is a directory, not a scenario file") from None
    except UnicodeDecodeError as err:
        raise ScenarioError(source, "", f"not UTF-8 text ({err.reason})") from None
    except OSError as err:
        raise ScenarioError(source, "", f"cannot read file: {err.strerror or err}") from None
    try:
        if file.suffix.lower() == ".json":
            data = _parse_json(text, source)
        else:
            data = yaml.load(text, Loader=_StrictLoader)  # a SafeLoader subclass
    except yaml.YAMLError as err:
        raise ScenarioError(source, "", _yaml_problem(err)) from None
    except RecursionError:
        raise ScenarioError(source, "", "document is nested too deeply") from None
    except ScenarioError:
        raise
    except ValueError as err:  # e.g. an integer literal beyond Python's digit limit
        raise ScenarioError(source, "", f"cannot parse: {err}") from None
    return scenario_from_dict(data, source)
