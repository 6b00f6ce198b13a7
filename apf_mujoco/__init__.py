"""apf-mujoco: the improved APF with regression search (Li et al. 2013) on a MuJoCo omni base.

Layout (imports point one way, ``cli`` -> ``bench`` -> ``sim`` -> ``planning``):

* :mod:`apf_mujoco.planning` -- the method, MuJoCo-free;
* :mod:`apf_mujoco.sim` -- the MuJoCo adapter (scene, sensors, tracking, episodes, video);
* :mod:`apf_mujoco.bench` -- evaluation (the paper's experiments, peers, the optimum);
* :mod:`apf_mujoco.cli` -- the ``apf-mujoco`` command.

The names users need most are importable from here; they are loaded on first
use, so ``import apf_mujoco`` imports neither MuJoCo nor the compiled kernels::

    from apf_mujoco import load_scenario, plan_case, run_episode
"""

from __future__ import annotations

import hashlib
import importlib
import os
import sys
from pathlib import Path
from typing import Any

__version__ = "0.2.0"

#: Public name -> module that defines it.
_PUBLIC = {
    "load_scenario": "apf_mujoco.planning.scenario",
    "Scenario": "apf_mujoco.planning.scenario",
    "ScenarioError": "apf_mujoco.planning.scenario",
    "Params": "apf_mujoco.planning.scenario",
    "Tuning": "apf_mujoco.planning.scenario",
    "WorldView": "apf_mujoco.planning.world",
    "plan": "apf_mujoco.planning.planners",
    "plan_case": "apf_mujoco.planning.planners",
    "PlanResult": "apf_mujoco.planning.planners",
    "PLANNERS": "apf_mujoco.planning.planners",
    "Replanner": "apf_mujoco.planning.replanning",
    "run_episode": "apf_mujoco.sim.episode",
    "EpisodeResult": "apf_mujoco.sim.episode",
    "record_episode": "apf_mujoco.sim.render",
}

__all__ = ["__version__", *_PUBLIC]


def __getattr__(name: str) -> Any:
    if name in _PUBLIC:
        return getattr(importlib.import_module(_PUBLIC[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _numba_cache_dir() -> None:
    """Key numba's on-disk cache by the package sources.

    numba only checks a cached function's own file, not the files of the
    functions it calls; a cache per source hash can never serve stale code.
    numba reads the variable when it is first imported: when it was imported
    before this package, its configuration is set too (else the kernels would
    be cached beside the sources, where a changed callee is not noticed).
    """
    if "NUMBA_CACHE_DIR" in os.environ:
        return
    here = Path(__file__).resolve().parent
    h = hashlib.sha1()
    for f in sorted(here.rglob("*.py")):
        h.update(str(f.relative_to(here)).encode())
        h.update(f.read_bytes())
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    path = str(base / "apf-mujoco" / f"numba-{h.hexdigest()[:16]}")
    os.environ["NUMBA_CACHE_DIR"] = path
    config = sys.modules.get("numba.core.config")
    if config is not None and not getattr(config, "CACHE_DIR", ""):
        config.CACHE_DIR = path


_numba_cache_dir()
