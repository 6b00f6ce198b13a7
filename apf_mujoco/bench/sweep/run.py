"""A sweep's run: the worlds of the grid (shard) not yet in the output, through an executor.

:func:`run_sweep` checks everything before any world runs (the options, the
output and the settings of the rows already there), hands the missing worlds
to an executor (:mod:`~apf_mujoco.bench.sweep.executors`) and appends each
row to the output (:class:`~apf_mujoco.bench.sweep.store.SweepFile`) in the
order the worlds finish (the grid's order only in this process). A row from a
worker of another version of apf-mujoco stops the sweep.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from apf_mujoco import __version__
from apf_mujoco.bench.sweep.executors import InProcess, LocalPool, RayCluster, make_executor
from apf_mujoco.bench.sweep.grid import SweepConfig, SweepError
from apf_mujoco.bench.sweep.scenario_files import ScenarioFileError, check_unchanged
from apf_mujoco.bench.sweep.store import SweepFile, _check_settings, check_output


@dataclass
class SweepReport:
    """What :func:`run_sweep` did: ``rows`` are the shard's rows (found and new),
    in grid order; ``done`` of them were run now, ``skipped`` found in the file."""

    out: Path
    executor: str
    total: int
    skipped: int
    done: int
    wall_time_s: float
    rows: list[dict[str, Any]] = field(default_factory=list)
    dropped_tail: int = 0
    duplicates: int = 0

    @property
    def worlds_per_s(self) -> float:
        """Worlds run per second of wall time (NaN when none ran)."""
        return self.done / self.wall_time_s if self.done and self.wall_time_s > 0 else math.nan


Progress = Callable[[int, int, Mapping[str, Any]], None]


def run_sweep(
    config: SweepConfig,
    out: str | os.PathLike[str],
    *,
    jobs: int = 1,
    ray: str | None = None,
    progress: Progress | None = None,
    executor: InProcess | LocalPool | RayCluster | None = None,
) -> SweepReport:
    """Run the worlds of ``config`` not yet in ``out``, appending a line per world.

    ``jobs``: local worker processes (1: this process); ``ray``: send the worlds
    to Ray instead (see :class:`RayCluster`); or an ``executor`` made by the
    caller (left open). ``progress(done, todo, row)`` is called after each line
    is written. Everything is checked before any world runs: the options
    (:class:`SweepConfig`), the output (a ``.jsonl`` file that can be written,
    not locked, holding only sweep rows, those of this mode with these
    settings; :class:`SweepError` naming ``--out``), and that the scenario files
    are those the rows of their worlds were run from (``--scenarios``). An interruption
    (``KeyboardInterrupt``, :class:`~apf_mujoco.output.Interrupted`) ends the
    workers and leaves only complete lines in ``out``.
    """
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise SweepError("--jobs", f"expected a whole number >= 1, got {jobs!r}")
    check_output(out)
    settings = config.settings()
    t0 = time.perf_counter()
    sink = SweepFile(out)
    own = executor is None
    ex = None
    failed = True
    try:
        _check_settings(sink.rows.values(), config.mode, settings, repr(str(out)))
        try:
            check_unchanged(sink.rows.values(), config.mode, config.files, repr(str(out)))
        except ScenarioFileError as err:
            raise SweepError("--scenarios", str(err)) from None
        keys = config.worlds()
        todo = [k for k in keys if k not in sink.rows]
        if todo:
            ex = make_executor(jobs, ray) if own else executor
            for row in ex.results((k, settings, config.source_of(k)) for k in todo):
                if row.get("version") != __version__:
                    raise SweepError(
                        "--ray" if ray else "--jobs",
                        f"a worker on {row.get('host')!r} runs apf-mujoco {row.get('version')}, "
                        f"this sweep {__version__}: install the same version everywhere",
                    )
                sink.append(row)
                if progress is not None:
                    progress(sink.written, len(todo), row)
        failed = False
    finally:
        if own and ex is not None:
            ex.close(abort=failed)
        sink.close()
    return SweepReport(
        out=Path(out),
        executor=ex.name if ex is not None else "none needed",
        total=len(keys),
        skipped=len(keys) - len(todo),
        done=len(todo),
        wall_time_s=time.perf_counter() - t0,
        rows=[sink.rows[k] for k in keys],
        dropped_tail=sink.dropped_tail,
        duplicates=sink.duplicates,
    )
