"""A sample of random solvable worlds driven in MuJoCo (issue: robustness).

Zero contacts always; a success is only claimed at the goal; the success rate
is reported (a larger sample: ``scripts/benchmark_random.py --mujoco``).
"""

from __future__ import annotations

import numpy as np
import pytest

from apf_mujoco.bench.random_worlds import random_scenario
from apf_mujoco.sim.episode import run_episode

SEEDS = range(8)
_outcomes: dict[int, bool] = {}


@pytest.mark.parametrize("seed", SEEDS)
def test_random_world_is_driven_without_contact(seed):
    scn = random_scenario(seed, n_obstacles=(5, 20))
    case = scn.cases[0]
    res = run_episode(scn, case, "improved-apf-rs")
    assert not res.collided and res.contacts == [], res.contacts
    if res.success:
        assert np.hypot(*(np.asarray(res.path[-1]) - case.goal)) <= 0.1 + 1e-9
        assert res.reason == ""
    else:
        assert res.reason  # a failure always says why
    _outcomes[seed] = res.success


def test_report_success_rate(capsys):
    if len(_outcomes) < len(SEEDS):
        pytest.skip("run together with test_random_world_is_driven_without_contact")
    rate = sum(_outcomes.values()) / len(_outcomes)
    with capsys.disabled():
        print(
            f"\nrandom solvable worlds in MuJoCo: {sum(_outcomes.values())}/{len(_outcomes)} "
            f"reached the goal ({rate:.0%}), 0 contacts"
        )
    assert rate >= 0.5  # a regression alarm, far below what the benchmark measures
