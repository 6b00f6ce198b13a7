"""The figure of a sweep: success rate and mean length / optimal per family (the ``plot`` extra)."""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from apf_mujoco.bench.families import FAMILIES
from apf_mujoco.bench.sweep.grid import SweepError
from apf_mujoco.bench.sweep.summary import summarize


def plot_summary(rows: Iterable[Mapping[str, Any]], path: str | os.PathLike[str]) -> Path:
    """Success rate and mean length / optimal per family, one bar per
    (mode, size, planner, knowledge); written atomically in the format of
    ``path``'s extension (needs the ``plot`` extra)."""
    import numpy as np

    from apf_mujoco.bench.plotting import _new_figure, _save, _start

    _start(path)
    summary = summarize(rows)
    if not summary:
        raise SweepError("--plot", "no sweep rows to draw")
    families = [f for f in FAMILIES if any(s["family"] == f for s in summary)]
    families += sorted({s["family"] for s in summary} - set(families))
    series: dict[tuple, dict[str, Mapping[str, Any]]] = {}
    for s in summary:
        label = (s["mode"], s["size"], s["planner"], s["knowledge"])
        series.setdefault(label, {})[s["family"]] = s
    fig = _new_figure(max(6.0, 1.6 * len(families) + 3.0), 7.0)
    ax_ok, ax_ratio = fig.subplots(2, 1, sharex=True)
    width = 0.8 / len(series)
    x = np.arange(len(families))
    for j, ((mode, size, planner, knowledge), per) in enumerate(series.items()):
        label = f"{planner}, {knowledge}, {size:g} m ({mode})"
        ok = [
            100.0 * per[f]["successes"] / per[f]["cases"] if f in per and per[f]["cases"] else 0.0
            for f in families
        ]
        ratio = [per[f]["ratio_mean"] if f in per else math.nan for f in families]
        pos = x - 0.4 + width * (j + 0.5)
        ax_ok.bar(pos, ok, width, label=label)
        ax_ratio.bar(pos, np.nan_to_num(ratio, nan=0.0), width, label=label)
    ax_ok.set_ylabel("success (%)")
    ax_ok.set_ylim(0, 100 + 12 * math.ceil(len(series) / 3))  # room for the legend on top
    ax_ok.set_yticks(range(0, 101, 20))
    ax_ok.legend(fontsize="small", loc="upper center", ncol=min(3, len(series)))
    ax_ratio.set_ylabel("length / optimal (mean)")
    ax_ratio.axhline(1.0, color="black", linewidth=0.8)
    lows = [s["ratio_mean"] for s in summary if math.isfinite(s["ratio_mean"])]
    if lows:
        ax_ratio.set_ylim(0.95, max(lows) * 1.05 + 0.01)
    ax_ratio.set_xticks(x, families)
    n = sum(s["worlds"] for s in summary)
    fig.suptitle(f"apf-mujoco sweep: {n} worlds")
    return _save(fig, path)
