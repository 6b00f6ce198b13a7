"""Validation of every field of parsed scenario data, into a :class:`Scenario`.

:func:`scenario_from_dict` checks data as parsed from YAML or JSON against
every rule of ``SCENARIO.md`` (and the ``MAX_*`` bounds of
:mod:`~apf_mujoco.planning.scenario.limits`) and builds the immutable
:class:`~apf_mujoco.planning.scenario.types.Scenario`; every violation raises one
:class:`~apf_mujoco.planning.scenario.errors.ScenarioError` naming the field.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any

from apf_mujoco.planning.scenario.errors import _describe, _join, _short
from apf_mujoco.planning.scenario.fields import _MISSING, _FieldChecker
from apf_mujoco.planning.scenario.limits import (
    _EPS,
    _TOP_OPTIONAL,
    _TOP_REQUIRED,
    FORMAT_VERSION,
    MAX_CASES,
    MAX_MAGNITUDE,
    MAX_MOVING_OBSTACLES,
    MAX_OBSTACLES,
    MAX_RAYS,
    MAX_ROBOT_RADIUS,
    MAX_TIME_LIMIT,
    MAX_WORLD_SIDE,
)
from apf_mujoco.planning.scenario.shapes import (
    Box,
    Cylinder,
    MovingObstacle,
    Obstacle,
    PathMotion,
    Point,
    _distance_to,
)
from apf_mujoco.planning.scenario.tuning import Tuning, TuningError
from apf_mujoco.planning.scenario.types import (
    KNOWLEDGE_LEVELS,
    Case,
    Params,
    Robot,
    Scenario,
    Sensing,
    _check_work,
)


class _Shapes:
    """The obstacles a start or goal must keep ``robot.radius`` from, with their fields.

    Static obstacles come first, then the moving ones where they are at t = 0.
    With many obstacles, :meth:`near` narrows them down with numpy (with a
    generous tolerance); the caller then checks the candidates exactly, in order,
    so the first offending obstacle is the one reported either way.
    """

    _VECTORISE_FROM = 64
    _SLACK = 1e-3  # m; numbers are at most MAX_MAGNITUDE, float noise far below this

    def __init__(self, obstacles: Sequence[Obstacle], moving: Sequence[MovingObstacle]) -> None:
        self.shapes: list[Obstacle] = [*obstacles, *(m.shape_at(0.0) for m in moving)]
        self.labels: list[tuple[str, bool]] = [
            *((f"obstacles[{i}]", False) for i in range(len(obstacles))),
            *((f"moving_obstacles[{j}]", True) for j in range(len(moving))),
        ]
        self._arrays: tuple[Any, ...] | None = None
        if len(self.shapes) >= self._VECTORISE_FROM:
            import numpy as np

            boxes = [(i, s) for i, s in enumerate(self.shapes) if isinstance(s, Box)]
            discs = [(i, s) for i, s in enumerate(self.shapes) if isinstance(s, Cylinder)]
            box = np.array(
                [
                    (
                        s.center[0],
                        s.center[1],
                        math.cos(s.yaw),
                        math.sin(s.yaw),
                        s.size[0],
                        s.size[1],
                    )
                    for _, s in boxes
                ],
                dtype=np.float64,
            ).reshape(-1, 6)
            box[:, 4:] /= 2.0
            disc = np.array(
                [(s.center[0], s.center[1], s.radius) for _, s in discs], dtype=np.float64
            ).reshape(-1, 3)
            box_index = np.array([i for i, _ in boxes], dtype=np.intp)
            disc_index = np.array([i for i, _ in discs], dtype=np.intp)
            self._arrays = (np, box, box_index, disc, disc_index)

    def near(self, p: Point, reach: float) -> Sequence[int]:
        """Ascending indices of every shape closer than ``reach`` to ``p`` (or containing it)."""
        if self._arrays is None:
            return range(len(self.shapes))
        np, box, box_index, disc, disc_index = self._arrays
        limit = reach + self._SLACK
        dist = np.hypot(p[0] - disc[:, 0], p[1] - disc[:, 1]) - disc[:, 2]
        hits = [disc_index[dist < limit]]
        dx, dy = p[0] - box[:, 0], p[1] - box[:, 1]
        c, s = box[:, 2], box[:, 3]
        ox = np.abs(c * dx + s * dy) - box[:, 4]
        oy = np.abs(-s * dx + c * dy) - box[:, 5]
        dist = np.hypot(np.maximum(ox, 0.0), np.maximum(oy, 0.0))
        hits.append(box_index[dist < limit])
        return sorted(np.concatenate(hits).tolist())


class _Checker(_FieldChecker):
    """Validates parsed data part by part, raising :class:`ScenarioError` that names ``source``."""

    # -- the parts of a scenario
    def robot(self, value: object) -> Robot:
        if value is _MISSING:
            return Robot()
        data = self.mapping(value, "robot", (), ("radius", "max_speed"))
        d = Robot()
        radius = self.bounded(MAX_ROBOT_RADIUS, " m")
        return Robot(
            radius=self.optional(data, "radius", "robot", radius, d.radius),
            max_speed=self.optional(
                data, "max_speed", "robot", self.bounded(MAX_MAGNITUDE), d.max_speed
            ),
        )

    def params(self, value: object) -> Params:
        if value is _MISSING:
            return Params()
        names = [f.name for f in dataclasses.fields(Params)]
        data = self.mapping(value, "params", (), names)
        return Params(
            **{k: self.positive(v, f"params.{k}", MAX_MAGNITUDE) for k, v in data.items()}
        )

    def tuning(self, value: object) -> Tuning:
        if value is _MISSING:
            return Tuning()
        names = [f.name for f in dataclasses.fields(Tuning)]
        data = self.mapping(value, "tuning", (), names)
        for key, v in data.items():
            if key in ("without", "rules"):
                continue  # a list of names / a name, checked by Tuning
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
            range=self.optional(data, "range", "sensing", self.bounded(MAX_MAGNITUDE), d.range),
            rays=self.optional(
                data, "rays", "sensing", lambda v, f: self.integer(v, f, 4, MAX_RAYS), d.rays
            ),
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
            size = self.point(data["size"], _join(field, "size"), positive=True, bound="each side")
            yaw = self.optional(data, "yaw", field, self.number, 0.0)
            shape = Box(center=center, size=size, yaw=yaw)
        else:
            radius = self.positive(data["radius"], _join(field, "radius"), MAX_MAGNITUDE, " m")
            shape = Cylinder(center=center, radius=radius)
        return shape, data

    def motion(self, data: Mapping[str, Any], field: str) -> PathMotion:
        return PathMotion(
            path=self.path(data["path"], _join(field, "path")),
            speed=self.positive(data["speed"], _join(field, "speed"), MAX_MAGNITUDE, " m/s"),
            loop=self.optional(data, "loop", field, self.boolean, False),
        )

    def moving_obstacle(self, value: object, field: str) -> MovingObstacle:
        shape, data = self.shape(value, field, moving=True)
        return MovingObstacle(shape=shape, motion=self.motion(data, field))

    def clearance(self, p: Point, field: str, world: Point, robot: Robot, shapes: _Shapes) -> None:
        """``p`` must be in the world and at least robot.radius from its border, the
        static obstacles and the moving ones where they are at t = 0."""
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
        for i in shapes.near(p, r):
            label, moving = shapes.labels[i]
            dist, inside = _distance_to(shapes.shapes[i], p)
            if inside:
                where = f"moving obstacle {label} (where it is at t = 0)" if moving else label
                raise self.fail(field, f"inside {'' if moving else 'obstacle '}{where}")
            if dist < r - _EPS:
                where = f"{label} at t = 0" if moving else label
                raise self.fail(
                    field, f"closer than robot.radius ({r:g} m) to {where} ({dist:.3g} m)"
                )

    def case(self, value: object, field: str, world: Point, robot: Robot, shapes: _Shapes) -> Case:
        data = self.mapping(
            value, field, ("name", "start", "goal"), ("knowledge", "target_motion", "time_limit")
        )
        name = self.name(data["name"], _join(field, "name"))
        start = self.point(data["start"], _join(field, "start"))
        goal = self.point(data["goal"], _join(field, "goal"))
        self.clearance(start, _join(field, "start"), world, robot, shapes)
        self.clearance(goal, _join(field, "goal"), world, robot, shapes)
        knowledge = data.get("knowledge", "known")
        if not isinstance(knowledge, str) or knowledge not in KNOWLEDGE_LEVELS:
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
        time_limit = self.optional(
            data, "time_limit", field, self.bounded(MAX_TIME_LIMIT, " s"), 120.0
        )
        return Case(
            name=name,
            start=start,
            goal=goal,
            knowledge=knowledge,  # type: ignore[arg-type]  # checked above
            target_motion=target_motion,
            time_limit=time_limit,
        )

    def top(self, data: object) -> dict[str, Any]:
        """The top-level mapping, its keys and its ``format`` checked."""
        if data is None:
            raise self.fail(
                "", "empty document (expected a mapping with format, name, world, cases)"
            )
        if not isinstance(data, Mapping):
            raise self.fail("", f"top level must be a mapping, got {_describe(data)}")
        top = self.mapping(data, "", _TOP_REQUIRED, _TOP_OPTIONAL)
        fmt = top["format"]
        if isinstance(fmt, bool) or not isinstance(fmt, int) or fmt != FORMAT_VERSION:
            raise self.fail("format", f"must be the integer {FORMAT_VERSION}, got {_describe(fmt)}")
        return top

    def static_obstacles(self, top: Mapping[str, Any]) -> tuple[Obstacle, ...]:
        raw_obstacles = self.section(top, "obstacles")
        return tuple(
            self.shape(o, f"obstacles[{i}]", moving=False)[0]
            for i, o in enumerate(
                []
                if raw_obstacles is _MISSING
                else self.items(raw_obstacles, "obstacles", MAX_OBSTACLES, "obstacles")
            )
        )

    def moving_obstacles(self, top: Mapping[str, Any]) -> tuple[MovingObstacle, ...]:
        raw_moving = self.section(top, "moving_obstacles")
        return tuple(
            self.moving_obstacle(o, f"moving_obstacles[{i}]")
            for i, o in enumerate(
                []
                if raw_moving is _MISSING
                else self.items(
                    raw_moving, "moving_obstacles", MAX_MOVING_OBSTACLES, "moving obstacles"
                )
            )
        )

    def cases(
        self,
        top: Mapping[str, Any],
        world: Point,
        robot: Robot,
        obstacles: Sequence[Obstacle],
        moving: Sequence[MovingObstacle],
    ) -> tuple[Case, ...]:
        """At least one case, with unique names, each start and goal clear of obstacles."""
        raw_cases = self.items(top["cases"], "cases", MAX_CASES, "cases")
        if not raw_cases:
            raise self.fail("cases", "must contain at least one case")
        shapes = _Shapes(obstacles, moving)
        cases: list[Case] = []
        seen: dict[str, int] = {}
        for i, raw in enumerate(raw_cases):
            case = self.case(raw, f"cases[{i}]", world, robot, shapes)
            if case.name in seen:
                raise self.fail(
                    f"cases[{i}].name",
                    f"duplicate case name {_short(case.name)} (also cases[{seen[case.name]}])",
                )
            seen[case.name] = i
            cases.append(case)
        return tuple(cases)

    def scenario(self, data: object) -> Scenario:
        top = self.top(data)
        name = self.name(top["name"], "name")
        world = self.mapping(top["world"], "world", ("size",), ("origin",))
        world_size = self.point(
            world["size"], "world.size", positive=True, maximum=MAX_WORLD_SIDE, bound="each side"
        )
        origin = self.optional(world, "origin", "world", self.point, (0.0, 0.0))
        robot = self.robot(self.section(top, "robot"))
        params = self.params(self.section(top, "params"))
        tuning = self.tuning(self.section(top, "tuning"))
        sensing = self.sensing(self.section(top, "sensing"))
        _check_work(self.source, world_size, params, tuning)
        obstacles = self.static_obstacles(top)
        moving = self.moving_obstacles(top)
        return Scenario(
            name=name,
            world_size=world_size,
            robot=robot,
            params=params,
            sensing=sensing,
            obstacles=obstacles,
            moving_obstacles=moving,
            cases=self.cases(top, world_size, robot, obstacles, moving),
            source=self.source,
            tuning=tuning,
            origin=origin,
        )


def scenario_from_dict(data: object, source: str = "<data>") -> Scenario:
    """Validate parsed scenario data (as from YAML/JSON) and build a :class:`Scenario`."""
    return _Checker(source).scenario(data)


def default_time_limit(scenario: Scenario) -> float:
    """The time limit of a case added to ``scenario`` (:func:`scenario_with_case`): the
    format's default 120 s, or, in a large world, long enough to drive twice its
    width plus height at ``robot.max_speed`` (at most ``MAX_TIME_LIMIT``)."""
    w, h = scenario.world_size
    need = 2.0 * (w + h) / scenario.robot.max_speed
    return float(min(MAX_TIME_LIMIT, max(120.0, math.ceil(need))))


def scenario_with_case(
    scenario: Scenario,
    name: str,
    start: Sequence[float],
    goal: Sequence[float],
    *,
    knowledge: str = "known",
    time_limit: float | None = None,
    field: str = "case",
) -> tuple[Scenario, Case]:
    """``scenario`` with one more case, and that case: ``name`` from ``start`` to
    ``goal`` (world coordinates; convert map-frame points with
    :meth:`~apf_mujoco.planning.scenario.types.World.to_world` first).

    The case is checked as a file's case is (a unique printable name, points of
    two finite numbers inside the world and at least ``robot.radius`` from its
    border and every obstacle, a knowledge level, at most ``MAX_CASES`` cases);
    a violation is a :class:`~apf_mujoco.planning.scenario.errors.ScenarioError`
    naming ``field`` (``field.start``, ...). ``time_limit`` defaults to
    :func:`default_time_limit`.
    """
    checker = _Checker(scenario.source)
    if len(scenario.cases) >= MAX_CASES:
        raise checker.fail(field, f"too many cases: a scenario holds at most {MAX_CASES}")
    name = checker.name(name, _join(field, "name"))
    if any(c.name == name for c in scenario.cases):
        raise checker.fail(_join(field, "name"), f"the scenario has a case {_short(name)} already")
    shapes = _Shapes(scenario.obstacles, scenario.moving_obstacles)
    points = []
    for label, value in (("start", start), ("goal", goal)):
        if hasattr(value, "tolist"):  # a numpy array or scalar
            value = value.tolist()
        p = checker.point(value, _join(field, label))
        checker.clearance(p, _join(field, label), scenario.world_size, scenario.robot, shapes)
        points.append(p)
    if not isinstance(knowledge, str) or knowledge not in KNOWLEDGE_LEVELS:
        raise checker.fail(
            _join(field, "knowledge"),
            f"must be one of {', '.join(KNOWLEDGE_LEVELS)}, got {_describe(knowledge)}",
        )
    limit = default_time_limit(scenario) if time_limit is None else time_limit
    limit = checker.bounded(MAX_TIME_LIMIT, " s")(limit, _join(field, "time_limit"))
    case = Case(name, points[0], points[1], knowledge, None, limit)  # type: ignore[arg-type]
    return dataclasses.replace(scenario, cases=(*scenario.cases, case)), case
