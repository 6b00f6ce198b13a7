"""Tests for apf_mujoco.planning.scenario: the scenario files (packaged examples and,
when beside the repository, the contract's), validation and motion."""

from __future__ import annotations

import copy
import dataclasses
import json
import math
import pickle
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
import yaml
from conftest import EXAMPLE_DIR, NO_CONTRACT_REASON, contract_files

from apf_mujoco import scenarios
from apf_mujoco.planning.scenario import (
    Box,
    Case,
    Cylinder,
    MovingObstacle,
    Params,
    PathMotion,
    Robot,
    Scenario,
    ScenarioError,
    Sensing,
    load_scenario,
    scenario_from_dict,
)

NAN = float("nan")
INF = float("inf")
PARAM_NAMES = [f.name for f in dataclasses.fields(Params)]

# A small valid scenario that uses every key of the format; the rules below break it.
BASE: dict[str, Any] = {
    "format": 1,
    "name": "base",
    "world": {"size": [10.0, 10.0]},
    "robot": {"radius": 0.2, "max_speed": 1.0},
    "params": {"k": 0.3, "d": 3.0, "eta": 2.0, "rho0": 0.5},
    "sensing": {"range": 3.0, "rays": 72},
    "obstacles": [
        {"type": "box", "center": [5.0, 5.0], "size": [2.0, 1.0], "yaw": 0.3},
        {"type": "cylinder", "center": [2.0, 8.0], "radius": 0.5},
    ],
    "moving_obstacles": [
        {"type": "cylinder", "radius": 0.3, "path": [[1.0, 3.0], [9.0, 3.0]], "speed": 0.5},
        {"type": "box", "size": [0.5, 0.5], "yaw": 0.1, "path": [[8, 2], [8, 8]], "speed": 1},
    ],
    "cases": [
        {
            "name": "a",
            "start": [1.0, 1.0],
            "goal": [9.0, 9.0],
            "knowledge": "partial",
            "target_motion": {"path": [[9.0, 9.0], [9.0, 1.0]], "speed": 0.1, "loop": False},
            "time_limit": 60.0,
        },
        {"name": "b", "start": [1.0, 9.0], "goal": [9.0, 1.0]},
    ],
}

Mutation = Callable[[dict[str, Any]], None]


def _set(*path: Any, value: Any) -> Mutation:
    def mutate(data: dict[str, Any]) -> None:
        node = data
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value

    return mutate


def _del(*path: Any) -> Mutation:
    def mutate(data: dict[str, Any]) -> None:
        node = data
        for key in path[:-1]:
            node = node[key]
        del node[path[-1]]

    return mutate


def _write(tmp_path: Path, data: Any, name: str = "scene.yaml") -> Path:
    file = tmp_path / name
    file.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return file


def _box_edge_point(distance: float) -> list[float]:
    """A point ``distance`` beyond the +x face of BASE's rotated box, along its axis."""
    box = BASE["obstacles"][0]
    r = box["size"][0] / 2 + distance
    yaw = box["yaw"]
    return [box["center"][0] + r * math.cos(yaw), box["center"][1] + r * math.sin(yaw)]


# ------------------------------------------------------------------ the scenario files
# The packaged examples (apf_mujoco/scenarios, found by name) always; the contract
# files of ../shared/scenarios only when they are beside the repository.

#: The case names of each packaged example: the names of the contract's files.
EXAMPLE_CASES = {
    "dynamic": ["d1", "d2", "d3", "partial", "unknown-static", "unknown-dynamic"],
    "paper_like": [f"c{i}" for i in range(1, 11)],
    "traps": [
        "collinear",
        "u-trap",
        "circle-head-on",
        "goal-near-obstacle",
        "narrow-passage",
        "vertex",
        "u-trap-unknown",
    ],
    "sensed_rules": ["rule-a", "rule-b", "rule-c", "rule-d"],
    "unreachable": ["walled-in"],
}
CONTRACT_FILES = contract_files()
_CONTRACT_PARAMS = [pytest.param(p, id=p.name) for p in CONTRACT_FILES] or [
    pytest.param(None, id="contract", marks=pytest.mark.skip(reason=NO_CONTRACT_REASON))
]


def _example(name: str) -> Path:
    path = scenarios.path(name)
    assert path is not None, f"{name} is not packaged"
    return path


def test_example_scenarios_are_packaged() -> None:
    assert scenarios.names() == tuple(sorted(EXAMPLE_CASES))
    assert sorted(p.name for p in EXAMPLE_DIR.glob("*.yaml")) == [
        f"{n}.yaml" for n in sorted(EXAMPLE_CASES)
    ]
    for name in EXAMPLE_CASES:
        assert _example(name) == EXAMPLE_DIR / f"{name}.yaml"
        assert scenarios.path(f"{name}.yaml") == _example(name)
    assert scenarios.path("no-such-scenario") is None


