"""The loader's upper bounds (our extension of SCENARIO.md) and the bad inputs that
once escaped as tracebacks, hangs or unnamed errors: each is one ScenarioError
naming the file and the field, and the largest valid input still loads."""

from __future__ import annotations

import copy
import json
import os
import random
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import yaml
from conftest import EXAMPLE_DIR, contract_files

from apf_mujoco.planning import scenario as sc
from apf_mujoco.planning.scenario import (
    MAX_CASES,
    MAX_FILE_BYTES,
    MAX_MOVING_OBSTACLES,
    MAX_NAME_LENGTH,
    MAX_OBSTACLES,
    MAX_PATH_POINTS,
    MAX_RAYS,
    MAX_YAML_ITEMS,
    MAX_YAML_NESTING,
    Box,
    Cylinder,
    Scenario,
    ScenarioError,
    Tuning,
    TuningError,
    load_scenario,
    safe_yaml,
    scenario_from_dict,
    validate,
)


def doc(**changes: Any) -> dict[str, Any]:
    """A small valid scenario (10 m x 10 m, one case) with top-level ``changes``."""
    base: dict[str, Any] = {
        "format": 1,
        "name": "limits",
        "world": {"size": [10.0, 10.0]},
        "cases": [{"name": "c", "start": [1.0, 1.0], "goal": [9.0, 9.0]}],
    }
    base.update(changes)
    return base


def rejects(data: object, field: str, problem: str = "") -> ScenarioError:
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(data, "lim.yaml")
    err = info.value
    assert err.field == field, str(err)
    assert problem in err.problem, str(err)
    assert str(err).startswith(f"lim.yaml: {field}: ")
    assert len(str(err).splitlines()) == 1 and len(str(err)) < 400
    return err


def _far_discs(n: int) -> list[dict[str, Any]]:
    """``n`` small cylinders in the world's middle band, away from (1, 1) and (9, 9)."""
    return [
        {"type": "cylinder", "center": [3.0 + 4.0 * (i % 100) / 100, 5.0], "radius": 0.01}
        for i in range(n)
    ]


# ----------------------------------------------------------------------- the numbers


def test_world_side_at_most_10_km() -> None:
    big = doc(world={"size": [10_000.0, 10_000.0]})
    assert scenario_from_dict(big).world_size == (10_000.0, 10_000.0)
    err = rejects(doc(world={"size": [1.0e7, 1.0e7]}), "world.size", "at most 10000 m")
    assert "1e+07" in err.problem


def test_step_count_around_the_world_is_bounded() -> None:
    # 10 m x 10 m: perimeter 40 m; 4 000 000 steps of 1e-5 m is the limit
    assert scenario_from_dict(doc(params={"step": 1e-5})).params.step == 1e-5
    err = rejects(doc(params={"step": 1e-7}), "params.step", "too small for this world")
    assert "4000000" in err.problem
    rejects(doc(world={"size": [20.0, 20.0]}, params={"step": 1e-7}), "params.step")


def test_plan_budget_is_bounded() -> None:
    fine = doc(params={"step": 1e-5}, tuning={"budget_perimeters": 25})
    assert scenario_from_dict(fine).tuning.budget_perimeters == 25.0
    rejects(
        doc(params={"step": 1e-5}, tuning={"budget_perimeters": 26}),
        "tuning.budget_perimeters",
        "at most 100000000",
    )
    rejects(
        doc(params={"step": 1e-5}, tuning={"replan_budget_perimeters": 30}),
        "tuning.replan_budget_perimeters",
    )


def test_with_params_keeps_the_step_bound() -> None:
    scn = scenario_from_dict(doc(), "lim.yaml")
    assert scn.with_params(step=0.05).params.step == 0.05
    with pytest.raises(ScenarioError) as info:
        scn.with_params(step=1e-9)
    assert info.value.field == "params.step"
    with pytest.raises(ScenarioError) as info:
        scn.with_params(k=1e9)
    assert info.value.field == "params.k"


