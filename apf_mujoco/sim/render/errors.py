"""Why rendering is not possible here: :class:`RenderError` (no offscreen OpenGL
context, no ffmpeg to start), and the help text for a missing OpenGL context.

MuJoCo reads ``MUJOCO_GL`` when a renderer is first made (importing
:mod:`apf_mujoco.sim` selects OSMesa when there is no display and the user chose
no backend); this module only reads the variable, to name it in the help.
"""

from __future__ import annotations

import os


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
