"""Offscreen rendering of episodes to MP4 that a person can read (OSMesa headless).

:class:`EpisodeRenderer` wraps :class:`mujoco.Renderer`. Each frame it updates
the scene from the simulation, adds overlay geoms to the
:class:`mujoco.MjvScene`, renders it, and writes text on the image:

* **overlays** (:func:`draw_overlays`; the live viewer draws the same), from
  bottom to top: the planned RS path (red), the improved-APF points (blue), a
  moving target's trail (light green), the driven path (orange), optionally
  the rangefinder rays and hits (cyan), the target (green disc, dark rim) and
  the robot marker (magenta disc, dark rim, a dark bar along its heading: the
  yaw joint). Their sizes are pixels of the frame (:data:`OVERLAY_PIXELS`, for
  a frame 480 pixels high, scaled with its height), so a 100 m world shows them
  as clearly as a 5 m one: at 640x480 the robot marker is at least 14 px across
  (17 px with its rim), the target 18 px, the RS line 6 px wide;
* **head-up display** (Pillow, which imageio requires): case, planner, world
  knowledge, simulated time and speed, and a legend of the colours drawn in the
  frame, on a dimmed panel at the top left. Its static part is drawn once (again
  only when the legend changes); each frame adds just the two numbers. The
  top-down camera moves the world into the frame's spare width, if there is
  any, so that the panel covers as little of it as possible.

:class:`VideoWriter` streams frames to an MP4 (H.264, yuv420p)
through imageio-ffmpeg (which ships its own ffmpeg; the ``video`` extra), into a
temporary file renamed when complete, so a failed render never leaves half a video;
ffmpeg's exit status is checked, so a video it could not finish (a full disk) is
an error, never a file.

Frame sizes: width and height are even numbers of pixels within
:data:`apf_mujoco.output.VIDEO_SIDE` (16..4096); the model's offscreen
framebuffer is grown to the requested size when it is smaller, and the
top-down camera is fitted to the frame's aspect ratio. Frame rates lie within
:data:`apf_mujoco.output.VIDEO_FPS` (1..240).

Headless machines: importing :mod:`apf_mujoco.sim` selects OSMesa
(``MUJOCO_GL=osmesa``) when there is no display and the user chose no backend.
"""

from __future__ import annotations

import collections
import contextlib
import errno
import math
import os
import re
import subprocess
import threading
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from apf_mujoco.extras import require
from apf_mujoco.output import (
    VIDEO_FORMATS,
    AtomicFile,
    WriteError,
    check_fps,
    check_frame_size,
    output_format,
    signals_deferred,
)
from apf_mujoco.sim.progress import EpisodeProgress
from apf_mujoco.sim.scene import TARGET_MARKER_RADIUS, WALL_THICKNESS, Scene

CAMERAS = ("top_down", "tracking")
_CAMERA_NAMES = {"top_down": "top_down", "tracking": "robot/tracking"}

RS_RGBA = (0.9, 0.0, 0.0, 1.0)
APF_RGBA = (0.0, 0.2, 0.95, 1.0)
DRIVEN_RGBA = (1.0, 0.55, 0.0, 1.0)
TRAIL_RGBA = (0.55, 0.85, 0.3, 1.0)
RAY_RGBA = (0.0, 0.75, 0.85, 0.6)
HIT_RGBA = (0.0, 0.5, 0.65, 1.0)
ROBOT_RGBA = (1.0, 0.0, 1.0, 1.0)
TARGET_RGBA = (0.1, 0.8, 0.2, 1.0)
#: Rims of the robot and target markers, and the robot's heading bar.
OUTLINE_RGBA = (0.05, 0.05, 0.05, 1.0)

#: Heights (m) of the overlays. Seen from above, a higher one covers a lower one:
#: the paths lie on the floor (the target disc of the scene, z < 0.01, below them),
#: the target marker over every path, the robot marker just above the robot
#: (whose top is at 0.26 m) and below the obstacles' tops (0.5 m).
OVERLAY_HEIGHTS = {
    "rs": 0.015,
    "apf": 0.02,
    "trail": 0.025,
    "driven": 0.03,
    "ray": 0.035,
    "hit": 0.04,
    "target_rim": 0.05,
    "target": 0.055,
    "robot_rim": 0.29,
    "robot": 0.30,
    "heading": 0.31,
}
#: Height of the APF points (the overlays lie between 0.015 and 0.06 m, the robot marker at 0.3).
OVERLAY_Z = OVERLAY_HEIGHTS["apf"]
#: Overlay sizes in pixels of a frame 480 pixels high (scaled with the frame's height):
#: half widths of the lines, radii of the markers (``rim``: added for the dark rim).
OVERLAY_PIXELS = {
    "rs": 3.0,
    "apf": 1.6,
    "trail": 1.2,
    "driven": 1.3,
    "ray": 0.7,
    "hit": 2.0,
    "target": 9.0,
    "robot": 7.0,
    "rim": 1.5,
    "heading": 1.4,
}
#: Most segments drawn per path (longer ones are thinned, their ends kept).
MAX_SEGMENTS = {"rs": 200, "apf": 200, "trail": 150, "driven": 300}


