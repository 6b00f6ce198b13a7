"""The seeded world families (apf_mujoco.bench.families) and their benchmark
(apf_mujoco.bench.family_benchmark): determinism, solvable cases, obstacle counts,
round trips through the scenario files; the benchmark's records, and that it counts
a colliding path as a failure. Planner quality on the families is tested elsewhere."""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest

from apf_mujoco.bench import families as fam
from apf_mujoco.bench import family_benchmark as fb
from apf_mujoco.bench.families import (
    FAMILIES,
    GenerationError,
    expected_obstacles,
    family_scenario,
)
from apf_mujoco.bench.scenario_writer import write_scenario
from apf_mujoco.planning.scenario import Box, Cylinder, load_scenario
from apf_mujoco.planning.world import WorldView

SIZE = 20.0
CASES = 3


@pytest.fixture(scope="module")
def worlds() -> dict[str, object]:
    """One small world per family (seed 1), built once."""
    return {f: family_scenario(f, size=SIZE, seed=1, n_cases=CASES) for f in FAMILIES}


@pytest.mark.parametrize("family", FAMILIES)
def test_family(family: str, worlds: dict, tmp_path) -> None:
    scn = worlds[family]
    # deterministic under the seed; another seed gives another world
    assert family_scenario(family, size=SIZE, seed=1, n_cases=CASES) == scn
    other = family_scenario(family, size=SIZE, seed=2, n_cases=CASES)
    assert other.obstacles != scn.obstacles
    # the documented obstacle count
    lo, hi = expected_obstacles(family, SIZE)
    assert lo <= len(scn.obstacles) <= hi, (len(scn.obstacles), lo, hi)
    assert scn.world_size == (SIZE, SIZE)
    assert len(scn.cases) == CASES
    # every case valid (SCENARIO.md, plus the margin) and solvable, far apart
    world = WorldView.from_shapes(scn.world_size, scn.robot.radius, scn.obstacles)
    r = scn.robot.radius
    margin = fam.COMMON_OPTIONS["margin"]
    for case in scn.cases:
        for p in (case.start, case.goal):
            assert r <= p[0] <= SIZE - r and r <= p[1] <= SIZE - r
            assert world.clearance(p) >= margin - 1e-9
        assert world.connected(case.start, case.goal)
        assert math.dist(case.start, case.goal) >= 0.5 * SIZE - 1e-9
    # round trip through the file format
    for name in ("w.yaml", "w.json"):
        path = write_scenario(scn, tmp_path / name)
        back = load_scenario(path)
        assert dataclasses.replace(back, source=scn.source) == scn


def test_family_shapes(worlds: dict) -> None:
    """What each family is made of."""
    kinds = {f: {type(o) for o in worlds[f].obstacles} for f in FAMILIES}
    assert kinds["forest"] == {Cylinder}
    assert kinds["maze"] == kinds["rooms"] == kinds["grid"] == {Box}
    assert kinds["paper_like"] == {Box, Cylinder}
    assert kinds["warehouse"] == kinds["cave"] == kinds["dense_grid"] == {Box}
    assert kinds["city"] == {Box, Cylinder}  # buildings, kiosks and trees
    # the maze fills the world and its walls are thin; the forest keeps its gap
    walls = worlds["maze"].obstacles
    assert all(min(b.size) == pytest.approx(0.15) for b in walls)
    assert max(max(b.size) for b in walls) > SIZE / 4  # collinear pieces merged
    trees = worlds["forest"].obstacles
    c = np.array([t.center for t in trees])
    rad = np.array([t.radius for t in trees])
    gap = np.hypot(*(c[:, None] - c[None]).transpose(2, 0, 1)) - rad[:, None] - rad[None]
    np.fill_diagonal(gap, np.inf)
    assert gap.min() >= 2 * (0.2 + 0.2) - 1e-9
    world = WorldView.from_shapes((SIZE, SIZE), 0.2, trees)
    assert world.free_space(0.0).geom_type == "Polygon"  # passable everywhere


def test_options_change_the_world() -> None:
    a = family_scenario("maze", size=SIZE, seed=0, n_cases=1)
    b = family_scenario("maze", size=SIZE, seed=0, n_cases=1, loops=0.3)
    wall = [sum(max(o.size) for o in s.obstacles) for s in (a, b)]
    assert wall[1] < 0.85 * wall[0]  # about 30 % of the inner walls knocked out
    dense = family_scenario("grid", size=SIZE, seed=0, n_cases=1, density=0.3)
    sparse = family_scenario("grid", size=SIZE, seed=0, n_cases=1, density=0.1)
    assert len(dense.obstacles) > len(sparse.obstacles)
    trees = family_scenario("forest", size=SIZE, seed=0, n_cases=1, density=5.0)
    assert len(trees.obstacles) == 20


