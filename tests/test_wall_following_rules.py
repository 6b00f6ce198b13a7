"""The four improved wall-following rules of Section 4.4 on small constructed scenes.

The robot stands at (5, 5) facing a wall across its way to the goal at (15, 5);
the scans are ideal ring scans (72 rays, 3 m) of the scene, and the planner's
view holds only the sensed points, as in an unknown world.
"""

from __future__ import annotations

import numpy as np
import pytest

from apf_mujoco.planning.perception import scan_obstacles, simulate_scan, visible_sides
from apf_mujoco.planning.scenario import Box, Tuning
from apf_mujoco.planning.wall_following import choose_side_sensed, follow_wall_sensed
from apf_mujoco.planning.world import WorldView

Q = np.array([5.0, 5.0])
GOAL = np.array([15.0, 5.0])


def _wall(y_low: float, y_high: float) -> Box:
    return Box(center=(6.0, (y_low + y_high) / 2), size=(0.4, y_high - y_low))


def _sensed(shapes):
    scan = simulate_scan(Q, shapes, 3.0, 72)
    pts, groups = scan_obstacles(scan)
    world = WorldView(size=(20.0, 20.0), robot_radius=0.2, points=pts, groups=groups, border=False)
    assert not world.has_geometry  # the planner sees points only
    return scan, world


def _choose(shapes, tendency=(1.0, 0.0), seed=0):
    scan, world = _sensed(shapes)
    return choose_side_sensed(
        world, scan, Q, GOAL, np.asarray(tendency), np.random.default_rng(seed)
    ), world


def _first_move(world, direction):
    wf = follow_wall_sensed(
        world,
        Q,
        GOAL,
        direction=direction,
        step=0.1,
        offset=0.2,
        leave_below=0.0,
        tuning=Tuning(contour_max_steps=20),
    )
    assert len(wf.points) >= 10
    return wf.points[9] - Q


def test_rule_a_one_side_in_range_goes_to_that_side():
    # the wall ends 1 m below the robot, and runs far beyond sensing range above
    choice, world = _choose([_wall(4.0, 30.0)])
    assert choice.rule == "a"
    assert _first_move(world, choice.direction)[1] < -0.3  # heads down, to the visible end


def test_rule_b_both_sides_in_range_goes_to_the_closer():
    choice, world = _choose([_wall(3.6, 5.8)])  # ends 1.4 m below, 0.8 m above
    assert choice.rule == "b"
    assert _first_move(world, choice.direction)[1] > 0.3  # the upper end is closer
    choice, world = _choose([_wall(4.3, 6.6)])  # now the lower end is closer
    assert choice.rule == "b"
    assert _first_move(world, choice.direction)[1] < -0.3


@pytest.mark.parametrize(("tendency", "up"), [((1.0, 0.6), True), ((1.0, -0.6), False)])
def test_rule_c_no_side_in_range_keeps_the_moving_tendency(tendency, up):
    choice, world = _choose([_wall(-30.0, 30.0)], tendency=tendency)
    assert choice.rule == "c"
    dy = _first_move(world, choice.direction)[1]
    assert (dy > 0.3) if up else (dy < -0.3)


def test_rule_d_perpendicular_tendency_picks_a_seeded_random_side():
    wall = [_wall(-30.0, 30.0)]
    picks = set()
    for seed in range(12):
        a, _ = _choose(wall, tendency=(1.0, 0.0), seed=seed)
        b, _ = _choose(wall, tendency=(1.0, 0.01), seed=seed)  # within 10 deg of the normal
        assert a.rule == b.rule == "d"
        assert a.direction == b.direction  # same seed, same choice
        picks.add(a.direction)
    assert picks == {-1, 1}  # both sides occur over seeds


def test_visible_sides_distinguish_an_edge_from_the_range_limit():
    scan = simulate_scan(Q, [_wall(4.0, 30.0)], 3.0, 72)
    cw, ccw = visible_sides(scan, GOAL - Q)
    assert cw.visible and cw.point[1] == pytest.approx(4.0, abs=0.15)
    assert not ccw.visible


def test_replanner_keeps_its_side_at_a_repeated_stop():
    """Rule (d) draws a random side; back at the same stop the side is kept."""
    from apf_mujoco.planning.replanning import Replanner
    from apf_mujoco.planning.scenario import scenario_from_dict

    scn = scenario_from_dict(
        {
            "format": 1,
            "name": "wall",
            "world": {"size": [20.0, 20.0]},
            "cases": [
                {"name": "c", "start": [5.0, 5.0], "goal": [15.0, 5.0], "knowledge": "unknown"}
            ],
        }
    )
    rp = Replanner(scn, scn.cases[0])

    class Alternating:  # successive draws pick opposite sides
        values = iter([0.1, 0.9, 0.9])

        def random(self):
            return next(self.values)

    rp.rng = Alternating()
    scan, world = _sensed([_wall(-30.0, 30.0)])
    for x in np.linspace(4.5, 5.0, 6):  # five moves straight at the wall: rule (d)
        rp.moves.record((x, 5.0))
    d = float(np.hypot(*(GOAL - Q)))
    first = rp._enter_wall(world, Q, GOAL, d, scan)
    again = rp._enter_wall(world, Q + np.array([0.0, 0.2]), GOAL, d, scan)
    elsewhere = rp._enter_wall(world, Q + np.array([0.0, 0.8]), GOAL, d, scan)
    assert first.rule == "d"
    assert again.direction == first.direction  # kept, although the draw said otherwise
    assert elsewhere.rule == "d"
    assert elsewhere.direction == -first.direction  # a new stop (0.8 m away) draws afresh
