"""Tests for apf_mujoco.map_import and ``apf-mujoco import-map``: ROS map_server and
MovingAI maps read into scenarios, on small maps written here."""

from __future__ import annotations

import math
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, Point
from shapely.geometry import box as rect

from apf_mujoco import cli
from apf_mujoco.map_import import (
    MAX_MAP_SIDE,
    MapImportError,
    cell_center,
    import_map,
    read_movingai_map,
    read_ros_map,
    read_scen,
)
from apf_mujoco.planning.planners import plan_case, warm_up
from apf_mujoco.planning.scenario import MAX_OBSTACLES, load_scenario
from apf_mujoco.planning.world import WorldView

# A ROS map image (grey levels as map_server's map_saver writes them: 254 free,
# 0 occupied, 205 unknown); row 0 is the top row.
FREE, OCC, UNK = 254, 0, 205
ROS_IMAGE = np.full((8, 12), FREE, dtype=np.uint8)
ROS_IMAGE[2, 2:9] = OCC  # a wall in the upper half
ROS_IMAGE[5:8, 6] = OCC  # a wall down to the bottom border
ROS_IMAGE[6, 9:11] = UNK  # a patch of unknown

MAZE = """\
type octile
height 7
width 9
map
.........
.@@@@@@@.
.......@.
@@@@@@.@.
.......@.
.@@@@@@@.
.........
"""


def ros_yaml(folder: Path, image: str, **keys) -> Path:
    values = {
        "image": image,
        "resolution": 0.5,
        "origin": [-3.0, 2.0, 0.0],
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
        **keys,
    }
    lines = [f"{k}: {v}" for k, v in values.items() if v is not None]
    path = folder / "map.yaml"
    path.write_text("\n".join(lines) + "\n")
    return path


def write_p5(path: Path, img: np.ndarray, maxval: int = 255) -> Path:
    rows, cols = img.shape
    data = img.astype(">u2" if maxval > 255 else np.uint8).tobytes()
    path.write_bytes(f"P5\n# written by a test\n{cols} {rows}\n{maxval}\n".encode() + data)
    return path


def write_p2(path: Path, img: np.ndarray) -> Path:
    rows, cols = img.shape
    body = "\n".join(" ".join(str(int(v)) for v in row) for row in img)
    path.write_text(f"P2\n# plain\n{cols} {rows}\n255\n{body}\n")
    return path


def expected_occupied(img: np.ndarray, unknown_occupied: bool = True) -> np.ndarray:
    return (img == OCC) | ((img == UNK) & unknown_occupied)


def boxes_union(scenario):
    return shapely.union_all([shapely.Polygon(b.corners()) for b in scenario.obstacles])


def occupied_from_boxes(scenario, rows: int, cols: int, cs: float) -> np.ndarray:
    """The cells whose centre lies in a box: the boxes rasterised back."""
    union = boxes_union(scenario)
    xs, ys = np.meshgrid((np.arange(cols) + 0.5) * cs, (rows - np.arange(rows) - 0.5) * cs)
    return shapely.contains_xy(union, xs, ys)


def assert_boxes_are_the_cells(scenario, occupied: np.ndarray, cs: float) -> None:
    rows, cols = occupied.shape
    assert np.array_equal(occupied_from_boxes(scenario, rows, cols, cs), occupied)
    polys = [shapely.Polygon(b.corners()) for b in scenario.obstacles]
    union = shapely.union_all(polys) if polys else shapely.Polygon()
    assert sum(p.area for p in polys) == pytest.approx(union.area)  # disjoint
    assert union.area == pytest.approx(occupied.sum() * cs * cs)


def assert_clear_path(scenario, path: np.ndarray) -> None:
    """Clearance >= 0, checked with shapely against the boxes grown by the robot radius
    and the border shrunk by it (independent of the planner's own geometry)."""
    r = scenario.robot.radius
    w, h = scenario.world_size
    inside = rect(r, r, w - r, h - r)
    tol = 1e-6
    line = LineString(path) if len(path) > 1 else Point(path[0])
    assert inside.buffer(tol).contains(line)
    assert boxes_union(scenario).distance(line) >= r - tol  # exact: no buffer polygon


