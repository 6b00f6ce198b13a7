"""The cameras of the frames and how the top-down one frames the world.

``top_down`` is orthographic: it is fitted to the frame's aspect ratio so that
the whole world and its border walls show, and it moves the world into the
frame's spare width, if there is any, so that the text panel covers as little of
it as possible. ``tracking`` follows the robot. :func:`metres_per_pixel` turns
the overlays' sizes in pixels into metres on the floor.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from apf_mujoco.sim.scene import WALL_THICKNESS, Scene

CAMERAS = ("top_down", "tracking")
_CAMERA_NAMES = {"top_down": "top_down", "tracking": "robot/tracking"}


def _check_camera(camera: str) -> None:
    if camera not in CAMERAS:
        raise ValueError(f"camera must be one of {', '.join(CAMERAS)}, not {camera!r}")


def _fit_top_down(scene: Scene, aspect: float, reserve_left: float = 0.0) -> float:
    """Make the orthographic top-down camera show the whole world at this aspect
    ratio; return its visible height (m).

    ``fovy`` of an orthographic camera is the visible height in metres; the
    world and its border walls, plus a margin, must fit both ways. When the frame
    is wider than that, the world is moved right by up to the spare width, so
    that ``reserve_left`` metres on the left (the text panel) cover it as little
    as possible.
    """
    cam = mujoco.mj_name2id(scene.model, mujoco.mjtObj.mjOBJ_CAMERA, "top_down")
    if cam < 0:
        return math.nan
    w, h = scene.scenario.world_size
    margin = 2.0 * WALL_THICKNESS + 0.4
    fovy = max(h + margin, (w + margin) / aspect)
    scene.model.cam_fovy[cam] = fovy
    spare = fovy * aspect - (w + margin)  # metres of width beside the world
    shift = min(spare / 2.0, max(0.0, reserve_left - spare / 2.0)) if spare > 0 else 0.0
    scene.model.cam_pos[cam, :2] = (w / 2.0 - shift, h / 2.0)
    # the camera's pose in the data (mj_camlight touches only cameras and lights)
    mujoco.mj_camlight(scene.model, scene.data)
    return fovy


def metres_per_pixel(scene: Scene, camera: str, height: int) -> float:
    """Metres one pixel of a ``height``-pixel-high frame spans on the floor: exact for
    the orthographic top-down camera, at the robot for the tracking camera."""
    model = scene.model
    cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, _CAMERA_NAMES[camera])
    fovy = float(model.cam_fovy[cam])
    if camera == "top_down":
        return fovy / height
    distance = float(np.linalg.norm(model.cam_pos[cam]))
    return 2.0 * distance * math.tan(math.radians(fovy) / 2.0) / height