class RenderError(RuntimeError):
    """Rendering is not possible here; the message says how to fix it."""


def _gl_help() -> str:
    backend = os.environ.get("MUJOCO_GL", "(unset)")
    return (
        f"cannot create an offscreen OpenGL context (MUJOCO_GL={backend}). "
        "For headless rendering install OSMesa (Debian/Ubuntu: apt-get install libosmesa6; "
        "scripts/setup.sh does this) and PyOpenGL, and set MUJOCO_GL=osmesa "
        "and PYOPENGL_PLATFORM=osmesa before Python starts."
    )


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


# ------------------------------------------------------------------------ overlays


@dataclass(frozen=True)
class OverlayStyle:
    """Sizes (m) of the overlays: half widths of the lines, radii of the markers."""

    rs: float
    apf: float
    trail: float
    driven: float
    ray: float
    hit: float
    target: float
    robot: float
    rim: float
    heading: float

    @classmethod
    def for_frame(
        cls, metres_per_pixel: float, frame_height: int, robot_radius: float
    ) -> OverlayStyle:
        """The :data:`OVERLAY_PIXELS` sizes in a frame ``frame_height`` pixels high
        whose pixels span ``metres_per_pixel``; markers never smaller than what
        they mark (the robot disc, the scene's target disc), lines at least a pixel
        wide."""
        k = frame_height / 480.0
        m = {n: max(px * k, 0.6) * metres_per_pixel for n, px in OVERLAY_PIXELS.items()}
        m["robot"] = max(m["robot"], robot_radius)
        m["target"] = max(m["target"], TARGET_MARKER_RADIUS)
        return cls(**m)


@dataclass(frozen=True)
class Boxes:
    """Flat boxes along a polyline, ready to become geoms (:func:`polyline_boxes`)."""

    sizes: np.ndarray  # (n, 3) half sizes
    centres: np.ndarray  # (n, 2)
    mats: np.ndarray  # (n, 9) rotations (row-major)

    def __len__(self) -> int:
        return len(self.sizes)


def polyline_boxes(pts: np.ndarray | None, half_width: float, max_segments: int) -> Boxes:
    """One flat box per segment of ``pts`` (12 triangles each: far cheaper than
    capsules), each longer by ``half_width`` at both ends so that joints look
    continuous. Paths of more than ``max_segments`` segments are thinned, their
    ends kept."""
    empty = Boxes(np.zeros((0, 3)), np.zeros((0, 2)), np.zeros((0, 9)))
    if pts is None:
        return empty
    pts = np.asarray(pts, dtype=float).reshape(-1, 2)
    if len(pts) < 2:
        return empty
    if len(pts) - 1 > max_segments:
        pts = pts[np.unique(np.linspace(0, len(pts) - 1, max_segments + 1).astype(int))]
    d = np.diff(pts, axis=0)
    length = np.hypot(d[:, 0], d[:, 1])
    keep = length > 1e-9
    a, d, length = pts[:-1][keep], d[keep], length[keep]
    c, s = d[:, 0] / length, d[:, 1] / length
    n = len(length)
    sizes = np.column_stack([length / 2 + half_width, np.full(n, half_width), np.full(n, 0.002)])
    zero, one = np.zeros(n), np.ones(n)
    mats = np.column_stack([c, -s, zero, s, c, zero, zero, zero, one])
    return Boxes(sizes, a + d / 2, mats)


def _add_geom(scn: mujoco.MjvScene, kind: int, size, pos, mat, rgba) -> bool:
    """One overlay geom (unlit colour, no highlight); False when ``scn`` is full."""
    if scn.ngeom >= scn.maxgeom:
        return False
    g = scn.geoms[scn.ngeom]
    mujoco.mjv_initGeom(g, kind, size, pos, mat, rgba)
    g.specular = 0.0  # the scene's lights alone give the colour (about rgba)
    g.shininess = 0.0
    g.category = mujoco.mjtCatBit.mjCAT_DECOR
    scn.ngeom += 1
    return True


def add_boxes(scn: mujoco.MjvScene, boxes: Boxes, z: float, rgba: Sequence[float]) -> None:
    """Add ``boxes`` (:func:`polyline_boxes`) at height ``z`` as geoms of ``scn``."""
    rgba = np.asarray(rgba, dtype=np.float32)
    pos = np.empty(3)
    pos[2] = z
    box = mujoco.mjtGeom.mjGEOM_BOX
    for size, centre, mat in zip(boxes.sizes, boxes.centres, boxes.mats, strict=True):
        pos[:2] = centre
        if not _add_geom(scn, box, size, pos, mat, rgba):
            return


_EYE = np.eye(3).ravel()


