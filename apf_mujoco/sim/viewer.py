"""A live view of an episode in MuJoCo's viewer (``apf-mujoco run --viewer``).

:class:`LiveViewer` opens :func:`mujoco.viewer.launch_passive` on a case's
scene and is an episode observer (``run_episode(..., scene=scene,
observer=viewer)``): every ``1/fps`` simulated seconds it draws the overlays
of the videos (:func:`apf_mujoco.sim.render.draw_overlays`: planned RS path,
APF points, driven path, target, robot marker, optionally the rays) into the
viewer's ``user_scn``, writes the case, planner, time and speed and a legend
in the window's corners, and syncs the window.

Pacing: at ``speed`` simulated seconds per wall-clock second (1: real time);
when planning and physics are slower than that, as fast as they go (the clock
is never caught up later, so the view never rushes). ``speed=0``: as fast as
possible throughout. Closing the window stops the view, not the episode: it
runs on to its end as fast as possible, and its result is the same. When
the episode ends the final state stays on screen for ``hold`` seconds.

A window needs a display: :func:`display_problem` says why there is none
(Linux without ``DISPLAY`` or ``WAYLAND_DISPLAY``) before anything is loaded,
and a window that cannot open (GLFW cannot start or make an OpenGL window:
:func:`probe_window`, asked first because MuJoCo's viewer would end the
process; macOS outside ``mjpython``) is a :class:`ViewerError` raised before
the episode starts. Either names ``--video`` as the headless alternative.

This module imports MuJoCo only when a viewer is opened.
"""

from __future__ import annotations

import contextlib
import math
import os
import queue
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from apf_mujoco.planning.planners import PlanResult
    from apf_mujoco.sim.scene import Scene

__all__ = ["HEADLESS_HINT", "LiveViewer", "ViewerError", "display_problem", "probe_window"]

#: The advice every viewer error ends with.
HEADLESS_HINT = "to record the episode headless instead, use --video PATH.mp4"
#: Seconds to wait for the viewer's window to open.
LAUNCH_TIMEOUT = 20.0
#: The legend's colours in words (the window's text has no colour swatches).
COLOUR_NAMES = {
    "rs": "red",
    "apf": "blue",
    "driven": "orange",
    "trail": "light green",
    "rays": "cyan",
    "robot": "magenta",
    "target": "green",
}


class ViewerError(RuntimeError):
    """No viewer window can be shown here; the message says why and names ``--video``."""


def display_problem(
    environ: Mapping[str, str] | None = None, platform: str | None = None
) -> str | None:
    """Why no viewer window can open here, or ``None`` when one may.

    Only what is known without opening a window: on Linux and the BSDs a
    window needs ``DISPLAY`` (X11) or ``WAYLAND_DISPLAY``. Imports nothing.
    """
    environ = os.environ if environ is None else environ
    platform = sys.platform if platform is None else platform
    if platform.startswith(("linux", "freebsd", "openbsd", "netbsd")) and not (
        environ.get("DISPLAY") or environ.get("WAYLAND_DISPLAY")
    ):
        return (
            "--viewer needs a display, and neither DISPLAY nor WAYLAND_DISPLAY is set; "
            + HEADLESS_HINT
        )
    return None


def probe_window(glfw_errors: deque[str]) -> None:
    """Check, from this thread, that GLFW starts and opens an (invisible) OpenGL
    window; :class:`ViewerError` otherwise.

    MuJoCo's viewer cannot report this itself: when GLFW cannot start (an X
    display that does not answer), its window class ends the whole process
    with exit status 1. Asked first, the same failure is one clear message.
    """
    try:
        import glfw
    except Exception as e:  # no glfw package, or its library cannot load
        raise ViewerError(
            f"--viewer cannot load GLFW ({type(e).__name__}: {e}); {HEADLESS_HINT}"
        ) from None

    def why() -> str:
        return f" ({glfw_errors[-1]})" if glfw_errors else ""

    if not glfw.init():
        raise ViewerError(f"--viewer cannot start GLFW{why()}; {HEADLESS_HINT}")
    glfw.default_window_hints()
    glfw.window_hint(glfw.VISIBLE, glfw.FALSE)
    window = glfw.create_window(64, 64, "apf-mujoco", None, None)
    if not window:
        raise ViewerError(f"--viewer cannot open an OpenGL window{why()}; {HEADLESS_HINT}")
    glfw.destroy_window(window)
    glfw.default_window_hints()