@pytest.fixture(scope="module")
def warm():
    """The planners' compiled kernels loaded (or compiled) before any plan is timed:
    compiling counts against a plan's time budget otherwise."""
    warm_up()


def run(argv, capsys):
    code = cli.main(argv)
    out, err = capsys.readouterr()
    return code, out, err


# ----------------------------------------------------------------------- ROS maps


@pytest.mark.parametrize("fmt", ["p5", "p2", "png"])
def test_ros_image_formats_read_the_same_cells(tmp_path, fmt):
    if fmt == "p5":
        write_p5(tmp_path / "m.pgm", ROS_IMAGE)
    elif fmt == "p2":
        write_p2(tmp_path / "m.pgm", ROS_IMAGE)
    else:
        iio.imwrite(tmp_path / "m.png", ROS_IMAGE)
    image = "m.png" if fmt == "png" else "m.pgm"
    grid = read_ros_map(ros_yaml(tmp_path, image))
    assert grid.shape == (8, 12)
    assert np.array_equal(grid.occupied, expected_occupied(ROS_IMAGE))
    assert grid.unknown == 2
    assert grid.cell_size == 0.5 and grid.origin == (-3.0, 2.0, 0.0)


def test_ros_16_bit_pgm_and_rgb_png(tmp_path):
    write_p5(tmp_path / "m16.pgm", ROS_IMAGE.astype(np.uint16) * 257, maxval=65535)
    grid = read_ros_map(ros_yaml(tmp_path, "m16.pgm"))
    assert np.array_equal(grid.occupied, expected_occupied(ROS_IMAGE))
    iio.imwrite(tmp_path / "rgb.png", np.repeat(ROS_IMAGE[:, :, None], 3, axis=2))
    grid = read_ros_map(ros_yaml(tmp_path, "rgb.png"))
    assert np.array_equal(grid.occupied, expected_occupied(ROS_IMAGE))


def test_ros_negate_reverses_black_and_white(tmp_path):
    write_p5(tmp_path / "inv.pgm", 255 - ROS_IMAGE)
    grid = read_ros_map(ros_yaml(tmp_path, "inv.pgm", negate=1))
    # p = v / 255 now: white (255 - 0) is occupied, black (255 - 254) free; 50 stays unknown
    assert np.array_equal(grid.occupied, expected_occupied(ROS_IMAGE))
    plain = read_ros_map(ros_yaml(tmp_path, "inv.pgm", negate=0))
    # without negate the inverted image is mostly dark: only the old walls (now 255) are free
    assert np.array_equal(plain.occupied, ROS_IMAGE != OCC) and plain.unknown == 0


def test_ros_thresholds_and_unknown_cells(tmp_path):
    img = np.array([[0, 89, 90, 204, 205, 206, 254, 255]], dtype=np.uint8)
    write_p5(tmp_path / "t.pgm", img)
    # p = (255 - v) / 255: 0 -> 1.0, 89 -> 0.651 (> 0.65), 90 -> 0.647, 204 -> 0.2,
    # 205 -> 0.196078 (not < 0.196), 206 -> 0.192, 254, 255 -> free
    grid = read_ros_map(ros_yaml(tmp_path, "t.pgm"), unknown="free")
    assert grid.occupied.tolist() == [[True, True, False, False, False, False, False, False]]
    assert grid.unknown == 3  # 90, 204, 205
    grid = read_ros_map(ros_yaml(tmp_path, "t.pgm"), unknown="occupied")
    assert grid.occupied.tolist() == [[True, True, True, True, True, False, False, False]]


def test_ros_raw_mode_reads_percentages(tmp_path):
    img = np.array([[0, 10, 50, 66, 100, 101, 255]], dtype=np.uint8)
    write_p5(tmp_path / "raw.pgm", img)
    grid = read_ros_map(ros_yaml(tmp_path, "raw.pgm", mode="raw"), unknown="free")
    assert grid.occupied.tolist() == [[False, False, False, True, True, False, False]]
    assert grid.unknown == 3  # 50 (between the thresholds), 101 and 255 (not a percentage)