@pytest.mark.parametrize("name", sorted(EXAMPLE_CASES))
def test_example_scenario_loads(name: str) -> None:
    path = _example(name)
    scenario = load_scenario(path)
    assert scenario.source == str(path)
    assert [c.name for c in scenario.cases] == EXAMPLE_CASES[name]
    # a bare packaged name loads the same scenario
    assert dataclasses.replace(load_scenario(name), source=scenario.source) == scenario
    # each file opens with a comment saying what it shows
    first = path.read_text(encoding="utf-8").splitlines()[0]
    assert first.startswith("# ") and len(first) > 20, first


@pytest.mark.parametrize("path", _CONTRACT_PARAMS)
def test_contract_scenario_loads(path: Path) -> None:
    scenario = load_scenario(path)
    assert scenario.source == str(path)
    assert scenario.cases
    assert len({c.name for c in scenario.cases}) == len(scenario.cases)


@pytest.mark.parametrize("path", _CONTRACT_PARAMS)
def test_example_has_the_contract_files_case_names(path: Path) -> None:
    """Our own example of the same name exercises the same cases as the contract file."""
    if path.stem not in EXAMPLE_CASES:
        pytest.skip(f"no packaged example named {path.stem}")
    contract = load_scenario(path)
    example = load_scenario(_example(path.stem))
    assert example.name == contract.name
    assert [c.name for c in example.cases] == [c.name for c in contract.cases]
    assert [c.knowledge for c in example.cases] == [c.knowledge for c in contract.cases]


def test_paper_like_values() -> None:
    s = load_scenario(_example("paper_like"))
    assert s.name == "paper-like"
    assert s.world_size == (20.0, 20.0)
    assert len(s.cases) == 10
    assert len(s.obstacles) == 12
    assert s.moving_obstacles == ()
    # Omitted sections take the defaults, which for params are the paper's Table 1.
    assert s.params == Params(k=0.3, d=3.0, eta=2.0, rho0=0.5, d_ob=0.4, d_gr=0.6, D0=0.2, step=0.1)
    assert s.robot == Robot(radius=0.2, max_speed=1.0)
    assert s.sensing == Sensing(range=3.0, rays=72)
    # a mix of boxes, some rotated, and cylinders (Fig. 13)
    boxes = [o for o in s.obstacles if isinstance(o, Box)]
    assert len([b for b in boxes if b.yaw != 0.0]) >= 3
    assert len([o for o in s.obstacles if isinstance(o, Cylinder)]) >= 3
    assert s.obstacles[0] == Box(center=(10.0, 10.0), size=(2.4, 2.4), yaw=0.785)
    assert s.obstacles[2] == Cylinder(center=(4.0, 7.0), radius=1.3)
    c1 = s.case("c1")
    assert c1 == Case(name="c1", start=(1.0, 1.0), goal=(19.0, 19.0))
    assert c1.knowledge == "known"
    assert c1.target_motion is None
    assert c1.time_limit == 120.0
    assert all(c.knowledge == "known" and c.target_motion is None for c in s.cases)


def test_dynamic_values() -> None:
    s = load_scenario(_example("dynamic"))
    assert len(s.obstacles) == 12
    disc, box = s.moving_obstacles
    assert disc.shape == Cylinder(center=(7.0, 5.5), radius=0.5)
    assert disc.motion == PathMotion(path=((7.0, 5.5), (7.0, 9.0)), speed=0.3, loop=True)
    assert box.shape == Box(center=(12.5, 8.6), size=(0.6, 0.6), yaw=0.0)
    for name in ("d1", "d2", "d3"):
        d = s.case(name)
        assert d.knowledge == "known"
        assert d.target_motion is not None
        assert d.target_motion.path[0] == d.goal
        assert d.target_motion.loop is False
    assert s.case("partial").knowledge == "partial"
    assert s.case("partial").target_motion is not None
    assert s.case("unknown-static").knowledge == "unknown"
    assert s.case("unknown-static").target_motion is None
    assert s.case("unknown-dynamic").knowledge == "unknown"
    assert s.case("unknown-dynamic").target_motion is not None
    assert {c.time_limit for c in s.cases} == {60.0}


def test_traps_and_unreachable_values() -> None:
    traps = load_scenario(_example("traps"))
    assert traps.world_size == (20.0, 20.0)
    assert len(traps.cases) == 7
    assert traps.case("u-trap-unknown").knowledge == "unknown"
    assert all(c.knowledge == "known" for c in traps.cases[:-1])
    walled = load_scenario(_example("unreachable"))
    assert walled.world_size == (12.0, 12.0)
    # Valid input even though the goal is walled in.
    assert walled.case("walled-in").time_limit == 40.0


@pytest.mark.parametrize("name", sorted(EXAMPLE_CASES))
def test_json_equals_yaml(tmp_path: Path, name: str) -> None:
    yaml_file = _example(name)
    json_file = tmp_path / f"{name}.json"
    json_file.write_text(json.dumps(yaml.safe_load(yaml_file.read_text())), encoding="utf-8")
    from_yaml = load_scenario(yaml_file)
    from_json = load_scenario(json_file)
    assert from_json.source == str(json_file)
    assert dataclasses.replace(from_json, source=from_yaml.source) == from_yaml


