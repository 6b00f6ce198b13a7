"""Planning core on the packaged example scenarios (issue: planning core, 'Must show').

The contract files of ``../shared/scenarios`` are planned in ``test_contract.py``.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from checks import length, path_segment_clearances, segment_cspace_clearance
from conftest import example_scenario, known_cases

from apf_mujoco.planning.planners import PLANNERS, PlannerError, plan, plan_case
from apf_mujoco.planning.scenario import RULE_SETS
from apf_mujoco.planning.world import WorldView

STATIC_CASES = known_cases("paper_like") + known_cases("traps")


def _plan(scn_name: str, case_name: str, planner: str):
    scn = example_scenario(scn_name)
    case = scn.case(case_name)
    return scn, case, plan_case(scn, case, planner)


@pytest.mark.parametrize(("scn_name", "case_name"), STATIC_CASES)
def test_improved_apf_rs_reaches_goal_safely(scn_name, case_name):
    scn, case, res = _plan(scn_name, case_name, "improved-apf-rs")
    assert res.success, res.reason
    assert res.reason == ""
    np.testing.assert_allclose(res.path[0], case.start)
    np.testing.assert_allclose(res.path[-1], case.goal)
    np.testing.assert_allclose(res.apf_path[-1], case.goal)
    # neither path ever enters (or crosses) a C-space obstacle: checked with shapely
    assert path_segment_clearances(res.apf_path, scn).min() >= -1e-9
    assert path_segment_clearances(res.path, scn).min() >= -1e-9
    # RS is shorter than the improved-APF sequence it came from (strictly,
    # unless that sequence is already the straight line)
    straight = float(np.hypot(*np.subtract(case.goal, case.start)))
    if length(res.apf_path) > straight + 1e-9:
        assert length(res.path) < length(res.apf_path)
    else:
        assert length(res.path) == pytest.approx(straight)


@pytest.mark.parametrize("rules", RULE_SETS)
@pytest.mark.parametrize(("scn_name", "case_name"), STATIC_CASES)
def test_rs_shortcuts_keep_d0_or_are_apf_segments(scn_name, case_name, rules):
    """The paper's RS keeps D0 on every shortcut. Rules ``ours`` keep D0 less
    ``rs_tolerance_fraction``, and a loop-erasure chord keeps that fraction of
    the clearance of the stretch of APF points it replaces."""
    scn = example_scenario(scn_name)
    scn = dataclasses.replace(scn, tuning=dataclasses.replace(scn.tuning, rules=rules))
    res = plan_case(scn, scn.case(case_name), "improved-apf-rs")
    D0 = scn.params.D0
    keep = 1.0 if rules == "paper" else 1.0 - scn.tuning.rs_tolerance_fraction
    apf = [tuple(p) for p in res.apf_path]
    index = {p: i for i, p in enumerate(apf)}
    seg = path_segment_clearances(res.apf_path, scn)
    for a, b in zip(res.path[:-1], res.path[1:], strict=True):
        ia, ib = index[tuple(a)], index[tuple(b)]  # RS anchors are APF points
        assert ib > ia
        if ib > ia + 1:  # a shortcut: must keep D0 (measured independently)
            need = keep * min(D0, float(seg[ia:ib].min())) if rules == "ours" else D0
            assert segment_cspace_clearance(a, b, scn) >= need - 1e-9, (ia, ib)


STUCK = {"local_minimum", "oscillation"}


@pytest.mark.parametrize(
    ("case_name", "reasons"),
    [
        ("collinear", STUCK),
        ("u-trap", STUCK),
        ("circle-head-on", STUCK),
        ("goal-near-obstacle", {"non_reachable_target"}),
        ("narrow-passage", STUCK),
        ("vertex", STUCK),
    ],
)
def test_traditional_apf_fails_where_the_paper_says(case_name, reasons):
    scn, case, res = _plan("traps", case_name, "apf")
    assert not res.success
    assert res.reason in reasons
    # it stopped short of the goal, and still never entered an obstacle
    assert np.hypot(*(res.path[-1] - np.asarray(case.goal))) > scn.params.step
    assert path_segment_clearances(res.path, scn).min() >= -1e-9


def test_trap_cases_are_the_traps_their_names_say(traps):
    """Measured independently (shapely): what each trap case is built to exercise."""
    p = traps.params
    for name in ("collinear", "u-trap", "circle-head-on", "vertex"):
        case = traps.case(name)
        # the straight line to the goal runs into an obstacle
        assert segment_cspace_clearance(case.start, case.goal, traps) < 0, name
    # the goal lies within d_ob of an obstacle: only eqs. (19)-(20) let the robot arrive
    near = traps.case("goal-near-obstacle")
    assert 0 < segment_cspace_clearance(near.goal, near.goal, traps) <= p.d_ob
    # the narrow passage is free on the straight line, but closer than rho0 on both sides
    narrow = traps.case("narrow-passage")
    assert 0 < segment_cspace_clearance(narrow.start, narrow.goal, traps) < p.rho0
    assert traps.case("u-trap-unknown").knowledge == "unknown"
    u, uu = traps.case("u-trap"), traps.case("u-trap-unknown")
    assert (u.start, u.goal) == (uu.start, uu.goal)


def test_improved_apf_solves_the_traps_that_defeat_apf(traps):
    for name in ("collinear", "u-trap", "circle-head-on", "goal-near-obstacle", "vertex"):
        res = plan_case(traps, traps.case(name), "improved-apf")
        assert res.success, (name, res.reason)
    # the U-trap and the collinear wall are escaped by wall-following
    for name in ("u-trap", "collinear"):
        assert plan_case(traps, traps.case(name), "improved-apf").wall_follows >= 1, name


def test_paper_like_cases_mix_apf_failures_and_wall_following(paper_like):
    """As in the paper's Fig. 13 set: the traditional APF fails on about half of
    the ten cases, the improved APF solves all ten, by wall-following on several."""
    cases = paper_like.cases
    assert len(cases) == 10
    apf = {c.name: plan_case(paper_like, c, "apf") for c in cases}
    failed = sorted(n for n, r in apf.items() if not r.success)
    assert 3 <= len(failed) <= 7, failed
    assert {apf[n].reason for n in failed} <= STUCK | {"non_reachable_target"}
    improved = {c.name: plan_case(paper_like, c, "improved-apf") for c in cases}
    assert all(r.success for r in improved.values())
    followed = sorted(n for n, r in improved.items() if r.wall_follows > 0)
    assert len(followed) >= 3, followed
    # wall-following is what gets it out where the traditional APF is stuck
    assert {n for n in failed if apf[n].reason in STUCK} & set(followed)


@pytest.mark.parametrize("planner", PLANNERS)
def test_unreachable_goal_fails_promptly(planner):
    scn = example_scenario("unreachable")
    case = scn.case("walled-in")
    res = plan_case(scn, case, planner)
    assert not res.success
    assert res.reason
    assert res.plan_time_ms < 5_000  # promptly: not a hang on the step budget
    if planner != "apf":
        assert res.reason == "unreachable"


@pytest.mark.parametrize("planner", PLANNERS)
def test_determinism_bit_for_bit(planner):
    scn = example_scenario("paper_like")
    for case in scn.cases[:4]:
        a = plan_case(scn, case, planner)
        # a fresh world view (no caches) must give the very same bits
        world = WorldView.from_shapes(scn.world_size, scn.robot.radius, scn.obstacles)
        b = plan(world, case.start, case.goal, scn.params, planner)
        assert a.success == b.success and a.reason == b.reason
        assert a.path.tobytes() == b.path.tobytes()
        assert a.apf_path.tobytes() == b.apf_path.tobytes()


@pytest.mark.parametrize(("scn_name", "case_name"), known_cases("paper_like"))
def test_bidirectional_keeps_the_shorter(scn_name, case_name):
    scn, case, bi = _plan(scn_name, case_name, "bidirectional-apf-rs")
    _, _, fwd = _plan(scn_name, case_name, "improved-apf-rs")
    reverse = plan_case(scn, case, "improved-apf-rs", start=case.goal, goal=case.start)
    assert bi.success
    np.testing.assert_allclose(bi.path[0], case.start)
    np.testing.assert_allclose(bi.path[-1], case.goal)
    assert bi.path_length <= min(fwd.path_length, reverse.path_length) + 1e-9
    assert path_segment_clearances(bi.path, scn).min() >= -1e-9


def test_unknown_planner_name_is_rejected(paper_like):
    with pytest.raises(PlannerError, match="unknown planner 'astar'"):
        plan_case(paper_like, paper_like.cases[0], "astar")


@pytest.mark.parametrize(
    ("start", "goal", "needle"),
    [
        ((float("nan"), 1.0), (5.0, 5.0), "start: not finite"),
        ((1.0, 1.0), (float("inf"), 5.0), "goal: not finite"),
        ((-1.0, 1.0), (5.0, 5.0), "start (-1, 1) is outside the world"),
        ((1.0, 1.0), (10.0, 10.0), "goal (10, 10) is inside an obstacle"),  # the diamond
        ((1.0, 1.0, 2.0), (5.0, 5.0), "start: expected (x, y)"),
        (("a", 1.0), (5.0, 5.0), "start: expected (x, y) numbers"),
    ],
)
def test_plan_rejects_bad_points_with_one_clear_error(paper_like, start, goal, needle):
    world = WorldView.for_case(paper_like, paper_like.cases[0])
    with pytest.raises(PlannerError) as err:
        plan(world, start, goal, paper_like.params)
    assert needle in str(err.value)


def test_plan_rejects_bad_params(paper_like):
    import dataclasses

    world = WorldView.for_case(paper_like, paper_like.cases[0])
    bad = dataclasses.replace(paper_like.params, eta=float("nan"))
    with pytest.raises(PlannerError, match=r"params\.eta"):
        plan(world, (1.0, 1.0), (5.0, 5.0), bad)
