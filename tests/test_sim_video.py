"""Offscreen rendering under OSMesa to MP4 (issue: videos and figures)."""

from __future__ import annotations

import subprocess
import sys

import mujoco
import numpy as np
import pytest

from apf_mujoco.output import OutputError
from apf_mujoco.planning.scenario import scenario_from_dict
from apf_mujoco.sim.render import (
    APF_RGBA,
    RS_RGBA,
    EpisodeRenderer,
    VideoWriter,
    record_episode,
)
from apf_mujoco.sim.scene import OFFSCREEN_SIZE, WALL_THICKNESS, build_scene

imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")  # the video extra

# A small world: the robot drives 4 m to the right past one box, quickly.
SMALL = {
    "format": 1,
    "name": "video",
    "world": {"size": [8.0, 6.0]},
    "obstacles": [{"type": "box", "center": [4.0, 2.0], "size": [0.6, 1.6]}],
    "cases": [{"name": "right", "start": [1.5, 3.0], "goal": [6.5, 3.0], "time_limit": 20.0}],
}


def _frames(path):
    reader = imageio_ffmpeg.read_frames(str(path))
    try:
        meta = next(reader)
        w, h = meta["size"]
        frames = [np.frombuffer(f, np.uint8).reshape(h, w, 3) for f in reader]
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
    with pytest.raises(
        ValueError, match=r"width 5000 is not an even number of pixels in 16\.\.4096"
    ):
        EpisodeRenderer(scene, width=5000, height=3000)
    with pytest.raises(ValueError, match="height 241 is not an even number"):
        EpisodeRenderer(scene, width=320, height=241)


def test_frames_larger_than_the_default_offscreen_buffer():
    """The offscreen framebuffer grows to the requested frame size."""
    scn = scenario_from_dict(SMALL, "small.yaml")
    scene = build_scene(scn, scn.cases[0])
    w, h = OFFSCREEN_SIZE[0] + 320, OFFSCREEN_SIZE[1] + 240
    with EpisodeRenderer(scene, width=w, height=h) as r:
        frame = r.render()
    assert frame.shape == (h, w, 3)
    assert scene.model.vis.global_.offwidth >= w and scene.model.vis.global_.offheight >= h
    assert frame.std() > 5  # a picture, not a blank buffer


@pytest.mark.parametrize(("width", "height"), [(240, 320), (640, 480), (640, 160)])
def test_top_down_camera_shows_the_whole_world_at_any_aspect(width, height):
    scn = scenario_from_dict(SMALL, "small.yaml")
    scene = build_scene(scn, scn.cases[0])
    with EpisodeRenderer(scene, width=width, height=height):
        cam = mujoco.mj_name2id(scene.model, mujoco.mjtObj.mjOBJ_CAMERA, "top_down")
        visible_h = float(scene.model.cam_fovy[cam])  # orthographic: metres
    visible_w = visible_h * width / height
    world_w, world_h = scn.world_size
    assert visible_w >= world_w + 2 * WALL_THICKNESS
    assert visible_h >= world_h + 2 * WALL_THICKNESS


def test_video_writer_checks_before_writing(tmp_path):
    with pytest.raises(OutputError, match=r"unsupported extension '\.avi'"):
        VideoWriter(tmp_path / "v.avi")
    with pytest.raises(OutputError, match="no file extension"):
        VideoWriter(tmp_path / "v")
    with pytest.raises(OutputError, match="frame rate 0"):
        VideoWriter(tmp_path / "v.mp4", fps=0)
    assert not any(tmp_path.iterdir())
    # an odd frame size fails at the first frame and leaves nothing behind
    with pytest.raises(OutputError, match="width 33"), VideoWriter(tmp_path / "v.mp4") as vw:
        vw.append(np.zeros((32, 33, 3), np.uint8))
    assert not any(tmp_path.iterdir())


def test_video_writer_without_the_video_extra(tmp_path):
    code = (
        "import sys; sys.modules['imageio_ffmpeg'] = None\n"
        "from apf_mujoco.extras import MissingExtraError\n"
        "from apf_mujoco.sim.render import VideoWriter\n"  # importing needs no extra
        "try:\n"
        f"    VideoWriter({str(tmp_path / 'v.mp4')!r})\n"
        "except MissingExtraError as e:\n"
        "    print(e)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    assert "pip install 'apf-mujoco[video]'" in out.stdout
    assert not any(tmp_path.iterdir())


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
