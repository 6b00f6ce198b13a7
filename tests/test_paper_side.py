"""The shorter side of Fig. 7 as the paper defines it (``--rules paper``) and as
we measure it (rules ``"ours"``), issue 29.

The paper (Section 3.3): "the robot compares the distance from the robot
location to the two sides of obstacles. If b < a, then the robot moves along
A-B-C-D" -- ``a`` and ``b`` are straight-line distances from the robot to the
obstacle's two sides, its extreme points across the line robot->goal
(:func:`obstacle_sides`, :func:`nearer_side_direction`). Ours is the shorter
way along the wall to where the line robot->goal leaves it
(:func:`exit_arc_direction`). On a wall whose near end carries an arm reaching
back over the robot (a Gamma) the two pick different sides: the top end is the
nearer side (2.4 m against 6.4 m), but the way round it, under and back over
the 7 m arm, is the longer way to the exit point.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from shapely.geometry import LineString, MultiPolygon, Point
from shapely.geometry import box as rectangle

from apf_mujoco.bench.families import family_scenario
from apf_mujoco.planning.planners import plan, plan_case, warm_up
from apf_mujoco.planning.replanning import Replanner
from apf_mujoco.planning.scenario import Box, Params, Tuning, load_scenario, scenario_from_dict
from apf_mujoco.planning.wall_following import (
    blocking_ring,
    border_box,
    choose_side,
    exit_arc_direction,
    follow_wall_known,
    nearer_side_direction,
    obstacle_sides,
    shorter_side,
)
from apf_mujoco.planning.world import WorldView, merge_for


@pytest.fixture(scope="module", autouse=True)
def _compiled():
    warm_up()


def _rings(free) -> list[LineString]:
    parts = free.geoms if isinstance(free, MultiPolygon) else [free]
    out = []
    for part in parts:
        out.append(LineString(part.exterior.coords))
        out.extend(LineString(r.coords) for r in part.interiors)
    return out


def _first_dy(ring: LineString, q, direction: int, h: float = 0.05) -> float:
    s0 = ring.project(Point(q))
    return ring.interpolate((s0 + direction * h) % ring.length).y - q[1]


# ------------------------------------------------------------------ the Gamma wall

# a vertical wall y 1..9 at x 10, and at its top an arm reaching back west to x 3
GAMMA = [Box(center=(10.0, 5.0), size=(0.4, 8.0)), Box(center=(6.5, 8.8), size=(7.0, 0.4))]
STOP = (9.4, 7.0)  # at the wall clearance 0.2 from the west face, under the arm
GOAL = (13.0, 7.0)
START = (8.0, 7.0)  # the APF runs east from here into the wall and stops at STOP


def _gamma() -> WorldView:
    return WorldView.from_shapes((20.0, 20.0), 0.2, GAMMA)


def _gamma_ring(rules: str) -> LineString:
    world = _gamma()
    rings = _rings(world.free_space(0.2, merge=merge_for(rules)))
    return blocking_ring(rings, STOP, GOAL, reach=0.6)


@pytest.mark.parametrize("rules", ["ours", "paper"])
def test_the_two_definitions_pick_different_sides_of_the_gamma(rules):
    ring = _gamma_ring(rules)
    sides = obstacle_sides(ring, STOP, GOAL)
    q = np.asarray(STOP)
    # the sides: the top of the arm straight above the robot, the bottom end
    np.testing.assert_allclose(sides.left, [9.4, 9.4], atol=1e-9)
    assert sides.right[1] == pytest.approx(0.6, abs=1e-9)
    a, b = np.hypot(*(sides.left - q)), np.hypot(*(sides.right - q))
    assert a == pytest.approx(2.4) and b == pytest.approx(np.hypot(0.4, 6.4))
    paper, ours = nearer_side_direction(ring, STOP, GOAL), exit_arc_direction(ring, STOP, GOAL)
    assert paper == -ours
    assert _first_dy(ring, STOP, paper) > 0  # the paper's: up, to the nearer side
    assert _first_dy(ring, STOP, ours) < 0  # ours: down, the shorter way to the exit
    d = choose_side(ring, STOP, GOAL, rules=rules)
    assert d == (paper if rules == "paper" else ours)
    assert choose_side(ring, STOP, GOAL, shorter=False, rules=rules) == -d


def _walk(rules: str, without=frozenset()):
    tuning = Tuning(rules=rules, without=frozenset(without))
    leave_below = float(np.hypot(GOAL[0] - STOP[0], GOAL[1] - STOP[1])) - 0.1
    return follow_wall_known(
        _gamma(), STOP, GOAL, step=0.1, offset=0.2, leave_below=leave_below, tuning=tuning
    )


def test_paper_rules_follow_the_wall_to_the_nearer_side():
    """Fails if ``--rules paper`` measured the side as the way round to the exit
    point: that goes round the bottom end."""
    up = _walk("paper")
    assert up.left and up.points[:, 1].max() > 9.3  # over the top of the arm
    assert up.points[:, 1].min() > 6.9
    assert shorter_side(_gamma(), STOP, GOAL, 0.2, 0.1, Tuning(rules="paper")) == up.direction
    # the mechanism switch: the longer side, round the bottom
    down = _walk("paper", {"shorter_side"})
    assert down.direction == -up.direction and down.points[:, 1].min() < 0.7


def test_our_rules_follow_the_wall_the_shorter_way_to_the_exit_point():
    """Fails if the rules ``"ours"`` took the paper's nearer side: that goes up."""
    down = _walk("ours")
    assert down.left and down.points[:, 1].min() < 0.7  # round the bottom end
    assert down.points[:, 1].max() < 7.1
    assert shorter_side(_gamma(), STOP, GOAL, 0.2, 0.1, Tuning(rules="ours")) == down.direction
    up = _walk("ours", {"shorter_side"})
    assert up.direction == -down.direction and up.points[:, 1].max() > 9.3


