"""``warm_up`` loads every compiled kernel a run calls: none is loaded -- or, on a
fresh install, compiled -- inside a plan's clock or a control step.

A numba kernel called from Python is loaded from the cache (or compiled) at its
first call. The background compile after installing runs
:func:`~apf_mujoco.planning.planners.warm_up` (``compile_kernels``), so a
kernel it misses is compiled, 0.3-1 s, in the first control step or plan that
needs it, and loaded, tens of ms, in every new process. The check drives, in a
fresh process, sensed worlds step by step (a point robot and simulated scans,
no MuJoCo: the replanner is the same) and plans known maps, after
``warm_up()``, and lists every kernel that got a compiled version it did not
have.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from apf_mujoco.planning import kernel_mode

_SCRIPT = r"""
import dataclasses, importlib, json, pkgutil, sys
import numpy as np
import apf_mujoco.planning as P
from numba.core.registry import CPUDispatcher
from apf_mujoco.bench.families import family_scenario
from apf_mujoco.planning.perception import simulate_scan
from apf_mujoco.planning.planners import plan, warm_up
from apf_mujoco.planning.replanning import Replanner
from apf_mujoco.planning.world import WorldView

warm_up()
kernels = {}
for info in pkgutil.walk_packages(P.__path__, "apf_mujoco.planning."):
    for name, obj in vars(importlib.import_module(info.name)).items():
        if isinstance(obj, CPUDispatcher):
            kernels[f"{obj.py_func.__module__}.{obj.py_func.__name__}"] = obj
before = {k: len(d.overloads) for k, d in kernels.items()}

def drive(scn, knowledge, steps):
    case = dataclasses.replace(scn.cases[0], knowledge=knowledge)
    scn = dataclasses.replace(scn, cases=(case,))
    rp = Replanner(scn, case, "improved-apf-rs", tuning=scn.tuning)
    rp.prepare()
    q = np.asarray(case.start, dtype=np.float64)
    goal = np.asarray(case.goal, dtype=np.float64)
    for k in range(steps):
        scan = simulate_scan(q, scn.obstacles, scn.sensing.range, 72, world_size=scn.world_size)
        res = rp.update(0.05 * k, q, goal, scan)
        if res.ends_episode or len(res.path) < 2:
            break
        d = np.diff(res.path, axis=0)
        seg = np.hypot(d[:, 0], d[:, 1])
        along = np.concatenate([[0.0], np.cumsum(seg)])
        s = min(0.05 * scn.robot.max_speed, along[-1])
        i = min(int(np.searchsorted(along, s, side="right")) - 1, len(seg) - 1)
        t = 0.0 if seg[i] == 0 else (s - along[i]) / seg[i]
        q = res.path[i] + t * d[i]
        if np.hypot(*(q - goal)) < 0.1:
            break

for family in ("rooms", "forest", "maze"):
    scn = family_scenario(family, size=20.0, seed=1, n_cases=1)
    for knowledge in ("unknown", "partial"):
        drive(scn, knowledge, 200)
    world = WorldView.for_case(scn, scn.cases[0])
    inflated = dataclasses.replace(scn.tuning, inflation=0.3)
    for tuning in (scn.tuning, inflated):
        plan(world, scn.cases[0].start, scn.cases[0].goal, scn.params, tuning=tuning)
new = {k: [str(s) for s in kernels[k].signatures[before[k]:]]
       for k in kernels if len(kernels[k].overloads) != before[k]}
print(json.dumps(new))
"""


@pytest.mark.skipif(
    kernel_mode.requested_mode() == "interpreted", reason="the kernels' Python source: no loading"
)
def test_every_kernel_a_run_calls_is_loaded_by_warm_up():
    env = dict(os.environ, APF_MUJOCO_KERNELS="compiled")
    out = subprocess.run(
        [sys.executable, "-c", _SCRIPT], capture_output=True, text=True, env=env, timeout=900
    )
    assert out.returncode == 0, out.stderr[-3000:]
    missed = json.loads(out.stdout.strip().splitlines()[-1])
    assert missed == {}, f"kernels warm_up does not load: {missed}"
