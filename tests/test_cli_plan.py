"""`apf-mujoco plan`: output, JSON contract and exit codes (SCENARIO.md)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
import yaml
from conftest import RESULT_FIELDS, scenario_path

from apf_mujoco.cli import main
from apf_mujoco.planning.scenario import load_scenario


def test_plan_writes_results_json_and_exits_0(tmp_path, capsys):
    scenario = load_scenario(scenario_path("paper_like"))
    out = tmp_path / "sub" / "r.json"
    code = main(
        [
            "plan",
            str(scenario_path("paper_like")),
            "--case",
            "c1",
            "--case",
            "c3",
            "--json",
            str(out),
        ]
    )
    assert code == 0
    text = capsys.readouterr().out
    assert "c1" in text and "c3" in text and "2/2 cases" in text
    assert "plan ms" in text and "prep ms" in text  # the map's preparation apart
    rows = json.loads(out.read_text())
    assert [r["case"] for r in rows] == ["c1", "c3"]
    for r in rows:
        assert r.keys() >= RESULT_FIELDS
        assert isinstance(r["prepare_ms"], float) and r["prepare_ms"] >= 0.0
        assert r["success"] is True and r["collided"] is False and r["reason"] == ""
        assert r["path"][0] == pytest.approx(list(scenario.case(r["case"]).start))
        assert r["path_length"] > 0
    assert not list(out.parent.glob(".*"))  # no temporary file left behind


def test_plan_exit_1_when_a_case_fails(tmp_path):
    out = tmp_path / "r.json"
    code = main(
        [
            "plan",
            str(scenario_path("traps")),
            "--planner",
            "apf",
            "--case",
            "u-trap",
            "--json",
            str(out),
        ]
    )
    assert code == 1
    (row,) = json.loads(out.read_text())
    assert row["success"] is False and row["reason"] in {"local_minimum", "oscillation"}


def test_unreachable_exit_1(capsys):
    assert main(["plan", str(scenario_path("unreachable"))]) == 1
    assert "unreachable" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["plan", "missing.yaml"], "missing.yaml"),
        (["plan", "{scn}", "--case", "nope"], "no case named 'nope'"),
        (["plan", "{scn}", "--planner", "astar"], "--planner"),
        (["plan", "{scn}", "--json", "/proc/forbidden/r.json"], "--json"),
        (["plan", "{scn}", "--json", "{tmp}"], "has no file extension"),
        (["plan", "{scn}", "--json", "{tmp}/d.json"], "is a directory"),
        (["plan"], "scenario"),
        (["frobnicate"], "invalid choice"),
    ],
)
def test_bad_input_exit_2_one_clear_message(argv, needle, tmp_path, capsys):
    (tmp_path / "d.json").mkdir()
    argv = [a.format(scn=scenario_path("traps"), tmp=tmp_path) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert needle in err
    assert "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


def test_bad_scenario_file_names_the_field(tmp_path, capsys):
    data = yaml.safe_load(scenario_path("traps").read_text())
    data["cases"][0]["goal"] = data["obstacles"][0]["center"]  # a goal inside obstacle 0
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(data))
    assert main(["plan", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "bad.yaml" in err and "cases[0].goal" in err and "obstacles[0]" in err


def test_console_entry_point_runs_as_module():
    proc = subprocess.run(
        [sys.executable, "-m", "apf_mujoco", "plan", "nothing.yaml"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr and "nothing.yaml" in proc.stderr


def test_run_drives_in_mujoco_and_writes_results(tmp_path, capsys):
    out = tmp_path / "run.json"
    code = main(["run", str(scenario_path("traps")), "--case", "vertex", "--json", str(out)])
    assert code == 0
    (row,) = json.loads(out.read_text())
    assert row.keys() >= RESULT_FIELDS
    assert row["success"] is True and row["collided"] is False
    assert row["sim_time_s"] > 0 and row["path_length"] > 8.0
    # a static known case is planned once: no replanning figures
    assert row["replan_ms"] == {"median": None, "p95": None, "max": None}
    assert row["prepare_ms"] >= 0.0
    assert "1/1 cases reached the target" in capsys.readouterr().out


def test_run_unreachable_exit_1(tmp_path):
    out = tmp_path / "run.json"
    assert main(["run", str(scenario_path("unreachable")), "--json", str(out)]) == 1
    (row,) = json.loads(out.read_text())
    assert row["success"] is False and row["reason"] == "unreachable"


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["run", "{scn}", "--video", "/proc/nope/v.mp4"], "--video"),
        (["run", "{scn}", "--width", "0"], "--width"),
        (["run", "{scn}", "--camera", "side"], "--camera"),
        (
            ["run", "{scn}", "--planner", "bidirectional-apf-rs", "--case", "u-trap-unknown"],
            "cannot replan",
        ),
    ],
)
def test_run_bad_input_exit_2(argv, needle, capsys):
    argv = [a.format(scn=scenario_path("traps")) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
