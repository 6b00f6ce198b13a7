"""``apf-mujoco sweep``: a resumable, shardable grid of world families x seeds x planners.

A sweep runs every combination of world family (:mod:`apf_mujoco.bench.families`),
world side, seed, planner and knowledge level, in one of two modes:

* ``plan``: the planner on the case's static map, geometry only, as
  ``apf-mujoco plan`` does (so only knowledge ``known``: ``plan`` plans on
  the whole static map whatever the case's knowledge);
* ``run``: the case driven in MuJoCo, as ``apf-mujoco run`` does
  (:func:`apf_mujoco.sim.episode.run_episode`); knowledge ``partial`` and
  ``unknown`` replan every control step from the rangefinders.

Each combination -- a *world* of the sweep, keyed by :class:`WorldKey` (mode,
family, size, seed, planner, knowledge) -- is one job, and its result one JSON
line appended to the output file as soon as it is finished (flushed and
fsynced). The line holds the key, the sweep's :meth:`SweepConfig.settings`,
the world (name, obstacles) and one record per case (:func:`run_world`):
success, reason, path length (``path_length_m``: planned in ``plan`` mode,
driven in ``run`` mode; for successes only), the optimum (``optimal_m``, the
family benchmark's
:func:`~apf_mujoco.bench.family_benchmark.visibility_shortest_path` on the
static map, within ``optimum_time_limit`` seconds; ``optimum_status`` says
``ok``, ``timeout``, ``unreachable`` or ``skipped`` with ``optimum="none"``,
and then there is no ratio) and their ``ratio``, plan time; in ``run`` mode
also collided, contacts, driven and planned length, control steps, simulated
time, least clearance and the median replan time. A planned path counts as a
success only when an independent check finds it collision-free and joining
start and goal (:func:`~apf_mujoco.bench.family_benchmark.judge_path`), so its
ratio is >= 1; a drive ends within ``goal_tol`` (0.1 m) of the goal, so a
driven ratio may be a little below 1. Lines are appended in the order the
worlds finish (the grid's order only in this process).

Resuming: a sweep whose output already holds rows skips the worlds found
there, so an interrupted sweep rerun with the same options carries on where it
stopped. An incomplete last line (from a write cut short) is dropped and that
world run again. Rows of the same mode written with other settings (cases per
world, optimum, time limit, rules, switched-off mechanisms) are never mixed
with new ones: :class:`SweepError` naming the setting. A file locked by
another sweep is refused too.

Seeds are half-open ranges, as Python's ``range``: ``--seeds 0:10`` is seeds
0..9, so consecutive ranges (``0:10``, ``10:20``) never overlap. ``--shard
i/N`` (0 <= i < N) keeps the worlds whose key hashes to i modulo N
(:meth:`WorldKey.shard`, a CRC-32 of the key's fields): a world's shard
depends on nothing but its key and N -- not on the order of the options nor on
the rest of the grid, so a grid extended later (more seeds) keeps every
world's shard -- the N shards are disjoint and together the whole grid, and
each gets about 1/N of every family, size and planner (a hash, so the shares
vary by a few worlds).

Executors (results are the same whichever runs them, apart from timings --
:data:`TIMING_KEYS`, :func:`comparable`): in this process (``jobs=1``), a local
process pool (``jobs`` workers), or Ray (``ray="auto"``, an address such as
``ray://head:10001``, or ``"local"`` for a private Ray instance of ``jobs``
CPUs; the ``cluster`` extra). On a cluster every node needs the same version
of apf-mujoco installed; a row from a worker of another version stops the sweep.

:func:`summarize` / :func:`summary_markdown` turn rows into a table per
(mode, family, size, planner, knowledge); :func:`plot_summary` draws it (the
``plot`` extra). Command line: ``apf-mujoco sweep --out FILE.jsonl ...`` and
``apf-mujoco sweep-summary FILE.jsonl ... [--plot PATH] [--md PATH]``.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import logging
import math
import multiprocessing
import os
import signal
import socket
import statistics
import sys
import time
import zlib
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

from apf_mujoco import __version__
from apf_mujoco.bench._cli import no_sigint_in_workers, whole_number
from apf_mujoco.bench.families import FAMILIES, MAX_SIZE, MIN_SIZE
from apf_mujoco.output import (
    PLOT_FORMATS,
    SIGNALS,
    Interrupted,
    OutputError,
    WriteError,
    atomic_path,
    check_distinct,
    check_writable,
    output_format,
    remove_temps,
    signals_deferred,
)
from apf_mujoco.planning.mechanisms import MECHANISMS
from apf_mujoco.planning.planners import PLANNERS
from apf_mujoco.planning.replanning import REPLANNERS
from apf_mujoco.planning.scenario import KNOWLEDGE_LEVELS, RULE_SETS, Tuning

__all__ = [
    "MODES",
    "OPTIMUM_METHODS",
    "SWEEP_FORMAT",
    "TIMING_KEYS",
    "InProcess",
    "LocalPool",
    "RayCluster",
    "SweepConfig",
    "SweepError",
    "SweepFile",
    "SweepReport",
    "WorldKey",
    "add_sweep_commands",
    "check_output",
    "cmd_sweep",
    "cmd_sweep_summary",
    "comparable",
    "config_from_args",
    "key_of",
    "make_executor",
    "parse_seeds",
    "parse_shard",
    "plot_summary",
    "read_rows",
    "run_sweep",
    "run_world",
    "summarize",
    "summary_markdown",
]

#: Version of the row layout; a file of another version is refused.
SWEEP_FORMAT = 1
#: ``plan``: geometry only; ``run``: MuJoCo episodes.
MODES: tuple[str, ...] = ("plan", "run")
#: How the optimum is found: the family benchmark's visibility graph, or not at all.
OPTIMUM_METHODS: tuple[str, ...] = ("visibility", "none")
#: The output's extension.
OUT_FORMATS: dict[str, str] = {".jsonl": "jsonl"}
#: Robot radius of the generated worlds (m), the families' default.
ROBOT_RADIUS = 0.2
#: Row and case fields measured on a clock or naming the machine: stripped by
#: :func:`comparable`. (An optimum's ``timeout`` status depends on the clock too.)
TIMING_KEYS: frozenset[str] = frozenset(
    {
        "plan_time_ms",
        "optimum_ms",
        "generation_ms",
        "wall_time_s",
        "replan_ms_median",
        "host",
    }
)
#: Most seeds in one sweep, most shards.
MAX_SEEDS = 100_000
MAX_SHARDS = 1_000_000
#: The most moving cylinders per world (``--movers``).
MAX_MOVERS = 20


class SweepError(ValueError):
    """A bad sweep option or output; ``option`` names it (``--seeds``), the message says why."""

    def __init__(self, option: str, message: str) -> None:
        self.option = option
        self.message = message
        super().__init__(f"{option}: {message}")

    def __reduce__(self) -> tuple:  # picklable: it may cross a process pool
        return (type(self), (self.option, self.message))


# ----------------------------------------------------------------------- the grid


class WorldKey(NamedTuple):
    """What identifies one world of a sweep (one line of its output)."""

    mode: str
    family: str
    size: float
    seed: int
    planner: str
    knowledge: str

    def shard(self, n: int) -> int:
        """The shard (0..n-1) of this world among ``n``: a CRC-32 of its fields mod ``n``
        (the same on every machine and Python version)."""
        text = "|".join(
            (
                self.mode,
                self.family,
                repr(float(self.size)),
                str(int(self.seed)),
                self.planner,
                self.knowledge,
            )
        )
        return zlib.crc32(text.encode()) % n

    def label(self) -> str:
        """``maze 20 m seed 3 improved-apf-rs known (plan)``."""
        return (
            f"{self.family} {self.size:g} m seed {self.seed} {self.planner} "
            f"{self.knowledge} ({self.mode})"
        )


def key_of(row: Mapping[str, Any]) -> WorldKey:
    """The :class:`WorldKey` of a row (KeyError/TypeError/ValueError when it has none)."""
    return WorldKey(
        str(row["mode"]),
        str(row["family"]),
        float(row["size"]),
        int(row["seed"]),
        str(row["planner"]),
        str(row["knowledge"]),
    )


def parse_seeds(text: str) -> tuple[int, int]:
    """``"A:B"`` -> ``(A, B)``: the seeds A, A+1, ..., B-1 (half-open, as ``range``);
    ``"A"`` alone is ``A:A+1``. :class:`ValueError` unless 0 <= A < B."""
    a_text, sep, b_text = str(text).partition(":")
    try:
        a = int(a_text)
        b = int(b_text) if sep else a + 1
    except ValueError:
        raise ValueError(
            f"expected A:B (seeds A..B-1, half-open) or one seed A, whole numbers, got {text!r}"
        ) from None
    if a < 0 or b <= a:
        raise ValueError(f"expected 0 <= A < B in A:B (seeds A..B-1, half-open), got {text!r}")
    if b - a > MAX_SEEDS:
        raise ValueError(f"at most {MAX_SEEDS} seeds in one sweep, got {b - a} in {text!r}")
    return a, b


def parse_shard(text: str) -> tuple[int, int]:
    """``"i/N"`` -> ``(i, N)`` with 0 <= i < N; :class:`ValueError` otherwise."""
    i_text, sep, n_text = str(text).partition("/")
    try:
        if not sep:
            raise ValueError
        i, n = int(i_text), int(n_text)
    except ValueError:
        raise ValueError(f"expected i/N (shard i of N, 0 <= i < N), got {text!r}") from None
    if not 1 <= n <= MAX_SHARDS:
        raise ValueError(f"N must be in 1..{MAX_SHARDS} in i/N, got {text!r}")
    if not 0 <= i < n:
        raise ValueError(f"expected 0 <= i < N in i/N (shards are numbered from 0), got {text!r}")
    return i, n


def _unique(values: Iterable[Any]) -> tuple[Any, ...]:
    return tuple(dict.fromkeys(values))


@dataclass(frozen=True)
class SweepConfig:
    """The grid of a sweep and the settings every one of its worlds is run with.

    ``seeds`` is the half-open range ``(A, B)``; ``shard`` is ``(i, N)``.
    ``time_limit`` (simulated s per case, ``run`` mode) of ``None`` keeps the
    cases' own (120 s); ``rules`` of ``None`` the default :class:`Tuning` rules.
    Bad values raise :class:`SweepError` naming the option.
    """

    families: tuple[str, ...] = FAMILIES
    sizes: tuple[float, ...] = (20.0,)
    seeds: tuple[int, int] = (0, 3)
    planners: tuple[str, ...] = ("improved-apf-rs",)
    knowledge: tuple[str, ...] = ("known",)
    mode: str = "plan"
    cases: int = 3
    optimum: str = "visibility"
    optimum_time_limit: float = 30.0
    time_limit: float | None = None
    rules: str | None = None
    without: tuple[str, ...] = ()
    shard: tuple[int, int] = (0, 1)
    #: Moving cylinders across the cases' ways (the families' ``movers`` option).
    movers: int = 0

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        for name in ("families", "planners", "knowledge", "without"):
            value = getattr(self, name)
            set_(self, name, _unique((value,) if isinstance(value, str) else value))
        try:
            set_(self, "sizes", _unique(float(s) for s in self.sizes))
        except (TypeError, ValueError):
            raise SweepError("--sizes", f"expected numbers, got {self.sizes!r}") from None
        set_(self, "seeds", tuple(self.seeds))
        set_(self, "shard", tuple(self.shard))
        self.check()
        self._check_movers()

    def check(self) -> None:
        """Raise :class:`SweepError` naming the first bad option."""

        def each(option: str, values: Sequence[Any], known: Sequence[Any]) -> None:
            bad = [v for v in values if v not in known]
            if not values or bad:
                what = f"unknown {bad[0]!r}" if bad else "none given"
                raise SweepError(option, f"{what}; choose from {', '.join(map(str, known))}")

        each("--families", self.families, FAMILIES)
        each("--planners", self.planners, PLANNERS)
        each("--knowledge", self.knowledge, KNOWLEDGE_LEVELS)
        if self.mode not in MODES:
            raise SweepError("--mode", f"unknown {self.mode!r}; choose from {', '.join(MODES)}")
        if not self.sizes or not all(
            math.isfinite(s) and MIN_SIZE <= s <= MAX_SIZE for s in self.sizes
        ):
            raise SweepError(
                "--sizes", f"each in {MIN_SIZE:g}..{MAX_SIZE:g} m, got {list(self.sizes)!r}"
            )
        a, b = _pair_of_ints("--seeds", self.seeds)
        if a < 0 or b <= a or b - a > MAX_SEEDS:
            raise SweepError("--seeds", f"expected 0 <= A < B (seeds A..B-1), got {a}:{b}")
        i, n = _pair_of_ints("--shard", self.shard)
        if not (1 <= n <= MAX_SHARDS and 0 <= i < n):
            raise SweepError("--shard", f"expected 0 <= i < N, got {i}/{n}")
        if isinstance(self.cases, bool) or not isinstance(self.cases, int):
            raise SweepError("--cases", f"expected a whole number, got {self.cases!r}")
        if not 1 <= self.cases <= 1000:
            raise SweepError("--cases", f"expected 1..1000 cases per world, got {self.cases}")
        if self.optimum not in OPTIMUM_METHODS:
            raise SweepError(
                "--optimum", f"unknown {self.optimum!r}; choose from {', '.join(OPTIMUM_METHODS)}"
            )
        if not (_is_number(self.optimum_time_limit) and self.optimum_time_limit > 0):
            raise SweepError(
                "--optimum-time-limit", f"expected seconds > 0, got {self.optimum_time_limit!r}"
            )
        if self.time_limit is not None and not (
            _is_number(self.time_limit) and self.time_limit > 0
        ):
            raise SweepError("--time-limit", f"expected seconds > 0, got {self.time_limit!r}")
        if self.rules is not None and self.rules not in RULE_SETS:
            raise SweepError(
                "--rules", f"unknown {self.rules!r}; choose from {', '.join(RULE_SETS)}"
            )
        each_without = [m for m in self.without if m not in MECHANISMS]
        if each_without:
            raise SweepError(
                "--without", f"unknown {each_without[0]!r}; choose from {', '.join(MECHANISMS)}"
            )
        if self.mode == "plan" and self.knowledge != ("known",):
            other = next(k for k in self.knowledge if k != "known")
            raise SweepError(
                "--knowledge",
                f"{other!r} needs --mode run: plan mode plans on the whole static map, as "
                "'apf-mujoco plan' does, so every knowledge level would give the known-map plan",
            )
        if self.mode == "run" and set(self.knowledge) - {"known"}:
            one_shot = [p for p in self.planners if p not in REPLANNERS]
            if one_shot:
                raise SweepError(
                    "--planners",
                    f"{one_shot[0]!r} cannot replan every step, which knowledge "
                    f"{', '.join(k for k in self.knowledge if k != 'known')} needs in run "
                    f"mode; replanning planners: {', '.join(REPLANNERS)}",
                )

    def _check_movers(self) -> None:
        m = self.movers
        if isinstance(m, bool) or not isinstance(m, int) or not 0 <= m <= MAX_MOVERS:
            raise SweepError("--movers", f"expected a whole number 0..{MAX_MOVERS}, got {m!r}")
        if m and self.mode == "plan":
            raise SweepError(
                "--movers", "moving obstacles need --mode run: plan mode plans on the static map"
            )

    def settings(self) -> dict[str, Any]:
        """What every row of this sweep's mode must share to be mixed in one file
        (everything but the key): written into each row, compared on resume."""
        out: dict[str, Any] = {
            "cases": self.cases,
            "robot_radius": ROBOT_RADIUS,
            "optimum": self.optimum,
            "optimum_time_limit_s": float(self.optimum_time_limit),
            "rules": self.rules or Tuning().rules,
            "without": sorted(self.without),
        }
        if self.mode == "run":
            out["time_limit_s"] = None if self.time_limit is None else float(self.time_limit)
        if self.movers:  # absent when 0: files written before the option stay resumable
            out["movers"] = self.movers
        return out

    def grid(self) -> list[WorldKey]:
        """Every world of the whole grid (all shards), in the order they are run: seed,
        then family, size, planner and knowledge (each in its canonical order), so an
        interrupted sweep has every family of its first seeds."""
        families = [f for f in FAMILIES if f in self.families]
        planners = [p for p in PLANNERS if p in self.planners]
        knowledge = [k for k in KNOWLEDGE_LEVELS if k in self.knowledge]
        return [
            WorldKey(self.mode, f, s, seed, p, k)
            for seed in range(*self.seeds)
            for f in families
            for s in sorted(self.sizes)
            for p in planners
            for k in knowledge
        ]

    def worlds(self) -> list[WorldKey]:
        """The worlds of this shard (:meth:`WorldKey.shard`), in :meth:`grid` order."""
        i, n = self.shard
        grid = self.grid()
        return grid if n == 1 else [k for k in grid if k.shard(n) == i]


def _pair_of_ints(option: str, value: Any) -> tuple[int, int]:
    try:
        a, b = value
    except (TypeError, ValueError):
        raise SweepError(option, f"expected two whole numbers, got {value!r}") from None
    if any(isinstance(v, bool) or not isinstance(v, int) for v in (a, b)):
        raise SweepError(option, f"expected two whole numbers, got {value!r}")
    return a, b


def _is_number(v: Any) -> bool:
    return not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v)


# ----------------------------------------------------------------------- one world


def _seed(*parts: object) -> int:
    """A seed from names only (never from a worker or the order of completion)."""
    return zlib.crc32(repr(parts).encode()) & 0x7FFFFFFF


def _finite(x: Any) -> float | None:
    try:
        v = float(x)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def _json_safe(obj: Any) -> Any:
    """JSON has no NaN or infinity: they become null (numpy scalars become numbers)."""
    if isinstance(obj, dict):
        return {str(k): _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_safe(v) for v in obj]
    if isinstance(obj, bool) or obj is None or isinstance(obj, str):
        return obj
    if isinstance(obj, int):
        return int(obj)
    try:
        v = float(obj)
    except (TypeError, ValueError):
        return str(obj)
    return v if math.isfinite(v) else None


def _optimum(settings: Mapping[str, Any], world: Any, start: Any, goal: Any, upper: float | None):
    """``(length, status, ms)`` of the shortest path; status ``ok``, ``timeout``,
    ``unreachable`` or ``skipped``."""
    if settings["optimum"] == "none":
        return math.nan, "skipped", 0.0
    from apf_mujoco.bench.family_benchmark import visibility_shortest_path

    t0 = time.perf_counter()
    try:
        res = visibility_shortest_path(
            world, start, goal, upper=upper, time_limit=settings["optimum_time_limit_s"]
        )
    except TimeoutError:
        return math.nan, "timeout", (time.perf_counter() - t0) * 1e3
    ms = (time.perf_counter() - t0) * 1e3
    if not res.reachable:
        return math.nan, "unreachable", ms
    return float(res.length), "ok", ms


def _plan_case_record(scn: Any, case: Any, planner: str, world: Any) -> dict[str, Any]:
    """Plan mode: the planner on the static map, the path checked independently."""
    import numpy as np

    from apf_mujoco.bench.family_benchmark import judge_path
    from apf_mujoco.planning.planners import plan_case

    res = plan_case(scn, case, planner, world=world)
    rec: dict[str, Any] = {
        "success": False,
        "reason": res.reason or "failed",
        "collided": False,
        "path_length_m": None,
        "apf_length_m": float(res.apf_length),
        "plan_time_ms": float(res.plan_time_ms),
        "min_clearance_m": None,
        "wall_follows": int(res.wall_follows),
    }
    if res.success:
        start = np.asarray(case.start, dtype=np.float64)
        goal = np.asarray(case.goal, dtype=np.float64)
        ok, why, clearance = judge_path(scn, start, goal, res.path)
        rec["min_clearance_m"] = clearance
        rec["collided"] = why == "collision"
        if ok:
            rec.update(success=True, reason="", path_length_m=float(res.path_length))
        else:
            rec["reason"] = why
    return rec


def _run_case_record(scn: Any, case: Any, planner: str, seed: int) -> dict[str, Any]:
    """Run mode: the case driven in MuJoCo."""
    import numpy as np

    from apf_mujoco.planning.geometry import polyline_length
    from apf_mujoco.sim.episode import run_episode

    ep = run_episode(scn, case, planner, seed=seed)
    planned = np.asarray(ep.planned_path, dtype=np.float64).reshape(-1, 2)
    return {
        "success": bool(ep.success),
        "reason": ep.reason,
        "collided": bool(ep.collided),
        "contacts": [list(c) for c in ep.contacts],
        "path_length_m": float(ep.path_length) if ep.success else None,
        "driven_length_m": float(ep.path_length),
        "planned_length_m": float(polyline_length(planned)) if len(planned) > 1 else 0.0,
        "plan_time_ms": float(ep.plan_time_ms),
        "control_steps": int(ep.n_control_steps),
        "sim_time_s": float(ep.sim_time_s),
        "min_clearance_m": _finite(ep.min_clearance),
        "final_distance_m": _finite(ep.final_distance),
        "n_plans": int(ep.n_plans),
        "replan_ms_median": (
            float(statistics.median(ep.replan_times_ms)) if ep.replan_times_ms else None
        ),
        "wall_rules": list(ep.wall_rules),
        "goal_winding_deg": float(ep.goal_winding_deg),
        "stood_still_s": _stood_still_s(ep),
    }


#: ``stood_still_s``: the robot stands while it stays within this (m) of where it
#: ended (the replanner's own radius of a stall).
STANDING_RADIUS = Tuning().stalled_radius


def _stood_still_s(ep: Any) -> float:
    """How long (simulated s) the robot had stayed within :data:`STANDING_RADIUS` of
    where the episode ended (a run that ends at the time limit standing still shows)."""
    import numpy as np

    path = np.asarray(ep.path, dtype=np.float64).reshape(-1, 2)
    if len(path) < 2 or ep.n_control_steps < 1:
        return 0.0
    away = np.flatnonzero(np.hypot(*(path - path[-1]).T) > STANDING_RADIUS)
    steps = len(path) - 1 - (int(away[-1]) + 1 if len(away) else 0)
    return float(steps * ep.sim_time_s / ep.n_control_steps)


def run_world(key: WorldKey | Sequence[Any], settings: Mapping[str, Any]) -> dict[str, Any]:
    """One world of a sweep: generate it, plan or drive each case, return its row.

    ``key`` is a :class:`WorldKey` (or its fields), ``settings`` those of
    :meth:`SweepConfig.settings`. The row is a function of both only (but for
    :data:`TIMING_KEYS`). A world that cannot be generated, or a case the
    planner refuses, is recorded with an ``error`` message rather than raised.
    """
    import numpy as np

    from apf_mujoco.bench.families import family_scenario
    from apf_mujoco.planning.world import MERGES, WorldView

    key = WorldKey(*key)
    t0 = time.perf_counter()
    row: dict[str, Any] = {
        "sweep_format": SWEEP_FORMAT,
        **key._asdict(),
        "settings": dict(settings),
        "version": __version__,
        "host": socket.gethostname(),
        "world": None,
        "obstacles": None,
        "cases": [],
    }
    try:
        scn = family_scenario(
            key.family,
            size=key.size,
            seed=key.seed,
            n_cases=int(settings["cases"]),
            robot_radius=float(settings["robot_radius"]),
            knowledge=key.knowledge,
            movers=int(settings.get("movers", 0)),
        )
    except ValueError as err:  # GenerationError: no such world within max_tries
        row["error"] = f"{type(err).__name__}: {err}"
        row["wall_time_s"] = time.perf_counter() - t0
        return row
    row["generation_ms"] = (time.perf_counter() - t0) * 1e3
    tuning = dataclasses.replace(
        scn.tuning,
        rules=settings["rules"],
        without=scn.tuning.without | frozenset(settings["without"]),
    )
    scn = dataclasses.replace(scn, tuning=tuning)
    row["world"] = scn.name
    row["obstacles"] = len(scn.obstacles)
    # the static map, for plans and the optimum; its free-space polygons (both ways
    # of merging them: the rule sets' reachability checks and the optimum's) untimed
    world = WorldView.from_shapes(scn.world_size, scn.robot.radius, scn.obstacles)
    for merge in MERGES:
        world.free_space(0.0, merge=merge)
    time_limit = settings.get("time_limit_s")
    for case in scn.cases:
        if time_limit is not None:
            case = dataclasses.replace(case, time_limit=float(time_limit))
        start = np.asarray(case.start, dtype=np.float64)
        goal = np.asarray(case.goal, dtype=np.float64)
        rec: dict[str, Any] = {
            "case": case.name,
            "start": start.tolist(),
            "goal": goal.tolist(),
            "straight_m": float(np.hypot(*(goal - start))),
        }
        try:
            if key.mode == "plan":
                rec.update(_plan_case_record(scn, case, key.planner, world))
            else:
                seed = _seed(key.family, key.size, key.seed, case.name)
                rec.update(_run_case_record(scn, case, key.planner, seed))
        except ValueError as err:  # PlannerError: a case the planner refuses
            rec.update(success=False, reason="error", error=f"{type(err).__name__}: {err}")
        # a planned path that passed the independent check bounds the optimum (plan mode);
        # a driven one ends within goal_tol of the goal, so bounds nothing
        upper = rec.get("path_length_m") if key.mode == "plan" else None
        opt, status, opt_ms = _optimum(settings, world, start, goal, upper)
        length = rec.get("path_length_m")
        rec["optimal_m"] = opt
        rec["optimum_status"] = status
        rec["optimum_ms"] = opt_ms
        rec["ratio"] = (
            length / opt if length is not None and math.isfinite(opt) and opt > 0 else None
        )
        row["cases"].append(rec)
    row["wall_time_s"] = time.perf_counter() - t0
    return _json_safe(row)


def comparable(row: Mapping[str, Any]) -> dict[str, Any]:
    """``row`` without :data:`TIMING_KEYS` (at every level): what must not depend
    on the executor, the machine or its load."""

    def strip(obj: Any) -> Any:
        if isinstance(obj, Mapping):
            return {k: strip(v) for k, v in obj.items() if k not in TIMING_KEYS}
        if isinstance(obj, list):
            return [strip(v) for v in obj]
        return obj

    return strip(row)


# ------------------------------------------------------------------------- executors


def _worker_init() -> None:
    """A pool worker ignores Ctrl-C (the parent stops the pool)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


