"""One world of the families benchmark: every case planned by ours and the peers, judged.

A world job generates the world (:func:`~apf_mujoco.bench.families.family_scenario`),
prepares its free-space polygons (untimed), and plans each case with our
planners under each rule set and with the OMPL peers, keeping the RS margin
``D0`` -- or, where start and goal are connected only through passages
narrower than that, :func:`~apf_mujoco.bench.peers.connecting_clearance`. Each
path is judged independently (:func:`~apf_mujoco.bench.path_check.judge_path`)
and compared with the optimum (:func:`_optimum`), computed given the shortest
path any planner found as an upper bound. A world job is a module-level
function of its config, family, size and seed, so that a worker process can
run it; every seed is derived from names only
(:func:`~apf_mujoco.bench.measurement.job_seed`).
"""

from __future__ import annotations

import dataclasses
import math
import signal
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from apf_mujoco.bench.families import family_scenario
from apf_mujoco.bench.family_benchmark.config import OMPL_LABELS, FamilyBenchConfig, rule_sets
from apf_mujoco.bench.measurement import job_seed
from apf_mujoco.bench.path_check import judge_path
from apf_mujoco.bench.peers import connecting_clearance
from apf_mujoco.bench.shortest_path import visibility_shortest_path
from apf_mujoco.planning.scenario import Case, Scenario
from apf_mujoco.planning.world import MERGES, WorldView

__all__ = ["ompl_ok", "run_world_job"]

#: ``(planner, rules, label, scenario)``: one of our planners under one rule set.
Variant = tuple[str, str | None, str, Scenario]


@dataclass(frozen=True)
class _CaseTask:
    """One case of one world: what its records are made from."""

    scn: Scenario
    world: WorldView
    base: dict[str, Any]  # the fields every record of the world starts with
    case: Case
    start: np.ndarray
    goal: np.ndarray


_OMPL: bool | None = None


def ompl_ok() -> bool:
    """Whether the OMPL bindings can be imported (asked once per process)."""
    global _OMPL
    if _OMPL is None:
        from apf_mujoco.bench.peers import ompl_available

        _OMPL = ompl_available()
    return _OMPL


def _optimum(
    cfg: FamilyBenchConfig, world: WorldView, start: Any, goal: Any, upper: float | None
) -> tuple[float, str, float]:
    """``(length, status, ms)``: status ``ok``, ``timeout``, ``unreachable`` or ``skipped``."""
    if cfg.optimum == "none":
        return math.nan, "skipped", 0.0
    t0 = time.perf_counter()
    try:
        if cfg.optimum == "visibility":
            res = visibility_shortest_path(
                world, start, goal, upper=upper, time_limit=cfg.optimum_time_limit
            )
        else:
            from apf_mujoco.bench.shortest_path import bounded_shortest_path

            with _alarm(cfg.optimum_time_limit):
                res = bounded_shortest_path(world, start, goal, upper=upper)
    except TimeoutError:
        return math.nan, "timeout", (time.perf_counter() - t0) * 1e3
    ms = (time.perf_counter() - t0) * 1e3
    if not res.reachable:
        return math.nan, "unreachable", ms
    return res.length, "ok", ms


class _alarm:  # noqa: N801
    """Raise ``TimeoutError`` after ``seconds`` (SIGALRM; main thread, POSIX only)."""

    def __init__(self, seconds: float) -> None:
        self.seconds = seconds
        self.old: Any = None

    def __enter__(self) -> None:
        if not hasattr(signal, "setitimer"):
            return

        def fire(*_: Any) -> None:
            raise TimeoutError

        self.old = signal.signal(signal.SIGALRM, fire)
        signal.setitimer(signal.ITIMER_REAL, self.seconds)

    def __exit__(self, *exc: Any) -> None:
        if not hasattr(signal, "setitimer"):
            return
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, self.old)


def _labels(cfg: FamilyBenchConfig) -> list[tuple[str, str | None, str]]:
    """``(planner, rules, label)`` of our planners."""
    rules = cfg.rules if cfg.rules is not None else rule_sets()
    out = []
    for p in cfg.planners:
        for r in rules:
            out.append((p, r, p if r is None else f"{p}/{r}"))
    return out


def _variants(cfg: FamilyBenchConfig, scn: Scenario) -> list[Variant]:
    """Our planners, each with the scenario tuned to its rule set."""
    variants = []
    for planner, rules, label in _labels(cfg):
        s = scn
        if rules is not None:
            s = dataclasses.replace(scn, tuning=dataclasses.replace(scn.tuning, rules=rules))
        variants.append((planner, rules, label, s))
    return variants


