"""How fast and how good our planner is on big known maps, beside grid A* and RRTConnect.

For every family x side x seed (:func:`~apf_mujoco.bench.families.family_scenario`;
a world that cannot be generated, e.g. one of more obstacles than a scenario
holds, is skipped with a note) one fresh world view is built and, one after
the other in this process:

* **ours**: :func:`~apf_mujoco.planning.planners.prepare` (the map's part of
  every plan, timed once), then :func:`~apf_mujoco.planning.planners.plan`
  (``improved-apf-rs`` with the scenario's parameters and tuning) for every
  case: its own ``plan_time_ms``, and the wall time measured here around the
  call (everything the caller waits for);
* **grid A*** (:mod:`apf_mujoco.bench.grid_astar`, pyastar2d): the C-space grid
  of ``astar_cell`` m cells built once per world (timed), then per case the
  query and the line-of-sight smoothing (timed apart), the raw and the
  smoothed lengths, and whether the smoothed path is valid;
* **RRTConnect** (:func:`~apf_mujoco.bench.peers.plan_ompl`, followed by
  OMPL's ``simplifyMax``) with the clearance the family benchmark gives it (the
  RS margin ``D0`` or less where the passages are narrower), capped at
  ``ompl_time_limit``;
* the **optimum** (:func:`~apf_mujoco.bench.shortest_path.visibility_shortest_path`,
  bounded by the shortest valid path any planner found): a case whose optimum
  is not found within ``optimum_time_limit`` has no ratios (status
  ``timeout``), never an estimate;
* **replanning**: the first case driven as an unknown world (the case with
  ``knowledge="unknown"``): a point robot moves ``max_speed * dt`` (dt 0.05 s)
  along each plan, with a 72-ray scan and one
  :class:`~apf_mujoco.planning.replanning.Replanner` update per control step,
  at most ``replan_steps`` updates: ms per update;
* the process's **peak RSS** after the world.

Every path is judged independently of the planners' kernels
(:func:`~apf_mujoco.bench.path_check.judge_path`: shapely clearance >=
-1e-6 and the exact start and goal at the ends); a path of ours or of
RRTConnect that fails it is a failure. Grid A*'s smoothed paths are counted
as invalid when they fail it (a diagonal move between free cell centres may
cut a rounded C-space corner by a few mm), and their length ratios are kept
beside that count; only valid paths bound the optimum. The summary
(:func:`run_map_speed`) has one row per (family, side), and per family the
log-log slope of the median plan time against the side (least squares of
log ms on log side over the sides with data: 2 means the time grows with the
area). :func:`map_speed_markdown` renders it. Times depend
on the machine and its load; worlds run sequentially after
:func:`~apf_mujoco.planning.planners.warm_up`, so they are comparable.
``scripts/benchmark_scaling.py --sections maps`` runs it from the command line.
The replanning episode is :mod:`apf_mujoco.bench.replan_timing`, the Markdown
:mod:`apf_mujoco.bench.map_speed_table`.
"""

from __future__ import annotations

import dataclasses
import math
import resource
import sys
import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from apf_mujoco.bench.families import (
    FAMILIES,
    MAX_SIZE,
    MIN_SIZE,
    GenerationError,
    family_scenario,
)
from apf_mujoco.bench.map_speed_table import map_speed_markdown
from apf_mujoco.bench.measurement import (
    job_seed,
    machine_description,
    mean_or_nan,
    median_or_nan,
)

# the replanning episode's step, rays and arrival distance: importable here as before
from apf_mujoco.bench.replan_timing import ARRIVED as ARRIVED
from apf_mujoco.bench.replan_timing import DT as DT
from apf_mujoco.bench.replan_timing import RAYS as RAYS
from apf_mujoco.bench.replan_timing import replan_timing
from apf_mujoco.planning.geometry import polyline_length
from apf_mujoco.planning.scenario import Scenario
from apf_mujoco.planning.world import WorldView