Job = tuple[WorldKey, Mapping[str, Any]]


class InProcess:
    """Runs the worlds one after the other in this process."""

    name = "in-process"

    def results(self, jobs: Iterable[Job]) -> Iterator[dict[str, Any]]:
        """The row of every job, as each finishes."""
        for key, settings in jobs:
            yield run_world(key, settings)

    def close(self, *, abort: bool = False) -> None:
        """Nothing to clean up."""


class LocalPool:
    """A local process pool of ``jobs`` workers (spawned, so no thread is forked);
    at most ``2 * jobs`` worlds are handed out at a time."""

    def __init__(self, jobs: int) -> None:
        self.name = f"local pool of {jobs}"
        self.window = 2 * jobs
        ctx = multiprocessing.get_context("spawn")
        self.pool = ProcessPoolExecutor(max_workers=jobs, mp_context=ctx, initializer=_worker_init)
        self.pending: set[Future] = set()

    def results(self, jobs: Iterable[Job]) -> Iterator[dict[str, Any]]:
        """The row of every job, as each finishes (in the order they finish)."""
        it = iter(jobs)

        def fill() -> None:
            for key, settings in it:
                with no_sigint_in_workers():
                    self.pending.add(self.pool.submit(run_world, key, settings))
                if len(self.pending) >= self.window:
                    return

        fill()
        while self.pending:
            done, _ = wait(self.pending, return_when=FIRST_COMPLETED)
            for fut in done:
                self.pending.discard(fut)
                yield fut.result()
            fill()

    def close(self, *, abort: bool = False) -> None:
        """Shut the pool down; ``abort``: cancel what waits and end the workers now."""
        if not abort:
            self.pool.shutdown()
            return
        # The pool's processes are private, but Python < 3.14 has no public way to end them.
        workers = list((getattr(self.pool, "_processes", None) or {}).values())
        self.pool.shutdown(wait=False, cancel_futures=True)
        for process in workers:
            process.terminate()
        for process in workers:
            process.join(timeout=5)
        self.pool.shutdown(wait=True)  # the manager thread sees its workers gone and ends