def test_json_base_equals_yaml_base_and_dict(tmp_path: Path) -> None:
    json_file = tmp_path / "base.json"
    with json_file.open("w", encoding="utf-8") as fh:
        json.dump(BASE, fh)
    yaml_s = load_scenario(_write(tmp_path, BASE))
    json_s = load_scenario(json_file)
    dict_s = scenario_from_dict(copy.deepcopy(BASE))
    assert dict_s.source == "<data>"
    assert dataclasses.replace(json_s, source="<data>") == dict_s
    assert dataclasses.replace(yaml_s, source="<data>") == dict_s


def test_exponent_floats_and_any_extension(tmp_path: Path) -> None:
    # PyYAML (YAML 1.1) reads "1e-05" as a string; JSON writers emit that form.
    data = copy.deepcopy(BASE)
    data["params"]["step"] = 1e-05
    json_file = tmp_path / "exp.json"
    json_file.write_text(json.dumps(data), encoding="utf-8")
    assert load_scenario(json_file).params.step == 1e-05
    text = json.dumps(data).replace('"step": 1e-05', '"step": 2e-3')
    other = tmp_path / "exp.scenario"
    other.write_text(text, encoding="utf-8")
    assert load_scenario(other).params.step == 0.002


def test_base_values_are_plain_immutable() -> None:
    s = scenario_from_dict(copy.deepcopy(BASE))
    assert isinstance(s.obstacles, tuple)
    assert isinstance(s.cases, tuple)
    mover = s.moving_obstacles[1]
    assert isinstance(mover.shape, Box)
    assert mover.shape.center == (8.0, 2.0)
    assert all(type(v) is float for v in (*mover.shape.center, mover.motion.speed))
    assert all(type(v) is float for p in mover.motion.path for v in p)
    assert mover.motion.loop is False  # default
    assert type(s.sensing.rays) is int
    assert s.params == Params(k=0.3, d=3.0, eta=2.0, rho0=0.5)  # missing keys default
    case = s.case("a")
    assert case.target_motion == PathMotion(path=((9.0, 9.0), (9.0, 1.0)), speed=0.1, loop=False)
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.name = "x"  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        case.goal = (0.0, 0.0)  # type: ignore[misc]


def test_optional_sections_may_be_absent_or_null() -> None:
    data = {k: v for k, v in copy.deepcopy(BASE).items() if k in ("format", "name", "world")}
    data["cases"] = [{"name": "only", "start": [1, 1], "goal": [9, 9]}]
    s = scenario_from_dict(data)
    assert (s.robot, s.params, s.sensing) == (Robot(), Params(), Sensing())
    assert s.obstacles == () and s.moving_obstacles == ()
    data.update(robot=None, params=None, sensing=None, obstacles=None, moving_obstacles=None)
    assert scenario_from_dict(data) == s


def test_points_near_rotated_box_use_exact_geometry() -> None:
    data = copy.deepcopy(BASE)
    # Inside the rotated box's axis-aligned bounding box but well clear of the box.
    data["obstacles"] = [{"type": "box", "center": [5, 5], "size": [4, 0.4], "yaw": math.pi / 4}]
    data["cases"] = [{"name": "x", "start": [6.2, 3.8], "goal": [3.8, 6.2]}]
    assert scenario_from_dict(data).case("x").start == (6.2, 3.8)
    # Exactly robot.radius away from a rotated face is allowed.
    data = copy.deepcopy(BASE)
    data["cases"][1]["goal"] = _box_edge_point(0.2)
    scenario_from_dict(data)


# ------------------------------------------------------------------------ validation

