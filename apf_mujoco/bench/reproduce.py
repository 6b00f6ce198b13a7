"""Regenerate the seed paper's evaluation from scratch: tables, JSON and figures.

Li, Tamura, Yamashita, Asama (2013), *Int. J. Mechatronics and Automation*
3(3), evaluate the improved APF with regression search (RS) in five
experiments; :func:`reproduce` redoes each on our worlds (``../shared/scenarios``)
and writes ``results.md`` (Markdown tables), ``results.json`` (the same numbers)
and one PNG per figure into an output folder:

=====================  =====================================================
static (Figs. 13-15)   the ten ``paper_like`` cases: success of the
                       traditional ``apf``; path length of ``improved-apf``,
                       ``improved-apf-rs`` and ``bidirectional-apf-rs``, each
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
parameters (22-24)     path length on cases c1-c3 as ``k``, ``eta`` and
                       ``rho0`` vary. ``fig22_k.png``, ``fig23_eta.png``,
                       ``fig24_rho0.png``
bidirectional (25-26)  bidirectional vs one-way RS: length and plan-time
                       ratio. ``fig25_bidirectional_length.png``,
                       ``fig26_bidirectional_time.png``
=====================  =====================================================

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

Run ``python -m apf_mujoco.bench.reproduce --out DIR [--fast] [--workers N] [--seed S]``.
``--fast`` is a smoke run (cases c1-c3, one moving target, three values per
parameter, three repeats, a short RRT* budget) that takes well under a minute.
"""

from __future__ import annotations

import argparse
import math
import multiprocessing
import os
import platform
import statistics
import sys
import time
import zlib
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from datetime import datetime
from functools import lru_cache
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from apf_mujoco import __version__
from apf_mujoco.output import OutputError, atomic_path, check_writable, write_json
from apf_mujoco.planning.scenario import Scenario, load_scenario

__all__ = [
    "FIGURES",
    "PAPER",
    "SCENARIO_DIR",
    "RunConfig",
    "machine_description",
    "main",
    "reproduce",
    "run_config",
    "summary_table",
    "without_timing",
]

#: The shared scenario files, beside the repository (``/work/shared/scenarios``).
SCENARIO_DIR = Path(__file__).resolve().parents[3] / "shared" / "scenarios"
PAPER_CITATION = (
    "G. Li, Y. Tamura, A. Yamashita, H. Asama, Effective improved artificial potential "
    "field-based regression search method for autonomous mobile robot path planning, "
    "Int. J. Mechatronics and Automation 3(3), 2013"
)
#: The paper's means over its ten static cases (Figs. 14-15; C++ on its machine).
PAPER: dict[str, dict[str, float]] = {
    "improved-apf": {"length_m": 32.12, "plan_time_ms": 2.1},
    "improved-apf-rs": {"length_m": 20.06, "plan_time_ms": 3.6},
}
OURS: tuple[str, ...] = ("apf", "improved-apf", "improved-apf-rs", "bidirectional-apf-rs")
PEER_LABELS: dict[str, str] = {"RRTConnect": "RRTConnect+simplify", "RRTstar": "RRT*+simplify"}
MOVING_PLANNERS: tuple[str, ...] = ("improved-apf", "improved-apf-rs")
PARAM_PLANNERS: tuple[str, ...] = ("improved-apf", "improved-apf-rs")
PARAM_FIGURES: dict[str, str] = {
    "k": "fig22_k.png",
    "eta": "fig23_eta.png",
    "rho0": "fig24_rho0.png",
}
FIGURES: tuple[str, ...] = (
    "fig13_paths.png",
    "fig14_path_length.png",
    "fig15_plan_time.png",
    "fig17_time_steps.png",
    *PARAM_FIGURES.values(),
    "fig25_bidirectional_length.png",
    "fig26_bidirectional_time.png",
)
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
    every case of ``dynamic.yaml`` with a ``target_motion``).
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
    scenario_dir: Path = SCENARIO_DIR

    @property
    def static_file(self) -> Path:
        return self.scenario_dir / "paper_like.yaml"

    @property
    def moving_file(self) -> Path:
        return self.scenario_dir / "dynamic.yaml"


