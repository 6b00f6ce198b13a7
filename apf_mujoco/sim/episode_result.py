"""What one simulated case reports: :class:`EpisodeResult` (the result fields of
SCENARIO.md, plus the extras the benchmarks read) and its JSON form.

:func:`apf_mujoco.sim.episode.run_episode` fills it in; the CLI, the sweep and the
reproduction write it out with :meth:`EpisodeResult.to_json_dict`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["EpisodeResult", "goal_winding_deg"]


def _json_float(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _points(a: np.ndarray | list[list[float]]) -> list[list[float]]:
    return [[float(x), float(y)] for x, y in np.asarray(a, dtype=float).reshape(-1, 2)]


@dataclass
class EpisodeResult:
    """Outcome of one simulated case (the SCENARIO.md result fields plus extras)."""

    scenario: str
    case: str
    planner: str
    success: bool
    collided: bool
    #: Length (m) of the driven path (robot positions sampled each control step).
    path_length: float
    plan_time_ms: float
    sim_time_s: float
    #: "" on success; else the planner's reason, "collision" or "timeout" (replanning:
    #: also "stalled", "unreachable", "wall_lap").
    reason: str
    #: Driven path: the robot position at every control step, [x, y] each.
    path: list[list[float]]
    knowledge: str = "known"
    min_clearance: float = math.inf
    n_control_steps: int = 0
    #: The first plan's path (replanned paths are not kept here).
    planned_path: list[list[float]] = field(default_factory=list)
    apf_path: list[list[float]] = field(default_factory=list)
    #: Largest distance (m) of a driven position from the path being followed when it
    #: was driven (the plan; after a replan, the new path).
    max_deviation_from_plan: float = 0.0
    #: Distance (m) from the robot centre to the target when the episode ended.
    final_distance: float = math.nan
    #: Geom pairs (robot geom, other geom) in contact when a collision ended the episode.
    contacts: list[tuple[str, str]] = field(default_factory=list)
    wall_time_s: float = 0.0
    n_plans: int = 0
    #: Per control step: rangefinder distances from the robot centre (inf = no hit).
    rangefinder_log: list[list[float]] | None = None
    #: Replanning runs: the planning time of every control step (ms).
    replan_times_ms: list[float] = field(default_factory=list)
    #: Replanning runs: the wall-following rule chosen at each stop ("shorter",
    #: "a"-"d", "seen": the way on the map seen so far).
    wall_rules: list[str] = field(default_factory=list)
    #: How far (degrees) the driven path went round the case's goal, net: a lap
    #: of a wall that encloses it shows as 360 (reason ``wall_lap``).
    goal_winding_deg: float = 0.0
    #: Wall time (ms) of preparing the map for the first plan (apart from
    #: ``plan_time_ms``; :func:`apf_mujoco.planning.planners.prepare`).
    prepare_ms: float = 0.0

    def replan_stats(self) -> dict[str, float | None]:
        """Median, 95th percentile and maximum of :attr:`replan_times_ms` (ms;
        ``None`` without replanning)."""
        t = np.asarray(self.replan_times_ms, dtype=float)
        if len(t) == 0:
            return {"median": None, "p95": None, "max": None}
        return {
            "median": float(np.median(t)),
            "p95": float(np.percentile(t, 95)),
            "max": float(t.max()),
        }

    def to_json_dict(self) -> dict[str, Any]:
        """JSON-ready dict: the SCENARIO.md fields first, then the extras.

        Non-finite numbers (e.g. an ``inf`` rangefinder reading) become ``null``.
        """
        out: dict[str, Any] = {
            "scenario": self.scenario,
            "case": self.case,
            "planner": self.planner,
            "success": bool(self.success),
            "collided": bool(self.collided),
            "path_length": _json_float(self.path_length),
            "plan_time_ms": _json_float(self.plan_time_ms),
            "prepare_ms": _json_float(self.prepare_ms),
            "replan_ms": self.replan_stats(),
            "sim_time_s": _json_float(self.sim_time_s),
            "reason": self.reason,
            "path": self.path,
            "knowledge": self.knowledge,
            "min_clearance": _json_float(self.min_clearance),
            "n_control_steps": self.n_control_steps,
            "planned_path": self.planned_path,
            "apf_path": self.apf_path,
            "max_deviation_from_plan": _json_float(self.max_deviation_from_plan),
            "final_distance": _json_float(self.final_distance),
            "contacts": [list(c) for c in self.contacts],
            "wall_time_s": _json_float(self.wall_time_s),
            "n_plans": self.n_plans,
            "wall_rules": list(self.wall_rules),
            "goal_winding_deg": float(self.goal_winding_deg),
        }
        if self.replan_times_ms:
            t = np.asarray(self.replan_times_ms)
            out["replan_ms_median"] = float(np.median(t))
            out["replan_ms_max"] = float(t.max())
        if self.rangefinder_log is not None:
            out["rangefinder_log"] = [[_json_float(v) for v in row] for row in self.rangefinder_log]
        return out


def goal_winding_deg(path: np.ndarray, goal: Any) -> float:
    """The net angle (degrees, >= 0) the polyline ``path`` turns round ``goal``."""
    rel = np.asarray(path, dtype=float).reshape(-1, 2) - np.asarray(goal, dtype=float)
    if len(rel) < 2:
        return 0.0
    a = np.arctan2(rel[:, 1], rel[:, 0])
    turn = (np.diff(a) + np.pi) % (2.0 * np.pi) - np.pi
    return abs(math.degrees(float(turn.sum())))