def test_ros_scale_mode_leaves_alpha_out_trinary_averages_it_in(tmp_path):
    rgba = np.zeros((1, 2, 4), dtype=np.uint8)
    rgba[0, 0] = (205, 205, 205, 255)  # unknown grey, opaque
    rgba[0, 1] = (0, 0, 0, 255)  # black, opaque
    iio.imwrite(tmp_path / "a.png", rgba)
    scale = read_ros_map(ros_yaml(tmp_path, "a.png", mode="scale"), unknown="occupied")
    assert scale.occupied.tolist() == [[True, True]] and scale.unknown == 1
    # map_server's trinary mode averages alpha in: (205 * 3 + 255) / 4 = 217.5 is free,
    # (0 * 3 + 255) / 4 = 63.75 is p = 0.75, occupied
    trinary = read_ros_map(ros_yaml(tmp_path, "a.png"), unknown="occupied")
    assert trinary.occupied.tolist() == [[False, True]] and trinary.unknown == 0


def test_ros_import_world_boxes_and_origin(tmp_path):
    write_p5(tmp_path / "m.pgm", ROS_IMAGE)
    res = import_map(ros_yaml(tmp_path, "m.pgm"), random_cases=3, seed=2)
    scn = res.scenario
    assert scn.world_size == (12 * 0.5, 8 * 0.5)  # cells x resolution
    assert_boxes_are_the_cells(scn, expected_occupied(ROS_IMAGE), 0.5)
    assert res.boxes == len(scn.obstacles) < expected_occupied(ROS_IMAGE).sum()
    assert "ROS map origin (-3, 2, yaw 0)" in res.summary()
    assert "world (u, v) is (-3 + u, 2 + v)" in res.header()
    # --cell-size overrides the resolution
    res = import_map(ros_yaml(tmp_path, "m.pgm"), cell_size=2.0, random_cases=1)
    assert res.scenario.world_size == (24.0, 16.0)
    assert_boxes_are_the_cells(res.scenario, expected_occupied(ROS_IMAGE), 2.0)


def test_ros_origin_yaw_is_recorded_not_refused(tmp_path):
    write_p5(tmp_path / "m.pgm", ROS_IMAGE)
    res = import_map(ros_yaml(tmp_path, "m.pgm", origin=[1.0, 2.0, 0.5]), random_cases=1)
    assert res.grid.origin == (1.0, 2.0, 0.5)
    assert "yaw 0.5" in res.summary()
    assert "u cos(0.5) - v sin(0.5)" in res.header()


def test_ros_yaml_reads_exponents_as_numbers_and_refuses_duplicate_keys(tmp_path, capsys):
    """As ROS's yaml-cpp: ``5e-1`` and ``-1e1`` are numbers (YAML 1.1 would read them
    as strings); a key given twice is an error naming it, not the last one silently."""
    write_p5(tmp_path / "m.pgm", ROS_IMAGE)
    grid = read_ros_map(ros_yaml(tmp_path, "m.pgm", resolution="5e-1", origin="[-1e1, 0, 0]"))
    assert grid.cell_size == 0.5 and grid.origin == (-10.0, 0.0, 0.0)
    yml = ros_yaml(tmp_path, "m.pgm")
    yml.write_text(yml.read_text() + "resolution: 0.25\n")
    with pytest.raises(MapImportError, match=r"map\.yaml: .*duplicate key 'resolution'"):
        read_ros_map(yml)
    code, _, err = run(["import-map", str(yml), "--out", str(tmp_path / "o.yaml")], capsys)
    assert code == 2 and err.count("\n") == 1 and "duplicate key 'resolution'" in err


# ----------------------------------------------------------------------- MovingAI


def write_movingai(folder: Path, text: str = MAZE, scen_lines=()) -> tuple[Path, Path]:
    mp = folder / "maze.map"
    mp.write_text(text)
    sc = folder / "maze.scen"
    sc.write_text("version 1\n" + "".join(line + "\n" for line in scen_lines))
    return mp, sc


