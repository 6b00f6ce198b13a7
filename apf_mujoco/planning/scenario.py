"""Scenario files: load, validate and represent one 2-D world and its planning cases.

The file format (v1) is described in ``SCENARIO.md``. A scenario is YAML (JSON is
accepted too); :func:`load_scenario` reads a file and :func:`scenario_from_dict`
validates already-parsed data. Every violation of the format raises one
:class:`ScenarioError` naming the file, the field (``cases[2].goal``) and what is
wrong; nothing else escapes. All returned objects are immutable: frozen
dataclasses, tuples and plain Python floats.

The work any input can cause is bounded (our extension of the format, the
``MAX_*`` constants below, each named in its error): the file size, the YAML
document's size counting aliases as what they repeat (checked on the event
stream before anything is built), the world, the step count of a plan, the
rays, the counts of obstacles, cases and path points. Wrong values are
described without building their full text. YAML is read by libyaml
(``yaml.CSafeLoader``) when PyYAML has it, the pure-Python loader otherwise;
both read the same documents.

Conventions: lengths in metres, angles in radians, speeds in m/s; the world frame
has its origin at the lower-left corner of the world, x to the right, y up.
"""

from __future__ import annotations

import bisect
import dataclasses
import datetime
import json
import math
import os
import re
import stat
import sys
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from itertools import pairwise
from pathlib import Path
from typing import Any, Literal, TypeVar, get_args

import yaml

from apf_mujoco.planning.mechanisms import MECHANISMS, unknown_mechanisms

__all__ = [
    "Box",
    "Case",
    "Cylinder",
    "Knowledge",
    "MovingObstacle",
    "Obstacle",
    "Params",
    "PathMotion",
    "Point",
    "Robot",
    "Scenario",
    "ScenarioError",
    "Sensing",
    "Tuning",
    "TuningError",
    "load_scenario",
    "scenario_from_dict",
]

Point = tuple[float, float]
Knowledge = Literal["known", "partial", "unknown"]

KNOWLEDGE_LEVELS: tuple[str, ...] = get_args(Knowledge)
FORMAT_VERSION = 1
# Geometric comparisons (start/goal clearance, target path start) tolerate this much
# floating-point noise, so a point exactly robot.radius away is not rejected.
_EPS = 1e-9

# Upper bounds: our extension of SCENARIO.md, so that no input can cause unbounded
# work or memory. Each violation is a ScenarioError naming the file and the field.
#: Largest scenario file read (bytes): 16 MiB.
MAX_FILE_BYTES = 16 * 1024 * 1024
#: Most values (scalars, lists, mappings) a YAML document may hold, counting every
#: alias as the values it repeats (so an "alias bomb" is rejected while parsing).
MAX_YAML_VALUES = 500_000
#: Deepest nesting of lists and mappings in a YAML document.
MAX_YAML_NESTING = 50
#: Most items in any one list or mapping of a YAML document.
MAX_YAML_ITEMS = 10_000
#: Longest scenario or case name (characters).
MAX_NAME_LENGTH = 256
#: Largest world side (m): 10 km.
MAX_WORLD_SIDE = 10_000.0
#: Largest robot radius (m).
MAX_ROBOT_RADIUS = 100.0
#: Largest magnitude of any other number: coordinates, sizes, radii, speeds,
#: ``params`` and ``sensing.range``.
MAX_MAGNITUDE = 1.0e6
#: Most APF steps around the world's border: world perimeter / ``params.step``
#: (a 10 km square world at a step of 1 cm, a 10 m one at 10 micrometres).
MAX_PERIMETER_STEPS = 4_000_000
#: Most steps of one plan: ``tuning.budget_perimeters`` (and
#: ``tuning.replan_budget_perimeters``) x world perimeter / ``params.step``; the
#: default budget of 25 perimeters at MAX_PERIMETER_STEPS is exactly this.
MAX_PLAN_STEPS = 100_000_000
#: Most rangefinder rays (one every 0.1 degree).
MAX_RAYS = 3600
#: Most static obstacles.
MAX_OBSTACLES = 10_000
#: Most moving obstacles.
MAX_MOVING_OBSTACLES = 1_000
#: Most cases in one file.
MAX_CASES = 1_000
#: Most points of one path (moving obstacle or target).
MAX_PATH_POINTS = 10_000
#: Longest ``time_limit`` of a case (simulated seconds): one hour.
MAX_TIME_LIMIT = 3600.0
#: Largest integer ``tuning`` value, and largest ``tuning.narrower_walls``.
MAX_TUNING_INT = 1_000_000
MAX_NARROWER_WALLS = 16

#: Longest text of one value in a message.
_SHORT = 60


def _finite(value: float) -> bool:
    """Whether a number is a finite float (an integer too large for a float is not)."""
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


def _int_digit_limit() -> int:
    """The most digits Python converts to an integer (0: no limit)."""
    get = getattr(sys, "get_int_max_str_digits", None)
    return get() if get is not None else 0


def _too_many_digits(text: str) -> int:
    """The digit count of an integer literal Python refuses to convert (a part of a
    YAML sexagesimal ``1:30`` counts alone; hex and binary have no limit), else 0."""
    limit = _int_digit_limit()
    digits = text.strip().replace("_", "").lstrip("+-")
    parts = digits.split(":")
    if limit and not digits.startswith(("0b", "0x")) and any(len(x) > limit for x in parts):
        return len(digits) - len(parts) + 1
    return 0


def _scalar_text(value: object) -> str:
    """The repr of a scalar, short whatever the value (long strings are cut first)."""
    if isinstance(value, str):
        return repr(value[: _SHORT + 1])
    if isinstance(value, (bytes, bytearray)):
        return repr(bytes(value[: _SHORT + 1]))
    if value is None or isinstance(value, (bool, float, datetime.date, datetime.time)):
        return repr(value)
    if isinstance(value, int):
        if value.bit_length() > 192:  # repr is slow, or refused, for huge integers
            digits = int(value.bit_length() * math.log10(2)) + 1
            return f"{'-' if value < 0 else ''}<integer of about {digits} digits>"
        return repr(value)
    return f"<{type(value).__name__}>"


def _pieces(value: object, outer_list: bool = False) -> Iterator[str]:
    """The repr of ``value``, lazily, piece by piece (tuples in brackets when ``outer_list``).

    Every nested container yields its opening bracket before descending, so a
    reader that stops after n characters never goes deeper than n levels.
    """
    if isinstance(value, (list, tuple)):
        bracket = isinstance(value, list) or outer_list
        yield "[" if bracket else "("
        for i, item in enumerate(value):
            if i:
                yield ", "
            yield from _pieces(item)
        if not bracket and len(value) == 1:
            yield ","
        yield "]" if bracket else ")"
    elif isinstance(value, Mapping):
        yield "{"
        for i, (key, item) in enumerate(value.items()):
            if i:
                yield ", "
            yield from _pieces(key)
            yield ": "
            yield from _pieces(item)
        yield "}"
    elif isinstance(value, (set, frozenset)):
        if not value:
            yield f"{type(value).__name__}()"
            return
        yield "{"
        for i, item in enumerate(value):
            if i:
                yield ", "
            yield from _pieces(item)
        yield "}"
    else:
        yield _scalar_text(value)


