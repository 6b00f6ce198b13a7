"""One world of a sweep: generate it, plan or drive each case, and record the row.

In ``plan`` mode a case is the planner on the static map, geometry only, as
``apf-mujoco plan`` does; a planned path counts as a success only when an
independent check finds it collision-free and joining start and goal
(:func:`~apf_mujoco.bench.family_benchmark.judge_path`), so its ratio is >= 1.
In ``run`` mode the case is driven in MuJoCo, as ``apf-mujoco run`` does
(:func:`apf_mujoco.sim.episode.run_episode`); a drive ends within ``goal_tol``
(0.1 m) of the goal, so a driven ratio may be a little below 1. The optimum
(``optimal_m``) is the family benchmark's
:func:`~apf_mujoco.bench.family_benchmark.visibility_shortest_path` on the
static map, within ``optimum_time_limit`` seconds; ``optimum_status`` says
``ok``, ``timeout``, ``unreachable`` or ``skipped`` (and then there is no ratio).
"""

from __future__ import annotations

import dataclasses
import math
import socket
import statistics
import time
import zlib
from collections.abc import Mapping, Sequence
from typing import Any

from apf_mujoco import __version__
from apf_mujoco.bench.sweep.grid import SweepError, WorldKey
from apf_mujoco.bench.sweep.rows import SWEEP_FORMAT, _json_safe
from apf_mujoco.bench.sweep.scenario_files import ScenarioFile, file_world, is_file_family
from apf_mujoco.planning.scenario import Tuning


def _seed(*parts: object) -> int:
    """A seed from names only (never from a worker or the order of completion)."""
    return zlib.crc32(repr(parts).encode()) & 0x7FFFFFFF


def _finite(x: Any) -> float | None:
    try:
        v = float(x)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def _optimum(settings: Mapping[str, Any], world: Any, start: Any, goal: Any, upper: float | None):
    """``(length, status, ms)`` of the shortest path; status ``ok``, ``timeout``,
    ``unreachable`` or ``skipped``."""
    if settings["optimum"] == "none":
        return math.nan, "skipped", 0.0
    from apf_mujoco.bench.family_benchmark import visibility_shortest_path

    t0 = time.perf_counter()
    try:
        res = visibility_shortest_path(
            world, start, goal, upper=upper, time_limit=settings["optimum_time_limit_s"]
        )
    except TimeoutError:
        return math.nan, "timeout", (time.perf_counter() - t0) * 1e3
    ms = (time.perf_counter() - t0) * 1e3
    if not res.reachable:
        return math.nan, "unreachable", ms
    return float(res.length), "ok", ms


def _plan_case_record(scn: Any, case: Any, planner: str, world: Any) -> dict[str, Any]:
    """Plan mode: the planner on the static map, the path checked independently."""
    import numpy as np

    from apf_mujoco.bench.family_benchmark import judge_path
    from apf_mujoco.planning.planners import plan_case

    res = plan_case(scn, case, planner, world=world)
    rec: dict[str, Any] = {
        "success": False,
        "reason": res.reason or "failed",
        "collided": False,
        "path_length_m": None,
        "apf_length_m": float(res.apf_length),
        "plan_time_ms": float(res.plan_time_ms),
        "min_clearance_m": None,
        "wall_follows": int(res.wall_follows),
    }
    if res.success:
        start = np.asarray(case.start, dtype=np.float64)
        goal = np.asarray(case.goal, dtype=np.float64)
        ok, why, clearance = judge_path(scn, start, goal, res.path)
        rec["min_clearance_m"] = clearance
        rec["collided"] = why == "collision"
        if ok:
            rec.update(success=True, reason="", path_length_m=float(res.path_length))
        else:
            rec["reason"] = why
    return rec


def _run_case_record(scn: Any, case: Any, planner: str, seed: int) -> dict[str, Any]:
    """Run mode: the case driven in MuJoCo."""
    import numpy as np

    from apf_mujoco.planning.geometry import polyline_length
    from apf_mujoco.sim.episode import run_episode

    ep = run_episode(scn, case, planner, seed=seed)
    planned = np.asarray(ep.planned_path, dtype=np.float64).reshape(-1, 2)
    return {
        "success": bool(ep.success),
        "reason": ep.reason,
        "collided": bool(ep.collided),
        "contacts": [list(c) for c in ep.contacts],
        "path_length_m": float(ep.path_length) if ep.success else None,
        "driven_length_m": float(ep.path_length),
        "planned_length_m": float(polyline_length(planned)) if len(planned) > 1 else 0.0,
        "plan_time_ms": float(ep.plan_time_ms),
        "control_steps": int(ep.n_control_steps),
        "sim_time_s": float(ep.sim_time_s),
        "min_clearance_m": _finite(ep.min_clearance),
        "final_distance_m": _finite(ep.final_distance),
        "n_plans": int(ep.n_plans),
        "replan_ms_median": (
            float(statistics.median(ep.replan_times_ms)) if ep.replan_times_ms else None
        ),
        "wall_rules": list(ep.wall_rules),
        "goal_winding_deg": float(ep.goal_winding_deg),
        "stood_still_s": _stood_still_s(ep),
    }


#: ``stood_still_s``: the robot stands while it stays within this (m) of where it
#: ended (the replanner's own radius of a stall).
STANDING_RADIUS = Tuning().stalled_radius


