"""The process pool that runs a reproduction's jobs, and how it is stopped.

The jobs (:mod:`.jobs`) run in a :class:`~concurrent.futures.ProcessPoolExecutor`
of spawned workers (``workers=1``: in this process), each warmed up first so
that no timed plan pays for compiling the kernels. Results are filed by the
job's key, so the numbers do not depend on the order in which jobs finish. A
failed job or an interrupt (Ctrl-C, SIGTERM) cancels the jobs not started and
ends the workers at once, not after their current job; the workers also end
when this process dies (even by ``kill -9``).
"""

from __future__ import annotations

import multiprocessing
import sys
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any

from apf_mujoco.bench._cli import (
    end_with_parent,
    from_main_thread,
    no_sigint_in_workers,
    stop_pool,
)
from apf_mujoco.bench.reproduce.jobs import Job, init_worker, warm_up_process


def _init_worker(pdeathsig: bool = True) -> None:
    """A worker ends with its parent (even a ``kill -9`` of it), then starts as
    :func:`~apf_mujoco.bench.reproduce.jobs.init_worker` says."""
    end_with_parent(pdeathsig=pdeathsig)
    init_worker()


def _run_jobs(jobs: Sequence[Job], workers: int, progress: bool) -> dict[Any, Any]:
    """Run ``(key, fn, args)`` jobs, in order of submission; results by key."""
    from tqdm import tqdm

    show = progress and sys.stderr.isatty()
    bar = tqdm(total=len(jobs), desc="reproduce", unit="job", disable=not show, file=sys.stderr)
    out: dict[Any, Any] = {}
    try:
        if workers <= 1:
            warm_up_process()
            for key, fn, args in jobs:
                bar.set_postfix_str(str(key), refresh=False)
                out[key] = fn(*args)
                bar.update()
            return out
        ctx = multiprocessing.get_context("spawn")  # no forking of a threaded parent
        ex = ProcessPoolExecutor(
            max_workers=workers,
            mp_context=ctx,
            initializer=_init_worker,
            initargs=(from_main_thread(),),
        )
        try:
            with no_sigint_in_workers():
                futures = {ex.submit(fn, *args): key for key, fn, args in jobs}
            for fut in as_completed(futures):
                out[futures[fut]] = fut.result()
                bar.set_postfix_str(str(futures[fut]), refresh=False)
                bar.update()
        except BaseException:  # a failed job, Ctrl-C: no waiting for the rest
            _stop(ex)
            raise
        ex.shutdown()
        return out
    finally:
        bar.close()


def _stop(pool: ProcessPoolExecutor) -> None:
    """Cancel the jobs not started and end the workers now, not after their current job."""
    stop_pool(pool)
