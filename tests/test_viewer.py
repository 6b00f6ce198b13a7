"""``apf-mujoco run --viewer``: the live viewer, without and with a display.

No test opens a real window: without a display the command must stop with
exit 2 before any simulation; with one, ``mujoco.viewer.launch_passive`` is
replaced by a fake handle (is_running, sync, lock, close and a real
``mujoco.MjvScene`` as ``user_scn``), and the episode must run to its end
with the plan drawn into that scene.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading

import mujoco
import mujoco.viewer
import numpy as np
import pytest
import yaml

from apf_mujoco import cli
from apf_mujoco.planning.scenario import scenario_from_dict
from apf_mujoco.sim import render, viewer
from apf_mujoco.sim.scene import build_scene
from apf_mujoco.sim.viewer import LiveViewer, ViewerError, display_problem

SMALL = {
    "format": 1,
    "name": "viewer",
    "world": {"size": [8.0, 6.0]},
    "obstacles": [{"type": "box", "center": [4.0, 2.0], "size": [0.6, 1.6]}],
    "cases": [{"name": "right", "start": [1.5, 3.0], "goal": [6.5, 3.0], "time_limit": 20.0}],
}


@pytest.fixture()
def small_file(tmp_path):
    path = tmp_path / "small.yaml"
    path.write_text(yaml.safe_dump(SMALL))
    return path


class FakeHandle:
    """What LiveViewer uses of mujoco.viewer.Handle, recording what it is given."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, close_after: int | None):
        self.model, self.data = model, data
        self.user_scn = mujoco.MjvScene(model, maxgeom=2000)
        self.cam = mujoco.MjvCamera()
        self.opt = mujoco.MjvOption()
        self.syncs = 0
        self.close_after = close_after
        self.closed = False
        self.times: list[float] = []
        self.rgba_at_sync: list[np.ndarray] = []
        self._lock = threading.Lock()

    def is_running(self) -> bool:
        return not self.closed and (self.close_after is None or self.syncs < self.close_after)

    def lock(self):
        return self._lock

    def sync(self, state_only: bool = False) -> None:
        self.syncs += 1
        self.times.append(float(self.data.time))
        n = self.user_scn.ngeom
        self.rgba_at_sync.append(np.array([self.user_scn.geoms[i].rgba for i in range(n)]))

    def set_texts(self, texts) -> None:
        self.texts = texts

    def close(self) -> None:
        self.closed = True


@pytest.fixture()
def fake_viewer(monkeypatch):
    """launch_passive replaced by a FakeHandle factory; a display is pretended (and
    the GLFW probe, which would find no X server here, skipped)."""
    monkeypatch.setenv("DISPLAY", ":0")
    monkeypatch.setattr(viewer, "probe_window", lambda errors: None)
    handles: list[FakeHandle] = []
    options: dict = {"close_after": None}

    def launch_passive(model, data, **kwargs):
        h = FakeHandle(model, data, options["close_after"])
        handles.append(h)
        return h

    monkeypatch.setattr(mujoco.viewer, "launch_passive", launch_passive)
    return handles, options


def _has(rgba: np.ndarray, colour) -> bool:
    return bool(np.any(np.all(np.isclose(rgba, np.asarray(colour, np.float32)), axis=1)))


# ------------------------------------------------------------------ no display


def test_display_problem_reads_the_environment():
    assert "--video" in display_problem({}, "linux")
    assert "DISPLAY" in display_problem({"DISPLAY": ""}, "linux")
    assert display_problem({"DISPLAY": ":0"}, "linux") is None
    assert display_problem({"WAYLAND_DISPLAY": "wayland-0"}, "linux") is None
    assert display_problem({}, "win32") is None  # Windows always has a desktop


def test_no_display_exits_2_naming_video_before_anything_is_loaded(small_file):
    """One line naming --video, no traceback, MuJoCo never imported, no simulation."""
    code = (
        "import json, sys\n"
        "from apf_mujoco import cli\n"
        "def tripwire(*a, **k):\n"
        "    raise SystemExit('simulation started')\n"
        "cli.run.drive_cases = tripwire\n"
        f"status = cli.main(['run', {str(small_file)!r}, '--viewer'])\n"
        "print(json.dumps({'status': status, 'mujoco': 'mujoco' in sys.modules}))\n"
    )
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120
    )
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out == {"status": 2, "mujoco": False}, proc.stderr
    err = proc.stderr.strip()
    assert "Traceback" not in err and len(err.splitlines()) == 1, err
    assert err.startswith("error: --viewer needs a display") and "--video" in err


def test_viewer_with_video_is_refused(small_file, capsys, monkeypatch):
    monkeypatch.setenv("DISPLAY", ":0")
    argv = ["run", str(small_file), "--viewer", "--video", str(small_file.with_suffix(".mp4"))]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "cannot be used together" in err