class RayCluster:
    """Sends the worlds to Ray: ``address`` ``"auto"`` (the cluster this machine
    belongs to), ``"local"`` (a private instance of ``jobs`` CPUs, ended on
    :meth:`close`) or a cluster address (``ray://head:10001``, ``head:6379``).
    When Ray is already initialised in this process (``ray.init`` by the
    caller), that connection is used and left open. At most twice the
    cluster's CPUs worlds are in flight."""

    def __init__(self, address: str, jobs: int) -> None:
        from apf_mujoco.extras import require

        ray = require("ray", "cluster", "--ray")
        self.ray = ray
        self.owned = False
        if not ray.is_initialized():
            self._connect(address, jobs)
            self.owned = True
        cpus = int(ray.cluster_resources().get("CPU", 1) or 1)
        self.name = f"Ray ({cpus} CPUs)"
        self.window = max(2, 2 * cpus)
        self.task = ray.remote(num_cpus=1)(run_world)
        self.pending: dict[Any, WorldKey] = {}

    def _connect(self, address: str, jobs: int) -> None:
        kw: dict[str, Any] = {"logging_level": logging.WARNING, "include_dashboard": False}
        if address == "local":  # always a new private instance, never a running cluster
            kw.update(address="local", num_cpus=jobs)
        else:
            if address != "auto":
                _probe(address)  # ray.init retries an unreachable address for minutes
            kw["address"] = address
        saved = {s: signal.getsignal(s) for s in SIGNALS}
        try:
            self.ray.init(**kw)
        except Exception as err:  # ConnectionError, ValueError, RuntimeError, grpc errors
            text = " ".join(str(err).split()) or type(err).__name__
            raise SweepError("--ray", f"cannot start or reach Ray at {address!r}: {text}") from None
        finally:
            for s, h in saved.items():  # ray.init sets a SIGTERM handler of its own
                signal.signal(s, h if h is not None else signal.SIG_DFL)

    def results(self, jobs: Iterable[Job]) -> Iterator[dict[str, Any]]:
        """The row of every job, as each finishes (in the order they finish)."""
        ray = self.ray
        it = iter(jobs)

        def fill() -> None:
            for key, settings in it:
                self.pending[self.task.remote(tuple(key), dict(settings))] = key
                if len(self.pending) >= self.window:
                    return

        fill()
        while self.pending:
            ready, _ = ray.wait(list(self.pending), num_returns=1)
            for ref in ready:
                self.pending.pop(ref)
                yield ray.get(ref)
            fill()

    def close(self, *, abort: bool = False) -> None:
        """Cancel what is in flight (``abort``); disconnect when this object connected."""
        ray = self.ray
        if abort:
            for ref in list(self.pending):
                with contextlib.suppress(Exception):
                    ray.cancel(ref, force=True)
        self.pending.clear()
        if self.owned:
            ray.shutdown()


