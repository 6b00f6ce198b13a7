"""The options of the world families: the accepted sides, the options every family
takes, and the checks of option values (errors name the option).

:func:`number`, :func:`integer` and :func:`pair` raise
:class:`~apf_mujoco.bench.world_generation.GenerationError`, a ``ValueError``
naming the argument.
"""

from __future__ import annotations

import math

import numpy as np

from apf_mujoco.bench.world_generation import GenerationError

__all__ = ["COMMON_OPTIONS", "MAX_SIZE", "MIN_SIZE", "integer", "number", "pair"]

#: Accepted world sides (m); the families are meant for 20-100 m.
MIN_SIZE = 5.0
MAX_SIZE = 1000.0

#: Options every family takes, with their defaults.
COMMON_OPTIONS: dict[str, object] = {
    "margin": 0.2,
    "separation": 0.5,
    "max_tries": 20,
    "knowledge": "known",
    "movers": 0,
}


def number(name: str, value: object, lo: float, hi: float, *, lo_open: bool = False) -> float:
    """A finite real in [lo, hi] (or (lo, hi] with ``lo_open``); errors name ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise GenerationError(f"{name} must be a number, got {value!r}")
    v = float(value)
    ok = math.isfinite(v) and (v > lo if lo_open else v >= lo) and v <= hi
    if not ok:
        interval = f"{'(' if lo_open else '['}{lo:g}, {hi:g}]"
        raise GenerationError(f"{name} must be in {interval}, got {value!r}")
    return v


def integer(name: str, value: object, lo: int, hi: int) -> int:
    """An integer in [lo, hi]; errors name ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise GenerationError(f"{name} must be an integer, got {value!r}")
    if not lo <= int(value) <= hi:
        raise GenerationError(f"{name} must be an integer in [{lo}, {hi}], got {value!r}")
    return int(value)


def pair(name: str, value: object, lo: float, hi: float) -> tuple[float, float]:
    """``(a, b)`` with lo < a <= b <= hi."""
    try:
        a, b = value  # type: ignore[misc]
    except (TypeError, ValueError):
        raise GenerationError(f"{name} must be a pair (lo, hi), got {value!r}") from None
    a_f = number(f"{name}[0]", a, lo, hi, lo_open=True)
    b_f = number(f"{name}[1]", b, lo, hi, lo_open=True)
    if b_f < a_f:
        raise GenerationError(f"{name} must satisfy lo <= hi, got {value!r}")
    return a_f, b_f