# (id, mutation of BASE, field named in the error, text in the problem)
INVALID: list[tuple[str, Mutation, str, str]] = [
    # unknown keys
    ("unknown-top", _set("nmae", value="x"), "nmae", "unknown key (allowed: format, name"),
    ("unknown-world", _set("world", "sise", value=[1, 1]), "world.sise", "unknown key"),
    ("unknown-params", _set("params", "kk", value=1.0), "params.kk", "unknown key"),
    ("unknown-robot", _set("robot", "speed", value=1.0), "robot.speed", "unknown key"),
    ("unknown-sensing", _set("sensing", "fov", value=1.0), "sensing.fov", "unknown key"),
    (
        "unknown-case",
        _set("cases", 0, "strat", value=[1, 1]),
        "cases[0].strat",
        "unknown key (allowed: name, start, goal, knowledge, target_motion, time_limit)",
    ),
    (
        "unknown-target-motion",
        _set("cases", 0, "target_motion", "sped", value=1),
        "cases[0].target_motion.sped",
        "unknown key",
    ),
    (
        "unknown-cyl-size",
        _set("obstacles", 1, "size", value=[1, 1]),
        "obstacles[1].size",
        "unknown",
    ),
    (
        "unknown-box-radius",
        _set("obstacles", 0, "radius", value=1),
        "obstacles[0].radius",
        "unknown",
    ),
    (
        "unknown-moving-center",
        _set("moving_obstacles", 0, "center", value=[1, 3]),
        "moving_obstacles[0].center",
        "unknown key",
    ),
    ("unknown-non-string-key", _set(7, value="x"), "7", "unknown key"),
    # missing required keys
    ("missing-format", _del("format"), "format", "missing required key"),
    ("missing-name", _del("name"), "name", "missing required key"),
    ("missing-world", _del("world"), "world", "missing required key"),
    ("missing-world-size", _del("world", "size"), "world.size", "missing required key"),
    ("missing-cases", _del("cases"), "cases", "missing required key"),
    ("missing-case-name", _del("cases", 1, "name"), "cases[1].name", "missing required key"),
    ("missing-case-goal", _del("cases", 0, "goal"), "cases[0].goal", "missing required key"),
    ("missing-case-start", _del("cases", 1, "start"), "cases[1].start", "missing required key"),
    ("missing-type", _del("obstacles", 0, "type"), "obstacles[0].type", "missing required key"),
    ("missing-center", _del("obstacles", 0, "center"), "obstacles[0].center", "missing"),
    ("missing-box-size", _del("obstacles", 0, "size"), "obstacles[0].size", "missing"),
    ("missing-radius", _del("obstacles", 1, "radius"), "obstacles[1].radius", "missing"),
    (
        "missing-moving-path",
        _del("moving_obstacles", 0, "path"),
        "moving_obstacles[0].path",
        "missing",
    ),
    (
        "missing-moving-speed",
        _del("moving_obstacles", 1, "speed"),
        "moving_obstacles[1].speed",
        "missing",
    ),
    (
        "missing-target-speed",
        _del("cases", 0, "target_motion", "speed"),
        "cases[0].target_motion.speed",
        "missing",
    ),
    # format and names
    ("format-2", _set("format", value=2), "format", "must be the integer 1"),
    ("format-float", _set("format", value=1.0), "format", "must be the integer 1"),
    ("format-string", _set("format", value="1"), "format", "must be the integer 1"),
    ("format-bool", _set("format", value=True), "format", "must be the integer 1"),
    ("name-empty", _set("name", value=""), "name", "non-empty"),
    ("name-number", _set("name", value=3), "name", "must be a string"),
    ("case-name-empty", _set("cases", 0, "name", value=""), "cases[0].name", "non-empty"),
    ("case-name-list", _set("cases", 0, "name", value=["a"]), "cases[0].name", "string"),
    # sizes, radii, speeds: finite and > 0
    ("world-size-nan", _set("world", "size", value=[NAN, 10]), "world.size", "finite numbers > 0"),
    ("world-size-inf", _set("world", "size", value=[10, INF]), "world.size", "finite numbers > 0"),
    ("world-size-zero", _set("world", "size", value=[0, 10]), "world.size", "finite numbers > 0"),
    ("world-size-neg", _set("world", "size", value=[10, -1]), "world.size", "finite numbers > 0"),
    ("box-size-zero", _set("obstacles", 0, "size", value=[0, 1]), "obstacles[0].size", "> 0"),
    ("box-size-nan", _set("obstacles", 0, "size", value=[1, NAN]), "obstacles[0].size", "finite"),
    (
        "moving-box-size-neg",
        _set("moving_obstacles", 1, "size", value=[-1, 1]),
        "moving_obstacles[1].size",
        "> 0",
    ),
    ("radius-zero", _set("obstacles", 1, "radius", value=0), "obstacles[1].radius", "must be > 0"),
    ("radius-neg", _set("obstacles", 1, "radius", value=-0.5), "obstacles[1].radius", "> 0"),
    ("radius-nan", _set("obstacles", 1, "radius", value=NAN), "obstacles[1].radius", "finite"),
    ("radius-inf", _set("obstacles", 1, "radius", value=INF), "obstacles[1].radius", "finite"),
    (
        "moving-radius-zero",
        _set("moving_obstacles", 0, "radius", value=0.0),
        "moving_obstacles[0].radius",
        "> 0",
    ),
    (
        "moving-speed-zero",
        _set("moving_obstacles", 0, "speed", value=0),
        "moving_obstacles[0].speed",
        "> 0",
    ),
    (
        "moving-speed-nan",
        _set("moving_obstacles", 0, "speed", value=NAN),
        "moving_obstacles[0].speed",
        "finite",
    ),
    (
        "target-speed-neg",
        _set("cases", 0, "target_motion", "speed", value=-0.1),
        "cases[0].target_motion.speed",
        "> 0",
    ),
    (
        "target-speed-inf",
        _set("cases", 0, "target_motion", "speed", value=INF),
        "cases[0].target_motion.speed",
        "finite",
    ),
    ("robot-radius-zero", _set("robot", "radius", value=0), "robot.radius", "> 0"),
    ("robot-radius-nan", _set("robot", "radius", value=NAN), "robot.radius", "finite"),
    ("robot-max-speed-inf", _set("robot", "max_speed", value=INF), "robot.max_speed", "finite"),
    ("robot-max-speed-neg", _set("robot", "max_speed", value=-1), "robot.max_speed", "> 0"),
    *(
        (f"params-{key}-{label}", _set("params", key, value=value), f"params.{key}", problem)
        for key in PARAM_NAMES
        for label, value, problem in (
            ("zero", 0.0, "> 0"),
            ("neg", -1, "> 0"),
            ("nan", NAN, "finite"),
            ("inf", INF, "finite"),
        )
    ),
    ("sensing-range-zero", _set("sensing", "range", value=0), "sensing.range", "> 0"),
    ("sensing-range-nan", _set("sensing", "range", value=NAN), "sensing.range", "finite"),
    ("sensing-range-inf", _set("sensing", "range", value=INF), "sensing.range", "finite"),
    ("time-limit-zero", _set("cases", 1, "time_limit", value=0), "cases[1].time_limit", "> 0"),
    ("time-limit-neg", _set("cases", 0, "time_limit", value=-5), "cases[0].time_limit", "> 0"),
    ("time-limit-nan", _set("cases", 0, "time_limit", value=NAN), "cases[0].time_limit", "finite"),
    ("time-limit-inf", _set("cases", 0, "time_limit", value=INF), "cases[0].time_limit", "finite"),
    # rays: an integer >= 4
    ("rays-3", _set("sensing", "rays", value=3), "sensing.rays", "integer >= 4"),
    ("rays-neg", _set("sensing", "rays", value=-8), "sensing.rays", "integer >= 4"),
    ("rays-float", _set("sensing", "rays", value=72.5), "sensing.rays", "must be an integer"),
    ("rays-float-whole", _set("sensing", "rays", value=72.0), "sensing.rays", "must be an integer"),
    ("rays-string", _set("sensing", "rays", value="72"), "sensing.rays", "must be an integer"),
    ("rays-nan", _set("sensing", "rays", value=NAN), "sensing.rays", "must be an integer"),
    # yaw: finite
    ("yaw-nan", _set("obstacles", 0, "yaw", value=NAN), "obstacles[0].yaw", "finite"),
    ("yaw-inf", _set("obstacles", 0, "yaw", value=-INF), "obstacles[0].yaw", "finite"),
    ("yaw-string", _set("obstacles", 0, "yaw", value="0.3"), "obstacles[0].yaw", "number"),
    (
        "moving-yaw-nan",
        _set("moving_obstacles", 1, "yaw", value=NAN),
        "moving_obstacles[1].yaw",
        "finite",
    ),
    # points and paths
    ("point-3", _set("cases", 0, "goal", value=[1, 2, 3]), "cases[0].goal", "two finite numbers"),
    ("point-1", _set("cases", 0, "goal", value=[1]), "cases[0].goal", "two finite numbers"),
    ("point-string", _set("cases", 0, "start", value="1, 1"), "cases[0].start", "two finite"),
    ("point-mapping", _set("cases", 0, "start", value={"x": 1, "y": 1}), "cases[0].start", "two"),
    ("point-coord-str", _set("cases", 1, "goal", value=[9, "1"]), "cases[1].goal", "two finite"),
    ("point-nan", _set("cases", 1, "start", value=[NAN, 9]), "cases[1].start", "two finite"),
    ("center-3", _set("obstacles", 0, "center", value=[5, 5, 0]), "obstacles[0].center", "two"),
    (
        "moving-path-point-3",
        _set("moving_obstacles", 0, "path", 1, value=[9, 3, 0]),
        "moving_obstacles[0].path[1]",
        "two finite numbers",
    ),
    (
        "target-path-point-string",
        _set("cases", 0, "target_motion", "path", 1, value="a"),
        "cases[0].target_motion.path[1]",
        "two finite numbers",
    ),
    (
        "moving-path-one-point",
        _set("moving_obstacles", 0, "path", value=[[1, 3]]),
        "moving_obstacles[0].path",
        "at least 2 points",
    ),
    (
        "target-path-one-point",
        _set("cases", 0, "target_motion", "path", value=[[9, 9]]),
        "cases[0].target_motion.path",
        "at least 2 points",
    ),
    (
        "path-not-list",
        _set("moving_obstacles", 0, "path", value="1,3 9,3"),
        "moving_obstacles[0].path",
        "must be a list",
    ),
    # start and goal inside the world with robot.radius to spare
    ("start-outside-x", _set("cases", 0, "start", value=[-1, 1]), "cases[0].start", "outside"),
    ("goal-outside-x", _set("cases", 0, "goal", value=[11, 5]), "cases[0].goal", "outside"),
    ("start-outside-y", _set("cases", 1, "start", value=[5, 10.5]), "cases[1].start", "outside"),
    (
        "start-near-border",
        _set("cases", 0, "start", value=[0.1, 5]),
        "cases[0].start",
        "closer than robot.radius (0.2 m) to the world border (0.1 m)",
    ),
    ("goal-near-border-x", _set("cases", 1, "goal", value=[9.9, 5]), "cases[1].goal", "border"),
    ("goal-near-border-y", _set("cases", 1, "goal", value=[5, 9.85]), "cases[1].goal", "border"),
    ("start-on-border", _set("cases", 1, "start", value=[0, 5]), "cases[1].start", "border"),
    ("big-robot", _set("robot", "radius", value=1.5), "cases[0].start", "robot.radius (1.5 m)"),
    # start and goal not inside or too close to a static obstacle
    (
        "goal-inside-box",
        _set("cases", 0, "goal", value=[5, 5]),
        "cases[0].goal",
        "inside obstacle obstacles[0]",
    ),
    (
        "start-inside-cylinder",
        _set("cases", 1, "start", value=[2.2, 8.1]),
        "cases[1].start",
        "inside obstacle obstacles[1]",
    ),
    (
        "start-near-cylinder",
        _set("cases", 1, "start", value=[2.0, 7.4]),
        "cases[1].start",
        "closer than robot.radius (0.2 m) to obstacles[1] (0.1 m)",
    ),
    (
        "goal-near-rotated-box",
        _set("cases", 1, "goal", value=_box_edge_point(0.13)),
        "cases[1].goal",
        "closer than robot.radius (0.2 m) to obstacles[0] (0.13 m)",
    ),
    (
        "goal-just-inside-rotated-box",
        _set("cases", 1, "goal", value=_box_edge_point(-0.01)),
        "cases[1].goal",
        "inside obstacle obstacles[0]",
    ),
    # the target starts at the goal
    (
        "target-path-not-at-goal",
        _set("cases", 0, "target_motion", "path", 0, value=[9.0, 8.9]),
        "cases[0].target_motion.path[0]",
        "must equal goal [9.0, 9.0]",
    ),
    # cases
    ("duplicate-case-name", _set("cases", 1, "name", value="a"), "cases[1].name", "duplicate"),
    ("empty-cases", _set("cases", value=[]), "cases", "at least one case"),
    ("cases-not-list", _set("cases", value={"name": "a"}), "cases", "must be a list"),
    ("case-not-mapping", _set("cases", 1, value="b"), "cases[1]", "must be a mapping"),
    ("knowledge-bad", _set("cases", 0, "knowledge", value="sorta"), "cases[0].knowledge", "one of"),
    ("knowledge-number", _set("cases", 0, "knowledge", value=1), "cases[0].knowledge", "known"),
    (
        "target-motion-not-mapping",
        _set("cases", 0, "target_motion", value=[[9, 9], [9, 1]]),
        "cases[0].target_motion",
        "must be a mapping",
    ),
    # obstacles
    ("obstacle-type-bad", _set("obstacles", 0, "type", value="sphere"), "obstacles[0].type", "box"),
    (
        "moving-type-bad",
        _set("moving_obstacles", 0, "type", value="Box"),
        "moving_obstacles[0].type",
        "'box' or 'cylinder'",
    ),
    ("obstacles-not-list", _set("obstacles", value={"type": "box"}), "obstacles", "must be a list"),
    ("obstacle-not-mapping", _set("obstacles", 1, value=[2, 8]), "obstacles[1]", "mapping"),
    ("world-not-mapping", _set("world", value=[10, 10]), "world", "must be a mapping"),
    ("params-not-mapping", _set("params", value=[0.3]), "params", "must be a mapping"),
    # booleans are not numbers (and strings are not booleans)
    ("bool-robot-radius", _set("robot", "radius", value=True), "robot.radius", "number"),
    ("bool-param", _set("params", "k", value=True), "params.k", "got boolean true"),
    ("bool-point", _set("cases", 0, "goal", value=[True, 9.0]), "cases[0].goal", "two finite"),
    (
        "bool-speed",
        _set("moving_obstacles", 0, "speed", value=False),
        "moving_obstacles[0].speed",
        "number",
    ),
    (
        "bool-time-limit",
        _set("cases", 0, "time_limit", value=True),
        "cases[0].time_limit",
        "number",
    ),
    ("bool-rays", _set("sensing", "rays", value=True), "sensing.rays", "integer"),
    ("string-radius", _set("obstacles", 1, "radius", value="0.5"), "obstacles[1].radius", "number"),
    (
        "loop-string",
        _set("moving_obstacles", 0, "loop", value="yes"),
        "moving_obstacles[0].loop",
        "true or false",
    ),
]


