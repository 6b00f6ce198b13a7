"""Progress on stderr: plain lines every few seconds when it is not a terminal, a
tqdm bar when it is; an episode's total is its expected length."""

from __future__ import annotations

import io
import json
import re
from types import SimpleNamespace

import numpy as np
import pytest
import yaml

from apf_mujoco import cli
from apf_mujoco.planning.geometry import polyline_length
from apf_mujoco.planning.scenario import scenario_from_dict
from apf_mujoco.sim import progress
from apf_mujoco.sim.episode import run_episode
from apf_mujoco.sim.progress import EpisodeProgress, Progress, expected_duration

SMALL = {
    "format": 1,
    "name": "progress",
    "world": {"size": [8.0, 6.0]},
    "robot": {"radius": 0.2, "max_speed": 0.8},
    "obstacles": [{"type": "box", "center": [4.0, 2.0], "size": [0.6, 1.6]}],
    "cases": [{"name": "right", "start": [1.5, 3.0], "goal": [6.5, 3.0], "time_limit": 30.0}],
}
LINE = re.compile(r"^(\S+): (\d+\.\d)/(\d+\.\d) sim s \((\d+)%\), (\d+) s elapsed$")


class Clock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_plain_lines_every_few_seconds_when_not_a_terminal():
    clock, out = Clock(), io.StringIO()
    p = Progress("ep", 20.0, "sim s", stream=out, interval=5.0, spec=".1f", clock=clock)
    for i in range(61):  # 30 s of wall clock, half a second per update
        p.update_to(i * 0.25)
        clock.now += 0.5
    p.close()
    lines = out.getvalue().splitlines()
    assert len(lines) == 6  # at 5, 10, ..., 30 s
    assert "\r" not in out.getvalue()  # no bar redraws in a log
    parsed = [LINE.match(line) for line in lines]
    assert all(parsed), lines
    assert [int(m.group(5)) for m in parsed] == [5, 10, 15, 20, 25, 30]
    assert parsed[0].group(2) == "2.5" and parsed[0].group(3) == "20.0"


def test_a_short_run_writes_nothing_and_a_long_one_grows_the_total():
    clock, out = Clock(), io.StringIO()
    p = Progress("ep", 4.0, "sim s", stream=out, spec=".1f", clock=clock)
    p.update_to(3.0)
    assert out.getvalue() == ""  # less than the interval: nothing
    p.update_to(6.0)
    assert p.total == 6.0  # longer than expected
    clock.now += progress.PLAIN_INTERVAL
    p.update_to(7.0)
    assert "7.0/7.0 sim s (100%)" in out.getvalue()
    off = io.StringIO()
    q = Progress("ep", 4.0, "sim s", enabled=False, stream=off, interval=0.0)
    q.update_to(10.0)
    assert off.getvalue() == "" and not q.active


def test_expected_duration_is_the_path_length_over_the_speed():
    path = np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 4.0]])
    assert expected_duration(path, 0.5) == pytest.approx(14.0)
    assert expected_duration(path, 0.5, time_limit=10.0) == 10.0
    assert expected_duration(path[:1], 1.0) > 0  # a moment, never zero


def test_episode_progress_total_is_the_expected_length():
    scn = scenario_from_dict(SMALL, "small.yaml")
    case = scn.cases[0]
    out = io.StringIO()
    ep = EpisodeProgress("right", stream=out, interval=0.0, time_limit=case.time_limit)
    res = run_episode(scn, case, observer=ep)
    ep.close()
    assert res.success
    expected = polyline_length(np.asarray(res.planned_path)) / 0.8
    assert ep.expected == pytest.approx(expected)
    assert ep.total == pytest.approx(max(expected, res.sim_time_s), abs=0.1)  # grown if longer
    assert expected < case.time_limit / 4  # not the time limit
    assert res.sim_time_s == pytest.approx(expected, rel=0.25)  # a useful estimate
    lines = out.getvalue().splitlines()
    assert len(lines) > 10 and all(LINE.match(line) for line in lines), lines[:3]
    totals = {float(LINE.match(line).group(3)) for line in lines}
    assert min(totals) == pytest.approx(expected, abs=0.05)


def test_episode_progress_on_a_terminal_is_a_bar_with_the_expected_total():
    out = Terminal()
    ep = EpisodeProgress("right", stream=out, time_limit=60.0)
    scene = SimpleNamespace(time=0.0, max_speed=2.0)
    plan = SimpleNamespace(path=np.array([[0.0, 0.0], [10.0, 0.0]]))
    for t in np.arange(0.0, 4.0, 0.05):
        scene.time = float(t)
        ep(scene, plan)
    bar = ep.progress._bar
    assert bar is not None and bar.total == pytest.approx(5.0)
    ep.close()
    assert "5.0 sim s" in out.getvalue() and "\r" in out.getvalue()


def test_run_shows_progress_lines_on_a_non_terminal_stderr(tmp_path, capsys, monkeypatch):
    path = tmp_path / "small.yaml"
    path.write_text(yaml.safe_dump(SMALL))
    monkeypatch.setattr(progress, "PLAIN_INTERVAL", 0.0)  # a line at every update
    out = tmp_path / "r.json"
    assert cli.main(["run", str(path), "--json", str(out)]) == 0
    err = capsys.readouterr().err.splitlines()
    (row,) = json.loads(out.read_text())
    expected = polyline_length(np.asarray(row["planned_path"])) / 0.8
    matches = [LINE.match(line) for line in err]
    assert err and all(matches), err[:3]
    assert float(matches[0].group(3)) == pytest.approx(expected, abs=0.05)
    assert float(matches[-1].group(2)) == pytest.approx(row["sim_time_s"], abs=0.11)
    assert cli.main(["run", str(path), "--no-progress"]) == 0
    assert capsys.readouterr().err == ""
