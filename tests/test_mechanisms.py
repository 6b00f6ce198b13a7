"""Every mechanism of the method, proven on a small scene by the effect it has.

One test per mechanism of the paper (and of ours). Each asserts what the
mechanism does on its scene -- which side, how many wall-follows, a bound on
the length or the clearance -- with the mechanism on, and runs the same scene
with it switched off (``Tuning.without``, :mod:`apf_mujoco.planning.mechanisms`)
to show that the effect is the mechanism's: the assertions made with it on
fail without it. Breaking a mechanism in the code makes its test fail the
same way.

The end-to-end table at the bottom pins, for every trap of the packaged
``traps`` scenario, the expected number of wall-follows and an upper bound on
the length over the exact shortest path.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from apf_mujoco import load_scenario
from apf_mujoco.bench.shortest_path import shortest_path
from apf_mujoco.planning.apf import goal_clearances
from apf_mujoco.planning.forces import net_force
from apf_mujoco.planning.geometry import obstacle_features, polyline_length
from apf_mujoco.planning.mechanisms import MECHANISMS, field_mask
from apf_mujoco.planning.planners import PlanResult, plan
from apf_mujoco.planning.scenario import Box, Cylinder, Params, Tuning, TuningError
from apf_mujoco.planning.world import WorldView

PARAMS = Params()  # Table 1


#: This module tests the paper's mechanisms: the paper's rules (the rules
#: "ours" escape along the geodesic instead: tests/test_known_maps.py).
RULES = "paper"


def _plan(world, start, goal, planner="improved-apf", without=(), params=PARAMS) -> PlanResult:
    tuning = Tuning(without=frozenset(without), rules=RULES)
    return plan(world, start, goal, params, planner, tuning)


def _ratio(world, res: PlanResult, start, goal) -> float:
    return polyline_length(res.path) / shortest_path(world, start, goal).length


def _traps_case(name: str):
    scn = load_scenario("traps")
    case = scn.case(name)
    return WorldView.for_case(scn, case), case.start, case.goal


# --------------------------------------------------------------- the improved field


def test_saturated_attraction_keeps_a_far_goal_from_pulling_the_robot_onto_an_obstacle():
    """Eqs. (15)-(16): 18 m from the goal the traditional pull (k * 18 = 5.4) is
    six times the saturated one (k * d = 0.9), so it presses the robot closer to
    a cylinder that grazes the straight line."""
    world = WorldView.from_shapes((20.0, 20.0), 0.2, [Cylinder((8.0, 10.8), 1.0)])
    start, goal = (1.0, 10.0), (19.0, 10.0)
    on = _plan(world, start, goal)
    off = _plan(world, start, goal, without=["saturated_attraction"])
    assert on.success and on.wall_follows == 0
    assert off.success and off.wall_follows == 0
    # measured: 0.366 m with saturation, 0.294 m without
    assert on.min_clearance(world) > 0.35
    assert off.min_clearance(world) < 0.31


def test_repulsion_vanishing_reaches_a_goal_beside_an_obstacle_directly():
    """Eqs. (19)-(20): the goal 0.3 m off a box face. With the repulsion
    switched off near the goal the APF runs straight in; without, the
    non-reachable target makes it stop and follow the wall."""
    world, start, goal = _traps_case("goal-near-obstacle")
    assert world.clearance(goal) < PARAMS.d_ob  # the scene is the paper's Fig. 1(c)
    on = _plan(world, start, goal)
    off = _plan(world, start, goal, without=["repulsion_vanishing"])
    assert on.success and on.wall_follows == 0
    assert _ratio(world, on, start, goal) < 1.01  # measured 1.000
    assert off.wall_follows >= 1  # measured 1, and 1.29 x the shortest path
    assert polyline_length(off.path) > 1.2 * polyline_length(on.path)


def test_repulsion_vanishing_is_what_removes_the_goal_obstacles_force():
    """The force at a point just short of the goal: attraction only with the rule,
    attraction minus a strong push back without it (eq. (20) vs eq. (12))."""
    world, _, goal = _traps_case("goal-near-obstacle")
    g = np.asarray(goal)
    feats = np.empty((world.kernel.n_obstacles, 4))
    obstacle_features(g[0], g[1], world.kernel, feats)
    n = feats[int(np.argmin(feats[:, 0])), 1:3]  # away from the box the goal is beside
    q = g + 0.3 * n  # 0.3 m short of the goal (< d_gr), still within rho0 of the box
    obstacle_features(q[0], q[1], world.kernel, feats)
    gc = goal_clearances(g[0], g[1], world.kernel)
    sides = np.zeros(world.kernel.n_obstacles, dtype=np.int64)
    p = PARAMS

    def force(without):
        mask = field_mask(True, without)
        return np.array(
            net_force(*q, *g, feats, gc, sides, p.k, p.d, p.eta, p.rho0, p.d_ob, p.d_gr, mask)
        )

    f_on, f_off = force(()), force(("repulsion_vanishing",))
    to_goal = (g - q) / np.hypot(*(g - q))
    assert f_on == pytest.approx(p.k * (g - q))  # eq. (16) within d, nothing else
    assert float(f_off @ to_goal) < 0  # the repulsion wins: the goal is not reachable


@pytest.mark.parametrize(
    ("case", "follows_off"),
    # narrow-passage: 4 wall-follows (9.73 m) before issue 29; the paper's side
    # (the nearer one, Section 3.3) takes the long way round the gap's right wall
    # at the second stop: 3 wall-follows, 18.01 m
    [("circle-head-on", 1), ("vertex", 1), ("narrow-passage", 3)],
)
def test_tangential_repulsion_slides_round_circles_and_vertices(case, follows_off):
    """Figs. 5-6: at a circle (head-on), at a square's vertex pointing at the
    robot, and at the vertices of a 1 m gap, the turned repulsion lets the APF
    slide past without a local minimum. With plain radial repulsion the APF
    stops there and needs wall-following."""
    world, start, goal = _traps_case(case)
    on = _plan(world, start, goal)
    off = _plan(world, start, goal, without=["tangential_repulsion"])
    assert on.success and on.wall_follows == 0
    assert off.wall_follows == follows_off
    if case == "narrow-passage":  # straight through the gap: 5.00 m; without: 18.01 m
        assert polyline_length(on.path) < 5.01
        assert polyline_length(off.path) > 1.5 * polyline_length(on.path)


def test_tangential_repulsion_turns_to_the_side_of_the_goal():
    """Fig. 6(b): the repulsion of a circle turns to the tangent on the side the
    attraction points to: a goal clearly left of dead behind the circle -> round
    its left (larger y), clearly right -> round its right. Within 15 degrees of
    dead behind both are as good and the tie goes counter-clockwise (here:
    round the bottom), the same every time."""
    world = WorldView.from_shapes((20.0, 20.0), 0.2, [Cylinder((10.0, 10.0), 1.0)])
    for dy, side in ((2.5, +1), (-2.5, -1), (0.0, -1), (0.8, -1)):
        res = _plan(world, (5.0, 10.0), (15.0, 10.0 + dy))
        assert res.success and res.wall_follows == 0
        at_circle = res.apf_path[np.argmin(np.abs(res.apf_path[:, 0] - 10.0))]
        assert side * (at_circle[1] - 10.0) > 1.0, dy  # passed on that side, outside the circle


# ----------------------------------------------------------------- the stuck tests


def _equilibrium_on_collinear_line():
    """A point in front of the collinear trap's wall where the traditional force
    is below eps but not zero (bisection along the start-goal line)."""
    world, start, goal = _traps_case("collinear")
    p = PARAMS
    feats = np.empty((world.kernel.n_obstacles, 4))
    gc = goal_clearances(goal[0], goal[1], world.kernel)

    def fx(x):
        obstacle_features(x, start[1], world.kernel, feats)
        sides = np.zeros(world.kernel.n_obstacles, dtype=np.int64)
        f = net_force(
            x, start[1], *goal, feats, gc, sides, p.k, p.d, p.eta, p.rho0, p.d_ob, p.d_gr, 0
        )
        return f

    lo, hi = start[0], 5.0 - 0.3 - world.robot_radius - 1e-3  # the wall's face is at x = 4.7
    assert fx(lo)[0] > 0 > fx(hi)[0]
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        f = fx(mid)
        if math.hypot(*f) < 5e-4:
            return world, (mid, start[1]), goal, math.hypot(*f)
        lo, hi = (mid, hi) if f[0] > 0 else (lo, mid)
    raise AssertionError("no near-equilibrium point found")


def test_force_test_stops_the_apf_where_the_force_vanishes():
    """Eq. (14): |F| <= eps is a local minimum, found before a single step.
    Without the test the robot steps on and only the oscillation test stops it."""
    world, q, goal, f = _equilibrium_on_collinear_line()
    assert 0 < f <= Tuning().force_eps
    on = _plan(world, q, goal, planner="apf")
    off = _plan(world, q, goal, planner="apf", without=["force_test"])
    assert on.reason == "local_minimum" and len(on.apf_path) == 1
    assert off.reason == "oscillation" and len(off.apf_path) > 5


def test_oscillation_test_stops_the_traditional_apf_in_front_of_a_wall():
    """Head-on at a wall the fixed-step APF swings back and forth (Fig. 1(a)-(b));
    the net-displacement test stops it within a few windows. Without it, only
    the slower no-progress test ends the run; without both, the step budget."""
    world, start, goal = _traps_case("collinear")
    on = _plan(world, start, goal, planner="apf")
    no_osc = _plan(world, start, goal, planner="apf", without=["oscillation_test"])
    neither = _plan(
        world, start, goal, planner="apf", without=["oscillation_test", "progress_test"]
    )
    assert on.reason == "oscillation" and len(on.apf_path) < 50  # measured 36 points
    assert no_osc.reason == "no_progress" and len(no_osc.apf_path) > 60  # measured 86
    assert neither.reason == "max_steps"


def test_progress_test_catches_what_the_oscillation_test_misses():
    """With the oscillation test off the improved planner still escapes the
    collinear trap, because the no-progress test declares it stuck; with both
    off it never gets out."""
    world, start, goal = _traps_case("collinear")
    no_osc = _plan(world, start, goal, without=["oscillation_test"])
    neither = _plan(world, start, goal, without=["oscillation_test", "progress_test"])
    assert no_osc.success and no_osc.wall_follows == 1
    assert not neither.success and neither.reason == "max_steps"


# ------------------------------------------------------------ wall-following, Fig. 7


def test_shorter_side_goes_round_the_near_end_of_a_wall():
    """Fig. 7: the line start-goal crosses an 8 m wall 1.5 m below its top end:
    the robot follows the wall over the top (the short way). Forced to the
    other side it goes round the bottom end, 6.5 m away."""
    world = WorldView.from_shapes((20.0, 20.0), 0.2, [Box((10.0, 10.0), (0.6, 8.0))])
    start, goal = (6.0, 12.5), (14.0, 12.5)
    on = _plan(world, start, goal)
    off = _plan(world, start, goal, without=["shorter_side"])
    assert on.success and on.wall_follows == 1
    assert on.path[:, 1].max() > 14.0 and on.path[:, 1].min() > 12.0  # over the top
    assert _ratio(world, on, start, goal) < 1.40  # measured 1.343 (no RS)
    assert off.success and off.path[:, 1].min() < 6.0  # round the bottom end
    assert _ratio(world, off, start, goal) > 2.0  # measured 2.348


# ----------------------------------------------------------- RS and bidirectional


def test_regression_search_keeps_clearance_d0():
    """Section 3.4: RS shortcuts the APF points only along segments that keep
    D0 from every obstacle, so the RS path keeps D0 wherever the APF did; a
    small D0 lets it cut closer and shorter."""
    world, start, goal = _traps_case("u-trap")
    res = _plan(world, start, goal, planner="improved-apf-rs")
    assert res.success
    apf_clear = world.path_clearances(res.apf_path)
    rs_clear = world.path_clearances(res.path)
    assert rs_clear.min() >= min(PARAMS.D0, apf_clear.min()) - 1e-9
    assert polyline_length(res.path) < 0.95 * polyline_length(res.apf_path)
    tight = _plan(
        world, start, goal, planner="improved-apf-rs", params=dataclasses.replace(PARAMS, D0=0.02)
    )
    assert world.path_clearances(tight.path).min() < PARAMS.D0
    assert polyline_length(tight.path) < polyline_length(res.path)


def test_bidirectional_keeps_the_shorter_direction():
    """Section 5.2: from the U-trap's mouth the APF runs into the U and must
    wall-follow out; from the goal behind the U it flows round the trap. The
    bidirectional planner keeps that backward path, turned round."""
    world, start, goal = _traps_case("u-trap")
    fwd = _plan(world, start, goal)
    bwd = _plan(world, goal, start)
    bi = _plan(world, start, goal, planner="bidirectional-apf")
    assert bi.success and bi.direction == "backward"
    assert polyline_length(bi.path) == pytest.approx(polyline_length(bwd.path))
    assert polyline_length(bi.path) < 0.8 * polyline_length(fwd.path)  # 11.72 vs 16.69 m
    assert np.allclose(bi.path[0], start) and np.allclose(bi.path[-1], goal)


# ------------------------------------------------------------ the switches themselves


def test_every_mechanism_name_is_accepted_and_a_wrong_one_is_named():
    for name in MECHANISMS:
        assert not Tuning(without=frozenset([name])).enabled(name)
    with pytest.raises(TuningError, match=r"tuning\.without: unknown mechanism 'tangent'"):
        Tuning(without=frozenset(["tangent"]))


# ------------------------------------------------------------------ end to end


@pytest.mark.parametrize(
    ("case", "planner", "wall_follows", "max_ratio"),
    [
        # measured ratios in the comments
        ("collinear", "improved-apf", 1, 1.40),  # 1.37
        ("collinear", "improved-apf-rs", 1, 1.08),  # 1.05
        ("u-trap", "improved-apf", 1, 1.90),  # 1.84
        ("u-trap", "improved-apf-rs", 1, 1.75),  # 1.70
        ("u-trap", "bidirectional-apf-rs", 1, 1.20),  # 1.15 (the backward plan)
        ("circle-head-on", "improved-apf-rs", 0, 1.05),  # 1.03
        ("goal-near-obstacle", "improved-apf-rs", 0, 1.01),  # 1.00
        ("narrow-passage", "improved-apf-rs", 0, 1.01),  # 1.00
        ("vertex", "improved-apf-rs", 0, 1.06),  # 1.04
    ],
)
def test_traps_end_to_end(case, planner, wall_follows, max_ratio):
    world, start, goal = _traps_case(case)
    res = _plan(world, start, goal, planner=planner)
    assert res.success, res.reason
    assert res.wall_follows == wall_follows
    assert _ratio(world, res, start, goal) <= max_ratio
    assert res.min_clearance(world) > 0.0


#: paper_like case -> (wall-follows, improved-apf ratio, improved-apf-rs ratio), measured.
PAPER_LIKE = {
    "c1": (1, 1.149, 1.091),
    "c2": (1, 1.463, 1.065),
    "c3": (1, 1.858, 1.721),
    "c4": (0, 1.108, 1.008),
    "c5": (0, 1.039, 1.011),
    "c6": (0, 1.133, 1.012),
    "c7": (0, 1.635, 1.171),
    "c8": (1, 1.160, 1.086),
    "c9": (1, 1.101, 1.018),
    # c10 was (1, 1.293, 1.104) before issue 29: at the diamond the paper's nearer
    # side (2.72 m against 3.23 m) is round its bottom, the long way to the goal
    "c10": (1, 1.460, 1.270),
}


@pytest.mark.parametrize("case", sorted(PAPER_LIKE, key=lambda c: int(c[1:])))
def test_paper_like_end_to_end(case):
    """The ten packaged paper-like cases: the wall-follows each needs, and the
    length over the shortest path within 2 % of what was measured (RS never
    longer than the APF path it shortens)."""
    scn = load_scenario("paper_like")
    c = scn.case(case)
    world = WorldView.for_case(scn, c)
    follows, apf_ratio, rs_ratio = PAPER_LIKE[case]
    for planner, bound in (("improved-apf", apf_ratio), ("improved-apf-rs", rs_ratio)):
        tuning = dataclasses.replace(scn.tuning, rules=RULES)
        res = plan(world, c.start, c.goal, scn.params, planner, tuning)
        assert res.success, res.reason
        assert res.wall_follows == follows
        assert _ratio(world, res, c.start, c.goal) <= 1.02 * bound
        assert res.min_clearance(world) > 0.0
