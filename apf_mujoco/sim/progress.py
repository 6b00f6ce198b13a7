"""Progress of long runs on stderr: a tqdm bar on a terminal, plain lines otherwise.

:class:`Progress` shows a count against a total. On a terminal it is a tqdm
bar (removed when done); when stderr is a file or a pipe (a CI log, ``2>
log``) it writes one plain line every :data:`PLAIN_INTERVAL` seconds instead,
so a long run still says how far it is without filling the log with bar
redraws. Nothing is written for runs shorter than that interval.

:class:`EpisodeProgress` is an episode observer
(``run_episode(..., observer=...)``) that shows the simulated time against
the *expected* length of the episode: the planned path's length over the
robot's speed (at most the case's time limit). An episode that takes longer
grows the total with it.

This module imports neither MuJoCo nor tqdm until a bar is shown.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Iterable
from typing import IO, TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from apf_mujoco.planning.planners import PlanResult
    from apf_mujoco.sim.scene import Scene

__all__ = [
    "PLAIN_INTERVAL",
    "EpisodeProgress",
    "Progress",
    "chain_observers",
    "expected_duration",
]

#: Seconds (wall clock) between two plain progress lines when stderr is not a terminal.
PLAIN_INTERVAL = 5.0
#: Simulated seconds between two updates of an episode's display (cheap observer calls).
_SIM_STEP = 0.1


def _is_terminal(stream: IO[str]) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # no isatty, or a closed stream
        return False


class Progress:
    """``n`` out of ``total`` (in ``unit``), shown on ``stream`` (default: stderr).

    ``enabled``: ``False`` shows nothing; ``None`` or ``True`` show a tqdm bar
    when ``stream`` is a terminal and one plain line every ``interval``
    seconds (default :data:`PLAIN_INTERVAL`) otherwise (``clock`` measures
    them; tests pass a fake one).
    ``spec`` is the format spec of ``n`` and ``total`` (e.g. ``".1f"``).
    """

    def __init__(
        self,
        desc: str,
        total: float,
        unit: str,
        *,
        enabled: bool | None = None,
        stream: IO[str] | None = None,
        interval: float | None = None,
        spec: str = "g",
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.desc, self.unit, self.spec = desc, unit, spec
        self.total = float(total)
        self.n = 0.0
        self.postfix = ""
        self.stream = stream if stream is not None else sys.stderr
        self.interval = PLAIN_INTERVAL if interval is None else float(interval)
        self._clock = clock
        self._start = clock()
        self._last_line = self._start
        self._bar: Any = None
        self._plain = False
        if enabled is False:
            return
        if _is_terminal(self.stream):
            from tqdm import tqdm

            self._bar = tqdm(
                total=self.total,
                desc=desc,
                unit=unit,
                file=self.stream,
                leave=False,
                dynamic_ncols=True,
                bar_format="{desc}: {percentage:3.0f}%|{bar}| "
                f"{{n:{spec}}}/{{total:{spec}}} {unit} [{{elapsed}}<{{remaining}}{{postfix}}]",
            )
        else:
            self._plain = True

    @property
    def active(self) -> bool:
        """Whether anything is shown (a bar, or plain lines)."""
        return self._bar is not None or self._plain

    def set_total(self, total: float) -> None:
        """A new total (e.g. a run longer than expected)."""
        self.total = float(total)
        if self._bar is not None:
            self._bar.total = self.total
            self._bar.refresh()

    def set_postfix(self, text: str) -> None:
        """A short note shown after the numbers (e.g. the current case)."""
        self.postfix = text
        if self._bar is not None:
            self._bar.set_postfix_str(text, refresh=False)

    def update_to(self, n: float) -> None:
        """Set the count to ``n`` (the total grows to ``n`` if ``n`` exceeds it)."""
        n = float(n)
        if n > self.total:
            self.set_total(n)
        if self._bar is not None:
            self._bar.update(n - self._bar.n)
        elif self._plain:
            now = self._clock()
            if now - self._last_line >= self.interval:
                self._last_line = now
                self.n = n
                self._write_line(now)
        self.n = n

    def line(self, now: float | None = None) -> str:
        """The plain line for the current state."""
        now = self._clock() if now is None else now
        pct = 100.0 * self.n / self.total if self.total > 0 else 100.0
        note = f" ({self.postfix})" if self.postfix else ""
        return (
            f"{self.desc}: {self.n:{self.spec}}/{self.total:{self.spec}} "
            f"{self.unit} ({pct:.0f}%){note}, {now - self._start:.0f} s elapsed"
        )

    def _write_line(self, now: float) -> None:
        try:
            print(self.line(now), file=self.stream, flush=True)
        except (OSError, ValueError):  # stderr closed or full: progress is not worth an error
            self._plain = False

    def close(self) -> None:
        """Remove the bar (plain lines need no closing)."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        self._plain = False

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def expected_duration(
    path: np.ndarray | Iterable, max_speed: float, time_limit: float | None = None
) -> float:
    """Simulated seconds an episode should take: the length of ``path`` (m) over
    ``max_speed`` (m/s), at most ``time_limit``; never below one control period
    (a plan of zero length still takes a moment)."""
    pts = np.asarray(path, dtype=float).reshape(-1, 2)
    length = float(np.sum(np.hypot(*np.diff(pts, axis=0).T))) if len(pts) > 1 else 0.0
    expected = max(length / max_speed if max_speed > 0 else 0.0, 0.05)
    if time_limit is not None and np.isfinite(time_limit):
        expected = min(expected, float(time_limit))
    return expected


class EpisodeProgress:
    """Episode observer: simulated time against the expected episode length.

    The total is fixed at the first call, from the first plan
    (:func:`expected_duration`: planned path length / robot speed, at most
    ``time_limit``); it grows with an episode that lasts longer. ``enabled``,
    ``stream``, ``interval`` and ``clock`` are those of :class:`Progress`.
    """

    def __init__(
        self,
        desc: str,
        *,
        enabled: bool | None = None,
        time_limit: float | None = None,
        stream: IO[str] | None = None,
        interval: float | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.desc = desc
        self.enabled = enabled
        self.time_limit = time_limit
        self._kw = dict(stream=stream, interval=interval, clock=clock)
        self.progress: Progress | None = None
        #: The expected length (simulated s), set at the episode's start.
        self.expected: float | None = None
        self._next = 0.0

    @property
    def total(self) -> float | None:
        """The total shown: :attr:`expected`, or the time so far when longer."""
        return None if self.progress is None else self.progress.total

    def __call__(self, scene: Scene, plan: PlanResult) -> None:
        t = scene.time
        if t < self._next:
            return
        self._next = t + _SIM_STEP
        if self.progress is None:
            if self.enabled is False:
                self._next = float("inf")
                return
            self.expected = expected_duration(plan.path, scene.max_speed, self.time_limit)
            self.progress = Progress(
                self.desc, self.expected, "sim s", enabled=self.enabled, spec=".1f", **self._kw
            )
        self.progress.update_to(t)

    def close(self) -> None:
        if self.progress is not None:
            self.progress.close()

    def __enter__(self) -> EpisodeProgress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def chain_observers(*observers: Callable[..., None] | None) -> Callable[..., None] | None:
    """One episode observer calling each of ``observers`` (``None`` entries skipped)
    in order; ``None`` when there are none."""
    todo = [o for o in observers if o is not None]
    if not todo:
        return None
    if len(todo) == 1:
        return todo[0]

    def observe(scene: Scene, plan: PlanResult) -> None:
        for o in todo:
            o(scene, plan)

    return observe