@pytest.mark.parametrize(("rays", "ok"), [(4, True), (MAX_RAYS, True), (MAX_RAYS + 1, False)])
def test_rays_bounded(rays: int, ok: bool) -> None:
    data = doc(sensing={"rays": rays})
    if ok:
        assert scenario_from_dict(data).sensing.rays == rays
    else:
        rejects(data, "sensing.rays", f"<= {MAX_RAYS}")


def test_a_billion_rays_is_rejected() -> None:
    rejects(doc(sensing={"rays": 1_000_000_000}), "sensing.rays", "must be an integer <= 3600")


def test_robot_radius_bounded() -> None:
    world = {"size": [1000.0, 1000.0]}
    case = [{"name": "c", "start": [200.0, 200.0], "goal": [800.0, 800.0]}]
    assert scenario_from_dict(doc(world=world, cases=case, robot={"radius": 100})).robot.radius
    rejects(doc(world=world, cases=case, robot={"radius": 100.5}), "robot.radius", "at most 100")


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        (
            {"obstacles": [{"type": "cylinder", "center": [5e6, 5], "radius": 1}]},
            "obstacles[0].center",
        ),
        (
            {"obstacles": [{"type": "cylinder", "center": [5, 5], "radius": 2e6}]},
            "obstacles[0].radius",
        ),
        ({"obstacles": [{"type": "box", "center": [5, 5], "size": [1, 2e6]}]}, "obstacles[0].size"),
        ({"robot": {"max_speed": 1e7}}, "robot.max_speed"),
        ({"params": {"k": 1e7}}, "params.k"),
        ({"sensing": {"range": 1e300}}, "sensing.range"),
        (
            {
                "moving_obstacles": [
                    {"type": "cylinder", "radius": 0.1, "path": [[5, 5], [5, 6]], "speed": 1e9}
                ]
            },
            "moving_obstacles[0].speed",
        ),
        (
            {
                "moving_obstacles": [
                    {"type": "cylinder", "radius": 0.1, "path": [[5, 5], [-1e300, 6]], "speed": 1}
                ]
            },
            "moving_obstacles[0].path[1]",
        ),
    ],
)
def test_other_numbers_at_most_a_million(changes: dict[str, Any], field: str) -> None:
    rejects(doc(**changes), field, "at most")


def test_time_limit_at_most_an_hour() -> None:
    case = {"name": "c", "start": [1.0, 1.0], "goal": [9.0, 9.0], "time_limit": 3600}
    assert scenario_from_dict(doc(cases=[case])).cases[0].time_limit == 3600.0
    rejects(doc(cases=[{**case, "time_limit": 1e12}]), "cases[0].time_limit", "at most 3600 s")


def test_tuning_values_are_bounded() -> None:
    assert Tuning(contour_max_steps=10**6, oscillation_window=10**6).contour_max_steps == 10**6
    with pytest.raises(TuningError, match=r"^tuning\.contour_max_steps: must be an integer <="):
        Tuning(contour_max_steps=10**12)
    with pytest.raises(TuningError, match=r"^tuning\.narrower_walls: must be an integer <= 16"):
        Tuning(narrower_walls=17)
    with pytest.raises(TuningError, match=r"^tuning\.avoid_radius: must be a finite number"):
        Tuning(avoid_radius=10**400)  # too large for a float: not an OverflowError
    with pytest.raises(TuningError, match=r"^tuning\.stall_steps: .*integer of about 401 digits"):
        Tuning(stall_steps=-(10**400))
    rejects(doc(tuning={"contour_max_steps": 10**12}), "tuning.contour_max_steps", "<=")


# ------------------------------------------------------------------------ the counts


def test_the_most_obstacles_load_and_one_more_is_rejected() -> None:
    scn = scenario_from_dict(doc(obstacles=_far_discs(MAX_OBSTACLES)))
    assert len(scn.obstacles) == MAX_OBSTACLES
    err = rejects(doc(obstacles=_far_discs(MAX_OBSTACLES + 1)), "obstacles", "too many obstacles")
    assert f"at most {MAX_OBSTACLES}" in err.problem


