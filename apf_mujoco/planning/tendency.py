"""The robot's moving tendency from its latest five steps (paper Section 3.3, rule (c)).

In a partially known or unknown world the robot cannot tell which side of a
blocking obstacle is shorter. When neither side is in sensing range the paper
keeps "the previous moving tendency" judged from "the latest five steps"
(Section 3.3, rules (c)-(d); Fig. 8(c)-(f)). :class:`MovingTendency` records the
robot's actual positions and keeps the last five moves of one step length
(Table 1's ``step``) each, so the tendency does not depend on how often the
controller calls it: a robot creeping 2 cm per control step makes a move every
five calls, one driving fast every call. The tendency is the net displacement of
those moves; it is zero until the robot has moved at all (rule (d) then picks
a side at random).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence

import numpy as np

#: "We use the latest five steps to assess the moving tendency" (Section 3.3).
TENDENCY_STEPS = 5


class MovingTendency:
    """Net displacement of the robot's latest ``steps`` moves of length ``step``."""

    def __init__(self, step: float, steps: int = TENDENCY_STEPS) -> None:
        if not (isinstance(step, (int, float)) and math.isfinite(step) and step > 0):
            raise ValueError(f"step: must be a finite number > 0, got {step!r}")
        if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
            raise ValueError(f"steps: must be an integer >= 1, got {steps!r}")
        self.step = float(step)
        self.steps = steps
        self._points: deque[np.ndarray] = deque(maxlen=steps + 1)

    def __len__(self) -> int:
        """How many moves are recorded (at most ``steps``)."""
        return max(len(self._points) - 1, 0)

    def record(self, q: Sequence[float]) -> None:
        """Note the robot at ``q``; a move is counted once it is a step from the last one."""
        p = np.array(q[:2], dtype=float)
        if not self._points:
            self._points.append(p)
            return
        last = self._points[-1]
        if float(np.hypot(*(p - last))) >= self.step * (1.0 - 1e-9):
            self._points.append(p)

    def vector(self) -> np.ndarray:
        """The tendency: from the start of the recorded moves to the latest one."""
        if len(self._points) < 2:
            return np.zeros(2)
        return self._points[-1] - self._points[0]

    def clear(self) -> None:
        """Forget every move (a new episode)."""
        self._points.clear()


__all__ = ["TENDENCY_STEPS", "MovingTendency"]