def add_disc(
    scn: mujoco.MjvScene, xy: Sequence[float], radius: float, z: float, rgba: Sequence[float]
) -> None:
    """A flat disc (a thin cylinder) of ``radius`` at ``xy``, height ``z``."""
    _add_geom(
        scn,
        mujoco.mjtGeom.mjGEOM_CYLINDER,
        np.array([radius, 0.002, 0.0]),
        np.array([xy[0], xy[1], z]),
        _EYE,
        np.asarray(rgba, dtype=np.float32),
    )


def add_square(
    scn: mujoco.MjvScene, xy: Sequence[float], half: float, z: float, rgba: Sequence[float]
) -> None:
    """A small flat square (a hit marker) of half side ``half`` at ``xy``."""
    _add_geom(
        scn,
        mujoco.mjtGeom.mjGEOM_BOX,
        np.array([half, half, 0.002]),
        np.array([xy[0], xy[1], z]),
        _EYE,
        np.asarray(rgba, dtype=np.float32),
    )


def add_robot_marker(
    scn: mujoco.MjvScene, xy: Sequence[float], yaw: float, style: OverlayStyle
) -> None:
    """The robot marker: a magenta disc with a dark rim and a dark bar from its
    centre along ``yaw`` to half a radius beyond its edge."""
    h = OVERLAY_HEIGHTS
    add_disc(scn, xy, style.robot + style.rim, h["robot_rim"], OUTLINE_RGBA)
    add_disc(scn, xy, style.robot, h["robot"], ROBOT_RGBA)
    reach = 1.5 * style.robot
    c, s = math.cos(yaw), math.sin(yaw)
    _add_geom(
        scn,
        mujoco.mjtGeom.mjGEOM_BOX,
        np.array([reach / 2.0, style.heading, 0.002]),
        np.array([xy[0] + c * reach / 2.0, xy[1] + s * reach / 2.0, h["heading"]]),
        np.array([c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0]),
        np.asarray(OUTLINE_RGBA, dtype=np.float32),
    )


def add_target_marker(scn: mujoco.MjvScene, xy: Sequence[float], style: OverlayStyle) -> None:
    """The target: a green disc with a dark rim, above every path."""
    h = OVERLAY_HEIGHTS
    add_disc(scn, xy, style.target + style.rim, h["target_rim"], OUTLINE_RGBA)
    add_disc(scn, xy, style.target, h["target"], TARGET_RGBA)


def add_rays(scn: mujoco.MjvScene, scene: Scene, style: OverlayStyle) -> None:
    """The rangefinder rays (to their hit, or the sensing range) and their hits."""
    origins = scene.ray_origins()
    dist = scene.rangefinder_distances()
    hit = np.isfinite(dist)
    ends = origins + scene.ray_directions() * np.where(hit, dist, scene.sensing_range)[:, None]
    pts = np.stack([origins, ends], axis=1)  # (n, 2, 2): one segment per ray
    d = ends - origins
    length = np.hypot(d[:, 0], d[:, 1])
    ok = length > 1e-9
    c, s = d[ok, 0] / length[ok], d[ok, 1] / length[ok]
    n = int(ok.sum())
    zero, one = np.zeros(n), np.ones(n)
    boxes = Boxes(
        np.column_stack([length[ok] / 2, np.full(n, style.ray), np.full(n, 0.002)]),
        pts[ok].mean(axis=1),
        np.column_stack([c, -s, zero, s, c, zero, zero, zero, one]),
    )
    add_boxes(scn, boxes, OVERLAY_HEIGHTS["ray"], RAY_RGBA)
    for p in ends[hit]:
        add_square(scn, p, style.hit, OVERLAY_HEIGHTS["hit"], HIT_RGBA)


@dataclass
class OverlayState:
    """What :func:`draw_overlays` draws: the plan (as boxes, built once per plan),
    the driven path and the target's trail (grown by :meth:`record`)."""

    style: OverlayStyle
    rs: Boxes | None = None
    apf: Boxes | None = None
    driven: list[np.ndarray] | None = None
    trail: list[np.ndarray] | None = None
    show_rays: bool = False
    robot_marker: bool = True

    def __post_init__(self) -> None:
        self.driven = [] if self.driven is None else self.driven
        self.trail = [] if self.trail is None else self.trail
        self._moved = False

    def set_plan(self, rs_path: np.ndarray | None, apf_path: np.ndarray | None) -> None:
        """The plan drawn from now on (``None``: not drawn)."""
        st = self.style
        self.rs = None if rs_path is None else polyline_boxes(rs_path, st.rs, MAX_SEGMENTS["rs"])
        self.apf = (
            None if apf_path is None else polyline_boxes(apf_path, st.apf, MAX_SEGMENTS["apf"])
        )

    def record(self, scene: Scene) -> None:
        """Add the robot's and the target's current positions to their paths."""
        self.driven.append(scene.robot_xy())
        target = scene.target_xy()
        if self.trail and not self._moved:
            self._moved = bool(np.any(np.abs(target - self.trail[0]) > 1e-9))
        self.trail.append(target)

    def target_moves(self) -> bool:
        """Whether the target has moved (its trail is drawn, and in the legend)."""
        return self._moved

    def legend(self) -> tuple[str, ...]:
        """Keys of :data:`LEGEND` for what is drawn now, in legend order."""
        keys = []
        if self.rs is not None and len(self.rs):
            keys.append("rs")
        if self.apf is not None and len(self.apf):
            keys.append("apf")
        keys.append("driven")
        if self.target_moves():
            keys.append("trail")
        if self.show_rays:
            keys.append("rays")
        if self.robot_marker:
            keys.append("robot")
        keys.append("target")
        return tuple(keys)