#: Seconds to wait for a Ray head to accept a connection before giving up.
PROBE_TIMEOUT_S = 10.0


def _probe(address: str) -> None:
    """:class:`SweepError` unless something accepts connections at ``address``
    (``HOST:PORT`` or ``ray://HOST:PORT``) within :data:`PROBE_TIMEOUT_S`."""
    hostport = address.removeprefix("ray://")
    host, sep, port_text = hostport.rpartition(":")
    try:
        port = int(port_text)
        if not sep or not host or not 0 < port < 65536:
            raise ValueError
    except ValueError:
        raise SweepError(
            "--ray", f"expected auto, local, HOST:PORT or ray://HOST:PORT, got {address!r}"
        ) from None
    try:
        with socket.create_connection((host.strip("[]"), port), timeout=PROBE_TIMEOUT_S):
            pass
    except OSError as err:
        why = err.strerror or str(err) or type(err).__name__
        raise SweepError("--ray", f"cannot reach a Ray head at {address!r}: {why}") from None


def make_executor(jobs: int = 1, ray: str | None = None) -> InProcess | LocalPool | RayCluster:
    """Ray at ``ray`` when given, else a local pool of ``jobs`` workers (1: this process)."""
    if ray is not None:
        return RayCluster(ray, jobs)
    if jobs <= 1:
        return InProcess()
    return LocalPool(jobs)


