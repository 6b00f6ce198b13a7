"""``results.json`` from the jobs' results: the sections of the five experiments.

Each static case gets its planners' lengths over the true shortest path (the
ratios of Figs. 13-14) and the OMPL peers beside them; the means are taken over
the cases a planner succeeded in. Then come RRT* given our RS plan time ("at
equal time"), the moving targets (Fig. 17), the parameter studies (Figs. 22-24)
and the bidirectional comparisons (Figs. 25-26), the paper's variant and ours.
Results are assembled in case order, whatever order the jobs finished in.
:func:`without_timing` strips everything measured on a clock.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from apf_mujoco.bench.measurement import mean_or_nan, median_or_nan
from apf_mujoco.bench.paper import (
    MOVING_PLANNERS,
    OURS,
    PAPER,
    PARAM_PLANNERS,
    PEER_LABELS,
    RULES_PLANNERS,
)
from apf_mujoco.bench.reproduce.config import MIN_EQUAL_TIME_MS, RunConfig, cached_scenario
from apf_mujoco.planning.scenario import RULE_SETS, Scenario

__all__ = ["TIMING_KEYS", "assemble", "without_timing"]

#: Keys measured on a clock besides ``*_ms``: stripped by :func:`without_timing`.
TIMING_KEYS: frozenset[str] = frozenset(
    {"meta", "wall_time_s", "time_ratio", "RRTstar", "equal_time"}
)


def _ratio(length: float, best: float) -> float:
    if not (math.isfinite(length) and math.isfinite(best)) or best <= 0.0:
        return math.nan
    return length / best


def _means(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Means over the cases a planner succeeded in (their count in ``successes``),
    and of the plan times over all cases."""
    out = {
        **_means_untimed(rows),
        "plan_time_ms": mean_or_nan([r["plan_time_ms"] for r in rows]),
    }
    if rows and "plan_time_cold_ms" in rows[0]:
        out["plan_time_cold_ms"] = mean_or_nan([r["plan_time_cold_ms"] for r in rows])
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
    means["shortest_m"] = mean_or_nan([c["shortest_m"] for c in cases])
    means["rules"] = {
        rules: {p: _means_untimed([c["rules"][rules][p] for c in cases]) for p in RULES_PLANNERS}
        for rules in RULE_SETS
    }
    return means


def _means_untimed(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Means over the cases a planner succeeded in (their count in ``successes``)."""
    ok = [r for r in rows if r["success"]]
    return {
        "cases": len(rows),
        "successes": len(ok),
        "length_m": mean_or_nan([r["length_m"] for r in ok]),
        "ratio": mean_or_nan([r["ratio"] for r in ok]),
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
    scn = cached_scenario(str(cfg.static_file))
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
        "median_ratio": median_or_nan(ratios),
        "cases": eq_cases,
    }


def _moving_section(cfg: RunConfig, moving_names: Sequence[str], res: dict) -> dict[str, Any]:
    """Fig. 17: ``results.json["moving"]``."""
    dyn = cached_scenario(str(cfg.moving_file))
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
    scn = cached_scenario(str(cfg.static_file))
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
            "length_ratio": mean_or_nan([b["length_ratio"] for b in ok_pairs]),
            "shorter": sum(b["length_ratio"] < 1.0 - 1e-9 for b in ok_pairs),
            "time_ratio": mean_or_nan([b["time_ratio"] for b in pairs]),
        }

    pairs = [_bidirectional_pair(c) for c in static_cases]
    paper = [_bidirectional_pair(c, "improved-apf", "bidirectional-apf") for c in static_cases]
    return {
        "cases": pairs,
        "means": means(pairs),
        "paper_cases": paper,
        "paper_means": means(paper),
    }


def assemble(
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
