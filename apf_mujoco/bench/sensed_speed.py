"""Sensed worlds at scale in MuJoCo: the control loop's time, step by step.

For every family x side (:func:`~apf_mujoco.bench.families.family_scenario`,
seed ``seed``, its first case) the case is driven in MuJoCo
(:func:`~apf_mujoco.sim.episode.run_episode`) with the given knowledge
(``unknown``: every wall seen by the 72 rangefinders of 3 m; ``partial``: the
static map known, the scan on top), rules ``ours``, up to ``time_limit``
simulated seconds; once as it is and once per variant of ``variants`` (a
name and the mechanisms it switches off, e.g. ``seen_map_update``: the seen
map's search started over at every new way, as before it was updated where
the map changed), side by side in one run on the same machine. Per run: how
it ended (reached, contacts), the simulated and wall times and their ratio
(the real-time factor, MuJoCo's physics included), the replanning time per
control step (median, p95, max), the driven length and the process's peak
memory so far. Times depend on the machine and its load.
``scripts/benchmark_scaling.py --sections sensed`` runs it.
"""

from __future__ import annotations

import dataclasses
import resource
import sys
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from apf_mujoco.bench.families import GenerationError, family_scenario
from apf_mujoco.bench.measurement import machine_description
from apf_mujoco.sim.episode import run_episode

__all__ = ["run_sensed_speed", "sensed_speed_markdown"]


def _one(family: str, size: float, seed: int, knowledge: str, time_limit: float, without) -> dict:
    sc = family_scenario(family, size=size, seed=seed, n_cases=1)
    case = dataclasses.replace(sc.cases[0], knowledge=knowledge, time_limit=float(time_limit))
    tuning = dataclasses.replace(sc.tuning, without=frozenset(without))
    sc = dataclasses.replace(sc, cases=(case,), tuning=tuning)
    t0 = time.perf_counter()
    ep = run_episode(sc, case)
    wall = time.perf_counter() - t0
    rt = np.asarray(ep.replan_times_ms, dtype=float)
    return {
        "family": family,
        "size": float(size),
        "obstacles": len(sc.obstacles),
        "success": bool(ep.success),
        "reason": ep.reason,
        "contacts": len(ep.contacts),
        "sim_s": float(ep.sim_time_s),
        "wall_s": wall,
        "rtf": float(ep.sim_time_s) / wall if wall > 0 else float("nan"),
        "prepare_ms": float(ep.prepare_ms),
        "replan_median_ms": float(np.median(rt)) if len(rt) else float("nan"),
        "replan_p95_ms": float(np.percentile(rt, 95)) if len(rt) else float("nan"),
        "replan_max_ms": float(rt.max()) if len(rt) else float("nan"),
        "steps": len(rt),
        "slowest_steps": [[int(i), float(rt[i])] for i in np.argsort(rt)[::-1][:3]],
        "driven_m": float(ep.path_length),
        # the process's peak so far (MB): the first rows of a size include its growth
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
    }


def run_sensed_speed(
    families: Sequence[str],
    sizes: Sequence[float],
    *,
    seed: int = 0,
    knowledge: str = "unknown",
    time_limit: float = 120.0,
    variants: Sequence[tuple[str, Sequence[str]]] = (("restarted", ("seen_map_update",)),),
) -> dict[str, Any]:
    """The runs of the module docstring: ``rows`` (one per family x side x
    variant, the default variant named ``"ours"``) and the machine."""
    # the kernels, and MuJoCo's first scene, before anything is timed
    warm = family_scenario("forest", size=10.0, seed=0, n_cases=1)
    run_episode(warm, warm.cases[0])
    rows, skipped = [], []
    for family in families:
        for size in sizes:
            try:
                family_scenario(family, size=size, seed=seed, n_cases=1)
            except GenerationError as exc:  # e.g. more obstacles than a scenario holds
                skipped.append(f"{family} {size:g} m: {exc}")
                continue
            for name, without in (("ours", ()), *variants):
                row = _one(family, size, seed, knowledge, time_limit, without)
                row["variant"] = name
                rows.append(row)
                print(
                    f"  {family} {size:g} m {name}: RTF {row['rtf']:.1f}, "
                    f"replan median {row['replan_median_ms']:.2f} ms",
                    file=sys.stderr,
                    flush=True,
                )
    return {
        "machine": machine_description(),
        "knowledge": knowledge,
        "seed": seed,
        "time_limit_s": float(time_limit),
        "rows": rows,
        "skipped": skipped,
    }


def sensed_speed_markdown(report: dict[str, Any]) -> str:
    """The runs as a Markdown table."""
    out = [
        f"Sensed worlds in MuJoCo ({report['knowledge']}, seed {report['seed']}, first case, "
        f"at most {report['time_limit_s']:g} s simulated; {report['machine']})",
        "",
        "| family | side m | boxes | variant | ended | contacts | sim s | wall s | RTF "
        "| replan median ms | p95 ms | max ms | driven m | peak RSS MB |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in report["rows"]:
        ended = "reached" if r["success"] else r["reason"]
        out.append(
            f"| {r['family']} | {r['size']:g} | {r['obstacles']} | {r['variant']} | {ended} "
            f"| {r['contacts']} | {r['sim_s']:.1f} | {r['wall_s']:.1f} | {r['rtf']:.1f} "
            f"| {r['replan_median_ms']:.2f} | {r['replan_p95_ms']:.2f} "
            f"| {r['replan_max_ms']:.1f} | {r['driven_m']:.1f} | {r['peak_rss_mb']:.0f} |"
        )
    out += [f"\nskipped: {s}" for s in report.get("skipped", [])]
    return "\n".join(out)