__all__ = ["PLANNER", "map_speed_markdown", "run_map_speed", "slope"]

#: Our planner in this benchmark.
PLANNER = "improved-apf-rs"


# ------------------------------------------------------------------------ helpers


def _finite(xs: Sequence[float]) -> list[float]:
    return [x for x in xs if x is not None and math.isfinite(x)]


def _median(xs: Sequence[float]) -> float:
    return median_or_nan(_finite(xs))


def _mean(xs: Sequence[float]) -> float:
    return mean_or_nan(_finite(xs))


def _p95(xs: Sequence[float]) -> float:
    xs = _finite(xs)
    return float(np.percentile(xs, 95)) if xs else math.nan


def _ratio(length: float, opt: float) -> float:
    if math.isfinite(length) and math.isfinite(opt) and opt > 0:
        return length / opt
    return math.nan


def _peak_rss_mb() -> float:
    # ru_maxrss: KiB on Linux (bytes on macOS)
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return rss / (1024.0 * 1024.0) if sys.platform == "darwin" else rss / 1024.0


def slope(sides: Sequence[float], ms: Sequence[float]) -> float:
    """Least-squares slope of log(ms) on log(side) over the pairs with a finite,
    positive time; NaN with fewer than two distinct sides."""
    pts = [
        (math.log(s), math.log(t))
        for s, t in zip(sides, ms, strict=True)
        if s > 0 and t is not None and math.isfinite(t) and t > 0
    ]
    if len({x for x, _ in pts}) < 2:
        return math.nan
    x = np.array([p[0] for p in pts])
    y = np.array([p[1] for p in pts])
    return float(np.polyfit(x, y, 1)[0])


# ------------------------------------------------------------------------- peers


def _peers_available() -> tuple[bool, bool]:
    from apf_mujoco.bench.grid_astar import grid_astar_available
    from apf_mujoco.bench.peers import ompl_available

    return grid_astar_available(), ompl_available()


def _warm_up(astar: bool, ompl: bool, cell: float) -> None:
    """Load every compiled kernel (ours, the optimum's, the peers') before timing."""
    from apf_mujoco.bench.shortest_path import visibility_shortest_path
    from apf_mujoco.planning.planners import warm_up
    from apf_mujoco.planning.scenario import Box

    warm_up()
    # a short unknown-world episode: the replanner's kernels on a map seen so far
    replan_timing(family_scenario("rooms", size=10.0, seed=0, n_cases=1), 5, PLANNER)
    world = WorldView.from_shapes((6.0, 6.0), 0.2, [Box((3.0, 3.0), (0.4, 2.0))])
    visibility_shortest_path(world, (1.0, 3.0), (5.0, 3.0))
    world.path_clearances(np.array([[1.0, 3.0], [5.0, 3.0]]))
    if astar:
        from apf_mujoco.bench.grid_astar import cspace_free, grid_astar, los_smooth

        free = cspace_free(world, cell)
        res = grid_astar(world, free, cell, (1.0, 3.0), (5.0, 3.0))
        los_smooth(world, res.path)
    if ompl:
        from apf_mujoco.bench.peers import plan_ompl

        plan_ompl(world, (1.0, 3.0), (5.0, 3.0), clearance=0.2, time_limit=1.0, seed=0)


# --------------------------------------------------------------------- one world


@dataclasses.dataclass(frozen=True)
class _Settings:
    """What every world of a run shares: the peers that run, and the limits."""

    astar: bool
    ompl: bool
    replan_steps: int
    optimum_time_limit: float
    ompl_time_limit: float
    astar_cell: float


