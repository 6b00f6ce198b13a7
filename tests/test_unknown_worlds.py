"""Unknown and partially known worlds users bring, driven in MuJoCo (rules ``"ours"``).

The robot knows only the world's extent, its pose and the target (unknown), or
the static map but not the moving obstacles (partial); it sees with its ring of
72 rangefinders of 3 m. Rooms joined by doors, forests, mazes, grids and the
paper-like family are generated small (12 m), driven with contacts checked
every physics step, and the driven length is compared with the exact shortest
path on the known map. The escape on the map seen so far
(:mod:`apf_mujoco.planning.seen_map`) is what reaches rooms: switched off,
rules (a)-(d) alone circle the first room. The guards end a case early: an
unreachable goal is reported (not timed out) with the lap round it in the
result, and a robot that stands still ends with ``stalled``.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from apf_mujoco.bench.families import family_scenario
from apf_mujoco.bench.family_benchmark import visibility_shortest_path
from apf_mujoco.planning.replanning import Replanner
from apf_mujoco.planning.scenario import Tuning, load_scenario
from apf_mujoco.planning.world import static_map
from apf_mujoco.sim.episode import goal_winding_deg, run_episode

#: (family, seed, knowledge, bound on driven / shortest): measured 1.00-1.20 (seeds 0-2).
WORLDS = [
    ("rooms", 0, "unknown", 1.4),
    ("rooms", 1, "unknown", 1.4),
    ("forest", 0, "unknown", 1.3),
    ("forest", 1, "unknown", 1.3),
    ("grid", 1, "unknown", 1.5),
    ("paper_like", 0, "unknown", 1.3),
    ("rooms", 0, "partial", 1.3),
    ("maze", 1, "partial", 1.3),
    ("grid", 0, "partial", 1.3),
]


def _world(family: str, seed: int, knowledge: str, **options):
    return family_scenario(family, size=12.0, seed=seed, n_cases=2, knowledge=knowledge, **options)


def _shortest(scn, case) -> float:
    return visibility_shortest_path(static_map(scn), case.start, case.goal).length


@pytest.mark.parametrize(("family", "seed", "knowledge", "bound"), WORLDS)
def test_family_reached_from_sensing_without_contact(family, seed, knowledge, bound):
    scn = _world(family, seed, knowledge)
    for case in scn.cases:
        res = run_episode(scn, case)
        where = f"{scn.name} {case.name} {knowledge}"
        assert res.success, (where, res.reason, res.final_distance)
        assert not res.collided and res.contacts == [], where
        assert res.min_clearance > 0.0, where
        ratio = res.path_length / _shortest(scn, case)
        assert ratio <= bound, (where, ratio)
        assert res.sim_time_s < 0.5 * case.time_limit, where


def test_rooms_need_the_map_seen_so_far():
    """Rules (a)-(d) alone (``seen_map_escape`` off) go round the first room for
    most of the time the escape on the seen map needs to reach the goal."""
    scn = _world("rooms", 0, "unknown")
    case = dataclasses.replace(scn.cases[0], time_limit=40.0)
    on = run_episode(scn, case)
    off_scn = dataclasses.replace(scn, tuning=Tuning(without={"seen_map_escape"}))
    off = run_episode(off_scn, case)
    assert on.success and "seen" in on.wall_rules
    assert "seen" not in off.wall_rules
    assert not off.success or off.path_length > 2.0 * on.path_length, (
        off.reason,
        off.path_length,
        on.path_length,
    )


@pytest.mark.parametrize("knowledge", ["unknown", "partial"])
def test_moving_obstacles_across_the_way(knowledge):
    """Cylinders patrol across the doors and gaps the way takes; the robot still
    gets through without touching them or the walls."""
    scn = _world("rooms", 1, knowledge, movers=3)
    assert len(scn.moving_obstacles) >= 2
    for case in scn.cases:
        res = run_episode(scn, case)
        assert res.success, (case.name, res.reason)
        assert not res.collided and res.contacts == [], case.name


def test_paper_rules_keep_rules_a_to_d_alone():
    scn = _world("rooms", 0, "unknown")
    paper = Replanner(
        dataclasses.replace(scn, tuning=Tuning(rules="paper")), scn.cases[0], "improved-apf-rs"
    )
    assert paper.seen is None and paper.memory is not None and not paper.memory.evidence
    ours = Replanner(scn, scn.cases[0], "improved-apf-rs")
    assert ours.seen is not None and ours.memory.evidence


# --------------------------------------------------------------------- the guards


@pytest.fixture(scope="module")
def walled_in():
    return load_scenario("unreachable")


@pytest.mark.parametrize("rules", ["ours", "paper"])
def test_unreachable_goal_in_an_unknown_world_is_reported(walled_in, rules):
    """The goal sits in a sealed diamond. Seen from outside, the robot drives
    round it until the map seen so far (ours) or its lap of the wall (the
    paper's rules) shows the goal cut off, and says so well before the limit."""
    scn = dataclasses.replace(walled_in, tuning=Tuning(rules=rules))
    case = dataclasses.replace(scn.cases[0], knowledge="unknown", time_limit=120.0)
    res = run_episode(scn, case)
    assert not res.success and not res.collided
    assert res.reason == ("unreachable" if rules == "ours" else "wall_lap"), res.reason
    assert res.sim_time_s < 40.0, res.sim_time_s
    # the lap round the enclosure is in the result
    assert res.goal_winding_deg >= (180.0 if rules == "ours" else 360.0), res.goal_winding_deg
    assert res.to_json_dict()["goal_winding_deg"] == pytest.approx(res.goal_winding_deg)
    assert res.goal_winding_deg == pytest.approx(goal_winding_deg(np.array(res.path), case.goal))


def test_unreachable_goal_in_a_partial_world_is_reported_at_once(walled_in):
    case = dataclasses.replace(walled_in.cases[0], knowledge="partial")
    res = run_episode(walled_in, case)
    assert res.reason == "unreachable" and res.n_control_steps == 0 and not res.success


def test_a_stall_ends_early_with_its_reason():
    """The traditional APF stops in the U trap and never moves again: the case
    ends ``stalled`` once the robot has stood ``stalled_after_s``, not at the
    time limit."""
    scn = load_scenario("traps")
    case = dataclasses.replace(scn.case("u-trap"), knowledge="unknown")
    res = run_episode(scn, case, "apf")
    assert res.reason == "stalled" and not res.success and not res.collided
    limit = scn.tuning.stalled_after_s
    assert limit <= res.sim_time_s <= limit + 10.0, res.sim_time_s
    path = np.array(res.path)
    last = path[-int(limit * 20) :]  # 20 control steps per second
    assert np.hypot(*(last - last[-1]).T).max() <= 2 * scn.tuning.stalled_radius
    # the guard is what ends it: without it the robot stands there until the limit
    long = dataclasses.replace(scn, tuning=Tuning(stalled_after_s=1e4, stall_steps=10**6))
    res = run_episode(long, dataclasses.replace(case, time_limit=40.0), "apf")
    assert res.reason == "timeout"


def test_goal_winding():
    square = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0], [1.0, 0.0]])
    assert goal_winding_deg(square, (0.0, 0.0)) == pytest.approx(360.0)
    assert goal_winding_deg(square[:3], (0.0, 0.0)) == pytest.approx(180.0)
    assert goal_winding_deg(square, (5.0, 0.0)) == pytest.approx(0.0, abs=1e-9)
    assert goal_winding_deg(square[:1], (0.0, 0.0)) == 0.0
    assert math.isclose(goal_winding_deg(square[::-1], (0.0, 0.0)), 360.0)