# --------------------------------------------------------------------- the output file


def _record_problem(row: Any) -> str | None:
    """Why ``row`` is no sweep row (None when it is one)."""
    if not isinstance(row, dict):
        return "not a JSON object"
    if "sweep_format" not in row:
        return "no 'sweep_format'"
    if row["sweep_format"] != SWEEP_FORMAT:
        return f"sweep_format {row['sweep_format']!r}, this version writes {SWEEP_FORMAT}"
    try:
        key_of(row)
    except (KeyError, TypeError, ValueError):
        return "no world key (mode, family, size, seed, planner, knowledge)"
    if not isinstance(row.get("settings"), dict) or not isinstance(row.get("cases"), list):
        return "no 'settings' or 'cases'"
    return None


@dataclass
class _Contents:
    rows: dict[WorldKey, dict[str, Any]]
    complete_bytes: int  # offset just past the last complete line
    tail_bytes: int  # bytes of an incomplete last line
    duplicates: int


def _parse(stream: Any, shown: str, option: str) -> _Contents:
    """Rows of an open binary sweep file: complete lines only, first row per key."""
    rows: dict[WorldKey, dict[str, Any]] = {}
    offset = 0
    duplicates = 0
    for n, line in enumerate(stream, start=1):
        if not line.endswith(b"\n"):  # a write cut short: the last line only
            return _Contents(rows, offset, len(line), duplicates)
        offset += len(line)
        if not line.strip():
            continue
        try:
            row = json.loads(line)
        except (ValueError, RecursionError):
            why = "not JSON"
        else:
            why = _record_problem(row)
        if why is not None:
            raise SweepError(
                option,
                f"{shown!r} line {n} is not a sweep row ({why}); give a new file or "
                "one that apf-mujoco sweep wrote",
            )
        key = key_of(row)
        if key in rows:
            duplicates += 1
            continue
        rows[key] = row
    return _Contents(rows, offset, 0, duplicates)


def _check_settings(
    rows: Iterable[Mapping[str, Any]], mode: str, settings: Mapping[str, Any], what: str
) -> None:
    """:class:`SweepError` (``--out``) when a row of ``mode`` has other settings."""
    for row in rows:
        if row["mode"] != mode or row["settings"] == settings:
            continue
        old = row["settings"]
        names = sorted(set(old) | set(settings))
        diff = next(k for k in names if old.get(k) != settings.get(k))
        raise SweepError(
            "--out",
            f"{what} holds {mode}-mode rows written with {diff}={old.get(diff)!r} "
            f"({key_of(row).label()}); this sweep has {diff}={settings.get(diff)!r}; "
            "mixed, their rows would not compare: give another --out, or the same "
            "settings to resume",
        )


