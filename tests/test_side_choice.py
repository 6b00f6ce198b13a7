"""Fig. 7's shorter side: ``choose_side`` on a wall ring, ``shorter_side`` on a world.

A wall 0.4 m thick stands across the way from the robot (west of it) to the goal
(east of it), reaching further to one side than to the other. The exit point is
where the line robot->goal leaves the wall; the way round on the wall's shorter
side reaches it sooner, and a symmetric wall goes to +1.
"""

from __future__ import annotations

import numpy as np
import pytest
from shapely.geometry import LineString, Point
from shapely.geometry import box as rectangle

from apf_mujoco.planning.scenario import Box, Tuning
from apf_mujoco.planning.wall_following import choose_side, follow_wall_known, shorter_side
from apf_mujoco.planning.world import WorldView

Q = (9.8, 5.0)  # on the wall's west face
GOAL = (12.0, 5.0)
EXIT = (10.2, 5.0)  # where the line Q->GOAL leaves the wall (its east face)


def _ring(y_low: float, y_high: float, reverse: bool = False) -> LineString:
    coords = list(rectangle(9.8, y_low, 10.2, y_high).exterior.coords)  # counter-clockwise
    return LineString(coords[::-1] if reverse else coords)


def _steps_to(ring: LineString, q, target, direction: int, h: float = 0.01) -> int:
    """Steps of ``h`` along ``ring`` from ``q`` in ``direction`` until within ``h``
    of ``target``."""
    s0, L = ring.project(Point(q)), ring.length
    for k in range(int(L / h) + 2):
        if ring.interpolate((s0 + direction * k * h) % L).distance(Point(target)) < h:
            return k
    raise AssertionError("never reached the target")


def _first_dy(ring: LineString, q, direction: int, h: float = 0.05) -> float:
    s0 = ring.project(Point(q))
    return ring.interpolate((s0 + direction * h) % ring.length).y - q[1]


@pytest.mark.parametrize("reverse", [False, True])
@pytest.mark.parametrize(("y_low", "y_high", "down"), [(3.0, 9.0, True), (1.0, 7.0, False)])
def test_choose_side_takes_the_shorter_way_to_the_exit_point(y_low, y_high, down, reverse):
    ring = _ring(y_low, y_high, reverse)
    d = choose_side(ring, Q, GOAL)
    assert d in (1, -1)
    assert (_first_dy(ring, Q, d) < 0) == down  # towards the nearer end of the wall
    chosen, other = _steps_to(ring, Q, EXIT, d), _steps_to(ring, Q, EXIT, -d)
    assert chosen < other
    # the wall ends 2 m from the robot on the near side, 4 m on the far side
    assert chosen * 0.01 == pytest.approx(2 * 2.0 + 0.4, abs=0.02)
    assert other * 0.01 == pytest.approx(2 * 4.0 + 0.4, abs=0.02)


@pytest.mark.parametrize("reverse", [False, True])
def test_choose_side_symmetric_tie_goes_to_plus_one(reverse):
    ring = _ring(2.0, 8.0, reverse)
    assert _steps_to(ring, Q, EXIT, 1) == _steps_to(ring, Q, EXIT, -1)
    assert choose_side(ring, Q, GOAL) == 1


def test_choose_side_without_a_crossing_heads_for_the_wall_point_nearest_the_goal():
    # the goal is up-left: the line to it does not meet the wall, whose point
    # nearest the goal is high on the west face (the robot stands off the ring:
    # on it, the line would touch the ring at the robot)
    q = (9.7, 5.0)
    goal = (8.0, 8.5)
    for reverse in (False, True):
        ring = _ring(1.0, 9.0, reverse)
        d = choose_side(ring, q, goal)
        assert _first_dy(ring, q, d) > 0
        assert _steps_to(ring, q, (9.8, 8.5), d) < _steps_to(ring, q, (9.8, 8.5), -d)


# ------------------------------------------------------------------ in a world


def _world(y_low: float, y_high: float) -> WorldView:
    wall = Box(center=(10.0, (y_low + y_high) / 2), size=(0.4, y_high - y_low))
    return WorldView.from_shapes((20.0, 20.0), 0.2, [wall])


