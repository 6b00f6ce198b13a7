"""How the benchmarks record what they measure, so that runs can be compared.

Every random choice of a benchmark job is seeded from the run's seed and the
job's name only (:func:`job_seed`), never from the worker that runs it or the
order in which jobs finish, so the numbers do not depend on the number of
workers. Medians and means of nothing are NaN (:func:`median_or_nan`,
:func:`mean_or_nan`), so a planner that never succeeded still gets a row.
What is measured on a clock is recorded with the machine it ran on
(:func:`machine_description`).
"""

from __future__ import annotations

import math
import os
import platform
import statistics
import zlib
from collections.abc import Sequence
from importlib import metadata
from pathlib import Path

import numpy as np

__all__ = ["job_seed", "machine_description", "mean_or_nan", "median_or_nan"]


def job_seed(*parts: object) -> int:
    """A seed from names only: ``parts`` are the run's seed and the job's name."""
    return zlib.crc32(repr(parts).encode()) & 0x7FFFFFFF


def median_or_nan(xs: Sequence[float]) -> float:
    """The median of ``xs``; NaN when empty."""
    return float(statistics.median(xs)) if xs else math.nan


def mean_or_nan(xs: Sequence[float]) -> float:
    """The mean of ``xs``; NaN when empty."""
    return float(np.mean(xs)) if len(xs) else math.nan


def machine_description(libraries: Sequence[str] = ("numpy", "numba", "mujoco", "ompl")) -> str:
    """CPU model, core count, Python and the versions of ``libraries`` (those installed)."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    text = f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}"
    versions = []
    for name in libraries:
        try:
            versions.append(f"{name} {metadata.version(name)}")
        except metadata.PackageNotFoundError:
            continue
    return ", ".join([text, *versions])