def test_moving_obstacle_and_case_counts_are_bounded() -> None:
    mover = {"type": "cylinder", "radius": 0.01, "path": [[5, 5], [5, 6]], "speed": 1}
    assert len(
        scenario_from_dict(doc(moving_obstacles=[mover] * MAX_MOVING_OBSTACLES)).moving_obstacles
    )
    rejects(
        doc(moving_obstacles=[mover] * (MAX_MOVING_OBSTACLES + 1)), "moving_obstacles", "too many"
    )
    cases = [{"name": f"c{i}", "start": [1, 1], "goal": [9, 9]} for i in range(MAX_CASES + 1)]
    assert len(scenario_from_dict(doc(cases=cases[:MAX_CASES])).cases) == MAX_CASES
    rejects(doc(cases=cases), "cases", f"too many cases: {MAX_CASES + 1}")


def test_path_points_are_bounded() -> None:
    path = [[5.0, 5.0 + i / MAX_PATH_POINTS] for i in range(MAX_PATH_POINTS + 1)]
    mover = {"type": "cylinder", "radius": 0.01, "speed": 1}
    ok = doc(moving_obstacles=[{**mover, "path": path[:MAX_PATH_POINTS]}])
    assert len(scenario_from_dict(ok).moving_obstacles[0].motion.path) == MAX_PATH_POINTS
    rejects(doc(moving_obstacles=[{**mover, "path": path}]), "moving_obstacles[0].path", "points")
    target = [[9.0, 9.0 - i / MAX_PATH_POINTS] for i in range(MAX_PATH_POINTS + 1)]
    case = {"name": "c", "start": [1, 1], "goal": [9, 9], "target_motion": {"speed": 1}}
    case["target_motion"]["path"] = target
    rejects(doc(cases=[case]), "cases[0].target_motion.path", "too many points")


def test_the_largest_scenario_checks_every_case_against_every_obstacle() -> None:
    """10 000 obstacles x 1000 cases: narrowed down with numpy, still exact."""
    obstacles = _far_discs(MAX_OBSTACLES)
    cases = [{"name": f"c{i}", "start": [1, 1], "goal": [9, 9]} for i in range(MAX_CASES)]
    assert len(scenario_from_dict(doc(obstacles=obstacles, cases=cases)).cases) == MAX_CASES
    cases[-1] = {"name": "last", "start": [1, 1], "goal": [3.0 + 4.0 * 0.37, 5.0]}
    err = rejects(doc(obstacles=obstacles, cases=cases), f"cases[{MAX_CASES - 1}].goal")
    # the first of the obstacles 0.04 m apart within reach, not the one under the goal
    assert err.problem == "closer than robot.radius (0.2 m) to obstacles[32] (0.19 m)"


def test_vectorised_clearance_reports_what_the_plain_loop_reports() -> None:
    """With many obstacles the numpy pre-filter must not change which obstacle is named."""
    rng = random.Random(7)
    shapes: list[Box | Cylinder] = []
    for _ in range(150):
        center = (rng.uniform(0, 10), rng.uniform(0, 10))
        if rng.random() < 0.5:
            shapes.append(Cylinder(center, rng.uniform(0.05, 0.6)))
        else:
            size = (rng.uniform(0.05, 1.0), rng.uniform(0.05, 1.0))
            shapes.append(Box(center, size, rng.uniform(-4, 4)))
    checker = validate._Checker("v")
    fast = validate._Shapes(shapes, [])
    assert fast._arrays is not None
    slow = validate._Shapes(shapes[:1], [])
    slow.shapes, slow.labels, slow._arrays = fast.shapes, fast.labels, None
    robot = sc.Robot(radius=0.2)
    seen: set[bool] = set()
    for _ in range(400):
        p = (rng.uniform(0.2, 9.8), rng.uniform(0.2, 9.8))
        outcomes = []
        for shapes_view in (fast, slow):
            try:
                checker.clearance(p, "p", (10.0, 10.0), robot, shapes_view)
                outcomes.append(None)
            except ScenarioError as err:
                outcomes.append(str(err))
        assert outcomes[0] == outcomes[1]
        seen.add(outcomes[0] is None)
    assert seen == {True, False}  # both accepted and rejected points were compared


# ------------------------------------------------- moving obstacles at t = 0, names


MOVER = {"type": "cylinder", "radius": 0.5, "path": [[9.0, 9.0], [5.0, 5.0]], "speed": 0.1}