def _short(value: object, limit: int = _SHORT, outer_list: bool = False) -> str:
    """The repr of ``value`` cut to ``limit`` characters, without building the rest.

    A YAML alias bomb (a list repeating a list repeating a list ...) or a huge
    value is described in time and memory bounded by ``limit``.
    """
    out: list[str] = []
    size = 0
    for piece in _pieces(value, outer_list):
        out.append(piece)
        size += len(piece)
        if size > limit:
            break
    text = "".join(out)
    return text if len(text) <= limit else text[: limit - 3] + "..."


class ScenarioError(ValueError):
    """A bad scenario: one clear message naming the file, the field and the problem.

    ``str(err)`` is ``"{source}: {field}: {problem}"`` (or ``"{source}: {problem}"``
    when the problem concerns the whole file and ``field`` is empty).
    """

    def __init__(self, source: str, field: str, problem: str) -> None:
        self.source = source
        self.field = field
        self.problem = problem
        shown = source if source.isprintable() else repr(source)  # one line, whatever the name
        message = f"{shown}: {field}: {problem}" if field else f"{shown}: {problem}"
        super().__init__(message)

    def __reduce__(self) -> tuple[Any, ...]:
        return (type(self), (self.source, self.field, self.problem))


# --------------------------------------------------------------------------- geometry


@dataclass(frozen=True)
class Box:
    """A rectangle with full side lengths ``size`` rotated by ``yaw`` about its center."""

    center: Point
    size: Point
    yaw: float = 0.0

    @property
    def kind(self) -> Literal["box"]:
        return "box"

    def corners(self) -> tuple[Point, Point, Point, Point]:
        """The four corners, counter-clockwise, starting at local (-x, -y)."""
        hx, hy = self.size[0] / 2.0, self.size[1] / 2.0
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        cx, cy = self.center
        local = ((-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy))
        p0, p1, p2, p3 = ((cx + c * x - s * y, cy + s * x + c * y) for x, y in local)
        return (p0, p1, p2, p3)


@dataclass(frozen=True)
class Cylinder:
    """A disc (a vertical cylinder in MuJoCo) of ``radius`` around ``center``."""

    center: Point
    radius: float

    @property
    def kind(self) -> Literal["cylinder"]:
        return "cylinder"


Obstacle = Box | Cylinder


def _distance_to(shape: Obstacle, p: Point) -> tuple[float, bool]:
    """Exact Euclidean distance from ``p`` to ``shape`` and whether ``p`` is in it.

    Points on the boundary count as inside (distance 0).
    """
    dx, dy = p[0] - shape.center[0], p[1] - shape.center[1]
    if isinstance(shape, Cylinder):
        dist = math.hypot(dx, dy) - shape.radius
        return max(dist, 0.0), dist <= 0.0
    c, s = math.cos(shape.yaw), math.sin(shape.yaw)
    lx, ly = c * dx + s * dy, -s * dx + c * dy  # p in the box frame
    ox = abs(lx) - shape.size[0] / 2.0
    oy = abs(ly) - shape.size[1] / 2.0
    inside = ox <= 0.0 and oy <= 0.0
    return math.hypot(max(ox, 0.0), max(oy, 0.0)), inside


# ----------------------------------------------------------------------------- motion


@dataclass(frozen=True)
class PathMotion:
    """Constant-speed motion along a polyline, starting at ``path[0]`` at t = 0.

    ``loop=True`` goes back and forth along the path forever (ping-pong);
    ``loop=False`` stops at the last point.
    """

    path: tuple[Point, ...]
    speed: float
    loop: bool

    @cached_property
    def _cumulative(self) -> tuple[float, ...]:
        acc = [0.0]
        for a, b in pairwise(self.path):
            acc.append(acc[-1] + math.dist(a, b))
        return tuple(acc)

    @property
    def length(self) -> float:
        """Total length of the polyline in metres."""
        return self._cumulative[-1]

    def position_at(self, t: float) -> Point:
        """Position at time ``t`` seconds; ``path[0]`` for t <= 0."""
        total = self.length
        travelled = self.speed * t
        if not travelled > 0.0 or total <= 0.0:  # also catches NaN
            return self.path[0]
        if self.loop:
            if not math.isfinite(travelled):
                return self.path[0]
            travelled = math.fmod(travelled, 2.0 * total)
            if travelled > total:
                travelled = 2.0 * total - travelled
        elif travelled >= total:
            return self.path[-1]
        return self._point_at_distance(travelled)

    def _point_at_distance(self, s: float) -> Point:
        cum = self._cumulative
        i = min(max(bisect.bisect_right(cum, s) - 1, 0), len(self.path) - 2)
        seg = cum[i + 1] - cum[i]
        (ax, ay), (bx, by) = self.path[i], self.path[i + 1]
        if seg <= 0.0:
            return (bx, by)
        f = min(max((s - cum[i]) / seg, 0.0), 1.0)
        return (ax + f * (bx - ax), ay + f * (by - ay))


@dataclass(frozen=True)
class MovingObstacle:
    """An obstacle ``shape`` (centered at ``motion.path[0]``) that follows ``motion``."""

    shape: Box | Cylinder
    motion: PathMotion

    def shape_at(self, t: float) -> Box | Cylinder:
        """A copy of ``shape`` centered where the obstacle is at time ``t``."""
        return dataclasses.replace(self.shape, center=self.motion.position_at(t))


# ----------------------------------------------------------------------- the scenario


@dataclass(frozen=True)
class Robot:
    """The disc robot."""

    radius: float = 0.2
    max_speed: float = 1.0