ROBOT = (9.4, 5.0)  # at clearance 0.2 (the wall offset) from the west face
TARGET = (13.0, 5.0)


def _walk(world: WorldView, direction: int):
    leave_below = float(np.hypot(TARGET[0] - ROBOT[0], TARGET[1] - ROBOT[1])) - 0.1
    return follow_wall_known(
        world, ROBOT, TARGET, step=0.1, offset=0.2, leave_below=leave_below, direction=direction
    )


@pytest.mark.parametrize(("y_low", "y_high", "down"), [(3.0, 9.0, True), (1.0, 7.0, False)])
def test_shorter_side_leaves_the_wall_sooner(y_low, y_high, down):
    world = _world(y_low, y_high)
    d = shorter_side(world, ROBOT, TARGET, offset=0.2, step=0.1)
    assert d in (1, -1)
    chosen, other = _walk(world, d), _walk(world, -d)
    assert chosen.left and other.left
    assert len(chosen.points) < len(other.points)  # measured 34 vs 73 steps
    assert (chosen.points[5, 1] < ROBOT[1]) == down
    # the wall-follower left to itself (direction 0) follows the same side
    assert _walk(world, 0).direction == d
    # every walked point keeps the wall clearance (up to the ring's polygon sides)
    assert world.clearances(chosen.points).min() >= 0.2 * 0.99


def test_shorter_side_symmetric_tie_goes_to_plus_one():
    world = _world(2.0, 8.0)
    assert shorter_side(world, ROBOT, TARGET, offset=0.2, step=0.1) == 1
    assert len(_walk(world, 1).points) == len(_walk(world, -1).points)


# ------------------------------------- the exit point is not the wall point nearest the goal

SLANT_GOAL = (12.0, 1.0)  # down-right: the line to it leaves the wall high on its east face


def test_choose_side_heads_for_where_the_line_leaves_not_for_the_point_nearest_the_goal():
    """The line (9.8, 5.5)->(12, 1) leaves the wall at (10.2, ~4.68): 8.2 m round
    the top, 8.6 m round the bottom. The wall point nearest the goal, (10.2, 1),
    is at the bottom: heading for it would turn the robot the other way."""
    q = (9.8, 5.5)
    exit_point = (10.2, 5.5 - 4.5 * 0.4 / 2.2)
    for reverse in (False, True):
        ring = _ring(1.0, 9.0, reverse)
        d = choose_side(ring, q, SLANT_GOAL)
        assert _first_dy(ring, q, d) > 0  # up, round the top
        chosen, other = _steps_to(ring, q, exit_point, d), _steps_to(ring, q, exit_point, -d)
        assert chosen * 0.01 == pytest.approx(3.5 + 0.4 + (9.0 - exit_point[1]), abs=0.02)
        assert other * 0.01 == pytest.approx(4.5 + 0.4 + (exit_point[1] - 1.0), abs=0.02)
        nearest = (10.2, 1.0)
        assert _steps_to(ring, q, nearest, -d) < _steps_to(ring, q, nearest, d)


def test_shorter_side_heads_for_where_the_line_leaves_not_for_the_point_nearest_the_goal():
    """The same in a world (rules "ours"): the wall (9.8, 1)-(10.2, 9) at clearance
    0.2 is a ring spanning x 9.4-10.6, y 0.6-9.4; the robot on it at (9.4, 7.5). The
    line to (12, 1) leaves the ring at (10.6, 4.5): 7.7 m round the top, 11.7 m
    round the bottom. The ring point nearest the goal, (10.6, 1), is 8.2 m round
    the bottom and 11.2 m round the top."""
    world = _world(1.0, 9.0)
    robot = (9.4, 7.5)
    d = shorter_side(world, robot, SLANT_GOAL, offset=0.2, step=0.1, tuning=Tuning())
    assert d in (1, -1)
    kw = dict(step=0.1, offset=0.2, leave_below=0.0, tuning=Tuning())
    walk = follow_wall_known(world, robot, SLANT_GOAL, direction=d, **kw)
    assert walk.points[5, 1] > robot[1] + 0.3  # up, round the top
    assert follow_wall_known(world, robot, SLANT_GOAL, **kw).direction == d
