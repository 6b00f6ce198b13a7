"""The replanning part of the map speed benchmark: ms per
:class:`~apf_mujoco.planning.replanning.Replanner` update on a case driven as an
unknown world.

A point robot moves ``max_speed * dt`` (:data:`DT`) along each plan, with a
:data:`RAYS`-ray scan and one update per control step, until it arrives
(within :data:`ARRIVED` of the goal), the replanner ends the episode, or the
steps run out (:func:`replan_timing`).
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any

import numpy as np

from apf_mujoco.bench.measurement import median_or_nan
from apf_mujoco.planning.scenario import Scenario

__all__ = ["ARRIVED", "DT", "RAYS", "replan_timing"]

#: Control step (s) and rangefinder rays of the replanning episode.
DT = 0.05
RAYS = 72
#: The replanning robot has arrived within this distance (m) of the goal.
ARRIVED = 0.05


def replan_timing(scn: Scenario, steps: int, planner: str) -> dict[str, Any]:
    """Drive the first case of ``scn`` as an unknown world with ``planner``, at most
    ``steps`` updates: ms per Replanner update, and how the drive ended."""
    from apf_mujoco.planning.perception import simulate_scan
    from apf_mujoco.planning.replanning import Replanner

    case = dataclasses.replace(scn.cases[0], knowledge="unknown")
    scn_u = dataclasses.replace(scn, cases=(case,))
    rp = Replanner(scn_u, case, planner, tuning=scn_u.tuning)
    q = np.asarray(case.start, dtype=np.float64)
    goal = np.asarray(case.goal, dtype=np.float64)
    step = scn_u.robot.max_speed * DT
    times: list[float] = []
    ended = ""
    for k in range(steps):
        scan = simulate_scan(
            q, scn_u.obstacles, scn_u.sensing.range, RAYS, world_size=scn_u.world_size
        )
        t0 = time.perf_counter()
        res = rp.update(k * DT, q, goal, scan)
        times.append((time.perf_counter() - t0) * 1e3)
        if res.ends_episode:
            ended = res.reason or "ended"
            break
        q = _drive(q, res.path, step)
        if float(np.hypot(*(q - goal))) < ARRIVED:
            ended = "arrived"
            break
    return {
        "case": case.name,
        "updates": len(times),
        "ended": ended or "steps",
        "distance_left_m": float(np.hypot(*(q - goal))),
        "update_ms": times,
        "median_ms": median_or_nan(times),
        "max_ms": max(times) if times else math.nan,
    }


def _drive(q: np.ndarray, path: np.ndarray, dist: float) -> np.ndarray:
    """Where a robot at ``q`` is after ``dist`` m along ``path`` (from its start)."""
    pts = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    here = q.copy()
    left = dist
    for p in pts[1:]:
        d = float(np.hypot(*(p - here)))
        if d >= left:
            return here + (p - here) * (left / d) if d > 0 else here
        left -= d
        here = p.copy()
    return here
