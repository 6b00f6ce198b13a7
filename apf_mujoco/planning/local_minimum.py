"""Detecting local minima and oscillation of the APF (paper Section 3.1, eq. (14)).

The paper tests the potential and the force: eq. (13) ``|U(q)| <= eps`` and
eq. (14) ``|F(q)| <= eps``. We use eq. (14) (:func:`is_local_minimum`): the
potential's value has no absolute zero to compare with. The paper also names
the oscillation of the robot near a minimum as a failure to detect; with a
fixed step this shows as a small net displacement over the last steps
(:func:`is_oscillating`, our form of that test). A third test is ours
(:func:`lacks_progress`): the best distance to the goal has not improved for a
long run of steps, which catches slow limit cycles neither of the first two
sees. Their thresholds are fields of :class:`~apf_mujoco.planning.scenario.Tuning`.
"""

from __future__ import annotations

import math
from enum import IntEnum

import numpy as np
from numba import njit

from apf_mujoco.planning.scenario import Tuning


class StepStatus(IntEnum):
    """How a run of APF steps ended (:func:`apf_mujoco.planning.apf.apf_steps`)."""

    REACHED = 0
    LOCAL_MINIMUM = 1
    OSCILLATION = 2
    NO_PROGRESS = 3
    #: The next step would enter or cross a C-space obstacle.
    BLOCKED = 4
    #: The step budget (the output buffer) ran out.
    MAX_STEPS = 5

    @property
    def reason(self) -> str:
        """The failure reason of a result record (``local_minimum``, ``max_steps``...)."""
        return self.name.lower()


#: Statuses the improved planner escapes by wall-following.
STUCK = frozenset(
    {StepStatus.LOCAL_MINIMUM, StepStatus.OSCILLATION, StepStatus.NO_PROGRESS, StepStatus.BLOCKED}
)


def stuck_criteria(tuning: Tuning) -> np.ndarray:
    """The stuck-test thresholds in the order the compiled stepping loop reads them:
    ``[force_eps, oscillation_window, oscillation_fraction, progress_window, progress_min]``.

    A test switched off (``tuning.without``: ``force_test``, ``oscillation_test``,
    ``progress_test``) gets a threshold it can never meet; a NaN force still stops."""
    return np.array(
        [
            tuning.force_eps if tuning.enabled("force_test") else -1.0,
            tuning.oscillation_window,
            tuning.oscillation_fraction if tuning.enabled("oscillation_test") else 0.0,
            tuning.progress_window,
            tuning.progress_min if tuning.enabled("progress_test") else -math.inf,
        ],
        dtype=np.float64,
    )


@njit(cache=True)
def is_local_minimum(fx, fy, eps):
    """Eq. (14): the net force is (numerically) zero, ``|F| <= eps``."""
    f = math.sqrt(fx * fx + fy * fy)
    return not (f > eps)  # also true for NaN


@njit(cache=True)
def is_oscillating(path, n, window, fraction, step):
    """Oscillation: over the last ``window`` steps the robot went (almost) nowhere --
    less than ``fraction`` of the ``window * step`` those steps could cover."""
    w = int(window)
    if n <= w:
        return False
    dx = path[n - 1, 0] - path[n - 1 - w, 0]
    dy = path[n - 1, 1] - path[n - 1 - w, 1]
    return math.sqrt(dx * dx + dy * dy) < fraction * w * step


@njit(cache=True)
def lacks_progress(best_dist_at, n, window, min_gain):
    """No-progress test (ours): the best goal distance of ``window`` steps ago is not
    beaten by ``min_gain`` now. ``best_dist_at[i]`` is the best distance after step i."""
    w = int(window)
    if n <= w:
        return False
    return best_dist_at[n - 1 - w] - best_dist_at[n - 1] < min_gain
