"""Executors of a sweep's worlds: in this process, a local process pool, or Ray.

Results are the same whichever runs them, apart from timings
(:data:`~apf_mujoco.bench.sweep.rows.TIMING_KEYS`): in this process
(``jobs=1``, :class:`InProcess`), a local process pool of ``jobs`` workers
(:class:`LocalPool`), or Ray (:class:`RayCluster`: ``"auto"``, an address such
as ``ray://head:10001``, or ``"local"`` for a private Ray instance of ``jobs``
CPUs; the ``cluster`` extra). On a cluster every node needs the same version
of apf-mujoco installed. Each yields a world's row as soon as it is finished.

A job is ``(key, settings)``, or ``(key, settings, source)`` for the world of a
scenario file (:class:`~apf_mujoco.bench.sweep.scenario_files.ScenarioFile`,
the loaded scenario with it, so no worker reads the file; Ray stores each file's
once in its object store).
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing
import signal
import socket
from collections.abc import Iterable, Iterator, Mapping
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import Any

from apf_mujoco.bench._cli import (
    end_with_parent,
    from_main_thread,
    no_sigint_in_workers,
    stop_pool,
)
from apf_mujoco.bench.sweep.grid import SweepError, WorldKey
from apf_mujoco.bench.sweep.scenario_files import ScenarioFile
from apf_mujoco.bench.sweep.world import run_world
from apf_mujoco.output import SIGNALS


def _worker_init(pdeathsig: bool = True) -> None:
    """A pool worker ends with its parent (even a ``kill -9`` of it) and ignores
    Ctrl-C (the parent stops the pool)."""
    end_with_parent(pdeathsig=pdeathsig)
    signal.signal(signal.SIGINT, signal.SIG_IGN)


Job = tuple[WorldKey, Mapping[str, Any]] | tuple[WorldKey, Mapping[str, Any], ScenarioFile | None]


def _args(job: Job) -> tuple[Any, ...]:
    """:func:`run_world`'s arguments of a job: ``(key, settings)``, and the source of a
    scenario file's world."""
    key, settings, *rest = job
    return (key, settings) if not rest or rest[0] is None else (key, settings, rest[0])


class InProcess:
    """Runs the worlds one after the other in this process."""

    name = "in-process"

    def results(self, jobs: Iterable[Job]) -> Iterator[dict[str, Any]]:
        """The row of every job, as each finishes."""
        for job in jobs:
            yield run_world(*_args(job))

    def close(self, *, abort: bool = False) -> None:
        """Nothing to clean up."""


class LocalPool:
    """A local process pool of ``jobs`` workers (spawned, so no thread is forked);
    at most ``2 * jobs`` worlds are handed out at a time. The workers end with
    this process, however it ends (:func:`~apf_mujoco.bench._cli.end_with_parent`)."""

    def __init__(self, jobs: int) -> None:
        self.name = f"local pool of {jobs}"
        self.window = 2 * jobs
        ctx = multiprocessing.get_context("spawn")
        self.pool = ProcessPoolExecutor(
            max_workers=jobs,
            mp_context=ctx,
            initializer=_worker_init,
            initargs=(from_main_thread(),),
        )
        self.pending: set[Future] = set()

    def results(self, jobs: Iterable[Job]) -> Iterator[dict[str, Any]]:
        """The row of every job, as each finishes (in the order they finish)."""
        it = iter(jobs)

        def fill() -> None:
            for job in it:
                with no_sigint_in_workers():
                    self.pending.add(self.pool.submit(run_world, *_args(job)))
                if len(self.pending) >= self.window:
                    return

        fill()
        while self.pending:
            done, _ = wait(self.pending, return_when=FIRST_COMPLETED)
            for fut in done:
                self.pending.discard(fut)
                yield fut.result()
            fill()

    def close(self, *, abort: bool = False) -> None:
        """Shut the pool down; ``abort``: cancel what waits and end the workers now."""
        if not abort:
            self.pool.shutdown()
            return
        stop_pool(self.pool)