def test_a_window_that_cannot_open_exits_2_before_the_episode(small_file, capsys, monkeypatch):
    monkeypatch.setenv("DISPLAY", ":0")
    monkeypatch.setattr(viewer, "probe_window", lambda errors: None)

    def no_window(model, data, **kwargs):
        raise RuntimeError("could not create window")

    def tripwire(*args, **kwargs):
        raise AssertionError("the episode started")

    monkeypatch.setattr(mujoco.viewer, "launch_passive", no_window)
    monkeypatch.setattr("apf_mujoco.sim.episode.run_episode", tripwire)
    assert cli.main(["run", str(small_file), "--viewer"]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert "could not create window" in err and "--video" in err


def test_real_launch_on_a_display_that_does_not_exist(monkeypatch):
    """GLFW cannot start (MuJoCo's viewer would end the process with exit 1): one
    ViewerError naming --video, nothing printed."""
    monkeypatch.setenv("DISPLAY", ":4321")  # no X server there
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    scn = scenario_from_dict(SMALL, "small.yaml")
    scene = build_scene(scn, scn.cases[0])
    with pytest.raises(ViewerError, match=r"cannot start GLFW \(GLFW error .*:4321.*--video"):
        LiveViewer(scene, launch_timeout=30)


# ---------------------------------------------------------------- with a display


def test_viewer_runs_the_episode_and_draws_the_plan(small_file, fake_viewer, tmp_path, capsys):
    handles, _ = fake_viewer
    out = tmp_path / "r.json"
    argv = ["run", str(small_file), "--viewer", "--viewer-speed", "0", "--json", str(out)]
    assert cli.main(argv) == 0, capsys.readouterr().err
    (row,) = json.loads(out.read_text())
    assert row["success"]
    (h,) = handles
    assert h.closed
    # synced every 1/30 simulated second (--fps), from t = 0 to the end
    assert abs(h.syncs - row["sim_time_s"] * 30) <= 2
    assert h.times[0] == 0.0 and h.times[-1] == pytest.approx(row["sim_time_s"], abs=1e-6)
    # the overlays are in the viewer's scene: RS path, APF points, target, robot marker
    last = h.rgba_at_sync[-1]
    for colour in (render.RS_RGBA, render.APF_RGBA, render.TARGET_RGBA, render.ROBOT_RGBA):
        assert _has(last, colour), colour
    assert _has(last, render.DRIVEN_RGBA)  # the robot has moved
    assert len(last) > 10
    # the window's corners: case, planner, time and speed; the legend in words
    (_, _, labels, values), (_, _, legend, colours) = h.texts
    assert labels.split("\n") == ["case", "planner", "world", "time", "speed"]
    assert values.split("\n")[:3] == ["right", "improved-apf-rs", "known"]
    assert values.split("\n")[3] == f"{row['sim_time_s']:.1f} s"
    assert "planned path (RS)" in legend and "red" in colours.split("\n")
    # the camera looks down at the world's centre; MuJoCo's own rays are off
    assert h.cam.lookat[0] == pytest.approx(4.0) and h.cam.elevation == -90.0
    assert h.opt.flags[mujoco.mjtVisFlag.mjVIS_RANGEFINDER] == 0


def test_real_time_pacing_and_a_window_closed_early(fake_viewer):
    """At speed 2 the viewer waits sim_time / 2 in all; closing the window leaves
    the episode running to its end, unseen."""
    from apf_mujoco.sim.episode import run_episode

    handles, options = fake_viewer
    scn = scenario_from_dict(SMALL, "small.yaml")
    case = scn.cases[0]
    wall = [0.0]
    slept = []

    def sleep(s: float) -> None:
        slept.append(s)
        wall[0] += s

    scene = build_scene(scn, case)
    with LiveViewer(scene, speed=2.0, hold=0.5, clock=lambda: wall[0], sleep=sleep) as live:
        res = run_episode(scn, case, scene=scene, observer=live)
    assert res.success
    assert sum(slept) == pytest.approx(res.sim_time_s / 2.0 + 0.5, abs=0.05)
    assert slept[-1] == 0.5  # the final state held on screen

    options["close_after"] = 5
    scene = build_scene(scn, case)
    with LiveViewer(scene, speed=0.0) as live:
        res2 = run_episode(scn, case, scene=scene, observer=live)
    assert res2.success and res2.sim_time_s == pytest.approx(res.sim_time_s)
    assert handles[-1].syncs == 5 and live.frames == 5


def test_viewer_speed_must_be_a_number_at_least_0(small_file, capsys):
    assert cli.main(["run", str(small_file), "--viewer", "--viewer-speed", "-1"]) == 2
    assert "--viewer-speed: expected a finite number >= 0" in capsys.readouterr().err
