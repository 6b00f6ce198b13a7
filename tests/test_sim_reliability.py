"""No generated world's plan is driven into contact (issue: MuJoCo reliability).

* Generated worlds (what ``generate --seed S --cases 4`` writes; seed 3 case c3 is the
  issue's plan with a clearance of 0.00015 m that used to end on ``obstacle_2``): every
  successful plan of ``improved-apf-rs`` and ``improved-apf`` is driven in MuJoCo with
  no contact and a measured clearance > 0; it reaches the goal, or -- the one expected
  failure -- times out on a plan too long for the time limit.
* A hand-made razor-thin path (10 um from a cylinder) collides without the tracker's
  clearance filter and is driven without contact with it.
* The trap cases ``collinear`` and ``u-trap`` (APF points back and forth between 4.0
  and 4.1 m) reach the goal with ``improved-apf``, with and without loop cutting.
* A 200 m world (the top-down camera once needed fovy >= 180) builds and runs.

Measured (HEAD planner, seeds 0-29 x 4 cases x both planners, 238 driven plans):
0 contacts (before the fix: seed 3 c3 collided with both planners), least clearance
5.1 mm with loop cutting and the filter, 1.35 mm with the filter alone (it holds the
robot ``SAFETY_GAP`` = 1 mm off), largest deviation from the followed path 22 mm; all
reached the goal except seed 3 c4 (a 110 m plan, 120 s limit: timeout). 240 straight
paths *through* random obstacles at 0.5, 1 and 2 m/s: 0 contacts, least gap 0.98 mm.
"""

from __future__ import annotations

import math
from functools import cache

import mujoco
import numpy as np
import pytest
from conftest import example_scenario

from apf_mujoco.bench.random_worlds import random_scenario
from apf_mujoco.planning.planners import PlanResult, plan_case
from apf_mujoco.planning.scenario import scenario_from_dict
from apf_mujoco.planning.world import WorldView
from apf_mujoco.sim.controller import SAFETY_GAP
from apf_mujoco.sim.episode import EpisodeResult, run_episode
from apf_mujoco.sim.scene import build_scene, top_down_height

SEEDS = range(12)  # includes seed 3 (the issue's world)
N_CASES = 4
PLANNERS = ("improved-apf-rs", "improved-apf")
#: A plan that needs more than this share of max_speed * time_limit may time out
#: (corners and the final approach are slower); any shorter plan must reach the goal.
DRIVABLE_SHARE = 0.8


@cache
def _world(seed: int):
    return random_scenario(seed, n_obstacles=(5, 40), n_cases=N_CASES)


@cache
def _drive(seed: int, case_index: int, planner: str) -> tuple[PlanResult, EpisodeResult | None]:
    scn = _world(seed)
    case = scn.cases[case_index]
    plan = plan_case(scn, case, planner)
    if not plan.success:
        return plan, None
    return plan, run_episode(scn, case, planner, plan=plan)


@pytest.mark.parametrize("planner", PLANNERS)
@pytest.mark.parametrize("seed", SEEDS)
def test_generated_world_plans_are_driven_without_contact(seed, planner):
    scn = _world(seed)
    for i, case in enumerate(scn.cases):
        plan, res = _drive(seed, i, planner)
        if res is None:  # nothing to drive: the planner said why
            assert plan.reason, (seed, case.name)
            continue
        where = (seed, case.name, planner)
        assert plan.min_clearance(WorldView.for_case(scn, case)) >= -1e-9, where
        assert not res.collided and res.contacts == [], (where, res.contacts)
        assert res.min_clearance > 0.0, (where, res.min_clearance)
        if res.success:
            assert res.reason == "" and res.final_distance <= 0.1, where
        else:
            assert res.reason == "timeout", (where, res.reason)
            budget = DRIVABLE_SHARE * scn.robot.max_speed * case.time_limit
            assert plan.path_length > budget, (where, plan.path_length, budget)


