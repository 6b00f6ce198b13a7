"""Rerun the paper's evaluation into an output folder: :func:`reproduce`.

The run's jobs (:mod:`.jobs`) go to the process pool (:mod:`.pool`), their
results are assembled into ``results.json`` (:mod:`.assembly`) with the run's
``meta`` (the paper, the run and the machine), and
:mod:`apf_mujoco.bench.report` draws the figures and writes ``results.md`` --
all into a temporary folder that then replaces the output folder whole
(:mod:`.output_folder`). With ``families`` the known-map families benchmark
(:mod:`apf_mujoco.bench.family_benchmark`) runs too.
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
from datetime import datetime
from pathlib import Path
from typing import Any

from apf_mujoco import __version__
from apf_mujoco.bench import report
from apf_mujoco.bench.measurement import machine_description
from apf_mujoco.bench.paper import PAPER_CITATION
from apf_mujoco.bench.reproduce.assembly import assemble
from apf_mujoco.bench.reproduce.config import RunConfig, cached_scenario, run_config
from apf_mujoco.bench.reproduce.jobs import jobs_of_run
from apf_mujoco.bench.reproduce.output_folder import _check_out_dir, _replacing
from apf_mujoco.bench.reproduce.pool import _run_jobs
from apf_mujoco.output import write_json

__all__ = ["reproduce"]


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
    scn = cached_scenario(str(cfg.static_file))
    dyn = cached_scenario(str(cfg.moving_file))
    static_names = [c.name for c in scn.select_cases(cfg.static_cases)]
    moving_names = [
        c.name for c in dyn.select_cases(cfg.moving_cases) if c.target_motion is not None
    ]
    res = _run_jobs(jobs_of_run(cfg, static_names, moving_names), workers, progress)
    data: dict[str, Any] = {
        "meta": _meta(cfg, workers),
        "tuning": {scn.name: scn.tuning.as_dict(), dyn.name: dyn.tuning.as_dict()},
        **assemble(cfg, static_names, moving_names, res),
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
