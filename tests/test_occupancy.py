"""Tests for apf_mujoco.planning.occupancy: occupied cells -> few disjoint boxes."""

from __future__ import annotations

import time

import numpy as np
import pytest
import shapely
from shapely.geometry import box as rect

from apf_mujoco.planning.occupancy import _cover, cells_to_boxes, merge_cells, rasterize


def maze(n: int, seed: int) -> np.ndarray:
    """A perfect maze of n x n corridors: a (2n+1)^2 grid, walls and corridors one cell wide."""
    rng = np.random.default_rng(seed)
    grid = np.ones((2 * n + 1, 2 * n + 1), dtype=bool)
    seen = np.zeros((n, n), dtype=bool)
    seen[0, 0] = True
    grid[1, 1] = False
    stack = [(0, 0)]
    while stack:
        r, c = stack[-1]
        nexts = [
            (r + dr, c + dc)
            for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1))
            if 0 <= r + dr < n and 0 <= c + dc < n and not seen[r + dr, c + dc]
        ]
        if not nexts:
            stack.pop()
            continue
        nr, nc = nexts[rng.integers(len(nexts))]
        seen[nr, nc] = True
        grid[2 * nr + 1, 2 * nc + 1] = False
        grid[r + nr + 1, c + nc + 1] = False
        stack.append((nr, nc))
    return grid


def grid_of(text: str) -> np.ndarray:
    return np.array([[ch == "#" for ch in line] for line in text.split()], dtype=bool)


def assert_exact_cover(grid: np.ndarray, rects) -> None:
    """Every True cell in exactly one rectangle, no False cell in any, all inside."""
    rows, cols = grid.shape
    for r0, c0, nr, nc in rects:
        assert nr >= 1 and nc >= 1 and r0 >= 0 and c0 >= 0
        assert r0 + nr <= rows and c0 + nc <= cols
        assert all(isinstance(v, int) for v in (r0, c0, nr, nc))
    counts = rasterize(rects, grid.shape)
    assert np.array_equal(counts, grid.astype(np.int64))  # 1 on True (disjoint), 0 on False


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("density", [0.1, 0.3, 0.6, 0.95])
def test_random_grids_are_covered_exactly(seed, density):
    rng = np.random.default_rng(seed)
    shape = tuple(int(v) for v in rng.integers(1, 60, size=2))
    grid = rng.random(shape) < density
    assert_exact_cover(grid, merge_cells(grid))


@pytest.mark.parametrize(
    "grid",
    [
        np.zeros((0, 0), dtype=bool),
        np.zeros((0, 7), dtype=bool),
        np.zeros((5, 4), dtype=bool),
        np.ones((1, 1), dtype=bool),
        np.ones((1, 9), dtype=bool),
        np.ones((9, 1), dtype=bool),
        np.ones((37, 23), dtype=bool),
        (np.add.outer(np.arange(9), np.arange(11)) % 2).astype(bool),  # checkerboard
        maze(12, 3),
    ],
    ids=["0x0", "0x7", "empty", "1x1", "row", "column", "full", "checker", "maze"],
)
def test_edge_grids_are_covered_exactly(grid):
    rects = merge_cells(grid)
    assert_exact_cover(grid, rects)
    if not grid.any():
        assert rects == []
    if grid.size and grid.all():
        assert rects == [(0, 0, *grid.shape)]


@pytest.mark.parametrize(
    ("text", "minimum"),
    [
        ("..#.. ..#.. ##### ..#.. ..#..", 3),  # plus: one bar whole, the other in two
        ("#.... #.... #.... #####", 2),  # L
        ("..#.. ..#.. #####", 2),  # an upside-down T: the wall below is kept whole
        ("#####  ..#..  ..#..", 2),  # T
        ("#...# #...# #####", 3),  # U
        ("##### #...# #...# #####", 4),  # ring
        ("#.#.# #.#.# #####", 4),  # comb
    ],
    ids=["plus", "L", "inverted-T", "T", "U", "ring", "comb"],
)
def test_simple_shapes_take_the_fewest_boxes(text, minimum):
    grid = grid_of(text)
    rects = merge_cells(grid)
    assert_exact_cover(grid, rects)
    assert len(rects) == minimum


def test_integer_grids_count_as_occupied_where_nonzero():
    grid = np.array([[0, 2, 0], [1, 1, 0]], dtype=np.int32)
    assert_exact_cover(grid != 0, merge_cells(grid))


