"""The report of a reproduction: ``results.md``, the figures and the console summary.

Everything here is drawn from the data :func:`~apf_mujoco.bench.reproduce.reproduce`
writes to ``results.json`` (:func:`markdown`, :func:`summary_table`), plus the
plans and shortest paths behind Fig. 13 (:func:`figures`). One function per
section of ``results.md`` and per figure (group).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from apf_mujoco.bench.paper import (
    FIGURES,
    MOVING_PLANNERS,
    OURS,
    PAPER,
    PAPER_CITATION,
    PARAM_FIGURES,
    PEER_LABELS,
    RULES_PLANNERS,
)
from apf_mujoco.planning.scenario import Scenario

if TYPE_CHECKING:
    from apf_mujoco.planning.planners import PlanResult

__all__ = ["figures", "markdown", "summary_table"]


# ---------------------------------------------------------------------------- figures


def _fig_paths(
    out: Path,
    scn: Scenario,
    st: dict[str, Any],
    plans: Mapping[str, PlanResult],
    optimum: Mapping[str, np.ndarray],
) -> None:
    """Fig. 13: every static case's APF points and RS path, and the shortest path."""
    from apf_mujoco.bench.plotting import plot_plans

    names = [c["case"] for c in st["cases"]]
    plot_plans(
        scn,
        [(scn.case(n), plans[n]) for n in names],
        out / "fig13_paths.png",
        title=f"{scn.name}: improved APF points (blue), RS paths (red), shortest (green) - Fig. 13",
        optimum={n: optimum[n] for n in names if len(optimum[n]) >= 2},
    )


def _fig_static_bars(out: Path, scn: Scenario, st: dict[str, Any]) -> None:
    """Figs. 14-15: path length and plan time per static case, ours and the peers."""
    from apf_mujoco.bench.plotting import plot_bar_per_case

    def col(planner: str, key: str) -> list[float]:
        return [c["planners"][planner][key] for c in st["cases"]]

    def peer(name: str, key: str) -> list[float]:
        return [c["peers"][name][key] for c in st["cases"]]

    labels = {
        "improved APF": "improved-apf",
        "improved APF + RS": "improved-apf-rs",
        "bidirectional APF + RS": "bidirectional-apf-rs",
    }
    lengths = {k: col(p, "length_m") for k, p in labels.items()}
    times = {k: col(p, "plan_time_ms") for k, p in labels.items()}
    if st["peers"]["available"]:
        for k, label in PEER_LABELS.items():
            lengths[label] = peer(k, "length_m")
            times[label] = peer(k, "plan_time_ms")
    lengths["shortest path"] = [c["shortest_m"] for c in st["cases"]]
    names = [c["case"] for c in st["cases"]]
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


def _fig_moving(out: Path, mv: Sequence[dict[str, Any]]) -> None:
    """Fig. 17: control steps to catch each moving target."""
    from apf_mujoco.bench.plotting import plot_bar_per_case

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


def _fig_parameters(out: Path, studies: dict[str, Any]) -> None:
    """Figs. 22-24: path length as each studied parameter varies."""
    from apf_mujoco.bench.plotting import plot_parameter_study

    for param, fig in PARAM_FIGURES.items():
        study = studies.get(param)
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


def _fig_bidirectional(out: Path, bd: Sequence[dict[str, Any]], paper: Sequence[dict]) -> None:
    """Figs. 25-26: bidirectional vs one-way, length and plan-time ratio: the
    paper's variant (improved-APF paths compared) and ours (RS paths)."""
    from apf_mujoco.bench.plotting import plot_bar_per_case

    plot_bar_per_case(
        [b["case"] for b in bd],
        {
            "one-way improved APF": [b["one_way_m"] for b in paper],
            "bidirectional improved APF (Section 5.2)": [b["bidirectional_m"] for b in paper],
            "one-way improved APF + RS": [b["one_way_m"] for b in bd],
            "bidirectional APF + RS (ours)": [b["bidirectional_m"] for b in bd],
        },
        out / "fig25_bidirectional_length.png",
        ylabel="path length [m]",
        title="Bidirectional vs one-way path length (Fig. 25)",
    )
    plot_bar_per_case(
        [b["case"] for b in bd],
        {
            "improved APF (Section 5.2)": [b["time_ratio"] for b in paper],
            "improved APF + RS (ours)": [b["time_ratio"] for b in bd],
        },
        out / "fig26_bidirectional_time.png",
        ylabel="plan time ratio",
        title="Bidirectional / one-way planning time (Fig. 26)",
    )


