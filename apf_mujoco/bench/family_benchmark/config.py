"""What the families benchmark runs: :class:`FamilyBenchConfig`, checked field by field.

Families, sizes and seeds pick the worlds (:func:`~apf_mujoco.bench.families.family_scenario`);
our planners run under every rule set of
:attr:`~apf_mujoco.planning.scenario.Tuning.rules` unless ``rules`` names some
(:func:`rule_sets`), the OMPL peers for ``ompl_time_limit`` seconds, and the
optimum by one of :data:`OPTIMUM_METHODS` within ``optimum_time_limit``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from apf_mujoco.bench.families import FAMILIES, MAX_SIZE, MIN_SIZE
from apf_mujoco.planning.scenario import Tuning

__all__ = ["OMPL_LABELS", "OPTIMUM_METHODS", "FamilyBenchConfig", "as_config", "rule_sets"]

#: Labels of the OMPL peers in records and tables.
OMPL_LABELS: dict[str, str] = {"RRTConnect": "RRTConnect+simplify", "RRTstar": "RRTstar+simplify"}
#: How the optimum is computed (see the module documentation).
OPTIMUM_METHODS: tuple[str, ...] = ("visibility", "exact", "none")


@dataclass(frozen=True)
class FamilyBenchConfig:
    """What :func:`~apf_mujoco.bench.family_benchmark.run_family_benchmark` runs.

    ``rules=None``: every rule set the installed :class:`Tuning` has
    (:func:`rule_sets`). ``family_options`` maps a family to options for
    :func:`~apf_mujoco.bench.families.family_scenario`."""

    families: tuple[str, ...] = FAMILIES
    sizes: tuple[float, ...] = (20.0,)
    seeds: tuple[int, ...] = (0, 1)
    cases: int = 3
    planners: tuple[str, ...] = ("improved-apf-rs",)
    rules: tuple[str, ...] | None = None
    ompl: bool = True
    ompl_planners: tuple[str, ...] = ("RRTConnect", "RRTstar")
    ompl_time_limit: float = 1.0
    optimum: str = "visibility"
    optimum_time_limit: float = 300.0
    workers: int = 1
    seed: int = 0
    #: Compile every planner's kernels (and load OMPL) before the first timed plan.
    warm_up: bool = True
    family_options: tuple[tuple[str, tuple[tuple[str, Any], ...]], ...] = ()

    def __post_init__(self) -> None:
        for name in ("families", "sizes", "seeds", "planners", "ompl_planners"):
            object.__setattr__(self, name, tuple(getattr(self, name)))
        if self.rules is not None:
            object.__setattr__(self, "rules", tuple(self.rules))
        if isinstance(self.family_options, Mapping):
            object.__setattr__(
                self,
                "family_options",
                tuple(
                    (f, tuple(sorted(dict(o).items())))
                    for f, o in sorted(self.family_options.items())
                ),
            )
        self.check()

    def check(self) -> None:
        """Raise ``ValueError`` naming the first bad field."""
        from apf_mujoco.bench.peers import PEER_PLANNERS
        from apf_mujoco.planning.planners import PLANNERS

        def bad(field: str, what: str) -> ValueError:
            return ValueError(f"{field}: {what}")

        if not self.families or any(f not in FAMILIES for f in self.families):
            raise bad("families", f"each one of {', '.join(FAMILIES)}, got {self.families!r}")
        if not self.sizes or not all(
            isinstance(s, (int, float)) and MIN_SIZE <= s <= MAX_SIZE for s in self.sizes
        ):
            raise bad("sizes", f"each in {MIN_SIZE:g}..{MAX_SIZE:g} m, got {self.sizes!r}")
        if not self.seeds or not all(isinstance(s, int) and s >= 0 for s in self.seeds):
            raise bad("seeds", f"integers >= 0, got {self.seeds!r}")
        if not (isinstance(self.cases, int) and self.cases >= 1):
            raise bad("cases", f"an integer >= 1, got {self.cases!r}")
        if any(p not in PLANNERS for p in self.planners):
            raise bad("planners", f"each one of {', '.join(PLANNERS)}, got {self.planners!r}")
        if self.rules is not None:
            known = rule_sets()
            if not self.rules or any(r not in known for r in self.rules):
                shown = ", ".join(known) if known[0] is not None else "none (no Tuning.rules)"
                raise bad("rules", f"each one of {shown}, got {self.rules!r}")
        if any(p not in PEER_PLANNERS for p in self.ompl_planners):
            raise bad("ompl_planners", f"each one of {', '.join(PEER_PLANNERS)}")
        if not (math.isfinite(self.ompl_time_limit) and self.ompl_time_limit > 0):
            raise bad("ompl_time_limit", f"a number > 0, got {self.ompl_time_limit!r}")
        if self.optimum not in OPTIMUM_METHODS:
            raise bad("optimum", f"one of {', '.join(OPTIMUM_METHODS)}, got {self.optimum!r}")
        if not (math.isfinite(self.optimum_time_limit) and self.optimum_time_limit > 0):
            raise bad("optimum_time_limit", f"a number > 0, got {self.optimum_time_limit!r}")
        if not (isinstance(self.workers, int) and self.workers >= 1):
            raise bad("workers", f"an integer >= 1, got {self.workers!r}")

    def options_of(self, family: str) -> dict[str, Any]:
        return dict(dict(self.family_options).get(family, ()))


def rule_sets() -> tuple[str | None, ...]:
    """The rule sets of ``Tuning.rules`` (``(None,)`` when Tuning has no such field)."""
    if "rules" not in {f.name for f in dataclasses.fields(Tuning)}:
        return (None,)
    from apf_mujoco.planning import scenario as scenario_module

    return tuple(getattr(scenario_module, "RULE_SETS", ("ours", "paper")))


def as_config(config: FamilyBenchConfig | Mapping[str, Any] | None) -> FamilyBenchConfig:
    """``config`` as a :class:`FamilyBenchConfig` (the default one for ``None``)."""
    if config is None:
        return FamilyBenchConfig()
    if isinstance(config, FamilyBenchConfig):
        return config
    return FamilyBenchConfig(**dict(config))
