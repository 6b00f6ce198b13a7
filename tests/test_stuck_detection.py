"""The oscillation and no-progress tests of the APF stepping loop
(``apf_mujoco.planning.local_minimum``), on hand-built arrays, and in the loop.

The values are chosen exactly representable in binary (step 0.5, window 4,
fraction 0.25: a threshold of exactly 0.5 m), so "exactly at the threshold" is
exact.
"""

from __future__ import annotations

import numpy as np
import pytest

from apf_mujoco.planning.apf import apf_steps, field_params
from apf_mujoco.planning.local_minimum import (
    StepStatus,
    is_oscillating,
    lacks_progress,
    stuck_criteria,
)
from apf_mujoco.planning.mechanisms import field_mask
from apf_mujoco.planning.scenario import Box, Params, Tuning
from apf_mujoco.planning.world import WorldView

STEP = 0.5
WINDOW = 4
FRACTION = 0.25  # threshold: FRACTION * WINDOW * STEP = 0.5 m


def _buffer(points) -> tuple[np.ndarray, int]:
    """``points`` at the start of a larger output buffer (as the loop fills it),
    garbage after them; returns the buffer and the point count."""
    pts = np.asarray(points, dtype=float)
    out = np.full((len(pts) + 7, 2), 1e6)
    out[: len(pts)] = pts
    return out, len(pts)


def _osc(points) -> bool:
    out, n = _buffer(points)
    return bool(is_oscillating(out, n, WINDOW, FRACTION, STEP))


def _straight(n: int) -> np.ndarray:
    return np.c_[np.arange(n) * STEP, np.zeros(n)]


def _back_and_forth(n: int) -> np.ndarray:
    return np.c_[(np.arange(n) % 2) * STEP, np.zeros(n)]


# ------------------------------------------------------------------ is_oscillating


def test_a_back_and_forth_path_oscillates():
    assert _osc(_back_and_forth(WINDOW + 1))
    assert _osc(_back_and_forth(WINDOW + 6))


def test_a_straight_path_does_not_oscillate():
    assert not _osc(_straight(WINDOW + 1))
    assert not _osc(_straight(40))


def test_no_oscillation_before_a_whole_window():
    # WINDOW + 1 points (WINDOW steps) are needed; with fewer the path cannot
    # be judged, even when it has not moved at all
    for n in range(1, WINDOW + 1):
        assert not _osc(np.zeros((n, 2))), n
    assert _osc(np.zeros((WINDOW + 1, 2)))


def test_oscillation_threshold_is_strict():
    def ending(dx: float) -> np.ndarray:
        # only the last point and the one WINDOW steps before it count
        pts = _back_and_forth(WINDOW + 3)
        pts[-1] = pts[-1 - WINDOW] + (dx, 0.0)
        return pts

    assert not _osc(ending(0.5))  # exactly FRACTION * WINDOW * STEP: not oscillating
    assert _osc(ending(np.nextafter(0.5, 0.0)))
    assert not _osc(ending(np.nextafter(0.5, 1.0)))
    # the net displacement is a distance, not a coordinate difference
    pts = _back_and_forth(WINDOW + 3)
    pts[-1] = pts[-1 - WINDOW] + (0.3, 0.4)  # 0.5 m diagonally
    assert not _osc(pts)
    pts[-1] = pts[-1 - WINDOW] + (0.3, 0.39)
    assert _osc(pts)


def test_oscillation_looks_only_at_the_last_window():
    # it stood still for a long time, then walked straight for a whole window
    pts = np.vstack([np.zeros((10, 2)), _straight(WINDOW + 1)[1:]])
    assert not _osc(pts)
    assert _osc(pts[:-WINDOW])  # a window earlier it was standing still


# ------------------------------------------------------------------ lacks_progress


def _lacks(best, window=WINDOW, min_gain=0.5) -> bool:
    b = np.full(len(best) + 5, -1e6)  # garbage after the filled part
    b[: len(best)] = best
    return bool(lacks_progress(b, len(best), window, min_gain))


def test_no_progress_when_the_best_distance_is_stuck():
    assert _lacks([10.0] * (WINDOW + 1))
    assert _lacks([12.0, 11.0, 10.0] + [10.0] * (WINDOW + 1))


def test_steady_progress_is_progress():
    best = 10.0 - STEP * np.arange(WINDOW + 20)
    assert not _lacks(best)


def test_no_progress_needs_a_whole_window():
    for n in range(1, WINDOW + 1):
        assert not _lacks([10.0] * n), n


def test_progress_threshold_is_strict():
    # the best distance WINDOW steps ago (index -1 - WINDOW) against now
    def gain(g: float) -> list[float]:
        return [20.0, 10.0, 10.0, 10.0, 10.0, 10.0 - g]

    assert len(gain(0.0)) == WINDOW + 2
    assert not _lacks(gain(0.5))  # exactly min_gain: progress enough
    assert _lacks(gain(0.5 - 2**-20))
    assert not _lacks(gain(0.5 + 2**-20))
    # only the window counts: the large gain before it does not
    assert _lacks(gain(0.25))


# ---------------------------------------------------------------- in the loop


def _run(world, start, goal, tuning: Tuning) -> StepStatus:
    out = np.empty((3001, 2))
    _, status = apf_steps(
        float(start[0]),
        float(start[1]),
        float(goal[0]),
        float(goal[1]),
        world.kernel,
        field_params(Params()),
        stuck_criteria(tuning),
        field_mask(False, tuning.without),
        out,
    )
    return StepStatus(status)


def test_the_loop_stops_on_oscillation_and_on_no_progress():
    """A goal straight behind a wall: the traditional APF ends up going back and
    forth in front of it. Switched off (a window longer than the run), each test
    gives way to the next: oscillation -> no progress -> max_steps."""
    world = WorldView.from_shapes((20.0, 20.0), 0.2, [Box((10.0, 10.0), (0.4, 4.0))])
    start, goal = (7.0, 10.0), (13.0, 10.0)
    default = Tuning()
    assert _run(world, start, goal, default) is StepStatus.OSCILLATION
    no_osc = Tuning(oscillation_window=10**6)
    assert _run(world, start, goal, no_osc) is StepStatus.NO_PROGRESS
    neither = Tuning(oscillation_window=10**6, progress_window=10**6)
    assert _run(world, start, goal, neither) is StepStatus.MAX_STEPS


@pytest.mark.parametrize("status", [StepStatus.OSCILLATION, StepStatus.NO_PROGRESS])
def test_stuck_reasons(status):
    assert status.reason == status.name.lower()