def test_goal_inside_a_moving_obstacle_at_t0_names_it() -> None:
    err = rejects(doc(moving_obstacles=[MOVER]), "cases[0].goal", "inside moving obstacle")
    assert "moving_obstacles[0]" in err.problem and "t = 0" in err.problem


def test_start_near_a_moving_box_at_t0_is_rejected() -> None:
    box = {"type": "box", "size": [0.4, 0.4], "path": [[1.0, 1.3], [1.0, 4.0]], "speed": 1.0}
    other = {**MOVER, "path": [[5.0, 5.0], [6.0, 6.0]]}
    err = rejects(doc(moving_obstacles=[other, box]), "cases[0].start", "closer than robot.radius")
    assert "moving_obstacles[1] at t = 0" in err.problem


def test_static_obstacles_are_reported_before_moving_ones() -> None:
    static = [{"type": "cylinder", "center": [9.0, 9.0], "radius": 0.3}]
    err = rejects(doc(obstacles=static, moving_obstacles=[MOVER]), "cases[0].goal")
    assert err.problem == "inside obstacle obstacles[0]"


def test_a_moving_obstacle_that_reaches_the_goal_later_is_fine() -> None:
    later = {**MOVER, "path": [[5.0, 5.0], [9.0, 9.0]]}
    scn = scenario_from_dict(doc(moving_obstacles=[later]))
    assert scn.moving_obstacles[0].shape_at(1e3).center == (9.0, 9.0)


@pytest.mark.parametrize(
    "bad",
    ["a\x00b", "line\nbreak", "tab\there", "cr\r", "\x1b[31m", "a\u2028b", "\ud800", "del\x7f"],
)
@pytest.mark.parametrize("where", ["scenario", "case"])
def test_control_characters_in_names_are_rejected(bad: str, where: str) -> None:
    if where == "scenario":
        data, field = doc(name=bad), "name"
    else:
        data, field = doc(cases=[{"name": bad, "start": [1, 1], "goal": [9, 9]}]), "cases[0].name"
    rejects(data, field, "must not contain control characters")


@pytest.mark.parametrize(
    "name", ["vids/../{case}", "with space", "ünïcödé", "名前", "a" * MAX_NAME_LENGTH, "*"]
)
def test_any_short_printable_name_is_kept(name: str) -> None:
    """Names are substituted into paths later, sanitised there: the loader keeps them."""
    data = doc(name=name, cases=[{"name": name, "start": [1, 1], "goal": [9, 9]}])
    scn = scenario_from_dict(data)
    assert scn.name == name and scn.cases[0].name == name


def test_overlong_names_are_rejected() -> None:
    rejects(doc(name="a" * (MAX_NAME_LENGTH + 1)), "name", f"at most {MAX_NAME_LENGTH}")


# ---------------------------------------------- describing values without building them


def _dag(levels: int) -> list[Any]:
    value: list[Any] = ["x"] * 9
    for _ in range(levels):
        value = [value] * 9
    return value


def test_an_alias_bomb_in_python_is_described_in_bounded_time() -> None:
    """9**40 leaves shared: repr would never finish; the message is built lazily."""
    err = rejects(doc(name=_dag(40)), "name", "must be a string, got list [[[[")
    assert err.problem.endswith("...")
    rejects(doc(world={"size": _dag(40)}), "world.size", "two finite numbers > 0")


def test_recursive_and_huge_values_are_described_briefly() -> None:
    loop: list[Any] = []
    loop.append(loop)
    rejects(doc(name=loop), "name", "must be a string")
    rejects(doc(world={"size": [10**5000, 1]}), "world.size", "two finite numbers")
    rejects(doc(format=10**5000), "format", "integer of about 5001 digits")
    rejects(doc(obstacles=[{"type": "x" * 10**7}]), "obstacles[0].type", "'box' or 'cylinder'")
    rejects(doc(sensing={"rays": -(10**5000)}), "sensing.rays", ">= 4")