@pytest.mark.parametrize(
    ("mutate", "field", "problem"),
    [pytest.param(m, f, p, id=i) for i, m, f, p in INVALID],
)
def test_invalid_scenario_is_rejected(
    tmp_path: Path, mutate: Mutation, field: str, problem: str
) -> None:
    data = copy.deepcopy(BASE)
    mutate(data)
    file = _write(tmp_path, data, "bad_scene.yaml")
    with pytest.raises(ScenarioError) as info:
        load_scenario(file)
    err = info.value
    assert err.source == str(file)
    assert err.field == field
    assert problem in err.problem
    assert str(err) == f"{file}: {field}: {err.problem}"
    assert "bad_scene.yaml" in str(err)


def test_invalid_ids_are_unique() -> None:
    ids = [i for i, *_ in INVALID]
    assert len(ids) == len(set(ids))


# (id, file name, file content or None for no file, text in the problem)
BAD_FILES: list[tuple[str, str, str | bytes | None, str]] = [
    ("missing-file", "nope.yaml", None, "file not found"),
    ("yaml-syntax", "syntax.yaml", "format: 1\nname: [unclosed\nworld: {}\n", "YAML syntax error"),
    (
        "yaml-tab-indent",
        "tab.yaml",
        "format: 1\nworld:\n\tsize: [1, 1]\n",
        "YAML syntax error at line",
    ),
    ("yaml-duplicate-key", "dup.yaml", "format: 1\nformat: 1\n", "duplicate key 'format'"),
    ("json-syntax", "syntax.json", '{"format": 1,}', "JSON syntax error at line 1"),
    ("json-duplicate-key", "dup.json", '{"format": 1, "format": 1}', "duplicate key 'format'"),
    ("empty-file", "empty.yaml", "", "empty document"),
    ("comment-only", "comment.yaml", "# nothing here\n", "empty document"),
    ("top-level-list", "list.yaml", "- format: 1\n", "top level must be a mapping"),
    ("top-level-scalar", "scalar.yaml", "hello\n", "top level must be a mapping"),
    ("not-utf8", "latin1.yaml", b"name: caf\xe9\n", "not UTF-8"),
    ("huge-integer", "huge.yaml", "format: " + "9" * 5000 + "\n", "cannot parse"),
    ("python-tag", "tag.yaml", "format: !!python/object:os.system {}\n", "YAML error at line 1"),
]


