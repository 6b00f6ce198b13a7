"""`apf-mujoco` options: checked before any work, help with defaults, --version, formats.

The "fails early" tests run the CLI in one subprocess per group of command
lines, with the work itself (planning, driving) replaced by a tripwire, so they
prove three things at once: exit 2 with one line on stderr and no traceback,
no work started (no planning, MuJoCo never imported) and nothing created.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from conftest import scenario_path

import apf_mujoco
from apf_mujoco import cli, scenarios
from apf_mujoco.output import VIDEO_FPS, VIDEO_SIDE

# Runs cli.main for each command line of argv[2] (a JSON list) with the modules of
# argv[1] made unimportable; the work functions raise; prints one JSON record each.
HARNESS = r"""
import contextlib, io, json, sys
for name in json.loads(sys.argv[1]):
    sys.modules[name] = None  # "import name" now raises ImportError
from apf_mujoco import cli

class WorkStarted(Exception):
    pass

def tripwire(*args, **kwargs):
    raise WorkStarted("work started")

cli.plan.plan_results = tripwire
cli.run.drive_cases = tripwire
records = []
for argv in json.loads(sys.argv[2]):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = cli.main(argv)
        except WorkStarted:
            code = "work started"
        except BaseException as e:
            code = f"raised {type(e).__name__}: {e}"
    records.append(
        {"code": code, "out": out.getvalue(), "err": err.getvalue(),
         "mujoco": "mujoco" in sys.modules}
    )
