"""Summaries of sweep rows: one per (mode, family, size, planner, knowledge), and their Markdown.

:func:`summarize` counts worlds, cases and successes and takes the mean and
largest length / optimal over the successful cases with an optimum;
:func:`summary_markdown` turns it into a table per mode, with notes on the
settings, the scenario files, the worlds that could not be generated and the
cases without an optimum.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from apf_mujoco.bench.families import FAMILIES
from apf_mujoco.bench.sweep.grid import MODES, key_of
from apf_mujoco.bench.sweep.scenario_files import is_file_family
from apf_mujoco.planning.planners import PLANNERS
from apf_mujoco.planning.scenario import KNOWLEDGE_LEVELS


def _median(xs: Sequence[float]) -> float:
    return float(statistics.median(xs)) if xs else math.nan


def _group_order(row: Mapping[str, Any]) -> tuple:
    def index(seq: Sequence[str], v: str) -> int:
        return seq.index(v) if v in seq else len(seq)

    return (
        index(MODES, row["mode"]),
        index(FAMILIES, row["family"]),
        row["family"],  # scenario files' families (file:<name>) by name, after the others
        float(row["size"]),
        index(PLANNERS, row["planner"]),
        row["planner"],
        index(KNOWLEDGE_LEVELS, row["knowledge"]),
    )


def summarize(rows: Iterable[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """One summary per (mode, family, size, planner, knowledge), in canonical order.

    Counts worlds, errors, cases and successes; ``ratio_*`` are over the
    successful cases with an optimum (``ratios`` of them); times are medians
    over every case; ``run`` mode adds collisions, simulated time, control
    steps, the least clearance and the median replan time.
    """
    groups: dict[tuple, list[Mapping[str, Any]]] = {}
    for row in sorted(rows, key=_group_order):
        g = (row["mode"], row["family"], float(row["size"]), row["planner"], row["knowledge"])
        groups.setdefault(g, []).append(row)
    out = []
    for (mode, family, size, planner, knowledge), members in groups.items():
        cases = [c for r in members for c in r["cases"]]
        ok = [c for c in cases if c.get("success")]
        ratios = [c["ratio"] for c in ok if c.get("ratio") is not None]
        times = [c["plan_time_ms"] for c in cases if c.get("plan_time_ms") is not None]
        summary: dict[str, Any] = {
            "mode": mode,
            "family": family,
            "size": size,
            "planner": planner,
            "knowledge": knowledge,
            "worlds": len(members),
            "errors": sum(1 for r in members if r.get("error")),
            "cases": len(cases),
            "successes": len(ok),
            "collisions": sum(1 for c in cases if c.get("collided")),
            "no_optimum": sum(1 for c in cases if c.get("optimum_status") != "ok"),
            "ratios": len(ratios),
            "ratio_mean": statistics.fmean(ratios) if ratios else math.nan,
            "ratio_max": max(ratios) if ratios else math.nan,
            "plan_ms_median": _median(times),
        }
        if mode == "run":
            clear = [c["min_clearance_m"] for c in cases if c.get("min_clearance_m") is not None]
            replan = [c["replan_ms_median"] for c in cases if c.get("replan_ms_median") is not None]
            summary.update(
                sim_s_median=_median([c["sim_time_s"] for c in ok]),
                steps_median=_median([c["control_steps"] for c in ok]),
                min_clearance_m=min(clear) if clear else math.nan,
                replan_ms_median=_median(replan),
            )
        out.append(summary)
    return out


def _f(v: Any, spec: str) -> str:
    return "-" if v is None or not math.isfinite(v) else format(v, spec)


def _success(s: Mapping[str, Any]) -> str:
    share = 100.0 * s["successes"] / s["cases"] if s["cases"] else math.nan
    return f"{s['successes']}/{s['cases']} ({_f(share, '.0f')} %)"


def _ratio(s: Mapping[str, Any]) -> str:
    note = "" if s["ratios"] == s["successes"] else f" ({s['ratios']} with optimum)"
    return _f(s["ratio_mean"], ".3f") + note


def summary_markdown(
    rows: Iterable[Mapping[str, Any]], notes: Sequence[str] = (), *, title: str | None = None
) -> str:
    """Markdown tables of :func:`summarize` (one per mode), then notes: the settings,
    worlds that could not be generated, cases without an optimum."""
    rows = list(rows)
    summary = summarize(rows)
    lines: list[str] = [f"## {title}", ""] if title else []
    if not summary:
        return "\n".join([*lines, "No sweep rows.", *notes]) + "\n"
    plan = [s for s in summary if s["mode"] == "plan"]
    run = [s for s in summary if s["mode"] == "run"]
    if plan:
        lines += _plan_table(plan)
    if run:
        lines += _run_table(run)
    lines.append(
        "Length / optimal over the successful cases with an optimum (driven length in run "
        "mode); times are medians (sim s and control steps over the successes)."
    )
    lines += _footnotes(rows)
    lines += list(notes)
    return "\n".join(lines) + "\n"


#: The columns both modes' tables start with.
_HEAD = "| family | size m | planner | knowledge | worlds | success | length / optimal: mean | max "


def _first_cells(s: Mapping[str, Any]) -> str:
    """The cells of :data:`_HEAD` of one summary."""
    return (
        f"| {s['family']} | {s['size']:g} | {s['planner']} | {s['knowledge']} "
        f"| {s['worlds']} | {_success(s)} | {_ratio(s)} | {_f(s['ratio_max'], '.3f')} "
    )


def _plan_table(plan: Sequence[Mapping[str, Any]]) -> list[str]:
    """The lines of the plan-mode table (and a blank line)."""
    lines = [
        "Plan mode (geometry only):",
        "",
        _HEAD + "| plan ms (median) |",
        "|---|---:|---|---|---:|---:|---:|---:|---:|",
    ]
    for s in plan:
        lines.append(_first_cells(s) + f"| {_f(s['plan_ms_median'], '.1f')} |")
    lines.append("")
    return lines


def _run_table(run: Sequence[Mapping[str, Any]]) -> list[str]:
    """The lines of the run-mode table (and a blank line)."""
    lines = [
        "Run mode (MuJoCo):",
        "",
        _HEAD + "| collided | sim s | control steps | least clearance m "
        "| plan ms (all plans) | replan ms |",
        "|---|---:|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for s in run:
        lines.append(
            _first_cells(s) + f"| {s['collisions']} | {_f(s['sim_s_median'], '.1f')} "
            f"| {_f(s['steps_median'], '.0f')} | {_f(s['min_clearance_m'], '.3f')} "
            f"| {_f(s['plan_ms_median'], '.1f')} | {_f(s['replan_ms_median'], '.2f')} |"
        )
    lines.append("")
    return lines


def _footnotes(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """The settings of each mode, the worlds not generated, the cases without an optimum."""
    lines = []
    settings = {}
    for row in rows:
        settings.setdefault(row["mode"], row["settings"])
    for mode, s in settings.items():
        shown = ", ".join(f"{k}={v!r}" for k, v in s.items())
        lines.append(f"Settings ({mode}): {shown}.")
    files = {r["family"]: r["scenario_file"] for r in rows if is_file_family(r["family"])}
    if files:
        lines.append(
            "Scenario files: "
            + ", ".join(f"{family} ({path})" for family, path in sorted(files.items()))
            + "; each is one world, every case of the file, with the file's robot (the "
            "settings' cases and robot_radius are the generated families'), its size "
            "the world's larger side."
        )
    errors = [f"{key_of(r).label()}: {r['error']}" for r in rows if r.get("error")]
    if errors:
        lines.append("Worlds not generated: " + "; ".join(errors) + ".")
    missing: dict[str, int] = {}
    for r in rows:
        for c in r["cases"]:
            if c.get("optimum_status", "ok") != "ok":
                missing[c["optimum_status"]] = missing.get(c["optimum_status"], 0) + 1
    if missing:
        lines.append(
            "Cases without an optimum (no ratio): "
            + ", ".join(f"{n} {why}" for why, n in sorted(missing.items()))
            + "."
        )
    return lines