@pytest.mark.parametrize(
    ("name", "content", "problem"),
    [pytest.param(n, c, p, id=i) for i, n, c, p in BAD_FILES],
)
def test_bad_file_is_rejected(
    tmp_path: Path, name: str, content: str | bytes | None, problem: str
) -> None:
    file = tmp_path / name
    if isinstance(content, bytes):
        file.write_bytes(content)
    elif content is not None:
        file.write_text(content, encoding="utf-8")
    with pytest.raises(ScenarioError) as info:
        load_scenario(file)
    err = info.value
    assert err.field == ""
    assert problem in err.problem
    assert str(err) == f"{file}: {err.problem}"
    assert name in str(err)


def test_directory_is_rejected(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="directory"):
        load_scenario(tmp_path)


def test_scenario_from_dict_names_data_source() -> None:
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict({**BASE, "format": 2})
    assert str(info.value).startswith("<data>: format: ")
    with pytest.raises(ScenarioError, match="my-source: cases: must contain"):
        scenario_from_dict({**BASE, "cases": []}, source="my-source")


def test_scenario_error_is_value_error_and_pickles() -> None:
    err = ScenarioError("f.yaml", "cases[2].goal", "inside obstacle obstacles[4]")
    assert isinstance(err, ValueError)
    assert str(err) == "f.yaml: cases[2].goal: inside obstacle obstacles[4]"
    again = pickle.loads(pickle.dumps(err))
    assert (again.source, again.field, again.problem) == (err.source, err.field, err.problem)


