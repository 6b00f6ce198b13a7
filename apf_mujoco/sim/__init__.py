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
works, else OSMesa). Simulation itself never needs OpenGL.
"""

from __future__ import annotations

import importlib
from typing import Any

__all__ = [
    "EpisodeContext",
    "EpisodeResult",
    "PathTracker",
    "Scene",
    "build_scene",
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