def _world(family: str, size: float, seed: int, n_cases: int, run: _Settings) -> dict[str, Any]:
    """One world: ours, the peers and the optimum on every case, then the replanning."""
    from apf_mujoco.planning.planners import prepare

    t0 = time.perf_counter()
    scn = family_scenario(family, size=size, seed=seed, n_cases=n_cases)
    gen_ms = (time.perf_counter() - t0) * 1e3
    world = WorldView.from_shapes(scn.world_size, scn.robot.radius, scn.obstacles)
    prep_ms = prepare(world, scn.params, scn.tuning, PLANNER)
    ends = [
        (np.asarray(case.start, dtype=np.float64), np.asarray(case.goal, dtype=np.float64))
        for case in scn.cases
    ]
    cases = [
        _ours(scn, world, case.name, s, g) for case, (s, g) in zip(scn.cases, ends, strict=True)
    ]
    grid = _astar(scn, world, cases, ends, run.astar_cell) if run.astar else None
    if run.ompl:
        for rec, (s, g) in zip(cases, ends, strict=True):
            peer_seed = job_seed(family, float(size), int(seed), rec["case"], "RRTConnect")
            rec["rrtconnect"] = _rrtconnect(scn, world, s, g, peer_seed, run.ompl_time_limit)
    for rec, (s, g) in zip(cases, ends, strict=True):
        _optimum(world, rec, s, g, run.optimum_time_limit)
    replan = replan_timing(scn, run.replan_steps, PLANNER) if run.replan_steps > 0 else None
    return {
        "family": family,
        "size": float(size),
        "seed": int(seed),
        "world": scn.name,
        "obstacles": len(scn.obstacles),
        "generation_ms": gen_ms,
        "prepare_ms": prep_ms,
        "grid": grid,
        "cases": cases,
        "replan": replan,
        "peak_rss_mb": _peak_rss_mb(),
    }


def _ours(
    scn: Scenario, world: WorldView, name: str, s: np.ndarray, g: np.ndarray
) -> dict[str, Any]:
    """A case's record with our plan (judged independently of our kernels)."""
    from apf_mujoco.bench.path_check import judge_path
    from apf_mujoco.planning.planners import plan

    t1 = time.perf_counter()
    res = plan(world, s, g, scn.params, PLANNER, scn.tuning)
    wall = (time.perf_counter() - t1) * 1e3
    ok, why, clear = (False, res.reason or "failed", math.nan)
    if res.success:
        ok, why, clear = judge_path(scn, s, g, res.path)
    return {
        "case": name,
        "straight_m": float(np.hypot(*(g - s))),
        "ours": {
            "claimed": bool(res.success),
            "success": bool(ok),
            "reason": why,
            "length_m": res.path_length if ok else math.nan,
            "clearance_m": clear,
            "plan_ms": float(res.plan_time_ms),
            "wall_ms": wall,
            "prepare_ms": float(res.prepare_ms),
        },
    }


def _astar(
    scn: Scenario,
    world: WorldView,
    cases: Sequence[dict[str, Any]],
    ends: Sequence[tuple[np.ndarray, np.ndarray]],
    cell: float,
) -> dict[str, Any]:
    """Grid A* on every case (``rec["astar"]``): the grid built once; its record."""
    from apf_mujoco.bench.grid_astar import astar_weights, cspace_free, grid_astar, los_smooth
    from apf_mujoco.bench.path_check import judge_path

    t1 = time.perf_counter()
    free = cspace_free(world, cell)
    weights = astar_weights(free)
    build_ms = (time.perf_counter() - t1) * 1e3
    grid = {"cell_m": cell, "cells": int(free.size), "build_ms": build_ms}
    for rec, (s, g) in zip(cases, ends, strict=True):
        gp = grid_astar(world, free, cell, s, g, weights=weights)
        a: dict[str, Any] = {"found": gp.found, "query_ms": gp.query_ms}
        if gp.found:
            smooth, smooth_ms = los_smooth(world, gp.path)
            ok, why, clear = judge_path(scn, s, g, smooth)
            a.update(
                raw_points=len(gp.path),
                raw_length_m=gp.length,
                smooth_ms=smooth_ms,
                smooth_points=len(smooth),
                smooth_length_m=polyline_length(smooth),
                smooth_valid=bool(ok),
                smooth_reason=why,
                smooth_clearance_m=clear,
            )
        rec["astar"] = a
    return grid


