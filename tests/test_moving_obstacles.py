"""Moving obstacles seen by the rangefinders (rules ``"ours"``): told apart from
walls, tracked, predicted, kept off -- without MuJoCo, then driven in it.

Switched off (``moving_prediction``), the robot meets a cylinder crossing its
way in the world families with movers; switched on, it lets it pass. Switched
off (``moving_clearance``), the velocity commands hold a cylinder that comes at
the robot as if it stood, and it runs the robot down; switched on, the robot
gives way.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from apf_mujoco.bench.families import family_scenario
from apf_mujoco.planning import moving_obstacles as mo
from apf_mujoco.planning.perception import simulate_scan
from apf_mujoco.planning.scenario import Box, Cylinder, Tuning
from apf_mujoco.planning.world import WorldView
from apf_mujoco.sim.episode import run_episode

SIZE = (12.0, 12.0)


def test_walls_seen_while_driving_past_them_do_not_move():
    """A robot driving along a corridor sees its walls from ever new places: the
    rays that graze a wall pass close to its points before their hit, and must
    not make the wall a moving obstacle."""
    walls = [Box((6.0, 4.0), (10.0, 0.2)), Box((6.0, 6.0), (10.0, 0.2)), Cylinder((9.0, 5.0), 0.2)]
    movers = mo.MovingObstacles(SIZE)
    moving = 0
    for k, x in enumerate(np.linspace(1.0, 7.0, 120)):
        scan = simulate_scan((x, 5.0 + 0.3 * math.sin(k / 7)), walls, 3.0, 72, world_size=SIZE)
        moving += int(movers.moving_hits(scan, 0.05 * k).sum())
    assert moving == 0


def test_a_crossing_cylinder_is_tracked_and_predicted():
    """The moving hits of a cylinder crossing at 0.4 m/s (what a partial world
    sees: the hits its map does not explain) give one track, its velocity, and
    a sweep ahead of it (and as far as it could turn back), not farther behind."""
    movers = mo.MovingObstacles(SIZE)
    here = np.array([3.0, 6.0])
    v = np.array([0.0, 0.4])
    for k in range(30):
        t = 0.05 * k
        c = np.array([5.0, 4.5]) + v * t
        scan = simulate_scan(here, [Cylinder(tuple(c), 0.25)], 3.0, 72)
        sweep = movers.update(scan.points[scan.hit], t)
    (track,) = movers.tracks
    speed = float(np.hypot(*track.velocity))
    # the least-squares slope of the centroids over VELOCITY_WINDOW_S
    assert 0.3 < speed < 0.5 and track.velocity @ v / (speed * 0.4) > math.cos(0.3), track.velocity
    rows = movers.seen_now(0.05 * 29)  # what the velocity commands give way to
    assert rows.shape == (len(track.points), 5) and np.allclose(rows[:, 2:4], track.velocity)
    assert len(movers.seen_now(0.05 * 30)) == 0  # not seen at a later time
    c_now = np.array([5.0, 4.5]) + v * 0.05 * 29
    front = c_now - np.array([0.25, 0.0])  # the side the robot sees
    ahead = front + track.velocity * mo.HORIZON_S
    assert np.hypot(*(sweep - ahead).T).min() < 0.15  # where it goes
    # where it might turn to within TURN_S (a patrol turns back), not farther
    back = front - track.velocity / speed * speed * mo.TURN_S
    assert np.hypot(*(sweep - back).T).min() < 0.15
    assert np.hypot(*(sweep - (front - v / 0.4 * (speed * mo.TURN_S + 0.8))).T).min() > 0.3
    assert movers.near(here, 0.05 * 29, 3.0)
    assert not movers.near(here + np.array([0.0, 8.0]), 0.05 * 29, 3.0)
    # a track not seen for a while is dropped, and so is its sweep
    assert len(movers.update(np.zeros((0, 2)), 0.05 * 29 + 2.0)) == 0 and not movers.tracks


def test_the_head_on_test_against_a_plain_loop():
    rng = np.random.default_rng(5)
    for _ in range(30):
        m, K, n = int(rng.integers(1, 20)), int(rng.integers(1, 5)), int(rng.integers(4, 40))
        h = rng.uniform(0.0, 4.0, (m, 2))
        tangent = rng.normal(size=(m, 2))
        tangent[rng.random(m) < 0.3] = 0.0
        norm = np.hypot(*tangent.T)
        tangent = np.where(norm[:, None] > 0, tangent / np.maximum(norm, 1e-9)[:, None], 0.0)
        origins = rng.uniform(0.0, 4.0, (K, 2))
        a = rng.uniform(0, 2 * math.pi, (K, n))
        dirs = np.stack([np.cos(a), np.sin(a)], axis=-1)
        reach = rng.uniform(0.5, 5.0, (K, n))
        got = mo._passed_head_on(h, tangent, origins, dirs, reach, 0.3, 0.2, 0.4)
        want = np.zeros(m, dtype=bool)
        for i in range(m):
            for k in range(K):
                for r in range(n):
                    rel = h[i] - origins[k]
                    u = dirs[k, r]
                    along = rel @ u
                    lateral = abs(rel[0] * u[1] - rel[1] * u[0])
                    if along <= 0 or along + 0.2 > reach[k, r] or lateral > 0.3:
                        continue
                    if (
                        not tangent[i].any()
                        or abs(u[0] * tangent[i, 1] - u[1] * tangent[i, 0]) >= 0.4
                    ):
                        want[i] = True
        assert np.array_equal(got, want)


def test_evasion_steps_out_of_the_sweep_and_not_into_a_wall():
    wall = np.column_stack([np.linspace(0.0, 12.0, 241), np.full(241, 5.0)])  # y = 5
    sweep = np.column_stack([np.full(20, 6.0), np.linspace(5.5, 7.5, 20)])  # x = 6, above it
    pts = np.vstack([wall, sweep])
    view = WorldView(SIZE, 0.2, points=pts, groups=np.r_[np.zeros(241), np.ones(20)], border=True)
    static = WorldView(SIZE, 0.2, points=wall, groups=np.zeros(241), border=True)
    q = np.array([6.1, 6.0])
    assert view.clearance(q) < 0
    out = mo.evasion(view, static, q, 0.1)
    assert out is not None and np.allclose(out[0], q)
    assert view.clearance(out[-1]) >= mo.EVASION_CLEAR
    assert static.segment_clearance(q, out[-1]) >= 0.0
    assert out[-1][1] > 5.0  # not through the wall
    # kept while it stays out of the sweep
    again = mo.evasion(view, static, q + np.array([0.01, 0.0]), 0.1, kept=out[-1])
    assert np.allclose(again[-1], out[-1])


@pytest.mark.parametrize(
    ("family", "size", "seed", "knowledge", "case"),
    [("paper_like", 12.0, 2, "partial", 0), ("forest", 12.0, 0, "unknown", 1)],
)
def test_prediction_is_what_keeps_the_robot_off_a_crossing_cylinder(
    family, size, seed, knowledge, case
):
    scn = family_scenario(family, size=size, seed=seed, n_cases=2, knowledge=knowledge, movers=2)
    c = scn.cases[case]
    on = run_episode(scn, c)
    assert on.success and not on.collided and on.contacts == [], on.reason
    off = run_episode(dataclasses.replace(scn, tuning=Tuning(without={"moving_prediction"})), c)
    assert off.collided and any("moving_obstacle" in g for pair in off.contacts for g in pair)


@pytest.mark.parametrize(
    ("family", "size", "seed", "case"),
    [("forest", 20.0, 2, 1), ("rooms", 20.0, 0, 0)],
)
def test_giving_way_is_what_keeps_the_robot_off_a_cylinder_that_comes_at_it(
    family, size, seed, case
):
    """Unknown worlds where a patrolling cylinder comes at the robot faster than the
    planner's way round its sweep takes it off: the velocity commands must hold
    the approach *relative* to the cylinder (``moving_clearance``)."""
    scn = family_scenario(family, size=size, seed=seed, n_cases=2, knowledge="unknown", movers=2)
    c = scn.cases[case]
    on = run_episode(scn, c)
    assert on.success and not on.collided and on.contacts == [], on.reason
    off = run_episode(dataclasses.replace(scn, tuning=Tuning(without={"moving_clearance"})), c)
    assert off.collided and any("moving_obstacle" in g for pair in off.contacts for g in pair)
