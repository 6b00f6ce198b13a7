"""Overlay geoms added to a :class:`mujoco.MjvScene` (the videos and the live viewer).

From bottom to top: the planned RS path (red), the improved-APF points (blue), a
moving target's trail (light green), the driven path (orange), optionally the
rangefinder rays and hits (cyan), the target (green disc, dark rim) and the
robot marker (magenta disc, dark rim, a dark bar along its heading: the yaw
joint). Paths are flat boxes, one per segment (:func:`polyline_boxes`);
:class:`OverlayState` holds what is drawn and :func:`draw_overlays` draws it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from apf_mujoco.sim.render.style import (
    APF_RGBA,
    DRIVEN_RGBA,
    HIT_RGBA,
    MAX_SEGMENTS,
    OUTLINE_RGBA,
    OVERLAY_HEIGHTS,
    RAY_RGBA,
    ROBOT_RGBA,
    RS_RGBA,
    TARGET_RGBA,
    TRAIL_RGBA,
    OverlayStyle,
)
from apf_mujoco.sim.scene import Scene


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