def scen_line(bucket, sx, sy, gx, gy, opt=1.0, w=9, h=7):
    return "\t".join(map(str, (bucket, "maze.map", w, h, sx, sy, gx, gy, opt)))


def test_movingai_map_cells(tmp_path):
    mp, _ = write_movingai(tmp_path, MAZE.replace("\n.........\n", "\nT.GS.O.W.\n", 1))
    grid = read_movingai_map(mp)
    assert grid.shape == (7, 9) and grid.cell_size == 1.0
    assert grid.occupied[1].tolist() == [False] + [True] * 7 + [False]
    # T, O and W are blocked; '.', G and S passable
    assert grid.occupied[0].tolist() == [True, False, False, False, False, True, False, True, False]


def test_movingai_scen_cases_at_cell_centres(tmp_path):
    lines = [
        scen_line(0, 0, 0, 8, 6, 20.5),  # line 2: top-left to bottom-right
        scen_line(0, 1, 1, 0, 6),  # line 3: start on a wall: skipped
        scen_line(1, 0, 2, 6, 2, 6.0),  # line 4
        scen_line(1, 3, 4, 8, 0),  # line 5
    ]
    mp, sc = write_movingai(tmp_path, scen_lines=lines)
    res = import_map(mp, scen=sc, cell_size=2.0)
    cases = {c.name: c for c in res.scenario.cases}
    assert list(cases) == ["scen-2", "scen-4", "scen-5"]
    assert res.skipped == (3,)
    # hand-computed: x = (col + 0.5) * 2, y = (7 - row - 0.5) * 2
    assert cases["scen-2"].start == (1.0, 13.0) and cases["scen-2"].goal == (17.0, 1.0)
    assert cases["scen-4"].start == (1.0, 9.0) and cases["scen-4"].goal == (13.0, 9.0)
    assert cell_center(3, 4, 7, 2.0) == (7.0, 5.0) == cases["scen-5"].start
    assert res.scenario.world_size == (18.0, 14.0)
    assert "1 scen pair skipped" in res.summary() and "line 3" in res.summary()
    # one bucket, at most N
    res = import_map(mp, scen=sc, bucket=1)
    assert [c.name for c in res.scenario.cases] == ["scen-4", "scen-5"] and not res.skipped
    res = import_map(mp, scen=sc, max_cases=1)
    assert [c.name for c in res.scenario.cases] == ["scen-2"] and not res.skipped


def test_movingai_pairs_too_close_for_the_robot_are_skipped(tmp_path):
    # corridors one cell wide: a robot of radius 0.6 m fits nowhere with 1 m cells
    mp, sc = write_movingai(tmp_path, scen_lines=[scen_line(0, 0, 0, 8, 6)])
    assert import_map(mp, scen=sc, robot_radius=0.5).scenario.cases  # exactly touching: valid
    with pytest.raises(MapImportError, match=r"maze\.scen: none of its 1 problems is valid"):
        import_map(mp, scen=sc, robot_radius=0.6)
    # with 2 m cells it fits again
    assert len(import_map(mp, scen=sc, robot_radius=0.6, cell_size=2.0).scenario.cases) == 1


def test_imported_maze_plans_with_clearance(tmp_path, warm):
    mp, sc = write_movingai(
        tmp_path, scen_lines=[scen_line(0, 0, 0, 8, 6, 24.0), scen_line(0, 0, 4, 8, 2)]
    )
    res = import_map(mp, scen=sc, random_cases=2, seed=5)
    scn = res.scenario
    assert_boxes_are_the_cells(scn, read_movingai_map(mp).occupied, 1.0)
    assert res.boxes <= 6  # 23 wall cells
    for case in scn.cases:
        result = plan_case(scn, case)
        assert result.success, (case.name, result.reason)
        assert np.allclose(result.path[0], case.start) and np.allclose(result.path[-1], case.goal)
        assert_clear_path(scn, result.path)


# ---------------------------------------------------------------- cases, round trip