@dataclass(frozen=True)
class Params:
    """Planner parameters; the defaults are the seed paper's Table 1."""

    k: float = 0.3  # attractive gain
    d: float = 3.0  # attractive saturation distance
    eta: float = 2.0  # repulsive gain
    rho0: float = 0.5  # repulsive influence distance
    d_ob: float = 0.4  # goal-to-obstacle distance that triggers "repulsion vanishes"
    d_gr: float = 0.6  # robot-to-goal distance that triggers "repulsion vanishes"
    D0: float = 0.2  # clearance that a regression-search shortcut must keep
    step: float = 0.1  # APF step length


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
    #: ... on big grids (over ``geodesic_corridor_cells``) a way is searched for
    #: at most this many cells per control step (then on at the next step) ...
    seen_map_step_cells: int = 40_000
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
    #: On a grid of more cells than this each search keeps to a corridor found on
    #: a coarse graph of a known map (:mod:`apf_mujoco.planning.corridor`), and
    #: runs in A*'s order on a map seen so far; smaller grids search it all.
    geodesic_corridor_cells: int = 100_000
    #: The geodesic's price of going closer than D0 to a wall: a move at
    #: clearance ``c < D0`` costs ``1 + clearance_cost * (D0 - c) / D0`` times its length.
    clearance_cost: float = 1.0
    #: Before RS, a later point of the APF sequence within this distance (m) of
    #: an earlier one cuts the loop in between (where the chord keeps clear).
    loop_erasure_radius: float = 1.0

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
                top = MAX_NARROWER_WALLS if f.name == "narrower_walls" else MAX_TUNING_INT
                if v > top:
                    raise TuningError(f"{name}: must be an integer <= {top}, got {_short(v)}")
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not _finite(v):
                raise TuningError(f"{name}: must be a finite number, got {_short(v)}")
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
        """Every value by name (for results files)."""
        out: dict[str, float | int | list[str]] = dataclasses.asdict(self)
        out["without"] = sorted(self.without)
        return out


@dataclass(frozen=True)
class Sensing:
    """The robot's rangefinder ring."""

    range: float = 3.0
    rays: int = 72


@dataclass(frozen=True)
class Case:
    """One planning query: drive from ``start`` to ``goal`` (the target's start)."""

    name: str
    start: Point
    goal: Point
    knowledge: Knowledge = "known"
    target_motion: PathMotion | None = None
    time_limit: float = 120.0


@dataclass(frozen=True)
class Scenario:
    """One world with its obstacles and the planning cases in it."""

    name: str
    world_size: Point
    robot: Robot
    params: Params
    sensing: Sensing
    obstacles: tuple[Obstacle, ...]
    moving_obstacles: tuple[MovingObstacle, ...]
    cases: tuple[Case, ...]
    source: str = "<data>"
    tuning: Tuning = Tuning()

    def case(self, name: str) -> Case:
        """The case called ``name``; :class:`ScenarioError` if there is none."""
        for c in self.cases:
            if c.name == name:
                return c
        shown = 20
        available = ", ".join(c.name for c in self.cases[:shown])
        if len(self.cases) > shown:
            available += f", ... ({len(self.cases) - shown} more)"
        raise ScenarioError(
            self.source, "cases", f"no case named {_short(name)}; available: {available}"
        )

    def select_cases(self, names: Sequence[str] | None) -> tuple[Case, ...]:
        """The named cases in the order given (duplicates dropped); all when empty/None."""
        if not names:
            return self.cases
        if isinstance(names, str):
            names = [names]
        return tuple(self.case(n) for n in dict.fromkeys(names))

    def with_params(self, **changes: float) -> Scenario:
        """A copy with some planner parameters changed (each finite and > 0)."""
        allowed = [f.name for f in dataclasses.fields(Params)]
        checked: dict[str, float] = {}
        for key, value in changes.items():
            field = f"params.{key}"
            if key not in allowed:
                raise ScenarioError(
                    self.source, field, f"unknown parameter (allowed: {', '.join(allowed)})"
                )
            checked[key] = _Checker(self.source).positive(value, field, MAX_MAGNITUDE)
        params = dataclasses.replace(self.params, **checked)
        _Checker(self.source).work(self.world_size, params, self.tuning)
        return dataclasses.replace(self, params=params)


# ------------------------------------------------------------------------- validation

_T = TypeVar("_T")
_MISSING: Any = object()

#: Unicode's bidirectional controls: marks, embeddings, overrides and isolates.
_BIDI_CONTROLS = "\u200e\u200f\u202a-\u202e\u2066-\u2069"
_BIDI_CHAR = re.compile(f"[{_BIDI_CONTROLS}]")

#: The top-level keys: required, then optional.
_TOP_REQUIRED = ("format", "name", "world", "cases")
_TOP_OPTIONAL = ("robot", "params", "tuning", "sensing", "obstacles", "moving_obstacles")
#: Never allowed in a name: control characters (C0, DEL, C1), line and paragraph
#: separators, unpaired surrogates (which cannot even be printed or written) and
#: the bidirectional controls (which reorder the text shown around them).
_BAD_NAME_CHAR = re.compile("[\x00-\x1f\x7f-\x9f\u2028\u2029\ud800-\udfff" + _BIDI_CONTROLS + "]")


def _join(prefix: str, key: str) -> str:
    return f"{prefix}.{key}" if prefix else key


