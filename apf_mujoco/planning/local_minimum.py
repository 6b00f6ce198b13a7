"""Detecting local minima and oscillation of the APF (paper eqs. (13)-(14)).

Eq. (13): the robot is at a local minimum when the net force vanishes,
``|F| <= eps``. Eq. (14): it oscillates when it keeps returning to where it
was, which with a fixed step shows as a small net displacement over the last
steps. We add a third test the paper describes in words ("no progress"): the
best distance to the goal has not improved for a long run of steps, which
catches slow limit cycles that neither of the first two sees.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

# Stuck states returned by the APF stepping loop.
MOVING = -1
REACHED = 0
LOCAL_MINIMUM = 1
OSCILLATION = 2
NO_PROGRESS = 3
BLOCKED = 4  # the next step would enter or cross a C-space obstacle
MAX_STEPS = 5

STATUS_NAMES = {
    REACHED: "reached",
    LOCAL_MINIMUM: "local_minimum",
    OSCILLATION: "oscillation",
    NO_PROGRESS: "no_progress",
    BLOCKED: "blocked",
    MAX_STEPS: "max_steps",
}


@dataclass(frozen=True)
class StuckCriteria:
    """Thresholds of the three stuck tests (documented defaults).

    ``eps``: force magnitude of eq. (13). ``osc_window``/``osc_fraction``: eq.
    (14) as "net displacement over the last ``osc_window`` steps is below
    ``osc_fraction`` of the distance those steps could cover".
    ``progress_window``/``progress_min``: no-progress test, in steps and metres.
    """

    eps: float = 1e-3
    osc_window: int = 12
    osc_fraction: float = 0.25
    progress_window: int = 60
    progress_min: float = 0.1

    def as_array(self) -> np.ndarray:
        return np.array(
            [self.eps, self.osc_window, self.osc_fraction, self.progress_window, self.progress_min],
            dtype=np.float64,
        )


@njit(cache=True)
def is_local_minimum(fx, fy, eps):
    """Eq. (13): the net force is (numerically) zero."""
    f = math.sqrt(fx * fx + fy * fy)
    return not (f > eps)  # also true for NaN


@njit(cache=True)
def is_oscillating(path, n, window, fraction, step):
    """Eq. (14): over the last ``window`` steps the robot went (almost) nowhere."""
    w = int(window)
    if n <= w:
        return False
    dx = path[n - 1, 0] - path[n - 1 - w, 0]
    dy = path[n - 1, 1] - path[n - 1 - w, 1]
    return math.sqrt(dx * dx + dy * dy) < fraction * w * step


@njit(cache=True)
def lacks_progress(best_dist_at, n, window, min_gain):
    """No-progress test: the best goal distance of ``window`` steps ago is not
    beaten by ``min_gain`` now. ``best_dist_at[i]`` is the best distance after step i."""
    w = int(window)
    if n <= w:
        return False
    return best_dist_at[n - 1 - w] - best_dist_at[n - 1] < min_gain
