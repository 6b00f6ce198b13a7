"""ObstacleMemory.groups: connected components of the remembered points, labelled
exactly as scipy's ``connected_components`` did (components in the order of their
lowest point index), so replanning is unchanged to the last bit."""

from __future__ import annotations

import numpy as np
import pytest

from apf_mujoco.planning.perception import ObstacleMemory, simulate_scan
from apf_mujoco.planning.scenario import Box, Cylinder


def _memory(points: np.ndarray) -> ObstacleMemory:
    mem = ObstacleMemory()
    mem._cells = {(k, 0): (float(x), float(y)) for k, (x, y) in enumerate(points)}
    mem._arr = None
    return mem


def _reference(points: np.ndarray, link: float) -> np.ndarray:
    """Plain Python: linked when dx*dx + dy*dy <= link*link; flood fill from the
    lowest unlabelled index."""
    pts = [(float(x), float(y)) for x, y in points]
    n = len(pts)
    labels = [-1] * n
    nxt = 0
    for s in range(n):
        if labels[s] >= 0:
            continue
        labels[s] = nxt
        todo = [s]
        while todo:
            a = todo.pop()
            ax, ay = pts[a]
            for b in range(n):
                if labels[b] < 0:
                    dx, dy = ax - pts[b][0], ay - pts[b][1]
                    if dx * dx + dy * dy <= link * link:
                        labels[b] = nxt
                        todo.append(b)
        nxt += 1
    return np.array(labels, dtype=np.int64)


def _scipy(points: np.ndarray, link: float) -> np.ndarray:
    csgraph = pytest.importorskip("scipy.sparse.csgraph")
    sparse = pytest.importorskip("scipy.sparse")
    spatial = pytest.importorskip("scipy.spatial")
    pairs = spatial.cKDTree(points).query_pairs(link, output_type="ndarray")
    n = len(points)
    m = sparse.coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    return csgraph.connected_components(m, directed=False)[1].astype(np.int64)


def _random_sets(count: int):
    rng = np.random.default_rng(20130501)
    for k in range(count):
        n = int(rng.integers(1, 160))
        pts = rng.uniform(0.0, rng.uniform(0.3, 8.0), (n, 2))
        if k % 3 == 0:  # on a 0.1 m grid: many distances exactly at the link
            pts = np.round(pts * 10.0) / 10.0
            pts = pts[np.unique(pts, axis=0, return_index=True)[1]]
        if k % 5 == 0:  # chains in shuffled order (a wall seen piecewise)
            t = np.linspace(0.0, n * 0.25, n)
            pts = rng.permutation(np.c_[t, 0.02 * np.sin(t)])
        yield pts, (0.3, 0.1, 0.25, 0.5)[k % 4]


def test_empty_memory_has_no_groups() -> None:
    labels = ObstacleMemory().groups()
    assert labels.dtype == np.int64 and labels.shape == (0,)


def test_groups_match_the_plain_python_reference() -> None:
    for pts, link in _random_sets(120):
        got = _memory(pts).groups(link)
        assert got.dtype == np.int64
        assert np.array_equal(got, _reference(pts, link)), (len(pts), link)


def test_groups_match_scipy() -> None:
    for pts, link in _random_sets(300):
        assert np.array_equal(_memory(pts).groups(link), _scipy(pts, link)), (len(pts), link)


def test_link_is_inclusive_and_labels_follow_the_lowest_index() -> None:
    # 0 -- 3 exactly 0.3 apart (linked), 1 alone, 2 -- 4 0.3 + 1e-12 apart (not)
    pts = np.array([[0.0, 0.0], [5.0, 5.0], [2.0, 0.0], [0.3, 0.0], [2.3 + 1e-12, 0.0]])
    assert _memory(pts).groups(0.3).tolist() == [0, 1, 2, 0, 3]


def test_groups_of_a_scan_of_two_obstacles() -> None:
    shapes = [Box((4.0, 3.0), (0.4, 2.0)), Cylinder((1.0, 1.0), 0.3)]
    mem = ObstacleMemory()
    mem.update(simulate_scan((2.0, 3.0), shapes, 5.0, 180))
    labels = mem.groups()
    assert len(labels) == len(mem) > 10
    assert np.array_equal(labels, _reference(mem.points, 0.3))
    assert labels.max() + 1 == 2