def _describe(value: object) -> str:
    """A short description of a wrong value for error messages."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return f"boolean {str(value).lower()}"
    if isinstance(value, str):
        return f"string {_short(value)}"
    if isinstance(value, Mapping):
        return "a mapping"
    if isinstance(value, (list, tuple)):
        return f"list {_short(value, outer_list=True)}"
    return f"{type(value).__name__} {_short(value)}"


def _key_text(key: object) -> str:
    """A mapping key as it appears in a field name: as is when short and printable."""
    if isinstance(key, str):
        return key if len(key) <= _SHORT and key.isprintable() else _short(key)
    if key is None or isinstance(key, (bool, float)):
        return str(key)
    if isinstance(key, int) and key.bit_length() <= 192:
        return str(key)
    return _short(key)


#: Python's advice in its error for a too-long integer, meant for programmers.
_INT_ADVICE = re.compile(r";? *use sys\.set_int_max_str_digits\(\)[^;]*")


def _one_line(text: str, limit: int = 200) -> str:
    """``text`` on one line, at most ``limit`` characters (without Python's advice)."""
    text = _INT_ADVICE.sub("", text)
    line = " ".join(part.strip() for part in text.splitlines() if part.strip())
    return line if len(line) <= limit else line[: limit - 3] + "..."


class _Shapes:
    """The obstacles a start or goal must keep ``robot.radius`` from, with their fields.

    Static obstacles come first, then the moving ones where they are at t = 0.
    With many obstacles, :meth:`near` narrows them down with numpy (with a
    generous tolerance); the caller then checks the candidates exactly, in order,
    so the first offending obstacle is the one reported either way.
    """

    _VECTORISE_FROM = 64
    _SLACK = 1e-3  # m; numbers are at most MAX_MAGNITUDE, float noise far below this

    def __init__(self, obstacles: Sequence[Obstacle], moving: Sequence[MovingObstacle]) -> None:
        self.shapes: list[Obstacle] = [*obstacles, *(m.shape_at(0.0) for m in moving)]
        self.labels: list[tuple[str, bool]] = [
            *((f"obstacles[{i}]", False) for i in range(len(obstacles))),
            *((f"moving_obstacles[{j}]", True) for j in range(len(moving))),
        ]
        self._arrays: tuple[Any, ...] | None = None
        if len(self.shapes) >= self._VECTORISE_FROM:
            import numpy as np

            boxes = [(i, s) for i, s in enumerate(self.shapes) if isinstance(s, Box)]
            discs = [(i, s) for i, s in enumerate(self.shapes) if isinstance(s, Cylinder)]
            box = np.array(
                [
                    (
                        s.center[0],
                        s.center[1],
                        math.cos(s.yaw),
                        math.sin(s.yaw),
                        s.size[0],
                        s.size[1],
                    )
                    for _, s in boxes
                ],
                dtype=np.float64,
            ).reshape(-1, 6)
            box[:, 4:] /= 2.0
            disc = np.array(
                [(s.center[0], s.center[1], s.radius) for _, s in discs], dtype=np.float64
            ).reshape(-1, 3)
            box_index = np.array([i for i, _ in boxes], dtype=np.intp)
            disc_index = np.array([i for i, _ in discs], dtype=np.intp)
            self._arrays = (np, box, box_index, disc, disc_index)

    def near(self, p: Point, reach: float) -> Sequence[int]:
        """Ascending indices of every shape closer than ``reach`` to ``p`` (or containing it)."""
        if self._arrays is None:
            return range(len(self.shapes))
        np, box, box_index, disc, disc_index = self._arrays
        limit = reach + self._SLACK
        dist = np.hypot(p[0] - disc[:, 0], p[1] - disc[:, 1]) - disc[:, 2]
        hits = [disc_index[dist < limit]]
        dx, dy = p[0] - box[:, 0], p[1] - box[:, 1]
        c, s = box[:, 2], box[:, 3]
        ox = np.abs(c * dx + s * dy) - box[:, 4]
        oy = np.abs(-s * dx + c * dy) - box[:, 5]
        dist = np.hypot(np.maximum(ox, 0.0), np.maximum(oy, 0.0))
        hits.append(box_index[dist < limit])
        return sorted(np.concatenate(hits).tolist())


class _Checker:
    """Validates parsed data, raising :class:`ScenarioError` that names ``source``.

    Nothing here walks a value further than it checks it, and every list is
    measured before it is walked, so the work is bounded by the MAX_* limits
    however large (or alias-repeated) the data.
    """

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, field: str, problem: str) -> ScenarioError:
        return ScenarioError(self.source, field, problem)

    # -- containers
    def mapping(
        self,
        value: object,
        field: str,
        required: Sequence[str],
        optional: Sequence[str] = (),
    ) -> dict[str, Any]:
        """Check ``value`` is a mapping with only the allowed keys and all required ones."""
        if not isinstance(value, Mapping):
            raise self.fail(field, f"must be a mapping, got {_describe(value)}")
        allowed = [*required, *optional]
        for key in value:
            if not isinstance(key, str) or key not in allowed:
                raise self.fail(
                    _join(field, _key_text(key)), f"unknown key (allowed: {', '.join(allowed)})"
                )
        for key in required:
            if key not in value:
                raise self.fail(_join(field, key), "missing required key")
        return dict(value)

    def section(self, data: Mapping[str, Any], key: str) -> Any:
        """An optional sub-mapping or list; absent or null means 'use the defaults'."""
        value = data.get(key)
        return _MISSING if value is None else value

    def items(
        self, value: object, field: str, limit: int | None = None, what: str = "items"
    ) -> list[Any]:
        """A list of at most ``limit`` items (measured before it is copied)."""
        if not isinstance(value, (list, tuple)):
            raise self.fail(field, f"must be a list, got {_describe(value)}")
        if limit is not None and len(value) > limit:
            raise self.fail(field, f"too many {what}: {len(value)} (at most {limit})")
        return list(value)

    # -- scalars
    def number(self, value: object, field: str) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(field, f"must be a number, got {_describe(value)}")
        try:
            result = float(value)
        except OverflowError:
            raise self.fail(field, f"must be finite, got {_short(value)}") from None
        if not math.isfinite(result):
            raise self.fail(field, f"must be finite, got {result!r}")
        return result

    def positive(
        self, value: object, field: str, maximum: float | None = None, unit: str = ""
    ) -> float:
        """A finite number > 0 (and at most ``maximum``, in ``unit``, when given)."""
        result = self.number(value, field)
        if result <= 0.0:
            raise self.fail(field, f"must be > 0, got {result!r}")
        if maximum is not None and result > maximum:
            raise self.fail(field, f"must be at most {maximum:g}{unit}, got {result:g}")
        return result

    def integer(self, value: object, field: str, minimum: int, maximum: int | None = None) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(field, f"must be an integer, got {_describe(value)}")
        if value < minimum:
            raise self.fail(field, f"must be an integer >= {minimum}, got {_short(value)}")
        if maximum is not None and value > maximum:
            raise self.fail(field, f"must be an integer <= {maximum}, got {_short(value)}")
        return int(value)

    def boolean(self, value: object, field: str) -> bool:
        if not isinstance(value, bool):
            raise self.fail(field, f"must be true or false, got {_describe(value)}")
        return value

    def name(self, value: object, field: str) -> str:
        """A short printable string (any characters but control characters, bidi ones too)."""
        if not isinstance(value, str):
            raise self.fail(field, f"must be a string, got {_describe(value)}")
        if len(value) > MAX_NAME_LENGTH:
            raise self.fail(field, f"too long: {len(value)} characters (at most {MAX_NAME_LENGTH})")
        bad = _BAD_NAME_CHAR.search(value)
        if bad is not None:
            kind = " (a bidirectional control)" if _BIDI_CHAR.match(bad.group()) else ""
            raise self.fail(
                field,
                f"must not contain control characters, got U+{ord(bad.group()):04X}{kind} "
                f"at character {bad.start() + 1} of {_short(value)}",
            )
        if not value.strip():
            raise self.fail(field, "must be a non-empty string")
        return value

    def point(
        self,
        value: object,
        field: str,
        positive: bool = False,
        maximum: float = MAX_MAGNITUDE,
        bound: str = "each coordinate",
    ) -> Point:
        """A list of exactly two finite numbers (both > 0 when ``positive``), each
        at most ``maximum`` in magnitude."""
        what = "two finite numbers > 0" if positive else "two finite numbers"
        if not isinstance(value, (list, tuple)) or len(value) != 2:
            raise self.fail(field, f"must be a list of {what} [x, y], got {_describe(value)}")
        check = self.positive if positive else self.number
        try:
            x, y = (check(v, field) for v in value)
        except ScenarioError as err:
            raise self.fail(
                field, f"must be a list of {what} [x, y], got {_describe(value)}"
            ) from err
        if abs(x) > maximum or abs(y) > maximum:
            raise self.fail(field, f"{bound} must be at most {maximum:g} m, got [{x:g}, {y:g}]")
        return (x, y)

    def path(self, value: object, field: str) -> tuple[Point, ...]:
        points = self.items(value, field, MAX_PATH_POINTS, "points")
        if len(points) < 2:
            raise self.fail(field, f"must have at least 2 points, got {len(points)}")
        return tuple(self.point(p, f"{field}[{i}]") for i, p in enumerate(points))

    def optional(
        self,
        data: Mapping[str, Any],
        key: str,
        field: str,
        check: Callable[[object, str], _T],
        default: _T,
    ) -> _T:
        if key not in data:
            return default
        return check(data[key], _join(field, key))

    def bounded(self, maximum: float, unit: str = "") -> Callable[[object, str], float]:
        """A check for a finite number in (0, ``maximum``]."""
        return lambda v, f: self.positive(v, f, maximum, unit)

    # -- the parts of a scenario
    def robot(self, value: object) -> Robot:
        if value is _MISSING:
            return Robot()
        data = self.mapping(value, "robot", (), ("radius", "max_speed"))
        d = Robot()
        radius = self.bounded(MAX_ROBOT_RADIUS, " m")
        return Robot(
            radius=self.optional(data, "radius", "robot", radius, d.radius),
            max_speed=self.optional(
                data, "max_speed", "robot", self.bounded(MAX_MAGNITUDE), d.max_speed
            ),
        )

    def params(self, value: object) -> Params:
        if value is _MISSING:
            return Params()
        names = [f.name for f in dataclasses.fields(Params)]
        data = self.mapping(value, "params", (), names)
        return Params(
            **{k: self.positive(v, f"params.{k}", MAX_MAGNITUDE) for k, v in data.items()}
        )

    def tuning(self, value: object) -> Tuning:
        if value is _MISSING:
            return Tuning()
        names = [f.name for f in dataclasses.fields(Tuning)]
        data = self.mapping(value, "tuning", (), names)
        for key, v in data.items():
            if key in ("without", "rules"):
                continue  # a list of names / a name, checked by Tuning
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise self.fail(f"tuning.{key}", f"must be a number, got {_describe(v)}")
        try:
            return Tuning(**data)
        except TuningError as err:
            field, _, problem = str(err).partition(": ")
            raise self.fail(field, problem) from None

    def sensing(self, value: object) -> Sensing:
        if value is _MISSING:
            return Sensing()
        data = self.mapping(value, "sensing", (), ("range", "rays"))
        d = Sensing()
        return Sensing(
            range=self.optional(data, "range", "sensing", self.bounded(MAX_MAGNITUDE), d.range),
            rays=self.optional(
                data, "rays", "sensing", lambda v, f: self.integer(v, f, 4, MAX_RAYS), d.rays
            ),
        )

    def work(self, world: Point, params: Params, tuning: Tuning) -> None:
        """One plan's step counts stay within MAX_PERIMETER_STEPS and MAX_PLAN_STEPS."""
        perimeter = 2.0 * (world[0] + world[1])
        steps = perimeter / params.step
        if steps > MAX_PERIMETER_STEPS:
            raise self.fail(
                "params.step",
                f"{params.step:g} m is too small for this world: its perimeter "
                f"({perimeter:g} m) would be {steps:.3g} steps, at most {MAX_PERIMETER_STEPS} "
                f"allowed (a step of at least about {perimeter / MAX_PERIMETER_STEPS:.4g} m)",
            )
        for key in ("budget_perimeters", "replan_budget_perimeters"):
            perimeters = getattr(tuning, key)
            if perimeters * steps > MAX_PLAN_STEPS:
                raise self.fail(
                    f"tuning.{key}",
                    f"{perimeters:g} world perimeters would be {perimeters * steps:.3g} steps "
                    f"of {params.step:g} m in one plan, at most {MAX_PLAN_STEPS} allowed",
                )

    def shape(self, value: object, field: str, moving: bool) -> tuple[Obstacle, dict[str, Any]]:
        """A box or cylinder; moving ones have path/speed/loop instead of a center."""
        if not isinstance(value, Mapping):
            raise self.fail(field, f"must be a mapping, got {_describe(value)}")
        if "type" not in value:
            raise self.fail(_join(field, "type"), "missing required key")
        kind = value["type"]
        if kind not in ("box", "cylinder"):
            raise self.fail(
                _join(field, "type"), f"must be 'box' or 'cylinder', got {_describe(kind)}"
            )
        shape_keys = ("size",) if kind == "box" else ("radius",)
        optional = ("yaw",) if kind == "box" else ()
        if moving:
            data = self.mapping(
                value, field, ("type", *shape_keys, "path", "speed"), (*optional, "loop")
            )
            center = self.path(data["path"], _join(field, "path"))[0]
        else:
            data = self.mapping(value, field, ("type", "center", *shape_keys), optional)
            center = self.point(data["center"], _join(field, "center"))
        shape: Obstacle
        if kind == "box":
            size = self.point(data["size"], _join(field, "size"), positive=True, bound="each side")
            yaw = self.optional(data, "yaw", field, self.number, 0.0)
            shape = Box(center=center, size=size, yaw=yaw)
        else:
            radius = self.positive(data["radius"], _join(field, "radius"), MAX_MAGNITUDE, " m")
            shape = Cylinder(center=center, radius=radius)
        return shape, data

    def motion(self, data: Mapping[str, Any], field: str) -> PathMotion:
        return PathMotion(
            path=self.path(data["path"], _join(field, "path")),
            speed=self.positive(data["speed"], _join(field, "speed"), MAX_MAGNITUDE, " m/s"),
            loop=self.optional(data, "loop", field, self.boolean, False),
        )

    def moving_obstacle(self, value: object, field: str) -> MovingObstacle:
        shape, data = self.shape(value, field, moving=True)
        return MovingObstacle(shape=shape, motion=self.motion(data, field))

    def clearance(self, p: Point, field: str, world: Point, robot: Robot, shapes: _Shapes) -> None:
        """``p`` must be in the world and at least robot.radius from its border, the
        static obstacles and the moving ones where they are at t = 0."""
        r = robot.radius
        w, h = world
        if not (0.0 <= p[0] <= w and 0.0 <= p[1] <= h):
            raise self.fail(field, f"outside the world [0, {w:g}] x [0, {h:g}]: {list(p)}")
        border = min(p[0], w - p[0], p[1], h - p[1])
        if border < r - _EPS:
            raise self.fail(
                field,
                f"closer than robot.radius ({r:g} m) to the world border ({border:.3g} m)",
            )
        for i in shapes.near(p, r):
            label, moving = shapes.labels[i]
            dist, inside = _distance_to(shapes.shapes[i], p)
            if inside:
                where = f"moving obstacle {label} (where it is at t = 0)" if moving else label
                raise self.fail(field, f"inside {'' if moving else 'obstacle '}{where}")
            if dist < r - _EPS:
                where = f"{label} at t = 0" if moving else label
                raise self.fail(
                    field, f"closer than robot.radius ({r:g} m) to {where} ({dist:.3g} m)"
                )

    def case(self, value: object, field: str, world: Point, robot: Robot, shapes: _Shapes) -> Case:
        data = self.mapping(
            value, field, ("name", "start", "goal"), ("knowledge", "target_motion", "time_limit")
        )
        name = self.name(data["name"], _join(field, "name"))
        start = self.point(data["start"], _join(field, "start"))
        goal = self.point(data["goal"], _join(field, "goal"))
        self.clearance(start, _join(field, "start"), world, robot, shapes)
        self.clearance(goal, _join(field, "goal"), world, robot, shapes)
        knowledge = data.get("knowledge", "known")
        if not isinstance(knowledge, str) or knowledge not in KNOWLEDGE_LEVELS:
            raise self.fail(
                _join(field, "knowledge"),
                f"must be one of {', '.join(KNOWLEDGE_LEVELS)}, got {_describe(knowledge)}",
            )
        target_motion = None
        if data.get("target_motion") is not None:
            tm_field = _join(field, "target_motion")
            tm = self.mapping(data["target_motion"], tm_field, ("path", "speed"), ("loop",))
            target_motion = self.motion(tm, tm_field)
            first = target_motion.path[0]
            if abs(first[0] - goal[0]) > _EPS or abs(first[1] - goal[1]) > _EPS:
                raise self.fail(
                    f"{tm_field}.path[0]",
                    f"must equal goal {list(goal)} (the target starts at the goal), "
                    f"got {list(first)}",
                )
        time_limit = self.optional(
            data, "time_limit", field, self.bounded(MAX_TIME_LIMIT, " s"), 120.0
        )
        return Case(
            name=name,
            start=start,
            goal=goal,
            knowledge=knowledge,  # type: ignore[arg-type]  # checked above
            target_motion=target_motion,
            time_limit=time_limit,
        )

    def scenario(self, data: object) -> Scenario:
        if data is None:
            raise self.fail(
                "", "empty document (expected a mapping with format, name, world, cases)"
            )
        if not isinstance(data, Mapping):
            raise self.fail("", f"top level must be a mapping, got {_describe(data)}")
        top = self.mapping(data, "", _TOP_REQUIRED, _TOP_OPTIONAL)
        fmt = top["format"]
        if isinstance(fmt, bool) or not isinstance(fmt, int) or fmt != FORMAT_VERSION:
            raise self.fail("format", f"must be the integer {FORMAT_VERSION}, got {_describe(fmt)}")
        name = self.name(top["name"], "name")
        world = self.mapping(top["world"], "world", ("size",))
        world_size = self.point(
            world["size"], "world.size", positive=True, maximum=MAX_WORLD_SIDE, bound="each side"
        )
        robot = self.robot(self.section(top, "robot"))
        params = self.params(self.section(top, "params"))
        tuning = self.tuning(self.section(top, "tuning"))
        sensing = self.sensing(self.section(top, "sensing"))
        self.work(world_size, params, tuning)

        raw_obstacles = self.section(top, "obstacles")
        obstacles = tuple(
            self.shape(o, f"obstacles[{i}]", moving=False)[0]
            for i, o in enumerate(
                []
                if raw_obstacles is _MISSING
                else self.items(raw_obstacles, "obstacles", MAX_OBSTACLES, "obstacles")
            )
        )
        raw_moving = self.section(top, "moving_obstacles")
        moving = tuple(
            self.moving_obstacle(o, f"moving_obstacles[{i}]")
            for i, o in enumerate(
                []
                if raw_moving is _MISSING
                else self.items(
                    raw_moving, "moving_obstacles", MAX_MOVING_OBSTACLES, "moving obstacles"
                )
            )
        )

        raw_cases = self.items(top["cases"], "cases", MAX_CASES, "cases")
        if not raw_cases:
            raise self.fail("cases", "must contain at least one case")
        shapes = _Shapes(obstacles, moving)
        cases: list[Case] = []
        seen: dict[str, int] = {}
        for i, raw in enumerate(raw_cases):
            case = self.case(raw, f"cases[{i}]", world_size, robot, shapes)
            if case.name in seen:
                raise self.fail(
                    f"cases[{i}].name",
                    f"duplicate case name {_short(case.name)} (also cases[{seen[case.name]}])",
                )
            seen[case.name] = i
            cases.append(case)

        return Scenario(
            name=name,
            world_size=world_size,
            robot=robot,
            params=params,
            sensing=sensing,
            obstacles=obstacles,
            moving_obstacles=moving,
            cases=tuple(cases),
            source=self.source,
            tuning=tuning,
        )