class RayCluster:
    """Sends the worlds to Ray: ``address`` ``"auto"`` (the cluster this machine
    belongs to), ``"local"`` (a private instance of ``jobs`` CPUs, ended on
    :meth:`close`) or a cluster address (``ray://head:10001``, ``head:6379``).
    When Ray is already initialised in this process (``ray.init`` by the
    caller), that connection is used and left open. At most twice the
    cluster's CPUs worlds are in flight."""

    def __init__(self, address: str, jobs: int) -> None:
        from apf_mujoco.extras import require

        ray = require("ray", "cluster", "--ray")
        self.ray = ray
        self.owned = False
        if not ray.is_initialized():
            self._connect(address, jobs)
            self.owned = True
        cpus = int(ray.cluster_resources().get("CPU", 1) or 1)
        self.name = f"Ray ({cpus} CPUs)"
        self.window = max(2, 2 * cpus)
        self.task = ray.remote(num_cpus=1)(run_world)
        self.pending: dict[Any, WorldKey] = {}
        self.sources: dict[str, Any] = {}  # a scenario file's family -> its object ref

    def _connect(self, address: str, jobs: int) -> None:
        kw: dict[str, Any] = {"logging_level": logging.WARNING, "include_dashboard": False}
        if address == "local":  # always a new private instance, never a running cluster
            kw.update(address="local", num_cpus=jobs)
        else:
            if address != "auto":
                _probe(address)  # ray.init retries an unreachable address for minutes
            kw["address"] = address
        saved = {s: signal.getsignal(s) for s in SIGNALS}
        try:
            self.ray.init(**kw)
        except Exception as err:  # ConnectionError, ValueError, RuntimeError, grpc errors
            text = " ".join(str(err).split()) or type(err).__name__
            raise SweepError("--ray", f"cannot start or reach Ray at {address!r}: {text}") from None
        finally:
            for s, h in saved.items():  # ray.init sets a SIGTERM handler of its own
                signal.signal(s, h if h is not None else signal.SIG_DFL)

    def results(self, jobs: Iterable[Job]) -> Iterator[dict[str, Any]]:
        """The row of every job, as each finishes (in the order they finish)."""
        ray = self.ray
        it = iter(jobs)

        def fill() -> None:
            for job in it:
                key, settings, *source = _args(job)
                if source:  # stored once per file, passed by reference
                    f = source[0]
                    if f.family not in self.sources:
                        self.sources[f.family] = ray.put(f)
                    source = [self.sources[f.family]]
                self.pending[self.task.remote(tuple(key), dict(settings), *source)] = key
                if len(self.pending) >= self.window:
                    return

        fill()
        while self.pending:
            ready, _ = ray.wait(list(self.pending), num_returns=1)
            for ref in ready:
                self.pending.pop(ref)
                yield ray.get(ref)
            fill()

    def close(self, *, abort: bool = False) -> None:
        """Cancel what is in flight (``abort``); disconnect when this object connected."""
        ray = self.ray
        if abort:
            for ref in list(self.pending):
                with contextlib.suppress(Exception):
                    ray.cancel(ref, force=True)
        self.pending.clear()
        self.sources.clear()
        if self.owned:
            ray.shutdown()


#: Seconds to wait for a Ray head to accept a connection before giving up.
PROBE_TIMEOUT_S = 10.0


def _probe(address: str) -> None:
    """:class:`SweepError` unless something accepts connections at ``address``
    (``HOST:PORT`` or ``ray://HOST:PORT``) within :data:`PROBE_TIMEOUT_S`."""
    hostport = address.removeprefix("ray://")
    host, sep, port_text = hostport.rpartition(":")
    try:
        port = int(port_text)
        if not sep or not host or not 0 < port < 65536:
            raise ValueError
    except ValueError:
        raise SweepError(
            "--ray", f"expected auto, local, HOST:PORT or ray://HOST:PORT, got {address!r}"
        ) from None
    try:
        with socket.create_connection((host.strip("[]"), port), timeout=PROBE_TIMEOUT_S):
            pass
    except OSError as err:
        why = err.strerror or str(err) or type(err).__name__
        raise SweepError("--ray", f"cannot reach a Ray head at {address!r}: {why}") from None


def make_executor(jobs: int = 1, ray: str | None = None) -> InProcess | LocalPool | RayCluster:
    """Ray at ``ray`` when given, else a local pool of ``jobs`` workers (1: this process)."""
    if ray is not None:
        return RayCluster(ray, jobs)
    if jobs <= 1:
        return InProcess()
    return LocalPool(jobs)