@pytest.mark.parametrize("planner", ["improved-apf", "improved-apf-rs"])
def test_plans_take_the_side_of_their_rule_set(planner):
    world = _gamma()

    def run(rules, without=()):
        tuning = Tuning(rules=rules, without=frozenset(without))
        return plan(world, START, GOAL, Params(), planner, tuning)

    paper = run("paper")
    ours = run("ours", ["geodesic_escape"])  # ours' wall-following, not the geodesic
    assert paper.success and ours.success and paper.wall_follows == ours.wall_follows == 1
    assert paper.path[:, 1].max() > 9.3 and paper.path[:, 1].min() > 6.9
    assert ours.path[:, 1].min() < 0.7 and ours.path[:, 1].max() < 7.1
    # here the paper's side is the longer way (measured: 22.8 / 21.6 m against 17.0 / 14.4 m)
    assert paper.path_length > ours.path_length + 5.0
    # switched off, each takes the other side
    assert run("paper", ["shorter_side"]).path[:, 1].min() < 0.7
    assert run("ours", ["geodesic_escape", "shorter_side"]).path[:, 1].max() > 9.3


@pytest.mark.parametrize(("rules", "up"), [("paper", True), ("ours", False)])
def test_the_known_world_replanner_takes_the_side_of_its_rule_set(rules, up):
    scn = scenario_from_dict(
        {
            "format": 1,
            "name": "gamma",
            "world": {"size": [20, 20]},
            "robot": {"radius": 0.2},
            "obstacles": [
                {"type": "box", "center": [10.0, 5.0], "size": [0.4, 8.0]},
                {"type": "box", "center": [6.5, 8.8], "size": [7.0, 0.4]},
            ],
            "cases": [{"name": "c", "start": list(START), "goal": list(GOAL)}],
            "tuning": {"rules": rules},
        }
    )
    case = scn.cases[0]
    rp = Replanner(scn, case, "improved-apf-rs")
    q = np.array(case.start, dtype=float)
    ys = []
    for k in range(400):  # drive one step of 0.1 m along each plan
        res = rp.update(k * 0.05, q, case.goal)
        assert not res.ends_episode, res.reason
        ahead = [p for p in res.path if np.hypot(*(p - q)) > 1e-6]
        if ahead:
            step = ahead[0] - q
            q = q + step * min(1.0, 0.1 / float(np.hypot(*step)))
        ys.append(q[1])
        if np.hypot(*(q - case.goal)) < 0.05:
            break
    assert np.hypot(*(q - case.goal)) < 0.05  # measured: 158 (ours), 215 (paper) steps
    assert rp.rules_used == ["shorter"]
    if up:
        assert max(ys) > 9.3 and min(ys) > 6.9
    else:
        assert min(ys) < 0.7 and max(ys) < 7.1


