"""Regenerate the seed paper's evaluation from scratch: tables, JSON and figures.

Li, Tamura, Yamashita, Asama (2013), *Int. J. Mechatronics and Automation*
3(3), evaluate the improved APF with regression search (RS) in five
experiments; :func:`reproduce` redoes each on our worlds (``paper_like`` and
``dynamic``, packaged in :mod:`apf_mujoco.scenarios`, or read from another folder)
and writes ``results.md`` (Markdown tables), ``results.json`` (the same numbers)
and one PNG per figure into an output folder:

=====================  =====================================================
static (Figs. 13-15)   the ten ``paper_like`` cases: success of the
                       traditional ``apf``; path length of ``improved-apf``,
                       ``improved-apf-rs``, ``bidirectional-apf`` and
                       ``bidirectional-apf-rs``, each
                       over the true shortest path; median plan times; means
                       next to the paper's 32.12 m / 20.06 m and 2.1 / 3.6 ms
                       (C++). ``fig13_paths.png``, ``fig14_path_length.png``,
                       ``fig15_plan_time.png``
peers                  OMPL RRTConnect and RRT* (each + ``simplifyMax``) on the
                       same C-space keeping ``D0`` (:mod:`apf_mujoco.bench.peers`),
                       in the same tables; plus RRT* given our RS plan time
                       ("at equal time")
moving (Fig. 17)       control steps to catch each moving target of
                       ``dynamic.yaml`` in MuJoCo, improved APF with and
                       without RS. ``fig17_time_steps.png``
parameters (Figs.      path length on cases c1-c3 as ``k``, ``eta`` and
22-24)                 ``rho0`` vary. ``fig22_k.png``, ``fig23_eta.png``,
                       ``fig24_rho0.png``
bidirectional (Figs.   bidirectional vs one-way: length and plan-time ratio,
25-26)                 the paper's variant (improved-APF paths compared) and
                       ours (RS paths). ``fig25_bidirectional_length.png``,
                       ``fig26_bidirectional_time.png``
=====================  =====================================================

This module runs the experiments and assembles their numbers;
:mod:`apf_mujoco.bench.report` turns them into ``results.md`` and the figures,
and :mod:`apf_mujoco.bench.paper` holds what the paper reports and compares.

The work is cut into jobs (one per static case, per moving case and planner,
per parameter value, plus the shortest paths) run by a
:class:`~concurrent.futures.ProcessPoolExecutor` (``workers=1``: in this
process). Every random choice is seeded from ``seed`` and the job's name only,
and results are assembled in case order, so the numbers do not depend on
``workers`` -- except what is measured on a clock: plan times, and RRT*, which
runs for a fixed time and so gets further on a faster or idler machine
(:func:`without_timing` strips all of that).

Timing: each job measures its plan times itself, one plan after the other; with
``workers`` processes on a machine with as many cores they run side by side, so
they compete for caches and memory bandwidth (and for the cores, if there are
fewer). ``workers=1`` gives the quietest times.

The output folder is replaced whole, never mixed: the results are written into
a temporary folder beside it, which is renamed into place once complete; an
interrupted (SIGINT, SIGTERM, SIGHUP) or failed run (a full disk, say) removes
that folder, ends the worker processes and leaves the old folder as it was.
Since it is replaced whole, the output folder must be new (or empty) or an
earlier output of reproduce -- nothing in it but :data:`OUTPUT_FILES`, and a
``results.json`` that reproduce wrote -- and never the current directory nor a
folder holding it or the scenarios read; anything else is refused before any work.

Run ``python -m apf_mujoco.bench.reproduce --out DIR [--fast] [--workers N] [--seed S]
[--scenarios DIR]``. ``--fast`` is a smoke run (cases c1-c3, one moving target,
three values per parameter, three repeats, a short RRT* budget) that takes well
under a minute.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import math
import multiprocessing
import os
import platform
import shutil
import signal
import statistics
import sys
import tempfile
import time
import zlib
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, replace
from datetime import datetime
from functools import lru_cache
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from apf_mujoco import __version__, scenarios
from apf_mujoco.bench import report
from apf_mujoco.bench._cli import Parser, int_at_least, no_sigint_in_workers, parse_args
from apf_mujoco.bench.paper import (
    FIGURES,
    MOVING_PLANNERS,
    OURS,
    PAPER,
    PAPER_CITATION,
    PARAM_PLANNERS,
    PEER_LABELS,
    RULES_PLANNERS,
)
from apf_mujoco.bench.report import summary_table
from apf_mujoco.extras import MissingExtraError, require
from apf_mujoco.output import (
    Interrupted,
    OutputError,
    WriteError,
    check_writable,
    forget_temp,
    register_temp,
    remove_temps,
    signals_raise,
    temp_stem,
    write_json,
)
from apf_mujoco.planning.scenario import RULE_SETS, Scenario, ScenarioError, load_scenario

__all__ = [
    "FIGURES",
    "MOVING_SCENARIO",
    "PAPER",
    "STATIC_SCENARIO",
    "RunConfig",
    "build_parser",
    "machine_description",
    "main",
    "reproduce",
    "run_config",
    "scenario_file",
    "summary_table",
    "without_timing",
]

#: The scenarios reproduced (static cases; moving targets), by name: the packaged
#: ones (:mod:`apf_mujoco.scenarios`) unless a folder is given (``--scenarios DIR``).
STATIC_SCENARIO = "paper_like"
MOVING_SCENARIO = "dynamic"
#: RRT* "at equal time" gets our RS plan time, but never less than this (ms).
MIN_EQUAL_TIME_MS = 1.0
#: Keys measured on a clock besides ``*_ms``: stripped by :func:`without_timing`.
TIMING_KEYS: frozenset[str] = frozenset(
    {"meta", "wall_time_s", "time_ratio", "RRTstar", "equal_time"}
)


# ----------------------------------------------------------------------- configuration


@dataclass(frozen=True)
class RunConfig:
    """What one reproduction runs; :func:`run_config` gives the full and fast ones.

    ``static_cases``/``moving_cases`` of ``None`` mean all (the moving cases:
    every case of ``dynamic.yaml`` with a ``target_motion``). ``scenario_dir``
    of ``None`` means the packaged scenarios (see :func:`scenario_file`).
    """

    fast: bool
    seed: int
    static_cases: tuple[str, ...] | None
    moving_cases: tuple[str, ...] | None
    repeats: int  # timed plans per planner and case (warm world view)
    cold_repeats: int  # timed plans on a fresh world view
    rrtconnect_runs: int  # seeds per case
    rrtstar_runs: int  # seeds per case
    rrtstar_budget_s: float
    equal_time_runs: int  # seeds per case
    param_cases: tuple[str, ...]
    param_values: tuple[tuple[str, tuple[float, ...]], ...]
    scenario_dir: Path | None = None

    @property
    def static_file(self) -> Path:
        return scenario_file(STATIC_SCENARIO, self.scenario_dir)

    @property
    def moving_file(self) -> Path:
        return scenario_file(MOVING_SCENARIO, self.scenario_dir)


def scenario_file(name: str, folder: str | os.PathLike[str] | None = None) -> Path:
    """``folder/{name}.yaml``, or the scenario packaged as ``name`` when ``folder`` is None.

    Raises :class:`~apf_mujoco.planning.scenario.ScenarioError` when no such
    scenario is packaged.
    """
    if folder is not None:
        return Path(folder) / f"{name}.yaml"
    packaged = scenarios.path(name)
    if packaged is None:
        known = ", ".join(scenarios.names()) or "none"
        raise ScenarioError(
            name, "", f"no such packaged scenario (packaged: {known}); give a folder of scenarios"
        )
    return packaged


def run_config(
    fast: bool = False, seed: int = 0, scenario_dir: str | os.PathLike[str] | None = None
) -> RunConfig:
    """The full reproduction, or the fast smoke run (< 60 s on 2 cores), on the
    scenarios of ``scenario_dir`` (default: the packaged ones)."""
    full = RunConfig(
        fast=False,
        seed=seed,
        static_cases=None,
        moving_cases=None,
        repeats=20,
        cold_repeats=5,
        rrtconnect_runs=20,
        rrtstar_runs=5,
        rrtstar_budget_s=0.1,
        equal_time_runs=10,
        param_cases=("c1", "c2", "c3"),
        param_values=(
            ("k", (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0)),
            ("eta", (0.5, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0)),
            ("rho0", (0.2, 0.3, 0.4, 0.5, 0.6, 0.8, 1.0, 1.2, 1.5)),
        ),
        scenario_dir=None if scenario_dir is None else Path(scenario_dir),
    )
    if not fast:
        return full
    return dataclasses.replace(
        full,
        fast=True,
        static_cases=("c1", "c2", "c3"),
        moving_cases=("d2",),
        repeats=3,
        cold_repeats=2,
        rrtconnect_runs=3,
        rrtstar_runs=1,
        rrtstar_budget_s=0.02,
        equal_time_runs=3,
        param_values=(
            ("k", (0.1, 0.3, 1.0)),
            ("eta", (0.5, 2.0, 8.0)),
            ("rho0", (0.2, 0.5, 1.5)),
        ),
    )


def machine_description(libraries: Sequence[str] = ("numpy", "numba", "mujoco", "ompl")) -> str:
    """CPU model, core count, Python and the versions of ``libraries`` (those installed)."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    text = f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}"
    versions = []
    for name in libraries:
        try:
            versions.append(f"{name} {metadata.version(name)}")
        except metadata.PackageNotFoundError:
            continue
    return ", ".join([text, *versions])


