"""The OpenGL backend of offscreen frames, chosen when the first renderer is made.

Nothing here runs on import, and nothing in :mod:`apf_mujoco` sets ``MUJOCO_GL`` or
``PYOPENGL_PLATFORM`` on import: a process that never renders (RL training, say) never
loads a GL library. MuJoCo reads ``MUJOCO_GL`` once, when ``import mujoco`` runs, and
PyOpenGL fixes its platform (``PYOPENGL_PLATFORM``) on its first import, so the choice
is made here, by :func:`choose_backend`, when :func:`make_gl_context` is first called:

1. the user's ``MUJOCO_GL``, if set, as it is (``egl``, ``osmesa``, ``glfw`` ...);
2. else ``PYOPENGL_PLATFORM`` when it is ``egl`` or ``osmesa`` (the user's, or set
   by MuJoCo for an earlier renderer of this process): no other can work then;
3. else, on Linux without a display (no ``DISPLAY`` / ``WAYLAND_DISPLAY``), EGL when a
   throw-away child process can render with it (:func:`egl_works`; Mesa's EGL renders
   on the CPU with llvmpipe where there is no GPU), else OSMesa;
4. else (a display, macOS, Windows) MuJoCo's own default (GLFW, CGL ...).

The EGL check runs in a child process because a failed EGL attempt in this one would
leave PyOpenGL fixed to the EGL platform, and OSMesa unusable. Importing MuJoCo's
``mujoco.egl`` / ``mujoco.osmesa`` sets ``PYOPENGL_PLATFORM`` for the backend chosen
(MuJoCo does this itself), at that moment only.
"""

from __future__ import annotations

import ctypes.util
import functools
import os
import subprocess
import sys
import warnings
from collections.abc import Mapping
from typing import Any

import numpy as np

from apf_mujoco.sim.render.errors import RenderError, _gl_help

__all__ = [
    "HEADLESS_BACKENDS",
    "OffscreenRenderer",
    "choose_backend",
    "egl_works",
    "make_gl_context",
]

#: The backends that render without a display, in the order they are tried.
HEADLESS_BACKENDS = ("egl", "osmesa")
#: ``MUJOCO_GL`` values with which MuJoCo renders nothing.
_DISABLED = ("disable", "disabled", "off", "false", "0")
#: Seconds the EGL check may take (a child process that imports MuJoCo).
EGL_CHECK_TIMEOUT = 60.0

_EGL_CHECK = """
import mujoco
from mujoco.egl import GLContext
ctx = GLContext(16, 16)
ctx.make_current()
model = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='0.1'/></worldbody></mujoco>")
mjr = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100)
mjr.free()
ctx.free()
print("egl-ok")
"""


def _has_display(environ: Mapping[str, str]) -> bool:
    return bool(environ.get("DISPLAY") or environ.get("WAYLAND_DISPLAY"))