# ------------------------------------------------------------------ degenerate cases

Q = (9.8, 5.0)  # on the west face of a 0.4 m wall at x 9.8..10.2


def _ring(y_low: float, y_high: float, reverse: bool = False) -> LineString:
    coords = list(rectangle(9.8, y_low, 10.2, y_high).exterior.coords)  # counter-clockwise
    return LineString(coords[::-1] if reverse else coords)


@pytest.mark.parametrize("reverse", [False, True])
def test_straight_wall_both_definitions_agree(reverse):
    """A wall the line crosses at right angles: the nearer end is also the
    shorter way round (the Fig. 7(a) picture)."""
    for y_low, y_high, down in [(3.0, 9.0, True), (1.0, 7.0, False)]:
        ring = _ring(y_low, y_high, reverse)
        d = choose_side(ring, Q, (12.0, 5.0), rules="paper")
        assert d == choose_side(ring, Q, (12.0, 5.0), rules="ours")
        assert (_first_dy(ring, Q, d) < 0) == down


@pytest.mark.parametrize("reverse", [False, True])
def test_degenerate_cases_are_deterministic(reverse):
    ring = _ring(2.0, 8.0, reverse)
    # equal distances to the two ends: +1 (the longer side: -1)
    assert choose_side(ring, Q, (12.0, 5.0), rules="paper") == 1
    assert choose_side(ring, Q, (12.0, 5.0), shorter=False, rules="paper") == -1
    # the goal at the robot: no direction, no sides
    assert obstacle_sides(ring, Q, Q) is None
    assert choose_side(ring, Q, Q, rules="paper") == 1
    # a ring of no width on the line robot->goal
    flat = LineString([(0.0, 0.0), (1.0, 0.0), (2.0, 0.0), (0.0, 0.0)])
    assert obstacle_sides(flat, (-1.0, 0.0), (5.0, 0.0)) is None
    assert nearer_side_direction(flat, (-1.0, 0.0), (5.0, 0.0)) == 1
    # the robot at the wall's corner, the goal along its bottom face: the robot's
    # own place on the ring is the nearer side (distance 0); it passes that side,
    # east along the bottom face, the way that leaves the other side (the top) last
    corner = _ring(5.0, 9.0, reverse)
    q = (9.8, 5.0)
    sides = obstacle_sides(corner, q, (12.0, 5.0))
    np.testing.assert_allclose(sides.right, q)
    np.testing.assert_allclose(sides.left, [9.8, 9.0])
    d = choose_side(corner, q, (12.0, 5.0), rules="paper")
    s0 = corner.project(Point(q))
    nxt = corner.interpolate((s0 + d * 0.05) % corner.length)
    assert nxt.x > 9.8 and nxt.y == pytest.approx(5.0)
    with pytest.raises(ValueError, match="rules"):
        choose_side(ring, Q, (12.0, 5.0), rules="fast")