# ------------------------------------------------------------ the families of issue 26


def _free_parts(scn, offset: float = 0.0) -> int:
    world = WorldView.from_shapes(scn.world_size, scn.robot.radius, scn.obstacles)
    free = world.free_space(offset)
    return 1 if free.geom_type == "Polygon" else len(free.geoms)


@pytest.mark.parametrize("size", [SIZE, 50.0])
def test_warehouse_aisles_and_cases(size: float, worlds: dict) -> None:
    """Rows of shelves with aisles of 1-3 robot widths between them, cross aisles
    between the shelf runs, the hall's walls; cases from one aisle to another."""
    scn = worlds["warehouse"] if size == SIZE else family_scenario("warehouse", size=size, seed=3)
    r = scn.robot.radius
    lo, hi = expected_obstacles("warehouse", size)
    assert lo <= len(scn.obstacles) <= hi
    walls = [b for b in scn.obstacles if max(b.size) == pytest.approx(size)]
    shelves = [b for b in scn.obstacles if max(b.size) < size]
    assert len(walls) == 4 and all(min(b.size) == pytest.approx(0.3) for b in walls)
    along = 0 if shelves[0].size[0] > shelves[0].size[1] else 1  # rows parallel to this axis
    assert all(b.size[along] > b.size[1 - along] for b in shelves)
    rows = sorted({round(b.center[1 - along], 9) for b in shelves})
    depth = shelves[0].size[1 - along]
    aisles = np.diff(rows) - depth
    assert len(aisles) >= 5
    assert aisles.min() >= 1.25 * 2 * r - 1e-9 and aisles.max() <= 3 * 2 * r + 1e-9, aisles
    assert np.ptp(aisles) > 0.2 * r  # drawn per aisle
    runs = sorted({round(b.center[along], 9) for b in shelves})
    if size > SIZE:  # cross aisles of 4 robot widths between the runs of a row
        ends = sorted(
            (b.center[along] - b.size[along] / 2, b.center[along] + b.size[along] / 2)
            for b in shelves
            if round(b.center[1 - along], 9) == rows[0]
        )
        gaps = [b[0] - a[1] for a, b in itertools.pairwise(ends)]
        assert len(runs) >= 3 and gaps == pytest.approx([8 * r] * len(gaps))
    assert _free_parts(scn) == 1
    mids = (np.array(rows[:-1]) + np.array(rows[1:])) / 2
    for case in scn.cases:
        for p in (case.start, case.goal):
            assert np.abs(mids - p[1 - along]).min() < 1e-9  # on an aisle's centre line


def test_city_streets_are_wide_enough(worlds: dict) -> None:
    """Every street and alley leaves the robot ``margin`` to spare (free C-space
    shrunk by it is one piece), at 20 m and at 100 m; the big city has blocks of
    different sizes, split blocks, closed streets and kiosks."""
    margin = fam.COMMON_OPTIONS["margin"]
    big = family_scenario("city", size=100.0, seed=0, n_cases=1)
    lo, hi = expected_obstacles("city", 100.0)
    assert lo <= len(big.obstacles) <= hi
    for scn in (worlds["city"], big):
        assert _free_parts(scn, margin) == 1
    boxes = [o for o in big.obstacles if isinstance(o, Box)]
    kiosks = [o for o in big.obstacles if isinstance(o, Cylinder)]
    assert 10 <= len(kiosks) < len(boxes)
    widths = sorted({round(b.size[0], 6) for b in boxes})
    assert widths[-1] > 2 * widths[0]  # blocks of different sizes, buildings of split ones
    # two buildings face each other across a street (>= 3 m, street_width[0]) or
    # an alley (3 robot widths), or they touch (a building across a closed street)
    low = np.array([np.subtract(b.center, np.divide(b.size, 2)) for b in boxes])
    high = np.array([np.add(b.center, np.divide(b.size, 2)) for b in boxes])
    gap = np.maximum(low[:, None] - high[None], low[None] - high[:, None])  # per axis, > 0: apart
    facing = (gap > 1e-9) & (gap[..., ::-1] < -1e-9)  # apart on one axis, overlapping on the other
    widths = gap[facing]
    alley = 6 * big.robot.radius
    assert (np.abs(widths - alley) < 1e-9).any()
    touching = (gap.max(axis=-1) <= 1e-9) & ~np.eye(len(boxes), dtype=bool)
    assert touching.any()  # a closed street
    assert widths[np.abs(widths - alley) > 1e-9].min() >= 3.0 - 1e-9