@functools.cache
def egl_works() -> bool:
    """Whether EGL renders here: checked once per process, in a child process (with
    ``MUJOCO_GL=egl``) that makes an EGL context and a MuJoCo render context."""
    if ctypes.util.find_library("EGL") is None:  # no libEGL: no need to ask a child
        return False
    env = {**os.environ, "MUJOCO_GL": "egl", "PYOPENGL_PLATFORM": "egl"}
    try:
        out = subprocess.run(
            [sys.executable, "-c", _EGL_CHECK],
            env=env,
            capture_output=True,
            text=True,
            timeout=EGL_CHECK_TIMEOUT,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return False
    return out.returncode == 0 and "egl-ok" in out.stdout


def choose_backend(environ: Mapping[str, str] | None = None, platform: str | None = None) -> str:
    """The GL backend the next renderer uses: ``egl``, ``osmesa``, or the user's
    ``MUJOCO_GL`` (lower case), or ``"default"`` (MuJoCo's own choice, a display's).

    ``environ`` and ``platform`` (``sys.platform``) default to this process's.
    """
    environ = os.environ if environ is None else environ
    platform = sys.platform if platform is None else platform
    user = environ.get("MUJOCO_GL", "").strip().lower()
    if user:
        return user
    # set by the user, or by MuJoCo's egl/osmesa module for an earlier renderer
    fixed = environ.get("PYOPENGL_PLATFORM", "").strip().lower()
    if fixed in HEADLESS_BACKENDS:
        return fixed
    if not platform.startswith("linux") or _has_display(environ):
        return "default"
    return "egl" if egl_works() else "osmesa"


def _context_class(backend: str) -> Any:
    """MuJoCo's GLContext class for ``backend`` (imports it: this fixes PyOpenGL)."""
    if backend in _DISABLED:
        raise RenderError(
            f"MUJOCO_GL={backend} turns MuJoCo's rendering off; unset it or set "
            "MUJOCO_GL=egl or MUJOCO_GL=osmesa to render frames."
        )
    if backend == "egl":
        from mujoco.egl import GLContext
    elif backend == "osmesa":
        from mujoco.osmesa import GLContext
    else:  # MuJoCo's choice at its import (GLFW, CGL, WGL), for this MUJOCO_GL
        import mujoco

        GLContext = getattr(mujoco, "GLContext", None)
        if GLContext is None:
            raise RenderError(f"{_gl_help()} (MuJoCo has no GL context for {backend!r})")
    return GLContext


def make_gl_context(width: int, height: int) -> tuple[str, Any]:
    """``(backend, context)``: an OpenGL context of at least ``width`` x ``height``
    pixels, current on this thread, made with :func:`choose_backend`'s backend; a
    :class:`RenderError` saying how to get one when that backend cannot make one."""
    backend = choose_backend()
    try:
        with warnings.catch_warnings():  # GLFW's own warnings would only add noise
            warnings.simplefilter("ignore")
            context = _context_class(backend)(width, height)
            context.make_current()
    except RenderError:
        raise
    except Exception as e:  # an import, a missing library, no device: how to fix it
        raise RenderError(
            f"{_gl_help(backend)} ({type(e).__name__}: {str(e).strip()[:300]})"
        ) from None
    return backend, context


class OffscreenRenderer:
    """RGB frames of a model in an offscreen framebuffer: :class:`mujoco.Renderer`'s
    job, with the GL context of :func:`make_gl_context` (MuJoCo's Renderer takes the
    one MuJoCo chose at its import). :attr:`backend` names the backend used.

    ``width`` x ``height`` must fit the model's offscreen framebuffer
    (``model.vis.global_.offwidth`` / ``offheight``); ``max_geom`` bounds the scene.
    """

    def __init__(self, model: Any, width: int, height: int, max_geom: int) -> None:
        import mujoco

        offwidth, offheight = int(model.vis.global_.offwidth), int(model.vis.global_.offheight)
        if width > offwidth or height > offheight:
            raise ValueError(
                f"frame {width}x{height} exceeds the model's offscreen framebuffer "
                f"{offwidth}x{offheight} (model.vis.global_.offwidth / offheight)"
            )
        self._mjr: Any = None
        self._gl: Any = None
        self.model = model
        self.width, self.height = int(width), int(height)
        self.backend, self._gl = make_gl_context(self.width, self.height)
        try:
            self._mjr = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150)
            mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, self._mjr)
        except Exception as e:
            self.close()
            raise RenderError(
                f"{_gl_help(self.backend)} ({type(e).__name__}: {str(e).strip()[:300]})"
            ) from None
        self.scene = mujoco.MjvScene(model, maxgeom=max_geom)
        self._rect = mujoco.MjrRect(0, 0, self.width, self.height)
        self._camera = mujoco.MjvCamera()
        self._perturb = mujoco.MjvPerturb()

    def update_scene(self, data: Any, camera: str, scene_option: Any) -> None:
        """Update :attr:`scene` from ``data`` as seen by the model's camera ``camera``."""
        import mujoco

        cam_id = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
        if cam_id < 0:
            raise ValueError(f"camera: the model has no camera named {camera!r}")
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._camera.fixedcamid = cam_id
        mujoco.mjv_updateScene(
            self.model,
            data,
            scene_option,
            self._perturb,
            self._camera,
            mujoco.mjtCatBit.mjCAT_ALL.value,
            self.scene,
        )

    def render(self) -> np.ndarray:
        """The scene as an (height, width, 3) uint8 image, top row first."""
        import mujoco

        if self._mjr is None:
            raise RuntimeError("render() after close()")
        self._gl.make_current()
        mujoco.mjr_render(self._rect, self.scene, self._mjr)
        pixels = np.empty((self.height, self.width, 3), dtype=np.uint8)
        mujoco.mjr_readPixels(pixels, None, self._rect, self._mjr)
        return np.ascontiguousarray(pixels[::-1])  # OpenGL's rows run bottom-up

    def close(self) -> None:
        """Free the render and GL contexts (closing twice is allowed)."""
        mjr, gl = self._mjr, self._gl
        self._mjr = self._gl = None
        if mjr is not None:
            gl.make_current()
            mjr.free()
        if gl is not None:
            gl.free()
