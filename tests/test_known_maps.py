"""Known maps users bring: mazes, rooms, dense grids, forests, the paper-like world.

The default rules (``ours``, :mod:`apf_mujoco.planning.geodesic`) solve every
case of small seeded instances of each family near the optimum; the clearance
of every path is checked independently of the planner's kernels (shapely); the
paper's rules (``--rules paper``) fail or detour on mazes; and each mechanism of
the rules ``ours`` is needed: switching it off makes its test fail.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from apf_mujoco.bench.families import FAMILIES, family_scenario
from apf_mujoco.bench.family_benchmark import judge_path, visibility_shortest_path
from apf_mujoco.cli import main as cli_main
from apf_mujoco.planning.planners import plan_case, warm_up
from apf_mujoco.planning.scenario import Box, Params, Tuning
from apf_mujoco.planning.world import WorldView


@pytest.fixture(scope="module", autouse=True)
def _compiled():
    warm_up()


def _with(scn, **tuning):
    return dataclasses.replace(scn, tuning=dataclasses.replace(scn.tuning, **tuning))


def _ratios(scn, planner="improved-apf-rs"):
    """Per case: (success, length / shortest, independent clearance)."""
    out = []
    for case in scn.cases:
        world = WorldView.for_case(scn, case)
        best = visibility_shortest_path(world, case.start, case.goal)
        assert best.reachable, f"{scn.name}/{case.name}: generated unsolvable"
        res = plan_case(scn, case, planner)
        if not res.success:
            out.append((False, np.inf, np.nan))
            continue
        ok, why, clear = judge_path(scn, case.start, case.goal, res.path)
        assert ok, f"{scn.name}/{case.name}: {why} (clearance {clear:.4f})"
        out.append((True, res.path_length / best.length, clear))
    return out


#: (mean, max) of length / shortest over the instances below; measured with
#: the default rules at 1.02-1.07 (mean) and <= 1.12 (max).
BOUNDS = {
    "maze": (1.10, 1.16),
    "rooms": (1.08, 1.15),
    "grid": (1.10, 1.18),
    "forest": (1.08, 1.15),
    "paper_like": (1.06, 1.12),
    "warehouse": (1.08, 1.12),  # measured 1.035 / 1.058
    "city": (1.06, 1.10),  # 1.026 / 1.044
    "cave": (1.06, 1.12),  # 1.000 / 1.000 (12 m caves are open)
    "dense_grid": (1.10, 1.18),  # 1.064 / 1.131
}


@pytest.mark.parametrize("family", FAMILIES)
def test_default_rules_solve_every_case_near_the_optimum(family):
    rows = []
    for seed in (1, 2):
        rows += _ratios(family_scenario(family, size=12.0, seed=seed, n_cases=3))
    assert all(ok for ok, _, _ in rows), rows
    ratios = [r for _, r, _ in rows]
    mean_bound, max_bound = BOUNDS[family]
    assert np.mean(ratios) <= mean_bound, ratios
    assert max(ratios) <= max_bound, ratios
    # the path is collision-free, measured with shapely, not the planner's kernels
    assert min(c for _, _, c in rows) >= -1e-6


def _maze():
    return family_scenario("maze", size=12.0, seed=2, n_cases=3)


def test_paper_rules_fail_or_detour_in_a_maze():
    """The paper's wall-following follows the blocking wall on Fig. 7's side --
    the side nearer the robot, measured round one obstacle, not the way to the
    goal: it laps (``wall_lap``), runs out of steps, or detours. The default
    rules solve the same cases near the optimum."""
    scn = _maze()
    ours = _ratios(scn)
    paper = _ratios(_with(scn, rules="paper"))
    assert all(ok for ok, _, _ in ours)
    assert max(r for _, r, _ in ours) < 1.15
    pairs = list(zip(ours, paper, strict=True))
    assert all(p > 1.2 * o for (_, o, _), (_, p, _) in pairs), (ours, paper)
    worse = [p for (_, o, _), (_, p, _) in pairs if p > 1.4 * o]
    # 3 before issue 29 (the exit-arc side: 1.92, 2.16, 1.61 x the optimum); the
    # paper's nearer side detours 1.98, 1.36, 1.61 x (c2 less: 1.27 x ours)
    assert len(worse) >= 2, (ours, paper)


def test_cli_rules_paper_is_the_papers_method(tmp_path, capsys):
    """``--rules paper`` on the command line plans with the paper's rules."""
    from apf_mujoco.bench.scenario_writer import write_scenario

    scn = _maze()
    path = write_scenario(scn, tmp_path / "maze.yaml")
    lengths = {}
    for rules in ("ours", "paper"):
        out = tmp_path / f"{rules}.json"
        cli_main(["plan", str(path), "--rules", rules, "--json", str(out)])
        import json

        lengths[rules] = [r["path_length"] for r in json.loads(out.read_text())]
    capsys.readouterr()
    expected = {
        rules: [plan_case(_with(scn, rules=rules), c).path_length for c in scn.cases]
        for rules in ("ours", "paper")
    }
    assert lengths["ours"] == pytest.approx(expected["ours"])
    assert lengths["paper"] == pytest.approx(expected["paper"])
    assert lengths["ours"] != pytest.approx(lengths["paper"])