# -------------------------------------------------------------------- scenario API


@pytest.fixture
def base() -> Scenario:
    return scenario_from_dict(copy.deepcopy(BASE), source="base.yaml")


def test_case_lookup(base: Scenario) -> None:
    assert base.case("b").goal == (9.0, 1.0)
    with pytest.raises(ScenarioError) as info:
        base.case("zz")
    assert info.value.field == "cases"
    assert str(info.value) == "base.yaml: cases: no case named 'zz'; available: a, b"


def test_select_cases(base: Scenario) -> None:
    assert base.select_cases(None) == base.cases
    assert base.select_cases([]) == base.cases
    assert [c.name for c in base.select_cases(["b", "a", "b"])] == ["b", "a"]
    with pytest.raises(ScenarioError, match="no case named 'c'"):
        base.select_cases(["a", "c"])


def test_with_params(base: Scenario) -> None:
    changed = base.with_params(eta=4, step=0.05)
    assert changed.params == dataclasses.replace(base.params, eta=4.0, step=0.05)
    assert type(changed.params.eta) is float
    assert base.params.eta == 2.0  # unchanged original
    assert changed.cases == base.cases
    assert base.with_params() == base


@pytest.mark.parametrize(
    ("changes", "field", "problem"),
    [
        ({"k": 0}, "params.k", "> 0"),
        ({"rho0": -1.0}, "params.rho0", "> 0"),
        ({"D0": NAN}, "params.D0", "finite"),
        ({"d": INF}, "params.d", "finite"),
        ({"step": True}, "params.step", "number"),
        ({"eta": "2"}, "params.eta", "number"),
        ({"gain": 1.0}, "params.gain", "unknown parameter"),
    ],
)
def test_with_params_rejects(
    base: Scenario, changes: dict[str, Any], field: str, problem: str
) -> None:
    with pytest.raises(ScenarioError) as info:
        base.with_params(**changes)
    assert info.value.field == field
    assert problem in info.value.problem
    assert info.value.source == "base.yaml"


# -------------------------------------------------------------------- geometry, motion


def test_box_corners_and_kinds() -> None:
    box = Box(center=(1.0, 2.0), size=(2.0, 1.0))
    assert box.corners() == ((0.0, 1.5), (2.0, 1.5), (2.0, 2.5), (0.0, 2.5))
    assert box.kind == "box"
    assert Cylinder(center=(0.0, 0.0), radius=1.0).kind == "cylinder"
    rotated = Box(center=(0.0, 0.0), size=(2.0, 1.0), yaw=math.pi / 2).corners()
    assert rotated[0] == pytest.approx((0.5, -1.0))
    assert rotated[1] == pytest.approx((0.5, 1.0))
    corners = Box(center=(3.0, 4.0), size=(3.0, 0.5), yaw=2.5).corners()
    area2 = sum(
        a[0] * b[1] - b[0] * a[1] for a, b in zip(corners, corners[1:] + corners[:1], strict=True)
    )
    assert area2 / 2 == pytest.approx(3.0 * 0.5)  # counter-clockwise: positive area


