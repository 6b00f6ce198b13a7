"""Property tests on seeded random worlds (Hypothesis).

Budget: the ``ci`` profile (25 examples per test, derandomized, so CI runs the
same worlds every time) is the default; ``APF_HYPOTHESIS_PROFILE=thorough``
runs 500 random examples per test. Obstacle clearances are measured
independently of the planner's geometry: with the shapely checks of
``checks.py``, or with the vectorised shapely version below (cross-checked
against them) for long APF point sequences.
"""

from __future__ import annotations

import contextlib
import dataclasses
import itertools
import os
import signal
import tempfile
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
import shapely
from checks import _box_polygon, length, path_segment_clearances, segment_cspace_clearance
from hypothesis import HealthCheck, event, given, note, settings
from hypothesis import strategies as st
from shapely.geometry import Point, Polygon

from apf_mujoco.bench.random_worlds import GenerationError, main, random_scenario, scenarios
from apf_mujoco.bench.scenario_writer import scenario_to_dict, write_scenario
from apf_mujoco.bench.shortest_path import bounded_shortest_path, shortest_path
from apf_mujoco.planning.apf import apf_point_sequence, default_step_budget
from apf_mujoco.planning.planners import PlanResult, plan
from apf_mujoco.planning.scenario import (
    Box,
    Cylinder,
    Scenario,
    Tuning,
    load_scenario,
    scenario_from_dict,
)
from apf_mujoco.planning.world import WorldView

