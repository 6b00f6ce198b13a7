"""The summary of the families benchmark: one row per (family, size, planner).

Each row counts successes against the solvable cases (and collisions), gives
the mean and max length / optimal over the successes that have an optimum, and
the median and max plan time; :func:`family_markdown` is that summary as a
Markdown table, with notes on what is missing (OMPL, optima not found).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from apf_mujoco.bench.measurement import median_or_nan

__all__ = ["family_markdown", "summarize"]


def summarize(records: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """One row per (family, size, planner), in the order they first appear."""
    groups: dict[tuple[str, float, str], list[Mapping[str, Any]]] = {}
    for rec in records:
        groups.setdefault((rec["family"], rec["size"], rec["planner"]), []).append(rec)
    rows = []
    for (family, size, planner), recs in groups.items():
        ok = [r for r in recs if r["success"]]
        ratios = [
            r["ratio"] for r in ok if r.get("ratio") is not None and math.isfinite(r["ratio"])
        ]
        times = [r["plan_time_ms"] for r in recs]
        rows.append(
            {
                "family": family,
                "size": size,
                "planner": planner,
                "kind": recs[0]["kind"],
                "cases": len(recs),
                "solvable": sum(1 for r in recs if r.get("solvable", True)),
                "successes": len(ok),
                "collisions": sum(1 for r in recs if r["collided"]),
                "ratios": len(ratios),
                "mean_ratio": float(np.mean(ratios)) if ratios else math.nan,
                "max_ratio": float(np.max(ratios)) if ratios else math.nan,
                "median_plan_ms": median_or_nan(times),
                "max_plan_ms": float(max(times)) if times else math.nan,
            }
        )
    return rows


def _fmt(v: float, spec: str) -> str:
    return "-" if v is None or not math.isfinite(v) else format(v, spec)


def family_markdown(data: Mapping[str, Any]) -> str:
    """The summary of :func:`run_family_benchmark` as a Markdown table (with notes)."""
    rows = data["summary"]
    lines = [
        "| family | size (m) | planner | success / solvable | length / optimal: mean | max "
        "| plan time (ms): median | max |",
        "|---|---:|---|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        ratio_note = "" if r["ratios"] == r["successes"] else f" ({r['ratios']} with optimum)"
        collided = f" ({r['collisions']} collided)" if r["collisions"] else ""
        lines.append(
            f"| {r['family']} | {r['size']:g} | {r['planner']} | {r['successes']} / "
            f"{r['solvable']}{collided}"
            f" | {_fmt(r['mean_ratio'], '.3f')}{ratio_note} | {_fmt(r['max_ratio'], '.3f')} "
            f"| {_fmt(r['median_plan_ms'], '.1f')} | {_fmt(r['max_plan_ms'], '.1f')} |"
        )
    meta = data.get("meta", {})
    notes = []
    if not meta.get("ompl_available", True):
        notes.append("OMPL peers: unavailable (the `ompl` bindings are not installed).")
    skipped = [
        f"{w['family']} {w['size']:g} m seed {w['seed']} {c['case']}: {c['optimum_status']}"
        for w in data.get("worlds", [])
        for c in w["cases"]
        if c["optimum_status"] != "ok"
    ]
    if skipped:
        notes.append("No optimum (ratios skipped): " + "; ".join(skipped) + ".")
    return "\n".join(lines) + ("\n\n" + "\n".join(notes) if notes else "") + "\n"