L_PATH = ((0.0, 0.0), (2.0, 0.0), (2.0, 1.0))


@pytest.mark.parametrize(
    ("t", "expected"),
    [
        (-1.0, (0, 0)),
        (0.0, (0, 0)),
        (1.0, (1, 0)),
        (2.0, (2, 0)),
        (2.5, (2, 0.5)),
        (3.0, (2, 1)),
        (4.0, (2, 1)),
        (100.0, (2, 1)),
    ],
)
def test_path_motion_stops_at_end(t: float, expected: tuple[float, float]) -> None:
    motion = PathMotion(path=L_PATH, speed=1.0, loop=False)
    assert motion.length == pytest.approx(3.0)
    assert motion.position_at(t) == pytest.approx(expected)


@pytest.mark.parametrize(
    ("t", "expected"),
    [
        (-2.0, (0, 0)),
        (0.0, (0, 0)),
        (1.0, (1, 0)),
        (2.5, (2, 0.5)),
        (3.0, (2, 1)),  # turns around at the end...
        (3.5, (2, 0.5)),
        (4.0, (2, 0)),
        (5.0, (1, 0)),
        (6.0, (0, 0)),  # ...and at the start
        (7.0, (1, 0)),
        (6.0 * 1000 + 2.5, (2, 0.5)),
    ],
)
def test_path_motion_ping_pong(t: float, expected: tuple[float, float]) -> None:
    motion = PathMotion(path=L_PATH, speed=1.0, loop=True)
    assert motion.position_at(t) == pytest.approx(expected)


def test_path_motion_speed_scales_time() -> None:
    motion = PathMotion(path=((0.0, 0.0), (4.0, 0.0)), speed=0.5, loop=True)
    assert motion.length == 4.0
    assert motion.position_at(2.0) == pytest.approx((1.0, 0.0))
    assert motion.position_at(10.0) == pytest.approx((3.0, 0.0))  # 5 m: 1 m back from the end
    still = PathMotion(path=((1.0, 1.0), (1.0, 1.0)), speed=1.0, loop=True)
    assert still.position_at(5.0) == (1.0, 1.0)


def test_moving_obstacle_shape_at() -> None:
    motion = PathMotion(path=((1.0, 3.0), (9.0, 3.0)), speed=0.5, loop=True)
    disc = MovingObstacle(shape=Cylinder(center=(1.0, 3.0), radius=0.3), motion=motion)
    assert disc.shape_at(0.0) == disc.shape
    moved = disc.shape_at(4.0)
    assert isinstance(moved, Cylinder)
    assert moved.center == pytest.approx((3.0, 3.0))
    assert moved.radius == 0.3
    assert disc.shape_at(16.0).center == pytest.approx((9.0, 3.0))
    assert disc.shape_at(20.0).center == pytest.approx((7.0, 3.0))
    assert disc.shape.center == (1.0, 3.0)  # the original is untouched

    box = MovingObstacle(
        shape=Box(center=(1.0, 3.0), size=(0.5, 0.2), yaw=0.7),
        motion=dataclasses.replace(motion, loop=False),
    )
    later = box.shape_at(100.0)
    assert later == Box(center=(9.0, 3.0), size=(0.5, 0.2), yaw=0.7)


def test_loaded_moving_obstacle_starts_at_path_start() -> None:
    s = load_scenario(EXAMPLE_DIR / "dynamic.yaml")
    mover = s.moving_obstacles[0]  # (7, 5.5) -> (7, 9) and back at 0.3 m/s
    assert mover.shape_at(0.0) == mover.shape
    assert mover.shape_at(3.5 / 0.3).center == pytest.approx((7.0, 9.0))
    assert mover.shape_at(7.0 / 0.3).center == pytest.approx((7.0, 5.5))


#: Where docs/SCENARIO.md's own section starts: the contract's text is all before it.
EXTENSIONS_MARK = "\n---\n\n## Our extensions\n"


def test_docs_scenario_format_is_the_contract() -> None:
    """docs/SCENARIO.md is the contract's text, for readers of a clone without ../shared,
    then (after a rule) the section "Our extensions"."""
    ours = Path(__file__).resolve().parents[1] / "docs" / "SCENARIO.md"
    text = ours.read_text(encoding="utf-8")
    assert text.startswith("# Scenario file format (v1)")
    assert text.count(EXTENSIONS_MARK) == 1 and "`world.origin`" in text.split(EXTENSIONS_MARK)[1]
    contract = Path(__file__).resolve().parents[2] / "shared" / "SCENARIO.md"
    if not contract.exists():
        pytest.skip("no ../shared/SCENARIO.md beside the repository to compare with")
    assert text.split(EXTENSIONS_MARK)[0] == contract.read_text(encoding="utf-8")
