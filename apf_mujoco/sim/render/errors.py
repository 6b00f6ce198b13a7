"""Why rendering is not possible here: :class:`RenderError` (no offscreen OpenGL
context, no ffmpeg to start), and the help text for a missing OpenGL context.

The GL backend is chosen when the first renderer is made
(:mod:`apf_mujoco.sim.render.gl_backend`); this module only reads ``MUJOCO_GL``, to
name it in the help.
"""

from __future__ import annotations

import os


class RenderError(RuntimeError):
    """Rendering is not possible here; the message says how to fix it."""


def _gl_help(backend: str | None = None) -> str:
    """One line: which backend failed and how to get an offscreen OpenGL context."""
    chosen = os.environ.get("MUJOCO_GL") or "unset"
    tried = f" with {backend}" if backend else ""
    return (
        f"cannot create an offscreen OpenGL context{tried} (MUJOCO_GL={chosen}). "
        "Headless rendering needs Mesa's EGL or OSMesa and PyOpenGL (Debian/Ubuntu: "
        "apt-get install libegl1 libegl-mesa0 libgbm1 for EGL, libosmesa6 for OSMesa; "
        "scripts/setup.sh installs both); then unset MUJOCO_GL (EGL is tried, then "
        "OSMesa) or set MUJOCO_GL=egl or MUJOCO_GL=osmesa before Python starts."
    )