def test_cave_is_one_cave() -> None:
    """The 4-5 rule smooths the random fill, the smaller free regions are filled:
    free C-space is one component; the cells are stretched to fill the world."""
    from apf_mujoco.bench.families import cave

    lone = np.zeros((5, 5), dtype=bool)
    lone[2, 2] = True
    assert not cave.smooth(lone)[2, 2]  # a lone wall falls
    hole = ~lone
    assert cave.smooth(hole)[2, 2] and cave.smooth(hole)[0, 0]  # a lone hole fills
    two = np.ones((4, 7), dtype=bool)
    two[1:3, 1:3] = False  # 4 cells
    two[1, 4:6] = False  # 2 cells
    kept = cave.largest_region(two)
    assert kept[1, 4:6].all() and not kept[1:3, 1:3].any()
    for size, seed in ((SIZE, 1), (50.0, 0)):
        scn = family_scenario("cave", size=size, seed=seed, n_cases=2)
        lo, hi = expected_obstacles("cave", size)
        assert lo <= len(scn.obstacles) <= hi and _free_parts(scn) == 1
        blocked = sum(b.size[0] * b.size[1] for b in scn.obstacles) / size**2
        assert 0.25 < blocked < 0.8, blocked  # measured 0.36-0.78 at 20 m, 0.35-0.44 at 50
        cell = min(min(b.size) for b in scn.obstacles)
        assert cell >= 4 * scn.robot.radius and size / cell == pytest.approx(round(size / cell))