class SweepFile:
    """The output of a sweep, open for appending one line per finished world.

    Opening locks the file (another sweep writing it is refused), reads the
    rows already there and drops an incomplete last line. :meth:`append`
    writes one complete line, flushed and fsynced; a signal arriving meanwhile
    waits until the line is written (:func:`~apf_mujoco.output.signals_deferred`),
    and a failed write (a full disk) is cut back off the file.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        shown = str(path)
        self.existed = self.path.exists()
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.stream = open(self.path, "a+b")  # noqa: SIM115 (kept open: appended to)
        except OSError as err:
            raise SweepError("--out", f"{shown!r}: cannot open: {err.strerror or err}") from None
        try:
            self._lock(shown)
            self.stream.seek(0)
            try:
                contents = _parse(self.stream, shown, "--out")
            except OSError as err:
                raise SweepError(
                    "--out", f"{shown!r}: cannot read: {err.strerror or err}"
                ) from None
            self.rows = contents.rows
            self.duplicates = contents.duplicates
            self.dropped_tail = contents.tail_bytes
            self.size = contents.complete_bytes
            if contents.tail_bytes:
                self._cut(self.size)
            if not self.existed:
                _fsync_folder(self.path)
        except BaseException:
            self.close()
            raise
        self.written = 0

    def _lock(self, shown: str) -> None:
        try:
            import fcntl
        except ImportError:  # not POSIX: no lock
            return
        try:
            fcntl.flock(self.stream.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise SweepError(
                "--out", f"{shown!r} is being written by another sweep (it is locked)"
            ) from None
        except OSError:
            return  # a file system without locks

    def _cut(self, size: int) -> None:
        try:
            self.stream.truncate(size)
            self.stream.flush()
            os.fsync(self.stream.fileno())
        except OSError as err:
            raise WriteError("--out", self.path, err.strerror or str(err)) from None

    def append(self, row: Mapping[str, Any]) -> None:
        """Write ``row`` as one line (flushed and fsynced)."""
        line = (json.dumps(_json_safe(row), separators=(",", ":"), allow_nan=False) + "\n").encode()
        with signals_deferred():
            try:
                self.stream.write(line)
                self.stream.flush()
                os.fsync(self.stream.fileno())
            except OSError as err:
                with contextlib.suppress(OSError):
                    self.stream.truncate(self.size)
                raise WriteError("--out", self.path, err.strerror or str(err)) from None
            self.size += len(line)
            self.written += 1
        self.rows[key_of(row)] = dict(row)

    def close(self) -> None:
        """Close (and unlock) the file; a file this sweep made but never wrote is removed."""
        stream = getattr(self, "stream", None)
        if stream is None or stream.closed:
            return
        empty = not self.existed and getattr(self, "size", 0) == 0
        stream.close()
        if empty:
            with contextlib.suppress(OSError):
                self.path.unlink()


def _fsync_folder(path: Path) -> None:
    """Make a new file's name durable (its folder's entry), where the OS allows."""
    with contextlib.suppress(OSError, AttributeError):
        fd = os.open(path.parent if str(path.parent) else ".", os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def read_rows(
    paths: Sequence[str | os.PathLike[str]], option: str = "FILE"
) -> tuple[list[dict[str, Any]], list[str]]:
    """The rows of sweep files (for summaries), and notes on what was left out.

    Complete lines only (an incomplete last line is noted, not an error);
    the first row of each key wins (later ones are counted in the notes).
    Rows of one mode with different settings are a :class:`SweepError`.
    """
    rows: dict[WorldKey, dict[str, Any]] = {}
    notes: list[str] = []
    duplicates = 0
    for p in paths:
        shown = str(p)
        try:
            with open(p, "rb") as stream:
                contents = _parse(stream, shown, option)
        except OSError as err:
            raise SweepError(option, f"{shown!r}: cannot read: {err.strerror or err}") from None
        if contents.tail_bytes:
            notes.append(f"{shown}: an incomplete last line ({contents.tail_bytes} bytes) left out")
        duplicates += contents.duplicates
        for key, row in contents.rows.items():
            if key in rows:
                duplicates += 1
                continue
            rows[key] = row
    by_mode: dict[str, Mapping[str, Any]] = {}
    for row in rows.values():
        first = by_mode.setdefault(row["mode"], row["settings"])
        if row["settings"] != first:
            _check_settings([row], row["mode"], first, "the files")
    if duplicates:
        notes.append(f"{duplicates} repeated world(s) left out (the first row of each kept)")
    return list(rows.values()), notes


# ---------------------------------------------------------------------------- the run


@dataclass
class SweepReport:
    """What :func:`run_sweep` did: ``rows`` are the shard's rows (found and new),
    in grid order; ``done`` of them were run now, ``skipped`` found in the file."""

    out: Path
    executor: str
    total: int
    skipped: int
    done: int
    wall_time_s: float
    rows: list[dict[str, Any]] = field(default_factory=list)
    dropped_tail: int = 0
    duplicates: int = 0

    @property
    def worlds_per_s(self) -> float:
        """Worlds run per second of wall time (NaN when none ran)."""
        return self.done / self.wall_time_s if self.done and self.wall_time_s > 0 else math.nan


Progress = Callable[[int, int, Mapping[str, Any]], None]


def check_output(out: str | os.PathLike[str]) -> Path:
    """``out`` is a ``.jsonl`` path that can be written: :class:`SweepError` otherwise."""
    try:
        output_format(out, OUT_FORMATS, "--out")
        check_writable(out, "--out")
    except OutputError as err:
        raise SweepError("--out", str(err).removeprefix("--out ")) from None
    return Path(out)


def run_sweep(
    config: SweepConfig,
    out: str | os.PathLike[str],
    *,
    jobs: int = 1,
    ray: str | None = None,
    progress: Progress | None = None,
    executor: InProcess | LocalPool | RayCluster | None = None,
) -> SweepReport:
    """Run the worlds of ``config`` not yet in ``out``, appending a line per world.

    ``jobs``: local worker processes (1: this process); ``ray``: send the worlds
    to Ray instead (see :class:`RayCluster`); or an ``executor`` made by the
    caller (left open). ``progress(done, todo, row)`` is called after each line
    is written. Everything is checked before any world runs: the options
    (:class:`SweepConfig`), the output (a ``.jsonl`` file that can be written,
    not locked, holding only sweep rows, those of this mode with these
    settings; :class:`SweepError` naming ``--out``). An interruption
    (``KeyboardInterrupt``, :class:`~apf_mujoco.output.Interrupted`) ends the
    workers and leaves only complete lines in ``out``.
    """
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise SweepError("--jobs", f"expected a whole number >= 1, got {jobs!r}")
    check_output(out)
    settings = config.settings()
    t0 = time.perf_counter()
    sink = SweepFile(out)
    own = executor is None
    ex = None
    failed = True
    try:
        _check_settings(sink.rows.values(), config.mode, settings, repr(str(out)))
        keys = config.worlds()
        todo = [k for k in keys if k not in sink.rows]
        if todo:
            ex = make_executor(jobs, ray) if own else executor
            for row in ex.results((k, settings) for k in todo):
                if row.get("version") != __version__:
                    raise SweepError(
                        "--ray" if ray else "--jobs",
                        f"a worker on {row.get('host')!r} runs apf-mujoco {row.get('version')}, "
                        f"this sweep {__version__}: install the same version everywhere",
                    )
                sink.append(row)
                if progress is not None:
                    progress(sink.written, len(todo), row)
        failed = False
    finally:
        if own and ex is not None:
            ex.close(abort=failed)
        sink.close()
    return SweepReport(
        out=Path(out),
        executor=ex.name if ex is not None else "none needed",
        total=len(keys),
        skipped=len(keys) - len(todo),
        done=len(todo),
        wall_time_s=time.perf_counter() - t0,
        rows=[sink.rows[k] for k in keys],
        dropped_tail=sink.dropped_tail,
        duplicates=sink.duplicates,
    )


# ---------------------------------------------------------------------------- summary


def _median(xs: Sequence[float]) -> float:
    return float(statistics.median(xs)) if xs else math.nan


def _group_order(row: Mapping[str, Any]) -> tuple:
    def index(seq: Sequence[str], v: str) -> int:
        return seq.index(v) if v in seq else len(seq)

    return (
        index(MODES, row["mode"]),
        index(FAMILIES, row["family"]),
        float(row["size"]),
        index(PLANNERS, row["planner"]),
        row["planner"],
        index(KNOWLEDGE_LEVELS, row["knowledge"]),
    )


def summarize(rows: Iterable[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """One summary per (mode, family, size, planner, knowledge), in canonical order.

    Counts worlds, errors, cases and successes; ``ratio_*`` are over the
    successful cases with an optimum (``ratios`` of them); times are medians
    over every case; ``run`` mode adds collisions, simulated time, control
    steps, the least clearance and the median replan time.
    """
    groups: dict[tuple, list[Mapping[str, Any]]] = {}
    for row in sorted(rows, key=_group_order):
        g = (row["mode"], row["family"], float(row["size"]), row["planner"], row["knowledge"])
        groups.setdefault(g, []).append(row)
    out = []
    for (mode, family, size, planner, knowledge), members in groups.items():
        cases = [c for r in members for c in r["cases"]]
        ok = [c for c in cases if c.get("success")]
        ratios = [c["ratio"] for c in ok if c.get("ratio") is not None]
        times = [c["plan_time_ms"] for c in cases if c.get("plan_time_ms") is not None]
        summary: dict[str, Any] = {
            "mode": mode,
            "family": family,
            "size": size,
            "planner": planner,
            "knowledge": knowledge,
            "worlds": len(members),
            "errors": sum(1 for r in members if r.get("error")),
            "cases": len(cases),
            "successes": len(ok),
            "collisions": sum(1 for c in cases if c.get("collided")),
            "no_optimum": sum(1 for c in cases if c.get("optimum_status") != "ok"),
            "ratios": len(ratios),
            "ratio_mean": statistics.fmean(ratios) if ratios else math.nan,
            "ratio_max": max(ratios) if ratios else math.nan,
            "plan_ms_median": _median(times),
        }
        if mode == "run":
            clear = [c["min_clearance_m"] for c in cases if c.get("min_clearance_m") is not None]
            replan = [c["replan_ms_median"] for c in cases if c.get("replan_ms_median") is not None]
            summary.update(
                sim_s_median=_median([c["sim_time_s"] for c in ok]),
                steps_median=_median([c["control_steps"] for c in ok]),
                min_clearance_m=min(clear) if clear else math.nan,
                replan_ms_median=_median(replan),
            )
        out.append(summary)
    return out


def _f(v: Any, spec: str) -> str:
    return "-" if v is None or not math.isfinite(v) else format(v, spec)


def _success(s: Mapping[str, Any]) -> str:
    share = 100.0 * s["successes"] / s["cases"] if s["cases"] else math.nan
    return f"{s['successes']}/{s['cases']} ({_f(share, '.0f')} %)"


def _ratio(s: Mapping[str, Any]) -> str:
    note = "" if s["ratios"] == s["successes"] else f" ({s['ratios']} with optimum)"
    return _f(s["ratio_mean"], ".3f") + note


def summary_markdown(
    rows: Iterable[Mapping[str, Any]], notes: Sequence[str] = (), *, title: str | None = None
) -> str:
    """Markdown tables of :func:`summarize` (one per mode), then notes: the settings,
    worlds that could not be generated, cases without an optimum."""
    rows = list(rows)
    summary = summarize(rows)
    lines: list[str] = [f"## {title}", ""] if title else []
    if not summary:
        return "\n".join([*lines, "No sweep rows.", *notes]) + "\n"
    plan = [s for s in summary if s["mode"] == "plan"]
    run = [s for s in summary if s["mode"] == "run"]
    head = (
        "| family | size m | planner | knowledge | worlds | success | length / optimal: mean | max "
    )
    if plan:
        lines += [
            "Plan mode (geometry only):",
            "",
            head + "| plan ms (median) |",
            "|---|---:|---|---|---:|---:|---:|---:|---:|",
        ]
        for s in plan:
            lines.append(
                f"| {s['family']} | {s['size']:g} | {s['planner']} | {s['knowledge']} "
                f"| {s['worlds']} | {_success(s)} | {_ratio(s)} | {_f(s['ratio_max'], '.3f')} "
                f"| {_f(s['plan_ms_median'], '.1f')} |"
            )
        lines.append("")
    if run:
        lines += [
            "Run mode (MuJoCo):",
            "",
            head + "| collided | sim s | control steps | least clearance m "
            "| plan ms (all plans) | replan ms |",
            "|---|---:|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
        ]
        for s in run:
            lines.append(
                f"| {s['family']} | {s['size']:g} | {s['planner']} | {s['knowledge']} "
                f"| {s['worlds']} | {_success(s)} | {_ratio(s)} | {_f(s['ratio_max'], '.3f')} "
                f"| {s['collisions']} | {_f(s['sim_s_median'], '.1f')} "
                f"| {_f(s['steps_median'], '.0f')} | {_f(s['min_clearance_m'], '.3f')} "
                f"| {_f(s['plan_ms_median'], '.1f')} | {_f(s['replan_ms_median'], '.2f')} |"
            )
        lines.append("")
    lines.append(
        "Length / optimal over the successful cases with an optimum (driven length in run "
        "mode); times are medians (sim s and control steps over the successes)."
    )
    settings = {}
    for row in rows:
        settings.setdefault(row["mode"], row["settings"])
    for mode, s in settings.items():
        shown = ", ".join(f"{k}={v!r}" for k, v in s.items())
        lines.append(f"Settings ({mode}): {shown}.")
    errors = [f"{key_of(r).label()}: {r['error']}" for r in rows if r.get("error")]
    if errors:
        lines.append("Worlds not generated: " + "; ".join(errors) + ".")
    missing: dict[str, int] = {}
    for r in rows:
        for c in r["cases"]:
            if c.get("optimum_status", "ok") != "ok":
                missing[c["optimum_status"]] = missing.get(c["optimum_status"], 0) + 1
    if missing:
        lines.append(
            "Cases without an optimum (no ratio): "
            + ", ".join(f"{n} {why}" for why, n in sorted(missing.items()))
            + "."
        )
    lines += list(notes)
    return "\n".join(lines) + "\n"


def plot_summary(rows: Iterable[Mapping[str, Any]], path: str | os.PathLike[str]) -> Path:
    """Success rate and mean length / optimal per family, one bar per
    (mode, size, planner, knowledge); written atomically in the format of
    ``path``'s extension (needs the ``plot`` extra)."""
    import numpy as np

    from apf_mujoco.bench.plotting import _new_figure, _save, _start

    _start(path)
    summary = summarize(rows)
    if not summary:
        raise SweepError("--plot", "no sweep rows to draw")
    families = [f for f in FAMILIES if any(s["family"] == f for s in summary)]
    families += sorted({s["family"] for s in summary} - set(families))
    series: dict[tuple, dict[str, Mapping[str, Any]]] = {}
    for s in summary:
        label = (s["mode"], s["size"], s["planner"], s["knowledge"])
        series.setdefault(label, {})[s["family"]] = s
    fig = _new_figure(max(6.0, 1.6 * len(families) + 3.0), 7.0)
    ax_ok, ax_ratio = fig.subplots(2, 1, sharex=True)
    width = 0.8 / len(series)
    x = np.arange(len(families))
    for j, ((mode, size, planner, knowledge), per) in enumerate(series.items()):
        label = f"{planner}, {knowledge}, {size:g} m ({mode})"
        ok = [
            100.0 * per[f]["successes"] / per[f]["cases"] if f in per and per[f]["cases"] else 0.0
            for f in families
        ]
        ratio = [per[f]["ratio_mean"] if f in per else math.nan for f in families]
        pos = x - 0.4 + width * (j + 0.5)
        ax_ok.bar(pos, ok, width, label=label)
        ax_ratio.bar(pos, np.nan_to_num(ratio, nan=0.0), width, label=label)
    ax_ok.set_ylabel("success (%)")
    ax_ok.set_ylim(0, 100 + 12 * math.ceil(len(series) / 3))  # room for the legend on top
    ax_ok.set_yticks(range(0, 101, 20))
    ax_ok.legend(fontsize="small", loc="upper center", ncol=min(3, len(series)))
    ax_ratio.set_ylabel("length / optimal (mean)")
    ax_ratio.axhline(1.0, color="black", linewidth=0.8)
    lows = [s["ratio_mean"] for s in summary if math.isfinite(s["ratio_mean"])]
    if lows:
        ax_ratio.set_ylim(0.95, max(lows) * 1.05 + 0.01)
    ax_ratio.set_xticks(x, families)
    n = sum(s["worlds"] for s in summary)
    fig.suptitle(f"apf-mujoco sweep: {n} worlds")
    return _save(fig, path)