def _rrtconnect(
    scn: Scenario, world: WorldView, s: np.ndarray, g: np.ndarray, seed: int, time_limit: float
) -> dict[str, Any]:
    """RRTConnect on one case, with the family benchmark's clearance: its record."""
    from apf_mujoco.bench.path_check import judge_path
    from apf_mujoco.bench.peers import connecting_clearance, plan_ompl

    c = connecting_clearance(world, s, g, scn.params.D0)
    peer = plan_ompl(
        world, s, g, planner="RRTConnect", clearance=c, time_limit=time_limit, seed=seed
    )
    ok, why = False, str(peer.status).lower().replace(" ", "_")
    if peer.success:
        ok, why, _ = judge_path(scn, s, g, peer.path)
    return {
        "claimed": bool(peer.success),
        "success": bool(ok),
        "reason": "" if ok else why,
        "length_m": polyline_length(peer.path) if ok else math.nan,
        "ms": float(peer.plan_time_ms),
        "clearance_m": c,
    }


def _optimum(
    world: WorldView, rec: dict[str, Any], s: np.ndarray, g: np.ndarray, time_limit: float
) -> None:
    """The case's optimum (bounded by the shortest valid path found) and every
    planner's length ratio to it, into ``rec``."""
    from apf_mujoco.bench.shortest_path import visibility_shortest_path

    found = [rec["ours"]["length_m"]]
    if "astar" in rec and rec["astar"].get("smooth_valid"):
        found.append(rec["astar"]["smooth_length_m"])
    if "rrtconnect" in rec:
        found.append(rec["rrtconnect"]["length_m"])
    found = [x for x in found if math.isfinite(x)]
    t1 = time.perf_counter()
    try:
        opt = visibility_shortest_path(
            world, s, g, upper=min(found) if found else None, time_limit=time_limit
        )
        length, status = (opt.length, "ok") if opt.reachable else (math.nan, "unreachable")
    except TimeoutError:
        length, status = math.nan, "timeout"
    rec["optimal_m"] = length
    rec["optimum_status"] = status
    rec["optimum_ms"] = (time.perf_counter() - t1) * 1e3
    rec["ours"]["ratio"] = _ratio(rec["ours"]["length_m"], length)
    if "astar" in rec and rec["astar"]["found"]:
        a = rec["astar"]
        a["raw_ratio"] = _ratio(a["raw_length_m"], length)
        a["smooth_ratio"] = _ratio(a["smooth_length_m"], length)
    if "rrtconnect" in rec:
        rec["rrtconnect"]["ratio"] = _ratio(rec["rrtconnect"]["length_m"], length)


# ------------------------------------------------------------------------ summary


