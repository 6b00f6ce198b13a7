"""The jobs of a reproduction: one per static case, per moving case and planner,
per parameter value, plus the shortest paths.

Each job is a module-level function of the :class:`~.config.RunConfig` and its
name, so that a worker process can run it (:mod:`.pool`); every random choice
is seeded from the run's seed and the job's name only
(:func:`~apf_mujoco.bench.measurement.job_seed`), and each job measures its
plan times itself, one plan after the other.
"""

from __future__ import annotations

import math
import signal
from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import Any

from apf_mujoco.bench.measurement import job_seed, median_or_nan
from apf_mujoco.bench.paper import MOVING_PLANNERS, OURS, PARAM_PLANNERS, RULES_PLANNERS
from apf_mujoco.bench.reproduce.config import MIN_EQUAL_TIME_MS, RunConfig, cached_scenario
from apf_mujoco.planning.scenario import RULE_SETS

__all__ = ["Job", "init_worker", "jobs_of_run", "warm_up_process"]

#: A job: ``(key, function, arguments)``; its result is filed under ``key``.
Job = tuple[Any, Callable[..., Any], tuple[Any, ...]]


def warm_up_process() -> None:
    """Load the compiled kernels (and OMPL) so that no timed plan pays for it."""
    from apf_mujoco.bench.peers import ompl_available, plan_ompl
    from apf_mujoco.planning.planners import warm_up
    from apf_mujoco.planning.scenario import Box
    from apf_mujoco.planning.world import WorldView

    warm_up()
    world = WorldView.from_shapes((6.0, 6.0), 0.2, [Box((3.0, 3.0), (0.4, 2.0))])
    world.clearance((1.0, 1.0))
    world.segment_clearance((1.0, 1.0), (2.0, 2.0))
    if ompl_available():
        plan_ompl(world, (1.0, 3.0), (5.0, 3.0), clearance=0.2, seed=0)