def draw_overlays(scn: mujoco.MjvScene, scene: Scene, state: OverlayState) -> None:
    """Add the overlays of ``state`` for the current state of ``scene`` to ``scn``
    (after :func:`mujoco.mjv_updateScene`, or into a viewer's ``user_scn``)."""
    st, h = state.style, OVERLAY_HEIGHTS
    if state.rs is not None:
        add_boxes(scn, state.rs, h["rs"], RS_RGBA)
    if state.apf is not None:
        add_boxes(scn, state.apf, h["apf"], APF_RGBA)
    if state.target_moves():
        add_boxes(
            scn,
            polyline_boxes(state.trail, st.trail, MAX_SEGMENTS["trail"]),
            h["trail"],
            TRAIL_RGBA,
        )
    if len(state.driven) > 1:
        driven = polyline_boxes(state.driven, st.driven, MAX_SEGMENTS["driven"])
        add_boxes(scn, driven, h["driven"], DRIVEN_RGBA)
    if state.show_rays:
        add_rays(scn, scene, st)
    add_target_marker(scn, scene.target_xy(), st)
    if state.robot_marker:
        add_robot_marker(scn, scene.robot_xy(), scene.robot_yaw(), st)


# ------------------------------------------------------------------ head-up display

#: Legend key -> (label, colour, swatch: "line" or "disc", OVERLAY_PIXELS size name).
LEGEND = {
    "rs": ("planned path (RS)", RS_RGBA, "line", "rs"),
    "apf": ("APF points", APF_RGBA, "line", "apf"),
    "driven": ("driven path", DRIVEN_RGBA, "line", "driven"),
    "trail": ("target trail", TRAIL_RGBA, "line", "trail"),
    "rays": ("rays and hits", RAY_RGBA, "line", "ray"),
    "robot": ("robot, heading", ROBOT_RGBA, "disc", "robot"),
    "target": ("target", TARGET_RGBA, "disc", "target"),
}
#: Panel background: black at this opacity (0..255), text white.
_PANEL_ALPHA = 150


def _font(size: int) -> Any:
    """Pillow's own font at ``size`` pixels (its bitmap font on Pillow < 10.1)."""
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)
    except (TypeError, OSError, ImportError):  # no size argument, or no FreeType
        return ImageFont.load_default()


def _text_size(font: Any, text: str) -> tuple[int, int]:
    try:
        _, _, right, bottom = font.getbbox(text)
        return int(right), int(bottom)
    except AttributeError:  # Pillow < 9.2 bitmap fonts
        return font.getsize(text)


def _rgb255(rgba: Sequence[float]) -> tuple[int, int, int]:
    return tuple(min(255, round(255 * float(c))) for c in rgba[:3])