def test_random_cases_are_seeded_valid_and_solvable(tmp_path):
    mp, _ = write_movingai(tmp_path)
    a = import_map(mp, random_cases=6, seed=11).scenario
    b = import_map(mp, random_cases=6, seed=11).scenario
    c = import_map(mp, random_cases=6, seed=12).scenario
    assert a.cases == b.cases and a.cases != c.cases
    assert [x.name for x in a.cases] == [f"random-{i}" for i in range(1, 7)]
    for scn in (a, c):
        world = WorldView.for_case(scn, scn.cases[0])
        for case in scn.cases:
            assert world.clearance(case.start) > 0 and world.clearance(case.goal) > 0
            assert world.connected(case.start, case.goal)
            assert math.dist(case.start, case.goal) > 0


def test_random_cases_in_components_for_a_big_robot(tmp_path):
    """A robot as wide as a corridor: the grid check keeps only truly connected pairs."""
    text = MAZE.replace("\n.......@.\n", "\n.@.....@.\n", 1)  # one corridor cut
    mp, _ = write_movingai(tmp_path, text)
    scn = import_map(mp, random_cases=8, seed=0, robot_radius=0.45).scenario
    world = WorldView.for_case(scn, scn.cases[0])
    for case in scn.cases:
        assert world.connected(case.start, case.goal)


def test_ten_random_cases_by_default_and_explicit_cases(tmp_path):
    mp, _ = write_movingai(tmp_path)
    assert len(import_map(mp).scenario.cases) == 10
    res = import_map(mp, cases=[(0.5, 6.5, 8.5, 0.5), (4.0, 4.5, 2.0, 2.5)], knowledge="unknown")
    cases = res.scenario.cases
    assert [c.name for c in cases] == ["case-1", "case-2"]
    assert cases[1].start == (4.0, 4.5) and cases[1].knowledge == "unknown"
    with pytest.raises(MapImportError, match=r"case 1 .*the goal \(4.5, 5.5\) is inside"):
        import_map(mp, cases=[(0.5, 6.5, 4.5, 5.5)])


def test_written_scenario_loads_back(tmp_path, capsys):
    mp, sc = write_movingai(tmp_path, scen_lines=[scen_line(0, 0, 0, 8, 6, 24.0)])
    out = tmp_path / "out" / "maze.yaml"
    code, text, err = run(
        ["import-map", str(mp), "--scen", str(sc), "--out", str(out), "--random-cases", "2"],
        capsys,
    )
    assert code == 0 and err == ""
    assert len(text.strip().splitlines()) == 1
    for needle in ("9 x 7 cells (23 occupied)", "boxes", "3 cases", "world 9 x 7 m"):
        assert needle in text
    expected = import_map(mp, scen=sc, random_cases=2).scenario
    loaded = load_scenario(out)
    assert loaded.obstacles == expected.obstacles and loaded.cases == expected.cases
    assert loaded.world_size == (9.0, 7.0) and loaded.name == "maze"
    assert out.read_text().startswith("# imported by apf-mujoco import-map from a MovingAI map")
    js = tmp_path / "maze.json"
    assert run(["import-map", str(mp), "--out", str(js), "--name", "m2"], capsys)[0] == 0
    assert load_scenario(js).name == "m2"


def test_ros_map_through_the_cli(tmp_path, capsys, warm):
    write_p5(tmp_path / "m.pgm", ROS_IMAGE)
    out = tmp_path / "ros.yaml"
    code, text, _ = run(
        [
            "import-map",
            str(ros_yaml(tmp_path, "m.pgm")),
            "--out",
            str(out),
            "--unknown",
            "free",
            "--case",
            "0.5,3.5,5.5,0.5",
            "--robot-radius",
            "0.25",
        ],
        capsys,
    )
    assert code == 0
    assert "2 unknown made free" in text and "1 case;" in text and "world 6 x 4 m" in text
    scn = load_scenario(out)
    assert scn.robot.radius == 0.25
    assert_boxes_are_the_cells(scn, expected_occupied(ROS_IMAGE, unknown_occupied=False), 0.5)
    result = plan_case(scn, scn.cases[0])
    assert result.success
    assert_clear_path(scn, result.path)


# ------------------------------------------------------------------ bad input: exit 2