def test_the_issue_plan_is_driven_without_contact_even_uncut():
    # seed 3, c3: the plan passes obstacle_2 0.15 mm off; driven as planned (no loop
    # cutting), the clearance filter alone keeps the robot off it
    scn = _world(3)
    case = scn.cases[2]
    for planner in PLANNERS:
        plan, _ = _drive(3, 2, planner)
        assert plan.success
        res = run_episode(scn, case, planner, plan=plan, cut_loops=False)
        assert not res.collided and res.contacts == [], (planner, res.contacts)
        assert res.min_clearance > 0.0
        assert res.success, (planner, res.reason)


def _razor_thin():
    """A world with a cylinder and a path around it whose chords pass 10 um off it
    (in C-space): a polygon circumscribing the grown cylinder."""
    radius, gap, n = 1.0, 1e-5, 12
    scn = scenario_from_dict(
        {
            "format": 1,
            "name": "razor-thin",
            "world": {"size": [10.0, 6.0]},
            "obstacles": [{"type": "cylinder", "center": [5.0, 3.0], "radius": radius}],
            "cases": [{"name": "c", "start": [2.0, 3.0], "goal": [8.0, 3.0]}],
        }
    )
    rho = (radius + scn.robot.radius + gap) / math.cos(math.pi / (2 * n))
    ang = np.linspace(math.pi, 0.0, n + 1)
    arc = np.c_[5.0 + rho * np.cos(ang), 3.0 + rho * np.sin(ang)]
    path = np.vstack([[2.0, 3.0], arc, [8.0, 3.0]])
    clear = WorldView.for_case(scn, scn.cases[0]).path_clearances(path).min()
    assert 0.0 < clear < 2e-5
    return scn, PlanResult("improved-apf-rs", True, "", path, path, 0.0)


def test_razor_thin_path_collides_without_the_clearance_filter():
    scn, plan = _razor_thin()
    res = run_episode(scn, scn.cases[0], plan=plan, clearance_filter=False)
    # measured: the corners are cut by ~5 mm, into the cylinder
    assert res.collided and res.contacts == [("robot/disc", "obstacle_0")]


def test_razor_thin_path_is_driven_without_contact_with_the_filter():
    scn, plan = _razor_thin()
    res = run_episode(scn, scn.cases[0], plan=plan)
    assert res.success and not res.collided, (res.reason, res.contacts)
    # measured: least clearance 1.6 mm, largest deviation 20 mm
    assert res.min_clearance >= 0.5 * SAFETY_GAP
    assert res.max_deviation_from_plan < 0.05


@pytest.mark.parametrize("cut_loops", [True, False])
@pytest.mark.parametrize("case_name", ["collinear", "u-trap"])
def test_back_and_forth_apf_points_are_driven_to_the_goal(case_name, cut_loops):
    scn = example_scenario("traps")
    case = scn.case(case_name)
    plan = plan_case(scn, case, "improved-apf")
    assert plan.success
    pts = np.asarray(plan.path)
    # the plan does go back and forth: some step reverses the one before it
    steps = np.diff(pts, axis=0)
    assert np.any(np.einsum("ij,ij->i", steps[:-1], steps[1:]) < 0.0)
    res = run_episode(scn, case, "improved-apf", plan=plan, cut_loops=cut_loops)
    assert res.success, res.reason
    assert not res.collided and res.min_clearance > 0.0
    # measured (cut / uncut): collinear 12.5 / 14.1 s, u-trap 19.1 / 20.1 s
    assert res.sim_time_s < 30.0


