"""The grid of a sweep: its options (:class:`SweepConfig`), checked, and the key of each world.

A world of the grid is keyed by :class:`WorldKey` (mode, family, size, seed,
planner, knowledge). Seeds are half-open ranges, as Python's ``range``
(:func:`parse_seeds`); ``--shard i/N`` (:func:`parse_shard`) keeps the worlds
whose key hashes to i modulo N (:meth:`WorldKey.shard`, a CRC-32 of the key's
fields), so a world's shard depends on nothing but its key and N. A bad
option is a :class:`SweepError` naming it; so is a grid of more than
:data:`MAX_WORLDS` worlds (counted, not built). A shard's worlds are picked
from the grid as it is enumerated, so the whole grid is never held.

The user's own scenario files (``scenarios``, ``--scenarios FILE ...``) join the
grid as families ``file:<name>`` of one world each
(:mod:`~apf_mujoco.bench.sweep.scenario_files`): x planners x knowledge levels,
not x sizes x seeds (their keys have the world's larger side and seed 0). They
are loaded and validated when the :class:`SweepConfig` is made, and come first
in the grid's order.
"""

from __future__ import annotations

import functools
import math
import os
import zlib
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

from apf_mujoco.bench.families import FAMILIES, MAX_SIZE, MIN_SIZE
from apf_mujoco.bench.sweep.scenario_files import (
    ScenarioFile,
    ScenarioFileError,
    is_file_family,
    load_scenario_files,
)
from apf_mujoco.planning.mechanisms import MECHANISMS
from apf_mujoco.planning.planners import PLANNERS
from apf_mujoco.planning.replanning import REPLANNERS
from apf_mujoco.planning.scenario import KNOWLEDGE_LEVELS, RULE_SETS, Tuning