def bad_inputs(tmp_path: Path) -> dict[str, tuple[list[str], str]]:
    """name -> (argv after import-map MAP, a message fragment); maps written here."""
    write_p5(tmp_path / "m.pgm", ROS_IMAGE)
    out = str(tmp_path / "out.yaml")
    cases: dict[str, tuple[list[str], str]] = {}

    def ros(name, fragment, image="m.pgm", **keys):
        folder = tmp_path / name
        folder.mkdir()
        if (tmp_path / image).exists():
            (folder / image).write_bytes((tmp_path / image).read_bytes())
        cases[name] = ([str(ros_yaml(folder, image, **keys)), "--out", out], fragment)

    ros("missing-key", "map.yaml: free_thresh: missing required key", free_thresh=None)
    ros("unknown-key", "map.yaml: colour: unknown key", colour=3)
    ros("resolution", "map.yaml: resolution: must be > 0", resolution=0)
    ros("resolution-text", "map.yaml: resolution: must be a number", resolution="fine")
    ros("resolution-inf", "map.yaml: resolution: must be finite", resolution=".inf")
    ros("threshold", "map.yaml: occupied_thresh: must be in [0, 1]", occupied_thresh=1.5)
    ros("free>=occ", "free_thresh (0.7) must be below occupied_thresh (0.65)", free_thresh=0.7)
    ros("mode", "map.yaml: mode: must be one of trinary, scale, raw", mode="binary")
    ros("negate", "map.yaml: negate: must be 0 or 1", negate=2)
    ros("origin", "map.yaml: origin: must be a list [x, y, yaw]", origin=[0, 0])
    ros("no-image", "map.yaml: image: file not found", image="nothere.pgm")
    (tmp_path / "junk.png").write_bytes(b"\x89PNG\r\n\x1a\n not really")
    ros("junk-image", "junk.png: unreadable image", image="junk.png")
    (tmp_path / "short.pgm").write_bytes(b"P5\n12 8\n255\n" + bytes(10))
    ros("truncated-pgm", "short.pgm: unreadable image: truncated PGM", image="short.pgm")
    (tmp_path / "p2bad.pgm").write_text("P2\n3 1\n255\n1 2\n")
    ros("p2-count", "p2bad.pgm: unreadable image: plain PGM has 2 pixel values", image="p2bad.pgm")
    (tmp_path / "huge.pgm").write_bytes(f"P5\n{MAX_MAP_SIDE + 1} 2\n255\n".encode() + bytes(8))
    ros("too-large", "huge.pgm: map too large", image="huge.pgm")
    (tmp_path / "empty.pgm").write_bytes(b"P5\n0 4\n255\n")
    ros("empty-map", "empty.pgm: empty map", image="empty.pgm")
    (folder := tmp_path / "yaml-syntax").mkdir()
    (folder / "map.yaml").write_text("image: [unclosed\n")
    cases["yaml-syntax"] = ([str(folder / "map.yaml"), "--out", out], "YAML syntax error")

    def mai(name, text, fragment, scen=None, extra=()):
        folder = tmp_path / name
        folder.mkdir()
        mp, sc = write_movingai(folder, text, scen or [])
        argv = [str(mp), "--out", out, *(["--scen", str(sc)] if scen is not None else []), *extra]
        cases[name] = (argv, fragment)

    mai(
        "header",
        MAZE.replace("type octile", "type hex"),
        "maze.map: line 1: expected 'type octile'",
    )
    mai("row-length", MAZE.replace(".......@.\n", "......@.\n", 1), "line 7: row of 8 characters")
    mai("terrain", MAZE.replace(".@@@@@@@.", ".@@@X@@@.", 1), "column 5: unknown terrain 'X'")
    mai("few-rows", MAZE.rsplit(".........", 1)[0], "6 map rows, height 7 expected")
    mai("height", MAZE.replace("height 7", "height seven"), "line 2: height must be a whole number")
    mai("no-map-line", "type octile\nheight 2\nwidth 2\n", "no 'map' line")
    mai(
        "scen-line",
        MAZE,
        "maze.scen: line 3: expected 9 tab-separated fields",
        [scen_line(0, 0, 0, 8, 6), "0\tx"],
    )
    mai(
        "scen-number",
        MAZE,
        "maze.scen: line 2: start_x must be a whole number, got 'a'",
        [scen_line(0, "a", 0, 8, 6)],
    )
    mai(
        "scen-size",
        MAZE,
        "maze.scen: line 2: map size 10 x 7 does not match the map (9 x 7)",
        [scen_line(0, 0, 0, 8, 6, w=10)],
    )
    mai(
        "scen-outside",
        MAZE,
        "maze.scen: line 2: goal (9, 6) outside the 9 x 7 map",
        [scen_line(0, 0, 0, 9, 6)],
    )
    mai("scen-empty", MAZE, "maze.scen: no problems in the file", [])
    mai("bucket", MAZE, "no problem in bucket 4", [scen_line(0, 0, 0, 8, 6)], ["--bucket", "4"])
    inside = ["--case", "1.5,5.5,8.5,0.5"]
    mai("case-inside", MAZE, "case 1 ((1.5, 5.5) -> (8.5, 0.5)): the start", None, inside)
    outside = ["--case", "0.5,0.5,8.5,0.5", "--case", "0.5,0.5,9.5,0.5"]
    mai("case-outside", MAZE, "case 2 ((0.5, 0.5) -> (9.5, 0.5)): the goal", None, outside)
    mai("case-syntax", MAZE, "--case: expected X0,Y0,X1,Y1", None, ["--case", "1,2,3"])
    alone = ["--max-cases", "3"]
    mai(
        "max-cases-alone", MAZE, "--max-cases and --bucket select problems of a --scen", None, alone
    )
    missing = ["--scen", str(tmp_path / "none.scen")]
    mai("scen-missing", MAZE, "none.scen: MovingAI scenario file not found", None, missing)
    walled = "type octile\nheight 3\nwidth 3\nmap\n@@@\n@.@\n@@@\n"
    mai("no-random-cells", walled, "maze.map: no two connected free cells")
    mai("robot", MAZE, "does not fit", None, ["--robot-radius", "4"])
    mai("world", MAZE, "world too large", None, ["--cell-size", "2000"])
    checker = "".join("".join(".@"[(r + c) % 2] for c in range(150)) + "\n" for r in range(150))
    mai("complex", f"type octile\nheight 150\nwidth 150\nmap\n{checker}", "map too complex")
    cases["missing-map"] = (
        [str(tmp_path / "nope.map"), "--out", out],
        "nope.map: MovingAI map not found",
    )
    cases["format"] = ([str(tmp_path / "m.pgm"), "--out", out], "m.pgm: unknown map format")
    cases["out-ext"] = (
        [str(tmp_path / "nope.map"), "--out", str(tmp_path / "o.txt")],
        "--out path",
    )
    return cases