def _seed(seed: int, *parts: object) -> int:
    """A per-job seed from the run's seed and the job's name (not its worker)."""
    return zlib.crc32(repr((seed, *parts)).encode()) & 0x7FFFFFFF


def _median(xs: Sequence[float]) -> float:
    return float(statistics.median(xs)) if xs else math.nan


def _mean(xs: Sequence[float]) -> float:
    return float(np.mean(xs)) if len(xs) else math.nan


# ----------------------------------------------------------------------------- jobs


@lru_cache(maxsize=8)
def _scenario(path: str) -> Scenario:
    return load_scenario(path)


def _warm_up() -> None:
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


def _worker_init() -> None:
    """A pool worker ignores Ctrl-C (the parent stops the pool), then warms up."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _warm_up()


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
        "length_m": _median(lengths),
        "min_length_m": min(lengths) if lengths else math.nan,
        "lengths_m": lengths,
        "plan_time_ms": _median([r.plan_time_ms for r in runs]),
    }


def _job_optimum(cfg: RunConfig, names: tuple[str, ...]) -> dict[str, Any]:
    """The true shortest paths (one visibility graph for all cases)."""
    from apf_mujoco.bench.shortest_path import shortest_path
    from apf_mujoco.planning.world import WorldView

    scn = _scenario(str(cfg.static_file))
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

    scn = _scenario(str(cfg.static_file))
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
            "plan_time_ms": _median(warm),
            "plan_time_cold_ms": _median(cold),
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
                seed=_seed(cfg.seed, name, tag, i),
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

    scn = _scenario(str(cfg.moving_file))
    case = scn.case(name)
    ep = run_episode(scn, case, planner, seed=_seed(cfg.seed, name, planner))
    return {
        "success": bool(ep.success),
        "reason": ep.reason,
        "collided": bool(ep.collided),
        "n_control_steps": int(ep.n_control_steps),
        "sim_time_s": float(ep.sim_time_s),
        "driven_length_m": float(ep.path_length),
        "n_plans": int(ep.n_plans),
        "median_replan_ms": _median(ep.replan_times_ms),
        "wall_time_s": float(ep.wall_time_s),
    }


def _job_param(cfg: RunConfig, param: str, value: float) -> dict[str, Any]:
    """Figs. 22-24 at one parameter value: both planners on the study's cases."""
    from apf_mujoco.planning.planners import plan
    from apf_mujoco.planning.world import WorldView

    base = _scenario(str(cfg.static_file))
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