def test_dense_grid_density_and_cells(worlds: dict) -> None:
    """Cells a robot diameter (and an eighth) wide, blocked in the asked fraction
    (+-3 % at 50 m); the cases connected although the free space falls apart."""
    from apf_mujoco.bench.families import dense_grid
    from apf_mujoco.bench.families.family import Common

    common = Common(50.0, 0.2, 0.2, 0.5, 20, "known")
    for density in (0.25, 0.2, 0.3):
        boxes, _ = dense_grid.build(
            np.random.default_rng(round(100 * density)), common, density=density
        )
        cell = min(min(b.size) for b in boxes)
        assert cell == pytest.approx(2.25 * 0.2)
        blocked = sum(b.size[0] * b.size[1] for b in boxes) / (int(50.0 // cell) * cell) ** 2
        assert abs(blocked - density) <= 0.03, (density, blocked)
        if density == 0.25:
            lo, hi = expected_obstacles("dense_grid", 50.0)
            assert lo <= len(boxes) <= hi
    scn = worlds["dense_grid"]
    assert _free_parts(scn) > 1  # pockets: the cases were placed in one component
    world = WorldView.from_shapes(scn.world_size, scn.robot.radius, scn.obstacles)
    assert all(world.connected(c.start, c.goal) for c in scn.cases)


@pytest.mark.parametrize(
    ("kwargs", "named"),
    [
        ({"family": "swamp"}, "family"),
        ({"family": "maze", "size": 2.0}, "size"),
        ({"family": "maze", "seed": -1}, "seed"),
        ({"family": "maze", "n_cases": 0}, "n_cases"),
        ({"family": "maze", "robot_radius": 0.0}, "robot_radius"),
        ({"family": "maze", "wall_width": 0.1}, "wall_width"),
        ({"family": "grid", "density": 0.9}, "density"),
        ({"family": "forest", "min_gap": 0.3}, "min_gap"),
        ({"family": "forest", "radius": (0.5, 0.1)}, "radius"),
        ({"family": "rooms", "door_width": 0.3}, "door_width"),
        ({"family": "maze", "corridor_width": 15.0}, "corridor_width"),
        ({"family": "paper_like", "knowledge": "psychic"}, "knowledge"),
        ({"family": "rooms", "movers": -1}, "movers"),
        ({"family": "rooms", "movers": 21}, "movers"),
        ({"family": "rooms", "movers": 1.5}, "movers"),
        ({"family": "warehouse", "aisle_width": 0.4}, "aisle_width"),
        ({"family": "warehouse", "aisle_width": (0.9, 0.6)}, "aisle_width"),
        ({"family": "warehouse", "cross_aisle_width": 11.0}, "cross_aisle_width"),
        ({"family": "warehouse", "size": 6.0, "shelf_length": 5.0}, "shelf_length"),
        ({"family": "city", "street_width": (1.5, 2.0)}, "street_width"),
        ({"family": "city", "alley_width": 0.5}, "alley_width"),
        ({"family": "city", "size": 5.0}, "street_width"),
        ({"family": "cave", "cell_size": 0.4}, "cell_size"),
        ({"family": "cave", "fill": 0.8}, "fill"),
        ({"family": "dense_grid", "density": 0.6}, "density"),
        ({"family": "dense_grid", "size": 200.0}, "cell_size"),  # 32 000 boxes
    ],
)
def test_bad_arguments_are_named(kwargs: dict, named: str) -> None:
    kwargs = dict(kwargs)
    family = kwargs.pop("family")
    with pytest.raises(GenerationError, match=named):
        family_scenario(family, **kwargs)


def test_command_lines(tmp_path, capsys) -> None:
    from apf_mujoco.bench import random_worlds

    out = tmp_path / "rooms.yaml"
    assert random_worlds.main([str(out), "--family", "rooms", "--cases", "2", "--seed", "4"]) == 0
    expected = family_scenario("rooms", seed=4, n_cases=2)
    assert dataclasses.replace(load_scenario(out), source="") == dataclasses.replace(
        expected, source=""
    )
    assert random_worlds.main([str(out), "--family", "rooms", "--size", "20", "30"]) == 2
    assert "square" in capsys.readouterr().err
    out2 = tmp_path / "forest.json"
    argv = ["--family", "forest", "--seed", "3", "--out", str(out2), "-o", "density=5"]
    assert fam.main(argv) == 0
    assert len(load_scenario(out2).obstacles) == 20
    assert fam.main(["--family", "forest", "--out", str(out2), "-o", "densty=5"]) == 2
    assert "densty" in capsys.readouterr().err
    out3 = tmp_path / "cave.yaml"
    assert fam.main(["--family", "cave", "--out", str(out3), "-o", "fill=0.4"]) == 0
    assert load_scenario(out3).obstacles == family_scenario("cave", fill=0.4).obstacles


# ------------------------------------------------------------------------- benchmark


def test_path_clearance_is_independent_and_exact() -> None:
    scn = family_scenario("paper_like", size=SIZE, seed=0, n_cases=1)
    wall = dataclasses.replace(
        scn, obstacles=(Box((10.0, 10.0), (1.0, 4.0)), Cylinder((4.0, 4.0), 1.0))
    )
    r = wall.robot.radius
    through = np.array([[5.0, 10.0], [15.0, 10.0]])
    assert fb.path_clearance(wall, through) < 0
    ok, reason, _ = fb.judge_path(wall, through[0], through[-1], through)
    assert (ok, reason) == (False, "collision")
    past = np.array([[8.0, 14.0], [12.0, 14.0]])  # 2 m above the box
    assert fb.path_clearance(wall, past) == pytest.approx(2.0 - r)
    near_disc = np.array([[1.0, 6.0], [7.0, 6.0]])  # 2 m from the centre
    assert fb.path_clearance(wall, near_disc) == pytest.approx(1.0 - r)
    ok, reason, _ = fb.judge_path(wall, (1.0, 6.0), (7.0, 5.0), near_disc)
    assert (ok, reason) == (False, "bad_path")  # does not reach the goal


def test_visibility_shortest_path_round_a_disc() -> None:
    world = WorldView.from_shapes((10.0, 10.0), 0.2, [Cylinder((5.0, 5.0), 1.0)])
    res = fb.visibility_shortest_path(world, (2.0, 5.0), (8.0, 5.0))
    R, d = 1.2, 3.0  # C-space radius, centre distance of start and goal
    exact = 2 * math.sqrt(d * d - R * R) + R * (math.pi - 2 * math.acos(R / d))
    assert exact * (1 - 1e-3) <= res.length <= exact + 1e-9
    assert np.allclose(res.path[0], (2.0, 5.0)) and np.allclose(res.path[-1], (8.0, 5.0))
    straight = fb.visibility_shortest_path(world, (1.0, 1.0), (9.0, 1.0))
    assert straight.length == pytest.approx(8.0)
    walled = WorldView.from_shapes((10.0, 10.0), 0.2, [Box((5.0, 5.0), (0.4, 10.0))])
    assert not fb.visibility_shortest_path(walled, (2.0, 5.0), (8.0, 5.0)).reachable


def test_benchmark_records_and_collisions(monkeypatch) -> None:
    """One tiny world; our planner replaced by one that drives straight through walls."""
    from apf_mujoco.planning import planners

    scn = family_scenario("maze", size=SIZE, seed=0, n_cases=1)
    case = scn.cases[0]
    straight = np.array([case.start, case.goal])
    assert fb.path_clearance(scn, straight) < 0  # through the maze's walls

    def through_walls(scenario, case, planner="improved-apf-rs", **_):
        path = np.array([case.start, case.goal], dtype=float)
        return planners.PlanResult(planner, True, "", path, path, 1.0)

    cfg = fb.FamilyBenchConfig(
        families=("maze",),
        sizes=(SIZE,),
        seeds=(0,),
        cases=1,
        planners=("improved-apf-rs",),
        ompl_time_limit=0.2,
        workers=1,
        warm_up=False,  # nothing timed is asserted: spare the compilation
    )
    monkeypatch.setattr(planners, "plan_case", through_walls)
    data = fb.run_family_benchmark(cfg)
    assert set(data) == {"config", "meta", "worlds", "records", "summary"}
    rules = fb.rule_sets()
    ours = [r for r in data["records"] if r["kind"] == "ours"]
    assert len(ours) == len(rules)
    fields = {
        "family",
        "size",
        "seed",
        "world",
        "case",
        "planner",
        "kind",
        "rules",
        "success",
        "claimed_success",
        "reason",
        "collided",
        "min_clearance_m",
        "length_m",
        "optimal_m",
        "ratio",
        "plan_time_ms",
        "solvable",
    }
    for rec in data["records"]:
        assert fields <= set(rec), fields - set(rec)
        assert (rec["family"], rec["size"], rec["seed"], rec["case"]) == ("maze", SIZE, 0, "c1")
        assert rec["solvable"] is True
        assert rec["optimal_m"] > math.dist(case.start, case.goal)  # walls in the way
    for rec in ours:
        assert rec["claimed_success"] and not rec["success"]
        assert rec["collided"] and rec["reason"] == "collision"
        assert rec["min_clearance_m"] < 0 and math.isnan(rec["ratio"])
    peers = [r for r in data["records"] if r["kind"] == "ompl"]
    assert len(peers) == (2 if data["meta"]["ompl_available"] else 0)
    for rec in peers:
        if rec["success"]:
            assert rec["min_clearance_m"] >= -fb.COLLISION_TOLERANCE
            assert rec["ratio"] >= 1 - 1e-9
    row = next(r for r in data["summary"] if r["kind"] == "ours")
    assert (row["successes"], row["solvable"], row["collisions"]) == (0, 1, 1)
    table = fb.family_markdown(data)
    assert table.startswith("| family |") and "0 / 1 (1 collided)" in table


def test_movers_cross_the_ways_and_leave_the_world_alone() -> None:
    """``movers``: moving cylinders across the cases' shortest ways, clear of the
    walls where they patrol and of every start and goal; the static world and
    the cases stay as they were, and the same seed gives the same movers."""
    from shapely.geometry import LineString, Point

    from apf_mujoco.planning.geodesic import geodesic_way
    from apf_mujoco.planning.scenario import Params, Tuning

    plain = family_scenario("rooms", size=12.0, seed=2, n_cases=2)
    scn = family_scenario("rooms", size=12.0, seed=2, n_cases=2, movers=3)
    again = family_scenario("rooms", size=12.0, seed=2, n_cases=2, movers=3)
    assert scn.obstacles == plain.obstacles and scn.cases == plain.cases
    assert scn.moving_obstacles == again.moving_obstacles and len(scn.moving_obstacles) >= 2
    world = WorldView.from_shapes(scn.world_size, scn.robot.radius, scn.obstacles)
    ways = [LineString(geodesic_way(world, c.start, c.goal, Params(), Tuning())) for c in scn.cases]
    for m in scn.moving_obstacles:
        a, b = (np.asarray(p) for p in m.motion.path)
        patrol = LineString([a, b])
        assert any(patrol.intersects(w) for w in ways), "crosses a way"
        for t in np.linspace(0.0, 1.0, 21):
            # the cylinder keeps 0.05 m off every wall along its patrol
            gap = world.clearance(a + t * (b - a)) + scn.robot.radius - m.shape.radius
            assert gap >= 0.05 - 1e-9
        for c in scn.cases:
            for x in (c.start, c.goal):
                assert patrol.distance(Point(x)) > m.shape.radius + scn.robot.radius
