"""Grid A* peer (apf_mujoco.bench.grid_astar) and the map speed benchmark's report.

Small worlds only, no timing assertions: the figures are printed by
``scripts/benchmark_scaling.py --sections maps``.
"""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

from apf_mujoco.bench.grid_astar import (
    GridPath,
    cspace_free,
    grid_astar,
    grid_astar_available,
    los_smooth,
)
from apf_mujoco.extras import MissingExtraError
from apf_mujoco.planning.scenario import Box
from apf_mujoco.planning.world import WorldView

CELL = 0.05
R = 0.2


def _length(path: np.ndarray) -> float:
    return float(np.sum(np.hypot(*np.diff(path, axis=0).T)))


def _wall_world() -> WorldView:
    # a wall from the bottom border up to y = 8 m: the way goes round its top end
    return WorldView.from_shapes((10.0, 10.0), R, [Box((5.0, 4.0), (0.2, 8.0))])


def test_cspace_free_blocks_cells_near_a_box_and_frees_far_ones() -> None:
    world = _wall_world()
    free = cspace_free(world, CELL)
    assert free.shape == (200, 200) and free.dtype == bool

    def cell(x: float, y: float) -> bool:
        return bool(free[int(y // CELL), int(x // CELL)])

    assert not cell(5.0, 4.0)  # inside the box
    assert not cell(5.25, 4.0)  # beside it, within the robot radius
    assert not cell(0.1, 5.0)  # within the robot radius of the border
    assert cell(2.0, 4.0) and cell(8.0, 9.0) and cell(5.0, 9.0)
    # agrees with the exact clearance at every cell centre of a sample
    rng = np.random.default_rng(0)
    j, i = rng.integers(0, 200, 300), rng.integers(0, 200, 300)
    centres = np.column_stack(((i + 0.5) * CELL, (j + 0.5) * CELL))
    assert np.array_equal(free[j, i], world.clearances(centres) >= 0.0)


def test_grid_astar_goes_round_a_wall_and_smoothing_keeps_it_valid() -> None:
    pytest.importorskip("pyastar2d")
    world = _wall_world()
    free = cspace_free(world, CELL)
    start, goal = (2.0, 2.0), (8.0, 2.0)
    res = grid_astar(world, free, CELL, start, goal)
    assert isinstance(res, GridPath) and res.found
    path = res.path
    assert np.allclose(path[0], start) and np.allclose(path[-1], goal)
    assert res.length == pytest.approx(_length(path))
    assert path[:, 1].max() > 8.0  # round the top end of the wall
    # every point but the exact ends is the centre of a free cell
    inner = path[1:-1]
    assert free[(inner[:, 1] // CELL).astype(int), (inner[:, 0] // CELL).astype(int)].all()
    smooth, ms = los_smooth(world, path)
    assert ms >= 0.0
    assert np.allclose(smooth[0], start) and np.allclose(smooth[-1], goal)
    assert len(smooth) < len(path)
    assert world.path_clearances(smooth).min() >= 0.0
    assert _length(smooth) <= res.length + 1e-9
    # the exhaustive variant: also valid, also no longer than the raw path
    full, _ = los_smooth(world, path, exhaustive=True)
    assert world.path_clearances(full).min() >= 0.0
    assert _length(full) <= res.length + 1e-9


def test_grid_astar_reports_a_walled_in_goal_as_not_found() -> None:
    pytest.importorskip("pyastar2d")
    ring = [
        Box((7.0, 8.5), (3.0, 0.2)),
        Box((7.0, 5.5), (3.0, 0.2)),
        Box((5.5, 7.0), (0.2, 3.0)),
        Box((8.5, 7.0), (0.2, 3.0)),
    ]
    world = WorldView.from_shapes((10.0, 10.0), R, ring)
    free = cspace_free(world, CELL)
    res = grid_astar(world, free, CELL, (2.0, 2.0), (7.0, 7.0))
    assert not res.found
    assert res.length == math.inf and len(res.path) == 0


def test_without_pyastar2d_the_peer_is_unavailable(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "pyastar2d", None)  # import fails
    assert not grid_astar_available()
    world = _wall_world()
    with pytest.raises(MissingExtraError, match="bench"):
        grid_astar(world, cspace_free(world, CELL), CELL, (2.0, 2.0), (8.0, 2.0))


def test_run_map_speed_report_shape() -> None:
    from apf_mujoco.bench.map_speed import map_speed_markdown, run_map_speed

    report = run_map_speed(
        ["paper_like"], [20], [0], 2, replan_steps=20, optimum_time_limit=20, progress=False
    )
    assert {"config", "meta", "worlds", "skipped", "summary", "slopes"} <= set(report)
    (row,) = report["summary"]
    expected = {
        "family",
        "size",
        "worlds",
        "cases",
        "successes",
        "mean_ratio",
        "prepare_ms_median",
        "plan_ms_median",
        "plan_ms_p95",
        "wall_ms_median",
        "astar_found",
        "astar_ms_median",
        "astar_raw_ratio",
        "astar_smooth_ratio",
        "astar_invalid",
        "rrt_successes",
        "rrt_ms_median",
        "rrt_ratio",
        "replan_ms_median",
        "replan_ms_max",
        "peak_rss_mb",
    }
    assert expected <= set(row)
    assert row["family"] == "paper_like" and row["size"] == 20.0
    assert row["worlds"] == 1 and row["cases"] == 2
    for key in ("successes", "astar_found", "astar_invalid", "rrt_successes"):
        assert isinstance(row[key], int) and 0 <= row[key] <= row["cases"]
    assert 0 < row["replan_updates"] <= 20
    assert row["peak_rss_mb"] > 0
    assert "paper_like" in report["slopes"]
    text = map_speed_markdown(report)
    assert "| paper_like | 20 |" in text and report["meta"]["machine"] in text
