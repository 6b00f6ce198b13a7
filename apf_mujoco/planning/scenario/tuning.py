"""The implementation's own constants: what the paper leaves open.

:class:`Tuning` holds the thresholds and budgets the planners need beyond the
seed paper's Table 1 (:class:`~apf_mujoco.planning.scenario.Params`): the stuck
tests (Section 3.1, eq. (14)), wall-following (Section 3.3), the escape memory,
replanning (Sections 4.4-4.6) and the known-map rules. Each value is checked
on construction; a bad one raises :class:`TuningError` naming ``tuning.<field>``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from apf_mujoco.planning.mechanisms import MECHANISMS, unknown_mechanisms
from apf_mujoco.planning.scenario.errors import _describe, _short
from apf_mujoco.planning.scenario.limits import (
    MAX_GEODESIC_CELLS,
    MAX_INFLATION,
    MAX_MAGNITUDE,
    MAX_NARROWER_WALLS,
    MAX_TUNING_INT,
)


def _finite(value: float) -> bool:
    """Whether a number is a finite float (an integer too large for a float is not)."""
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


#: The rule sets of :attr:`Tuning.rules`.
RULE_SETS: tuple[str, ...] = ("ours", "paper")


class TuningError(ValueError):
    """A tuning value out of its range; the message names ``tuning.<field>``."""


@dataclass(frozen=True)
class Tuning:
    """The implementation's own constants: what the paper leaves open.

    Table 1 (:class:`Params`) fixes the fields and RS; everything else a
    planner needs to decide -- when it is stuck, how it follows and leaves a
    wall, what it remembers of earlier escapes -- is here, with the values we
    measured as good defaults. Set them in a scenario file's ``tuning:`` block,
    or pass a :class:`Tuning` to :func:`~apf_mujoco.planning.planners.plan` and
    the replanner. Lengths are metres unless the name says ``_steps`` (a
    multiple of ``params.step``) or ``_fraction`` (of the wall clearance).
    """

    # Stuck tests (Section 3.1, eq. (14); the oscillation and no-progress tests are ours).
    #: Eq. (14): ``|F| <= force_eps`` is a local minimum.
    force_eps: float = 1e-3
    #: Oscillation: net displacement over this many steps ...
    oscillation_window: int = 12
    #: ... below this fraction of the distance those steps could cover.
    oscillation_fraction: float = 0.25
    #: No progress: the best goal distance of this many steps ago ...
    progress_window: int = 60
    #: ... is not beaten by this much (m).
    progress_min: float = 0.1

    # Wall-following (Section 3.3, Figs. 7-8).
    #: Leaving needs the straight line to the goal free for this far (m); a goal
    #: within it and in plain sight is approached straight (the final approach).
    leave_lookahead: float = 1.0
    #: The leave line keeps this fraction of the wall clearance.
    leave_clearance_fraction: float = 0.5
    #: A contour-following step (sensed worlds) keeps this fraction of the wall clearance.
    contour_clearance_fraction: float = 0.25
    #: Contour following counts a lap when back within ``lap_radius_steps`` of
    #: its start after at least ``lap_min_steps`` steps.
    lap_min_steps: int = 30
    lap_radius_steps: float = 1.5
    #: Most steps of one contour-following plan in a sensed world.
    contour_max_steps: int = 400
    #: A lapped known wall is retried this many times at half the clearance.
    narrower_walls: int = 2
    #: Sensed rule (d): a moving tendency within this angle (degrees) of the wall
    #: normal counts as perpendicular to the wall.
    perpendicular_deg: float = 10.0

    # The escape memory (:mod:`apf_mujoco.planning.escape`).
    #: A stop within this many steps of an earlier one keeps that one's wall direction.
    repeat_stop_steps: float = 3.0
    #: The robot never leaves a wall again within this distance (m) of an earlier leave point.
    avoid_radius: float = 0.3
    #: Stuck closer to an obstacle than D0, the wall is followed at this
    #: fraction of the clearance there ...
    close_wall_fraction: float = 0.9
    #: ... but never closer than this (m).
    min_wall_offset: float = 0.02
    #: A wall blocked at that clearance is followed again at this fraction of it.
    blocked_wall_fraction: float = 0.5

    # Replanning every control step (Sections 4.4-4.6).
    #: Control steps without ``progress_min`` of progress that force wall-following.
    stall_steps: int = 60
    #: The APF counts as stuck where the robot is when it stops within this many steps.
    stuck_here_steps: float = 2.0
    #: Step budget of one replanned APF sequence, in world perimeters.
    replan_budget_perimeters: float = 2.0
    #: Partial worlds: a rangefinder hit farther than this (m) from every mapped
    #: obstacle is something the map does not explain (a moving obstacle).
    partial_map_tolerance: float = 0.05
    #: A robot that stays within ``stalled_radius`` (m) of one point for
    #: ``stalled_after_s`` simulated seconds, its escapes notwithstanding, has
    #: stalled: the replanner ends the episode with reason ``stalled``.
    stalled_after_s: float = 15.0
    stalled_radius: float = 0.25
    #: Rules "ours", sensed worlds (:mod:`apf_mujoco.planning.seen_map`): the way
    #: on the map seen so far is made anew at least every this many control steps ...
    seen_map_refresh_steps: int = 40
    #: ... on grids of more cells than this searched in A*'s order ...
    seen_map_focus_cells: int = 100_000
    #: ... and there a way is searched for
    #: at most this many cells per control step (then on at the next step: some
    #: 15-20 ms on the 2-core machine of the benchmarks at 0.75-1 us a cell, so
    #: that a step with a new way on it stays within 25 ms, half the control
    #: period) ...
    seen_map_step_cells: int = 20_000
    #: ... and a goal the seen map cuts off for this long (s) is unreachable.
    unreachable_after_s: float = 3.0

    #: Step budget of one plan, in world perimeters.
    budget_perimeters: float = 25.0
    #: Wall-clock budget of one plan (s); a plan that spends it fails with
    #: reason ``time_budget``.
    plan_time_budget_s: float = 60.0

    # Known maps, rules "ours" (:mod:`apf_mujoco.planning.geodesic`).
    #: RS (Section 3.4) accepts a shortcut whose clearance falls short of D0 by
    #: at most this fraction of D0: points on the wall followed at exactly D0,
    #: and the chords of its rounded corners, stay connectable.
    rs_tolerance_fraction: float = 0.02
    #: Cell size (m) of the grid the geodesic (the way to the goal on the map) is
    #: measured on; coarser in big worlds (at most ``geodesic_max_cells`` cells).
    geodesic_cell: float = 0.1
    geodesic_max_cells: int = 1_000_000
    #: On a known map's grid of more cells than this each search keeps to a
    #: corridor found on a coarse graph of the map
    #: (:mod:`apf_mujoco.planning.corridor`); smaller grids search it all.
    geodesic_corridor_cells: int = 10_000
    #: The geodesic's price of going closer than D0 to a wall: a move at
    #: clearance ``c < D0`` costs ``1 + clearance_cost * (D0 - c) / D0`` times its length.
    clearance_cost: float = 1.0
    #: Before RS, a later point of the APF sequence within this distance (m) of
    #: an earlier one cuts the loop in between (where the chord keeps clear).
    loop_erasure_radius: float = 1.0
    #: The footprint's inflation margin (m; Nav2's ``inflation_radius`` idea):
    #: rules "ours" prefer a clearance of ``max(D0, inflation)`` between the
    #: robot's disc and every obstacle -- the geodesic's cost, RS's chord test
    #: and the clearance smoothing after RS (:mod:`apf_mujoco.planning.inflation`)
    #: keep it where the free space allows and pass narrower gaps in their
    #: middle. 0 (default) is off; rules "paper" ignore it (RS keeps ``D0``).
    inflation: float = 0.0

    #: Rule set: ``"ours"`` (default) or ``"paper"`` -- the paper's rules alone
    #: (Fig. 7's shorter side, greedy RS at exactly D0), as this package had them
    #: before the known-map rules (``--rules paper``).
    rules: str = "ours"

    #: Mechanisms switched off (ablation studies): names of
    #: :data:`apf_mujoco.planning.mechanisms.MECHANISMS`.
    without: frozenset[str] = frozenset()

    def __post_init__(self) -> None:
        self._check_without()
        if not isinstance(self.rules, str) or self.rules not in RULE_SETS:
            raise TuningError(
                f"tuning.rules: must be one of {', '.join(RULE_SETS)}, got {_short(self.rules)}"
            )
        for f in dataclasses.fields(self):
            if f.name in ("without", "rules"):
                continue
            v = getattr(self, f.name)
            name = f"tuning.{f.name}"
            if f.type in ("int", int):
                if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                    raise TuningError(f"{name}: must be an integer >= 1, got {_short(v)}")
                top = {
                    "narrower_walls": MAX_NARROWER_WALLS,
                    "geodesic_max_cells": MAX_GEODESIC_CELLS,
                }.get(f.name, MAX_TUNING_INT)
                if v > top:
                    raise TuningError(f"{name}: must be an integer <= {top}, got {_short(v)}")
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not _finite(v):
                raise TuningError(f"{name}: must be a finite number, got {_short(v)}")
            if f.name == "inflation":
                if not 0 <= v <= MAX_INFLATION:
                    raise TuningError(
                        f"{name}: must be in [0, {MAX_INFLATION:g}] m, got {_short(v)}"
                    )
                object.__setattr__(self, f.name, float(v))
                continue
            if v <= 0:
                raise TuningError(f"{name}: must be > 0, got {_short(v)}")
            if f.name.endswith("_fraction") and v > 1:
                raise TuningError(f"{name}: must be a fraction in (0, 1], got {_short(v)}")
            if v > MAX_MAGNITUDE:
                raise TuningError(f"{name}: must be <= {MAX_MAGNITUDE:g}, got {_short(v)}")
            object.__setattr__(self, f.name, float(v))

    def _check_without(self) -> None:
        v = self.without
        if isinstance(v, str) or not isinstance(v, (list, tuple, set, frozenset)):
            raise TuningError(
                f"tuning.without: must be a list of mechanism names, got {_describe(v)}"
            )
        bad = [n for n in v if not isinstance(n, str)]
        bad += unknown_mechanisms(n for n in v if isinstance(n, str))
        if bad:
            raise TuningError(
                f"tuning.without: unknown mechanism {_short(bad[0])}; choose from: "
                + ", ".join(MECHANISMS)
            )
        object.__setattr__(self, "without", frozenset(v))

    def enabled(self, mechanism: str) -> bool:
        """Whether ``mechanism`` (a name of :data:`MECHANISMS`) is switched on."""
        return mechanism not in self.without

    def as_dict(self) -> dict[str, float | int | list[str]]:
        """Every value by name (for results files; the fields read one by one:
        ``dataclasses.asdict``'s deep copy cost some 0.07 ms a result)."""
        out: dict[str, float | int | list[str]] = {
            f.name: getattr(self, f.name) for f in dataclasses.fields(self)
        }
        out["without"] = sorted(self.without)
        return out