def run_config(fast: bool = False, seed: int = 0) -> RunConfig:
    """The full reproduction, or the fast smoke run (< 60 s on 2 cores)."""
    if fast:
        return RunConfig(
            fast=True,
            seed=seed,
            static_cases=("c1", "c2", "c3"),
            moving_cases=("d2",),
            repeats=3,
            cold_repeats=2,
            rrtconnect_runs=3,
            rrtstar_runs=1,
            rrtstar_budget_s=0.02,
            equal_time_runs=3,
            param_cases=("c1", "c2", "c3"),
            param_values=(
                ("k", (0.1, 0.3, 1.0)),
                ("eta", (0.5, 2.0, 8.0)),
                ("rho0", (0.2, 0.5, 1.5)),
            ),
        )
    return RunConfig(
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
        res = plan(world, case.start, case.goal, scn.params, p)  # prepares the view; untimed
        warm = [
            plan(world, case.start, case.goal, scn.params, p).plan_time_ms
            for _ in range(cfg.repeats)
        ]
        cold = []
        for _ in range(cfg.cold_repeats):
            fresh = WorldView.from_shapes(scn.world_size, scn.robot.radius, scn.obstacles)
            cold.append(plan(fresh, case.start, case.goal, scn.params, p).plan_time_ms)
        ours[p] = {
            **_plan_record(res),
            "plan_time_ms": _median(warm),
            "plan_time_cold_ms": _median(cold),
        }
        results[p] = res
    out: dict[str, Any] = {"case": name, "planners": ours, "plans": results, "peers": None}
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
            res = plan(world, case.start, case.goal, params, p)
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
        with ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_warm_up) as ex:
            futures = {ex.submit(fn, *args): key for key, fn, args in jobs}
            for fut in as_completed(futures):
                out[futures[fut]] = fut.result()
                bar.set_postfix_str(str(futures[fut]), refresh=False)
                bar.update()
        return out
    finally:
        bar.close()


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


