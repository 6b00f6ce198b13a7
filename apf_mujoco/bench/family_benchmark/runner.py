"""Run the families benchmark: :func:`run_family_benchmark`.

Worlds are independent jobs (:mod:`.world_job`) run by a
:class:`~concurrent.futures.ProcessPoolExecutor` of spawned workers, which end
with this process however it ends (``workers=1``: in this process), each
process warmed up first so that no timed plan pays for
compiling the kernels; results are gathered in order, so they do not depend on
``workers`` -- except what is measured on a clock (plan times, RRT*, and
optima near their time limit).
"""

from __future__ import annotations

import dataclasses
import multiprocessing
import signal
import sys
import time
from collections.abc import Mapping
from concurrent.futures import ProcessPoolExecutor
from typing import Any

from apf_mujoco.bench._cli import (
    end_with_parent,
    from_main_thread,
    no_sigint_in_workers,
    stop_pool,
)
from apf_mujoco.bench.family_benchmark.config import FamilyBenchConfig, as_config, rule_sets
from apf_mujoco.bench.family_benchmark.summary import summarize
from apf_mujoco.bench.family_benchmark.world_job import ompl_ok, run_world_job
from apf_mujoco.bench.measurement import machine_description
from apf_mujoco.bench.shortest_path import visibility_shortest_path
from apf_mujoco.planning.scenario import Box
from apf_mujoco.planning.world import WorldView

__all__ = ["machine", "run_family_benchmark"]


def _warm_up() -> None:
    """Compile the kernels (and load OMPL) so that no timed plan pays for it."""
    from apf_mujoco.planning.planners import warm_up

    warm_up()
    world = WorldView.from_shapes((6.0, 6.0), 0.2, [Box((3.0, 3.0), (0.4, 2.0))])
    visibility_shortest_path(world, (1.0, 3.0), (5.0, 3.0))
    if ompl_ok():
        from apf_mujoco.bench.peers import plan_ompl

        plan_ompl(world, (1.0, 3.0), (5.0, 3.0), clearance=0.2, seed=0)


def _worker_ignore_sigint(pdeathsig: bool = True) -> None:
    """A worker ends with its parent (even a ``kill -9`` of it) and ignores Ctrl-C
    (the parent stops the pool)."""
    end_with_parent(pdeathsig=pdeathsig)
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _worker_init(pdeathsig: bool = True) -> None:
    _worker_ignore_sigint(pdeathsig)
    _warm_up()


def machine() -> str:
    """CPU model, core count and Python."""
    return machine_description(libraries=())


def run_family_benchmark(
    config: FamilyBenchConfig | Mapping[str, Any] | None = None, *, progress: bool = False
) -> dict[str, Any]:
    """Run the benchmark of ``config`` (a :class:`FamilyBenchConfig` or its fields);
    ``{"config", "meta", "worlds", "records", "summary"}``."""
    cfg = as_config(config)
    jobs = [(cfg, f, float(s), int(k)) for f in cfg.families for s in cfg.sizes for k in cfg.seeds]
    t0 = time.perf_counter()
    results: list[dict[str, Any]] = []
    if cfg.workers == 1 or len(jobs) == 1:
        if cfg.warm_up:
            _warm_up()
        for i, job in enumerate(jobs):
            results.append(run_world_job(job))
            _progress(progress, i + 1, len(jobs), job, t0)
    else:
        results = _run_in_pool(cfg, jobs, progress, t0)
    records = [r for res in results for r in res["records"]]
    worlds = [res["world"] for res in results]
    solvable = {(w["family"], w["size"], w["seed"], c["case"]): c["solvable"] for w in worlds
                for c in w["cases"]}  # fmt: skip
    for r in records:
        r["solvable"] = solvable[(r["family"], r["size"], r["seed"], r["case"])]
    config_dict = dataclasses.asdict(cfg)
    config_dict["family_options"] = {f: dict(o) for f, o in cfg.family_options}
    return {
        "config": config_dict,
        "meta": {
            "machine": machine(),
            "ompl_available": ompl_ok(),
            "rule_sets": [r for r in rule_sets() if r is not None],
            "wall_time_s": time.perf_counter() - t0,
        },
        "worlds": worlds,
        "records": records,
        "summary": summarize(records),
    }


def _run_in_pool(
    cfg: FamilyBenchConfig, jobs: list[tuple[Any, ...]], progress: bool, t0: float
) -> list[dict[str, Any]]:
    """The results of ``jobs`` from a pool of ``cfg.workers`` spawned workers (no
    thread of ours is forked), in order; a failed job or an interrupt ends the
    workers at once, not after their current job."""
    init = _worker_init if cfg.warm_up else _worker_ignore_sigint
    ctx = multiprocessing.get_context("spawn")
    pool = ProcessPoolExecutor(
        max_workers=cfg.workers, mp_context=ctx, initializer=init, initargs=(from_main_thread(),)
    )
    results = []
    try:
        with no_sigint_in_workers():
            futures = [pool.submit(run_world_job, job) for job in jobs]
        for i, (job, fut) in enumerate(zip(jobs, futures, strict=True)):
            results.append(fut.result())
            _progress(progress, i + 1, len(jobs), job, t0)
    except BaseException:
        stop_pool(pool)
        raise
    pool.shutdown()
    return results


def _progress(on: bool, done: int, total: int, job: tuple[Any, ...], t0: float) -> None:
    if on:
        _, family, size, seed = job
        print(
            f"[{done}/{total}] {family} {size:g} m seed {seed} ({time.perf_counter() - t0:.0f} s)",
            file=sys.stderr,
            flush=True,
        )