def _summary_row(family: str, size: float, worlds: list[dict[str, Any]]) -> dict[str, Any]:
    cases = [c for w in worlds for c in w["cases"]]
    ours = [c["ours"] for c in cases]
    astar = [c["astar"] for c in cases if "astar" in c]
    found = [a for a in astar if a["found"]]
    rrt = [c["rrtconnect"] for c in cases if "rrtconnect" in c]
    updates = [t for w in worlds if w["replan"] for t in w["replan"]["update_ms"]]
    return {
        "family": family,
        "size": size,
        "worlds": len(worlds),
        "obstacles": _median([w["obstacles"] for w in worlds]),
        "cases": len(cases),
        "successes": sum(1 for o in ours if o["success"]),
        "optima": sum(1 for c in cases if c["optimum_status"] == "ok"),
        "optimum_timeouts": sum(1 for c in cases if c["optimum_status"] == "timeout"),
        "mean_ratio": _mean([o["ratio"] for o in ours if o["success"]]),
        "prepare_ms_median": _median([w["prepare_ms"] for w in worlds]),
        "plan_ms_median": _median([o["plan_ms"] for o in ours]),
        "plan_ms_p95": _p95([o["plan_ms"] for o in ours]),
        "wall_ms_median": _median([o["wall_ms"] for o in ours]),
        "astar_run": bool(astar),
        "astar_grid_ms_median": _median([w["grid"]["build_ms"] for w in worlds if w["grid"]]),
        "astar_found": len(found),
        "astar_ms_median": _median([a["query_ms"] + a["smooth_ms"] for a in found]),
        "astar_query_ms_median": _median([a["query_ms"] for a in astar]),
        "astar_raw_ratio": _mean([a["raw_ratio"] for a in found]),
        "astar_smooth_ratio": _mean([a["smooth_ratio"] for a in found]),
        "astar_invalid": sum(1 for a in found if not a["smooth_valid"]),
        "rrt_run": bool(rrt),
        "rrt_successes": sum(1 for r in rrt if r["success"]),
        "rrt_ms_median": _median([r["ms"] for r in rrt]),
        "rrt_ratio": _mean([r["ratio"] for r in rrt if r["success"]]),
        "replan_updates": len(updates),
        "replan_ms_median": _median(updates),
        "replan_ms_max": max(updates) if updates else math.nan,
        "peak_rss_mb": max(w["peak_rss_mb"] for w in worlds),
    }


def _slopes(rows: Sequence[Mapping[str, Any]]) -> dict[str, dict[str, Any]]:
    out: dict[str, dict[str, Any]] = {}
    for family in dict.fromkeys(r["family"] for r in rows):
        mine = [r for r in rows if r["family"] == family]
        sides = [r["size"] for r in mine]
        out[family] = {
            "sizes": sides,
            "plan_ms_median": [r["plan_ms_median"] for r in mine],
            "astar_ms_median": [r["astar_ms_median"] for r in mine],
            "ours": slope(sides, [r["plan_ms_median"] for r in mine]),
            "astar": slope(sides, [r["astar_ms_median"] for r in mine]),
        }
    return out


def _check(
    families: Sequence[str], sizes: Sequence[float], seeds: Sequence[int], n_cases: int
) -> None:
    if not families or any(f not in FAMILIES for f in families):
        raise ValueError(f"families: each one of {', '.join(FAMILIES)}, got {list(families)!r}")
    if not sizes or not all(MIN_SIZE <= float(s) <= MAX_SIZE for s in sizes):
        raise ValueError(f"sizes: each in {MIN_SIZE:g}..{MAX_SIZE:g} m, got {list(sizes)!r}")
    if not seeds or not all(isinstance(s, int) and s >= 0 for s in seeds):
        raise ValueError(f"seeds: integers >= 0, got {list(seeds)!r}")
    if not (isinstance(n_cases, int) and n_cases >= 1):
        raise ValueError(f"n_cases: an integer >= 1, got {n_cases!r}")