@pytest.mark.parametrize("reverse", [False, True])
def test_a_wall_wholly_on_one_side_of_the_line_has_two_sides(reverse):
    """The line robot->goal passes below the wall (x 9.8..10.2, y 5..9): its
    sides are its point nearest the line (the bottom right corner, 1.56 m from
    the robot) and its point farthest from it (the top left corner, 5.06 m); the
    robot goes to the bottom right corner, east along the bottom face. (Taking
    "no point right of the line" as "go to the left side" would send it up and
    over the top: in the rooms family that reading detoured 2.9 x the shortest
    path on average, against 1.5 x.)"""
    ring = _ring(5.0, 9.0, reverse)
    q, goal = (9.0, 4.0), (12.0, 4.5)
    sides = obstacle_sides(ring, q, goal)
    np.testing.assert_allclose(sides.right, [10.2, 5.0])
    np.testing.assert_allclose(sides.left, [9.8, 9.0])
    d = nearer_side_direction(ring, q, goal)
    s0 = ring.project(Point(q))
    assert ring.interpolate(s0).coords[0] == pytest.approx((9.8, 5.0))
    nxt = ring.interpolate((s0 + d * 0.05) % ring.length)
    assert nxt.x > 9.8 and nxt.y == pytest.approx(5.0)
    assert choose_side(ring, q, goal, rules="paper") == d


def test_the_world_border_is_no_side():
    """A wall standing on the bottom border (y 0..6): it merges with the border
    into the free space's outer ring, whose extremes are the world's corners.
    Its sides are on the stretch off the border: the top end (open), and the
    foot, where it meets the border (closed: no way round) -- so the robot goes
    over the top though the foot is nearer."""
    world = WorldView.from_shapes((20.0, 20.0), 0.2, [Box(center=(10.0, 3.0), size=(0.4, 6.0))])
    q, goal = (9.4, 1.2), (13.0, 1.2)
    rings = _rings(world.free_space(0.2, merge="cascaded"))
    assert len(rings) == 1  # the outer ring, along the border and round the wall
    ring = rings[0]
    border = border_box(world, 0.2)
    assert border == pytest.approx((0.4, 0.4, 19.6, 19.6))
    sides = obstacle_sides(ring, q, goal, border)
    assert sides.span is not None and sides.right_closed and not sides.left_closed
    assert sides.left[1] == pytest.approx(6.4, abs=0.01)
    assert np.hypot(*(sides.right - q)) < np.hypot(*(sides.left - q))
    d = nearer_side_direction(ring, q, goal, border)
    assert _first_dy(ring, q, d) > 0  # up, to the open side
    # without the border known the sides would be world corners
    whole = obstacle_sides(ring, q, goal)
    assert whole.span is None and whole.left[1] == pytest.approx(19.6)
    walk = follow_wall_known(
        world, q, goal, step=0.1, offset=0.2, leave_below=3.5, tuning=Tuning(rules="paper")
    )
    assert walk.left and walk.points[:, 1].max() > 6.3
    res = plan(world, (6.0, 1.2), goal, Params(), "improved-apf", Tuning(rules="paper"))
    assert res.success and res.path[:, 1].max() > 6.3


# -------------------------------------------------------------- rules "ours" unchanged


def test_our_side_choice_is_the_exit_arc_one_as_before():
    """60 random stops of the packaged world: ``choose_side`` with the default
    rules picks what it picked before issue 29 (the string was recorded then);
    the paper's definition differs on some of them."""
    scn = load_scenario("paper_like")
    world = WorldView.for_case(scn, scn.cases[0])
    rings = _rings(world.free_space(0.2, merge="components"))
    rng = np.random.default_rng(29)
    pts = rng.uniform(0.5, 19.5, size=(400, 2))
    pts = pts[world.clearances(pts) > 0.2][:120]
    ours, paper = "", ""
    for i in range(0, len(pts) - 1, 2):
        q, g = pts[i], pts[i + 1]
        ring = blocking_ring(rings, q, g, reach=1.0)
        ours += "+" if choose_side(ring, q, g) == 1 else "-"
        paper += "+" if choose_side(ring, q, g, rules="paper") == 1 else "-"
    assert ours == "---+++-++---+-+++--++--+++-+-+-+-++-----+--+++--++++---+-+-+"
    assert sum(a != b for a, b in zip(ours, paper, strict=True)) >= 5  # measured 24


