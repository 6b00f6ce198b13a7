"""Shared fixtures and helpers: the packaged example scenarios, and the outside
contract files when they are there.

* The **packaged examples** (``apf_mujoco/scenarios/*.yaml``, found by name) are
  what the tests run on: a clone with nothing beside it is complete.
  :func:`example_scenario` / :func:`example_path` load them; the older names
  :func:`shared_scenario` / :func:`scenario_path` / ``SCENARIO_DIR`` are kept as
  aliases and mean the packaged examples too.
* The **contract files** of ``../shared/scenarios`` (beside the repository) are
  optional: ``CONTRACT_DIR`` may not exist, and then every test that needs it is
  skipped with :data:`NO_CONTRACT_REASON` (``requires_contract``).
"""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

import pytest

# The tests (and the commands they start) compile the kernels first, as every
# command did before the first-run shortcut (apf_mujoco.planning.kernel_mode):
# tests/test_kernel_mode.py sets the variable itself where it tests the others.
os.environ.setdefault("APF_MUJOCO_KERNELS", "compiled")

from apf_mujoco import scenarios
from apf_mujoco.planning.scenario import Scenario, load_scenario

#: The folder of the packaged example scenarios.
EXAMPLE_DIR = Path(str(resources.files(scenarios)))
#: Older name of :data:`EXAMPLE_DIR` (the tests once read ``../shared`` here).
SCENARIO_DIR = EXAMPLE_DIR

#: The outside contract's scenario files, beside the repository; may be absent.
CONTRACT_DIR = Path(__file__).resolve().parents[2] / "shared" / "scenarios"
NO_CONTRACT_REASON = (
    "no contract scenarios: ../shared/scenarios is not beside the repository "
    "(normal for a plain clone)"
)
requires_contract = pytest.mark.skipif(not CONTRACT_DIR.is_dir(), reason=NO_CONTRACT_REASON)


def have_contract() -> bool:
    return CONTRACT_DIR.is_dir()


def example_path(name: str) -> Path:
    """The packaged example file called ``name`` (``"paper_like"``, ...)."""
    path = scenarios.path(name)
    if path is None:
        raise FileNotFoundError(
            f"no packaged scenario {name!r}; packaged: {', '.join(scenarios.names())}"
        )
    return path


#: Older name of :func:`example_path`.
scenario_path = example_path


def contract_files() -> list[Path]:
    """The contract's scenario files, sorted; empty when ``CONTRACT_DIR`` is absent."""
    if not CONTRACT_DIR.is_dir():
        return []
    return sorted(p for p in CONTRACT_DIR.iterdir() if p.suffix in (".yaml", ".yml", ".json"))


def contract_path(name: str) -> Path:
    """The contract file ``name`` (skips the calling test when the contract is absent)."""
    if not CONTRACT_DIR.is_dir():
        pytest.skip(NO_CONTRACT_REASON)
    path = CONTRACT_DIR / f"{name}.yaml"
    if not path.exists():
        raise FileNotFoundError(f"contract scenario {path.name} is missing from {CONTRACT_DIR}")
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

_cache: dict[Path, Scenario] = {}


def _load(path: Path) -> Scenario:
    if path not in _cache:
        _cache[path] = load_scenario(path)
    return _cache[path]


def example_scenario(name: str) -> Scenario:
    """The packaged example scenario ``name``, loaded once per session."""
    return _load(example_path(name))


#: Older name of :func:`example_scenario`: the packaged example, not ``../shared``.
shared_scenario = example_scenario


def contract_scenario(name: str) -> Scenario:
    """The contract scenario ``name`` (skips the calling test when the contract is absent)."""
    return _load(contract_path(name))


def known_cases(name: str) -> list[tuple[str, str]]:
    """(scenario, case) pairs of the known-world cases of a packaged example file."""
    return [(name, c.name) for c in example_scenario(name).cases if c.knowledge == "known"]


@pytest.fixture(scope="session")
def paper_like() -> Scenario:
    return example_scenario("paper_like")


@pytest.fixture(scope="session")
def traps() -> Scenario:
    return example_scenario("traps")


@pytest.fixture(scope="session")
def dynamic() -> Scenario:
    return example_scenario("dynamic")


#: Test modules that run in one environment only (``.venv``), marked
#: ``single_env``: they check processes, signals, files, the command line's
#: plumbing and input parsing, which the second numpy does not reach; every
#: numerical path they drive is also run by tests outside this set, which
#: ``scripts/test.sh`` runs again in ``.venv-np2`` (with ``-m "not single_env"``).
SINGLE_ENV_MODULES = frozenset(
    {
        "test_cli_options.py",
        "test_fuzz_scenario.py",
        "test_outputs_safety.py",
        "test_reliability_inputs.py",
        "test_reliability_signals.py",
        "test_reproduce.py",
        "test_scenario_limits.py",
        "test_signals.py",
        "test_sweep.py",
        "test_sweep_scenarios.py",
        "test_viewer.py",
    }
)


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line(
        "markers", "single_env: run in .venv only (processes, files, signals, parsing)"
    )


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        if item.path.name in SINGLE_ENV_MODULES:
            item.add_marker(pytest.mark.single_env)