def scenario_from_dict(data: object, source: str = "<data>") -> Scenario:
    """Validate parsed scenario data (as from YAML/JSON) and build a :class:`Scenario`."""
    return _Checker(source).scenario(data)


# ---------------------------------------------------------------------------- parsing


class _StrictConstruction:
    """For a PyYAML safe loader: duplicate keys are an error and ``1e3`` is a float.

    PyYAML follows YAML 1.1, where a float needs a dot; JSON writers emit ``1e-05``.
    """

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: set[tuple[str, str]] = set()
        for key_node, _ in node.value if isinstance(node, yaml.MappingNode) else ():
            if isinstance(key_node, yaml.ScalarNode) and key_node.tag != "tag:yaml.org,2002:merge":
                key = (key_node.tag, key_node.value)
                if key in seen:
                    raise yaml.constructor.ConstructorError(
                        "while constructing a mapping",
                        node.start_mark,
                        f"found duplicate key {_short(key_node.value)}",
                        key_node.start_mark,
                    )
                seen.add(key)
        return super().construct_mapping(node, deep=deep)  # type: ignore[misc]

    def construct_object(self, node: yaml.Node, deep: bool = False) -> Any:
        """PyYAML's, but a value its constructors choke on (``!!timestamp x`` raises
        AttributeError, ``!!bool x`` KeyError, a 5000-digit int ValueError) is a
        ConstructorError at the node, like every other YAML error."""
        try:
            return super().construct_object(node, deep=deep)  # type: ignore[misc]
        except yaml.YAMLError:
            raise
        except (ArithmeticError, AttributeError, LookupError, TypeError, ValueError) as err:
            kind = str(node.tag).rsplit(":", 1)[-1]
            value = f" {_short(node.value)}" if isinstance(node, yaml.ScalarNode) else ""
            plain = isinstance(err, (ArithmeticError, ValueError)) and str(err)
            why = _one_line(str(err)) if plain else f"not a valid {kind}"
            raise yaml.constructor.ConstructorError(
                None, None, f"cannot parse {kind}{value}: {why}", node.start_mark
            ) from None