def _stood_still_s(ep: Any) -> float:
    """How long (simulated s) the robot had stayed within :data:`STANDING_RADIUS` of
    where the episode ended (a run that ends at the time limit standing still shows)."""
    import numpy as np

    path = np.asarray(ep.path, dtype=np.float64).reshape(-1, 2)
    if len(path) < 2 or ep.n_control_steps < 1:
        return 0.0
    away = np.flatnonzero(np.hypot(*(path - path[-1]).T) > STANDING_RADIUS)
    steps = len(path) - 1 - (int(away[-1]) + 1 if len(away) else 0)
    return float(steps * ep.sim_time_s / ep.n_control_steps)


def run_world(
    key: WorldKey | Sequence[Any],
    settings: Mapping[str, Any],
    source: ScenarioFile | None = None,
) -> dict[str, Any]:
    """One world of a sweep: generate it, plan or drive each case, return its row.

    ``key`` is a :class:`WorldKey` (or its fields), ``settings`` those of
    :meth:`~apf_mujoco.bench.sweep.grid.SweepConfig.settings`; a scenario file's
    world (family ``file:<name>``) needs its ``source``, whose every case is run
    (at the key's knowledge level), and its row records the file
    (``scenario_file``, as given) and the SHA-256 of its bytes (``scenario_sha256``).
    The row is a function of these only (but for
    :data:`~apf_mujoco.bench.sweep.rows.TIMING_KEYS`). A world that cannot be
    generated, or a case the planner refuses, is recorded with an ``error``
    message rather than raised.
    """
    key = WorldKey(*key)
    if is_file_family(key.family) and (source is None or source.family != key.family):
        raise SweepError("--scenarios", f"no scenario file given for {key.label()}")
    t0 = time.perf_counter()
    row: dict[str, Any] = {
        "sweep_format": SWEEP_FORMAT,
        **key._asdict(),
        "settings": dict(settings),
        "version": __version__,
        "host": socket.gethostname(),
        "world": None,
        "obstacles": None,
        "cases": [],
    }
    if source is not None:
        row.update(scenario_file=source.path, scenario_sha256=source.sha256)
    try:
        scn = (
            _generate(key, settings)
            if source is None
            else file_world(source.scenario, key.knowledge)
        )
    except ValueError as err:  # GenerationError: no such world within max_tries
        row["error"] = f"{type(err).__name__}: {err}"
        row["wall_time_s"] = time.perf_counter() - t0
        return row
    row["generation_ms"] = (time.perf_counter() - t0) * 1e3
    scn = _with_settings(scn, settings)
    row["world"] = scn.name
    row["obstacles"] = len(scn.obstacles)
    world = _static_map(scn)
    time_limit = settings.get("time_limit_s")
    for case in scn.cases:
        if time_limit is not None:
            case = dataclasses.replace(case, time_limit=float(time_limit))
        row["cases"].append(_case_record(key, settings, scn, case, world))
    row["wall_time_s"] = time.perf_counter() - t0
    return _json_safe(row)


def _generate(key: WorldKey, settings: Mapping[str, Any]) -> Any:
    """The family's scenario of ``key`` (``ValueError`` when it cannot be generated)."""
    from apf_mujoco.bench.families import family_scenario

    return family_scenario(
        key.family,
        size=key.size,
        seed=key.seed,
        n_cases=int(settings["cases"]),
        robot_radius=float(settings["robot_radius"]),
        knowledge=key.knowledge,
        movers=int(settings.get("movers", 0)),
    )


def _with_settings(scn: Any, settings: Mapping[str, Any]) -> Any:
    """``scn`` with the sweep's rule set and switched-off mechanisms."""
    tuning = dataclasses.replace(
        scn.tuning,
        rules=settings["rules"],
        without=scn.tuning.without | frozenset(settings["without"]),
    )
    return dataclasses.replace(scn, tuning=tuning)


def _static_map(scn: Any) -> Any:
    """The static map, for plans and the optimum; its free-space polygons (both ways
    of merging them: the rule sets' reachability checks and the optimum's) made
    here, untimed."""
    from apf_mujoco.planning.world import MERGES, WorldView

    world = WorldView.from_shapes(scn.world_size, scn.robot.radius, scn.obstacles)
    for merge in MERGES:
        world.free_space(0.0, merge=merge)
    return world


def _case_record(
    key: WorldKey, settings: Mapping[str, Any], scn: Any, case: Any, world: Any
) -> dict[str, Any]:
    """One case of the world: planned or driven, then its optimum and ratio."""
    import numpy as np

    start = np.asarray(case.start, dtype=np.float64)
    goal = np.asarray(case.goal, dtype=np.float64)
    rec: dict[str, Any] = {
        "case": case.name,
        "start": start.tolist(),
        "goal": goal.tolist(),
        "straight_m": float(np.hypot(*(goal - start))),
    }
    try:
        if key.mode == "plan":
            rec.update(_plan_case_record(scn, case, key.planner, world))
        else:
            seed = _seed(key.family, key.size, key.seed, case.name)
            rec.update(_run_case_record(scn, case, key.planner, seed))
    except ValueError as err:  # PlannerError: a case the planner refuses
        rec.update(success=False, reason="error", error=f"{type(err).__name__}: {err}")
    # a planned path that passed the independent check bounds the optimum (plan mode);
    # a driven one ends within goal_tol of the goal, so bounds nothing
    upper = rec.get("path_length_m") if key.mode == "plan" else None
    opt, status, opt_ms = _optimum(settings, world, start, goal, upper)
    length = rec.get("path_length_m")
    rec["optimal_m"] = opt
    rec["optimum_status"] = status
    rec["optimum_ms"] = opt_ms
    rec["ratio"] = length / opt if length is not None and math.isfinite(opt) and opt > 0 else None
    return rec