settings.register_profile(
    "ci",
    max_examples=25,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile(
    "thorough",
    max_examples=500,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile(os.environ.get("APF_HYPOTHESIS_PROFILE", "ci"))

PLANNERS = ("improved-apf-rs", "improved-apf", "bidirectional-apf-rs", "apf")
RS_PLANNERS = ("improved-apf-rs", "bidirectional-apf-rs")
#: A plan taking longer than this (wall time) counts as a hang.
PLAN_TIMEOUT_S = 60.0

# Worlds for the planner properties: solvable and unsolvable ones of the
# default density, and denser ones with no constraint.
WORLDS = st.one_of(
    scenarios(solvable=True),
    scenarios(solvable=False),
    scenarios(solvable=None, n_obstacles=(40, 120)),
)


# ---------------------------------------------------------------------------- helpers


def _few(n: int) -> int:
    """A smaller example budget for expensive tests, scaled with the profile."""
    return max(3, settings().max_examples // n)


def _shape_geoms(scn: Scenario) -> tuple[list[Polygon], np.ndarray]:
    boxes = [_box_polygon(o) for o in scn.obstacles if isinstance(o, Box)]
    circles = np.array([(*o.center, o.radius) for o in scn.obstacles if isinstance(o, Cylinder)])
    return boxes, circles.reshape(-1, 3)


def fast_segment_clearances(path: np.ndarray, scn: Scenario) -> np.ndarray:
    """C-space clearance of every segment of ``path`` (as ``checks.path_segment_clearances``),
    vectorised with shapely so that APF sequences of thousands of points are cheap."""
    p = np.asarray(path, dtype=float)
    if len(p) < 2:
        p = np.vstack([p, p])
    a, b = p[:-1], p[1:]
    segs = shapely.linestrings(np.stack([a, b], axis=1))
    degenerate = np.all(a == b, axis=1)
    if degenerate.any():
        segs[degenerate] = shapely.points(a[degenerate])
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    w, h = scn.world_size
    d = np.minimum.reduce([lo[:, 0], lo[:, 1], w - hi[:, 0], h - hi[:, 1]])
    boxes, circles = _shape_geoms(scn)
    for poly in boxes:
        d = np.minimum(d, shapely.distance(segs, poly))
    for cx, cy, radius in circles:
        d = np.minimum(d, shapely.distance(segs, Point(cx, cy)) - radius)
    return d - scn.robot.radius


def min_clearance(path: np.ndarray, scn: Scenario) -> float:
    """Least C-space clearance of ``path`` (a single point counts as a segment)."""
    p = np.asarray(path, dtype=float)
    if len(p) <= 30:
        if len(p) == 1:
            return segment_cspace_clearance(p[0], p[0], scn)
        return float(path_segment_clearances(p, scn).min())
    return float(fast_segment_clearances(p, scn).min())


@contextlib.contextmanager
def time_limit(seconds: float) -> Iterator[None]:
    """Raise ``TimeoutError`` in the block after ``seconds`` (a hang becomes a failure)."""
    if not hasattr(signal, "setitimer"):
        yield
        return

    def alarm(signum, frame):
        raise TimeoutError(f"planner did not return within {seconds:g} s")

    old = signal.signal(signal.SIGALRM, alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, old)


def _plan(scn: Scenario, planner: str, world: WorldView | None = None) -> PlanResult:
    case = scn.cases[0]
    world = world or WorldView.for_case(scn, case)
    with time_limit(PLAN_TIMEOUT_S):
        return plan(world, case.start, case.goal, scn.params, planner)


def _world(scn: Scenario) -> WorldView:
    """A fresh world view of the scenario's static obstacles (not the cached one)."""
    return WorldView.from_shapes(scn.world_size, scn.robot.radius, scn.obstacles)


def _anchor_indices(path: np.ndarray, apf: np.ndarray) -> list[int]:
    """Indices into ``apf`` of the points of ``path``, matched in order (bit for bit),
    each the latest such point (an escape that walks back along the APF run
    repeats its points)."""
    assert np.array_equal(path[0], apf[0]), "RS does not start where the APF did"
    out: list[int] = []
    j = len(apf) - 1
    for q in path[:0:-1]:
        while j >= 1 and not (apf[j, 0] == q[0] and apf[j, 1] == q[1]):
            j -= 1
        assert j >= 1, f"RS point {q.tolist()} is not an earlier APF point (before {out[-1:]})"
        out.append(j)
        j -= 1
    return [0, *out[::-1]]


# -------------------------------------------------------------------- the generator


@given(
    seed=st.integers(0, 2**31 - 1),
    solvable=st.sampled_from([True, False, None]),
    n_cases=st.integers(1, 3),
    knowledge=st.sampled_from(["known", "partial", "unknown"]),
)
def test_generator_is_deterministic_valid_and_round_trips(seed, solvable, n_cases, knowledge):
    kw = {"solvable": solvable, "n_cases": n_cases, "knowledge": knowledge}
    scn = random_scenario(seed, **kw)
    random_scenario(seed + 1, **kw)  # no hidden global state
    assert random_scenario(seed, **kw) == scn
    assert len(scn.cases) == n_cases
    assert all(c.knowledge == knowledge for c in scn.cases)
    base = len(scn.obstacles) if solvable is not False else len(scn.obstacles) - 4 * n_cases
    assert base <= 40
    assert len(scn.obstacles) >= 5
    # plain data round trip, and YAML file round trip (both through the validating loader)
    assert scenario_from_dict(scenario_to_dict(scn), source=scn.source) == scn
    with tempfile.TemporaryDirectory() as tmp:
        path = write_scenario(scn, Path(tmp) / "w.yaml")
        loaded = load_scenario(path)
    assert dataclasses.replace(loaded, source=scn.source) == scn
    world = _world(scn)
    for c in scn.cases:
        assert world.clearance(c.start) > 0.0
        assert world.clearance(c.goal) > 0.0
        if solvable is not None:
            assert world.connected(c.start, c.goal) == solvable


@settings(max_examples=_few(2))
@given(seed=st.integers(0, 2**31 - 1), count=st.integers(0, 300))
def test_generator_exact_counts_and_crowded_worlds(seed, count):
    size = (20.0, 20.0) if count <= 60 else (50.0, 50.0)
    scn = random_scenario(seed, n_obstacles=count, size=size, solvable=None)
    assert len(scn.obstacles) == count
    kinds = {type(o) for o in scn.obstacles}
    assert kinds <= {Box, Cylinder}
    for o in scn.obstacles:
        if isinstance(o, Box):
            assert min(o.size) >= 0.3 and max(o.size) <= 4.0
        else:
            assert 0.2 <= o.radius <= 1.5


@settings(max_examples=_few(3))
@given(scenarios(solvable=False, n_obstacles=(0, 40)))
def test_unsolvable_worlds_are_unreachable_for_shortest_path(scn):
    case = scn.cases[0]
    assert not shortest_path(_world(scn), case.start, case.goal).reachable


def test_generator_bad_arguments():
    with pytest.raises(GenerationError, match="seed"):
        random_scenario(-1)
    for kw in (
        {"n_obstacles": -1},
        {"n_obstacles": (5, 2)},
        {"n_cases": 0},
        {"size": (0.0, 3.0)},
        {"knowledge": "psychic"},
        {"solvable": "yes"},
    ):
        with pytest.raises(GenerationError):
            random_scenario(0, **kw)
    with pytest.raises(GenerationError, match="tries"):  # a world too small for any case
        random_scenario(0, size=(1.0, 1.0), n_obstacles=5, max_tries=3)


def test_main_writes_a_loadable_file(tmp_path, capsys):
    out = tmp_path / "sub" / "w.yaml"
    argv = [str(out), "--seed", "7", "--obstacles", "12", "--cases", "3", "--solvable", "no"]
    assert main(argv) == 0
    scn = load_scenario(out)
    assert len(scn.cases) == 3
    assert scn == dataclasses.replace(
        random_scenario(7, n_obstacles=12, n_cases=3, solvable=False), source=str(out)
    )
    assert main([str(tmp_path / "r.yaml"), "--obstacles", "3-9"]) == 0
    assert 3 <= len(load_scenario(tmp_path / "r.yaml").obstacles) <= 9
    # a .json name gets JSON, the same world
    assert main([str(tmp_path / "w.json"), "--seed", "7", "--obstacles", "12", "--cases", "3"]) == 0
    text = (tmp_path / "w.json").read_text()
    assert text.startswith("{")
    as_json = load_scenario(tmp_path / "w.json")
    assert as_json == dataclasses.replace(
        random_scenario(7, n_obstacles=12, n_cases=3), source=str(tmp_path / "w.json")
    )
    capsys.readouterr()


@pytest.mark.parametrize(
    "argv",
    [
        [],
        ["w.yaml", "--seed", "x"],
        ["w.yaml", "--obstacles", "-3"],
        ["w.yaml", "--obstacles", "9-2"],
        ["w.yaml", "--cases", "0"],
        ["w.yaml", "--size", "10", "nan"],
        ["w.yaml", "--bogus"],
        ["w.yaml", "--size", "1", "1", "--max-tries", "2"],
        ["w.txt"],
        ["w"],
    ],
)
def test_main_bad_arguments_one_line_exit_2(argv, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: ")
    assert not any(tmp_path.iterdir())


def test_main_unwritable_output(tmp_path, capsys):
    (tmp_path / "d.yaml").mkdir()
    assert main([str(tmp_path / "d.yaml")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is a directory" in err


# ---------------------------------------------------------- independent measurements


@settings(max_examples=_few(5))
@given(scenarios(solvable=None), st.integers(0, 2**31 - 1))
def test_fast_clearances_match_checks(scn, seed):
    rng = np.random.default_rng(seed)
    w, h = scn.world_size
    path = rng.uniform((0.0, 0.0), (w, h), size=(30, 2))
    path[5] = path[4]  # a zero-length segment
    np.testing.assert_allclose(
        fast_segment_clearances(path, scn), path_segment_clearances(path, scn), atol=1e-9
    )


@settings(max_examples=_few(8))
@given(scenarios(solvable=None, n_obstacles=(2, 8), size=(10.0, 10.0)))
def test_bounded_shortest_path_equals_shortest_path(scn):
    case = scn.cases[0]
    full = shortest_path(_world(scn), case.start, case.goal)
    fast = bounded_shortest_path(_world(scn), case.start, case.goal)
    assert fast.reachable == full.reachable
    if full.reachable:
        assert fast.length == pytest.approx(full.length, rel=1e-9, abs=1e-9)


# --------------------------------------------------------------- planner properties


@pytest.mark.parametrize("planner", PLANNERS)
@given(scn=WORLDS)
def test_planner_terminates_within_budget_and_never_collides(planner, scn):
    case = scn.cases[0]
    world = WorldView.for_case(scn, case)
    res = _plan(scn, planner, world)
    note(f"{planner}: success={res.success} reason={res.reason!r} n_apf={len(res.apf_path)}")
    event(f"{planner}: {'success' if res.success else res.reason}")
    budget = default_step_budget(world, scn.params.step)
    assert len(res.apf_path) <= budget + 1
    assert len(res.path) >= 1 and len(res.apf_path) >= 1
    assert np.all(np.isfinite(res.path)) and np.all(np.isfinite(res.apf_path))
    np.testing.assert_array_equal(res.path[0], case.start)  # even for a failed plan
    # neither the path to drive nor the APF sequence enters a C-space obstacle
    assert min_clearance(res.path, scn) >= -1e-9
    assert min_clearance(res.apf_path, scn) >= -1e-9
    assert (res.reason == "") == res.success


@pytest.mark.parametrize("planner", PLANNERS)
@given(scn=WORLDS)
def test_success_only_at_the_goal_and_only_when_reachable(planner, scn):
    case = scn.cases[0]
    world = WorldView.for_case(scn, case)
    res = _plan(scn, planner, world)
    event(f"{planner}: {'success' if res.success else res.reason}")
    if not world.connected(case.start, case.goal):
        assert not shortest_path(world, case.start, case.goal).reachable
        assert not res.success
        if planner != "apf":  # the improved planners check reachability first
            assert res.reason == "unreachable"
    if res.reason == "unreachable":  # claimed only when it is true
        assert not world.connected(case.start, case.goal)
    if res.success:
        assert float(np.hypot(*(res.path[-1] - case.goal))) <= 1e-9
        assert float(np.hypot(*(res.apf_path[-1] - case.goal))) <= 1e-9
        # shortest_path's reachability test (its free-space component) passes;
        # that it then finds a path no longer than ours: the test below
        assert world.connected(case.start, case.goal)


#: Clearance (m) of the passages a "wide" solvable world is solvable through.
WIDE_MARGIN = 0.05


def _wide_solvable(scn: Scenario) -> bool:
    """Start and goal connected in free C-space with ``WIDE_MARGIN`` to spare (the
    robot grown by it): no passage narrower than the narrowest wall the planner
    follows (D0 halved twice, ``tuning.narrower_walls``)."""
    case = scn.cases[0]
    wide = WorldView.from_shapes(scn.world_size, scn.robot.radius + WIDE_MARGIN, scn.obstacles)
    return (
        wide.clearance(case.start) > 0.0
        and wide.clearance(case.goal) > 0.0
        and wide.connected(case.start, case.goal)
    )


@settings(max_examples=_few(3))
@given(scn=scenarios(solvable=True).filter(_wide_solvable))
def test_planned_paths_are_no_shorter_than_the_optimum(scn):
    # Measured on 3000 random solvable worlds: 205 are solvable only through a
    # passage narrower than WIDE_MARGIN (the 7 of 2000 that every planner fails,
    # with "wall_lap", are among them); on the other 2795 bidirectional-apf-rs
    # always succeeds. So some planner must succeed here, and the comparison
    # with the optimum is never skipped.
    case = scn.cases[0]
    world = WorldView.for_case(scn, case)
    results = {p: _plan(scn, p, world) for p in PLANNERS}
    note({p: r.reason for p, r in results.items()})
    lengths = [length(r.path) for r in results.values() if r.success]
    assert lengths, "no planner reached the goal of a wide solvable world"
    assert results["bidirectional-apf-rs"].success, results["bidirectional-apf-rs"].reason
    best = bounded_shortest_path(world, case.start, case.goal, upper=min(lengths))
    assert best.reachable
    assert best.length <= min(lengths) + 1e-6


@pytest.mark.parametrize("planner", PLANNERS)
@given(scn=WORLDS)
def test_regression_search_shortcuts(planner, scn):
    res = _plan(scn, planner)
    if planner not in RS_PLANNERS:
        np.testing.assert_array_equal(res.path, res.apf_path)
        return
    apf = res.apf_path
    assert length(res.path) <= length(apf) + 1e-9
    idx = _anchor_indices(res.path, apf)
    assert idx[0] == 0 and idx[-1] == len(apf) - 1
    D0 = scn.params.D0
    # the paper's RS keeps D0; rules "ours" keep D0 less rs_tolerance_fraction, and
    # a loop-erasure chord keeps that fraction of the stretch it replaces
    keep = 1.0 if scn.tuning.rules == "paper" else 1.0 - scn.tuning.rs_tolerance_fraction
    seg = path_segment_clearances(apf, scn)
    for i, j in itertools.pairwise(idx):
        if j > i + 1:  # a shortcut keeps D0, measured independently
            c = segment_cspace_clearance(apf[i], apf[j], scn)
            need = keep * min(D0, float(seg[i:j].min()))
            assert c >= need - 1e-9, f"shortcut apf[{i}]->apf[{j}] has clearance {c:.6g} < D0"


@pytest.mark.parametrize("planner", PLANNERS)
@given(scn=WORLDS)
def test_identical_inputs_give_identical_results(planner, scn):
    first = _plan(scn, planner)
    again = _plan(scn, planner)
    fresh = _plan(scn, planner, _world(scn))
    for other in (again, fresh):
        assert (other.success, other.reason) == (first.success, first.reason)
        assert (other.wall_follows, other.direction) == (first.wall_follows, first.direction)
        assert other.path.dtype == first.path.dtype and other.path.shape == first.path.shape
        assert other.path.tobytes() == first.path.tobytes()
        assert other.apf_path.tobytes() == first.apf_path.tobytes()


# ----------------------------------------------------- planner bugs found (reproductions)


def test_failed_bidirectional_path_starts_at_start():
    # regression (found on random_scenario(104)): when both directions failed, the
    # reversed backward attempt was kept, and its path started where it got stuck
    from apf_mujoco.planning.bidirectional import OneWayPlan, pick_shorter

    fwd = OneWayPlan(
        np.array([[0.0, 0.0], [1.0, 0.0]]), np.array([[0.0, 0.0], [1.0, 0.0]]), False, "wall_lap"
    )
    stuck = np.array([[5.0, 0.0], [4.9, 0.0]])  # backward: from the goal, stuck at once
    kept, which = pick_shorter(fwd, OneWayPlan(stuck, stuck, False, "wall_lap"))
    assert which == "forward" and not kept.success
    np.testing.assert_array_equal(kept.path[0], [0.0, 0.0])


def test_wall_following_does_not_cycle_between_the_same_stuck_points():
    scn = random_scenario(421)  # 10 obstacles, solvable (bidirectional-apf-rs succeeds)
    case = scn.cases[0]
    world = WorldView.for_case(scn, case)
    # regression: the APF fell back into the same minimum after every leave and
    # cycled until the step budget was spent (133 wall-follows in 2000 steps).
    # Measured now: the goal in 185 steps after 3 wall-follows.
    # the paper's wall-following (rules "ours" escape along the geodesic)
    paper = Tuning(rules="paper")
    out = apf_point_sequence(world, case.start, case.goal, scn.params, max_steps=2000, tuning=paper)
    assert (out.success, out.reason) == (True, ""), f"{out.reason} after {out.wall_follows}"
    assert out.wall_follows <= 6
    np.testing.assert_array_equal(out.points[-1], case.goal)
    # what prevents the cycle is the leave-point memory: without it (a vanishing
    # avoid_radius) the same world cycles again (measured: 56 wall-follows)
    forgetful = Tuning(avoid_radius=1e-9, rules="paper")
    out = apf_point_sequence(
        world, case.start, case.goal, scn.params, max_steps=2000, tuning=forgetful
    )
    assert (out.success, out.reason) == (False, "max_steps")
    assert out.wall_follows > 20
