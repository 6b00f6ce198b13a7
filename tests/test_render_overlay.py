"""Videos a person can read: the robot marker where the robot is, the target over the
paths, the text panel (rendered frames decoded and checked pixel by pixel).

The expected pixel of a world point comes from the top-down camera's orthographic
projection: ``fovy`` is the visible height in metres, the camera's pose is in
``data.cam_xpos`` / ``cam_xmat`` (image right = its x axis, image up = its y axis).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from apf_mujoco.planning.scenario import scenario_from_dict
from apf_mujoco.sim import render
from apf_mujoco.sim.render import EpisodeRenderer, metres_per_pixel
from apf_mujoco.sim.scene import build_scene

W, H = 640, 480

# A 100 m x 80 m world: without pixel-sized markers the robot (0.2 m) would be 2 px.
BIG = {
    "format": 1,
    "name": "big",
    "world": {"size": [100.0, 80.0]},
    "robot": {"radius": 0.2},
    "obstacles": [],
    "cases": [{"name": "far", "start": [10.0, 10.0], "goal": [60.0, 40.0]}],
}


@pytest.fixture(scope="module")
def big():
    scn = scenario_from_dict(BIG, "big.yaml")
    return scn, scn.cases[0]


def project(scene, xy) -> np.ndarray:
    """Pixel (column, row) of world point ``xy`` in a W x H top-down frame."""
    model, data = scene.model, scene.data
    cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "top_down")
    assert model.cam_projection[cam] == mujoco.mjtProjection.mjPROJ_ORTHOGRAPHIC
    pixels_per_metre = H / float(model.cam_fovy[cam])
    rel = np.r_[xy, 0.0] - data.cam_xpos[cam]
    axes = data.cam_xmat[cam].reshape(3, 3)
    u, v = rel @ axes[:, 0], rel @ axes[:, 1]
    # pixel i covers [i, i + 1): its centre is at i + 0.5
    return np.array([W / 2 + u * pixels_per_metre - 0.5, H / 2 - v * pixels_per_metre - 0.5])


def magenta(frame: np.ndarray) -> np.ndarray:
    f = frame.astype(int)
    return (f[..., 0] > 200) & (f[..., 1] < 90) & (f[..., 2] > 200)


def green(frame: np.ndarray) -> np.ndarray:
    f = frame.astype(int)
    return (f[..., 1] > 170) & (f[..., 0] < 110) & (f[..., 2] < 120)


def red(frame: np.ndarray) -> np.ndarray:
    f = frame.astype(int)
    return (f[..., 0] > 200) & (f[..., 1] < 90) & (f[..., 2] < 90)


def dark(frame: np.ndarray) -> np.ndarray:
    return frame.astype(int).max(axis=-1) < 60


def test_robot_marker_is_drawn_where_the_robot_projects(big):
    scn, case = big
    scene = build_scene(scn, case)
    assert render.ROBOT_RGBA[:3] == (1.0, 0.0, 1.0)  # what the mask looks for
    with EpisodeRenderer(scene, width=W, height=H, hud=False) as r:
        radius_px = r.style.robot / metres_per_pixel(scene, "top_down", H)
        assert 2 * radius_px >= 12  # visible at a glance, even in a 100 m world
        centres = []
        for xy in ((30.0, 50.0), (75.0, 20.0)):
            scene.place_robot(xy)
            frame = r.render()
            ys, xs = np.nonzero(magenta(frame))
            expected = project(scene, xy)
            centres.append(expected)
            # a disc at least 12 px across, centred on the projection, nowhere else
            assert len(xs) >= math.pi * 6**2
            assert np.hypot(xs.mean() - expected[0], ys.mean() - expected[1]) < 1.5
            assert np.hypot(xs - expected[0], ys - expected[1]).max() <= radius_px + 2
        assert np.hypot(*(centres[0] - centres[1])) > 100  # two different places
    # the marker switched off: no magenta at all (the robot itself is purple and 2 px)
    scene.place_robot((30.0, 50.0))
    with EpisodeRenderer(scene, width=W, height=H, hud=False, overlays=False) as r:
        assert magenta(r.render()).sum() == 0


def test_robot_marker_shows_the_heading(big):
    """A dark bar from the centre along the yaw joint, beyond the disc's rim."""
    scn, case = big
    scene = build_scene(scn, case)
    xy = (50.0, 40.0)
    with EpisodeRenderer(scene, width=W, height=H, hud=False) as r:
        radius_px = r.style.robot / metres_per_pixel(scene, "top_down", H)
        for yaw, (dx, dy) in ((0.0, (1, 0)), (math.pi / 2, (0, -1))):  # image y points down
            scene.place_robot(xy, yaw)
            frame = r.render()
            cx, cy = project(scene, xy)
            beyond = dark(frame)
            # a pixel just outside the rim, along the heading and across it
            d = radius_px + 2.5
            along = beyond[round(cy + dy * d), round(cx + dx * d)]
            across = beyond[round(cy + dx * d), round(cx - dy * d)]
            assert along and not across, (yaw, along, across)


