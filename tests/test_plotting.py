"""Figures (apf_mujoco.bench.plotting): every function writes a complete, valid PNG."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import shared_scenario

from apf_mujoco.bench import plotting
from apf_mujoco.planning.planners import plan_case

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _read_png(path: Path) -> np.ndarray:
    """The image as floats in [0, 1], shape (H, W, 3|4), after checking the file."""
    from matplotlib.image import imread

    assert path.is_file()
    assert path.stat().st_size > 0
    assert path.read_bytes()[:8] == PNG_MAGIC
    img = imread(path)
    assert img.ndim == 3 and img.shape[2] in (3, 4)
    assert img.shape[0] > 100 and img.shape[1] > 100
    return img


def _count(img: np.ndarray, mask) -> int:
    rgb = np.round(img[..., :3] * 255.0)
    return int(mask(rgb[..., 0], rgb[..., 1], rgb[..., 2]).sum())


def _red(img: np.ndarray) -> int:
    return _count(img, lambda r, g, b: (r > 200) & (g < 80) & (b < 80))


def _blue(img: np.ndarray) -> int:
    return _count(img, lambda r, g, b: (b > 200) & (r < 80) & (g < 120))


def _no_leftovers(folder: Path, expected: set[str]) -> None:
    assert {p.name for p in folder.iterdir()} == expected  # no temp files behind


@pytest.fixture(scope="module")
def paper_plans():
    scn = shared_scenario("paper_like")
    return scn, [(c, plan_case(scn, c, "improved-apf-rs")) for c in scn.cases]


def test_import_is_cheap():
    code = "import sys, apf_mujoco.bench.plotting; print('matplotlib.pyplot' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_plot_plans_paper_like_has_red_rs_and_blue_apf(tmp_path, paper_plans):
    scn, results = paper_plans
    assert all(r.success for _, r in results)
    out = plotting.plot_plans(scn, results, tmp_path / "fig13.png", title="Fig. 13")
    assert out == tmp_path / "fig13.png"
    img = _read_png(out)
    assert _red(img) > 500
    assert _blue(img) > 500
    _no_leftovers(tmp_path, {"fig13.png"})


def test_plot_plans_per_case_with_optimum(tmp_path, paper_plans):
    scn, results = paper_plans
    optimum = {c.name: np.array([c.start, c.goal]) for c, _ in results[:3]}
    out = plotting.plot_plans(scn, results, tmp_path / "grid.png", optimum=optimum, per_case=True)
    img = _read_png(out)
    green = _count(img, lambda r, g, b: (g > 130) & (r < 60) & (b < 60))
    assert _red(img) > 0 and _blue(img) > 0 and green > 0


def test_plot_plans_failed_plan_renders(tmp_path):
    traps = shared_scenario("traps")
    case = traps.case("collinear")
    failed = plan_case(traps, case, "apf")
    assert not failed.success
    ok_case = traps.case("u-trap")
    ok = plan_case(traps, ok_case, "improved-apf-rs")
    for name, results in {
        "failed.png": [(case, failed)],
        "mixed.png": [(case, failed), (ok_case, ok)],
    }.items():
        _read_png(plotting.plot_plans(traps, results, tmp_path / name))
    _read_png(plotting.plot_plans(traps, [(case, failed)], tmp_path / "g.png", per_case=True))
    _no_leftovers(tmp_path, {"failed.png", "mixed.png", "g.png"})


def test_plot_plans_creates_missing_directories_and_replaces(tmp_path, paper_plans):
    scn, results = paper_plans
    target = tmp_path / "a" / "b" / "plans.png"
    plotting.plot_plans(scn, results[:1], str(target))  # str paths are accepted too
    first = target.read_bytes()
    plotting.plot_plans(scn, results[:2], target)  # overwrites in place
    assert target.read_bytes() != first
    _read_png(target)
    _no_leftovers(target.parent, {"plans.png"})


def test_plot_plans_needs_results(tmp_path):
    with pytest.raises(ValueError):
        plotting.plot_plans(shared_scenario("paper_like"), [], tmp_path / "x.png")
    assert not any(tmp_path.iterdir())


def test_bar_per_case(tmp_path):
    out = plotting.plot_bar_per_case(
        ["c1", "c2", "c3"],
        {"improved APF": [30.0, 25.0, 12.0], "RS": [24.0, 21.0, float("nan")]},
        tmp_path / "sub" / "fig14.png",
        ylabel="path length [m]",
        title="Fig. 14",
    )
    _read_png(out)
    out = plotting.plot_bar_per_case(
        ["c1", "c2"], {"t": [0.5, 50.0]}, tmp_path / "fig15.png", ylabel="ms", title="", logy=True
    )
    _read_png(out)
    _no_leftovers(tmp_path / "sub", {"fig14.png"})
    with pytest.raises(ValueError, match="2 values for 3"):
        plotting.plot_bar_per_case(
            ["a", "b", "c"], {"s": [1, 2]}, tmp_path / "x.png", ylabel="", title=""
        )


def test_parameter_study(tmp_path):
    xs = [0.1, 0.2, 0.3, 0.4]
    out = plotting.plot_parameter_study(
        xs,
        {"c1": [20.0, 21.0, 22.5, 23.0], "c2": [18.0, float("inf"), 19.0, 19.5]},
        tmp_path / "fig22.png",
        xlabel="k",
        ylabel="path length [m]",
        title="Fig. 22",
    )
    _read_png(out)
    _no_leftovers(tmp_path, {"fig22.png"})


def test_plot_episode(tmp_path):
    scn = shared_scenario("dynamic")
    case = scn.case("d1")
    res = plan_case(scn, case, "improved-apf-rs")
    trail = np.array([case.target_motion.position_at(t) for t in np.linspace(0.0, 30.0, 31)])
    driven = res.path + 0.05  # stands in for a simulated trajectory
    out = plotting.plot_episode(
        scn, case, driven, res.path, res.apf_path, tmp_path / "ep" / "d1.png", target_trail=trail
    )
    img = _read_png(out)
    assert _red(img) > 0
    orange = _count(img, lambda r, g, b: (r > 230) & (g > 110) & (g < 170) & (b < 60))
    assert orange > 0
    # only the driven trajectory is required
    _read_png(plotting.plot_episode(scn, case, driven, None, None, tmp_path / "ep" / "min.png"))
    _no_leftovers(tmp_path / "ep", {"d1.png", "min.png"})


def test_draw_world_on_own_axes():
    from matplotlib.figure import Figure

    scn = shared_scenario("dynamic")
    ax = Figure().add_subplot()
    assert plotting.draw_world(ax, scn, moving_t=10.0) is ax
    assert ax.get_xlim() == (0.0, scn.world_size[0])
    assert ax.get_ylim() == (0.0, scn.world_size[1])
    n_moving = len(scn.moving_obstacles)
    # static obstacles + moving ones + the border
    assert len(ax.patches) == len(scn.obstacles) + n_moving + 1
    ax2 = Figure().add_subplot()
    plotting.draw_world(ax2, scn, moving_t=None)
    assert len(ax2.patches) == len(scn.obstacles) + 1


def test_main_writes_figure(tmp_path, capsys):
    from conftest import scenario_path

    out = tmp_path / "cli" / "traps.png"
    assert plotting.main([str(scenario_path("traps")), str(out)]) == 0
    _read_png(out)
    assert str(out) in capsys.readouterr().out
    assert plotting.main([str(tmp_path / "missing.yaml"), str(out)]) == 2


# ------------------------------------------------------------------------ formats

FORMAT_MAGIC = {
    ".png": lambda b: b.startswith(PNG_MAGIC),
    ".jpg": lambda b: b.startswith(b"\xff\xd8\xff"),
    ".JPEG": lambda b: b.startswith(b"\xff\xd8\xff"),
    ".pdf": lambda b: b.startswith(b"%PDF"),
    ".svg": lambda b: b"<svg" in b[:1000],
}


@pytest.mark.parametrize("ext", sorted(FORMAT_MAGIC))
def test_the_extension_picks_the_format(ext, tmp_path):
    out = plotting.plot_parameter_study(
        [1.0, 2.0], {"s": [1.0, 3.0]}, tmp_path / f"f{ext}", xlabel="x", ylabel="y", title="t"
    )
    assert FORMAT_MAGIC[ext](out.read_bytes())
    _no_leftovers(tmp_path, {f"f{ext}"})


def test_vector_formats_are_reproducible(tmp_path):
    """No timestamps in PDF/SVG: the same figure gives the same bytes."""
    for ext in (".pdf", ".svg"):
        a, b = (
            plotting.plot_parameter_study(
                [1.0, 2.0],
                {"s": [1.0, 3.0]},
                tmp_path / f"{n}{ext}",
                xlabel="",
                ylabel="",
                title="",
            ).read_bytes()
            for n in ("a", "b")
        )
        assert a == b


@pytest.mark.parametrize("name", ["f.gif", "f", "f.png.txt", "f.mp4"])
def test_an_unknown_extension_fails_before_drawing(name, tmp_path, monkeypatch):
    from apf_mujoco.output import OutputError

    def no_drawing(*args, **kwargs):
        raise AssertionError("drew a figure")

    monkeypatch.setattr(plotting, "_new_figure", no_drawing)
    scn = shared_scenario("traps")
    case = scn.case("vertex")
    with pytest.raises(OutputError, match=r"use one of \.png, \.jpg, \.jpeg, \.pdf, \.svg"):
        plotting.plot_episode(scn, case, [case.start, case.goal], None, None, tmp_path / name)
    with pytest.raises(OutputError, match="plot path"):
        plotting.plot_bar_per_case(["a"], {"s": [1.0]}, tmp_path / name, ylabel="", title="")
    assert not any(tmp_path.iterdir())


def test_without_matplotlib_one_error_names_the_plot_extra(tmp_path):
    code = (
        "import sys; sys.modules['matplotlib'] = None\n"
        "from apf_mujoco.extras import MissingExtraError\n"
        "from apf_mujoco.bench import plotting\n"  # importing needs no extra
        "try:\n"
        f"    plotting.plot_bar_per_case(['a'], {{'s': [1.0]}}, {str(tmp_path / 'x.png')!r},"
        " ylabel='', title='')\n"
        "except MissingExtraError as e:\n"
        "    print(e)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    assert "pip install 'apf-mujoco[plot]'" in out.stdout
    assert not any(tmp_path.iterdir())


def test_main_checks_the_output_before_planning(tmp_path, capsys):
    from conftest import scenario_path

    assert plotting.main([str(scenario_path("traps")), str(tmp_path / "x.gif")]) == 2
    err = capsys.readouterr().err
    assert "unsupported extension '.gif'" in err and len(err.strip().splitlines()) == 1
    out = tmp_path / "traps.svg"
    assert plotting.main([str(scenario_path("traps")), str(out), "--case", "vertex"]) == 0
    assert b"<svg" in out.read_bytes()[:1000]