# ------------------------------------------------------------------------------- CLI

SWEEP_EPILOG = (
    "Seeds are half-open (A:B is A..B-1). Each finished world is appended to --out as "
    "one JSON line; rerunning the same command skips the worlds already there, so an "
    "interrupted sweep resumes. Exit status: 0 when every world of the grid (shard) is "
    "in --out, whatever its cases' outcome; 2 for a bad option or output (one message); "
    "128 + the signal number when interrupted (130 for Ctrl-C), the lines written kept."
)


def _seeds_arg(text: str) -> tuple[int, int]:
    try:
        return parse_seeds(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def _shard_arg(text: str) -> tuple[int, int]:
    try:
        return parse_shard(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def _number_arg(lo: float, hi: float, what: str) -> Callable[[str], float]:
    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            v = math.nan
        if not (math.isfinite(v) and lo <= v <= hi) or v <= 0:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
        return v

    return parse


def _default_jobs() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:
        return max(1, os.cpu_count() or 1)


def add_sweep_commands(sub: Any, formatter_class: type | None = None) -> None:
    """Register ``sweep`` and ``sweep-summary`` on the ``apf-mujoco`` sub-parsers ``sub``."""
    kw: dict[str, Any] = {} if formatter_class is None else {"formatter_class": formatter_class}
    sw = sub.add_parser(
        "sweep",
        help="run a resumable grid of world families x seeds x planners (plan or MuJoCo runs)",
        description="Run every world of a grid -- world families x sizes x seeds x planners x "
        "knowledge levels -- planned (geometry only) or driven in MuJoCo, locally or on Ray, "
        "one JSON line per world appended to --out.",
        epilog=SWEEP_EPILOG,
        **kw,
    )
    sw.add_argument(
        "--out", required=True, metavar="FILE.jsonl", help="JSON-lines file to append to"
    )
    sw.add_argument(
        "--mode",
        choices=MODES,
        default="plan",
        help="plan: the planner on the static map (like 'apf-mujoco plan'); run: each case "
        "driven in MuJoCo (like 'apf-mujoco run')",
    )
    sw.add_argument(
        "--families",
        nargs="+",
        choices=FAMILIES,
        metavar="FAMILY",
        help=f"world families, of {', '.join(FAMILIES)} (default: all)",
    )
    sw.add_argument(
        "--sizes",
        nargs="+",
        type=_number_arg(MIN_SIZE, MAX_SIZE, f"a world side in {MIN_SIZE:g}..{MAX_SIZE:g} m"),
        metavar="M",
        help="world sides in m (square worlds) (default: 20)",
    )
    sw.add_argument(
        "--seeds",
        type=_seeds_arg,
        default="0:3",
        metavar="A:B",
        help="world seeds A..B-1 (half-open, as Python's range; one seed: A)",
    )
    sw.add_argument(
        "--planners",
        nargs="+",
        choices=PLANNERS,
        metavar="PLANNER",
        help=f"planners, of {', '.join(PLANNERS)} (default: improved-apf-rs)",
    )
    sw.add_argument(
        "--knowledge",
        nargs="+",
        choices=KNOWLEDGE_LEVELS,
        metavar="LEVEL",
        help=f"knowledge levels of the cases, of {', '.join(KNOWLEDGE_LEVELS)}; partial and "
        "unknown need --mode run (default: known)",
    )
    sw.add_argument("--cases", type=whole_number(1, 1000), default=3, help="cases per world")
    sw.add_argument(
        "--shard",
        type=_shard_arg,
        default="0/1",
        metavar="i/N",
        help="run only shard i of N (0 <= i < N): the worlds whose key hashes to i mod N; "
        "the N shards are disjoint and together the whole grid, whatever the options' order",
    )
    sw.add_argument(
        "--jobs",
        type=whole_number(1, 4096),
        default=_default_jobs(),
        metavar="N",
        help="local worker processes (1: in this process); with --ray local, Ray's CPUs",
    )
    sw.add_argument(
        "--ray",
        metavar="ADDRESS",
        help="send the worlds to Ray instead of a local pool: 'auto' (the running cluster), "
        "a cluster address (ray://HOST:10001, HOST:6379), or 'local' (a private instance); "
        "needs the cluster extra",
    )
    sw.add_argument(
        "--optimum",
        choices=OPTIMUM_METHODS,
        default="visibility",
        help="shortest path for length / optimal: the family benchmark's visibility graph, or none",
    )
    sw.add_argument(
        "--optimum-time-limit",
        type=_number_arg(0.0, 1e6, "seconds > 0"),
        default=30.0,
        metavar="S",
        help="seconds per case for the optimum; past it the case's optimum_status is timeout",
    )
    sw.add_argument(
        "--time-limit",
        type=_number_arg(0.0, 1e6, "seconds > 0"),
        metavar="S",
        help="run mode: simulated seconds per case (default: the cases' own, 120)",
    )
    sw.add_argument("--rules", choices=RULE_SETS, help="rule set (default: the Tuning default)")
    sw.add_argument(
        "--without",
        nargs="+",
        choices=list(MECHANISMS),
        metavar="MECHANISM",
        help=f"switch mechanisms off: {', '.join(MECHANISMS)}",
    )
    sw.add_argument(
        "--movers",
        type=whole_number(0, MAX_MOVERS),
        default=0,
        metavar="N",
        help="moving cylinders per world, each crossing a case's shortest way from wall to "
        "wall (a corridor, a door); they need --mode run",
    )
    sw.add_argument("--no-progress", action="store_true", help="no progress bar")
    sw.set_defaults(func=cmd_sweep)

    su = sub.add_parser(
        "sweep-summary",
        help="summarise sweep JSON-lines files as Markdown tables (and a figure)",
        description="Summarise the rows of sweep files (shards may be given together) per "
        "mode, family, size, planner and knowledge level, as Markdown on stdout.",
        epilog="Exit status: 0 when done, 2 for a bad file or option (one message).",
        **kw,
    )
    su.add_argument("files", nargs="+", metavar="FILE.jsonl", help="sweep output(s)")
    su.add_argument("--md", metavar="PATH", help="also write the Markdown to PATH (.md)")
    su.add_argument(
        "--plot",
        metavar="PATH",
        help=f"draw success and length / optimal per family ({', '.join(PLOT_FORMATS)}; "
        "needs the plot extra)",
    )
    su.set_defaults(func=cmd_sweep_summary)


def config_from_args(args: argparse.Namespace) -> SweepConfig:
    """The :class:`SweepConfig` of parsed ``sweep`` arguments."""
    return SweepConfig(
        families=tuple(args.families or FAMILIES),
        sizes=tuple(args.sizes or (20.0,)),
        seeds=tuple(args.seeds),
        planners=tuple(args.planners or ("improved-apf-rs",)),
        knowledge=tuple(args.knowledge or ("known",)),
        mode=args.mode,
        cases=args.cases,
        optimum=args.optimum,
        optimum_time_limit=args.optimum_time_limit,
        time_limit=args.time_limit,
        rules=args.rules,
        without=tuple(args.without or ()),
        shard=tuple(args.shard),
        movers=args.movers,
    )


def _error(err: SweepError) -> int:
    print(f"error: {' '.join(str(err).split())}", file=sys.stderr)
    return 2


def cmd_sweep(args: argparse.Namespace) -> int:
    """``apf-mujoco sweep``: run the grid's missing worlds, print the summary."""
    from tqdm import tqdm

    bar = None
    state = {"written": 0}
    try:
        config = config_from_args(args)
        if args.ray is not None:
            from apf_mujoco.extras import require

            require("ray", "cluster", "--ray")
            if not args.ray.strip():
                raise SweepError("--ray", "empty address; give auto, local or HOST:PORT")
        n_keys = len(config.worlds())
        bar = tqdm(
            total=n_keys,
            desc="sweep",
            unit="world",
            disable=True if args.no_progress else None,
            leave=False,
            file=sys.stderr,
        )

        def progress(done: int, todo: int, row: Mapping[str, Any]) -> None:
            state["written"] = done
            if done == 1:
                bar.update(n_keys - todo)
            bar.set_postfix_str(key_of(row).label(), refresh=False)
            bar.update()

        report = run_sweep(config, args.out, jobs=args.jobs, ray=args.ray, progress=progress)
    except SweepError as err:
        return _error(err)
    except KeyboardInterrupt as err:  # Ctrl-C, or SIGTERM/SIGHUP (Interrupted)
        remove_temps()
        how = f" by {err.name}" if isinstance(err, Interrupted) else ""
        print(
            f"error: interrupted{how}; {args.out} keeps its complete lines "
            f"({state['written']} new world(s)); run the same command again to resume",
            file=sys.stderr,
        )
        return err.status if isinstance(err, Interrupted) else 130
    finally:
        if bar is not None:
            bar.close()
    notes = []
    if report.dropped_tail:
        notes.append(
            f"Dropped the incomplete last line ({report.dropped_tail} bytes) of {args.out} "
            "left by an interrupted write."
        )
    print(summary_markdown(report.rows, notes), end="")
    i, n = config.shard
    shard = f" (shard {i}/{n})" if n > 1 else ""
    rate = f", {report.worlds_per_s:.2f} worlds/s" if report.done else ""
    print(
        f"\nsweep{shard}: {report.total} worlds; {report.skipped} already in {args.out}, "
        f"{report.done} run in {report.wall_time_s:.1f} s ({report.executor}{rate})"
    )
    return 0


def cmd_sweep_summary(args: argparse.Namespace) -> int:
    """``apf-mujoco sweep-summary``: Markdown tables (and a figure) of sweep files."""
    try:
        outputs = [(f"--{flag}", getattr(args, flag)) for flag in ("md", "plot")]
        outputs = [(what, p) for what, p in outputs if p is not None]
        for what, p in outputs:
            if what == "--md":
                output_format(p, {".md": "markdown"}, "--md")
            else:
                output_format(p, PLOT_FORMATS, "--plot")
                from apf_mujoco.extras import require

                require("matplotlib", "plot", "--plot")
            check_writable(p, what)
        check_distinct(outputs, [("sweep file", f) for f in args.files])
        rows, notes = read_rows(args.files, "sweep-summary")
    except SweepError as err:
        return _error(err)
    text = summary_markdown(rows, notes)
    print(text, end="")
    if args.plot:
        plot_summary(rows, args.plot)
        print(f"plot written to {args.plot}")
    if args.md:
        with atomic_path(args.md, "--md") as tmp:
            tmp.write_text(text, encoding="utf-8")
        print(f"summary written to {args.md}")
    return 0
