"""The layout of a sweep's rows: its version, JSON-safe values, and the fields that are timings.

A row is one world of a sweep, one JSON line of its output: the key, the
sweep's settings, the world and one record per case (written by
:func:`~apf_mujoco.bench.sweep.world.run_world`). Results are the same
whichever executor runs them, apart from :data:`TIMING_KEYS`, which
:func:`comparable` strips.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

#: Version of the row layout; a file of another version is refused.
SWEEP_FORMAT = 1
#: Row and case fields measured on a clock or naming the machine: stripped by
#: :func:`comparable`. (An optimum's ``timeout`` status depends on the clock too.)
TIMING_KEYS: frozenset[str] = frozenset(
    {
        "plan_time_ms",
        "optimum_ms",
        "generation_ms",
        "wall_time_s",
        "replan_ms_median",
        "host",
    }
)


def _json_safe(obj: Any) -> Any:
    """JSON has no NaN or infinity: they become null (numpy scalars become numbers)."""
    if isinstance(obj, dict):
        return {str(k): _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_safe(v) for v in obj]
    if isinstance(obj, bool) or obj is None or isinstance(obj, str):
        return obj
    if isinstance(obj, int):
        return int(obj)
    try:
        v = float(obj)
    except (TypeError, ValueError):
        return str(obj)
    return v if math.isfinite(v) else None


def comparable(row: Mapping[str, Any]) -> dict[str, Any]:
    """``row`` without :data:`TIMING_KEYS` (at every level): what must not depend
    on the executor, the machine or its load."""

    def strip(obj: Any) -> Any:
        if isinstance(obj, Mapping):
            return {k: strip(v) for k, v in obj.items() if k not in TIMING_KEYS}
        if isinstance(obj, list):
            return [strip(v) for v in obj]
        return obj

    return strip(row)
