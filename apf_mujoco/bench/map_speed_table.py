"""The map speed benchmark's report as Markdown: one row per (family, side), the
log-log slopes under the table, and notes (machine, skipped worlds, optima not
found, peers left out) -- :func:`map_speed_markdown` of a
:func:`~apf_mujoco.bench.map_speed.run_map_speed` report.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from apf_mujoco.bench.replan_timing import DT, RAYS

__all__ = ["map_speed_markdown"]


def _f(v: Any, spec: str) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return format(v, spec)


def map_speed_markdown(report: Mapping[str, Any]) -> str:
    """The summary of :func:`run_map_speed` as a Markdown table, the slopes under it,
    and notes (machine, skipped worlds, optima not found, peers left out)."""
    lines = [
        f"Planner `{report['config']['planner']}` on known maps; {report['meta']['machine']}.",
        "",
        "| family | side (m) | obstacles | cases | ours ok | len/opt | prepare ms "
        "| plan ms: median | p95 | wall ms: median "
        "| A* ok | A* grid ms | A* query+smooth ms | A* raw len/opt | A* smooth len/opt "
        "| A* invalid | RRTC ok | RRTC ms | RRTC len/opt "
        "| replan ms: median | max | peak RSS MB |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:"
        "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    lines += [_table_row(r) for r in report["summary"]]
    lines += _slope_lines(report.get("slopes", {}))
    return "\n".join(lines) + "\n\n" + "\n".join(_notes(report)) + "\n"


def _table_row(r: Mapping[str, Any]) -> str:
    """One summary row of the table."""
    n = r["cases"]
    ratio_note = "" if r["optima"] == n else f" ({r['optima']} opt)"
    if r["astar_run"]:
        astar = (
            f"{r['astar_found']}/{n} | {_f(r['astar_grid_ms_median'], '.0f')} "
            f"| {_f(r['astar_ms_median'], '.1f')} | {_f(r['astar_raw_ratio'], '.3f')} "
            f"| {_f(r['astar_smooth_ratio'], '.3f')} | {r['astar_invalid']}"
        )
    else:
        astar = "- | - | - | - | - | -"
    if r["rrt_run"]:
        rrt = (
            f"{r['rrt_successes']}/{n} | {_f(r['rrt_ms_median'], '.1f')} "
            f"| {_f(r['rrt_ratio'], '.3f')}"
        )
    else:
        rrt = "- | - | -"
    return (
        f"| {r['family']} | {r['size']:g} | {_f(r['obstacles'], '.0f')} | {n} "
        f"| {r['successes']}/{n} | {_f(r['mean_ratio'], '.3f')}{ratio_note} "
        f"| {_f(r['prepare_ms_median'], '.0f')} | {_f(r['plan_ms_median'], '.1f')} "
        f"| {_f(r['plan_ms_p95'], '.1f')} | {_f(r['wall_ms_median'], '.1f')} "
        f"| {astar} | {rrt} | {_f(r['replan_ms_median'], '.1f')} "
        f"| {_f(r['replan_ms_max'], '.1f')} | {_f(r['peak_rss_mb'], '.0f')} |"
    )


def _slope_lines(slopes: Mapping[str, Mapping[str, Any]]) -> list[str]:
    """The line of the log-log slopes per family under the table (none without slopes)."""
    if not slopes:
        return []
    parts = []
    for family, s in slopes.items():
        text = f"{family} {_f(s['ours'], '.2f')}"
        if math.isfinite(s["astar"]):
            text += f" (A* {s['astar']:.2f})"
        parts.append(text)
    return [
        "",
        "Log-log slope of the median plan time against the side (2: in proportion "
        "to the area): " + "; ".join(parts) + ".",
    ]


def _notes(report: Mapping[str, Any]) -> list[str]:
    """The notes under the table: the peers and the replanning, peers left out,
    skipped worlds, optima not found."""
    cfg = report["config"]
    meta = report["meta"]
    notes = [
        f"A*: pyastar2d, 8-connected, on {cfg['astar_cell']:g} m cells free where the "
        "centre's C-space clearance is >= 0, then line-of-sight smoothing; len/opt over the "
        "paths found, valid or not (invalid: the smoothed path collides, mostly by a few mm "
        "where a diagonal move cuts a rounded C-space corner). RRTC: OMPL RRTConnect + "
        f"simplifyMax, at most {cfg['ompl_time_limit']:g} s. Replanning: the first case as an "
        f"unknown world, {RAYS} rays, one update per {DT:g} s step, at most "
        f"{cfg['replan_steps']} updates. Peak RSS: the process's peak so far (the worlds run "
        "in one process, in the order of the table).",
    ]
    if cfg["peers"] and not meta["grid_astar_available"]:
        notes.append("Grid A*: unavailable (pyastar2d is not installed).")
    if cfg["peers"] and not meta["ompl_available"]:
        notes.append("RRTConnect: unavailable (the `ompl` bindings are not installed).")
    for s in report.get("skipped", []):
        notes.append(f"Skipped {s['family']} {s['size']:g} m seed {s['seed']}: {s['reason']}")
    missing = [
        f"{w['family']} {w['size']:g} m seed {w['seed']} {c['case']}: {c['optimum_status']}"
        for w in report["worlds"]
        for c in w["cases"]
        if c["optimum_status"] != "ok"
    ]
    if missing:
        notes.append(
            f"No optimum within {cfg['optimum_time_limit']:g} s (no ratios): "
            + "; ".join(missing)
            + "."
        )
    return notes