def _assemble(
    cfg: RunConfig, static_names: Sequence[str], moving_names: Sequence[str], res: dict
) -> dict[str, Any]:
    scn = _scenario(str(cfg.static_file))
    dyn = _scenario(str(cfg.moving_file))
    optimum = res["optimum"]
    with_peers = all(res[("static", n)]["peers"] is not None for n in static_names)
    cases = []
    for name in static_names:
        job = res[("static", name)]
        best = optimum[name]["length_m"]
        planners = {
            p: {**row, "ratio": _ratio(row["length_m"], best)} for p, row in job["planners"].items()
        }
        row: dict[str, Any] = {"case": name, "shortest_m": best, "planners": planners}
        if with_peers:
            row["peers"] = {k: _peer_row(v, best) for k, v in job["peers"].items()}
        cases.append(row)
    means: dict[str, Any] = {p: _means([c["planners"][p] for c in cases]) for p in OURS}
    if with_peers:
        for k in PEER_LABELS:
            means[k] = _means([c["peers"][k] for c in cases])
    means["shortest_m"] = _mean([c["shortest_m"] for c in cases])
    static = {
        "scenario": scn.name,
        "file": cfg.static_file.name,
        "D0": scn.params.D0,
        "repeats": cfg.repeats,
        "cold_repeats": cfg.cold_repeats,
        "peers": (
            {
                "available": True,
                "clearance": scn.params.D0,
                "RRTConnect_runs": cfg.rrtconnect_runs,
                "RRTstar_runs": cfg.rrtstar_runs,
                "RRTstar_budget_ms": cfg.rrtstar_budget_s * 1e3,
            }
            if with_peers
            else {"available": False, "note": "OMPL is not installed: pip install ompl"}
        ),
        "cases": cases,
        "means": means,
        "paper": PAPER,
    }

    equal: dict[str, Any] | None = None
    if with_peers:
        eq_cases = []
        for c in cases:
            e = res[("static", c["case"])]["equal_time"]
            eq_cases.append({"case": c["case"], **_peer_row(e, c["shortest_m"])})
        n_runs = sum(e["runs"] for e in eq_cases)
        n_ok = sum(e["successes"] for e in eq_cases)
        ratios = [
            length / c["shortest_m"]
            for e, c in zip(eq_cases, cases, strict=True)
            for length in e["lengths_m"]
        ]
        equal = {
            "min_budget_ms": MIN_EQUAL_TIME_MS,
            "runs": n_runs,
            "successes": n_ok,
            "median_ratio": _median(ratios),
            "cases": eq_cases,
        }

    moving_cases = []
    for name in moving_names:
        case = dyn.case(name)
        moving_cases.append(
            {
                "case": name,
                "knowledge": case.knowledge,
                "planners": {p: res[("moving", name, p)] for p in MOVING_PLANNERS},
            }
        )

    studies = {}
    for param, values in cfg.param_values:
        keys = [f"{p} {c}" for p in PARAM_PLANNERS for c in cfg.param_cases]
        per_value = [res[("param", param, v)] for v in values]
        studies[param] = {
            "values": list(values),
            "default": getattr(scn.params, param),
            "length_m": {k: [pv[k]["length_m"] for pv in per_value] for k in keys},
            "success": {k: [pv[k]["success"] for pv in per_value] for k in keys},
            "reason": {k: [pv[k]["reason"] for pv in per_value] for k in keys},
        }

    bidir = []
    for c in cases:
        one, bi = c["planners"]["improved-apf-rs"], c["planners"]["bidirectional-apf-rs"]
        bidir.append(
            {
                "case": c["case"],
                "one_way_m": one["length_m"],
                "bidirectional_m": bi["length_m"],
                "length_ratio": _ratio(bi["length_m"], one["length_m"]),
                "direction": bi["direction"],
                "one_way_ms": one["plan_time_ms"],
                "bidirectional_ms": bi["plan_time_ms"],
                "time_ratio": (
                    bi["plan_time_ms"] / one["plan_time_ms"]
                    if one["plan_time_ms"] > 0
                    else math.nan
                ),
            }
        )
    ok_pairs = [b for b in bidir if math.isfinite(b["length_ratio"])]
    return {
        "static": static,
        "equal_time": equal,
        "moving": {"scenario": dyn.name, "file": cfg.moving_file.name, "cases": moving_cases},
        "parameters": {
            "cases": list(cfg.param_cases),
            "planners": list(PARAM_PLANNERS),
            "studies": studies,
        },
        "bidirectional": {
            "cases": bidir,
            "means": {
                "length_ratio": _mean([b["length_ratio"] for b in ok_pairs]),
                "shorter": sum(b["length_ratio"] < 1.0 - 1e-9 for b in ok_pairs),
                "time_ratio": _mean([b["time_ratio"] for b in bidir]),
            },
        },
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


# ---------------------------------------------------------------------------- figures


def _figures(out: Path, cfg: RunConfig, data: dict[str, Any], res: dict) -> list[str]:
    from apf_mujoco.bench.plotting import plot_bar_per_case, plot_parameter_study, plot_plans

    scn = _scenario(str(cfg.static_file))
    st = data["static"]
    names = [c["case"] for c in st["cases"]]
    plans = [(scn.case(n), res[("static", n)]["plans"]["improved-apf-rs"]) for n in names]
    optimum = {n: res["optimum"][n]["path"] for n in names if len(res["optimum"][n]["path"]) >= 2}
    plot_plans(
        scn,
        plans,
        out / "fig13_paths.png",
        title=f"{scn.name}: improved APF points (blue), RS paths (red), shortest (green) - Fig. 13",
        optimum=optimum,
    )

    def col(planner: str, key: str) -> list[float]:
        return [c["planners"][planner][key] for c in st["cases"]]

    def peer(name: str, key: str) -> list[float]:
        return [c["peers"][name][key] for c in st["cases"]]

    lengths = {
        "improved APF": col("improved-apf", "length_m"),
        "improved APF + RS": col("improved-apf-rs", "length_m"),
        "bidirectional APF + RS": col("bidirectional-apf-rs", "length_m"),
    }
    times = {k: col(p, "plan_time_ms") for k, p in zip(lengths, OURS[1:], strict=True)}
    if st["peers"]["available"]:
        for k, label in PEER_LABELS.items():
            lengths[label] = peer(k, "length_m")
            times[label] = peer(k, "plan_time_ms")
    lengths["shortest path"] = [c["shortest_m"] for c in st["cases"]]
    plot_bar_per_case(
        names,
        lengths,
        out / "fig14_path_length.png",
        ylabel="path length [m]",
        title=f"Path length per case (Fig. 14), {scn.name}",
    )
    plot_bar_per_case(
        names,
        times,
        out / "fig15_plan_time.png",
        ylabel="median plan time [ms] (log)",
        title="Planning time per case (Fig. 15), warm world view",
        logy=True,
    )

    mv = data["moving"]["cases"]
    steps = {
        p: [
            c["planners"][p]["n_control_steps"] if c["planners"][p]["success"] else math.nan
            for c in mv
        ]
        for p in MOVING_PLANNERS
    }
    plot_bar_per_case(
        [c["case"] for c in mv],
        steps,
        out / "fig17_time_steps.png",
        ylabel="control steps (20 Hz) to reach the target",
        title="Moving target (Fig. 17), MuJoCo closed loop",
    )

    for param, fig in PARAM_FIGURES.items():
        study = data["parameters"]["studies"].get(param)
        if study is None:
            continue
        plot_parameter_study(
            study["values"],
            study["length_m"],
            out / fig,
            xlabel=f"{param} (default {study['default']:g})",
            ylabel="path length [m]",
            title=f"Path length vs {param} (Fig. {22 + list(PARAM_FIGURES).index(param)})",
        )

    bd = data["bidirectional"]["cases"]
    plot_bar_per_case(
        [b["case"] for b in bd],
        {
            "one-way improved APF + RS": [b["one_way_m"] for b in bd],
            "bidirectional APF + RS": [b["bidirectional_m"] for b in bd],
        },
        out / "fig25_bidirectional_length.png",
        ylabel="path length [m]",
        title="Bidirectional vs one-way path length (Fig. 25)",
    )
    plot_bar_per_case(
        [b["case"] for b in bd],
        {"bidirectional / one-way": [b["time_ratio"] for b in bd]},
        out / "fig26_bidirectional_time.png",
        ylabel="plan time ratio",
        title="Bidirectional / one-way planning time (Fig. 26)",
    )
    return [f for f in FIGURES if (out / f).exists()]


# ---------------------------------------------------------------------------- markdown


def _f(x: Any, nd: int = 2) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return f"{x:.{nd}f}"


def _len_cell(row: dict[str, Any]) -> str:
    if not row["success"]:
        return f"failed ({row.get('reason') or 'no path'})"
    return f"{_f(row['length_m'])} ({_f(row['ratio'], 3)})"


def _times(row: dict[str, Any]) -> str:
    return f"{_f(row['plan_time_ms'], 3)} / {_f(row['plan_time_cold_ms'], 3)}"


def _table(head: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return lines


def _markdown(data: dict[str, Any]) -> str:
    meta, st = data["meta"], data["static"]
    peers = st["peers"]["available"]
    peer_keys = list(PEER_LABELS) if peers else []
    L: list[str] = [
        "# Reproduction: improved APF-based regression search",
        "",
        f"Paper: {PAPER_CITATION}.",
        "",
        f"* date: {meta['date']}",
        f"* machine: {meta['machine']}",
        f"* apf-mujoco {meta['package_version']}, seed {meta['seed']}, "
        f"{'fast (smoke) run' if meta['fast'] else 'full run'}, {meta['workers']} worker(s), "
        f"{meta['wall_time_s']:.0f} s",
        f"* timing: {meta['timing_note']}",
        "",
        "Lengths are metres, with the ratio to the true shortest collision-free path of "
        "the robot centre in C-space in brackets (visibility graph; a lower bound, so "
        "every ratio is >= 1). Means are over the cases a planner succeeded in.",
        "",
        "## Static cases (Figs. 13-15)",
        "",
        f"`{st['file']}`, {len(st['cases'])} cases. Plan times: median of {st['repeats']} "
        f"plans on a prepared world view (warm, as in replanning) / median of "
        f"{st['cold_repeats']} on a fresh one (cold: free-space polygons built inside the "
        "timing).",
        "",
    ]
    if peers:
        p = st["peers"]
        L += [
            "OMPL peers (`apf_mujoco.bench.peers`): same C-space, "
            f"clearance D0 = {p['clearance']:g} m "
            "(start and goal exempt), exact segment checks; RRTConnect until its first "
            f"solution, RRT* for {p['RRTstar_budget_ms']:g} ms, both then `simplifyMax`. "
            f"Median over {p['RRTConnect_runs']} / {p['RRTstar_runs']} seeds.",
            "",
        ]
    else:
        L += [f"OMPL peers: {st['peers']['note']}.", ""]
    head = ["case", "shortest m", "apf", *OURS[1:], *(PEER_LABELS[k] for k in peer_keys)]
    rows = []
    for c in st["cases"]:
        apf = c["planners"]["apf"]
        cells = [
            c["case"],
            _f(c["shortest_m"]),
            "ok" if apf["success"] else f"fail ({apf['reason']})",
        ]
        cells += [_len_cell(c["planners"][p]) for p in OURS[1:]]
        cells += [_len_cell(c["peers"][k]) for k in peer_keys]
        rows.append(cells)
    m = st["means"]

    def mean_cell(k: str) -> str:
        s = m[k]
        n = "" if s["successes"] == s["cases"] else f", {s['successes']} cases"
        return f"{_f(s['length_m'])} ({_f(s['ratio'], 3)}{n})"

    rows.append(
        [
            "**mean**",
            _f(m["shortest_m"]),
            f"{m['apf']['successes']}/{m['apf']['cases']} ok",
            *(mean_cell(p) for p in OURS[1:]),
            *(mean_cell(k) for k in peer_keys),
        ]
    )
    rows.append(
        [
            "paper (its map)",
            "-",
            "-",
            f"{PAPER['improved-apf']['length_m']:.2f}",
            f"{PAPER['improved-apf-rs']['length_m']:.2f}",
            "-",
            *("-" for _ in peer_keys),
        ]
    )
    L += ["### Path length (Fig. 14)", "", *_table(head, rows), ""]

    head = ["case", *OURS, *(PEER_LABELS[k] for k in peer_keys)]
    rows = []
    for c in st["cases"]:
        cells = [c["case"]]
        cells += [_times(c["planners"][p]) for p in OURS]
        cells += [_f(c["peers"][k]["plan_time_ms"], 1) for k in peer_keys]
        rows.append(cells)
    rows.append(
        [
            "**mean**",
            *(_times(m[p]) for p in OURS),
            *(_f(m[k]["plan_time_ms"], 1) for k in peer_keys),
        ]
    )
    rows.append(
        [
            "paper (C++)",
            "-",
            f"{PAPER['improved-apf']['plan_time_ms']:.1f}",
            f"{PAPER['improved-apf-rs']['plan_time_ms']:.1f}",
            "-",
            *("-" for _ in peer_keys),
        ]
    )
    L += [
        "### Plan time, ms (Fig. 15): ours warm / cold; OMPL whole call",
        "",
        *_table(head, rows),
        "",
        "![Fig. 13](fig13_paths.png)",
        "",
        "![Fig. 14](fig14_path_length.png) ![Fig. 15](fig15_plan_time.png)",
        "",
    ]

    eq = data["equal_time"]
    if eq is not None:
        ours_rs = m["improved-apf-rs"]
        budgets = [c["budget_ms"] for c in eq["cases"]]
        L += [
            "### At equal time",
            "",
            f"Given each case's improved-apf-rs median plan time as its budget (at least "
            f"{eq['min_budget_ms']:g} ms; here {min(budgets):.2f}-{max(budgets):.2f} ms), "
            f"RRT*+simplify found a path in {eq['successes']} of {eq['runs']} runs "
            f"({len(eq['cases'])} cases x {eq['cases'][0]['runs']} seeds), median ratio to the "
            f"optimum {_f(eq['median_ratio'], 3)}; improved-apf-rs succeeded in "
            f"{ours_rs['successes']}/{ours_rs['cases']} cases with mean ratio "
            f"{_f(ours_rs['ratio'], 3)}. (An RRT* call takes longer than its budget: "
            "set-up and simplification come on top.)",
            "",
            *_table(
                ["case", "budget ms", "RRT* successes", "median m (ratio)", "call ms"],
                [
                    [
                        c["case"],
                        _f(c["budget_ms"], 2),
                        f"{c['successes']}/{c['runs']}",
                        _len_cell(c) if c["successes"] else "-",
                        _f(c["plan_time_ms"], 2),
                    ]
                    for c in eq["cases"]
                ],
            ),
            "",
        ]

    mv = data["moving"]
    rows = []
    for c in mv["cases"]:
        cells = [c["case"], c["knowledge"]]
        for p in MOVING_PLANNERS:
            r = c["planners"][p]
            ok = "ok" if r["success"] else f"fail ({r['reason']})"
            cells += [f"{r['n_control_steps']} ({ok})", _f(r["sim_time_s"], 2)]
        rows.append(cells)
    head = ["case", "knowledge"]
    for p in MOVING_PLANNERS:
        head += [f"{p} steps", f"{p} sim s"]
    L += [
        "## Moving target (Fig. 17)",
        "",
        f"`{mv['file']}`, cases with a moving target, driven in MuJoCo with replanning "
        "every control step (20 Hz); steps = control steps until the robot centre is "
        "within 0.1 m of the target.",
        "",
        *_table(head, rows),
        "",
        "![Fig. 17](fig17_time_steps.png)",
        "",
    ]

    pr = data["parameters"]
    L += [
        "## Parameter study (Figs. 22-24)",
        "",
        f"Path length (m) on cases {', '.join(pr['cases'])} as one parameter varies "
        "(the others at their defaults).",
        "",
    ]
    for param, study in pr["studies"].items():
        keys = list(study["length_m"])
        rows = [
            [
                f"{v:g}",
                *(
                    _f(study["length_m"][k][i])
                    if study["success"][k][i]
                    else f"fail ({study['reason'][k][i]})"
                    for k in keys
                ),
            ]
            for i, v in enumerate(study["values"])
        ]
        L += [
            f"### {param} (default {study['default']:g})",
            "",
            *_table([param, *keys], rows),
            "",
            f"![{param}]({PARAM_FIGURES[param]})",
            "",
        ]

    bd = data["bidirectional"]
    rows = [
        [
            b["case"],
            _f(b["one_way_m"]),
            _f(b["bidirectional_m"]),
            _f(b["length_ratio"], 3),
            b["direction"],
            _f(b["one_way_ms"], 3),
            _f(b["bidirectional_ms"], 3),
            _f(b["time_ratio"], 2),
        ]
        for b in bd["cases"]
    ]
    bm = bd["means"]
    rows.append(
        [
            "**mean**",
            "",
            "",
            _f(bm["length_ratio"], 3),
            f"{bm['shorter']} shorter",
            "",
            "",
            _f(bm["time_ratio"], 2),
        ]
    )
    L += [
        "## Bidirectional (Figs. 25-26)",
        "",
        *_table(
            [
                "case",
                "one-way RS m",
                "bidirectional m",
                "length ratio",
                "kept",
                "one-way ms",
                "bidirectional ms",
                "time ratio",
            ],
            rows,
        ),
        "",
        "![Fig. 25](fig25_bidirectional_length.png) ![Fig. 26](fig26_bidirectional_time.png)",
        "",
    ]
    return "\n".join(L)


def summary_table(data: dict[str, Any]) -> str:
    """The headline: means over the static cases next to the paper's."""
    st = data["static"]
    m = st["means"]
    rows = [(p, p) for p in OURS]
    if st["peers"]["available"]:
        rows += [(k, PEER_LABELS[k]) for k in PEER_LABELS]
    head = (
        f"{'planner':<22} {'success':>7} {'mean m':>7} {'ratio':>6} {'max':>6} "
        f"{'plan ms':>8}  paper (C++)"
    )
    lines = [f"{st['scenario']}: means over {len(st['cases'])} static cases", head, "-" * len(head)]
    for key, label in rows:
        s = m[key]
        paper = PAPER.get(key)
        ref = f"{paper['length_m']:.2f} m, {paper['plan_time_ms']:.1f} ms" if paper else "-"
        lines.append(
            f"{label:<22} {s['successes']:>4}/{s['cases']:<2} {_f(s['length_m']):>7} "
            f"{_f(s['ratio'], 3):>6} {_f(s['max_ratio'], 3):>6} "
            f"{_f(s['plan_time_ms'], 3):>8}  {ref}"
        )
    lines.append(f"{'shortest path':<22} {'':>7} {_f(m['shortest_m']):>7}")
    eq = data["equal_time"]
    if eq is not None:
        lines.append(
            f"RRT* at equal time: {eq['successes']}/{eq['runs']} runs found a path, "
            f"median ratio {_f(eq['median_ratio'], 3)}"
        )
    return "\n".join(lines)


# ------------------------------------------------------------------------------ entry


def reproduce(
    out_dir: str | os.PathLike[str],
    *,
    fast: bool = False,
    workers: int = 2,
    seed: int = 0,
    progress: bool = True,
    config: RunConfig | None = None,
) -> dict[str, Any]:
    """Rerun the paper's evaluation into ``out_dir``; return what ``results.json`` holds.

    ``config`` overrides the run chosen by ``fast`` and ``seed`` (see :func:`run_config`).
    Raises :class:`~apf_mujoco.output.OutputError` when ``out_dir`` cannot be written
    (before any work).
    """
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    cfg = config or run_config(fast, seed)
    out = Path(out_dir)
    check_writable(out / "results.json", "output")
    t0 = time.perf_counter()
    scn = _scenario(str(cfg.static_file))
    dyn = _scenario(str(cfg.moving_file))
    static_names = [c.name for c in scn.select_cases(cfg.static_cases)]
    moving_names = [
        c.name for c in dyn.select_cases(cfg.moving_cases) if c.target_motion is not None
    ]
    jobs: list[Job] = [("optimum", _job_optimum, (cfg, tuple(static_names)))]
    jobs += [(("static", n), _job_static, (cfg, n)) for n in static_names]
    jobs += [
        (("moving", n, p), _job_moving, (cfg, n, p)) for n in moving_names for p in MOVING_PLANNERS
    ]
    jobs += [(("param", k, v), _job_param, (cfg, k, v)) for k, vs in cfg.param_values for v in vs]
    res = _run_jobs(jobs, workers, progress)

    data: dict[str, Any] = {
        "meta": {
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
        },
        **_assemble(cfg, static_names, moving_names, res),
    }
    out.mkdir(parents=True, exist_ok=True)
    data["figures"] = _figures(out, cfg, data, res)
    data["meta"]["wall_time_s"] = time.perf_counter() - t0
    with atomic_path(out / "results.md", "results.md") as tmp:
        tmp.write_text(_markdown(data), encoding="utf-8")
    write_json(out / "results.json", data, "results.json")
    return data


class _UsageError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        raise _UsageError(message)


def _count(minimum: int) -> Callable[[str], int]:
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be >= {minimum}, got {value}")
        return value

    return parse


def main(argv: Sequence[str] | None = None, prog: str | None = None) -> int:
    """``python -m apf_mujoco.bench.reproduce --out DIR [--fast] [--workers N] [--seed S]``."""
    parser = _Parser(
        prog=prog or "apf-mujoco reproduce",
        description="Regenerate the paper's tables and figures (Figs. 13-17, 22-26) from scratch.",
    )
    parser.add_argument("--out", required=True, help="output folder (created if missing)")
    parser.add_argument("--fast", action="store_true", help="a smoke run, under a minute")
    parser.add_argument("--workers", type=_count(1), default=2, help="processes (default 2)")
    parser.add_argument("--seed", type=_count(0), default=0, help="random seed (default 0)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    try:
        args = parser.parse_args(argv)
    except _UsageError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except SystemExit as exit_:  # --help
        return int(exit_.code or 0)
    try:
        data = reproduce(
            args.out,
            fast=args.fast,
            workers=args.workers,
            seed=args.seed,
            progress=not args.no_progress,
        )
    except OutputError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(summary_table(data))
    files = ["results.md", "results.json", *data["figures"]]
    print(
        f"\nwrote {len(files)} files to {args.out} in {data['meta']['wall_time_s']:.0f} s: "
        + ", ".join(files)
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
