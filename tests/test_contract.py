"""The outside contract: every scenario file of ``../shared/scenarios`` (SCENARIO.md).

These files live beside the repository, not in it; without them the whole
module is skipped (a plain clone runs on its packaged examples). With them:

* every known-world case is planned with ``improved-apf-rs`` and reaches its
  goal on a path clear of every obstacle (checked independently with shapely),
  except the cases whose goal cannot be reached at all, which must be reported
  ``unreachable``. Reachability is decided here, independently of the planner,
  from the connected parts of the free C-space (shapely);
* every case with a moving target, moving obstacles or partial / unknown
  knowledge is driven in MuJoCo and reaches the target without contact within
  its time limit;
* ``apf-mujoco plan`` on each file exits 0 when every case succeeded, 1 when any
  failed, and writes one result record per case.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from checks import path_segment_clearances
from conftest import CONTRACT_DIR, NO_CONTRACT_REASON, RESULT_FIELDS, contract_files

if not CONTRACT_DIR.is_dir():
    pytest.skip(NO_CONTRACT_REASON, allow_module_level=True)

from shapely.geometry import Point, Polygon, box
from shapely.ops import unary_union

from apf_mujoco.cli import main as cli
from apf_mujoco.planning.planners import plan_case
from apf_mujoco.planning.scenario import (
    Box,
    Case,
    Cylinder,
    Scenario,
    ScenarioError,
    load_scenario,
)
from apf_mujoco.sim.episode import run_episode

FILES = contract_files()


def _load(path: Path) -> Scenario | ScenarioError:
    try:
        return load_scenario(path)
    except ScenarioError as err:  # reported by the tests of that file, not at collection
        return err


SCENARIOS = {p: _load(p) for p in FILES}


def _scenario(path: Path) -> Scenario:
    s = SCENARIOS[path]
    if isinstance(s, ScenarioError):
        raise s
    return s


def _is_dynamic(scn: Scenario, case: Case) -> bool:
    """Needs the closed loop: a moving target or obstacle, or a partly known world."""
    return case.target_motion is not None or case.knowledge != "known" or bool(scn.moving_obstacles)


def _params(select):
    out = []
    for path, scn in SCENARIOS.items():
        if isinstance(scn, ScenarioError):
            out.append(pytest.param(path, None, id=f"{path.stem}/<does-not-load>"))
            continue
        out += [
            pytest.param(path, c.name, id=f"{path.stem}/{c.name}")
            for c in scn.cases
            if select(scn, c)
        ]
    return out or [pytest.param(None, None, id="none", marks=pytest.mark.skip(reason="no case"))]


def _reachable(scn: Scenario, case: Case) -> bool:
    """The goal lies in the start's connected part of free C-space (static obstacles
    grown by the robot radius, the border shrunk by it): shapely, not the planner."""
    r = scn.robot.radius
    w, h = scn.world_size
    grown = []
    for o in scn.obstacles:
        if isinstance(o, Cylinder):
            grown.append(Point(o.center).buffer(o.radius + r, quad_segs=64))
        else:
            grown.append(Polygon(Box.corners(o)).buffer(r, quad_segs=64))
    free = box(r, r, w - r, h - r).difference(unary_union(grown))
    s, g = Point(case.start), Point(case.goal)
    return any(
        part.distance(s) < 1e-9 and part.distance(g) < 1e-9
        for part in getattr(free, "geoms", [free])
    )


def test_contract_files_are_there():
    assert FILES, f"{CONTRACT_DIR} holds no scenario file"
    for path, scn in SCENARIOS.items():
        assert not isinstance(scn, ScenarioError), f"{path.name}: {scn}"


@pytest.mark.parametrize(("path", "case_name"), _params(lambda s, c: c.knowledge == "known"))
def test_known_case_is_planned_clear_of_obstacles(path, case_name):
    scn = _scenario(path)
    case = scn.case(case_name)
    res = plan_case(scn, case, "improved-apf-rs")
    if not _reachable(scn, case):
        assert not res.success
        assert res.reason == "unreachable"
        return
    assert res.success, res.reason
    np.testing.assert_allclose(res.path[0], case.start)
    np.testing.assert_allclose(res.path[-1], case.goal)
    # everything the planner was given: the static obstacles and the moving ones now
    shapes = [*scn.obstacles, *(m.shape_at(0.0) for m in scn.moving_obstacles)]
    assert path_segment_clearances(res.path, scn, shapes).min() >= -1e-9
    assert path_segment_clearances(res.apf_path, scn, shapes).min() >= -1e-9


@pytest.mark.parametrize(("path", "case_name"), _params(_is_dynamic))
def test_dynamic_case_is_driven_to_the_target_without_contact(path, case_name):
    scn = _scenario(path)
    case = scn.case(case_name)
    res = run_episode(scn, case, "improved-apf-rs")
    assert res.sim_time_s <= case.time_limit + 1e-9
    if not _reachable(scn, case):
        assert not res.success and res.reason
        return
    assert res.success, res.reason
    assert not res.collided, res.contacts
    assert res.contacts == []
    assert res.min_clearance > 0.0
    target = case.target_motion.position_at(res.sim_time_s) if case.target_motion else case.goal
    assert np.hypot(*(np.asarray(res.path[-1]) - target)) <= 0.1 + 0.05  # last sample lags


@pytest.mark.parametrize("path", [pytest.param(p, id=p.stem) for p in FILES])
def test_plan_command_exit_code_follows_the_contract(path, tmp_path, capsys):
    scn = _scenario(path)
    out = tmp_path / "results.json"
    code = cli(["plan", str(path), "--json", str(out)])
    capsys.readouterr()
    reachable = {c.name: _reachable(scn, c) for c in scn.cases}
    assert code == (0 if all(reachable.values()) else 1)
    rows = json.loads(out.read_text())
    assert [r["case"] for r in rows] == [c.name for c in scn.cases]
    for row in rows:
        assert row.keys() >= RESULT_FIELDS
        assert row["scenario"] == scn.name
        assert row["success"] is reachable[row["case"]], row["reason"]
        assert row["collided"] is False
        if not row["success"]:
            assert row["reason"] == "unreachable"