def _world_job(cfg: FamilyBenchConfig, family: str, size: float, seed: int) -> dict[str, Any]:
    """Everything for one world: its record and one record per case and planner."""
    t0 = time.perf_counter()
    scn = family_scenario(
        family, size=float(size), seed=int(seed), n_cases=cfg.cases, **cfg.options_of(family)
    )
    gen_ms = (time.perf_counter() - t0) * 1e3
    world = WorldView.from_shapes(scn.world_size, scn.robot.radius, scn.obstacles)
    t0 = time.perf_counter()
    # the free-space polygons of both rule sets' reachability checks and the optimum's, untimed
    for merge in MERGES:
        world.free_space(0.0, merge=merge)
    prep_ms = (time.perf_counter() - t0) * 1e3
    base = {"family": family, "size": float(size), "seed": int(seed), "world": scn.name}
    ompl = cfg.ompl and ompl_ok()
    records: list[dict[str, Any]] = []
    cases: list[dict[str, Any]] = []
    variants = _variants(cfg, scn)
    for case in scn.cases:
        task = _CaseTask(
            scn,
            world,
            base,
            case,
            np.asarray(case.start, dtype=np.float64),
            np.asarray(case.goal, dtype=np.float64),
        )
        solvable = bool(world.connected(task.start, task.goal))
        case_recs = _our_records(variants, task)
        if ompl:
            case_recs += _peer_records(cfg, task)
        cases.append(_case_row(cfg, task, solvable, case_recs))
        records.extend(case_recs)
    world_rec = {
        **base,
        "obstacles": len(scn.obstacles),
        "generation_ms": gen_ms,
        "free_space_ms": prep_ms,
        "cases": cases,
    }
    return {"world": world_rec, "records": records}


def _our_records(variants: list[Variant], task: _CaseTask) -> list[dict[str, Any]]:
    """One record per variant of our planners on the task's case."""
    from apf_mujoco.planning.planners import plan_case

    case_recs: list[dict[str, Any]] = []
    for planner, rules, label, s in variants:
        res = plan_case(s, task.case, planner, world=task.world)
        rec = _record(task, label, "ours", planner, rules)
        _judge(rec, task, bool(res.success), res.reason, res.path)
        rec["plan_time_ms"] = float(res.plan_time_ms)
        rec["wall_follows"] = int(res.wall_follows)
        case_recs.append(rec)
    return case_recs


def _peer_records(cfg: FamilyBenchConfig, task: _CaseTask) -> list[dict[str, Any]]:
    """One record per OMPL peer on the task's case, seeded by the world's and the case's names."""
    from apf_mujoco.bench.peers import plan_ompl

    base, start, goal = task.base, task.start, task.goal
    c = connecting_clearance(task.world, start, goal, task.scn.params.D0)
    case_recs: list[dict[str, Any]] = []
    for planner in cfg.ompl_planners:
        peer = plan_ompl(
            task.world,
            start,
            goal,
            planner=planner,
            clearance=c,
            time_limit=cfg.ompl_time_limit,
            seed=job_seed(
                cfg.seed, base["family"], base["size"], base["seed"], task.case.name, planner
            ),
        )
        rec = _record(task, OMPL_LABELS[planner], "ompl", planner, None)
        reason = "" if peer.success else str(peer.status).lower().replace(" ", "_")
        _judge(rec, task, bool(peer.success), reason, peer.path)
        rec["plan_time_ms"] = float(peer.plan_time_ms)
        rec["ompl_clearance_m"] = c
        case_recs.append(rec)
    return case_recs


def _case_row(
    cfg: FamilyBenchConfig, task: _CaseTask, solvable: bool, case_recs: list[dict[str, Any]]
) -> dict[str, Any]:
    """The world record's row of the task's case, with its optimum; sets the records' ratios."""
    start, goal = task.start, task.goal
    ok = [r["length_m"] for r in case_recs if r["success"]]
    opt, status, opt_ms = _optimum(cfg, task.world, start, goal, min(ok) if ok else None)
    for rec in case_recs:
        rec["optimal_m"] = opt
        rec["ratio"] = rec["length_m"] / opt if rec["success"] and opt > 0 else math.nan
    return {
        "case": task.case.name,
        "start": start.tolist(),
        "goal": goal.tolist(),
        "straight_m": float(np.hypot(*(goal - start))),
        "solvable": solvable,
        "optimal_m": opt,
        "optimum_status": status,
        "optimum_ms": opt_ms,
    }


def _record(
    task: _CaseTask, label: str, kind: str, planner: str, rules: str | None
) -> dict[str, Any]:
    return {
        **task.base,
        "case": task.case.name,
        "planner": label,
        "kind": kind,
        "base_planner": planner,
        "rules": rules,
        "obstacles": len(task.scn.obstacles),
        "straight_m": float(np.hypot(*(task.goal - task.start))),
    }


def _judge(
    rec: dict[str, Any], task: _CaseTask, claimed: bool, reason: str, path: np.ndarray
) -> None:
    """Fill success/reason/length/clearance of ``rec`` from what the planner returned."""
    rec["claimed_success"] = claimed
    rec["collided"] = False
    rec["min_clearance_m"] = math.nan
    rec["length_m"] = math.nan
    rec["success"] = False
    rec["reason"] = reason or "failed"
    if not claimed:
        return
    ok, why, clear = judge_path(task.scn, task.start, task.goal, path)
    rec["min_clearance_m"] = clear
    rec["collided"] = why == "collision"
    if not ok:
        rec["reason"] = why
        return
    pts = np.asarray(path, dtype=np.float64)
    rec["success"] = True
    rec["reason"] = ""
    rec["length_m"] = float(np.sum(np.hypot(*np.diff(pts, axis=0).T))) if len(pts) > 1 else 0.0


def run_world_job(args: tuple[FamilyBenchConfig, str, float, int]) -> dict[str, Any]:
    """:func:`_world_job` of ``(config, family, size, seed)``: what the pool runs."""
    return _world_job(*args)