def _launch(
    scene: Scene, timeout: float, glfw_errors: deque[str]
) -> tuple[Any, list[threading.Thread]]:
    """``mujoco.viewer.launch_passive`` on ``scene`` and the threads it started, or
    :class:`ViewerError`.

    The viewer opens its window on a thread of its own; when that fails with
    an exception, the thread dies and ``launch_passive`` never returns. So it
    is called from a helper thread with a time-out, and the window thread's
    exception is caught (not printed) while it starts. The window's threads
    are returned so that closing can wait for them: a process that ends while
    the window is still being drawn gets an X error.
    """
    try:
        import mujoco.viewer
    except Exception as e:  # no glfw package, or its library cannot load
        raise ViewerError(
            f"--viewer cannot load MuJoCo's viewer ({type(e).__name__}: {e}); {HEADLESS_HINT}"
        ) from None
    done: queue.Queue[tuple[str, Any]] = queue.Queue()
    previous_hook = threading.excepthook

    def hook(args: threading.ExceptHookArgs) -> None:
        if args.exc_type is SystemExit:
            return
        done.put(("error", args.exc_value))

    def start() -> None:
        try:
            handle = mujoco.viewer.launch_passive(
                scene.model, scene.data, show_left_ui=False, show_right_ui=False
            )
        except BaseException as e:  # a clear error, never a traceback
            done.put(("error", e))
        else:
            done.put(("ok", handle))

    threading.excepthook = hook
    before = set(threading.enumerate())
    try:
        launcher = threading.Thread(target=start, name="apf-viewer-launch", daemon=True)
        launcher.start()
        try:
            kind, value = done.get(timeout=timeout)
        except queue.Empty:
            raise ViewerError(
                f"--viewer: no window opened within {timeout:g} s; {HEADLESS_HINT}"
            ) from None
    finally:
        threading.excepthook = previous_hook
    if kind == "error":
        reason = f"{type(value).__name__}: {value}".strip()
        if glfw_errors:
            reason += f" ({glfw_errors[-1]})"
        raise ViewerError(f"--viewer cannot open a window ({reason}); {HEADLESS_HINT}")
    started = [t for t in threading.enumerate() if t not in before and t is not launcher]
    return value, started


@contextlib.contextmanager
def _glfw_errors_collected(errors: deque[str]):
    """GLFW's errors go to ``errors`` (for our message) instead of Python warnings."""
    try:
        import glfw
    except Exception:  # the launch reports it
        yield
        return

    def collect(code: int, text: bytes | str) -> None:
        if isinstance(text, bytes):
            text = text.decode(errors="replace")
        errors.append(f"GLFW error {code}: {text}")

    previous = None
    with contextlib.suppress(Exception):
        previous = glfw.set_error_callback(collect)
    try:
        yield
    finally:
        with contextlib.suppress(Exception):
            glfw.set_error_callback(previous)