@pytest.mark.parametrize("width", [179.2, 200.0])
def test_a_large_world_builds_and_runs(width):
    scn = scenario_from_dict(
        {
            "format": 1,
            "name": "large",
            "world": {"size": [width, width]},
            "obstacles": [{"type": "box", "center": [101.0, 100.0], "size": [0.6, 2.0]}],
            "cases": [{"name": "c", "start": [99.0, 100.0], "goal": [103.0, 100.5]}],
        }
    )
    case = scn.cases[0]
    scene = build_scene(scn, case)
    cam = mujoco.mj_name2id(scene.model, mujoco.mjtObj.mjOBJ_CAMERA, "top_down")
    assert scene.model.cam_projection[cam] == mujoco.mjtProjection.mjPROJ_ORTHOGRAPHIC
    # the whole world from above: a visible height the compiler would reject (>= 180)
    assert float(scene.model.cam_fovy[cam]) == pytest.approx(top_down_height(width, width))
    assert float(scene.model.cam_fovy[cam]) >= 180.0 - 1e-9
    res = run_episode(scn, case, scene=scene)
    assert res.success and not res.collided, res.reason


@pytest.mark.parametrize(
    ("start", "goal"),
    [((0.2, 0.2), (5.0, 5.0)), ((9.8, 9.8), (5.0, 5.0)), ((0.2, 5.0), (9.8, 5.0))],
)
def test_starts_and_goals_touching_the_border_are_driven(start, goal):
    """SCENARIO.md allows a start or goal exactly ``robot.radius`` from the
    border; MuJoCo reports such a corner start at -2e-13 m overlap, which is no
    contact. The robot drives off and arrives without one."""
    scn = scenario_from_dict(
        {
            "format": 1,
            "name": "border",
            "world": {"size": [10.0, 10.0]},
            "cases": [{"name": "c", "start": list(start), "goal": list(goal)}],
        }
    )
    res = run_episode(scn, scn.cases[0], "improved-apf-rs")
    assert res.success and not res.collided, (res.reason, res.contacts)
    assert res.min_clearance >= -1e-9


def test_a_real_overlap_is_still_a_collision():
    scn = scenario_from_dict(
        {
            "format": 1,
            "name": "overlap",
            "world": {"size": [10.0, 10.0]},
            "cases": [{"name": "c", "start": [5.0, 5.0], "goal": [8.0, 5.0]}],
        }
    )
    scene = build_scene(scn, scn.cases[0])
    scene.data.qpos[0] = 0.199 - 5.0  # 1 mm into the west wall (qpos is relative to the start)
    mujoco.mj_forward(scene.model, scene.data)
    assert scene.in_collision() and ("robot/disc", "wall_west") in scene.robot_contacts()


# ------------------------------------------------ unknown worlds: corners between rays