class _PyStrictLoader(_StrictConstruction, yaml.SafeLoader):
    """The strict loader in pure Python."""


_StrictLoader: type[Any] = _PyStrictLoader
if getattr(yaml, "__with_libyaml__", False):

    class _CStrictLoader(_StrictConstruction, yaml.CSafeLoader):  # type: ignore[misc]
        """The strict loader on libyaml: the same documents, several times faster."""

    _StrictLoader = _CStrictLoader

for _loader in {_PyStrictLoader, _StrictLoader}:
    _loader.add_implicit_resolver(
        "tag:yaml.org,2002:float",
        re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
        list("-+0123456789"),
    )

#: Characters YAML allows nowhere in a stream (the readers of PyYAML and libyaml).
_YAML_NON_PRINTABLE = re.compile(
    "[^\x09\x0a\x0d\x20-\x7e\x85\xa0-\ud7ff\ue000-\ufffd\U00010000-\U0010ffff]"
)


def _where(mark: Any) -> str:
    return f"line {mark.line + 1}, column {mark.column + 1}"


class _Frame:
    """An open list or mapping while :func:`_prescan` walks the events."""

    __slots__ = ("anchor", "field", "is_map", "items", "key_next", "start", "value_field")

    def __init__(self, field: str, is_map: bool, start: int, anchor: str | None) -> None:
        self.field = field
        self.is_map = is_map
        self.start = start  # values counted before this one
        self.anchor = anchor
        self.items = 0
        self.key_next = True
        self.value_field = field