#: Plans of the rules "ours" recorded before issue 29: (planner, geodesic escape
#: on, [(path length, points, wall-follows) per case]).
OURS_BEFORE = {
    "paper_like": [
        (
            "improved-apf-rs",
            True,
            [
                (25.68095375476986, 5, 1),
                (16.44358206170907, 5, 1),
                (9.775796778444613, 8, 1),
                (18.554442123016344, 3, 0),
                (5.557258060504895, 3, 0),
                (12.381664679758446, 3, 0),
                (23.78175250454585, 6, 0),
                (17.486248793047483, 4, 1),
                (18.135411602727473, 4, 1),
                (12.7311071130752, 3, 1),
            ],
        ),
        (
            "improved-apf",
            False,
            [
                (29.453242094325933, 294, 1),
                (23.727730781409107, 237, 1),
                (17.13114233772383, 171, 1),
                (20.370299980963594, 205, 0),
                (5.766602358795906, 59, 0),
                (13.854095951725999, 140, 0),
                (33.23074720530752, 334, 0),
                (20.190182296490022, 201, 1),
                (19.859087085679757, 198, 1),
                (16.40292201560957, 164, 1),
            ],
        ),
        (
            "improved-apf-rs",
            False,
            [
                (27.187212455276924, 12, 1),
                (17.07869402990875, 6, 1),
                (9.881028317828024, 12, 1),
                (18.554442123016344, 3, 0),
                (5.557258060504895, 3, 0),
                (12.381664679758446, 3, 0),
                (23.78175250454585, 6, 0),
                (17.59366584626232, 3, 1),
                (18.230177959093716, 4, 1),
                (13.393504089931103, 6, 1),
            ],
        ),
    ],
    "maze": [
        (
            "improved-apf-rs",
            True,
            [(23.569596480220532, 17, 1), (19.058499870478215, 23, 1), (17.758004682031366, 14, 1)],
        ),
        (
            "improved-apf-rs",
            False,
            [(31.693224688448822, 25, 2), (22.383720383247642, 29, 2), (18.044864657433102, 29, 3)],
        ),
    ],
    "rooms": [
        (
            "improved-apf",
            False,
            [
                (14.162438188888498, 139, 3),
                (25.934842587677657, 255, 5),
                (13.81780982339034, 136, 2),
            ],
        ),
    ],
}


def _scenario(name: str):
    if name == "paper_like":
        return load_scenario("paper_like")
    if name == "maze":
        return family_scenario("maze", size=12.0, seed=2, n_cases=3)
    return family_scenario("rooms", size=12.0, seed=1, n_cases=3)


@pytest.mark.parametrize("name", sorted(OURS_BEFORE))
def test_our_plans_are_unchanged(name):
    """The rules "ours" plan as before issue 29 -- with the geodesic escape and,
    where the exit-arc side decides every escape, without it."""
    scn = _scenario(name)
    for planner, geodesic, expected in OURS_BEFORE[name]:
        without = frozenset() if geodesic else frozenset({"geodesic_escape"})
        s = dataclasses.replace(scn, tuning=dataclasses.replace(scn.tuning, without=without))
        got = []
        for case in s.cases:
            r = plan_case(s, case, planner)
            assert r.success, (name, planner, case.name, r.reason)
            got.append((r.path_length, len(r.path), r.wall_follows))
        assert [(n, w) for _, n, w in got] == [(n, w) for _, n, w in expected], (planner, got)
        assert [x for x, _, _ in got] == pytest.approx([x for x, _, _ in expected], rel=1e-12)
