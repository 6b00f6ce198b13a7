"""Frames of a scene: :class:`EpisodeRenderer`, on an
:class:`~apf_mujoco.sim.render.gl_backend.OffscreenRenderer` (whose GL backend is
chosen when the first one is made).

Each frame it updates the scene from the simulation, adds the overlay geoms
(:mod:`apf_mujoco.sim.render.overlays`) to the :class:`mujoco.MjvScene`,
renders it, and draws the text panel (:mod:`apf_mujoco.sim.render.panel`) on
the image.

Frame sizes: width and height are even numbers of pixels within
:data:`apf_mujoco.output.VIDEO_SIDE` (16..4096); the model's offscreen
framebuffer is grown to the requested size when it is smaller, and the
top-down camera is fitted to the frame's aspect ratio.
"""

from __future__ import annotations

import mujoco
import numpy as np

from apf_mujoco.output import check_frame_size
from apf_mujoco.sim.render.camera import (
    _CAMERA_NAMES,
    _check_camera,
    _fit_top_down,
    metres_per_pixel,
)
from apf_mujoco.sim.render.errors import RenderError, _gl_help
from apf_mujoco.sim.render.gl_backend import OffscreenRenderer
from apf_mujoco.sim.render.overlays import OverlayState, draw_overlays
from apf_mujoco.sim.render.panel import Hud
from apf_mujoco.sim.render.style import LEGEND, OverlayStyle
from apf_mujoco.sim.scene import Scene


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
        # the offscreen framebuffer must be at least as large as the frame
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
        # no GL context: a RenderError saying how to get one
        self._renderer = OffscreenRenderer(
            scene.model, width, height, max_geom=scene.model.ngeom + 3000
        )
        self._backend: str = self._renderer.backend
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
    def gl_backend(self) -> str:
        """The OpenGL backend of the frames: ``egl``, ``osmesa``, the user's ``MUJOCO_GL``,
        or ``default`` (MuJoCo's own, with a display)."""
        return self._backend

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
            raise RenderError(f"{_gl_help(self.gl_backend)} ({type(e).__name__}: {e})") from None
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
