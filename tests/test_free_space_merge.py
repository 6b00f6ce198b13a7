"""The free space merged by components (rules ``ours``) against the cascaded
union (rules ``paper``): the same region, and the paper's rules keep theirs."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import shapely

from apf_mujoco.planning.planners import plan
from apf_mujoco.planning.scenario import Box, Cylinder, Params, Tuning
from apf_mujoco.planning.world import MERGES, WorldView, merge_for, union_by_components


def _clutter(seed: int, n: int, size: float) -> list[Box | Cylinder]:
    rng = np.random.default_rng(seed)
    shapes: list[Box | Cylinder] = []
    for _ in range(n):
        c = (float(rng.uniform(0, size)), float(rng.uniform(0, size)))
        if rng.random() < 0.5:
            shapes.append(Cylinder(c, float(rng.uniform(0.05, 0.6))))
        else:
            s = rng.uniform(0.1, 1.5, 2)
            shapes.append(Box(c, (float(s[0]), float(s[1])), float(rng.uniform(-1.6, 1.6))))
    return shapes


@pytest.mark.parametrize("seed", range(4))
def test_union_by_components_is_the_union(seed):
    world = WorldView.from_shapes((20.0, 20.0), 0.2, _clutter(seed, 150, 20.0))
    polys = world.obstacle_polygons(0.4)
    cascaded = shapely.union_all(polys)
    merged = union_by_components(polys)
    assert merged.is_valid
    assert merged.symmetric_difference(cascaded).area < 1e-9 * cascaded.area
    # groups of touching obstacles are one part each: as many parts as the union
    n_parts = len(getattr(cascaded, "geoms", [cascaded]))
    assert len(getattr(merged, "geoms", [merged])) == n_parts


@pytest.mark.parametrize("seed", range(3))
def test_both_merges_give_the_same_free_space_and_components(seed):
    world = WorldView.from_shapes((20.0, 20.0), 0.2, _clutter(seed + 7, 120, 20.0))
    a = world.free_space(0.2, merge="cascaded")
    b = world.free_space(0.2, merge="components")
    assert a is not b  # two memo entries
    assert a.symmetric_difference(b).area < 1e-9 * a.area
    rng = np.random.default_rng(seed)
    pts = [p for p in rng.uniform(0.5, 19.5, (40, 2)) if world.clearance(p) > 0.05]
    for p, q in zip(pts[::2], pts[1::2], strict=False):
        assert world.connected(p, q, merge="cascaded") == world.connected(p, q, merge="components")


def test_the_paper_rules_plan_on_the_cascaded_union():
    """``--rules paper`` keeps the geometry its results were fixed with; ours
    builds (and memoises) only the faster merge."""
    assert merge_for("paper") == "cascaded" and merge_for("ours") == "components"
    shapes = _clutter(3, 60, 20.0)
    for rules in ("paper", "ours"):
        world = WorldView.from_shapes((20.0, 20.0), 0.2, shapes)
        tuning = dataclasses.replace(Tuning(), rules=rules)
        plan(world, (1.0, 1.0), (19.0, 19.0), Params(), "improved-apf-rs", tuning)
        built = set(world.memo("free_space"))
        assert (0.0 in built) == (rules == "paper")
        assert ((0.0, "components") in built) == (rules == "ours")


def test_an_unknown_merge_is_named():
    world = WorldView.from_shapes((10.0, 10.0), 0.2, [Cylinder((5.0, 5.0), 1.0)])
    with pytest.raises(ValueError, match="merge must be one of cascaded, components"):
        world.free_space(0.0, merge="fast")
    assert MERGES == ("cascaded", "components")