def test_odd_keys_are_named_on_one_line() -> None:
    err = rejects(doc(world={"size": [10, 10], "a\nb": 1}), "world.'a\\nb'", "unknown key")
    assert "\n" not in str(err)
    long_key = "k" * 10**6
    err = rejects(doc(robot={long_key: 1}), f"robot.'{'k' * 56}...", "unknown key")
    rejects(doc(params={(1, 2): 1}), "params.(1, 2)", "unknown key")
    rejects(doc(params={10**5000: 1}), "params.<integer of about 5001 digits>", "unknown key")


# ---------------------------------------------------------------------------- files


def _write(tmp_path: Path, text: str | bytes, name: str = "f.yaml") -> Path:
    path = tmp_path / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8")
    return path


def file_rejects(path: Path, field: str, problem: str) -> ScenarioError:
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    err = info.value
    assert (err.source, err.field) == (str(path), field), str(err)
    assert problem in err.problem, str(err)
    assert len(str(err).splitlines()) == 1 and len(str(err)) < 600
    return err


VALID = (
    "format: 1\nname: n\nworld: {size: [10, 10]}\ncases: [{name: c, start: [1, 1], goal: [9, 9]}]\n"
)


def test_nul_byte_is_one_line_with_line_and_column(tmp_path: Path) -> None:
    path = _write(tmp_path, "format: 1\nname: a\x00b\n")
    err = file_rejects(path, "", "YAML syntax error at line 2, column 8: character U+0000")
    assert "control character" in err.problem


def test_escaped_control_characters_reach_the_name_check(tmp_path: Path) -> None:
    path = _write(tmp_path, VALID.replace("name: n", 'name: "a\\0b"'))
    file_rejects(path, "name", "control characters")
    data = yaml.safe_load(VALID)
    data["cases"][0]["name"] = "c\n"
    file_rejects(_write(tmp_path, json.dumps(data), "f.json"), "cases[0].name", "control")
    raw = json.dumps(data).replace("c\\n", "c\n")  # a raw newline inside a JSON string
    file_rejects(_write(tmp_path, raw, "g.json"), "", "JSON syntax error at line 1, column")


def test_file_larger_than_the_cap_is_not_read(tmp_path: Path) -> None:
    path = tmp_path / "big.yaml"
    with path.open("wb") as f:
        f.write(b"format: 1\n")
        f.truncate(MAX_FILE_BYTES + 1)  # sparse: nothing to write
    err = file_rejects(path, "", f"file too large: {MAX_FILE_BYTES + 1} bytes")
    assert "16 MiB" in err.problem and str(path) in str(err)


def test_unknown_top_level_key_is_rejected_before_its_value(tmp_path: Path) -> None:
    text = "format: 1\njunk: [" + "1, " * 200_000 + "1]\n"
    file_rejects(_write(tmp_path, text), "junk", "unknown key (allowed: format, name, world")


def test_merge_keys_still_work_at_the_top_level(tmp_path: Path) -> None:
    text = "<<: {format: 1, name: merged}\nworld: {size: [10, 10]}\n"
    text += "cases: [{name: c, start: [1, 1], goal: [9, 9]}]\n"
    assert load_scenario(_write(tmp_path, text)).name == "merged"


def test_long_lists_deep_nesting_and_recursive_aliases(tmp_path: Path) -> None:
    long = VALID + "obstacles: [" + ", ".join(["1"] * (MAX_YAML_ITEMS + 1)) + "]\n"
    file_rejects(_write(tmp_path, long), "obstacles", f"more than {MAX_YAML_ITEMS}")
    deep = VALID.replace("name: n", "name: " + "[" * (MAX_YAML_NESTING + 5))
    file_rejects(
        _write(tmp_path, deep), f"name{'[0]' * (MAX_YAML_NESTING - 1)}", "nested too deeply"
    )
    loop = VALID.replace("name: n", "name: &a [1, *a]")
    file_rejects(_write(tmp_path, loop), "name[1]", "recursive alias")


def test_alias_bomb_file(tmp_path: Path) -> None:
    levels = ["&a0 [x, x, x, x, x, x, x, x, x]"]
    levels += [f"&a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]" for i in range(1, 10)]
    text = VALID.replace("name: n", "name: [" + ", ".join(levels) + "]")
    err = file_rejects(_write(tmp_path, text), "name[5][6]", "expands the document beyond")
    assert "alias *a4 at line 2" in err.problem