Job = tuple[Any, Callable[..., Any], tuple[Any, ...]]


def _run_jobs(jobs: Sequence[Job], workers: int, progress: bool) -> dict[Any, Any]:
    """Run ``(key, fn, args)`` jobs, in order of submission; results by key."""
    from tqdm import tqdm

    show = progress and sys.stderr.isatty()
    bar = tqdm(total=len(jobs), desc="reproduce", unit="job", disable=not show, file=sys.stderr)
    out: dict[Any, Any] = {}
    try:
        if workers <= 1:
            _warm_up()
            for key, fn, args in jobs:
                bar.set_postfix_str(str(key), refresh=False)
                out[key] = fn(*args)
                bar.update()
            return out
        ctx = multiprocessing.get_context("spawn")  # no forking of a threaded parent
        ex = ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_worker_init)
        try:
            with no_sigint_in_workers():
                futures = {ex.submit(fn, *args): key for key, fn, args in jobs}
            for fut in as_completed(futures):
                out[futures[fut]] = fut.result()
                bar.set_postfix_str(str(futures[fut]), refresh=False)
                bar.update()
        except BaseException:  # a failed job, Ctrl-C: no waiting for the rest
            _stop(ex)
            raise
        ex.shutdown()
        return out
    finally:
        bar.close()


def _stop(pool: ProcessPoolExecutor) -> None:
    """Cancel the jobs not started and end the workers now, not after their current job."""
    # The pool's processes are private, but Python < 3.14 has no public way to end them.
    workers = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for process in workers:
        process.terminate()
    for process in workers:
        process.join(timeout=5)
    # the pool's manager thread sees its workers gone and ends; joining it here
    # keeps its exit hook from writing to a closed pipe at interpreter exit
    # ("Exception ignored ... _python_exit" on stderr after a signal)
    pool.shutdown(wait=True)


# --------------------------------------------------------------------------- assembly


def _ratio(length: float, best: float) -> float:
    if not (math.isfinite(length) and math.isfinite(best)) or best <= 0.0:
        return math.nan
    return length / best


