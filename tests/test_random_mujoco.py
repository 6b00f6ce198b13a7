"""A sample of random solvable worlds driven in MuJoCo (issue: robustness).

Zero contacts always; a success is only claimed at the goal; and the success
rate must stay at what was measured on this sample (a larger sample:
``scripts/benchmark_random.py --mujoco``). Each test runs the episodes it
needs itself (memoised, so the whole module drives every world once): any
test can be run alone.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest

from apf_mujoco.bench.random_worlds import random_scenario
from apf_mujoco.sim.episode import EpisodeResult, run_episode

SEEDS = range(40)
#: Measured 39/40 reached the goal (improved-apf-rs; improved-apf too): seed 29
#: ends with "timeout", its 129.6 m plan is longer than the 120 s limit allows at
#: 1 m/s. Seed 22 used to time out as well -- the tracker stalled at a cusp of the
#: plan 6 mm from an obstacle -- until the tracker's progress was made to pass
#: cusps and one-shot plans were driven without their loops and cusps (38/40 before).
MIN_SUCCESSES = 39
GOAL_TOL = 0.1  # run_episode's default


@cache
def _episode(seed: int) -> EpisodeResult:
    scn = random_scenario(seed, n_obstacles=(5, 20))
    return run_episode(scn, scn.cases[0], "improved-apf-rs")


@pytest.mark.parametrize("seed", SEEDS)
def test_random_world_is_driven_without_contact(seed):
    case = random_scenario(seed, n_obstacles=(5, 20)).cases[0]
    res = _episode(seed)
    assert not res.collided and res.contacts == [], res.contacts
    np.testing.assert_allclose(res.path[0], case.start, atol=1e-6)
    if res.success:
        assert np.hypot(*(np.asarray(res.path[-1]) - case.goal)) <= GOAL_TOL + 1e-9
        assert res.reason == ""
    else:
        # a solvable world, planned successfully: the only way to fail is the clock
        assert res.reason == "timeout", res.reason
        assert np.hypot(*(np.asarray(res.path[-1]) - case.goal)) > GOAL_TOL


def test_success_rate_stays_at_the_measured_level(capsys):
    results = {seed: _episode(seed) for seed in SEEDS}
    wins = sum(r.success for r in results.values())
    failed = sorted(s for s, r in results.items() if not r.success)
    with capsys.disabled():
        print(
            f"\nrandom solvable worlds in MuJoCo: {wins}/{len(SEEDS)} reached the goal "
            f"({wins / len(SEEDS):.0%}), 0 contacts; failed seeds: {failed}"
        )
    assert all(not r.collided for r in results.values())
    assert wins >= MIN_SUCCESSES, f"{wins}/{len(SEEDS)} reached the goal; failed seeds {failed}"