def test_every_bad_input_exits_2_with_one_line_naming_it(tmp_path, capsys):
    assert MAX_OBSTACLES < 150 * 150 // 2  # the checkerboard really is too complex
    for name, (argv, fragment) in bad_inputs(tmp_path).items():
        code, out, err = run(["import-map", *argv], capsys)
        assert code == 2, (name, out, err)
        assert err.startswith("error: ") and err.count("\n") == 1, (name, err)
        assert fragment in err, (name, err)
        assert "Traceback" not in err
    assert not (tmp_path / "out.yaml").exists()  # nothing written on any error


def test_out_must_not_replace_an_input(tmp_path, capsys):
    write_p5(tmp_path / "m.pgm", ROS_IMAGE)
    yml = ros_yaml(tmp_path, "m.pgm")
    code, _, err = run(["import-map", str(yml), "--out", str(yml)], capsys)
    assert code == 2 and "is the map" in err and "must not replace an input" in err
    link = tmp_path / "link.yaml"
    link.symlink_to(yml)
    code, _, err = run(["import-map", str(yml), "--out", str(link)], capsys)
    assert code == 2 and "must not replace an input" in err
    mp, sc = write_movingai(tmp_path, scen_lines=[scen_line(0, 0, 0, 8, 6)])
    scen_yml = sc.rename(tmp_path / "problems.yml")
    code, _, err = run(
        ["import-map", str(mp), "--scen", str(scen_yml), "--out", str(scen_yml)], capsys
    )
    assert code == 2 and "is the --scen file" in err
    # the image, known only once the YAML is read, is checked before anything is written
    write_p5(tmp_path / "img.yaml", ROS_IMAGE)
    yml = ros_yaml(tmp_path, "img.yaml")
    code, _, err = run(["import-map", str(yml), "--out", str(tmp_path / "img.yaml")], capsys)
    assert code == 2 and "is the map file" in err
    assert (tmp_path / "img.yaml").read_bytes().startswith(b"P5")