class LiveViewer:
    """Shows an episode live in a MuJoCo viewer window: an episode observer.

    Open it on the scene the episode will run (``run_episode(..., scene=scene,
    observer=viewer)``); the window opens in the constructor, so a display
    problem is a :class:`ViewerError` before any simulation. ``camera``:
    ``"top_down"`` looks straight down at the whole world, ``"tracking"``
    follows the robot (the mouse moves either). ``speed``: simulated seconds
    per wall-clock second, 0 for as fast as possible. ``fps``: window updates
    per simulated second (each waits for the window's current drawing: with
    software OpenGL, tens of milliseconds). ``hold``: seconds the final state
    stays on screen. ``clock`` and ``sleep`` are the wall clock's (tests pass
    fakes).
    """

    def __init__(
        self,
        scene: Scene,
        *,
        planner: str | None = None,
        camera: str = "top_down",
        show_rays: bool = False,
        speed: float = 1.0,
        fps: float = 30.0,
        hold: float = 1.0,
        launch_timeout: float = LAUNCH_TIMEOUT,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        from apf_mujoco.sim.render import CAMERAS, OverlayState, OverlayStyle, metres_per_pixel

        if camera not in CAMERAS:
            raise ValueError(f"camera must be one of {', '.join(CAMERAS)}, not {camera!r}")
        if not (math.isfinite(speed) and speed >= 0):
            raise ValueError(f"speed must be a finite number >= 0, not {speed!r}")
        if not (math.isfinite(fps) and fps > 0):
            raise ValueError(f"fps must be a finite number > 0, not {fps!r}")
        self.scene, self.planner, self.camera = scene, planner, camera
        self.speed, self.fps, self.hold = float(speed), float(fps), float(hold)
        self._clock, self._sleep = clock, sleep
        # overlay sizes as in a 640x480 video of this world from this camera
        self.state = OverlayState(
            OverlayStyle.for_frame(metres_per_pixel(scene, camera, 480), 480, scene.robot_radius),
            show_rays=show_rays,
        )
        self.glfw_errors: deque[str] = deque(maxlen=5)
        self._errors = contextlib.ExitStack()
        self._errors.enter_context(_glfw_errors_collected(self.glfw_errors))
        try:
            if sys.platform != "darwin":  # there GLFW belongs to mjpython's main thread
                probe_window(self.glfw_errors)
            self.handle, self._threads = _launch(scene, launch_timeout, self.glfw_errors)
        except BaseException:
            self._errors.close()
            raise
        self.frames = 0
        self._plan: PlanResult | None = None
        self._next = 0.0
        self._wall0: float | None = None
        self._open = True
        self._set_camera()

    # ------------------------------------------------------------------ window
    @property
    def is_open(self) -> bool:
        """Whether the window is still shown (the user may close it)."""
        if self._open and not self.handle.is_running():
            self._open = False
        return self._open

    def _set_camera(self) -> None:
        import mujoco

        cam = getattr(self.handle, "cam", None)
        if cam is None:
            return
        scene = self.scene
        w, h = scene.scenario.world_size
        opt = getattr(self.handle, "opt", None)
        if opt is not None:  # MuJoCo's yellow rangefinder rays: ours replace them (--rays)
            opt.flags[mujoco.mjtVisFlag.mjVIS_RANGEFINDER] = 0
        with self.handle.lock():
            if self.camera == "tracking":
                cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
                cam.trackbodyid = scene.robot_body_id
                cam.distance = 5.0
                cam.elevation = -50.0
                cam.azimuth = 90.0
            else:  # straight down at the whole world (45 degrees of view: 0.83 m per m)
                cam.type = mujoco.mjtCamera.mjCAMERA_FREE
                cam.lookat[:] = (w / 2.0, h / 2.0, 0.0)
                cam.distance = 1.1 * max(w, h * 4 / 3) / 0.83 + 1.0
                cam.elevation = -90.0
                cam.azimuth = 90.0

    def _texts(self) -> None:
        set_texts = getattr(self.handle, "set_texts", None)
        if set_texts is None:  # MuJoCo before 3.3
            return
        import mujoco

        scene = self.scene
        vx, vy = scene.robot_velocity()
        labels = ["case", "planner", "world", "time", "speed"]
        values = [
            scene.case.name,
            self.planner or "-",
            scene.case.knowledge,
            f"{scene.time:.1f} s",
            f"{math.hypot(vx, vy):.2f} m/s",
        ]
        from apf_mujoco.sim.render import LEGEND

        legend = self.state.legend()
        font = mujoco.mjtFontScale.mjFONTSCALE_150
        with contextlib.suppress(Exception):  # text is a nicety, never an error
            set_texts(
                [
                    (font, mujoco.mjtGridPos.mjGRID_TOPLEFT, "\n".join(labels), "\n".join(values)),
                    (
                        font,
                        mujoco.mjtGridPos.mjGRID_BOTTOMLEFT,
                        "\n".join(LEGEND[k][0] for k in legend),
                        "\n".join(COLOUR_NAMES[k] for k in legend),
                    ),
                ]
            )

    def _show(self) -> None:
        """Draw the overlays into ``user_scn`` and sync the window."""
        from apf_mujoco.sim.render import draw_overlays

        handle = self.handle
        with handle.lock():
            scn = handle.user_scn
            if scn is not None:
                scn.ngeom = 0
                draw_overlays(scn, self.scene, self.state)
        self._texts()
        handle.sync()
        self.frames += 1

    # ------------------------------------------------------------------ observer
    def __call__(self, scene: Scene, plan: PlanResult) -> None:
        t = scene.time
        if t + 1e-9 < self._next or not self._open:
            return
        self._next += 1.0 / self.fps
        if not self.is_open:
            return  # closed by the user: the episode runs on, unseen
        if plan is not self._plan:
            self._plan = plan
            self.state.set_plan(plan.path, plan.apf_path)
        self.state.record(scene)
        self._show()
        self._pace(t)

    def _pace(self, t: float) -> None:
        """Wait until the wall clock has caught up with ``t`` at ``speed``."""
        if self.speed <= 0:
            return
        now = self._clock()
        if self._wall0 is None:
            self._wall0 = now - t / self.speed
        delay = self._wall0 + t / self.speed - now
        if delay > 0:
            self._sleep(delay)
        elif delay < -0.1:  # behind (slow planning): carry on from here, never rush
            self._wall0 -= delay

    def close(self, *, final: bool = True) -> None:
        """Show the final state for ``hold`` seconds (``final``), then close the window."""
        handle = getattr(self, "handle", None)
        if handle is None:
            return
        try:
            if final and self.is_open:
                self.state.record(self.scene)
                self._show()
                if self.speed > 0 and self.hold > 0:
                    self._sleep(self.hold)
        finally:
            self.handle = None
            with contextlib.suppress(Exception):
                handle.close()
            for thread in self._threads:  # the window is gone when they end
                if thread is not threading.current_thread():
                    thread.join(timeout=5.0)
            self._errors.close()

    def __enter__(self) -> LiveViewer:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, *exc: object) -> None:
        self.close(final=exc_type is None)  # an error or Ctrl-C: close at once
