"""What one reproduction runs: the scenarios, the cases and how often each is timed.

:func:`run_config` gives the full run and the fast smoke run (cases c1-c3, one
moving target, three values per parameter of Figs. 22-24, three repeats, a
short RRT* budget); both read the ``paper_like`` and ``dynamic`` scenarios,
packaged in :mod:`apf_mujoco.scenarios` or from another folder
(:func:`scenario_file`).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

from apf_mujoco import scenarios
from apf_mujoco.planning.scenario import Scenario, ScenarioError, load_scenario

__all__ = [
    "MIN_EQUAL_TIME_MS",
    "MOVING_SCENARIO",
    "STATIC_SCENARIO",
    "RunConfig",
    "cached_scenario",
    "run_config",
    "scenario_file",
]

#: The scenarios reproduced (static cases; moving targets), by name: the packaged
#: ones (:mod:`apf_mujoco.scenarios`) unless a folder is given (``--scenarios DIR``).
STATIC_SCENARIO = "paper_like"
MOVING_SCENARIO = "dynamic"
#: RRT* "at equal time" gets our RS plan time, but never less than this (ms).
MIN_EQUAL_TIME_MS = 1.0
#: The full run and the fast smoke run (< 60 s on 2 cores), field by field:
#: ``(full, fast)``. Cases of ``None``: all (the moving cases: every case of
#: ``dynamic.yaml`` with a ``target_motion``).
RUNS: dict[str, tuple[Any, Any]] = {
    "static_cases": (None, ("c1", "c2", "c3")),
    "moving_cases": (None, ("d2",)),
    "repeats": (20, 3),
    "cold_repeats": (5, 2),
    "rrtconnect_runs": (20, 3),
    "rrtstar_runs": (5, 1),
    "rrtstar_budget_s": (0.1, 0.02),
    "equal_time_runs": (10, 3),
}
#: Figs. 22-24: the cases studied, and each parameter's values in the full run and
#: in the fast one.
PARAM_CASES: tuple[str, ...] = ("c1", "c2", "c3")
PARAM_VALUES: tuple[tuple[str, tuple[float, ...], tuple[float, ...]], ...] = (
    ("k", (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0), (0.1, 0.3, 1.0)),
    ("eta", (0.5, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0), (0.5, 2.0, 8.0)),
    ("rho0", (0.2, 0.3, 0.4, 0.5, 0.6, 0.8, 1.0, 1.2, 1.5), (0.2, 0.5, 1.5)),
)


@dataclass(frozen=True)
class RunConfig:
    """What one reproduction runs; :func:`run_config` gives the full and fast ones.

    ``static_cases``/``moving_cases`` of ``None`` mean all (the moving cases:
    every case of ``dynamic.yaml`` with a ``target_motion``). ``scenario_dir``
    of ``None`` means the packaged scenarios (see :func:`scenario_file`).
    """

    fast: bool
    seed: int
    static_cases: tuple[str, ...] | None
    moving_cases: tuple[str, ...] | None
    repeats: int  # timed plans per planner and case (warm world view)
    cold_repeats: int  # timed plans on a fresh world view
    rrtconnect_runs: int  # seeds per case
    rrtstar_runs: int  # seeds per case
    rrtstar_budget_s: float
    equal_time_runs: int  # seeds per case
    param_cases: tuple[str, ...]
    param_values: tuple[tuple[str, tuple[float, ...]], ...]
    scenario_dir: Path | None = None

    @property
    def static_file(self) -> Path:
        return scenario_file(STATIC_SCENARIO, self.scenario_dir)

    @property
    def moving_file(self) -> Path:
        return scenario_file(MOVING_SCENARIO, self.scenario_dir)


def scenario_file(name: str, folder: str | os.PathLike[str] | None = None) -> Path:
    """``folder/{name}.yaml``, or the scenario packaged as ``name`` when ``folder`` is None.

    Raises :class:`~apf_mujoco.planning.scenario.ScenarioError` when no such
    scenario is packaged.
    """
    if folder is not None:
        return Path(folder) / f"{name}.yaml"
    packaged = scenarios.path(name)
    if packaged is None:
        known = ", ".join(scenarios.names()) or "none"
        raise ScenarioError(
            name, "", f"no such packaged scenario (packaged: {known}); give a folder of scenarios"
        )
    return packaged


def run_config(
    fast: bool = False, seed: int = 0, scenario_dir: str | os.PathLike[str] | None = None
) -> RunConfig:
    """The full reproduction, or the fast smoke run (< 60 s on 2 cores), on the
    scenarios of ``scenario_dir`` (default: the packaged ones); see :data:`RUNS`."""
    which = 1 if fast else 0
    return RunConfig(
        fast=bool(fast),
        seed=seed,
        **{field: values[which] for field, values in RUNS.items()},
        param_cases=PARAM_CASES,
        param_values=tuple((param, values[which]) for param, *values in PARAM_VALUES),
        scenario_dir=None if scenario_dir is None else Path(scenario_dir),
    )


@lru_cache(maxsize=8)
def cached_scenario(path: str) -> Scenario:
    """The scenario file at ``path``, read once per process."""
    return load_scenario(path)