def test_a_few_aliases_still_load(tmp_path: Path) -> None:
    text = (
        "format: 1\nname: n\nworld: {size: &s [10, 10]}\n"
        "obstacles: [{type: box, center: [5, 5], size: &b [1, 1]}, "
        "{type: box, center: [3, 7], size: *b}]\n"
        "cases: [{name: c, start: &p [1, 1], goal: [9, 9]}, {name: d, start: *p, goal: [9, 1]}]\n"
    )
    scn = load_scenario(_write(tmp_path, text))
    assert scn.obstacles[1].size == (1.0, 1.0) and scn.cases[1].start == (1.0, 1.0)


def test_windows_line_ends_load_the_same(tmp_path: Path) -> None:
    unix = load_scenario(_write(tmp_path, VALID, "u.yaml"))
    dos = load_scenario(_write(tmp_path, VALID.replace("\n", "\r\n").encode(), "d.yaml"))
    assert (unix.name, unix.cases) == (dos.name, dos.cases)
    bad = _write(tmp_path, b"format: 1\r\nname: [\r\n", "e.yaml")
    file_rejects(bad, "", "YAML syntax error at line 3")


# ------------------------------------------------------------- the C loader, the same


def _seed_texts() -> list[tuple[str, str]]:
    files = sorted(EXAMPLE_DIR.glob("*.yaml")) + [
        p for p in contract_files() if p.suffix != ".json"
    ]
    texts = [(p.name, p.read_text(encoding="utf-8")) for p in files]
    texts.append(
        ("exponents", "params: {a: 1e3, b: -2.5E-05, c: 1000, d: 0x1F, e: .inf, f: ~, g: yes}")
    )
    texts.append(("merge", "world: &x {a: 1}\nrobot: {<<: *x, b: 2}\ncases: [*x, *x]\n"))
    texts.append(("json", json.dumps({"format": 1, "name": [1e-05, True, None, "s"]})))
    return texts


@pytest.mark.parametrize(("name", "text"), _seed_texts(), ids=[n for n, _ in _seed_texts()])
def test_c_and_python_loaders_read_the_same_data(name: str, text: str) -> None:
    ours = safe_yaml._parse_yaml(text, name)
    pure = safe_yaml._parse_yaml(text, name, safe_yaml._PyStrictLoader)
    assert ours == pure
    assert pure == yaml.load(text, Loader=safe_yaml._PyStrictLoader)


def test_the_c_loader_is_used_when_there_is_one() -> None:
    if yaml.__with_libyaml__:
        assert issubclass(safe_yaml._StrictLoader, yaml.CSafeLoader)
    assert issubclass(safe_yaml._StrictLoader, safe_yaml._StrictConstruction)


@pytest.mark.parametrize("loader", ["c", "python"])
def test_duplicate_keys_are_rejected_by_both_loaders(loader: str) -> None:
    cls = safe_yaml._StrictLoader if loader == "c" else safe_yaml._PyStrictLoader
    with pytest.raises(yaml.constructor.ConstructorError, match="found duplicate key 'size'"):
        safe_yaml._parse_yaml("world: {size: [1, 1], size: [2, 2]}\n", "d.yaml", cls)


def test_packaged_examples_are_valid_scenarios() -> None:
    for path in sorted(EXAMPLE_DIR.glob("*.yaml")):
        assert isinstance(load_scenario(path), Scenario)


def test_rejected_copy_of_an_example_still_names_the_field(tmp_path: Path) -> None:
    data = yaml.safe_load((EXAMPLE_DIR / "paper_like.yaml").read_text(encoding="utf-8"))
    data = copy.deepcopy(data)
    data["sensing"] = {"rays": 10**9}
    file_rejects(_write(tmp_path, json.dumps(data), "p.json"), "sensing.rays", "<= 3600")


@pytest.mark.parametrize(
    ("value", "problem"),
    [
        ("!!timestamp x", "cannot parse timestamp 'x': not a valid timestamp"),
        ("!!bool maybe", "cannot parse bool 'maybe': not a valid bool"),
        ('!!float ""', "cannot parse float '': not a valid float"),
        ("!!int 0b", "cannot parse int '0b': invalid literal"),
    ],
)
def test_explicit_tags_with_bad_values_are_yaml_errors(
    tmp_path: Path, value: str, problem: str
) -> None:
    """PyYAML's constructors raise AttributeError/KeyError/... on these: one error."""
    err = file_rejects(_write(tmp_path, f"format: {value}\n"), "", "YAML error at line 1, column 9")
    assert problem in err.problem