class Hud:
    """Text and legend drawn onto frames: case, planner, knowledge, simulated time,
    speed and the legend of the colours, on a dimmed panel at the top left.

    The panel without the two numbers is drawn once per legend (Pillow) and
    blended with integer arithmetic; each frame adds only the numbers (their
    images are kept for the values seen). Frames too small for the panel (it
    would take more than 40 % of the width: narrower than about 220 pixels) get
    none; frames too low for the legend get the text alone.
    """

    def __init__(
        self,
        width: int,
        height: int,
        rows: Sequence[tuple[str, str]],
        legend_keys: Sequence[str] = tuple(LEGEND),
    ) -> None:
        from PIL import Image, ImageDraw

        self._image, self._draw = Image, ImageDraw
        self.frame_size = (width, height)
        k = height / 480.0
        self.font = _font(max(8, round(13 * k)))
        self.pad = max(2, round(5 * k))
        self.gap = max(3, round(7 * k))
        _, text_h = _text_size(self.font, "Ag")
        self.line_h = text_h + max(2, round(4 * k))
        self.rows = [
            (label, value if len(value) <= 24 else value[:23] + "…") for label, value in rows
        ]
        self.dynamic = ("time", "speed")
        labels = [r[0] for r in self.rows] + list(self.dynamic)
        self.label_w = max(_text_size(self.font, t)[0] for t in labels)
        self.value_w = max(
            [_text_size(self.font, v)[0] for _, v in self.rows]
            + [_text_size(self.font, "9999.9 s")[0], _text_size(self.font, "99.99 m/s")[0]]
        )
        self.swatch_w = max(8, round(20 * k))
        legend_w = (
            self.swatch_w
            + self.gap
            + max(_text_size(self.font, LEGEND[key][0])[0] for key in legend_keys)
        )
        self.width = 2 * self.pad + max(self.label_w + self.gap + self.value_w, legend_w)
        self.text_h = 2 * self.pad + self.line_h * (len(self.rows) + len(self.dynamic))
        # a panel wider than 40 % of the frame would hide more than it tells
        self.enabled = self.width <= 0.4 * width and self.text_h <= 0.6 * height
        self._layers: dict[tuple[str, ...], tuple[np.ndarray, np.ndarray]] = {}
        self._numbers: dict[str, np.ndarray] = {}

    @property
    def value_x(self) -> int:
        """x of the numbers inside the panel."""
        return self.pad + self.label_w + self.gap

    def _height(self, legend: tuple[str, ...]) -> int:
        if not legend:
            return self.text_h
        h = self.text_h + self.line_h * len(legend) + self.pad
        return h if h <= self.frame_size[1] - 2 * self.pad else self.text_h

    def _layer(self, legend: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
        """``(255 - alpha, rgb * alpha)`` of the panel without its numbers (uint16)."""
        if legend in self._layers:
            return self._layers[legend]
        ph = self._height(legend)
        img = self._image.new("RGBA", (self.width, ph), (0, 0, 0, _PANEL_ALPHA))
        draw = self._draw.Draw(img)
        white, grey = (255, 255, 255, 255), (200, 200, 200, 255)
        y = self.pad
        for label, value in self.rows:
            draw.text((self.pad, y), label, fill=grey, font=self.font)
            draw.text((self.value_x, y), value, fill=white, font=self.font)
            y += self.line_h
        for label in self.dynamic:
            draw.text((self.pad, y), label, fill=grey, font=self.font)
            y += self.line_h
        if ph > self.text_h:
            k = self.frame_size[1] / 480.0
            y += self.pad
            for key in legend:
                label, rgba, kind, size = LEGEND[key]
                colour = (*_rgb255(rgba), 255)
                cy = y + self.line_h // 2
                x0, x1 = self.pad, self.pad + self.swatch_w
                if kind == "line":
                    half = max(1, round(OVERLAY_PIXELS[size] * k))
                    draw.rectangle((x0, cy - half, x1, cy + half - 1), fill=colour)
                else:
                    r = max(3, min(self.line_h // 2 - 1, round(OVERLAY_PIXELS[size] * k)))
                    cx = (x0 + x1) // 2
                    rim = (*_rgb255(OUTLINE_RGBA), 255)
                    draw.ellipse((cx - r - 1, cy - r - 1, cx + r + 1, cy + r + 1), fill=rim)
                    draw.ellipse((cx - r, cy - r, cx + r, cy + r), fill=colour)
                draw.text((x1 + self.gap, y), label, fill=white, font=self.font)
                y += self.line_h
        # out = (frame * (255 - a) + rgb * a) / 255, as (frame * inv + premul) >> 8
        arr = np.asarray(img, dtype=np.float64)
        alpha = np.repeat(arr[..., 3:4], 3, axis=2) * (256.0 / 255.0)
        inv = np.rint(256.0 - alpha).astype(np.uint16)
        premul = np.rint(arr[..., :3] * alpha).astype(np.uint16)
        layer = (inv, premul)
        self._layers[legend] = layer
        return layer

    def _number(self, text: str) -> np.ndarray:
        """The mask (line_h, value_w, 3) of ``text`` in white, 0..256 (cached)."""
        mask = self._numbers.get(text)
        if mask is None:
            img = self._image.new("L", (self.value_w, self.line_h))
            self._draw.Draw(img).text((0, 0), text, fill=255, font=self.font)
            m = np.asarray(img, dtype=np.float64) * (256.0 / 255.0)
            mask = np.rint(np.repeat(m[..., None], 3, axis=2)).astype(np.uint16)
            if len(self._numbers) >= 512:
                self._numbers.clear()
            self._numbers[text] = mask
        return mask

    def draw(self, frame: np.ndarray, time_s: float, speed: float, legend: tuple[str, ...]) -> None:
        """Draw the panel onto ``frame`` (height, width, 3) uint8, in place."""
        if not self.enabled:
            return
        inv, premul = self._layer(legend)
        ph, pw = inv.shape[:2]
        x, y = self.pad, self.pad
        region = frame[y : y + ph, x : x + pw]
        tmp = np.multiply(region, inv, dtype=np.uint16)
        tmp += premul
        tmp >>= 8
        region[:] = tmp
        for i, text in enumerate((f"{time_s:.1f} s", f"{speed:.2f} m/s")):
            row = len(self.rows) + i
            ty, tx = y + self.pad + row * self.line_h, x + self.value_x
            sub = frame[ty : ty + self.line_h, tx : tx + self.value_w]
            m = self._number(text)[: sub.shape[0], : sub.shape[1]]
            # white over the panel: sub + (255 - sub) * m / 256
            tmp = np.subtract(255, sub, dtype=np.uint16)
            tmp *= m
            tmp >>= 8
            sub += tmp.astype(np.uint8)


# -------------------------------------------------------------------------- renderer


class EpisodeRenderer:
    """Renders frames of a :class:`Scene` with overlays. Close it (or use ``with``).

    ``overlays``: the plan, the driven path, the target and the robot marker
    (:func:`draw_overlays`); ``hud``: the text and legend panel (:class:`Hud`),
    which names ``planner`` when given. ``show_rays`` adds the rangefinder rays.
    :meth:`render` records the robot's and target's positions at each frame:
    the driven path and the trail are those of the rendered frames.
    """

    def __init__(
        self,
        scene: Scene,
        *,
        width: int = 640,
        height: int = 480,
        camera: str = "top_down",
        show_rays: bool = False,
        antialias: bool = False,
        planner: str | None = None,
        overlays: bool = True,
        hud: bool = True,
    ) -> None:
        _check_camera(camera)
        check_frame_size(width, height)
        self.scene = scene
        self.camera = _CAMERA_NAMES[camera]
        self.show_rays = show_rays
        self.overlays = overlays
        model = scene.model
        # Multisampling costs OSMesa (software GL) 4x in fill rate: off unless asked.
        model.vis.quality.offsamples = 4 if antialias else 0
        # mujoco.Renderer needs an offscreen framebuffer at least as large as the frame.
        model.vis.global_.offwidth = max(int(model.vis.global_.offwidth), width)
        model.vis.global_.offheight = max(int(model.vis.global_.offheight), height)
        case = scene.case
        rows = [("case", case.name)]
        if planner:
            rows.append(("planner", planner))
        rows.append(("world", case.knowledge))
        legend_keys = [k for k in LEGEND if show_rays or k != "rays"]
        self._hud = Hud(width, height, rows, legend_keys) if hud else None
        if self._hud is not None and not self._hud.enabled:
            self._hud = None
        if camera == "top_down":
            fovy = _fit_top_down(scene, width / height)
            if self._hud is not None:  # make room for the panel where the frame has some
                reserve = (self._hud.width + 2 * self._hud.pad) * fovy / height
                _fit_top_down(scene, width / height, reserve)
        self._state = OverlayState(
            OverlayStyle.for_frame(
                metres_per_pixel(scene, camera, height), height, scene.robot_radius
            ),
            show_rays=show_rays,
        )
        try:
            with warnings.catch_warnings():  # GLFW's own warnings would only add noise
                warnings.simplefilter("ignore")
                self._renderer = mujoco.Renderer(
                    scene.model, height=height, width=width, max_geom=scene.model.ngeom + 3000
                )
        except Exception as e:  # no GL context: explain how to get one
            raise RenderError(f"{_gl_help()} ({type(e).__name__}: {e})") from None
        flags = self._renderer.scene.flags
        flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
        flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = 0
        self._option = mujoco.MjvOption()
        # MuJoCo's own rangefinder drawing is replaced by ours (show_rays)
        self._option.flags[mujoco.mjtVisFlag.mjVIS_RANGEFINDER] = 0
        self._option.sitegroup[:] = 0  # the 72 ray sites are not worth drawing
        self.apf_path: np.ndarray | None = None
        self.rs_path: np.ndarray | None = None

    @property
    def trail(self) -> list[np.ndarray]:
        """The target's positions at the frames rendered so far."""
        return self._state.trail

    @property
    def driven(self) -> list[np.ndarray]:
        """The robot's positions at the frames rendered so far."""
        return self._state.driven

    @property
    def style(self) -> OverlayStyle:
        """The overlay sizes (m) for this frame size and camera."""
        return self._state.style

    # ------------------------------------------------------------ overlays
    def set_plan(self, rs_path: np.ndarray | None, apf_path: np.ndarray | None) -> None:
        """The plan to overlay from now on (replanning runs call this every step)."""
        self.rs_path = None if rs_path is None else np.asarray(rs_path, float).reshape(-1, 2)
        self.apf_path = None if apf_path is None else np.asarray(apf_path, float).reshape(-1, 2)
        self._state.set_plan(self.rs_path, self.apf_path)

    # ---------------------------------------------------------------- frames
    def render(self) -> np.ndarray:
        """One RGB frame (height, width, 3) of the current simulation state."""
        scene = self.scene
        self._state.record(scene)
        try:
            self._renderer.update_scene(scene.data, camera=self.camera, scene_option=self._option)
        except Exception as e:
            raise RenderError(f"{_gl_help()} ({type(e).__name__}: {e})") from None
        if self.overlays:
            draw_overlays(self._renderer.scene, scene, self._state)
        frame = self._renderer.render()
        if self._hud is not None:
            speed = float(np.hypot(*scene.robot_velocity()))
            legend = self._state.legend() if self.overlays else ()
            self._hud.draw(frame, scene.time, speed, legend)
        return frame

    def close(self) -> None:
        r = getattr(self, "_renderer", None)
        if r is not None:
            r.close()
            self._renderer = None

    def __enter__(self) -> EpisodeRenderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


#: The system errors looked for in ffmpeg's messages, most telling first.
_SYSTEM_ERRORS = tuple(
    os.strerror(getattr(errno, name))
    for name in ("ENOSPC", "EDQUOT", "EFBIG", "EROFS", "EACCES", "EIO")
    if hasattr(errno, name)
)
#: ffmpeg's constant rate factor for libx264 (lower is better; 15: visually lossless).
CRF = 15


class VideoWriter:
    """MP4 writer (H.264, yuv420p, through the ffmpeg of imageio-ffmpeg) into a temp
    file, renamed on :meth:`close`.

    The frame size is taken from the first frame (even sides within
    :data:`~apf_mujoco.output.VIDEO_SIDE`); every later frame must have it too.
    ffmpeg runs in a session of its own (a Ctrl-C in the terminal reaches only
    us; we end it) and its exit status is checked: a video ffmpeg could not
    finish (a full disk: "Error writing trailer") is a
    :class:`~apf_mujoco.output.WriteError` and never replaces ``path``.
    """

    def __init__(self, path: str | os.PathLike, fps: int = 30) -> None:
        self._ffmpeg = require("imageio_ffmpeg", "video", "--video")
        output_format(path, VIDEO_FORMATS, "--video")
        check_fps(fps)
        self.path = Path(path)
        self.label = str(path)
        self.fps = fps
        self.size: tuple[int, int] | None = None
        self._proc: subprocess.Popen | None = None
        self._log: collections.deque[str] = collections.deque(maxlen=20)
        self._reader: threading.Thread | None = None
        self._file: AtomicFile | None = AtomicFile(self.path, "--video")
        self.frames = 0

    def _command(self, width: int, height: int) -> list[str]:
        assert self._file is not None
        return [
            self._ffmpeg.get_ffmpeg_exe(),
            "-y",
            "-nostdin",
            "-f", "rawvideo",
            "-pix_fmt", "rgb24",
            "-s", f"{width}x{height}",
            "-r", str(self.fps),
            "-i", "pipe:0",
            "-an",
            "-c:v", "libx264",
            "-pix_fmt", "yuv420p",  # even sides: never rescaled
            "-crf", str(CRF),
            "-v", "error",
            "-f", "mp4",
            str(self._file.tmp),
        ]  # fmt: skip

    def _start(self, width: int, height: int) -> None:
        check_frame_size(width, height)
        # a signal must not arrive between ffmpeg's start and its handle: the
        # cleanup would not end it, and it would write the file once removed
        with signals_deferred():
            try:
                proc = subprocess.Popen(
                    self._command(width, height),
                    stdin=subprocess.PIPE,
                    stdout=subprocess.DEVNULL,
                    stderr=subprocess.PIPE,
                    start_new_session=True,
                )
            except OSError as e:
                raise RenderError(f"--video: cannot start ffmpeg: {e.strerror or e}") from None
            self._proc = proc
        # ffmpeg's messages, kept for the error (a thread: a full pipe would stall ffmpeg)
        self._reader = threading.Thread(target=self._read_log, args=(proc.stderr,), daemon=True)
        self._reader.start()
        self.size = (width, height)

    def _read_log(self, stream) -> None:
        for raw in stream:
            line = raw.decode("utf-8", "replace").strip()
            if line:
                self._log.append(line)
        stream.close()

    def _failure(self, fallback: str) -> WriteError:
        """The reason ffmpeg gave: a system error it names (``No space left on
        device``), else its last message without its ``[mux @ 0x..]`` tag."""
        if self._reader is not None:
            self._reader.join(timeout=5)
        lines = [re.sub(r"^(\[[^]]*\]\s*)+", "", line) for line in self._log]
        lines = [line for line in lines if line and not line.startswith("Last message")]
        system = [e for e in _SYSTEM_ERRORS if any(e in line for line in lines)]
        reason = system[0] if system else lines[-1] if lines else fallback
        return WriteError("--video", self.label, f"ffmpeg failed: {reason}")

    def append(self, frame: np.ndarray) -> None:
        """Add one RGB frame, shape (height, width, 3), uint8."""
        if self._file is None:
            raise ValueError(f"{self.label}: the video is closed")
        frame = np.ascontiguousarray(frame, dtype=np.uint8)
        if frame.ndim != 3 or frame.shape[2] != 3:
            raise ValueError(f"a frame must be (height, width, 3) RGB, not {frame.shape}")
        height, width = frame.shape[:2]
        if self._proc is None:
            self._start(width, height)
        elif (width, height) != self.size:
            raise ValueError(f"frame size {width}x{height} differs from the first {self.size}")
        assert self._proc is not None and self._proc.stdin is not None
        try:
            self._proc.stdin.write(memoryview(frame).cast("B"))
        except OSError as e:  # ffmpeg has stopped (e.g. the disk is full)
            self._proc.wait()
            raise self._failure(_reason_of(e)) from None
        self.frames += 1

    def _stop(self) -> None:
        """End ffmpeg now (the file is discarded)."""
        proc = self._proc
        if proc is None:
            return
        with contextlib.suppress(OSError):
            proc.kill()
        with contextlib.suppress(OSError):
            proc.stdin.close()
        proc.wait()

    def _finish(self) -> None:
        """Let ffmpeg write the file's end and check that it did."""
        proc = self._proc
        if proc is None:
            return
        with contextlib.suppress(OSError):  # ffmpeg ended early: its status says why
            proc.stdin.close()
        try:
            status = proc.wait()
        except BaseException:
            self._stop()
            raise
        if status != 0:
            raise self._failure(f"exit status {status}")

    def close(self, *, keep: bool = True) -> None:
        """Finish the file; ``keep=False`` discards it (e.g. after an error).

        :class:`~apf_mujoco.output.WriteError` when ffmpeg could not write it.
        """
        file = self._file
        if file is None:
            return
        self._file = None
        try:
            if keep and self.frames:
                self._finish()
            else:
                self._stop()
        except BaseException:
            file.discard()
            raise
        finally:
            self._proc = None
        if keep and self.frames:
            file.commit()
        else:
            file.discard()

    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close(keep=exc_type is None)

    def __del__(self) -> None:  # never leave ffmpeg or a temp file behind
        # try/except, not contextlib: at interpreter exit the module may be gone
        try:  # noqa: SIM105
            self.close(keep=False)
        except Exception:
            pass


def _reason_of(err: OSError) -> str:
    return err.strerror or str(err) or type(err).__name__


class VideoObserver:
    """An episode observer that renders a frame every ``1/fps`` simulated seconds.

    Pass it as ``run_episode(..., observer=VideoObserver(...))``; it overlays
    the plan being followed at each frame (replanning runs show the current
    plan) and names ``planner`` in the frame's text. Close it to finish the file.

    ``progress``: ``False`` shows none; ``None`` (default) or ``True`` show the
    episode's progress on stderr (:class:`~apf_mujoco.sim.progress.EpisodeProgress`:
    a bar on a terminal, a plain line every few seconds otherwise), against its
    expected length (at most ``time_limit``).
    """

    def __init__(
        self,
        path: str | os.PathLike,
        *,
        width: int = 640,
        height: int = 480,
        fps: int = 30,
        camera: str = "top_down",
        show_rays: bool = False,
        progress: bool | None = None,
        time_limit: float | None = None,
        planner: str | None = None,
    ) -> None:
        _check_camera(camera)
        check_frame_size(width, height)
        self.path = Path(path)
        self.fps = fps
        self.width, self.height, self.camera, self.show_rays = width, height, camera, show_rays
        self.planner = planner
        self._renderer: EpisodeRenderer | None = None
        self._writer = VideoWriter(path, fps)
        self._next = 0.0
        self._plan = None
        self._progress = (
            None
            if progress is False
            else EpisodeProgress(self.path.name, enabled=progress, time_limit=time_limit)
        )

    @property
    def frames(self) -> int:
        return self._writer.frames

    def __call__(self, scene: Scene, plan) -> None:
        if self._progress is not None:
            self._progress(scene, plan)
        if scene.time + 1e-9 < self._next:
            return
        if self._renderer is None:
            self._renderer = EpisodeRenderer(
                scene,
                width=self.width,
                height=self.height,
                camera=self.camera,
                show_rays=self.show_rays,
                planner=self.planner,
            )
        if plan is not self._plan:
            self._plan = plan
            self._renderer.set_plan(plan.path, plan.apf_path)
        self._writer.append(self._renderer.render())
        self._next += 1.0 / self.fps

    def close(self, *, keep: bool = True) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._progress is not None:
            self._progress.close()
            self._progress = None
        self._writer.close(keep=keep)

    def __enter__(self) -> VideoObserver:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close(keep=exc_type is None)


def record_episode(
    scenario,
    case,
    video: str | os.PathLike,
    planner: str = "improved-apf-rs",
    *,
    width: int = 640,
    height: int = 480,
    fps: int = 30,
    camera: str = "top_down",
    show_rays: bool = False,
    progress: bool | None = None,
    **episode_kwargs,
):
    """Run one episode and write it as an MP4; returns the :class:`EpisodeResult`.

    ``progress`` as for :class:`VideoObserver`; ``episode_kwargs`` go to
    :func:`~apf_mujoco.sim.episode.run_episode` (an ``observer`` among them is
    called beside the video's).
    """
    from apf_mujoco.sim.episode import run_episode
    from apf_mujoco.sim.progress import chain_observers

    extra = episode_kwargs.pop("observer", None)
    with VideoObserver(
        video,
        width=width,
        height=height,
        fps=fps,
        camera=camera,
        show_rays=show_rays,
        progress=progress,
        time_limit=case.time_limit,
        planner=planner,
    ) as obs:
        result = run_episode(
            scenario, case, planner, observer=chain_observers(obs, extra), **episode_kwargs
        )
    return result