@pytest.mark.parametrize("bad", [np.zeros(4, dtype=bool), np.zeros((2, 2, 2), dtype=bool)])
def test_not_a_2d_grid_is_refused(bad):
    with pytest.raises(ValueError, match="2-D"):
        merge_cells(bad)


def test_a_float_grid_is_refused():
    with pytest.raises(ValueError, match="boolean"):
        merge_cells(np.zeros((2, 2)))


def test_structured_maps_merge_into_far_fewer_boxes_than_cells():
    grid = maze(30, 1)
    rects = merge_cells(grid)
    assert_exact_cover(grid, rects)
    assert len(rects) < grid.sum() / 3  # a maze: long walls, one box each
    rooms = np.zeros((200, 300), dtype=bool)
    rooms[[0, -1], :] = rooms[:, [0, -1]] = True
    rooms[100, :] = rooms[:, 150] = True
    rooms[100, 40:60] = rooms[30:50, 150] = False  # doors
    rects = merge_cells(rooms)
    assert_exact_cover(rooms, rects)
    assert len(rects) <= 10 and rooms.sum() > 1000


def test_the_stop_rule_beats_the_classic_greedy_on_mazes():
    """Runs are not extended through a wall that goes on on both sides: fewer boxes
    than the classic greedy (runs extended while they fit), never more, on mazes."""
    for seed in range(4):
        grid = maze(25, seed)
        classic = min(len(_cover(grid, False)), len(_cover(np.ascontiguousarray(grid.T), False)))
        ours = len(merge_cells(grid))
        assert ours < 0.95 * classic


def test_a_million_cells_merge_in_well_under_a_second():
    rng = np.random.default_rng(0)
    merge_cells(np.ones((3, 3), dtype=bool))  # compiled (or loaded from the cache) first
    for grid in (rng.random((1000, 1000)) < 0.3, np.kron(maze(250, 0), np.ones((2, 2), bool))):
        t0 = time.process_time()
        rects = merge_cells(grid)
        assert time.process_time() - t0 < 1.0
        assert sum(nr * nc for _, _, nr, nc in rects) == grid.sum()


# ----------------------------------------------------------------- cells -> boxes


def test_cells_to_boxes_row_zero_is_the_top_row():
    grid = np.zeros((3, 4), dtype=bool)
    grid[0, 0] = True  # top-left cell
    grid[2, 1:4] = True  # bottom row, columns 1..3
    boxes = cells_to_boxes(grid, 0.5, origin=(10.0, -2.0))
    by_size = {b.size: b for b in boxes}
    assert set(by_size) == {(0.5, 0.5), (1.5, 0.5)}
    top_left = by_size[(0.5, 0.5)]
    assert top_left.center == pytest.approx((10.25, -2.0 + 1.25))
    bottom = by_size[(1.5, 0.5)]
    assert bottom.center == pytest.approx((10.0 + 0.5 + 0.75, -2.0 + 0.25))
    assert all(b.yaw == 0.0 for b in boxes)


def test_cells_to_boxes_cover_exactly_the_occupied_squares():
    rng = np.random.default_rng(4)
    grid = rng.random((25, 31)) < 0.4
    cs, ox, oy = 0.25, -1.0, 3.0
    boxes = cells_to_boxes(grid, cs, (ox, oy))
    polys = [shapely.Polygon(b.corners()) for b in boxes]
    rows = grid.shape[0]
    cells = shapely.union_all(
        [
            rect(ox + c * cs, oy + (rows - r - 1) * cs, ox + (c + 1) * cs, oy + (rows - r) * cs)
            for r, c in zip(*np.nonzero(grid), strict=True)
        ]
    )
    union = shapely.union_all(polys)
    assert union.symmetric_difference(cells).area < 1e-9
    assert sum(p.area for p in polys) == pytest.approx(union.area)  # disjoint
    assert union.area == pytest.approx(grid.sum() * cs * cs)


@pytest.mark.parametrize("cs", [0.0, -1.0, float("nan"), float("inf")])
def test_cells_to_boxes_refuses_a_bad_cell_size(cs):
    with pytest.raises(ValueError, match="cell_size"):
        cells_to_boxes(np.ones((2, 2), dtype=bool), cs)
