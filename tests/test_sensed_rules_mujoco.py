"""Each side rule (a)-(d) of the improved wall-following (paper Section 3.3,
Fig. 8) decides a full MuJoCo run of the packaged ``sensed_rules`` scenario.

In every case of ``sensed_rules.yaml`` the world is unknown (rangefinders
only), one vertical wall blocks the way to a goal east of it, and the first
wall-following escape must be decided by the rule the case is named after and
take the side that rule implies; the robot then reaches the goal without
contact. The mechanism switches show that the rule is what decides: without
the moving tendency rule (c) falls back to (d), without the visible sides
rules (a)-(b) do too. These are the paper's rules: the cases run with
``--rules paper``; with rules ``"ours"`` (the last test) the escape is the way
on the map seen so far, which goes round the nearer end as well.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from checks import workspace_distance
from shapely.geometry import LineString

from apf_mujoco.planning.scenario import Box, Tuning, load_scenario
from apf_mujoco.sim.episode import run_episode

NORTH, SOUTH = +1, -1

#: case -> (first rule, end of the wall it goes round (None: seed-dependent),
#: bound on driven length / straight start-goal distance, just above what was
#: measured with seed 0).
EXPECTED = {
    # visible north end; measured 8.09 m / 7.00 m = 1.156
    "rule-a": ("a", NORTH, 1.20),
    # closer, south end; measured 7.95 m / 7.00 m = 1.136
    "rule-b": ("b", SOUTH, 1.18),
    # the tendency, up the wall; measured 12.39 m / 7.04 m = 1.760
    "rule-c": ("c", NORTH, 1.80),
    # random; measured 12.13 m (north) or 12.15 m (south) / 7.00 m = 1.733-1.736
    "rule-d": ("d", None, 1.78),
}

#: Section 3.3: a tendency within this of the wall's normal is perpendicular.
PERPENDICULAR = math.sin(math.radians(Tuning().perpendicular_deg))


@pytest.fixture(scope="module")
def scn():
    return load_scenario("sensed_rules")


def _run(scn, name: str, seed: int = 0, without: frozenset[str] = frozenset(), rules="paper"):
    """Run ``name`` with the paper's rules (a)-(d) (``--rules paper``; with rules
    ``"ours"`` the escape is the way on the map seen so far)."""
    scn = dataclasses.replace(scn, tuning=Tuning(without=without, rules=rules))
    return run_episode(scn, scn.case(name), "improved-apf-rs", seed=seed)


def _wall(scn, case) -> Box:
    """The one obstacle the straight start-goal segment runs into."""
    seg = LineString([case.start, case.goal])
    (wall,) = [o for o in scn.obstacles if workspace_distance(seg, o) < scn.robot.radius]
    return wall


def _end_passed(res, wall: Box) -> int:
    """NORTH or SOUTH: the end of the (vertical) wall the driven path went round,
    from where it crossed the wall's line; asserts it passed beyond that end."""
    p = np.asarray(res.path)
    k = int(np.flatnonzero(p[:, 0] >= wall.center[0])[0])
    a, b = p[k - 1], p[k]
    y = a[1] + (b[1] - a[1]) * (wall.center[0] - a[0]) / (b[0] - a[0])
    top = wall.center[1] + wall.size[1] / 2
    bottom = wall.center[1] - wall.size[1] / 2
    assert y > top or y < bottom, f"crossed the wall's line at y={y:.2f}"
    return NORTH if y > top else SOUTH


def _approach(res, wall: Box, step: float) -> np.ndarray:
    """The robot's net move over its last five steps' length of driving before
    it first came within 1 m of the wall (it stops about 0.9 m away): the
    moving tendency of Section 3.3, measured on the driven path."""
    p = np.asarray(res.path)
    face = wall.center[0] - wall.size[0] / 2
    k = int(np.flatnonzero(p[:, 0] >= face - 1.0)[0])
    run = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(p[: k + 1], axis=0).T))])
    j = int(np.flatnonzero(run <= run[-1] - 5 * step)[-1])
    return p[k] - p[j]


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_each_rule_decides_the_first_escape(scn, name):
    rule, end, max_ratio = EXPECTED[name]
    case = scn.case(name)
    assert case.knowledge == "unknown"
    res = _run(scn, name)
    assert res.success, res.reason
    assert not res.collided, res.contacts
    assert res.min_clearance > 0.0
    assert res.wall_rules and res.wall_rules[0] == rule, res.wall_rules
    wall = _wall(scn, case)
    passed = _end_passed(res, wall)
    if end is not None:
        assert passed == end
    # the premise of (c) and (d): the last moves run along the wall / at it
    move = _approach(res, wall, scn.params.step)
    along = abs(move[1]) / np.hypot(*move)  # the wall runs along y
    if rule == "c":
        assert along > PERPENDICULAR
        assert passed == (NORTH if move[1] > 0 else SOUTH)  # kept the tendency
    if rule == "d":
        assert along < PERPENDICULAR
    straight = math.dist(case.start, case.goal)
    assert res.path_length <= max_ratio * straight, res.path_length / straight
    # the scenes do not interfere: no other wall ever came within sensing range
    driven = LineString(res.path)
    others = [o for o in scn.obstacles if o is not wall]
    assert min(workspace_distance(driven, o) for o in others) > scn.sensing.range


def test_rule_d_is_random_and_either_side_gets_there(scn):
    ends = set()
    for seed in range(5):
        res = _run(scn, "rule-d", seed=seed)
        assert res.success and not res.collided, (seed, res.reason)
        assert res.wall_rules[0] == "d", (seed, res.wall_rules)
        ends.add(_end_passed(res, _wall(scn, scn.case("rule-d"))))
    # seeds 0, 1, 4 went north and 2, 3 south when this was written
    assert ends == {NORTH, SOUTH}


def test_rule_c_is_the_moving_tendency(scn):
    res = _run(scn, "rule-c", without=frozenset({"moving_tendency"}))
    assert res.success and not res.collided, res.reason
    assert res.wall_rules[0] == "d", res.wall_rules


@pytest.mark.parametrize("name", ["rule-a", "rule-b"])
def test_rules_a_and_b_are_the_visible_sides(scn, name):
    res = _run(scn, name, without=frozenset({"visible_sides"}))
    assert res.success and not res.collided, res.reason
    # head-on and no side to go by: neither (a) nor (b), and the tendency is
    # the wall's normal, so the side is random
    assert res.wall_rules[0] == "d", res.wall_rules


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_ours_escape_on_the_map_seen_so_far(scn, name):
    """Rules ``"ours"``: the way on the map seen so far decides the escape
    ("seen"), and it is no longer than the paper's rule made it."""
    res = _run(scn, name, rules="ours")
    assert res.success and not res.collided, res.reason
    assert res.wall_rules and res.wall_rules[0] == "seen", res.wall_rules
    straight = math.dist(scn.case(name).start, scn.case(name).goal)
    assert res.path_length <= EXPECTED[name][2] * straight, res.path_length / straight