@pytest.mark.parametrize(
    ("name", "problem"),
    [
        ("a\x00b.yaml", "not a valid file name (it contains a NUL)"),
        ("x" * 5000, "cannot read file: File name too long"),
        ("new\nline.yaml", "file not found"),
    ],
)
def test_odd_file_names_are_one_line_errors(tmp_path: Path, name: str, problem: str) -> None:
    source = str(tmp_path / name)
    with pytest.raises(ScenarioError) as info:
        load_scenario(source)
    assert info.value.source == source
    assert problem in info.value.problem
    assert len(str(info.value).splitlines()) == 1


# ------------------------------------------------------- review: integers, bidi, FIFOs


BIDI_CONTROLS = [
    "\u200e",
    "\u200f",
    *map(chr, range(0x202A, 0x202F)),
    *map(chr, range(0x2066, 0x206A)),
]


@pytest.mark.parametrize("bad", BIDI_CONTROLS, ids=lambda c: f"U+{ord(c):04X}")
@pytest.mark.parametrize("where", ["scenario", "case"])
def test_bidi_controls_in_names_are_rejected(bad: str, where: str) -> None:
    """U+202E shows 'evil\u202egpj.exe' as 'evilexe.jpg': a name never holds one."""
    name = f"evil{bad}gpj.exe"
    if where == "scenario":
        data, field = doc(name=name), "name"
    else:
        data, field = doc(cases=[{"name": name, "start": [1, 1], "goal": [9, 9]}]), "cases[0].name"
    err = rejects(data, field, f"must not contain control characters, got U+{ord(bad):04X}")
    assert "bidirectional" in err.problem


@pytest.mark.parametrize("suffix", [".yaml", ".json"])
def test_an_integer_beyond_pythons_digit_limit_is_named_without_pythons_advice(
    tmp_path: Path, suffix: str
) -> None:
    """Python refuses more than 4300 digits with advice for programmers; the error
    names the field (YAML) and never passes the advice on."""
    big = "1" * 5000
    if suffix == ".yaml":
        text = f"{VALID}sensing: {{rays: {big}}}\n"
    else:
        text = json.dumps(doc(sensing={"rays": 12345})).replace("12345", big)
    err = file_rejects(_write(tmp_path, text, f"r{suffix}"), "", "cannot parse")
    assert "set_int_max_str_digits" not in str(err)
    assert "an integer of 5000 digits" in err.problem
    if suffix == ".yaml":
        assert "line 5, column 17: cannot parse sensing.rays" in err.problem


def test_a_huge_integer_key_or_tagged_value_is_named(tmp_path: Path) -> None:
    big = "9" * 5000
    err = file_rejects(_write(tmp_path, f"{VALID}params: {{{big}: 1}}\n"), "", "a key of params")
    assert "set_int_max_str_digits" not in str(err)
    err = file_rejects(_write(tmp_path, f'format: !!int "{big}"\n'), "", "cannot parse format")
    assert "set_int_max_str_digits" not in str(err)
    # a string of digits is not an integer: the usual check names the field
    file_rejects(_write(tmp_path, f'format: "{big}"\n{VALID[10:]}'), "format", "")


def test_a_scenario_that_is_not_a_regular_file_is_refused(tmp_path: Path) -> None:
    """A FIFO is refused at once (reading it would block until killed)."""
    fifo = tmp_path / "fifo.yaml"
    os.mkfifo(fifo)
    done = subprocess.run(  # first in a child: a hang fails here, not the whole run
        [sys.executable, "-m", "apf_mujoco", "plan", "fifo.yaml"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 2
    assert done.stderr == "error: fifo.yaml: not a regular file\n"
    file_rejects(fifo, "", "not a regular file")
    if os.path.exists("/dev/zero"):  # a device would be read to the size limit
        file_rejects(Path("/dev/zero"), "", "not a regular file")
