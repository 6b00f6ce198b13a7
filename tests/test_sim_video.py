"""Offscreen rendering under OSMesa to MP4 (issue: videos and figures)."""

from __future__ import annotations

import imageio.v2 as imageio
import numpy as np
import pytest

from apf_mujoco.planning.scenario import scenario_from_dict
from apf_mujoco.sim.render import APF_RGBA, RS_RGBA, EpisodeRenderer, record_episode
from apf_mujoco.sim.scene import build_scene

# A small world: the robot drives 4 m to the right past one box, quickly.
SMALL = {
    "format": 1,
    "name": "video",
    "world": {"size": [8.0, 6.0]},
    "obstacles": [{"type": "box", "center": [4.0, 2.0], "size": [0.6, 1.6]}],
    "cases": [{"name": "right", "start": [1.5, 3.0], "goal": [6.5, 3.0], "time_limit": 20.0}],
}


def _frames(path):
    reader = imageio.get_reader(str(path))
    try:
        frames = [np.asarray(f) for f in reader]
    finally:
        reader.close()
    return frames


def _robot_pixel(frame: np.ndarray) -> np.ndarray:
    """Centroid of the robot disc's purple pixels (rgba 0.6 0.15 0.8 in omni_base.xml)."""
    f = frame.astype(int)
    mask = (f[..., 0] > 150) & (f[..., 2] > 200) & (f[..., 1] < 130)
    ys, xs = np.nonzero(mask)
    assert len(xs) > 5, "robot not visible"
    return np.array([xs.mean(), ys.mean()])


@pytest.fixture(scope="module")
def video(tmp_path_factory):
    scn = scenario_from_dict(SMALL, "small.yaml")
    path = tmp_path_factory.mktemp("video") / "right.mp4"
    res = record_episode(scn, scn.cases[0], path, width=320, height=240, fps=10, progress=False)
    return scn, res, path


def test_mp4_decodes_with_expected_frame_count_and_size(video):
    _, res, path = video
    assert res.success
    frames = _frames(path)
    # one frame at t=0 and one every 1/10 s of simulated time
    assert len(frames) == int(np.floor(res.sim_time_s * 10 + 1e-6)) + 1
    assert frames[0].shape == (240, 320, 3)
    assert not list(path.parent.glob(".*"))  # the temp file was renamed


def test_frames_change_and_the_robot_moves_the_way_it_drives(video):
    _, res, path = video
    frames = _frames(path)
    changed = np.abs(frames[-1].astype(int) - frames[0].astype(int)).max(axis=-1) > 40
    assert changed.mean() > 0.002  # the robot and the growing target trail
    p0, p1 = _robot_pixel(frames[0]), _robot_pixel(frames[-1])
    drove = np.asarray(res.path[-1]) - np.asarray(res.path[0])
    assert drove[0] > 4.0
    assert p1[0] - p0[0] > 0.3 * 320 * drove[0] / 8.0  # moved right in the image (x)


def test_overlay_colours_appear_on_the_planned_path():
    scn = scenario_from_dict(SMALL, "small.yaml")
    scene = build_scene(scn, scn.cases[0])
    path = np.array([[1.5, 3.0], [6.5, 3.0]])
    apf = np.array([[1.5, 1.0], [6.5, 1.0]])
    with EpisodeRenderer(scene, width=320, height=240) as r:
        bare = r.render().astype(int)
        r.set_plan(path, apf)
        frame = r.render().astype(int)

    def is_red(img):
        return (img[..., 0] > 200) & (img[..., 1] < 90) & (img[..., 2] < 90)

    def is_blue(img):
        return (img[..., 2] > 200) & (img[..., 0] < 110) & (img[..., 2] - img[..., 1] > 60)

    assert RS_RGBA[0] > 0.8 and APF_RGBA[2] > 0.8  # the colours the masks look for
    red, blue = is_red(frame), is_blue(frame)
    assert red.sum() > 50 and blue.sum() > 50
    assert is_red(bare).sum() < 5 and is_blue(bare).sum() < 5
    # red pixels lie on the image row of y = 3 m, blue ones on y = 1 m (lower)
    ry, by = np.nonzero(red)[0].mean(), np.nonzero(blue)[0].mean()
    assert by > ry + 20


def test_bad_render_settings_are_clear_errors():
    scn = scenario_from_dict(SMALL, "small.yaml")
    scene = build_scene(scn, scn.cases[0])
    with pytest.raises(ValueError, match="camera must be one of"):
        EpisodeRenderer(scene, camera="side")
    with pytest.raises(ValueError, match="outside 16x16"):
        EpisodeRenderer(scene, width=4000, height=3000)


def test_missing_offscreen_gl_is_one_clear_error(tmp_path):
    """With no usable GL backend the CLI says what to install, writes nothing, exits 2."""
    import os
    import subprocess
    import sys

    from conftest import scenario_path

    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env["MUJOCO_GL"] = "glfw"  # a windowing backend, unusable without a display
    env.pop("PYOPENGL_PLATFORM", None)
    video = tmp_path / "v.mp4"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "apf_mujoco",
            "run",
            str(scenario_path("traps")),
            "--case",
            "vertex",
            "--video",
            str(video),
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    assert proc.returncode == 2
    err = proc.stderr.strip()
    assert "libosmesa6" in err and "MUJOCO_GL=osmesa" in err
    assert "Traceback" not in err and len(err.splitlines()) == 1
    assert not video.exists() and not list(tmp_path.iterdir())
