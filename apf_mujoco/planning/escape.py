"""The memory of wall-following escapes: stops, their directions, leave points.

The paper escapes every local minimum by following the wall (Section
3.3, Figs. 7-8) "until it escapes from the local minima", without saying
when that is; run naively, a robot can cycle between two stops for ever
(leave, fall back into the same minimum, leave the same way).
:class:`EscapeState` is what one plan -- or one episode of replanning --
remembers, so that it cannot:

* **best stop**: the robot may leave a wall only closer to the goal than at
  every earlier stop (minus one step);
* **stops and their directions**: back within ``tuning.repeat_stop_steps`` of
  an earlier stop, it keeps circulating the way it went there (Bug-like),
  instead of choosing a side afresh and swinging between the two;
* **leave points**: it never leaves again within ``tuning.avoid_radius`` of
  a point where it left before (the APF led from there back into a minimum);
* **the wall clearance** for this escape: ``D0``, or -- stuck closer than
  ``D0`` to an obstacle -- ``tuning.close_wall_fraction`` of the clearance
  there (never below ``tuning.min_wall_offset``), with a fallback at
  ``tuning.blocked_wall_fraction`` of it when the wall at that clearance is
  blocked (:func:`follow_escape`).

The one-shot planner (:func:`apf_mujoco.planning.apf.apf_point_sequence`) and
the replanner (:class:`apf_mujoco.planning.replanning.Replanner`) share this
one object type, in known and in sensed worlds alike.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from apf_mujoco.planning.scenario import Params, Tuning

if TYPE_CHECKING:
    from apf_mujoco.planning.wall_following import WallFollowResult

__all__ = ["Escape", "EscapeState", "follow_escape"]


@dataclass(frozen=True)
class Escape:
    """One escape begun at a stop: where, which way, how close to the wall, when to leave."""

    stop: np.ndarray
    #: +1 / -1 along the wall kept from an earlier stop here; 0: choose a side.
    direction: int
    #: Clearance (m) at which the wall is followed; :attr:`fallback_offset` if blocked.
    offset: float
    #: The same, closer in: where the wall at :attr:`offset` is blocked.
    fallback_offset: float
    #: The robot may leave the wall only closer to the goal than this (m).
    leave_below: float


@dataclass
class EscapeState:
    """What one plan or episode remembers of its escapes (see the module docstring)."""

    params: Params
    tuning: Tuning = field(default_factory=Tuning)
    best_stop: float = math.inf
    stops: list[np.ndarray] = field(default_factory=list)
    directions: list[int] = field(default_factory=list)
    leave_points: list[np.ndarray] = field(default_factory=list)
    #: The side rule of each escape ("shorter", or "a"-"d" in sensed worlds).
    rules: list[str] = field(default_factory=list)

    def begin(self, q: np.ndarray, goal_distance: float, clearance: float) -> Escape:
        """Record a stop at ``q`` (``goal_distance`` from the goal, ``clearance``
        from the nearest obstacle) and return how to escape from it."""
        q = np.asarray(q, dtype=float)
        self.best_stop = min(self.best_stop, goal_distance)
        D0 = self.params.D0
        t = self.tuning
        if clearance >= D0:
            offset = D0
        else:
            offset = max(t.close_wall_fraction * clearance, t.min_wall_offset)
        return Escape(
            q.copy(),
            self.kept_direction(q),
            offset,
            t.blocked_wall_fraction * offset,
            self.best_stop - self.params.step,
        )

    def kept_direction(self, q: np.ndarray) -> int:
        """The direction used at the nearest earlier stop within reach of ``q``, else 0."""
        reach = self.tuning.repeat_stop_steps * self.params.step
        best, best_d = 0, math.inf
        for s, direction in zip(self.stops, self.directions, strict=True):
            d = float(np.hypot(*(q - s)))
            if d <= reach and d < best_d:
                best, best_d = direction, d
        return best

    def chose(self, escape: Escape, direction: int, rule: str) -> None:
        """Record the direction taken at ``escape``'s stop and the rule that chose it."""
        self.stops.append(escape.stop)
        self.directions.append(int(direction))
        self.rules.append(rule)

    def left_at(self, p: np.ndarray) -> None:
        """Record a point where the robot left a wall."""
        self.leave_points.append(np.asarray(p, dtype=float).copy())

    @property
    def avoid(self) -> np.ndarray:
        """The leave points as an (n, 2) array (none with ``leave_memory`` switched off)."""
        if not self.tuning.enabled("leave_memory"):
            return np.zeros((0, 2))
        return np.asarray(self.leave_points, dtype=float).reshape(-1, 2)


def follow_escape(escape: Escape, follow: Callable[[float], WallFollowResult]) -> WallFollowResult:
    """``follow(offset)`` at the escape's wall clearance, and once more closer in
    (:attr:`Escape.fallback_offset`) when the wall there is blocked."""
    wf = follow(escape.offset)
    if wf.reason == "blocked":
        wf = follow(escape.fallback_offset)
    return wf
