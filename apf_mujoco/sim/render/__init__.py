"""Offscreen rendering of episodes to MP4 that a person can read (EGL or OSMesa headless).

* :mod:`~apf_mujoco.sim.render.camera` -- the cameras; the top-down one fitted to
  the world and the frame;
* :mod:`~apf_mujoco.sim.render.style` -- colours, heights and pixel sizes of the
  overlays, and the legend naming them;
* :mod:`~apf_mujoco.sim.render.overlays` -- the overlay geoms (paths, rays, target
  and robot markers), drawn by the videos and the live viewer alike;
* :mod:`~apf_mujoco.sim.render.panel` -- the text and legend panel (:class:`Hud`);
* :mod:`~apf_mujoco.sim.render.renderer` -- :class:`EpisodeRenderer`: frames of a
  scene with overlays and panel;
* :mod:`~apf_mujoco.sim.render.video` -- :class:`VideoWriter`: frames to an MP4
  through ffmpeg;
* :mod:`~apf_mujoco.sim.render.recording` -- :class:`VideoObserver` and
  :func:`record_episode`: an episode to a video;
* :mod:`~apf_mujoco.sim.render.gl_backend` -- the OpenGL backend, chosen when the
  first renderer is made (:func:`choose_backend`), and :class:`OffscreenRenderer`;
* :mod:`~apf_mujoco.sim.render.errors` -- :class:`RenderError`, with how to get
  an offscreen OpenGL context.

Headless machines: nothing sets a GL backend on import. The first renderer uses the
user's ``MUJOCO_GL`` if set, else (Linux, no display) EGL where it works, else OSMesa.
"""

from __future__ import annotations

from apf_mujoco.sim.render.camera import CAMERAS, metres_per_pixel
from apf_mujoco.sim.render.errors import RenderError
from apf_mujoco.sim.render.gl_backend import OffscreenRenderer, choose_backend
from apf_mujoco.sim.render.overlays import (
    Boxes,
    OverlayState,
    add_boxes,
    add_disc,
    add_rays,
    add_robot_marker,
    add_square,
    add_target_marker,
    draw_overlays,
    polyline_boxes,
)
from apf_mujoco.sim.render.panel import Hud
from apf_mujoco.sim.render.recording import VideoObserver, record_episode
from apf_mujoco.sim.render.renderer import EpisodeRenderer
from apf_mujoco.sim.render.style import (
    APF_RGBA,
    DRIVEN_RGBA,
    HIT_RGBA,
    LEGEND,
    MAX_SEGMENTS,
    OUTLINE_RGBA,
    OVERLAY_HEIGHTS,
    OVERLAY_PIXELS,
    OVERLAY_Z,
    RAY_RGBA,
    ROBOT_RGBA,
    RS_RGBA,
    TARGET_RGBA,
    TRAIL_RGBA,
    OverlayStyle,
)
from apf_mujoco.sim.render.video import CRF, VideoWriter

__all__ = [
    "APF_RGBA",
    "CAMERAS",
    "CRF",
    "DRIVEN_RGBA",
    "HIT_RGBA",
    "LEGEND",
    "MAX_SEGMENTS",
    "OUTLINE_RGBA",
    "OVERLAY_HEIGHTS",
    "OVERLAY_PIXELS",
    "OVERLAY_Z",
    "RAY_RGBA",
    "ROBOT_RGBA",
    "RS_RGBA",
    "TARGET_RGBA",
    "TRAIL_RGBA",
    "Boxes",
    "EpisodeRenderer",
    "Hud",
    "OffscreenRenderer",
    "OverlayState",
    "OverlayStyle",
    "RenderError",
    "VideoObserver",
    "VideoWriter",
    "add_boxes",
    "add_disc",
    "add_rays",
    "add_robot_marker",
    "add_square",
    "add_target_marker",
    "choose_backend",
    "draw_overlays",
    "metres_per_pixel",
    "polyline_boxes",
    "record_episode",
]
