"""MuJoCo closed loop: scene building, path tracking and episodes.

* :mod:`apf_mujoco.sim.scene` -- :func:`build_scene` turns a scenario case into a MuJoCo
  model (MjSpec; robot from ``models/omni_base.xml``) wrapped in a :class:`Scene`;
* :mod:`apf_mujoco.sim.controller` -- :class:`PathTracker`, pure numpy (no MuJoCo);
* :mod:`apf_mujoco.sim.episode` -- :func:`run_episode`: plan, drive, report;
* :mod:`apf_mujoco.sim.render` -- offscreen frames with overlays and text, MP4 videos;
* :mod:`apf_mujoco.sim.viewer` -- the live viewer window (``run --viewer``);
* :mod:`apf_mujoco.sim.progress` -- progress on stderr (no MuJoCo).

Names are imported lazily, so ``apf_mujoco.sim.controller`` can be used without MuJoCo.

Headless rendering: importing this package sets no GL backend (neither ``MUJOCO_GL``
nor ``PYOPENGL_PLATFORM``); the first renderer chooses one
(:mod:`apf_mujoco.sim.render.gl_backend`: the user's ``MUJOCO_GL``, else EGL where it
works, else OSMesa). Simulation itself never needs OpenGL, but ``import mujoco``
refuses a ``MUJOCO_GL`` it does not know (a ``RuntimeError``): commands that load
MuJoCo check it first with :func:`mujoco_gl_problem`, which imports nothing.
"""

from __future__ import annotations

import importlib
import os
import platform
from collections.abc import Mapping
from typing import Any

__all__ = [
    "EpisodeContext",
    "EpisodeResult",
    "PathTracker",
    "Scene",
    "build_scene",
    "mujoco_gl_problem",
    "polyline_distance",
    "run_episode",
]

_WHERE = {
    "EpisodeContext": "episode",
    "EpisodeResult": "episode",
    "run_episode": "episode",
    "PathTracker": "controller",
    "polyline_distance": "controller",
    "Scene": "scene",
    "build_scene": "scene",
}


def __getattr__(name: str) -> Any:
    if name in _WHERE:
        return getattr(importlib.import_module(f"{__name__}.{_WHERE[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


#: ``MUJOCO_GL`` values ``import mujoco`` accepts everywhere (those that turn rendering
#: off included), and per ``platform.system()`` (MuJoCo's own lists).
_MUJOCO_GL_VALUES = (
    *("", "enable", "enabled", "on", "true", "1", "glfw"),
    *("disable", "disabled", "off", "false", "0"),
)
_MUJOCO_GL_BY_SYSTEM = {"Linux": ("glx", "egl", "osmesa"), "Windows": ("wgl",), "Darwin": ("cgl",)}


def mujoco_gl_problem(
    environ: Mapping[str, str] | None = None, system: str | None = None
) -> str | None:
    """Why ``import mujoco`` would fail on ``MUJOCO_GL`` (one line naming it), or None.

    MuJoCo raises a ``RuntimeError`` on import for a value it does not know (it reads the
    variable lower-cased and stripped); ``environ`` (default ``os.environ``) and
    ``system`` (``platform.system()``) as MuJoCo sees them. Nothing is imported.
    """
    environ = os.environ if environ is None else environ
    system = platform.system() if system is None else system
    value = environ.get("MUJOCO_GL", "").lower().strip()
    valid = _MUJOCO_GL_VALUES + _MUJOCO_GL_BY_SYSTEM.get(system, ())
    if value in valid:
        return None
    headless = " or set MUJOCO_GL=egl or MUJOCO_GL=osmesa" if system == "Linux" else ""
    return (
        f"MUJOCO_GL={environ.get('MUJOCO_GL', '')!r} is not a value MuJoCo accepts "
        f"(here: {', '.join(v for v in valid if v)}); unset it{headless}"
    )
