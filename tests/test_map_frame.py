"""The ROS round trip: a map_server map keeps its map frame (``world.origin``), cases
and results in map coordinates (``--frame map``), paths written as ``nav_msgs/Path``
YAML or CSV, ``--case -2,...`` parsed as a value, ``run --knowledge``, and
``import-map --inflation`` (``tuning.inflation``)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import RESULT_FIELDS

from apf_mujoco import cli
from apf_mujoco.cli.import_map import imported_scenario_data, write_imported_scenario
from apf_mujoco.cli.map_frame import select_cases
from apf_mujoco.cli.parsing import UsageError, join_dash_values
from apf_mujoco.maps import MapImportError, import_map
from apf_mujoco.maps.ros_path import path_message, path_yaws, read_path, write_path
from apf_mujoco.planning.frames import from_frame, to_frame
from apf_mujoco.planning.scenario import (
    ScenarioError,
    World,
    load_scenario,
    scenario_from_dict,
    scenario_with_case,
)

ORIGIN = (-10.0, -5.0)
#: A 4 x 3 m map of 5 cm cells: a wall up from the bottom border, a gap above it.
IMAGE = np.full((60, 80), 254, dtype=np.uint8)
IMAGE[20:60, 38:42] = 0
#: Start and goal either side of the wall, in the map frame (world (0.5, 0.5), (3.5, 0.5)).
MAP_CASE = "-9.5,-4.5,-6.5,-4.5"


def write_ros_map(folder: Path, origin=(*ORIGIN, 0.0), resolution: float = 0.05) -> Path:
    rows, cols = IMAGE.shape
    (folder / "m.pgm").write_bytes(f"P5\n{cols} {rows}\n255\n".encode() + IMAGE.tobytes())
    yml = folder / "m.yaml"
    yml.write_text(
        f"image: m.pgm\nresolution: {resolution}\norigin: {list(origin)}\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    return yml


def run(argv, capsys):
    code = cli.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def usage_error(argv, capsys) -> str:
    code, _, err = run(argv, capsys)
    assert code == 2 and err.count("\n") == 1 and err.startswith("error: "), err
    assert "Traceback" not in err
    return err


BASE = {
    "format": 1,
    "name": "o",
    "world": {"size": [4.0, 3.0], "origin": list(ORIGIN)},
    "cases": [{"name": "a", "start": [0.5, 0.5], "goal": [3.5, 2.5]}],
}


# ------------------------------------------------------------------ the format


def test_world_origin_is_loaded_carried_and_defaults_to_zero(tmp_path):
    scn = scenario_from_dict(BASE)
    assert scn.origin == ORIGIN and scn.world == World((4.0, 3.0), ORIGIN)
    assert scn.world.to_map((0.5, 0.5)) == (-9.5, -4.5)
    assert scn.world.to_world((-9.5, -4.5)) == (0.5, 0.5)
    plain = scenario_from_dict({**BASE, "world": {"size": [4.0, 3.0]}})
    assert plain.origin == (0.0, 0.0)
    (tmp_path / "s.json").write_text(json.dumps(BASE))
    assert load_scenario(tmp_path / "s.json").origin == ORIGIN


@pytest.mark.parametrize(
    "bad", [[1.0], [1.0, 2.0, 3.0], "here", [1.0, "x"], [math.nan, 0.0], [True, 0.0], None]
)
def test_a_bad_world_origin_is_one_error_naming_it(bad):
    with pytest.raises(ScenarioError, match=r"^<data>: world\.origin: must be a list of two"):
        scenario_from_dict({**BASE, "world": {"size": [4.0, 3.0], "origin": bad}})
    with pytest.raises(ScenarioError, match=r"world\.origins: unknown key"):
        scenario_from_dict({**BASE, "world": {"size": [4.0, 3.0], "origins": [0, 0]}})


def test_frames_shift_by_the_origin_and_back():
    scn = scenario_from_dict(BASE)
    path = np.array([[0.5, 0.5], [2.0, 2.75], [3.5, 2.5]])
    in_map = to_frame(path, scn, "map")
    assert np.array_equal(in_map, path + ORIGIN)
    assert np.allclose(from_frame(in_map, scn, "map"), path)
    assert np.array_equal(to_frame(path, scn, "world"), path)
    assert to_frame([], scn).shape == (0, 2)
    with pytest.raises(ValueError, match="frame: must be one of world, map"):
        to_frame(path, scn, "odom")


def test_with_knowledge_and_an_added_case_are_checked():
    scn = scenario_from_dict(BASE)
    assert scn.with_knowledge("unknown").cases[0].knowledge == "unknown"
    with pytest.raises(ScenarioError, match="knowledge: must be one of known, partial, unknown"):
        scn.with_knowledge("some")
    more, case = scenario_with_case(scn, "b", (1.0, 1.0), (3.0, 1.0), knowledge="partial")
    assert more.cases[-1] == case and case.knowledge == "partial" and case.time_limit == 120.0
    with pytest.raises(ScenarioError, match=r"q\.goal: outside the world"):
        scenario_with_case(scn, "b", (1.0, 1.0), (5.0, 1.0), field="q")
    with pytest.raises(ScenarioError, match=r"case\.name: the scenario has a case 'a'"):
        scenario_with_case(scn, "a", (1.0, 1.0), (3.0, 1.0))


# ------------------------------------------------------------------ path files


def test_path_yaws_look_along_the_path():
    pts = [[0, 0], [1, 0], [1, 0], [1, 1], [0, 1]]
    assert np.allclose(path_yaws(pts), [0, math.pi / 2, math.pi / 2, math.pi, math.pi])
    assert path_yaws([[2, 3]]).tolist() == [0.0] and path_yaws([[1, 1], [1, 1]]).tolist() == [0, 0]


def test_nav_msgs_path_yaml_and_csv_round_trip(tmp_path):
    pts = np.array([[-9.5, -4.5], [-8.35, -2.65], [-7.65, -2.65], [-6.5, -4.5]])
    msg = path_message(pts, "map")
    assert msg["header"]["frame_id"] == "map" and len(msg["poses"]) == 4
    pose = msg["poses"][1]
    assert pose["header"]["frame_id"] == "map"
    assert pose["pose"]["position"] == {"x": -8.35, "y": -2.65, "z": 0.0}
    q = pose["pose"]["orientation"]
    assert q["x"] == q["y"] == 0.0 and q["z"] ** 2 + q["w"] ** 2 == pytest.approx(1.0)
    assert 2 * math.atan2(q["z"], q["w"]) == pytest.approx(0.0)  # along +x to the next
    for name in ("p.yaml", "p.csv"):
        write_path(tmp_path / name, pts, "map")
        back = read_path(tmp_path / name)
        assert np.array_equal(back.points, pts)
        turn = (back.yaws - path_yaws(pts) + math.pi) % (2 * math.pi) - math.pi
        assert np.allclose(turn, 0.0)
    assert read_path(tmp_path / "p.yaml").frame_id == "map"
    assert yaml.safe_load((tmp_path / "p.yaml").read_text()) == msg
    assert (tmp_path / "p.csv").read_text().splitlines()[0] == "x,y,yaw"
    (tmp_path / "bad.csv").write_text("a,b\n1,2\n")
    with pytest.raises(MapImportError, match="header row must be x,y or x,y,yaw"):
        read_path(tmp_path / "bad.csv")


# --------------------------------------------------------------- the import


def test_ros_import_records_the_origin_and_takes_map_cases(tmp_path):
    yml = write_ros_map(tmp_path)
    res = import_map(yml, cases=[(-9.5, -4.5, -6.5, -4.5)], frame="map", inflation=0.1)
    scn = res.scenario
    assert res.origin == ORIGIN and scn.origin == ORIGIN
    assert scn.cases[0].start == pytest.approx((0.5, 0.5))
    assert scn.cases[0].goal == pytest.approx((3.5, 0.5))
    assert scn.tuning.inflation == 0.1
    assert "recorded as world.origin [-10, -5]" in res.summary()
    data = imported_scenario_data(res)
    assert data["world"]["origin"] == list(ORIGIN) and data["tuning"] == {"inflation": 0.1}
    for name in ("s.yaml", "s.json"):
        loaded = load_scenario(write_imported_scenario(res, tmp_path / name))
        assert loaded.origin == ORIGIN and loaded.tuning.inflation == 0.1
        assert loaded.cases == scn.cases and loaded.obstacles == scn.obstacles
    # the same case in world coordinates
    same = import_map(yml, cases=[(0.5, 0.5, 3.5, 0.5)])
    assert same.scenario.cases[0].start == pytest.approx(scn.cases[0].start)
    with pytest.raises(MapImportError, match=r"the goal \(-5, -4.5\) is outside the world, "):
        import_map(yml, cases=[(-9.5, -4.5, -5.0, -4.5)], frame="map")


def test_a_rotated_or_rescaled_map_frame_is_not_recorded_and_map_cases_are_refused(tmp_path):
    rotated = write_ros_map(tmp_path, origin=(*ORIGIN, 0.3))
    res = import_map(rotated, random_cases=1)
    assert res.origin is None and res.scenario.origin == (0.0, 0.0)
    assert "world.origin" not in imported_scenario_data(res)["world"]
    assert "world.origin not written: the ROS origin is rotated (yaw 0.3 rad)" in res.summary()
    assert "world.origin not written" in res.header()
    with pytest.raises(MapImportError, match=r"map frame \(frame 'map'\): the ROS origin is"):
        import_map(rotated, cases=[(-9.5, -4.5, -6.5, -4.5)], frame="map")
    plain = write_ros_map(tmp_path)
    res = import_map(plain, cell_size=0.1, random_cases=1)
    assert res.origin is None and "scale the world" in res.summary()
    assert "(-10 + 0.5 u, -5 + 0.5 v)" in res.header()  # 0.1 m world cells, 0.05 m map
    with pytest.raises(MapImportError, match="scale the world against the map frame"):
        import_map(plain, cell_size=0.1, cases=[(-9.5, -4.5, -6.5, -4.5)], frame="map")


# ------------------------------------------------------------------ the CLI


def test_dash_values_of_case_are_values():
    argv = ["plan", "s", "--case", "-2,-0.5,2,0.5", "--case", "c1", "--", "--case", "-1,0"]
    assert join_dash_values(argv) == [
        "plan", "s", "--case=-2,-0.5,2,0.5", "--case", "c1", "--", "--case", "-1,0",
    ]  # fmt: skip
    args = cli.build_parser().parse_args(["plan", "s", "--case", "-.5,-0.5,2,0.5"])
    assert args.case == ["-.5,-0.5,2,0.5"]
    args = cli.build_parser().parse_args(["import-map", "m.yaml", "--out", "o.yaml",
                                          "--case", "-2,-0.5,2,0.5"])  # fmt: skip
    assert args.case == [(-2.0, -0.5, 2.0, 0.5)]


def test_import_plan_in_the_map_frame_and_write_the_path(tmp_path, capsys):
    """The README's round trip: a map_server map with origin [-10, -5, 0] imported with
    a case in map coordinates; planned in the map frame it is the world-frame plan
    shifted by the origin, and the Path YAML written holds that path."""
    yml, scn_file = write_ros_map(tmp_path), tmp_path / "s.yaml"
    argv = ["import-map", yml, "--out", scn_file, "--case", MAP_CASE, "--frame", "map"]
    code, out, _ = run([*argv, "--inflation", "0.05"], capsys)
    assert code == 0 and "world.origin [-10, -5]" in out
    assert load_scenario(scn_file).tuning.inflation == 0.05
    world_json, map_json = tmp_path / "w.json", tmp_path / "m.json"
    code, _, _ = run(["plan", scn_file, "--json", world_json], capsys)
    assert code == 0
    plan_yaml = tmp_path / "plan.yaml"
    code, out, _ = run(
        ["plan", scn_file, "--frame", "map", "--json", map_json, "--path-out", plan_yaml], capsys
    )
    assert code == 0 and f"path written to {plan_yaml} (frame map)" in out
    (w,), (m,) = json.loads(world_json.read_text()), json.loads(map_json.read_text())
    assert m.keys() >= RESULT_FIELDS and m["frame"] == "map" and w["frame"] == "world"
    assert m["origin"] == list(ORIGIN) and m["start"] == pytest.approx([-9.5, -4.5])
    assert m["goal"] == pytest.approx([-6.5, -4.5]) and w["goal"] == pytest.approx([3.5, 0.5])
    assert m["success"] and m["path_length"] == pytest.approx(w["path_length"])
    assert np.allclose(np.array(m["path"]), np.array(w["path"]) + ORIGIN, atol=1e-9)
    assert np.allclose(m["apf_path"], np.array(w["apf_path"]) + ORIGIN, atol=1e-9)
    back = read_path(plan_yaml)
    assert back.frame_id == "map" and np.array_equal(back.points, np.array(m["path"]))
    assert yaml.safe_load(plan_yaml.read_text())["header"]["frame_id"] == "map"
    # the same start and goal given on the command line, in the map frame
    code, _, _ = run(
        ["plan", scn_file, "--frame", "map", "--case", MAP_CASE, "--case", "case-1",
         "--json", map_json, "--path-out", tmp_path / "p_{case}.csv"], capsys,
    )  # fmt: skip
    assert code == 0
    rows = json.loads(map_json.read_text())
    assert [r["case"] for r in rows] == ["query-1", "case-1"]
    assert np.allclose(rows[0]["path"], rows[1]["path"], atol=1e-9)
    for r in rows:
        csv = read_path(tmp_path / f"p_{r['case']}.csv")
        assert np.array_equal(csv.points, np.array(r["path"]))


def test_bad_frame_case_and_path_options_are_one_line_errors(tmp_path, capsys):
    yml, scn_file = write_ros_map(tmp_path), tmp_path / "s.yaml"
    assert run(["import-map", yml, "--out", scn_file, "--random-cases", "1"], capsys)[0] == 0
    plan = ["plan", scn_file]
    err = usage_error([*plan, "--case", "-9.9,-4.5,-6.5,-4.5", "--frame", "map"], capsys)
    assert "--case -9.9,-4.5,-6.5,-4.5.start: closer than robot.radius" in err
    assert "the world is [-10, -6] x [-5, -2] in the map frame" in err
    assert "neither a case name nor" in usage_error([*plan, "--case", "1,2,3"], capsys)
    assert "no case named 'nope'" in usage_error([*plan, "--case", "nope"], capsys)
    assert "unsupported extension '.txt'" in usage_error([*plan, "--path-out", "p.txt"], capsys)
    assert "names a folder" in usage_error([*plan, "--path-out", f"{tmp_path}/"], capsys)
    assert "--path-out: empty path" in usage_error([*plan, "--path-out", ""], capsys)
    assert "invalid choice: 'odom'" in usage_error([*plan, "--frame", "odom"], capsys)
    err = usage_error(
        [*plan, "--path-out", tmp_path / "p.csv", "--json", tmp_path / "p.csv"], capsys
    )
    assert "p.csv" in err
    im = ["import-map", yml, "--out", tmp_path / "t.yaml"]
    assert "--inflation: expected a number of metres in [0, 5], got '-1'" in usage_error(
        [*im, "--inflation", "-1"], capsys
    )
    assert "--inflation: expected a number of metres in [0, 5], got '1e3'" in usage_error(
        [*im, "--inflation", "1e3"], capsys
    )
    assert "outside the 4 x 3 m world" in usage_error([*im, "--case", MAP_CASE], capsys)
    rotated = write_ros_map(tmp_path, origin=(0.0, 0.0, 0.5))
    err = usage_error(["import-map", rotated, "--out", tmp_path / "r.yaml", "--case",
                       "0.5,0.5,3.5,0.5", "--frame", "map"], capsys)  # fmt: skip
    assert "the ROS origin is rotated" in err
    assert not (tmp_path / "t.yaml").exists() and not (tmp_path / "r.yaml").exists()


def test_select_cases_overrides_the_knowledge_of_the_cases_selected():
    scn = scenario_from_dict(
        {**BASE, "cases": [*BASE["cases"], {"name": "b", "start": [1, 1], "goal": [3, 1]}]}
    )
    out, cases = select_cases(scn, ["b"], knowledge="partial")
    assert [c.knowledge for c in out.cases] == ["known", "partial"] and cases == (out.cases[1],)
    out, cases = select_cases(scn, None, knowledge="unknown")
    assert {c.knowledge for c in cases} == {"unknown"}
    out, cases = select_cases(scn, ["-9,-4,-7,-4"], "map")
    assert cases[0].name == "query-1" and cases[0].start == (1.0, 1.0)
    with pytest.raises(UsageError):
        select_cases(scn, ["1,2"])


def test_run_with_knowledge_override_in_the_map_frame_reaches_the_goal(tmp_path, capsys):
    yml, scn_file = write_ros_map(tmp_path), tmp_path / "s.yaml"
    argv = ["import-map", yml, "--out", scn_file, "--case", MAP_CASE, "--frame", "map"]
    assert run(argv, capsys)[0] == 0
    assert load_scenario(scn_file).cases[0].knowledge == "known"
    out_json, out_csv = tmp_path / "r.json", tmp_path / "r.csv"
    code, out, _ = run(
        ["run", scn_file, "--case", MAP_CASE, "--frame", "map", "--knowledge", "unknown",
         "--json", out_json, "--path-out", out_csv, "--no-progress"], capsys,
    )  # fmt: skip
    assert code == 0, out
    (r,) = json.loads(out_json.read_text())
    assert r["case"] == "query-1" and r["knowledge"] == "unknown" and r["n_plans"] > 1
    assert r["success"] and not r["collided"] and r["frame"] == "map"
    assert np.hypot(*(np.array(r["path"][-1]) - [-6.5, -4.5])) < 0.3
    assert r["path"][0] == pytest.approx([-9.5, -4.5], abs=0.05)
    assert np.array_equal(read_path(out_csv).points, np.array(r["path"]))
