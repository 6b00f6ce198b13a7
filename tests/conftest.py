"""Shared fixtures: the scenario files of ../shared/scenarios (the outside contract)."""

from __future__ import annotations

from pathlib import Path

import pytest

from apf_mujoco.planning.scenario import Scenario, load_scenario

SCENARIO_DIR = Path(__file__).resolve().parents[2] / "shared" / "scenarios"


def scenario_path(name: str) -> Path:
    path = SCENARIO_DIR / f"{name}.yaml"
    if not path.exists():
        raise FileNotFoundError(f"shared scenario {path.name} is missing from {SCENARIO_DIR.name}/")
    return path


#: The fields every result record carries (SCENARIO.md, "A result of one case").
RESULT_FIELDS = frozenset(
    {
        "scenario",
        "case",
        "planner",
        "success",
        "collided",
        "path_length",
        "plan_time_ms",
        "sim_time_s",
        "reason",
        "path",
    }
)

_cache: dict[str, Scenario] = {}


def shared_scenario(name: str) -> Scenario:
    if name not in _cache:
        _cache[name] = load_scenario(scenario_path(name))
    return _cache[name]


def known_cases(name: str) -> list[tuple[str, str]]:
    """(scenario, case) pairs of the known-world cases of a shared scenario file."""
    return [(name, c.name) for c in shared_scenario(name).cases if c.knowledge == "known"]


@pytest.fixture(scope="session")
def paper_like() -> Scenario:
    return shared_scenario("paper_like")


@pytest.fixture(scope="session")
def traps() -> Scenario:
    return shared_scenario("traps")