def _prescan(loader: Any, source: str) -> None:
    """Walk a YAML document's events once, building nothing, and reject early what
    would make loading or checking it expensive.

    Rejected, each naming the field: an unknown top-level key (before its value
    is read); a list or mapping of more than MAX_YAML_ITEMS items; nesting deeper
    than MAX_YAML_NESTING; an alias inside the node it refers to; a document of
    more than MAX_YAML_VALUES values, every alias counting as the values it
    repeats (an alias bomb stops here after a few hundred events). Memory: one
    number per anchor and one frame per open collection.
    """
    allowed = (*_TOP_REQUIRED, *_TOP_OPTIONAL)
    digit_limit = _int_digit_limit()
    values = 0
    sizes: dict[str, int] = {}  # anchor -> the values it stands for
    unfinished: set[str] = set()  # anchors of open collections
    stack: list[_Frame] = []
    while loader.check_event():
        event = loader.get_event()
        if isinstance(event, yaml.CollectionEndEvent):
            frame = stack.pop()
            if frame.anchor is not None:
                sizes[frame.anchor] = values - frame.start
                unfinished.discard(frame.anchor)
            continue
        if isinstance(event, yaml.DocumentStartEvent):
            sizes.clear()
            unfinished.clear()
            continue
        if not isinstance(event, yaml.NodeEvent):
            continue
        field = ""
        is_key = False
        if stack:
            parent = stack[-1]
            if not parent.is_map:
                field = f"{parent.field}[{parent.items}]"
                parent.items += 1
            elif parent.key_next:
                is_key = True
                parent.items += 1
                is_scalar = isinstance(event, yaml.ScalarEvent)
                key = _key_text(event.value) if is_scalar else "?"
                parent.value_field = field = _join(parent.field, key)
                merge = is_scalar and event.implicit[0] and event.value == "<<"
                if len(stack) == 1 and is_scalar and not merge and event.value not in allowed:
                    raise ScenarioError(
                        source, field, f"unknown key (allowed: {', '.join(allowed)})"
                    )
            else:
                field = parent.value_field
            if parent.is_map:
                parent.key_next = not parent.key_next
            if parent.items > MAX_YAML_ITEMS:
                raise ScenarioError(
                    source,
                    parent.field,
                    f"too many items: more than {MAX_YAML_ITEMS} (at {_where(event.start_mark)})",
                )
        if isinstance(event, yaml.AliasEvent):
            if event.anchor in unfinished:
                raise ScenarioError(
                    source,
                    field,
                    f"alias *{_key_text(event.anchor)} at {_where(event.start_mark)} is inside "
                    "the node it refers to (a recursive alias)",
                )
            values += sizes.get(event.anchor, 1)  # an undefined one: the composer says so
            if values > MAX_YAML_VALUES:
                raise ScenarioError(
                    source,
                    field,
                    f"alias *{_key_text(event.anchor)} at {_where(event.start_mark)} expands the "
                    f"document beyond {MAX_YAML_VALUES} values (aliases count as the values "
                    "they repeat)",
                )
            continue
        if digit_limit and isinstance(event, yaml.ScalarEvent) and len(event.value) > digit_limit:
            _check_int_digits(loader, event, source, stack[-1].field if is_key else field, is_key)
        values += 1
        if values > MAX_YAML_VALUES:
            raise ScenarioError(
                source,
                "",
                f"document too large: more than {MAX_YAML_VALUES} values "
                f"(at {_where(event.start_mark)})",
            )
        if isinstance(event, yaml.CollectionStartEvent):
            if len(stack) >= MAX_YAML_NESTING:
                raise ScenarioError(
                    source,
                    field,
                    f"nested too deeply: more than {MAX_YAML_NESTING} levels "
                    f"(at {_where(event.start_mark)})",
                )
            stack.append(
                _Frame(field, isinstance(event, yaml.MappingStartEvent), values - 1, event.anchor)
            )
            if event.anchor is not None:
                unfinished.add(event.anchor)
        elif event.anchor is not None:
            sizes[event.anchor] = 1


_INT_TAG = "tag:yaml.org,2002:int"


def _check_int_digits(
    loader: Any, event: yaml.ScalarEvent, source: str, field: str, key: bool
) -> None:
    """A scalar longer than Python's digit limit: if an integer, an error naming its
    field (Python's own error names none, and gives advice meant for programmers)."""
    tag = event.tag
    if tag is None or tag == "!":
        tag = loader.resolve(yaml.ScalarNode, event.value, event.implicit)
    digits = _too_many_digits(event.value) if tag == _INT_TAG else 0
    if digits:
        if key:
            what = f"a key of {field}" if field else "a top-level key"
        else:
            what = f"{field}" if field else "the document"
        raise ScenarioError(
            source,
            "",
            f"YAML error at {_where(event.start_mark)}: cannot parse {what}: an integer "
            f"of {digits} digits, more than the {_int_digit_limit()} an integer may have",
        )