def test_target_is_drawn_over_a_path_passing_under_it(big):
    scn, case = big
    scene = build_scene(scn, case)
    gx, gy = case.goal
    path = np.array([[gx - 20.0, gy], [gx, gy], [gx + 20.0, gy]])  # right through the target
    with EpisodeRenderer(scene, width=W, height=H, hud=False) as r:
        r.set_plan(path, None)
        frame = r.render()
        mpp = metres_per_pixel(scene, "top_down", H)
        target_px, line_px = r.style.target / mpp, r.style.rs / mpp
    assert target_px > 2 * line_px  # the target is wider than the path line
    cx, cy = project(scene, case.goal)
    ys, xs = np.nonzero(green(frame))
    dist = np.hypot(xs - cx, ys - cy)
    assert len(xs) >= 0.8 * math.pi * target_px**2
    assert dist.max() <= target_px + 2 and np.hypot(xs.mean() - cx, ys.mean() - cy) < 1.5
    # the path is drawn on both sides, and not across the target
    ry, rx = np.nonzero(red(frame))
    assert (rx < cx - target_px - 3).sum() > 50 and (rx > cx + target_px + 3).sum() > 50
    assert np.all(np.abs(ry - cy) <= line_px + 1.5)
    assert not np.any(np.hypot(rx - cx, ry - cy) < target_px - 1)


def test_text_panel_is_drawn_and_only_its_numbers_change(big):
    scn, case = big
    scene = build_scene(scn, case)
    plan = np.array([case.start, case.goal])
    with EpisodeRenderer(scene, width=W, height=H, hud=False) as r:
        r.set_plan(plan, plan)
        plain = r.render()
    with EpisodeRenderer(scene, width=W, height=H, planner="improved-apf-rs") as r:
        r.set_plan(plan, plan)
        hud = r._hud
        assert hud is not None
        frame = r.render()
        scene.data.time = 12.3  # later: the time on the panel changes, nothing else
        later = r.render()
    x0, y0 = hud.pad, hud.pad
    x1, y1 = x0 + hud.width, y0 + hud._height(("rs", "apf", "driven", "robot", "target"))
    panel, outside = frame[y0:y1, x0:x1], plain[y0:y1, x0:x1]

    def white(img):
        return (img.astype(int).min(axis=-1) >= 245).sum()

    assert white(panel) > 200 and white(outside) < 5  # text: white on the dimmed panel
    assert red(panel).sum() > 20 and magenta(panel).sum() > 10  # legend swatches
    assert panel.mean() < 0.8 * outside.mean()  # dimmed
    changed = np.nonzero(np.any(frame != later, axis=-1))
    assert len(changed[0]) > 10
    row = len(hud.rows)  # the time is the first line after the static rows
    top = y0 + hud.pad + row * hud.line_h
    assert changed[0].min() >= top and changed[0].max() < top + hud.line_h
    assert changed[1].min() >= x0 + hud.value_x


def test_tiny_frames_get_no_panel(big):
    scn, case = big
    scene = build_scene(scn, case)
    with EpisodeRenderer(scene, width=64, height=48) as r:
        assert r._hud is None
        assert r.render().shape == (48, 64, 3)