def init_worker() -> None:
    """A pool worker ignores Ctrl-C (the parent stops the pool), then warms up."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    warm_up_process()


def _plan_record(res: Any) -> dict[str, Any]:
    return {
        "success": bool(res.success),
        "reason": res.reason,
        "length_m": res.path_length if res.success else math.nan,
        "apf_length_m": res.apf_length if res.success else math.nan,
        "wall_follows": int(res.wall_follows),
        "direction": res.direction,
    }


def _peer_summary(runs: Sequence[Any]) -> dict[str, Any]:
    lengths = [r.length for r in runs if r.success]
    return {
        "runs": len(runs),
        "successes": len(lengths),
        "length_m": median_or_nan(lengths),
        "min_length_m": min(lengths) if lengths else math.nan,
        "lengths_m": lengths,
        "plan_time_ms": median_or_nan([r.plan_time_ms for r in runs]),
    }


def _job_optimum(cfg: RunConfig, names: tuple[str, ...]) -> dict[str, Any]:
    """The true shortest paths (one visibility graph for all cases)."""
    from apf_mujoco.bench.shortest_path import shortest_path
    from apf_mujoco.planning.world import WorldView

    scn = cached_scenario(str(cfg.static_file))
    out = {}
    for name in names:
        case = scn.case(name)
        best = shortest_path(WorldView.for_case(scn, case), case.start, case.goal)
        out[name] = {"length_m": best.length, "path": best.path}
    return out


def _job_static(cfg: RunConfig, name: str) -> dict[str, Any]:
    """Figs. 13-15 and 25-26 for one case: our four planners and the OMPL peers."""
    from apf_mujoco.bench.peers import ompl_available, plan_ompl
    from apf_mujoco.planning.planners import plan
    from apf_mujoco.planning.world import WorldView

    scn = cached_scenario(str(cfg.static_file))
    case = scn.case(name)
    world = WorldView.for_case(scn, case)
    ours: dict[str, Any] = {}
    results: dict[str, Any] = {}
    for p in OURS:
        # the first plan prepares the view (free-space polygons); untimed
        res = plan(world, case.start, case.goal, scn.params, p, scn.tuning)
        warm = [
            plan(world, case.start, case.goal, scn.params, p, scn.tuning).plan_time_ms
            for _ in range(cfg.repeats)
        ]
        cold = []
        for _ in range(cfg.cold_repeats):
            fresh = WorldView.from_shapes(scn.world_size, scn.robot.radius, scn.obstacles)
            cold.append(plan(fresh, case.start, case.goal, scn.params, p, scn.tuning).plan_time_ms)
        ours[p] = {
            **_plan_record(res),
            "plan_time_ms": median_or_nan(warm),
            "plan_time_cold_ms": median_or_nan(cold),
        }
        results[p] = res
    out: dict[str, Any] = {"case": name, "planners": ours, "plans": results, "peers": None}
    out["rules"] = {
        rules: {
            p: _plan_record(
                plan(world, case.start, case.goal, scn.params, p, replace(scn.tuning, rules=rules))
            )
            for p in RULES_PLANNERS
        }
        for rules in RULE_SETS
    }
    if not ompl_available():
        return out
    D0 = scn.params.D0

    def runs(planner: str, n: int, limit: float | None, tag: str) -> list[Any]:
        return [
            plan_ompl(
                world,
                case.start,
                case.goal,
                planner=planner,
                clearance=D0,
                time_limit=limit,
                seed=job_seed(cfg.seed, name, tag, i),
            )
            for i in range(n)
        ]

    budget_ms = max(MIN_EQUAL_TIME_MS, ours["improved-apf-rs"]["plan_time_ms"])
    out["peers"] = {
        "RRTConnect": _peer_summary(runs("RRTConnect", cfg.rrtconnect_runs, None, "rrtc")),
        "RRTstar": {
            **_peer_summary(runs("RRTstar", cfg.rrtstar_runs, cfg.rrtstar_budget_s, "rrts")),
            "budget_ms": cfg.rrtstar_budget_s * 1e3,
        },
    }
    out["equal_time"] = {
        **_peer_summary(runs("RRTstar", cfg.equal_time_runs, budget_ms / 1e3, "equal")),
        "budget_ms": budget_ms,
    }
    return out


def _job_moving(cfg: RunConfig, name: str, planner: str) -> dict[str, Any]:
    """Fig. 17 for one moving-target case and planner: a MuJoCo episode."""
    from apf_mujoco.sim.episode import run_episode

    scn = cached_scenario(str(cfg.moving_file))
    case = scn.case(name)
    ep = run_episode(scn, case, planner, seed=job_seed(cfg.seed, name, planner))
    return {
        "success": bool(ep.success),
        "reason": ep.reason,
        "collided": bool(ep.collided),
        "n_control_steps": int(ep.n_control_steps),
        "sim_time_s": float(ep.sim_time_s),
        "driven_length_m": float(ep.path_length),
        "n_plans": int(ep.n_plans),
        "median_replan_ms": median_or_nan(ep.replan_times_ms),
        "wall_time_s": float(ep.wall_time_s),
    }


def _job_param(cfg: RunConfig, param: str, value: float) -> dict[str, Any]:
    """Figs. 22-24 at one parameter value: both planners on the study's cases."""
    from apf_mujoco.planning.planners import plan
    from apf_mujoco.planning.world import WorldView

    base = cached_scenario(str(cfg.static_file))
    params = base.with_params(**{param: value}).params
    out = {}
    for name in cfg.param_cases:
        case = base.case(name)
        world = WorldView.for_case(base, case)  # the world does not depend on the params
        for p in PARAM_PLANNERS:
            res = plan(world, case.start, case.goal, params, p, base.tuning)
            out[f"{p} {name}"] = {
                "success": bool(res.success),
                "reason": res.reason,
                "length_m": res.path_length if res.success else math.nan,
                "plan_time_ms": res.plan_time_ms,
            }
    return out


def jobs_of_run(
    cfg: RunConfig, static_names: Sequence[str], moving_names: Sequence[str]
) -> list[Job]:
    """Every job of a run, the shortest paths first."""
    jobs: list[Job] = [("optimum", _job_optimum, (cfg, tuple(static_names)))]
    jobs += [(("static", n), _job_static, (cfg, n)) for n in static_names]
    jobs += [
        (("moving", n, p), _job_moving, (cfg, n, p)) for n in moving_names for p in MOVING_PLANNERS
    ]
    jobs += [(("param", k, v), _job_param, (cfg, k, v)) for k, vs in cfg.param_values for v in vs]
    return jobs