def _means(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Means over the cases a planner succeeded in (their count in ``successes``)."""
    ok = [r for r in rows if r["success"]]
    out = {
        "cases": len(rows),
        "successes": len(ok),
        "length_m": _mean([r["length_m"] for r in ok]),
        "ratio": _mean([r["ratio"] for r in ok]),
        "max_ratio": max((r["ratio"] for r in ok), default=math.nan),
        "plan_time_ms": _mean([r["plan_time_ms"] for r in rows]),
    }
    if rows and "plan_time_cold_ms" in rows[0]:
        out["plan_time_cold_ms"] = _mean([r["plan_time_cold_ms"] for r in rows])
    return out


def _peer_row(summary: dict[str, Any], best: float) -> dict[str, Any]:
    return {
        **summary,
        "success": summary["successes"] > 0,
        "ratio": _ratio(summary["length_m"], best),
        "min_ratio": _ratio(summary["min_length_m"], best),
    }


def _static_cases(static_names: Sequence[str], res: dict, with_peers: bool) -> list[dict[str, Any]]:
    """Per static case: the shortest path, ours and (when run) the peers, with ratios."""
    cases = []
    for name in static_names:
        job = res[("static", name)]
        best = res["optimum"][name]["length_m"]
        planners = {
            p: {**row, "ratio": _ratio(row["length_m"], best)} for p, row in job["planners"].items()
        }
        row: dict[str, Any] = {"case": name, "shortest_m": best, "planners": planners}
        row["rules"] = {
            rules: {p: {**r, "ratio": _ratio(r["length_m"], best)} for p, r in rows.items()}
            for rules, rows in job["rules"].items()
        }
        if with_peers:
            row["peers"] = {k: _peer_row(v, best) for k, v in job["peers"].items()}
        cases.append(row)
    return cases


def _static_means(cases: Sequence[dict[str, Any]], with_peers: bool) -> dict[str, Any]:
    means: dict[str, Any] = {p: _means([c["planners"][p] for c in cases]) for p in OURS}
    if with_peers:
        for k in PEER_LABELS:
            means[k] = _means([c["peers"][k] for c in cases])
    means["shortest_m"] = _mean([c["shortest_m"] for c in cases])
    means["rules"] = {
        rules: {p: _means_untimed([c["rules"][rules][p] for c in cases]) for p in RULES_PLANNERS}
        for rules in RULE_SETS
    }
    return means


def _means_untimed(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    ok = [r for r in rows if r["success"]]
    return {
        "cases": len(rows),
        "successes": len(ok),
        "length_m": _mean([r["length_m"] for r in ok]),
        "ratio": _mean([r["ratio"] for r in ok]),
        "max_ratio": max((r["ratio"] for r in ok), default=math.nan),
    }


def _peer_setup(cfg: RunConfig, scn: Scenario, with_peers: bool) -> dict[str, Any]:
    """How the OMPL peers were run, or why they were not."""
    if not with_peers:
        return {"available": False, "note": "OMPL is not installed: pip install ompl"}
    return {
        "available": True,
        "clearance": scn.params.D0,
        "RRTConnect_runs": cfg.rrtconnect_runs,
        "RRTstar_runs": cfg.rrtstar_runs,
        "RRTstar_budget_ms": cfg.rrtstar_budget_s * 1e3,
    }


def _static_section(cfg: RunConfig, static_names: Sequence[str], res: dict) -> dict[str, Any]:
    """Figs. 13-15 and the peers: ``results.json["static"]``."""
    scn = _scenario(str(cfg.static_file))
    with_peers = all(res[("static", n)]["peers"] is not None for n in static_names)
    cases = _static_cases(static_names, res, with_peers)
    return {
        "scenario": scn.name,
        "file": cfg.static_file.name,
        "D0": scn.params.D0,
        "repeats": cfg.repeats,
        "cold_repeats": cfg.cold_repeats,
        "peers": _peer_setup(cfg, scn, with_peers),
        "cases": cases,
        "means": _static_means(cases, with_peers),
        "paper": PAPER,
    }


def _equal_time_section(static: dict[str, Any], res: dict) -> dict[str, Any] | None:
    """RRT* given our RS plan time: ``results.json["equal_time"]`` (None without peers)."""
    if not static["peers"]["available"]:
        return None
    cases = static["cases"]
    eq_cases = []
    for c in cases:
        e = res[("static", c["case"])]["equal_time"]
        eq_cases.append({"case": c["case"], **_peer_row(e, c["shortest_m"])})
    ratios = [
        length / c["shortest_m"]
        for e, c in zip(eq_cases, cases, strict=True)
        for length in e["lengths_m"]
    ]
    return {
        "min_budget_ms": MIN_EQUAL_TIME_MS,
        "runs": sum(e["runs"] for e in eq_cases),
        "successes": sum(e["successes"] for e in eq_cases),
        "median_ratio": _median(ratios),
        "cases": eq_cases,
    }


def _moving_section(cfg: RunConfig, moving_names: Sequence[str], res: dict) -> dict[str, Any]:
    """Fig. 17: ``results.json["moving"]``."""
    dyn = _scenario(str(cfg.moving_file))
    cases = [
        {
            "case": name,
            "knowledge": dyn.case(name).knowledge,
            "planners": {p: res[("moving", name, p)] for p in MOVING_PLANNERS},
        }
        for name in moving_names
    ]
    return {"scenario": dyn.name, "file": cfg.moving_file.name, "cases": cases}


def _parameter_section(cfg: RunConfig, res: dict) -> dict[str, Any]:
    """Figs. 22-24: ``results.json["parameters"]``, one study per parameter."""
    scn = _scenario(str(cfg.static_file))
    keys = [f"{p} {c}" for p in PARAM_PLANNERS for c in cfg.param_cases]
    studies = {}
    for param, values in cfg.param_values:
        per_value = [res[("param", param, v)] for v in values]
        studies[param] = {
            "values": list(values),
            "default": getattr(scn.params, param),
            "length_m": {k: [pv[k]["length_m"] for pv in per_value] for k in keys},
            "success": {k: [pv[k]["success"] for pv in per_value] for k in keys},
            "reason": {k: [pv[k]["reason"] for pv in per_value] for k in keys},
        }
    return {"cases": list(cfg.param_cases), "planners": list(PARAM_PLANNERS), "studies": studies}


def _bidirectional_pair(
    case: dict[str, Any], one_way: str = "improved-apf-rs", both: str = "bidirectional-apf-rs"
) -> dict[str, Any]:
    one, bi = case["planners"][one_way], case["planners"][both]
    return {
        "case": case["case"],
        "one_way_m": one["length_m"],
        "bidirectional_m": bi["length_m"],
        "length_ratio": _ratio(bi["length_m"], one["length_m"]),
        "direction": bi["direction"],
        "one_way_ms": one["plan_time_ms"],
        "bidirectional_ms": bi["plan_time_ms"],
        "time_ratio": (
            bi["plan_time_ms"] / one["plan_time_ms"] if one["plan_time_ms"] > 0 else math.nan
        ),
    }


def _bidirectional_section(static_cases: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Figs. 25-26: ``results.json["bidirectional"]``: ``cases``/``means`` ours
    (RS paths compared), ``paper_cases``/``paper_means`` Section 5.2's variant
    (improved-APF paths compared, planner ``bidirectional-apf``)."""

    def means(pairs: list[dict[str, Any]]) -> dict[str, Any]:
        ok_pairs = [b for b in pairs if math.isfinite(b["length_ratio"])]
        return {
            "length_ratio": _mean([b["length_ratio"] for b in ok_pairs]),
            "shorter": sum(b["length_ratio"] < 1.0 - 1e-9 for b in ok_pairs),
            "time_ratio": _mean([b["time_ratio"] for b in pairs]),
        }

    pairs = [_bidirectional_pair(c) for c in static_cases]
    paper = [_bidirectional_pair(c, "improved-apf", "bidirectional-apf") for c in static_cases]
    return {
        "cases": pairs,
        "means": means(pairs),
        "paper_cases": paper,
        "paper_means": means(paper),
    }


def _assemble(
    cfg: RunConfig, static_names: Sequence[str], moving_names: Sequence[str], res: dict
) -> dict[str, Any]:
    """``results.json`` but for ``meta`` and ``figures``, from the jobs' results ``res``."""
    static = _static_section(cfg, static_names, res)
    return {
        "static": static,
        "equal_time": _equal_time_section(static, res),
        "moving": _moving_section(cfg, moving_names, res),
        "parameters": _parameter_section(cfg, res),
        "bidirectional": _bidirectional_section(static["cases"]),
    }


def without_timing(data: Any) -> Any:
    """``data`` without anything measured on a clock (keys ``*_ms``, :data:`TIMING_KEYS`).

    What is left is a function of the scenario files, the code and the seed.
    """
    if isinstance(data, dict):
        return {
            k: without_timing(v)
            for k, v in data.items()
            if not (k in TIMING_KEYS or (isinstance(k, str) and k.endswith("_ms")))
        }
    if isinstance(data, list):
        return [without_timing(v) for v in data]
    return data


# ---------------------------------------------------------------------- output folder


#: Every file reproduce writes into its folder: a folder holding anything else is
#: not an earlier output and is never replaced.
OUTPUT_FILES: frozenset[str] = frozenset({"results.md", "results.json", *FIGURES})
#: Largest ``results.json`` read to tell an earlier output (a full run writes ~100 kB).
MAX_RESULTS_BYTES = 64 * 2**20
_NOT_OURS = "--out: must be a new folder or an earlier reproduce output"


def _check_out_dir(
    out_dir: str | os.PathLike[str], inputs: Sequence[tuple[str, str | os.PathLike[str]]] = ()
) -> Path:
    """The folder to replace (absolute; a symlink is followed), checked before any work.

    The folder is replaced whole, so it must be new (or empty) or an earlier
    output of reproduce: every entry one of :data:`OUTPUT_FILES`, and
    ``results.json`` one that reproduce wrote. Never the current directory nor
    a folder holding it or one of ``inputs`` (``(what, path)`` pairs: the
    scenario files, the ``--scenarios`` folder). Anything else is an
    :class:`~apf_mujoco.output.OutputError`, as is an :class:`OSError` while
    looking (a name too long, say).
    """
    text = os.fspath(out_dir)
    if text in ("", "."):
        why = "an empty path" if not text else "the current directory"
        raise OutputError(f"{_NOT_OURS}; {text!r} is {why}")
    given = Path(text)
    try:
        check_writable(given / "results.json", "--out")  # e.g. a file in the way
        out = Path(os.path.realpath(given) if given.is_symlink() else os.path.abspath(given))
        _check_holds_no_input(out, text, inputs)
        _check_earlier_output(out, text)
        check_writable(out.with_name(f".{temp_stem(out.name)}.new"), "--out")  # beside it
    except OSError as err:
        raise OutputError(f"--out {text!r}: {err.strerror or err}") from None
    return out


def _check_holds_no_input(
    out: Path, shown: str, inputs: Sequence[tuple[str, str | os.PathLike[str]]]
) -> None:
    """:class:`OutputError` when ``out`` is or holds the current directory or an input."""
    real = Path(os.path.realpath(out))
    for what, path in [("the current directory", os.getcwd()), *inputs]:
        inside = Path(os.path.realpath(path))
        if real == inside or real in inside.parents:
            name = what if what == "the current directory" else f"the {what} {str(path)!r}"
            verb = "is" if real == inside else "holds"
            raise OutputError(f"{_NOT_OURS}; {shown!r} {verb} {name}")


def _check_earlier_output(out: Path, shown: str) -> None:
    """:class:`OutputError` unless ``out`` is missing, empty or an earlier output."""
    if not out.is_dir():
        return  # new (a file in the way is refused by check_writable)
    with os.scandir(out) as it:
        entries = sorted(it, key=lambda e: e.name)
    names = {e.name for e in entries}
    for e in entries:
        if e.name not in OUTPUT_FILES or not e.is_file(follow_symlinks=False):
            none = "" if "results.json" in names else " and no results.json"
            raise OutputError(
                f"{_NOT_OURS}; {shown!r} holds {e.name!r}{none}, not a file reproduce writes "
                "(the folder is replaced whole)"
            )
    if entries and "results.json" not in names:
        raise OutputError(f"{_NOT_OURS}; {shown!r} holds no results.json")
    if entries and not _is_results_file(out / "results.json"):
        raise OutputError(
            f"{_NOT_OURS}; {shown!r} holds a results.json that reproduce did not write "
            "(no 'meta' naming the paper, or no 'figures')"
        )


def _is_results_file(path: Path) -> bool:
    """Whether ``path`` is a ``results.json`` that :func:`reproduce` wrote (its ``meta``
    names the paper and the package version, its ``figures`` list the figures)."""
    try:
        with open(path, "rb") as stream:
            raw = stream.read(MAX_RESULTS_BYTES + 1)
        if len(raw) > MAX_RESULTS_BYTES:
            return False
        data = json.loads(raw)
    except (OSError, ValueError, RecursionError):
        return False
    if not isinstance(data, dict):
        return False
    meta = data.get("meta")
    return (
        isinstance(meta, dict)
        and isinstance(meta.get("paper"), str)
        and "package_version" in meta
        and isinstance(data.get("figures"), list)
    )


@contextlib.contextmanager
def _replacing(out: Path, name: str | os.PathLike[str] | None = None) -> Iterator[Path]:
    """Yield a new empty folder beside ``out``; when the block completes it replaces
    ``out`` whole, when it raises it is removed (``out`` is left as it was).

    A write that fails in the block (a full disk) is an :class:`OutputError`
    naming the folder (``name``, default ``out``) and the reason.
    """
    shown = str(out if name is None else name)
    made = [d for d in (out.parent, *out.parent.parents) if not d.exists()]
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{temp_stem(out.name)}.new-", dir=out.parent))
    except OSError as err:
        raise OutputError(f"output folder {shown!r}: {err.strerror or err}") from None
    register_temp(tmp, folder=True)  # removed on a signal, whatever runs then
    try:
        try:
            yield tmp
        except WriteError as err:
            raise OutputError(f"output folder {shown!r}: cannot write: {err.reason}") from None
        except OSError as err:
            reason = err.strerror or str(err)
            raise OutputError(f"output folder {shown!r}: cannot write: {reason}") from None
        umask = os.umask(0)
        os.umask(umask)
        tmp.chmod(0o777 & ~umask)  # mkdtemp makes 0700; results are for sharing
        try:  # what was checked before the run still holds (nothing was put in since)
            _check_earlier_output(out, shown)
        except OSError as err:
            raise OutputError(f"output folder {shown!r}: {err.strerror or err}") from None
        _swap_in(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        for d in made:  # the folders made for it, if still empty
            try:
                d.rmdir()
            except OSError:
                break
        raise
    finally:
        forget_temp(tmp)


def _swap_in(new: Path, out: Path) -> None:
    """Rename ``new`` to ``out``; an existing ``out`` is moved aside first, deleted after."""
    try:
        if not out.exists():
            os.rename(new, out)
            return
        old = Path(tempfile.mkdtemp(prefix=f".{temp_stem(out.name)}.old-", dir=out.parent))
        old.rmdir()  # a free name beside ``out``
        os.rename(out, old)
    except OSError as err:
        raise OutputError(f"output folder {str(out)!r}: {err.strerror or err}") from None
    try:
        os.rename(new, out)
    except BaseException as err:
        os.rename(old, out)
        if isinstance(err, OSError):
            raise OutputError(f"output folder {str(out)!r}: {err.strerror or err}") from None
        raise
    shutil.rmtree(old, ignore_errors=True)


# ------------------------------------------------------------------------------ entry


def _jobs(cfg: RunConfig, static_names: Sequence[str], moving_names: Sequence[str]) -> list[Job]:
    """Every job of a run, the shortest paths first."""
    jobs: list[Job] = [("optimum", _job_optimum, (cfg, tuple(static_names)))]
    jobs += [(("static", n), _job_static, (cfg, n)) for n in static_names]
    jobs += [
        (("moving", n, p), _job_moving, (cfg, n, p)) for n in moving_names for p in MOVING_PLANNERS
    ]
    jobs += [(("param", k, v), _job_param, (cfg, k, v)) for k, vs in cfg.param_values for v in vs]
    return jobs


def _meta(cfg: RunConfig, workers: int) -> dict[str, Any]:
    """``results.json["meta"]``: the paper, the run and the machine (wall time set last)."""
    return {
        "paper": PAPER_CITATION,
        "date": datetime.now().astimezone().isoformat(timespec="seconds"),
        "machine": machine_description(),
        "package_version": __version__,
        "seed": cfg.seed,
        "fast": cfg.fast,
        "workers": workers,
        "timing_note": (
            f"plan times are measured inside {workers} worker process(es), one plan after "
            f"another within a job, while the other workers run their own jobs on "
            f"this {os.cpu_count()}-core machine; RRT* runs for a fixed time, so its "
            "results depend on the machine and its load too"
        ),
        "wall_time_s": math.nan,
    }


def reproduce(
    out_dir: str | os.PathLike[str],
    *,
    fast: bool = False,
    workers: int = 2,
    seed: int = 0,
    progress: bool = True,
    config: RunConfig | None = None,
    scenario_dir: str | os.PathLike[str] | None = None,
    families: bool = False,
) -> dict[str, Any]:
    """Rerun the paper's evaluation into ``out_dir``; return what ``results.json`` holds.

    ``families``: also run the known-map families benchmark
    (:mod:`apf_mujoco.bench.family_benchmark`: mazes, rooms, grids, forests and
    the paper-like world; both rule sets and the OMPL peers side by side) into
    ``families.md`` and ``families.json``; ``results.json["families"]`` holds its summary.

    ``config`` overrides the run chosen by ``fast`` and ``seed`` (see :func:`run_config`);
    ``scenario_dir`` reads ``paper_like.yaml`` and ``dynamic.yaml`` from that
    folder instead of the packaged scenarios. ``out_dir`` is replaced whole
    once every file is written (built in a temporary folder beside it, then
    renamed); a run that fails or is interrupted leaves it as it was. Raises
    :class:`~apf_mujoco.output.OutputError` when ``out_dir`` cannot be written
    or is not a new folder nor an earlier output (see :func:`_check_out_dir`),
    before any work.
    """
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    cfg = config or run_config(fast, seed)
    if scenario_dir is not None:
        cfg = dataclasses.replace(cfg, scenario_dir=Path(scenario_dir))
    inputs = [] if cfg.scenario_dir is None else [("--scenarios folder", cfg.scenario_dir)]
    inputs += [("scenario", cfg.static_file), ("scenario", cfg.moving_file)]
    out = _check_out_dir(out_dir, inputs)
    t0 = time.perf_counter()
    scn = _scenario(str(cfg.static_file))
    dyn = _scenario(str(cfg.moving_file))
    static_names = [c.name for c in scn.select_cases(cfg.static_cases)]
    moving_names = [
        c.name for c in dyn.select_cases(cfg.moving_cases) if c.target_motion is not None
    ]
    res = _run_jobs(_jobs(cfg, static_names, moving_names), workers, progress)
    data: dict[str, Any] = {
        "meta": _meta(cfg, workers),
        "tuning": {scn.name: scn.tuning.as_dict(), dyn.name: dyn.tuning.as_dict()},
        **_assemble(cfg, static_names, moving_names, res),
    }
    plans = {n: res[("static", n)]["plans"]["improved-apf-rs"] for n in static_names}
    optimum = {n: res["optimum"][n]["path"] for n in static_names}
    fam = _families(fast, workers, seed, progress) if families else None
    if fam is not None:
        data["families"] = {"config": fam["config"], "summary": fam["summary"]}
    with _replacing(out, out_dir) as tmp:
        data["figures"] = report.figures(tmp, scn, data, plans, optimum)
        data["meta"]["wall_time_s"] = time.perf_counter() - t0
        (tmp / "results.md").write_text(report.markdown(data), encoding="utf-8")
        write_json(tmp / "results.json", data, "results.json")
        if fam is not None:
            from apf_mujoco.bench.family_benchmark import family_markdown

            (tmp / "families.md").write_text(family_markdown(fam), encoding="utf-8")
            write_json(tmp / "families.json", fam, "families.json")
    return data


def _families(fast: bool, workers: int, seed: int, progress: bool) -> dict[str, Any]:
    """The known-map families benchmark: 20 m worlds (and 50 m unless ``fast``)."""
    from apf_mujoco.bench.family_benchmark import FamilyBenchConfig, run_family_benchmark

    cfg = FamilyBenchConfig(
        sizes=(20.0,) if fast else (20.0, 50.0),
        seeds=(0,) if fast else (0, 1),
        cases=2 if fast else 3,
        planners=("improved-apf-rs", "bidirectional-apf-rs"),
        workers=workers,
        seed=seed,
    )
    return run_family_benchmark(cfg, progress=progress)


def _folder(text: str) -> Path:
    """An argparse ``type``: an existing folder."""
    if not Path(text).is_dir():
        raise argparse.ArgumentTypeError(f"not a folder: {text!r}")
    return Path(text)


def build_parser(prog: str | None = None) -> argparse.ArgumentParser:
    """The argument parser of :func:`main` (errors raise instead of exiting)."""
    parser = Parser(
        prog=prog or "apf-mujoco reproduce",
        description=(
            "Regenerate the paper's tables and figures (Figs. 13-15, 17, 22-26) from scratch."
        ),
    )
    parser.add_argument(
        "--out",
        required=True,
        metavar="DIR",
        help="output folder: a new one, or an earlier reproduce output (replaced whole "
        "once the run is complete; any other folder is refused)",
    )
    parser.add_argument("--fast", action="store_true", help="a smoke run, under a minute")
    parser.add_argument(
        "--workers", type=int_at_least(1), default=2, metavar="N", help="worker processes"
    )
    parser.add_argument("--seed", type=int_at_least(0), default=0, metavar="S", help="random seed")
    parser.add_argument(
        "--scenarios",
        type=_folder,
        metavar="DIR",
        help=f"read {STATIC_SCENARIO}.yaml and {MOVING_SCENARIO}.yaml from DIR "
        "(default: the scenarios packaged with apf_mujoco)",
    )
    parser.add_argument(
        "--families",
        action="store_true",
        help="also benchmark the known-map families (mazes, rooms, grids, forests, "
        "paper-like) with both rule sets and OMPL side by side: families.md, families.json",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    return parser


def main(argv: Sequence[str] | None = None, prog: str | None = None) -> int:
    """``python -m apf_mujoco.bench.reproduce --out DIR [--fast] [--workers N] [--seed S]``.

    0 when done, 2 for bad arguments, an unwritable ``--out`` (also a full disk)
    or a bad scenario file, 128 + the signal number when stopped by SIGINT (130),
    SIGTERM (143) or SIGHUP (129); the old ``--out`` is then left as it was.
    """
    args = parse_args(build_parser(prog), argv)
    if isinstance(args, int):
        return args
    try:
        # the optimum and the figures are part of every run: check their extras first
        require("extremitypathfinder", "bench", "reproduce (the exact optimum)")
        require("matplotlib", "plot", "reproduce (the figures)")
    except MissingExtraError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    try:
        with signals_raise():
            data = reproduce(
                args.out,
                fast=args.fast,
                workers=args.workers,
                seed=args.seed,
                progress=not args.no_progress,
                scenario_dir=args.scenarios,
                families=args.families,
            )
    except (OutputError, ScenarioError, MissingExtraError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as err:  # Ctrl-C, or SIGTERM/SIGHUP (Interrupted)
        remove_temps()
        how = f" by {err.name}" if isinstance(err, Interrupted) else ""
        print(f"error: interrupted{how}; {args.out} is left as it was", file=sys.stderr)
        return err.status if isinstance(err, Interrupted) else 130
    print(summary_table(data))
    files = ["results.md", "results.json", *data["figures"]]
    if "families" in data:
        files += ["families.md", "families.json"]
    print(
        f"\nwrote {len(files)} files to {args.out} in {data['meta']['wall_time_s']:.0f} s: "
        + ", ".join(files)
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