#: ``plan``: geometry only; ``run``: MuJoCo episodes.
MODES: tuple[str, ...] = ("plan", "run")
#: How the optimum is found: the family benchmark's visibility graph, or not at all.
OPTIMUM_METHODS: tuple[str, ...] = ("visibility", "none")
#: Robot radius of the generated worlds (m), the families' default.
ROBOT_RADIUS = 0.2
#: Most seeds in one sweep, most shards.
MAX_SEEDS = 100_000
MAX_SHARDS = 1_000_000
#: Most worlds in the whole grid of one sweep (all shards): counted from the
#: options before any world key is made; a shard's keys are made alone.
MAX_WORLDS = 5_000_000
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
        return zlib.crc32(text.encode()) % n  # as _shard_keys computes it, in parts

    def label(self) -> str:
        """``maze 20 m seed 3 improved-apf-rs known (plan)``; a scenario file's world
        ``file:maze improved-apf-rs known (plan)``."""
        if is_file_family(self.family):
            return f"{self.family} {self.planner} {self.knowledge} ({self.mode})"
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
    ``scenarios`` are scenario files, each a family ``file:<name>`` of one world
    (loaded and validated here; ``families`` may then be empty).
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
    #: Scenario files (paths, or packaged examples' names), each a family ``file:<name>``.
    scenarios: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        for name in ("families", "planners", "knowledge", "without"):
            value = getattr(self, name)
            set_(self, name, _unique((value,) if isinstance(value, str) else value))
        paths = (self.scenarios,) if isinstance(self.scenarios, (str, bytes)) else self.scenarios
        try:
            set_(self, "scenarios", _unique(os.fsdecode(p) for p in paths))
        except TypeError:
            raise SweepError("--scenarios", f"expected file names, got {paths!r}") from None
        try:
            set_(self, "sizes", _unique(float(s) for s in self.sizes))
        except (TypeError, ValueError):
            raise SweepError("--sizes", f"expected numbers, got {self.sizes!r}") from None
        set_(self, "seeds", tuple(self.seeds))
        set_(self, "shard", tuple(self.shard))
        self.check()
        self._check_movers()
        try:
            files = load_scenario_files(self.scenarios)
        except ScenarioFileError as err:
            raise SweepError("--scenarios", str(err)) from None
        set_(self, "_files", files)
        set_(self, "_by_family", {f.family: f for f in files})

    @property
    def files(self) -> tuple[ScenarioFile, ...]:
        """The scenario files, loaded, in the order given."""
        return self._files  # type: ignore[attr-defined]

    def source_of(self, key: WorldKey) -> ScenarioFile | None:
        """The scenario file of ``key``'s world (None for a generated family's)."""
        return self._by_family.get(key.family)  # type: ignore[attr-defined]

    def check(self) -> None:
        """Raise :class:`SweepError` naming the first bad option."""

        def each(option: str, values: Sequence[Any], known: Sequence[Any]) -> None:
            bad = [v for v in values if v not in known]
            if not values or bad:
                what = f"unknown {bad[0]!r}" if bad else "none given"
                raise SweepError(option, f"{what}; choose from {', '.join(map(str, known))}")

        if self.families or not self.scenarios:
            each("--families", self.families, FAMILIES)
        each("--planners", self.planners, PLANNERS)
        each("--knowledge", self.knowledge, KNOWLEDGE_LEVELS)
        if self.mode not in MODES:
            raise SweepError("--mode", f"unknown {self.mode!r}; choose from {', '.join(MODES)}")
        if self.mode == "run":  # MuJoCo refuses an unknown MUJOCO_GL on import
            from apf_mujoco.sim import mujoco_gl_problem

            problem = mujoco_gl_problem()
            if problem:
                raise SweepError("--mode run", problem)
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
        self._check_grid_size()
        if self.mode == "run" and set(self.knowledge) - {"known"}:
            one_shot = [p for p in self.planners if p not in REPLANNERS]
            if one_shot:
                raise SweepError(
                    "--planners",
                    f"{one_shot[0]!r} cannot replan every step, which knowledge "
                    f"{', '.join(k for k in self.knowledge if k != 'known')} needs in run "
                    f"mode; replanning planners: {', '.join(REPLANNERS)}",
                )

    def grid_size(self) -> int:
        """The worlds of the whole grid (all shards), counted without making them (nor
        loading the scenario files)."""
        a, b = self.seeds
        per_world = len(self.planners) * len(self.knowledge)
        return (b - a) * len(self.families) * len(self.sizes) * per_world + len(
            self.scenarios
        ) * per_world

    def _check_grid_size(self) -> None:
        n = self.grid_size()
        if n > MAX_WORLDS:
            a, b = self.seeds
            raise SweepError(
                "--seeds",
                f"the grid has {n} worlds ({b - a} seeds x {len(self.families)} families x "
                f"{len(self.sizes)} sizes x {len(self.planners)} planners x "
                f"{len(self.knowledge)} knowledge levels), more than the {MAX_WORLDS} of one "
                "sweep; split it into sweeps of fewer seeds (consecutive --seeds ranges never "
                "overlap) or fewer sizes or planners",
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

    def _order(self) -> tuple[list[str], list[float], list[str], list[str]]:
        """Families, sizes, planners and knowledge levels in their canonical order."""
        return (
            [f for f in FAMILIES if f in self.families],
            sorted(self.sizes),
            [p for p in PLANNERS if p in self.planners],
            [k for k in KNOWLEDGE_LEVELS if k in self.knowledge],
        )

    def _file_keys(self) -> Iterator[WorldKey]:
        """The worlds of the scenario files: each file x planners x knowledge levels."""
        _, _, planners, knowledge = self._order()
        for f in self.files:
            for p in planners:
                for k in knowledge:
                    yield WorldKey(self.mode, f.family, f.size, 0, p, k)

    def _keys(self) -> Iterator[WorldKey]:
        """Every world of the whole grid, made one by one in :meth:`grid` order."""
        yield from self._file_keys()
        families, sizes, planners, knowledge = self._order()
        for seed in range(*self.seeds):
            for f in families:
                for s in sizes:
                    for p in planners:
                        for k in knowledge:
                            yield WorldKey(self.mode, f, s, seed, p, k)

    def grid(self) -> list[WorldKey]:
        """Every world of the whole grid (all shards), in the order they are run: the
        scenario files' (in the order given), then by seed, then family, size, planner
        and knowledge (each in its canonical order), so an interrupted sweep has every
        family of its first seeds."""
        return list(self._keys())

    def worlds(self) -> list[WorldKey]:
        """The worlds of this shard (:meth:`WorldKey.shard`), in :meth:`grid` order;
        picked while the grid is enumerated, so only the shard is ever held."""
        return list(self._shard_keys)

    @functools.cached_property
    def _shard_keys(self) -> tuple[WorldKey, ...]:
        """This shard's worlds, made once (each world's shard found without its key)."""
        i, n = self.shard
        if n == 1:
            return tuple(self._keys())
        out = [k for k in self._file_keys() if k.shard(n) == i]
        families, sizes, planners, knowledge = self._order()
        # WorldKey.shard's CRC-32, in parts: the text up to the seed once per family and
        # size, the rest once per planner and knowledge level (crc32 is incremental)
        heads = [
            (f, s, zlib.crc32(f"{self.mode}|{f}|{s!r}|".encode())) for f in families for s in sizes
        ]
        tails = [(p, k, f"|{p}|{k}".encode()) for p in planners for k in knowledge]
        for seed in range(*self.seeds):
            digits = str(seed).encode()
            for f, s, head in heads:
                crc = zlib.crc32(digits, head)
                for p, k, tail in tails:
                    if zlib.crc32(tail, crc) % n == i:
                        out.append(WorldKey(self.mode, f, s, seed, p, k))
        return tuple(out)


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
