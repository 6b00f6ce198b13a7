"""Sampling-based peers from OMPL on the same configuration space as our planners.

The seed paper (Li, Tamura, Yamashita, Asama 2013) compares the improved APF
with regression search (RS) only against APF variants (its Figs. 13-15); to put
its path lengths and plan times into perspective we add two standard sampling
planners from OMPL (https://ompl.kavrakilab.org), solving exactly our problem:

* the C-space is the robot centre in the world rectangle, a 2-D
  ``RealVectorStateSpace`` (the omnidirectional robot needs no heading, so no SE2);
* a state is valid when its C-space clearance (:meth:`WorldView.clearance`, the
  gap between the robot's rim and every obstacle and wall) is at least
  ``clearance`` -- the RS margin ``D0`` -- and a motion is valid when the whole
  segment keeps it (:meth:`WorldView.segment_clearance`, exact, no resolution);
* start and goal are exempt: a goal closer than ``D0`` to an obstacle (case c3
  of the paper-like world) is valid, and a segment ending at start or goal must
  only keep the smaller of ``D0`` and that end's own clearance. RS behaves the
  same way near such a goal: it keeps the APF's own last steps;
* where start and goal are connected only through passages narrower than
  ``D0``, the benchmarks keep :func:`connecting_clearance` instead: the largest
  of ``D0/2``, ``D0/4``, ``0`` that connects them.

Planners (:data:`PEER_PLANNERS`):

``RRTConnect``  until the first solution (``time_limit`` caps it), then
                ``PathSimplifier.simplifyMax`` (shortcutting to convergence)
``RRTstar``     for the whole ``time_limit`` (a fixed budget), then ``simplifyMax``

OMPL's random number generator is seeded before every plan
(``ompl.util.RNG.setSeed``), so ``RRTConnect`` results are a function of the
seed; ``RRTstar`` stops on a clock, so how far it gets depends on the machine.
OMPL's console messages are silenced while a plan runs.

The bindings are the ``ompl`` wheel, in the ``bench`` extra
(``pip install 'apf-mujoco[bench]'``); without them :func:`plan_ompl` raises
:class:`OMPLUnavailableError` (a :class:`~apf_mujoco.extras.MissingExtraError`,
so an ``ImportError``). Importing this module never needs them.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from types import ModuleType
from typing import Any

import numpy as np
import shapely

from apf_mujoco.extras import MissingExtraError, require
from apf_mujoco.planning.geometry import polyline_length
from apf_mujoco.planning.world import WorldView

__all__ = [
    "PEER_PLANNERS",
    "OMPLUnavailableError",
    "PeerResult",
    "connecting_clearance",
    "ompl_available",
    "plan_ompl",
]

PEER_PLANNERS: tuple[str, ...] = ("RRTConnect", "RRTstar")
#: Default time limits (s): a cap for RRTConnect, the budget for RRT*.
DEFAULT_TIME_LIMIT: dict[str, float] = {"RRTConnect": 5.0, "RRTstar": 0.1}


class OMPLUnavailableError(MissingExtraError):
    """The OMPL Python bindings (the ``bench`` extra) are not installed."""


@dataclass(frozen=True)
class PeerResult:
    """What an OMPL peer returns.

    ``path`` is (N, 2) (just the start when planning failed), ``length`` its
    length in metres (``inf`` on failure), ``plan_time_ms`` the wall time of the
    whole call (set-up, solve, simplification), ``status`` OMPL's planner status.
    """

    planner: str
    success: bool
    path: np.ndarray
    length: float
    plan_time_ms: float
    status: str
    clearance: float
    seed: int


def _import_ompl() -> tuple[ModuleType, ModuleType, ModuleType]:
    what = "the OMPL peer planners"
    try:
        require("ompl", "bench", what)
    except MissingExtraError:
        raise OMPLUnavailableError("ompl", "bench", what) from None
    try:
        from ompl import base, geometric, util
    except ImportError as err:  # installed, but broken
        raise OMPLUnavailableError("ompl", "bench", what) from err
    return base, geometric, util


def ompl_available() -> bool:
    """Whether the OMPL bindings can be imported."""
    try:
        _import_ompl()
    except OMPLUnavailableError:
        return False
    return True


def connecting_clearance(
    world: WorldView, start: Sequence[float], goal: Sequence[float], D0: float
) -> float:
    """The largest of D0, D0/2, D0/4, 0 at which start and goal share a free component:
    the clearance a peer keeps where passages narrower than ``D0`` connect them."""
    for c in (D0, D0 / 2.0, D0 / 4.0):
        free = world.free_space(c)
        parts = getattr(free, "geoms", [free])
        ps, pg = shapely.Point(start), shapely.Point(goal)
        if any(p.distance(ps) <= 1e-9 and p.distance(pg) <= 1e-9 for p in parts):
            return c
    return 0.0


def _make_motion_validator(ob: ModuleType, si: Any, check: Any) -> Any:
    """A ``MotionValidator`` subclass instance calling ``check(a, b) -> bool``."""

    class SegmentClearance(ob.MotionValidator):  # type: ignore[name-defined, misc]
        def __init__(self, si: Any) -> None:
            super().__init__(si)

        def checkMotion(self, a: Any, b: Any, *_last_valid: Any) -> bool:  # noqa: N802
            return check(a, b)

    return SegmentClearance(si)


def plan_ompl(
    world: WorldView,
    start: Sequence[float],
    goal: Sequence[float],
    *,
    planner: str = "RRTConnect",
    clearance: float,
    time_limit: float | None = None,
    seed: int = 1,
    simplify: bool = True,
) -> PeerResult:
    """Plan from ``start`` to ``goal`` with an OMPL planner keeping ``clearance``.

    ``time_limit`` (s) defaults to :data:`DEFAULT_TIME_LIMIT`; ``seed`` (>= 0) seeds
    OMPL's generator (OMPL refuses 0, so ``seed + 1`` is passed on).
    """
    if planner not in PEER_PLANNERS:
        raise ValueError(
            f"unknown OMPL peer {planner!r}; choose one of: {', '.join(PEER_PLANNERS)}"
        )
    if not (math.isfinite(clearance) and clearance >= 0.0):
        raise ValueError(f"clearance must be finite and >= 0, got {clearance!r}")
    limit = DEFAULT_TIME_LIMIT[planner] if time_limit is None else float(time_limit)
    if not limit > 0.0:
        raise ValueError(f"time_limit must be > 0, got {time_limit!r}")
    if seed < 0:
        raise ValueError(f"seed must be >= 0, got {seed}")
    ob, og, ou = _import_ompl()

    t0 = time.perf_counter()
    s = (float(start[0]), float(start[1]))
    g = (float(goal[0]), float(goal[1]))
    ends = {s: min(clearance, world.clearance(s)), g: min(clearance, world.clearance(g))}

    def valid(state: Any) -> bool:
        q = (state[0], state[1])
        return world.clearance(q) >= clearance or q in ends

    def motion(a: Any, b: Any) -> bool:
        pa, pb = (a[0], a[1]), (b[0], b[1])
        need = min(ends.get(pa, clearance), ends.get(pb, clearance))
        return world.segment_clearance(pa, pb) >= need

    level = ou.getLogLevel()
    ou.setLogLevel(ou.LOG_NONE)  # also hides "seed changed after sampling started"
    try:
        ou.RNG.setSeed(int(seed) + 1)
        space = ob.RealVectorStateSpace(2)
        bounds = ob.RealVectorBounds(2)
        bounds.setLow(0, 0.0)
        bounds.setHigh(0, float(world.size[0]))
        bounds.setLow(1, 0.0)
        bounds.setHigh(1, float(world.size[1]))
        space.setBounds(bounds)
        setup = og.SimpleSetup(space)
        si = setup.getSpaceInformation()
        setup.setStateValidityChecker(valid)
        validator = _make_motion_validator(ob, si, motion)
        si.setMotionValidator(validator)
        a, b = space.allocState(), space.allocState()
        a[0], a[1] = s
        b[0], b[1] = g
        setup.setStartAndGoalStates(a, b)
        algo = og.RRTConnect(si) if planner == "RRTConnect" else og.RRTstar(si)
        setup.setPlanner(algo)
        status = setup.solve(limit)
        ok = bool(setup.haveExactSolutionPath())
        if ok:
            sol = setup.getSolutionPath()
            if simplify:
                og.PathSimplifier(si).simplifyMax(sol)
            path = np.array([(st[0], st[1]) for st in sol.getStates()], dtype=np.float64)
        else:
            path = np.array([s], dtype=np.float64)
        status_text = str(status)
    finally:
        ou.setLogLevel(level)
    ms = (time.perf_counter() - t0) * 1e3
    length = polyline_length(path) if ok else math.inf
    return PeerResult(planner, ok, path, length, ms, status_text, float(clearance), int(seed))