def test_read_scen_refuses_a_wrong_version(tmp_path):
    (tmp_path / "s.scen").write_text("version 2\n")
    with pytest.raises(MapImportError, match=r"s\.scen: line 1: expected 'version 1'"):
        read_scen(tmp_path / "s.scen")


@pytest.mark.parametrize("length", ["1e308", "1e3", "inf", "nan", "-1", "fast"])
def test_scen_optimal_length_out_of_range_is_one_error_naming_line_and_field(
    tmp_path, capsys, length
):
    """An optimal length no path on the map can have (1e308 once overflowed the time
    limit's ceil), or one that is no finite number >= 0, names the file, line, field."""
    mp, sc = write_movingai(tmp_path)
    sc.write_text(f"version 1\n{scen_line(0, 0, 0, 8, 6)}\n{scen_line(0, 0, 0, 8, 6, length)}\n")
    with pytest.raises(MapImportError, match=r"maze\.scen: line 3: optimal_length"):
        import_map(mp, scen=sc)
    code, _, err = run(
        ["import-map", str(mp), "--scen", str(sc), "--out", str(tmp_path / "o.yaml")], capsys
    )
    assert code == 2 and err.count("\n") == 1 and "line 3: optimal_length" in err, err
    assert not (tmp_path / "o.yaml").exists()


@pytest.mark.parametrize("seed", range(4))
def test_valid_cells_agree_with_the_exact_clearance(seed):
    """The grid test behind the random cases (a cell centre keeps the robot radius from
    every occupied cell and the border) equals WorldView's exact clearance."""
    from apf_mujoco.maps.free_space import _valid_cells
    from apf_mujoco.planning.occupancy import cells_to_boxes

    rng = np.random.default_rng(seed)
    grid = rng.random((17, 23)) < 0.2
    cs = float(rng.choice([0.05, 0.3, 1.0]))
    rows, cols = grid.shape
    centres = np.array(
        [cell_center(c, r, rows, cs) for r in range(rows) for c in range(cols)], dtype=float
    )
    for radius in (0.1 * cs, 0.5 * cs, 0.7 * cs, 1.6 * cs, 3.3 * cs):
        world = WorldView.from_shapes((cols * cs, rows * cs), radius, cells_to_boxes(grid, cs))
        clear = world.clearances(centres).reshape(rows, cols)
        valid = _valid_cells(grid, (radius + 1e-6) / cs)
        ties = np.abs(clear - 1e-6) < 1e-9  # exactly at the margin: either answer
        assert np.array_equal(valid[~ties], (clear >= 1e-6)[~ties]), radius


def test_import_map_help_lists_every_option(capsys):
    import argparse

    parser = cli.build_parser()
    (sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    command = sub.choices["import-map"]
    for action in command._actions:
        assert action.help, action.option_strings or action.dest
    code, out, _ = run(["import-map", "--help"], capsys)
    text = " ".join(out.split())
    assert code == 0
    for needle in ("--scen FILE", "--max-cases N", "--random-cases N", "(default: 0.2)"):
        assert needle in text
    assert "(default: None)" not in text


def test_special_files_are_refused(tmp_path, capsys):
    import os

    fifo = tmp_path / "pipe.map"
    os.mkfifo(fifo)
    (tmp_path / "dir.map").mkdir()
    for path, fragment in ((fifo, "not a regular file"), (tmp_path / "dir.map", "is a directory")):
        code, _, err = run(["import-map", str(path), "--out", str(tmp_path / "o.yaml")], capsys)
        assert code == 2 and fragment in err, err