def run_map_speed(
    families: Sequence[str],
    sizes: Sequence[float],
    seeds: Sequence[int],
    n_cases: int,
    *,
    peers: bool = True,
    replan_steps: int = 200,
    optimum_time_limit: float = 60.0,
    ompl_time_limit: float = 2.0,
    astar_cell: float = 0.05,
    progress: bool = True,
) -> dict[str, Any]:
    """Run the benchmark (see the module documentation): ``{"config", "meta",
    "worlds", "skipped", "summary", "slopes"}``, ``summary`` one row per
    (family, side) with data, ``slopes`` per family. ``peers=False`` (or a peer
    not installed) leaves grid A* / RRTConnect out; ``replan_steps=0`` the
    replanning. A progress line per world goes to stderr when ``progress``."""
    families = list(dict.fromkeys(families))
    sizes = [float(s) for s in dict.fromkeys(sizes)]
    seeds = list(dict.fromkeys(int(s) for s in seeds))
    _check(families, sizes, seeds, n_cases)
    have_astar, have_ompl = _peers_available() if peers else (False, False)
    t_start = time.perf_counter()
    _warm_up(have_astar, have_ompl, astar_cell)
    warm_s = time.perf_counter() - t_start
    run = _Settings(
        have_astar, have_ompl, replan_steps, optimum_time_limit, ompl_time_limit, astar_cell
    )
    jobs = [(f, s, k) for f in families for s in sizes for k in seeds]
    worlds, skipped = _run_worlds(jobs, n_cases, run, progress)
    rows = _summary(families, sizes, worlds)
    return {
        "config": {
            "families": families,
            "sizes": sizes,
            "seeds": seeds,
            "n_cases": n_cases,
            "planner": PLANNER,
            "peers": peers,
            "replan_steps": replan_steps,
            "optimum_time_limit": optimum_time_limit,
            "ompl_time_limit": ompl_time_limit,
            "astar_cell": astar_cell,
        },
        "meta": {
            "machine": machine_description(libraries=()),
            "grid_astar_available": have_astar,
            "ompl_available": have_ompl,
            "warm_up_s": warm_s,
            "wall_time_s": time.perf_counter() - t_start,
        },
        "worlds": worlds,
        "skipped": skipped,
        "summary": rows,
        "slopes": _slopes(rows),
    }


def _run_worlds(
    jobs: Sequence[tuple[str, float, int]], n_cases: int, run: _Settings, progress: bool
) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """Every (family, side, seed) world in turn: the worlds' records, and those skipped
    (a world that cannot be generated), with a progress line each to stderr."""
    worlds: list[dict[str, Any]] = []
    skipped: list[dict[str, Any]] = []
    t0 = time.perf_counter()
    for n, (family, size, seed) in enumerate(jobs, 1):
        try:
            w = _world(family, size, seed, n_cases, run)
        except GenerationError as err:
            skipped.append({"family": family, "size": size, "seed": seed, "reason": str(err)})
            if progress:
                print(
                    f"[{n}/{len(jobs)}] {family} {size:g} m seed {seed}: skipped ({err})",
                    file=sys.stderr,
                    flush=True,
                )
            continue
        worlds.append(w)
        if progress:
            print(_progress_line(n, len(jobs), w, time.perf_counter() - t0), file=sys.stderr)
            sys.stderr.flush()
    return worlds, skipped


def _summary(
    families: Sequence[str], sizes: Sequence[float], worlds: Sequence[dict[str, Any]]
) -> list[dict[str, Any]]:
    """One summary row per (family, side) with worlds, in the order asked for."""
    rows = []
    for family in families:
        for size in sizes:
            group = [w for w in worlds if w["family"] == family and w["size"] == size]
            if group:
                rows.append(_summary_row(family, size, group))
    return rows


def _progress_line(n: int, total: int, w: Mapping[str, Any], elapsed: float) -> str:
    ours = [c["ours"] for c in w["cases"]]
    ok = sum(o["success"] for o in ours)
    text = (
        f"[{n}/{total}] {w['family']} {w['size']:g} m seed {w['seed']}: {w['obstacles']} "
        f"obstacles; ours {ok}/{len(ours)}, plan median {_median([o['plan_ms'] for o in ours]):.1f}"
        " ms"
    )
    astar = [c["astar"] for c in w["cases"] if "astar" in c and c["astar"]["found"]]
    if w["grid"]:
        ms = _median([a["query_ms"] + a["smooth_ms"] for a in astar])
        text += f"; A* {len(astar)}/{len(ours)}, {ms:.1f} ms"
    status = [c["optimum_status"] for c in w["cases"]]
    text += f"; optimum {status.count('ok')}/{len(status)}"
    if w["replan"]:
        text += f"; replan median {w['replan']['median_ms']:.1f} ms"
    return text + f"; {w['peak_rss_mb']:.0f} MB ({elapsed:.0f} s)"
