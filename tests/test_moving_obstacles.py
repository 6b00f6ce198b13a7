"""Moving obstacles seen by the rangefinders (rules ``"ours"``): told apart from
walls, tracked, predicted, kept off -- without MuJoCo, then driven in it.

Switched off (``moving_prediction``), the robot meets a cylinder crossing its
way in the world families with movers; switched on, it lets it pass. Switched
off (``moving_clearance``), the velocity commands hold a cylinder that comes at
the robot as if it stood, and it runs the robot down; switched on, the robot
gives way. Switched off (``moving_wedge``), a box coming down the lane the robot
drives up is told from a wall only by the head-on test, too late, and hits it;
switched on, it is seen moving from afar and the robot keeps out of its way.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from apf_mujoco.bench.families import family_scenario
from apf_mujoco.planning import moving_obstacles as mo
from apf_mujoco.planning import replanning
from apf_mujoco.planning.perception import simulate_scan
from apf_mujoco.planning.scenario import Box, Cylinder, Tuning, scenario_from_dict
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


def _wedge_reference(h, prev, nxt, origins, bearings, reach, beyond):
    """:func:`mo._in_seen_wedge` as plain loops over every pair of neighbouring rays."""
    wedge = np.full((len(h), len(origins)), -1)
    for a, p in enumerate(h):
        for k, o in enumerate(origins):
            n = len(bearings[k])
            angle = np.r_[0.0, bearings[k][1:]] + bearings[k][0]
            phi = math.atan2(p[1] - o[1], p[0] - o[0])
            for i in range(n):
                j = (i + 1) % n
                s = (angle[j] - angle[i]) % (2 * math.pi)
                if (phi - angle[i]) % (2 * math.pi) >= s or s >= math.pi / 2:
                    continue  # not between these two rays (or they are too far apart)
                near = min(reach[k][i], reach[k][j]) * (math.cos(s / 2) - math.sin(s / 2))
                if near >= math.hypot(*(p - o)) + beyond:
                    wedge[a, k] = i
    return np.array([
        any(
            wedge[a, k] >= 0 and b >= 0 and wedge[b, k] >= 0 and wedge[b, k] != wedge[a, k]
            for k in range(len(origins))
            for b in (prev[a], nxt[a])
        )
        for a in range(len(h))
    ], dtype=bool)  # fmt: skip


def test_the_wedge_test_against_a_plain_loop():
    rng = np.random.default_rng(7)
    for _ in range(40):
        m, K, n = int(rng.integers(1, 20)), int(rng.integers(1, 5)), int(rng.integers(3, 40))
        h = rng.uniform(0.0, 4.0, (m, 2))
        origins = rng.uniform(0.0, 4.0, (K, 2))
        # rays in ring order, unevenly spread (a user's ring), from a random yaw
        a = np.sort(rng.uniform(0, 2 * math.pi, (K, n)), axis=1) + rng.uniform(-3, 3, (K, 1))
        bearings = np.array([mo.ring_bearings(np.c_[np.cos(r), np.sin(r)]) for r in a])
        reach = rng.uniform(0.5, 5.0, (K, n))
        prev = np.where(rng.random(m) < 0.8, np.arange(m) - 1, -1)
        nxt = np.where(rng.random(m) < 0.8, np.arange(1, m + 1), -1)
        nxt[-1] = -1
        got = mo._in_seen_wedge(h, prev, nxt, origins, bearings, reach, 0.15)
        want = _wedge_reference(h, prev, nxt, origins, bearings, reach, 0.15)
        assert np.array_equal(got, want)
    # rays out of ring order: no bearings, and the scan is left out of the wedge test
    assert len(mo.ring_bearings(np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0]]))) == 0


@pytest.mark.parametrize("n_rays", [36, 72])
def test_boxes_and_posts_driven_at_and_past_are_not_in_a_seen_wedge(n_rays, monkeypatch):
    """Static boxes seen while the robot drives at them, past their corners and
    round them (corners between the rays come nearer than the hits on their
    faces), and posts thinner than a gap between rays (hidden between two rays,
    then hit): the wedge test takes no hit for a moving one. (The head-on test,
    switched off here, takes a few single hits of corners and posts whose run
    links them to a wall behind; a single hit makes no track.)"""
    monkeypatch.setattr(mo, "_passed_head_on", lambda h, *_: np.zeros(len(h), dtype=bool))
    shapes = [Box((6.0, 6.0), (1.0, 1.0), 0.4), Box((3.0, 8.5), (2.0, 0.4))]
    shapes += [Cylinder((8.5, 3.5), 0.3)]
    shapes += [Cylinder((0.8 + 0.9 * i, 5.0), 0.05) for i in range(3)]  # a row of thin posts
    for path in (
        np.c_[np.linspace(1.0, 4.6, 80), np.linspace(1.5, 6.0, 80)],  # at the box's corner
        np.c_[np.linspace(1.0, 11.0, 160), np.full(160, 4.2)],  # past the posts and the box
        6.0 + 1.5 * np.c_[np.cos(np.linspace(0, 6, 160)), np.sin(np.linspace(0, 6, 160))],
    ):
        movers = mo.MovingObstacles(SIZE)
        for k, q in enumerate(path):
            scan = simulate_scan(q, shapes, 3.0, n_rays, world_size=SIZE)
            assert not movers.moving_hits(scan, 0.05 * k).any(), (k, q)


def _head_on_box_scans(n_rays: int):
    """A 0.6 x 0.4 m box coming down at 0.5 m/s at a robot driving up at it at 0.7 m/s
    (36 rays of 2.5 m: the world of ``tests/test_sim_scene.py``'s patrol, unknown)."""
    for k in range(60):
        t = 0.05 * k
        q = np.array([7.9 + 0.016 * k, 4.0 + 0.031 * k])
        box = Box((8.0, 8.2 - 0.5 * t), (0.6, 0.4), 0.3)
        yield t, simulate_scan(q, [box], 2.5, n_rays, world_size=SIZE)


def test_a_box_coming_head_on_is_seen_moving_from_afar():
    """The box's rays never pass near its new hits (the robot drives along them),
    so the head-on test alone sees it move only when it is near; the wedge test
    sees it well before."""

    def first_seen_gap(wedge: bool) -> float:
        movers = mo.MovingObstacles(SIZE, wedge=wedge)
        for t, scan in _head_on_box_scans(36):
            if movers.moving_hits(scan, t).sum() >= mo.MIN_HITS:
                return float(scan.distances[scan.hit].min())  # from the robot's centre
        return 0.0

    assert first_seen_gap(True) > 1.4  # 1.59 m
    assert first_seen_gap(False) < 1.2  # 0.98 m


def _patrol_world():
    """10 x 8 m, a box patrolling x = 8 at 0.5 m/s across the way to the goal;
    36 rays of 2.5 m. Unknown, the robot drives up the box's lane as it comes back."""
    return scenario_from_dict({
        "format": 1, "name": "patrol", "world": {"size": [10.0, 8.0]},
        "robot": {"radius": 0.35, "max_speed": 0.7}, "sensing": {"range": 2.5, "rays": 36},
        "obstacles": [
            {"type": "box", "center": [5.0, 4.0], "size": [2.0, 1.0], "yaw": 0.5},
            {"type": "cylinder", "center": [2.0, 6.0], "radius": 0.5},
        ],
        "moving_obstacles": [{
            "type": "box", "size": [0.6, 0.4], "yaw": 0.3, "path": [[8, 1], [8, 7]],
            "speed": 0.5, "loop": True,
        }],
        "cases": [{"name": "c", "start": [1.0, 1.0], "goal": [9.0, 7.0], "knowledge": "unknown"}],
    })  # fmt: skip


def test_the_wedge_test_is_what_keeps_the_robot_off_a_box_coming_down_its_lane():
    """Unknown, 36 rays: told by the head-on test alone (``moving_wedge`` off), the
    box coming back down its lane is seen moving 0.5 m away and hits the robot,
    which braked in the lane; with the wedge test the robot keeps out of its way."""
    scn = _patrol_world()
    on = run_episode(scn, scn.cases[0])
    assert on.success and not on.collided and on.contacts == [], on.reason
    off = run_episode(
        dataclasses.replace(scn, tuning=Tuning(without={"moving_wedge"})), scn.cases[0]
    )
    assert off.collided and any("moving_obstacle" in g for pair in off.contacts for g in pair)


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


def test_giving_way_is_what_keeps_the_robot_off_a_cylinder_that_comes_at_it(monkeypatch):
    """In MuJoCo, a cylinder coming head-on at 0.8 m/s down the robot's line, and
    a planner whose every way is the straight line to the goal (patched in: the
    generated worlds' planner now gets out of the way in time without this
    mechanism): the velocity commands must hold the approach *relative* to the
    cylinder (``moving_clearance``), backing off ahead of it, to the filter's
    gap; without, the robot drives into it."""
    scn = scenario_from_dict({
        "format": 1, "name": "head-on", "world": {"size": [14.0, 6.0]},
        "robot": {"radius": 0.2}, "sensing": {"range": 3.0, "rays": 72},
        "obstacles": [],
        "moving_obstacles": [{
            "type": "cylinder", "radius": 0.3, "path": [[13.5, 3.0], [4.0, 3.0]],
            "speed": 0.8, "loop": True,
        }],
        "cases": [{
            "name": "c", "start": [1.0, 3.0], "goal": [9.0, 3.0], "knowledge": "unknown",
            "time_limit": 14.0,
        }],
    })  # fmt: skip
    update = replanning.Replanner.update

    def straight(self, t, q, target, scan=None):
        res = update(self, t, q, target, scan)
        if res.ends_episode:
            return res
        return dataclasses.replace(res, path=np.array([np.asarray(q, float), target]))

    monkeypatch.setattr(replanning.Replanner, "update", straight)
    on = run_episode(scn, scn.cases[0])
    assert not on.collided and on.contacts == [] and on.reason == "timeout", on.reason
    assert on.path_length > 8.0  # it drove up to the cylinder and back off before it
    off = run_episode(
        dataclasses.replace(scn, tuning=Tuning(without={"moving_clearance"})), scn.cases[0]
    )
    assert off.collided and any("moving_obstacle" in g for pair in off.contacts for g in pair)