print(json.dumps(records))
"""


def run_isolated(argvs: list[list[str]], cwd: Path, block: tuple[str, ...] = ()) -> list[dict]:
    proc = subprocess.run(
        [sys.executable, "-c", HARNESS, json.dumps(list(block)), json.dumps(argvs)],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def assert_failed_early(rec: dict, needle: str) -> None:
    assert rec["code"] == 2, rec
    err = rec["err"]
    assert "Traceback" not in err
    assert len(err.strip().splitlines()) == 1, err
    assert err.startswith("error: ")
    assert needle in err, err
    assert not rec["mujoco"], "MuJoCo was imported"
    assert rec["out"] == ""


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    """A folder holding the scenarios the command lines name (and nothing else)."""
    d = tmp_path_factory.mktemp("cli")
    text = scenario_path("traps").read_text()
    (d / "traps.yaml").write_text(text)
    (d / "scn.json").write_text(json.dumps(yaml.safe_load(text)))
    (d / "scn.mp4").write_text(text)  # a YAML scenario under a video's name
    (d / "vertex.mp4").write_text(text)
    (d / "link.json").symlink_to("scn.json")
    os.link(d / "scn.json", d / "hard.json")
    (d / "far.json").symlink_to(d / "missing" / "dir" / "x.json")  # into a missing folder
    (d / "nowhere").symlink_to(d / "missing" / "dir")
    return d


#: A file name longer than any file system allows (255 bytes).
LONG = "a" * 300


T = "traps.yaml"
FAILS_EARLY = [
    # video size and rate: bounds, even sides (H.264 yuv420p)
    (["run", T, "--width", "5000", "--video", "x.mp4"], "--width: must be in 16..4096"),
    (["run", T, "--width", "15"], "--width: must be in 16..4096, got 15"),
    (["run", T, "--width", "0"], "--width"),
    (["run", T, "--width", "641"], "--width: must be even"),
    (["run", T, "--height", "5000"], "--height: must be in 16..4096"),
    (["run", T, "--height", "1001", "--video", "x.mp4"], "--height: must be even"),
    (["run", T, "--height", "tall"], "expected a whole number"),
    (["run", T, "--fps", "1000"], "--fps: must be in 1..240"),
    (["run", T, "--fps", "0"], "--fps: must be in 1..240"),
    # video extensions
    (["run", T, "--video", "vid"], "'vid' has no file extension; use one of .mp4"),
    (["run", T, "--video", "x.out"], "unsupported extension '.out'"),
    (["run", T, "--video", "x.gif"], "unsupported extension '.gif'"),
    (["run", T, "--video", T], "unsupported extension '.yaml'"),
    (["run", T, "--video", "out/{case}"], "no file extension"),
    # plot and JSON extensions
    (["plan", T, "--plot", "out.gif"], "--plot path 'out.gif' has the unsupported extension"),
    (["plan", T, "--plot", "out"], "--plot path 'out' has no file extension"),
    (["run", T, "--plot", "x.mp4"], "--plot path 'x.mp4'"),
    (["plan", T, "--json", T], "--json path 'traps.yaml' has the unsupported extension"),
    (["plan", T, "--json", "out.txt"], "use one of .json"),
    (["plan", T, "--plot", "a.png", "--json", "a.png"], "--json path 'a.png'"),
    # an output is never an input (resolved: symlinks and hard links too)
    (["plan", "scn.json", "--json", "scn.json"], "is the scenario input 'scn.json'"),
    (["plan", "scn.json", "--json", "./sub/../scn.json"], "is the scenario input"),
    (["plan", "scn.json", "--json", "link.json"], "--json path 'link.json' is the scenario"),
    (["plan", "scn.json", "--json", "hard.json"], "--json path 'hard.json' is the scenario"),
    (["run", "scn.json", "--json", "scn.json"], "is the scenario input"),
    (
        ["run", "scn.mp4", "--case", "vertex", "--video", "scn.mp4"],
        "--video path 'scn.mp4' is the scenario input",
    ),
    (  # several cases: the per-case expansion is checked
        ["run", "vertex.mp4", "--case", "u-trap", "--case", "vertex", "--video", "{case}.mp4"],
        "--video path 'vertex.mp4' is the scenario input",
    ),
    # paths that cannot be written
    (["plan", T, "--json", "/proc/forbidden/r.json"], "--json"),
    (["plan", T, "--json", "."], "no file extension"),
    (["run", T, "--video", "/proc/nope/v.mp4"], "--video"),
    # empty and overlong paths: one line naming the option, never a traceback
    (["plan", T, "--json", ""], "--json: empty path"),
    (["plan", T, "--plot", ""], "--plot: empty path"),
    (["run", T, "--video", ""], "--video: empty path"),
    (["plan", T, "--json", f"{LONG}.json"], f"--json path '{LONG}.json': File name too long"),
    (["plan", T, "--plot", f"{LONG}.png"], f"--plot path '{LONG}.png': File name too long"),
    (
        ["run", T, "--case", "vertex", "--video", f"{LONG}.mp4"],
        f"--video path '{LONG}.mp4': File name too long",
    ),
    (["reproduce", "--out", LONG, "--fast"], f"--out path '{LONG}/results.json': File name too"),
    (["reproduce", "--out", "", "--fast"], "--out: must be a new folder or an earlier reproduce"),
    (["generate", f"{LONG}.yaml"], f"scenario path '{LONG}.yaml': File name too long"),
    # more cases than a scenario file may hold: refused at once, not after 14 s
    (["generate", "g.yaml", "--cases", "100000"], "argument --cases: at most 1000 cases"),
    # the folders of a symlink's target are never made
    (["plan", T, "--json", "far.json"], "--json path 'far.json' is a symbolic link to"),
    (["plan", T, "--json", "nowhere/x.json"], "its folder"),
    # other input, also before MuJoCo
    (["run", T, "--camera", "side"], "--camera"),
    (["run", T, "--planner", "bidirectional-apf-rs", "--case", "u-trap-unknown"], "cannot replan"),
    (["plan", T, "--case", "nope"], "no case named 'nope'"),
    (["plan", "missing.yaml"], "missing.yaml"),
]


@pytest.fixture(scope="module")
def fails_early_records(workdir):
    before = sorted(p.name for p in workdir.iterdir())
    records = run_isolated([argv for argv, _ in FAILS_EARLY], workdir)
    assert sorted(p.name for p in workdir.iterdir()) == before  # nothing created
    assert not (workdir / "sub").exists() and not (workdir / "out").exists()
    return records


@pytest.mark.parametrize(("i", "needle"), [(i, n) for i, (_, n) in enumerate(FAILS_EARLY)])
def test_bad_options_fail_before_any_work(fails_early_records, i, needle):
    assert_failed_early(fails_early_records[i], needle)


def test_a_directory_named_like_an_output_is_refused(tmp_path, workdir):
    (tmp_path / "d.json").mkdir()
    (tmp_path / "d.png").mkdir()
    scn = str(workdir / T)
    recs = run_isolated(
        [["plan", scn, "--json", "d.json"], ["plan", scn, "--plot", "d.png"]], tmp_path
    )
    assert_failed_early(recs[0], "--json path 'd.json' is a directory")
    assert_failed_early(recs[1], "--plot path 'd.png' is a directory")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.json", "d.png"]


@pytest.mark.parametrize(
    ("block", "argv", "needle"),
    [
        (("matplotlib",), ["plan", T, "--plot", "x.png"], "pip install 'apf-mujoco[plot]'"),
        (("matplotlib",), ["run", T, "--plot", "x.svg"], "--plot needs the Python package"),
        (("imageio_ffmpeg",), ["run", T, "--video", "x.mp4"], "pip install 'apf-mujoco[video]'"),
        (
            ("extremitypathfinder",),
            ["reproduce", "--out", "res", "--fast"],
            "pip install 'apf-mujoco[bench]'",
        ),
        (("matplotlib",), ["reproduce", "--out", "res", "--fast"], "reproduce (the figures)"),
    ],
)
def test_missing_extra_exit_2_naming_it(block, argv, needle, workdir):
    before = sorted(p.name for p in workdir.iterdir())
    (rec,) = run_isolated([argv], workdir, block)
    assert_failed_early(rec, needle)
    assert sorted(p.name for p in workdir.iterdir()) == before


def test_good_options_reach_the_work(workdir, tmp_path):
    """The tripwire itself: valid command lines do get to planning / driving."""
    scn = str(workdir / T)
    recs = run_isolated(
        [
            ["plan", scn, "--plot", "p.JPEG", "--json", "r.json"],
            ["run", scn, "--video", "v.mp4", "--width", "4096", "--height", "16", "--fps", "240"],
        ],
        tmp_path,
    )
    assert [r["code"] for r in recs] == ["work started", "work started"]
    assert not any(tmp_path.iterdir())


# ------------------------------------------------------------------ real outputs

MAGIC = {".png": b"\x89PNG\r\n\x1a\n", ".jpg": b"\xff\xd8\xff", ".jpeg": b"\xff\xd8\xff"}


@pytest.mark.parametrize("ext", [".png", ".jpg", ".jpeg", ".pdf", ".svg"])
def test_plot_writes_the_format_of_its_extension(ext, tmp_path, capsys):
    out = tmp_path / f"plans{ext}"
    argv = ["plan", str(scenario_path("traps")), "--case", "vertex", "--plot", str(out)]
    assert cli.main(argv) == 0
    assert f"plot written to {out}" in capsys.readouterr().out
    data = out.read_bytes()
    if ext == ".pdf":
        assert data.startswith(b"%PDF")
    elif ext == ".svg":
        assert b"<svg" in data[:1000]
    else:
        assert data.startswith(MAGIC[ext])
    assert [p.name for p in tmp_path.iterdir()] == [out.name]  # no temp file left


def test_json_through_a_symlink_updates_its_target(tmp_path):
    target = tmp_path / "real" / "r.json"
    target.parent.mkdir()
    target.write_text("[]")
    link = tmp_path / "r.json"
    link.symlink_to(target)
    scn = str(scenario_path("traps"))
    assert cli.main(["plan", scn, "--case", "vertex", "--json", str(link)]) == 0
    assert link.is_symlink()
    assert [r["case"] for r in json.loads(target.read_text())] == ["vertex"]
    assert sorted(p.name for p in target.parent.iterdir()) == ["r.json"]


def test_run_video_of_a_size_not_a_multiple_of_16(tmp_path, capsys):
    """Even sizes are encoded as they are (no macro-block rescaling)."""
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
    code = cli.main(
        [
            "run",
            str(scenario_path("traps")),
            "--case",
            "vertex",
            "--video",
            str(tmp_path / "v_{case}.mp4"),
            "--width",
            "90",
            "--height",
            "66",
            "--fps",
            "2",
        ]
    )
    assert code == 0
    video = tmp_path / "v_vertex.mp4"
    assert f"video written to {video}" in capsys.readouterr().out
    reader = imageio_ffmpeg.read_frames(str(video))
    meta = next(reader)
    assert tuple(meta["size"]) == (90, 66)
    assert sum(1 for _ in reader) >= 2
    assert [p.name for p in tmp_path.iterdir()] == ["v_vertex.mp4"]


# ------------------------------------------------------------------ help, version


def test_version(capsys):
    assert cli.main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"apf-mujoco {apf_mujoco.__version__}"


def test_version_from_the_console_entry():
    proc = subprocess.run(
        [sys.executable, "-m", "apf_mujoco", "--version"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0 and proc.stdout.strip() == f"apf-mujoco {apf_mujoco.__version__}"


def _subparsers():
    import argparse

    parser = cli.build_parser()
    (sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return parser, sub.choices


def test_every_option_has_help_text():
    parser, subs = _subparsers()
    own = ("plan", "run", "sweep", "sweep-summary")
    for name, p in [("apf-mujoco", parser), *((n, subs[n]) for n in own)]:
        for action in p._actions:
            assert action.help, f"{name} {action.option_strings or action.dest} has no help"
        assert p.formatter_class is cli.HelpFormatter
    assert set(subs) == {"reproduce", "generate", "import-map", *own}


def _help(argv, capsys) -> str:
    assert cli.main(argv) == 0
    return " ".join(capsys.readouterr().out.split())  # undo the line wrapping


def test_plan_help_lists_defaults(capsys):
    text = _help(["plan", "--help"], capsys)
    assert "--planner" in text and "(default: improved-apf-rs)" in text
    assert "packaged scenario" in text
    assert ".png, .jpg, .jpeg, .pdf, .svg" in text and ".json" in text
    assert "(default: None)" not in text


def test_run_help_lists_defaults(capsys):
    text = _help(["run", "--help"], capsys)
    lo, hi = VIDEO_SIDE
    for needle in (
        "(default: improved-apf-rs)",
        "video camera",
        "(default: top_down)",
        f"video width, an even number in {lo}..{hi} (default: 640)",
        f"video height, an even number in {lo}..{hi} (default: 480)",
        f"{VIDEO_FPS[0]}..{VIDEO_FPS[1]} (default: 30)",
        "(default: 0)",
        "'{case}'",
        "packaged scenario",
    ):
        assert needle in text, needle
    assert "(default: None)" not in text and "(default: False)" not in text


def test_top_help_lists_commands_and_version(capsys):
    text = _help(["--help"], capsys)
    for needle in ("plan", "run", "reproduce", "generate", "--version", "Exit status"):
        assert needle in text


# ------------------------------------------------------------- packaged scenarios


@pytest.mark.skipif(not scenarios.names(), reason="no packaged scenarios yet")
def test_plan_accepts_a_packaged_scenario_name(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)  # no file of that name here
    name = "paper_like" if "paper_like" in scenarios.names() else scenarios.names()[0]
    out = tmp_path / "r.json"
    assert cli.main(["plan", name, "--json", str(out)]) in (0, 1)
    rows = json.loads(out.read_text())
    expected = cli.load_scenario(scenarios.path(name))
    assert [r["case"] for r in rows] == [c.name for c in expected.cases]
    assert {r["scenario"] for r in rows} == {expected.name}
    assert f"{len(rows)} cases reached the goal" in capsys.readouterr().out