def test_bad_rules_name_is_one_error_naming_the_field(tmp_path, capsys):
    from apf_mujoco.planning.scenario import TuningError

    with pytest.raises(TuningError, match=r"tuning\.rules"):
        Tuning(rules="fast")
    text = (
        "format: 1\nname: t\nworld: {size: [5, 5]}\ntuning: {rules: fast}\n"
        "cases: [{name: a, start: [1, 1], goal: [4, 4]}]\n"
    )
    (tmp_path / "t.yaml").write_text(text)
    assert cli_main(["plan", str(tmp_path / "t.yaml")]) == 2
    err = capsys.readouterr().err
    assert "tuning.rules" in err and err.count("\n") == 1


# ----------------------------------------------------------- each mechanism needed


def _mechanism_case(family, seed, case):
    scn = family_scenario(family, size=12.0, seed=seed, n_cases=3)
    return scn, scn.case(case)


def _lengths_with_and_without(scn, case, mechanism):
    on = plan_case(scn, case)
    off = plan_case(_with(scn, without=frozenset({mechanism})), case)
    assert on.success, on.reason
    ok, why, _ = judge_path(scn, case.start, case.goal, on.path)
    assert ok, why
    return on, off


def test_geodesic_escape_is_what_finds_the_way_out_of_the_rooms():
    """Switched off, the escape is Fig. 7's wall-following, which here laps the
    walls of the rooms without a leave point."""
    scn, case = _mechanism_case("rooms", 4, "c1")
    on, off = _lengths_with_and_without(scn, case, "geodesic_escape")
    best = visibility_shortest_path(WorldView.for_case(scn, case), case.start, case.goal)
    assert on.path_length < 1.1 * best.length
    assert not off.success or off.path_length > 1.2 * on.path_length


def test_walk_back_is_what_leaves_a_pocket_the_way_the_apf_came():
    """The APF walks into a pocket in front of a wall; the way to the goal from
    an earlier point of its run is shorter than from the stop."""
    scn, case = _mechanism_case("rooms", 1, "c2")
    on, off = _lengths_with_and_without(scn, case, "walk_back")
    assert off.success
    assert off.path_length > 1.08 * on.path_length


def test_loop_erasure_is_what_cuts_the_spur_of_a_dead_end():
    """The APF walks into a dead end of the maze and the escape walks back out
    past where it came in; RS alone (greedy, forwards) keeps that spur."""
    scn, case = _mechanism_case("maze", 6, "c2")
    on, off = _lengths_with_and_without(scn, case, "loop_erasure")
    assert off.success
    assert off.path_length > 1.3 * on.path_length


def test_rs_tolerance_connects_points_on_the_wall_at_exactly_d0():
    """Points on a straight wall followed at exactly D0: with the paper's RS at
    exactly D0 round-off breaks the chain into many anchors; with the tolerance
    of the rules ``ours`` the whole wall is one chord."""
    from apf_mujoco.planning.planners import rs_clearance
    from apf_mujoco.planning.regression_search import regression_search

    world = WorldView.from_shapes((10.0, 10.0), 0.2, [Box((5.0, 4.0), (8.0, 0.3))])
    y = 4.0 + 0.15 + 0.2 + Params().D0  # top face + robot radius + D0
    # points along the wall, with the round-off of an arc-length walk
    xs = np.linspace(1.3, 8.7, 75)
    pts = np.column_stack([xs, y + np.where(np.arange(75) % 2, -1e-12, 0.0)])
    paper = regression_search(pts, world, rs_clearance(Params(), Tuning(rules="paper")))
    ours = regression_search(pts, world, rs_clearance(Params(), Tuning()))
    assert len(ours) == 2
    assert len(paper) > 10