def _line_column(text: str, at: int) -> tuple[int, int]:
    """1-based line and column of the character at index ``at`` of ``text``."""
    return text.count("\n", 0, at) + 1, at - (text.rfind("\n", 0, at) + 1) + 1


def _parse_yaml(text: str, source: str, loader_class: type[Any] | None = None) -> object:
    """The data of a YAML document, after :func:`_prescan` found it bounded."""
    bad = _YAML_NON_PRINTABLE.search(text)
    if bad is not None:
        line, column = _line_column(text, bad.start())
        raise ScenarioError(
            source,
            "",
            f"YAML syntax error at line {line}, column {column}: "
            f"character U+{ord(bad.group()):04X} is not allowed (a control character)",
        )
    loader_class = loader_class or _StrictLoader
    scan = loader_class(text)
    try:
        _prescan(scan, source)
    finally:
        scan.dispose()
    loader = loader_class(text)
    try:
        return loader.get_single_data()
    except yaml.YAMLError:
        raise
    except (ArithmeticError, AttributeError, LookupError, TypeError, ValueError) as err:
        # a constructor choking inside a collection's generator, past construct_object
        problem = _one_line(str(err)) or type(err).__name__
        raise ScenarioError(source, "", f"YAML error: cannot parse: {problem}") from None
    finally:
        loader.dispose()


def _yaml_problem(err: yaml.YAMLError) -> str:
    mark = getattr(err, "problem_mark", None)
    problem = getattr(err, "problem", None) or str(err)
    where = f" at {_where(mark)}" if mark is not None else ""
    kind = (
        "YAML error" if isinstance(err, yaml.constructor.ConstructorError) else "YAML syntax error"
    )
    return f"{kind}{where}: {_one_line(problem)}"


def _parse_json(text: str, source: str) -> object:
    def no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
        result: dict[str, Any] = {}
        for key, value in pairs:
            if key in result:
                raise ScenarioError(source, "", f"JSON error: duplicate key {_short(key)}")
            result[key] = value
        return result

    def integer(literal: str) -> int:
        digits = _too_many_digits(literal)
        if digits:  # Python would refuse it, with advice meant for programmers
            line, column = _line_column(text, text.find(literal))
            raise ScenarioError(
                source,
                "",
                f"JSON error at line {line}, column {column}: cannot parse an integer of "
                f"{digits} digits, more than the {_int_digit_limit()} an integer may have",
            )
        return int(literal)

    try:
        return json.loads(text, object_pairs_hook=no_duplicates, parse_int=integer)
    except json.JSONDecodeError as err:
        raise ScenarioError(
            source, "", f"JSON syntax error at line {err.lineno}, column {err.colno}: {err.msg}"
        ) from None


def packaged_scenario(name: str) -> Path | None:
    """The scenario file shipped with the package under ``name``, if any.

    Only a bare name (no folder) counts: ``paper_like`` or ``paper_like.yaml``.
    """
    if not name or Path(name).name != name:
        return None
    from apf_mujoco import scenarios

    return scenarios.path(name)


def _read_text(file: Path, source: str) -> str:
    """The text of ``file`` (UTF-8, an optional BOM, universal newlines), at most
    MAX_FILE_BYTES long: a larger file is rejected before it is read, and so is
    anything but a regular file (a FIFO would block, a device never end).

    The file is opened without blocking (a FIFO opens at once) and checked on
    the open descriptor, so what is checked is what would be read.
    """
    try:
        fd = os.open(file, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
        with open(fd, "rb") as stream:
            mode = os.fstat(fd).st_mode
            if stat.S_ISDIR(mode):
                raise IsADirectoryError
            if not stat.S_ISREG(mode):
                raise ScenarioError(source, "", "not a regular file")
            raw = stream.read(MAX_FILE_BYTES + 1)
            size = os.fstat(fd).st_size
    except ScenarioError:
        raise
    except FileNotFoundError:
        from apf_mujoco import scenarios

        known = ", ".join(scenarios.names()) or "none"
        raise ScenarioError(
            source, "", f"file not found (nor a packaged scenario name; packaged: {known})"
        ) from None
    except IsADirectoryError:
        raise ScenarioError(source, "", "is a directory, not a scenario file") from None
    except OSError as err:
        raise ScenarioError(source, "", f"cannot read file: {err.strerror or err}") from None
    except ValueError:  # a NUL in the name
        raise ScenarioError(source, "", "not a valid file name (it contains a NUL)") from None
    if len(raw) > MAX_FILE_BYTES:
        amount = f"{size} bytes" if size > MAX_FILE_BYTES else f"more than {MAX_FILE_BYTES} bytes"
        raise ScenarioError(
            source,
            "",
            f"file too large: {amount} (at most {MAX_FILE_BYTES} bytes, "
            f"{MAX_FILE_BYTES // 2**20} MiB)",
        )
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        raise ScenarioError(source, "", f"not UTF-8 text ({err.reason})") from None
    if "\r" in text:  # as text mode reads it
        text = text.replace("\r\n", "\n").replace("\r", "\n")
    return text


def load_scenario(path: str | os.PathLike[str]) -> Scenario:
    """Read and validate a scenario file (``.json`` as JSON, anything else as YAML).

    A ``path`` that names no existing file but the name of a packaged example
    (``"paper_like"``, see :mod:`apf_mujoco.scenarios`) loads that example.
    The work is bounded whatever the file: see the ``MAX_*`` limits.
    """
    source = os.fspath(path)
    file = Path(source)
    try:
        exists = file.exists()
    except OSError as err:  # e.g. a name too long
        raise ScenarioError(source, "", f"cannot read file: {err.strerror or err}") from None
    if not exists and (packaged := packaged_scenario(source)) is not None:
        file = packaged
    text = _read_text(file, source)
    try:
        if file.suffix.lower() == ".json":
            data = _parse_json(text, source)
        else:
            data = _parse_yaml(text, source)  # SafeLoader-based: no Python objects
    except yaml.YAMLError as err:
        raise ScenarioError(source, "", _yaml_problem(err)) from None
    except RecursionError:
        raise ScenarioError(source, "", "document is nested too deeply") from None
    except ScenarioError:
        raise
    except (ValueError, OverflowError) as err:  # e.g. an integer beyond Python's digit limit
        raise ScenarioError(source, "", f"cannot parse: {_one_line(str(err))}") from None
    return scenario_from_dict(data, source)