def figures(
    out: Path,
    scn: Scenario,
    data: dict[str, Any],
    plans: Mapping[str, PlanResult],
    optimum: Mapping[str, np.ndarray],
) -> list[str]:
    """Draw every figure of :data:`~apf_mujoco.bench.paper.FIGURES` into ``out``; the
    names of those written.

    ``scn`` is the static scenario, ``plans`` its improved-apf-rs plan per case
    and ``optimum`` the shortest path per case (Fig. 13).
    """
    _fig_paths(out, scn, data["static"], plans, optimum)
    _fig_static_bars(out, scn, data["static"])
    _fig_moving(out, data["moving"]["cases"])
    _fig_parameters(out, data["parameters"]["studies"])
    bd = data["bidirectional"]
    _fig_bidirectional(out, bd["cases"], bd.get("paper_cases", bd["cases"]))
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


def _mean_len_cell(s: dict[str, Any]) -> str:
    n = "" if s["successes"] == s["cases"] else f", {s['successes']} cases"
    return f"{_f(s['length_m'])} ({_f(s['ratio'], 3)}{n})"


def _times(row: dict[str, Any]) -> str:
    return f"{_f(row['plan_time_ms'], 3)} / {_f(row['plan_time_cold_ms'], 3)}"


def _table(head: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return lines


def _peer_keys(st: dict[str, Any]) -> list[str]:
    """The peers in the static tables: all of them, or none when OMPL was missing."""
    return list(PEER_LABELS) if st["peers"]["available"] else []


def _md_header(meta: dict[str, Any]) -> list[str]:
    """Title, paper, the run (date, machine, versions, seed, timing) and how to read it."""
    run = "fast (smoke) run" if meta["fast"] else "full run"
    return [
        "# Reproduction: improved APF-based regression search",
        "",
        f"Paper: {PAPER_CITATION}.",
        "",
        f"* date: {meta['date']}",
        f"* machine: {meta['machine']}",
        f"* apf-mujoco {meta['package_version']}, seed {meta['seed']}, "
        f"{run}, {meta['workers']} worker(s), "
        f"{meta['wall_time_s']:.0f} s",
        f"* timing: {meta['timing_note']}",
        "",
        "Lengths are metres, with the ratio to the true shortest collision-free path of "
        "the robot centre in C-space in brackets (visibility graph; a lower bound, so "
        "every ratio is >= 1). Every per-case plan time is a median over repeated plans; "
        "the mean rows are means over the cases: of the lengths and ratios over the cases a "
        "planner succeeded in, of the per-case median plan times over all cases.",
        "",
    ]


def _md_static_intro(st: dict[str, Any]) -> list[str]:
    """What the static tables hold: the scenario, the timing, how the peers were run."""
    lines = [
        "## Static cases (Figs. 13-15)",
        "",
        f"`{st['file']}`, {len(st['cases'])} cases. Plan times: median of {st['repeats']} "
        f"plans on a prepared world view (warm, as in replanning) / median of "
        f"{st['cold_repeats']} on a fresh one (cold: free-space polygons built inside the "
        "timing).",
        "",
    ]
    p = st["peers"]
    if not p["available"]:
        return [*lines, f"OMPL peers: {p['note']}.", ""]
    return [
        *lines,
        "OMPL peers (`apf_mujoco.bench.peers`): same C-space, "
        f"clearance D0 = {p['clearance']:g} m "
        "(start and goal exempt), exact segment checks; RRTConnect until its first "
        f"solution, RRT* for {p['RRTstar_budget_ms']:g} ms, both then `simplifyMax`. "
        f"Median over {p['RRTConnect_runs']} / {p['RRTstar_runs']} seeds.",
        "",
    ]


def _md_length_table(st: dict[str, Any]) -> list[str]:
    """Fig. 14 as a table: length (ratio) per case and planner, means, the paper's means."""
    peer_keys = _peer_keys(st)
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
    rows.append(
        [
            "**mean over cases**",
            _f(m["shortest_m"]),
            f"{m['apf']['successes']}/{m['apf']['cases']} ok",
            *(_mean_len_cell(m[p]) for p in OURS[1:]),
            *(_mean_len_cell(m[k]) for k in peer_keys),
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
    return ["### Path length (Fig. 14)", "", *_table(head, rows), ""]


def _md_time_table(st: dict[str, Any]) -> list[str]:
    """Fig. 15 as a table: plan times per case and planner, means, the paper's (C++)."""
    peer_keys = _peer_keys(st)
    head = ["case", *OURS, *(PEER_LABELS[k] for k in peer_keys)]
    rows = []
    for c in st["cases"]:
        cells = [c["case"]]
        cells += [_times(c["planners"][p]) for p in OURS]
        cells += [_f(c["peers"][k]["plan_time_ms"], 1) for k in peer_keys]
        rows.append(cells)
    m = st["means"]
    rows.append(
        [
            "**mean of the medians**",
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
    return [
        "### Plan time, ms (Fig. 15): per case, ours median warm / median cold; "
        "OMPL median whole call",
        "",
        *_table(head, rows),
        "",
    ]


def _md_rules_table(st: dict[str, Any]) -> list[str]:
    """The same cases under both rule sets (``tuning.rules``): length (ratio)."""
    if "rules" not in st["means"]:
        return []
    sets = list(st["means"]["rules"])
    head = ["case", *(f"{p} ({r})" for p in RULES_PLANNERS for r in sets)]
    rows = []
    for c in st["cases"]:
        rows.append(
            [c["case"], *(_len_cell(c["rules"][r][p]) for p in RULES_PLANNERS for r in sets)]
        )
    m = st["means"]["rules"]
    rows.append(["**mean**", *(_mean_len_cell(m[r][p]) for p in RULES_PLANNERS for r in sets)])
    return [
        "### Rule sets: ours and the paper's",
        "",
        "The same cases planned under each rule set (`--rules`): `paper` is the paper's "
        "method alone (Fig. 7's shorter side, RS at exactly D0); `ours` escapes along the way "
        "to the goal on the known map and erases loops before RS. Length in m "
        "(length / shortest).",
        "",
        *_table(head, rows),
        "",
    ]


def _md_static(st: dict[str, Any]) -> list[str]:
    """The section of Figs. 13-15: intro, length and time tables, the figures."""
    return [
        *_md_static_intro(st),
        *_md_length_table(st),
        *_md_rules_table(st),
        *_md_time_table(st),
        "![Fig. 13](fig13_paths.png)",
        "",
        "![Fig. 14](fig14_path_length.png) ![Fig. 15](fig15_plan_time.png)",
        "",
    ]


def _md_equal_time(eq: dict[str, Any] | None, means: dict[str, Any]) -> list[str]:
    """RRT* at our RS plan time, per case (nothing without the peers)."""
    if eq is None:
        return []
    ours_rs = means["improved-apf-rs"]
    budgets = [c["budget_ms"] for c in eq["cases"]]
    rows = [
        [
            c["case"],
            _f(c["budget_ms"], 2),
            f"{c['successes']}/{c['runs']}",
            _len_cell(c) if c["successes"] else "-",
            _f(c["plan_time_ms"], 2),
        ]
        for c in eq["cases"]
    ]
    return [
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
            ["case", "budget ms", "RRT* successes", "median m (ratio)", "median call ms"], rows
        ),
        "",
    ]


def _md_moving(mv: dict[str, Any]) -> list[str]:
    """The section of Fig. 17: control steps and sim time per moving target and planner."""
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
    return [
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


def _md_study(param: str, study: dict[str, Any]) -> list[str]:
    """One parameter's table: length per value, per planner and case."""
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
    return [
        f"### {param} (default {study['default']:g})",
        "",
        *_table([param, *keys], rows),
        "",
        f"![{param}]({PARAM_FIGURES[param]})",
        "",
    ]


def _md_parameters(pr: dict[str, Any]) -> list[str]:
    """The section of Figs. 22-24: one table per parameter."""
    lines = [
        "## Parameter study (Figs. 22-24)",
        "",
        f"Path length (m) on cases {', '.join(pr['cases'])} as one parameter varies "
        "(the others at their defaults).",
        "",
    ]
    for param, study in pr["studies"].items():
        lines += _md_study(param, study)
    return lines


def _md_bidirectional_rows(cases: Sequence[dict[str, Any]], bm: dict[str, Any]) -> list[list]:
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
        for b in cases
    ]
    rows.append(
        [
            "**mean over cases**",
            "",
            "",
            _f(bm["length_ratio"], 3),
            f"{bm['shorter']} shorter",
            "",
            "",
            _f(bm["time_ratio"], 2),
        ]
    )
    return rows


def _md_bidirectional(bd: dict[str, Any]) -> list[str]:
    """The section of Figs. 25-26: one-way vs bidirectional length and time per
    case, the paper's variant (improved-APF paths) and ours (RS paths)."""
    tables: list[str] = []
    variants = [("ours: RS paths compared", "one-way RS m", bd["cases"], bd["means"])]
    if "paper_cases" in bd:
        variants.insert(
            0,
            (
                "Section 5.2: improved-APF paths compared (`bidirectional-apf`)",
                "one-way improved APF m",
                bd["paper_cases"],
                bd["paper_means"],
            ),
        )
    for title, one_way, cases, means in variants:
        head = [
            "case",
            one_way,
            "bidirectional m",
            "length ratio",
            "kept",
            "one-way median ms",
            "bidirectional median ms",
            "time ratio",
        ]
        tables += [f"{title}:", "", *_table(head, _md_bidirectional_rows(cases, means)), ""]
    return [
        "## Bidirectional (Figs. 25-26)",
        "",
        *tables,
        "![Fig. 25](fig25_bidirectional_length.png) ![Fig. 26](fig26_bidirectional_time.png)",
        "",
    ]


def markdown(data: dict[str, Any]) -> str:
    """``results.md``: one section per experiment, tables linking the figures."""
    st = data["static"]
    lines = [
        *_md_header(data["meta"]),
        *_md_static(st),
        *_md_equal_time(data["equal_time"], st["means"]),
        *_md_moving(data["moving"]),
        *_md_parameters(data["parameters"]),
        *_md_bidirectional(data["bidirectional"]),
        *_md_tuning(data.get("tuning", {})),
    ]
    return "\n".join(lines)


def _md_tuning(tuning: dict[str, dict[str, Any]]) -> list[str]:
    """The implementation's constants each scenario ran with (``Tuning``)."""
    if not tuning:
        return []
    names = list(tuning)
    lines = [
        "",
        "## Tuning",
        "",
        "The constants the paper leaves open (`apf_mujoco.planning.scenario.Tuning`, "
        "a scenario file's `tuning:` block):",
        "",
    ]
    rows = [[k, *(_tuning_value(tuning[n][k]) for n in names)] for k in tuning[names[0]]]
    return lines + _table(["field", *(f"`{n}`" for n in names)], rows)


def _tuning_value(v: Any) -> str:
    """A tuning value for the table: a number, a name (the rule set), or the list
    of switched-off mechanisms."""
    if isinstance(v, list):
        return ", ".join(v) or "(none)"
    if isinstance(v, str):
        return v
    return format(v, "g")


def summary_table(data: dict[str, Any]) -> str:
    """The headline: means over the static cases next to the paper's.

    Lengths and ratios: means over the cases a planner succeeded in (and the max
    ratio); plan time: the mean over all cases of each case's median warm plan time.
    """
    st = data["static"]
    m = st["means"]
    rows = [(p, p) for p in OURS]
    rows += [(k, PEER_LABELS[k]) for k in _peer_keys(st)]
    head = (
        f"{'planner':<22} {'success':>7} {'mean m':>7} {'mean ratio':>10} {'max ratio':>9} "
        f"{'mean ms':>8}  paper (C++, means)"
    )
    lines = [
        f"{st['scenario']}: means over {len(st['cases'])} static cases (ratio = length / "
        "shortest: mean and max over the successful cases; mean ms = mean over the cases "
        "of each case's median warm plan time)",
        head,
        "-" * len(head),
    ]
    for key, label in rows:
        s = m[key]
        paper = PAPER.get(key)
        ref = f"{paper['length_m']:.2f} m, {paper['plan_time_ms']:.1f} ms" if paper else "-"
        lines.append(
            f"{label:<22} {s['successes']:>4}/{s['cases']:<2} {_f(s['length_m']):>7} "
            f"{_f(s['ratio'], 3):>10} {_f(s['max_ratio'], 3):>9} "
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