def _slot_world(tuning=None):
    """A wall across a 20 m world with one slot 0.45 m wide: 0.05 m of C-space for
    a 0.2 m robot, between the centres of the 0.1 m geodesic cells (5.15, 5.25)."""
    data = {
        "format": 1,
        "name": "slot",
        "world": {"size": [20.0, 20.0]},
        "robot": {"radius": 0.2},
        "obstacles": [
            {"type": "box", "center": [2.5, 10.0], "size": [5.0, 0.2]},
            {"type": "box", "center": [12.725, 10.0], "size": [14.55, 0.2]},
        ],
        "cases": [{"name": "c1", "start": [3.0, 5.0], "goal": [15.0, 15.0]}],
    }
    if tuning:
        data["tuning"] = tuning
    from apf_mujoco.planning.scenario import scenario_from_dict

    return scenario_from_dict(data)


def test_finer_grid_is_what_finds_a_passage_narrower_than_the_cells():
    """The 0.1 m grid has no free cell in the slot; the free C-space does pass
    there, so the way is searched again on a finer grid, and the plan goes through
    the slot clear of both walls. Switched off, the escape is the paper's
    wall-following, which laps the wall."""
    on_scn = _slot_world()
    case = on_scn.case("c1")
    on = plan_case(on_scn, case, "improved-apf-rs")
    assert on.success, on.reason
    ok, why, clear = judge_path(on_scn, case.start, case.goal, on.path)
    assert ok, why
    assert 0.0 < clear <= 0.025 + 1e-9  # it went through the slot
    best = visibility_shortest_path(WorldView.for_case(on_scn, case), case.start, case.goal)
    assert on.path_length < 1.1 * best.length
    off_scn = _slot_world({"without": ["finer_grid"]})
    off = plan_case(off_scn, case, "improved-apf-rs")
    assert not off.success and off.reason == "wall_lap"


def test_the_finer_grids_arrays_are_kept_from_plan_to_plan(monkeypatch):
    """Plans through the slot use three grids (0.1 m, then the finer ones of
    :func:`~apf_mujoco.planning.geodesic.finer_way`); the per-cell search arrays
    of every one of them are pooled once and reused by the next goals, not
    dropped and filled afresh plan after plan (which cost a dense grid's plans
    some 90 % of their time)."""
    from apf_mujoco.planning import search_arrays
    from apf_mujoco.planning.planners import plan

    made: list[int] = []
    init = search_arrays._ScratchPool.__init__

    def counted(self, n, size=None):
        made.append(n)
        init(self, n, size)

    monkeypatch.setattr(search_arrays._ScratchPool, "__init__", counted)
    monkeypatch.setattr(search_arrays, "_POOLS", {})
    # the slot 0.44 m wide, centred between the 0.05 m grid's cell centres:
    # 0.04 m of C-space that only the 0.025 m grid resolves
    scn = _slot_world()
    scn = dataclasses.replace(
        scn, obstacles=(Box((2.515, 10.0), (5.03, 0.2)), Box((12.735, 10.0), (14.53, 0.2)))
    )
    world = WorldView.from_shapes(scn.world_size, scn.robot.radius, scn.obstacles)
    for gx in (15.0, 12.0, 17.0, 9.0):
        res = plan(world, (3.0, 5.0), (gx, 15.0), scn.params, "improved-apf-rs", scn.tuning)
        assert res.success, res.reason
        ok, why, clear = judge_path(scn, (3.0, 5.0), (gx, 15.0), res.path)
        assert ok and clear <= 0.02 + 1e-9, why  # through the slot
    assert len(set(made)) >= 3, made  # the 0.1 m grid and at least two finer ones
    assert len(made) == len(set(made)), made  # each pool made once