def _warehouse_grid(size: float, seed: int):
    """A warehouse as an occupancy grid of 0.5 m cells (what an imported map gives):
    shelves 1-2 cells deep and 4-15 long in rows, aisles of 1-3 cells (1.25-3.75
    robot widths for the 0.2 m robot), 2 % loose cells as clutter, a wall round it;
    unknown knowledge. Every box corner is a corner the 72 rays can fall either
    side of. Two cases by :func:`place_cases`; ``None`` if there are none."""
    from apf_mujoco.bench.families.family import CANDIDATES, Common, random_points
    from apf_mujoco.bench.families.solvable_cases import place_cases
    from apf_mujoco.bench.world_generation import scenario_data
    from apf_mujoco.planning.occupancy import cells_to_boxes

    rng = np.random.default_rng(seed)
    cell, r = 0.5, 0.2
    n = int(size // cell)
    occ = np.zeros((n, n), bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    y = 2
    while y < n - 3:
        depth, x = int(rng.integers(1, 3)), 2
        while x < n - 3:
            length = int(rng.integers(4, 16))
            occ[x : min(x + length, n - 2), y : y + depth] = True
            x += length + int(rng.integers(1, 4))
        y += depth + int(rng.integers(1, 4))
    occ |= rng.random((n, n)) < 0.02
    boxes = list(cells_to_boxes(occ, cell, origin=(0.0, 0.0)))
    common = Common(size, r, margin=0.05, separation=0.5, max_tries=1, knowledge="unknown")
    world = WorldView.from_shapes((size, size), r, boxes)
    cases = place_cases(rng, world, random_points(rng, size, r, CANDIDATES), common, 2)
    assert cases is not None
    name = f"warehouse-grid-{size:g}m-seed{seed}"
    data = scenario_data(name, (size, size), r, boxes, cases, "unknown", ())
    return scenario_from_dict(data, source="<warehouse grid>")


def _without(scn, *mechanisms: str):
    from dataclasses import replace

    return replace(scn, tuning=replace(scn.tuning, without=frozenset(mechanisms)))


def _city(size: float, seed: int):
    from apf_mujoco.bench.families import family_scenario

    return family_scenario("city", size=size, seed=seed, n_cases=2, knowledge="unknown")


#: Unknown worlds with box corners the rays fall either side of: (world, case,
#: least clearance (m) measured). The 14 m warehouse grids of seeds 7 and 9 came
#: within 0.8 mm of a corner, and into contact, while the velocity commands kept
#: off the current hits alone (:func:`test_seen_clearance_is_what_keeps_off_the_corners`).
SENSED_CORNER_CASES = {
    "warehouse-grid-14m-seed9-c2": (lambda: _warehouse_grid(14.0, 9), "c2", 0.019),
    "warehouse-grid-14m-seed7-c2": (lambda: _warehouse_grid(14.0, 7), "c2", 0.032),
    "city-40m-seed1-c2": (lambda: _city(40.0, 1), "c2", 0.19),
}


@cache
def _sensed_corner_run(name: str) -> EpisodeResult:
    make, case, _ = SENSED_CORNER_CASES[name]
    scn = make()
    return run_episode(scn, scn.case(case))


@pytest.mark.parametrize("name", SENSED_CORNER_CASES)
def test_unknown_worlds_with_corners_between_rays_are_driven_without_contact(name):
    """Driven in MuJoCo with rangefinders only (72 rays of 3 m), contacts checked
    every physics step: the goal is reached with no contact, and the least
    clearance keeps the 5 mm the velocity commands hold off every sensed point."""
    ep = _sensed_corner_run(name)
    assert ep.success and not ep.collided, (ep.reason, ep.min_clearance)
    assert ep.min_clearance >= 0.005


def test_seen_clearance_is_what_keeps_off_the_corners():
    """The 14 m warehouse grid of seed 9, case c2: with the velocity commands held
    off only the current hits (``seen_clearance`` off), a box corner between two
    rays is touched; with it, the robot reaches the goal and keeps 5 mm and more."""
    scn = _warehouse_grid(14.0, 9)
    case = scn.case("c2")
    off = run_episode(_without(scn, "seen_clearance"), case)
    assert off.collided or off.min_clearance < 0.002, off.min_clearance
    on = _sensed_corner_run("warehouse-grid-14m-seed9-c2")
    assert on.success and not on.collided and on.min_clearance >= 0.005


def _dense_grid(seed: int):
    """The families' dense grid (0.45 m cells, 25 % blocked; robot radius 0.2: its
    one-cell gaps are 0.05 m of free C-space, half the seen map's 0.1 m cell)."""
    from apf_mujoco.bench.families import family_scenario

    return family_scenario("dense_grid", size=20.0, seed=seed, n_cases=2, knowledge="partial")


@pytest.mark.parametrize(("seed", "case"), [(0, "c2")])
def test_finer_grid_is_what_finds_a_partial_worlds_passage_narrower_than_the_cells(seed, case):
    """A partially known dense grid: the seen map's grid does not connect start and
    goal; the static map's finer grids do (as a known map's). Off, rules (a)-(d)
    follow walls round the cells until the time limit; on, the goal is reached
    without contact in about 20 s."""
    from dataclasses import replace

    scn = _dense_grid(seed)
    c = replace(scn.case(case), time_limit=60.0)
    on = run_episode(scn, c)
    assert on.success and not on.collided and on.contacts == [], on.reason
    assert on.sim_time_s < 40.0
    off = run_episode(_without(scn, "finer_grid"), c)
    assert not off.success and off.reason in ("timeout", "stalled", "wall_lap"), off.reason
