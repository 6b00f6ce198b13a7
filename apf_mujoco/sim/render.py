"""Offscreen rendering of episodes to MP4, with planned-path overlays (OSMesa headless).

:class:`EpisodeRenderer` wraps :class:`mujoco.Renderer`: each frame it updates
the scene from the simulation, adds overlay geoms to the
:class:`mujoco.MjvScene` -- the improved-APF points (blue), the RS path (red),
the target's trail (orange) and optionally the rangefinder rays and hits --
and renders it. :class:`VideoWriter` streams frames to an MP4 (H.264, yuv420p)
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
import os
import re
import subprocess
import threading
import warnings
from pathlib import Path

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
from apf_mujoco.sim.scene import WALL_THICKNESS, Scene

CAMERAS = ("top_down", "tracking")
_CAMERA_NAMES = {"top_down": "top_down", "tracking": "robot/tracking"}

APF_RGBA = (0.0, 0.2, 0.95, 1.0)
RS_RGBA = (0.9, 0.0, 0.0, 1.0)
TRAIL_RGBA = (1.0, 0.55, 0.0, 1.0)
RAY_RGBA = (0.1, 0.7, 0.1, 0.5)
HIT_RGBA = (0.0, 0.6, 0.0, 1.0)
#: Height above the floor at which overlays are drawn (below the robot top, above the floor).
OVERLAY_Z = 0.02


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


def _fit_top_down(scene: Scene, aspect: float) -> None:
    """Make the orthographic top-down camera show the whole world at this aspect ratio.

    ``fovy`` of an orthographic camera is the visible height in metres; the
    world and its border walls, plus a margin, must fit both ways.
    """
    cam = mujoco.mj_name2id(scene.model, mujoco.mjtObj.mjOBJ_CAMERA, "top_down")
    if cam < 0:
        return
    w, h = scene.scenario.world_size
    margin = 2.0 * WALL_THICKNESS + 0.4
    scene.model.cam_fovy[cam] = max(h + margin, (w + margin) / aspect)


class EpisodeRenderer:
    """Renders frames of a :class:`Scene` with overlays. Close it (or use ``with``)."""

    def __init__(
        self,
        scene: Scene,
        *,
        width: int = 640,
        height: int = 480,
        camera: str = "top_down",
        show_rays: bool = False,
        antialias: bool = False,
    ) -> None:
        _check_camera(camera)
        check_frame_size(width, height)
        self.scene = scene
        self.camera = _CAMERA_NAMES[camera]
        self.show_rays = show_rays
        model = scene.model
        # Multisampling costs OSMesa (software GL) 4x in fill rate: off unless asked.
        model.vis.quality.offsamples = 4 if antialias else 0
        # mujoco.Renderer needs an offscreen framebuffer at least as large as the frame.
        model.vis.global_.offwidth = max(int(model.vis.global_.offwidth), width)
        model.vis.global_.offheight = max(int(model.vis.global_.offheight), height)
        if camera == "top_down":
            _fit_top_down(scene, width / height)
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
        self.trail: list[np.ndarray] = []

    # ------------------------------------------------------------ overlays
    def set_plan(self, rs_path: np.ndarray | None, apf_path: np.ndarray | None) -> None:
        """The plan to overlay from now on (replanning runs call this every step)."""
        self.rs_path = None if rs_path is None else np.asarray(rs_path, float).reshape(-1, 2)
        self.apf_path = None if apf_path is None else np.asarray(apf_path, float).reshape(-1, 2)

    def _add_polyline(self, pts: np.ndarray, rgba, radius: float, max_segments: int) -> None:
        """Draw a polyline as flat boxes (12 triangles each: far cheaper than capsules)."""
        if len(pts) < 2:
            return
        if len(pts) - 1 > max_segments:  # decimate long APF sequences, keep the ends
            idx = np.unique(np.r_[np.linspace(0, len(pts) - 1, max_segments + 1).astype(int)])
            pts = pts[idx]
        scn = self._renderer.scene
        rgba = np.asarray(rgba, dtype=np.float32)
        a, b = pts[:-1], pts[1:]
        d = b - a
        length = np.hypot(d[:, 0], d[:, 1])
        keep = length > 1e-9
        a, d, length = a[keep], d[keep], length[keep]
        mid = a + d / 2
        c, s = d[:, 0] / length, d[:, 1] / length
        for i in range(len(length)):
            if scn.ngeom >= scn.maxgeom:
                return
            # extend each box by the half width so that joints look continuous
            size = np.array([length[i] / 2 + radius, radius, 0.002])
            mat = np.array([c[i], -s[i], 0.0, s[i], c[i], 0.0, 0.0, 0.0, 1.0])
            g = scn.geoms[scn.ngeom]
            mujoco.mjv_initGeom(
                g, mujoco.mjtGeom.mjGEOM_BOX, size, np.r_[mid[i], OVERLAY_Z], mat, rgba
            )
            g.emission = 0.8  # overlays keep their colour under the scene lights
            scn.ngeom += 1

    def _add_marker(self, p: np.ndarray, z: float, half: float, rgba) -> None:
        scn = self._renderer.scene
        if scn.ngeom >= scn.maxgeom:
            return
        mujoco.mjv_initGeom(
            scn.geoms[scn.ngeom],
            mujoco.mjtGeom.mjGEOM_BOX,
            np.array([half, half, half]),
            np.r_[p, z],
            np.eye(3).ravel(),
            np.asarray(rgba, dtype=np.float32),
        )
        scn.ngeom += 1

    def _add_rays(self) -> None:
        scene = self.scene
        origins = scene.ray_origins()
        dirs = scene.ray_directions()
        dist = scene.rangefinder_distances()
        rng = scene.sensing_range
        z = float(scene.data.site_xpos[scene.rangefinder_site_ids[0], 2])
        for o, u, d in zip(origins, dirs, dist, strict=True):
            end = o + u * (d if np.isfinite(d) else rng)
            self._add_polyline(np.array([o, end]), RAY_RGBA, 0.01, 1)
            if np.isfinite(d):
                self._add_marker(end, z, 0.06, HIT_RGBA)

    # ---------------------------------------------------------------- frames
    def render(self) -> np.ndarray:
        """One RGB frame (height, width, 3) of the current simulation state."""
        self.trail.append(self.scene.target_xy())
        try:
            self._renderer.update_scene(
                self.scene.data, camera=self.camera, scene_option=self._option
            )
        except Exception as e:
            raise RenderError(f"{_gl_help()} ({type(e).__name__}: {e})") from None
        w = self.scene.scenario.world_size
        r = 0.012 * max(w) if self.camera == "top_down" else 0.03
        if len(self.trail) > 1:
            self._add_polyline(np.asarray(self.trail), TRAIL_RGBA, 0.6 * r, 150)
        if self.apf_path is not None:
            self._add_polyline(self.apf_path, APF_RGBA, 0.6 * r, 200)
        if self.rs_path is not None:
            self._add_polyline(self.rs_path, RS_RGBA, r, 200)
        if self.show_rays:
            self._add_rays()
        return self._renderer.render().copy()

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
        with contextlib.suppress(Exception):
            self.close(keep=False)


def _reason_of(err: OSError) -> str:
    return err.strerror or str(err) or type(err).__name__


class VideoObserver:
    """An episode observer that renders a frame every ``1/fps`` simulated seconds.

    Pass it as ``run_episode(..., observer=VideoObserver(...))``; it overlays
    the plan being followed at each frame (replanning runs show the current
    plan). Close it to finish the file.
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
    ) -> None:
        _check_camera(camera)
        check_frame_size(width, height)
        self.path = Path(path)
        self.fps = fps
        self.width, self.height, self.camera, self.show_rays = width, height, camera, show_rays
        self._renderer: EpisodeRenderer | None = None
        self._writer = VideoWriter(path, fps)
        self._next = 0.0
        self._plan = None
        self._bar = None
        if progress is not False:
            from tqdm import tqdm

            self._bar = tqdm(
                total=time_limit,
                unit="sim s",
                desc=self.path.name,
                leave=False,
                disable=None if progress is None else not progress,
                bar_format="{desc}: {n:.1f}/{total:.0f} sim s [{elapsed}]",
            )

    @property
    def frames(self) -> int:
        return self._writer.frames

    def __call__(self, scene: Scene, plan) -> None:
        if scene.time + 1e-9 < self._next:
            return
        if self._renderer is None:
            self._renderer = EpisodeRenderer(
                scene,
                width=self.width,
                height=self.height,
                camera=self.camera,
                show_rays=self.show_rays,
            )
        if plan is not self._plan:
            self._plan = plan
            self._renderer.set_plan(plan.path, plan.apf_path)
        self._writer.append(self._renderer.render())
        self._next += 1.0 / self.fps
        if self._bar is not None:
            self._bar.n = round(scene.time, 1)
            self._bar.refresh()

    def close(self, *, keep: bool = True) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._bar is not None:
            self._bar.close()
            self._bar = None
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
    """Run one episode and write it as an MP4; returns the :class:`EpisodeResult`."""
    from apf_mujoco.sim.episode import run_episode

    with VideoObserver(
        video,
        width=width,
        height=height,
        fps=fps,
        camera=camera,
        show_rays=show_rays,
        progress=progress,
        time_limit=case.time_limit,
    ) as obs:
        result = run_episode(scenario, case, planner, observer=obs, **episode_kwargs)
    return result
