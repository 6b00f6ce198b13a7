"""Output rules of `apf-mujoco`: no output is an input or another output, case names
are made safe in paths, everything is checked before the first case, special
files are refused, a full disk is one clear error, and outputs are all or none.

Signals are in test_signals.py; the formats, sizes and frame rates checked up
front in test_cli_options.py (``FAILS_EARLY``).
"""

from __future__ import annotations

import errno
import json
import os
import re
import shutil
import stat
from collections.abc import Callable
from pathlib import Path

import pytest
import yaml
from conftest import scenario_path

from apf_mujoco import cli
from apf_mujoco.output import (
    OutputError,
    WriteError,
    atomic_path,
    safe_name,
    staged,
    write_json,
)


def _disk_full(*args, **kwargs):
    """A stand-in for a writer on a full disk."""
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


# A small world: every case is a short drive (a second or two simulated).
SMALL = {
    "format": 1,
    "name": "small",
    "world": {"size": [8.0, 6.0]},
    "obstacles": [{"type": "box", "center": [4.0, 2.0], "size": [0.6, 1.6]}],
    "cases": [
        {"name": "still", "start": [1.0, 4.5], "goal": [2.5, 4.5], "time_limit": 20.0},
        {
            "name": "moving",
            "start": [1.0, 5.0],
            "goal": [2.5, 5.0],
            "target_motion": {"path": [[2.5, 5.0], [3.0, 5.0]], "speed": 0.1, "loop": False},
            "time_limit": 20.0,
        },
        {"name": "../escaped", "start": [1.0, 4.5], "goal": [2.5, 4.5], "time_limit": 20.0},
        {"name": "a/b", "start": [1.0, 4.5], "goal": [2.5, 4.5], "time_limit": 20.0},
        {"name": "a_b", "start": [1.0, 4.5], "goal": [2.5, 4.5], "time_limit": 20.0},
    ],
}


@pytest.fixture
def work(tmp_path, monkeypatch):
    """A folder (the working directory) holding the scenarios; the files by name."""
    monkeypatch.chdir(tmp_path)
    text = scenario_path("traps").read_text()
    (tmp_path / "same.yaml").write_text(text)
    (tmp_path / "same.json").write_text(json.dumps(yaml.safe_load(text)))
    (tmp_path / "small.yaml").write_text(yaml.safe_dump(SMALL))
    return tmp_path


def _earlier_output(out: Path) -> None:
    """Make ``out`` look like what an earlier ``reproduce`` wrote."""
    out.mkdir()
    meta = {"paper": "G. Li et al., 2013", "package_version": "0", "seed": 0}
    data = {"meta": meta, "static": {}, "figures": ["fig13_paths.png"]}
    (out / "results.json").write_text(json.dumps(data))
    (out / "results.md").write_text("# results\n")
    (out / "fig13_paths.png").write_bytes(b"\x89PNG old")


def _files(folder: Path) -> dict[str, bytes | str]:
    """Every entry under ``folder`` (hidden ones too): its bytes, or what a link points to."""
    out: dict[str, bytes | str] = {}
    for p in sorted(folder.rglob("*")):
        name = str(p.relative_to(folder))
        if p.is_symlink():
            out[name] = f"-> {os.readlink(p)}"
        elif p.is_file():
            out[name] = p.read_bytes()
        elif not p.is_dir():
            out[name] = "special"
    return out


def _fails(argv, capsys, needle: str) -> str:
    code = cli.main(argv)
    captured = capsys.readouterr()
    err = captured.err
    assert code == 2, (code, err)
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert err.startswith("error: ") and needle in err, err
    return captured.out


@pytest.fixture
def no_work(monkeypatch):
    """Planning and driving raise: a command line that passes its checks would fail."""

    def tripwire(*args, **kwargs):
        raise AssertionError("work started")

    monkeypatch.setattr(cli.plan, "plan_results", tripwire)
    monkeypatch.setattr(cli.run, "drive_cases", tripwire)


# ------------------------------------------------------ an output is never an input


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["plan", "same.json", "--json", "same.json"], "is the scenario input 'same.json'"),
        (["plan", "same.json", "--json", "link.json"], "'link.json' is the scenario input"),
        (["run", "same.json", "--json", "./x/../same.json"], "is the scenario input"),
        (["plan", "same.yaml", "--json", "same.yaml"], "unsupported extension '.yaml'"),
        (["plan", "same.yaml", "--plot", "same.yaml"], "unsupported extension '.yaml'"),
        (["plan", "same.yaml", "--plot", "a.json", "--json", "a.json"], "--plot path 'a.json'"),
        (["plan", "same.yaml", "--plot", "a.png", "--json", "a.png"], "--json path 'a.png'"),
        (["run", "same.yaml", "--video", "same.yaml"], "unsupported extension '.yaml'"),
        (["run", "same.yaml", "--video", "vid"], "'vid' has no file extension"),
        (["run", "same.yaml", "--video", "x.out"], "unsupported extension '.out'"),
    ],
)
def test_an_output_is_never_an_input(argv, needle, work, capsys, no_work):
    (work / "link.json").symlink_to("same.json")
    before = _files(work)
    _fails(argv, capsys, needle)
    assert _files(work) == before


def test_two_videos_never_share_a_file(work, capsys, no_work):
    """'a/b' and 'a_b' are both 'a_b' in a file name: refused before any work."""
    before = _files(work)
    argv = ["run", "small.yaml", "--case", "a/b", "--case", "a_b", "--video", "v_{case}.mp4"]
    _fails(argv, capsys, "cases 'a/b' and 'a_b' would both be recorded to 'v_a_b.mp4'")
    argv = ["run", "small.yaml", "--case", "a/b", "--case", "a_b", "--video", "v.mp4"]
    _fails(argv, capsys, "would both be recorded to 'v_a_b.mp4'")
    assert _files(work) == before


# ------------------------------------------------------------ case names in paths


@pytest.mark.parametrize(
    ("name", "safe"),
    [
        ("c1", "c1"),
        ("u-trap.v2", "u-trap.v2"),
        ("../escaped", "___escaped"),
        ("a/b", "a_b"),
        ("..", "__"),
        (".hidden", "_hidden"),
        ("", "_"),
        ("sp ace/é", "sp_ace__"),
        ("/abs", "_abs"),
    ],
)
def test_safe_name(name, safe):
    assert safe_name(name) == safe


def test_case_names_never_leave_the_video_folder(work, monkeypatch, capsys):
    """A real run of a case named '../escaped': its video lands inside vids/."""
    argv = ["run", "small.yaml", "--case", "../escaped", "--video", "vids/{case}.mp4"]
    argv += ["--width", "64", "--height", "48", "--fps", "5"]
    before = _files(work)
    assert cli.main(argv) == 0
    assert "video written to vids/___escaped.mp4" in capsys.readouterr().out
    after = _files(work)
    assert sorted(set(after) - set(before)) == ["vids/___escaped.mp4"]
    assert after["vids/___escaped.mp4"][4:8] == b"ftyp"  # an MP4


def test_several_cases_get_safe_suffixes(work, monkeypatch):
    recorded = {}

    def fake_drive(scenario, cases, args, videos):
        recorded.update(videos)
        raise KeyboardInterrupt  # stop here: the paths are what is tested

    monkeypatch.setattr(cli.run, "drive_cases", fake_drive)
    argv = ["run", "small.yaml", "--case", "still", "--case", "../escaped", "--video", "d/v.mp4"]
    assert cli.main(argv) == 130
    assert recorded == {"still": "d/v_still.mp4", "../escaped": "d/v____escaped.mp4"}
    assert not (work / "d").exists()


# ------------------------------------------------- every check before the first case


def test_a_planner_that_cannot_replan_fails_before_the_first_case(work, capsys, no_work):
    """A static case first, then one with a moving target: nothing is driven nor written."""
    before = _files(work)
    argv = ["run", "small.yaml", "--case", "still", "--case", "moving"]
    argv += ["--planner", "bidirectional-apf-rs", "--video", "v_{case}.mp4"]
    _fails(argv, capsys, "case 'moving' replans every step")
    assert _files(work) == before


# ------------------------------------------------------------- links, FIFOs, devices


def test_fifos_devices_and_folders_are_refused(work, capsys, no_work):
    os.mkfifo(work / "pipe.json")
    (work / "to_pipe.json").symlink_to("pipe.json")
    (work / "null.json").symlink_to(os.devnull)
    (work / "dir.json").mkdir()
    before = _files(work)
    for name, needle in [
        ("pipe.json", "'pipe.json' is a FIFO (named pipe), not a regular file"),
        ("to_pipe.json", "'to_pipe.json' is a FIFO"),
        ("null.json", "'null.json' is a device, not a regular file"),
        ("dir.json", "'dir.json' is a directory"),
    ]:
        _fails(["plan", "same.yaml", "--json", name], capsys, needle)
    assert _files(work) == before


@pytest.mark.parametrize(
    ("argv", "option"),
    [
        (["plan", "same.yaml", "--json", "keep.json/"], "--json path 'keep.json/'"),
        (["plan", "same.yaml", "--json", "keep.json/."], "--json path 'keep.json/.'"),
        (["plan", "same.yaml", "--plot", "keep.png/"], "--plot path 'keep.png/'"),
        (["run", "same.yaml", "--video", "keep.mp4/"], "--video path 'keep.mp4/'"),
        (["generate", "keep.yaml/"], "scenario path 'keep.yaml/'"),
        (["import-map", "grid.map", "--out", "keep.yaml/"], "--out path 'keep.yaml/'"),
        (["sweep", "--out", "keep.jsonl/", "--sizes", "12", "--seeds", "0"], "'keep.jsonl/'"),
    ],
)
def test_an_output_ending_in_a_slash_is_refused(argv, option, work, capsys, no_work):
    """pathlib drops the slash: ``keep.json/`` was written as (and replaced) keep.json."""
    (work / "grid.map").write_text("type octile\nheight 4\nwidth 4\nmap\n" + "....\n" * 4)
    for name in ("keep.json", "keep.png", "keep.mp4", "keep.yaml", "keep.jsonl"):
        (work / name).write_text("old")
    before = _files(work)
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert err.startswith("error: ") and option in err and "names a folder" in err, err
    assert _files(work) == before


def test_a_replaced_output_keeps_its_permissions(work, capsys):
    """An output written anew gets what the umask allows; one replaced keeps its mode
    (a private 0600 file stayed private, not 0644)."""
    keep = work / "keep.json"
    keep.write_text("old")
    keep.chmod(0o600)
    argv = ["plan", "same.yaml", "--case", "vertex", "--json"]
    assert cli.main([*argv, "keep.json"]) == 0
    assert json.loads(keep.read_text())[0]["case"] == "vertex"
    assert stat.S_IMODE(keep.stat().st_mode) == 0o600
    umask = os.umask(0o027)
    try:
        assert cli.main([*argv, "new.json"]) == 0
    finally:
        os.umask(umask)
    assert stat.S_IMODE((work / "new.json").stat().st_mode) == 0o640


def test_a_symlink_output_is_written_through(work, capsys):
    (work / "real").mkdir()
    (work / "real" / "r.json").write_text("old")
    (work / "r.json").symlink_to("real/r.json")
    (work / "new.json").symlink_to("real/new.json")  # dangling: its target is made
    argv = ["plan", "same.yaml", "--case", "vertex", "--json", "r.json"]
    assert cli.main(argv) == 0
    assert cli.main([*argv[:-1], "new.json"]) == 0
    for link in ("r.json", "new.json"):
        assert (work / link).is_symlink()
        assert json.loads((work / link).read_text())[0]["case"] == "vertex"
    assert sorted(p.name for p in (work / "real").iterdir()) == ["new.json", "r.json"]


# --------------------------------------------------------------------- a full disk


def test_video_on_a_full_disk_is_an_error_not_a_file(work, monkeypatch, capsys):
    """ffmpeg itself writes to /dev/full ("No space left on device"): its failure is
    seen, nothing is committed and no temporary file is left."""
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full")
    from apf_mujoco.sim import render

    command = render.VideoWriter._command

    def to_dev_full(self, width, height):
        return [*command(self, width, height)[:-1], "/dev/full"]

    monkeypatch.setattr(render.VideoWriter, "_command", to_dev_full)
    (work / "v.mp4").write_bytes(b"old video")
    before = _files(work)
    argv = ["run", "small.yaml", "--case", "still", "--video", "v.mp4", "--json", "r.json"]
    out = _fails([*argv, "--width", "64", "--height", "48"], capsys, "--video path 'v.mp4'")
    assert "video written" not in out
    assert _files(work) == before  # the old video kept, no JSON, no temporary file


def test_video_writer_checks_ffmpeg_status(tmp_path, monkeypatch):
    """An ffmpeg that fails at the end ("Error writing trailer") is a WriteError."""
    import sys

    import numpy as np

    from apf_mujoco.sim import render

    fake = (
        "import sys; sys.stdin.buffer.read(); "
        "sys.stderr.write('[out#0/mp4 @ 0x1] Error writing trailer: No space left on device\\n'); "
        "sys.exit(228)"
    )
    monkeypatch.setattr(render.VideoWriter, "_command", lambda *a: [sys.executable, "-c", fake])
    with (
        pytest.raises(WriteError, match="ffmpeg failed: No space left on device") as e,
        render.VideoWriter(tmp_path / "v.mp4", fps=5) as vw,
    ):
        vw.append(np.zeros((48, 64, 3), np.uint8))
    assert str(e.value).startswith("--video path ")
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("what", ["json", "plot"])
def test_json_and_plot_on_a_full_disk(what, work, monkeypatch, capsys):
    (work / "r.json").write_text("old")
    if what == "json":
        monkeypatch.setattr(Path, "write_text", _disk_full)
    else:
        from matplotlib.figure import Figure

        monkeypatch.setattr(Figure, "savefig", _disk_full)
    before = _files(work)
    argv = ["plan", "same.yaml", "--case", "vertex", "--json", "r.json", "--plot", "p.png"]
    out = _fails(argv, capsys, "cannot write: No space left on device")
    assert "written" not in out
    assert _files(work) == before  # all outputs or none: no plot without its JSON


def test_reproduce_on_a_full_disk(tmp_path, monkeypatch, capsys):
    """The results folder is written, then the disk is full: the old folder stays."""
    from apf_mujoco.bench.reproduce import command, output_folder

    def no_work_then_write(out_dir, **kwargs):  # the writing part of reproduce()
        with output_folder._replacing(output_folder._check_out_dir(out_dir), out_dir) as tmp:
            (tmp / "fig13_paths.png").write_bytes(b"a figure")
            monkeypatch.setattr(Path, "write_text", _disk_full)
            write_json(tmp / "results.json", {}, "results.json")
        raise AssertionError("not reached")

    monkeypatch.setattr(command, "reproduce", no_work_then_write)
    out = tmp_path / "res"
    _earlier_output(out)
    before = _files(tmp_path)
    assert cli.main(["reproduce", "--out", str(out), "--fast", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert err == f"error: output folder '{out}': cannot write: No space left on device\n"
    assert _files(tmp_path) == before  # no temporary folder


def test_staged_outputs_are_all_or_none(tmp_path):
    (tmp_path / "a.json").write_text("old a")
    with pytest.raises(OutputError, match=r"c\.json'.*cannot write: No space"), staged():
        write_json(tmp_path / "a.json", [1])
        write_json(tmp_path / "new" / "b.json", [2])
        with atomic_path(tmp_path / "c.json", "--json") as tmp:
            _disk_full(tmp)
    assert _files(tmp_path) == {"a.json": b"old a"}  # nor the folder made for b.json
    with staged():
        write_json(tmp_path / "a.json", [1])
        assert (tmp_path / "a.json").read_text() == "old a"  # not before the end
    assert json.loads((tmp_path / "a.json").read_text()) == [1]


# ------------------------------------------------ reproduce replaces only its own output


@pytest.fixture
def no_reproduce_work(monkeypatch):
    """The experiments raise: a reproduce that passes its checks would fail."""
    from apf_mujoco.bench.reproduce import runner

    def tripwire(*args, **kwargs):
        raise AssertionError("work started")

    monkeypatch.setattr(runner, "_run_jobs", tripwire)


def _reproduce(*args: str) -> list[str]:
    return ["reproduce", "--fast", "--no-progress", "--workers", "1", "--out", *args]


def test_reproduce_never_replaces_a_folder_of_other_files(work, capsys, no_reproduce_work):
    """A scenario, a thesis and the results.json of `run --json`: nothing is touched,
    whichever way the folder is named."""
    (work / "thesis.tex").write_text("years of work")
    rows = [{"scenario": "traps", "case": "vertex", "success": True}]  # like run --json
    (work / "results.json").write_text(json.dumps(rows))
    before = _files(work)
    not_ours = "--out: must be a new folder or an earlier reproduce output"
    for out, why in [
        (".", "'.' is the current directory"),
        ("", "'' is an empty path"),
        ("./", "'./' is the current directory"),
        (str(work), f"{str(work)!r} is the current directory"),
    ]:
        _fails(_reproduce(out), capsys, f"{not_ours}; {why}")
    sub = work / "sub"
    sub.mkdir()
    os.chdir(sub)  # the folder above: it holds the current directory
    _fails(_reproduce(".."), capsys, f"{not_ours}; '..' holds the current directory")
    os.chdir(work.parent)  # from outside: the first entry reproduce does not write
    _fails(_reproduce(work.name), capsys, f"{not_ours}; '{work.name}' holds 'same.json'")
    sub.rmdir()
    assert _files(work) == before


def _with_notes(d: Path) -> None:
    _earlier_output(d)
    (d / "notes.txt").write_text("mine")


def _with_folder(d: Path) -> None:
    _earlier_output(d)
    (d / "fig13_paths.png").unlink()
    (d / "fig13_paths.png").mkdir()  # a name reproduce writes, but not a file


def _only(name: str, content: bytes) -> Callable[[Path], None]:
    def make(d: Path) -> None:
        d.mkdir()
        (d / name).write_bytes(content)

    return make


@pytest.mark.parametrize(
    ("make", "why"),
    [
        (_with_notes, "holds 'notes.txt', not a file reproduce writes"),
        (_with_folder, "holds 'fig13_paths.png', not a file reproduce writes"),
        (_only("notes.txt", b"mine"), "holds 'notes.txt' and no results.json"),
        (_only("results.json", b"[]"), "holds a results.json that reproduce did not write"),
        (
            _only("results.json", b'{"meta": {}}'),
            "holds a results.json that reproduce did not write",
        ),
        (_only("fig13_paths.png", b"mine"), "holds no results.json"),
    ],
)
def test_reproduce_replaces_only_an_earlier_output(make, why, tmp_path, capsys, no_reproduce_work):
    from apf_mujoco.bench.reproduce import output_folder

    folder = tmp_path / "res"
    make(folder)
    before = _files(tmp_path)
    not_ours = "--out: must be a new folder or an earlier reproduce output"
    _fails(_reproduce(str(folder)), capsys, f"{not_ours}; {str(folder)!r}")
    with pytest.raises(OutputError, match=re.escape(why)):
        output_folder._check_out_dir(folder)
    assert _files(tmp_path) == before


def test_reproduce_accepts_a_new_empty_or_earlier_output(tmp_path):
    from apf_mujoco.bench.reproduce import output_folder

    _earlier_output(tmp_path / "res")
    (tmp_path / "empty").mkdir()
    for name in ("res", "empty", "new"):
        assert output_folder._check_out_dir(tmp_path / name) == tmp_path / name


def test_reproduce_never_replaces_its_scenarios(tmp_path, capsys, no_reproduce_work):
    scn = tmp_path / "scn"
    scn.mkdir()
    for name in ("paper_like", "dynamic"):
        shutil.copy(scenario_path(name), scn)
    before = _files(tmp_path)
    for out, why in [(scn, f"is the --scenarios folder {str(scn)!r}"), (tmp_path, "holds the")]:
        _fails([*_reproduce(str(out)), "--scenarios", str(scn)], capsys, why)
    assert _files(tmp_path) == before


def test_reproduce_checks_its_folder_again_before_replacing_it(tmp_path):
    """A file put into the old folder while the experiments ran is never deleted."""
    from apf_mujoco.bench.reproduce import output_folder

    out = tmp_path / "res"
    _earlier_output(out)
    with (
        pytest.raises(OutputError, match=r"holds 'added\.txt'"),
        output_folder._replacing(output_folder._check_out_dir(out), out) as tmp,
    ):
        (tmp / "results.md").write_text("new")
        (out / "added.txt").write_text("mine")
    assert (out / "added.txt").read_text() == "mine"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["res"]  # no temporary folder


def test_reproduce_interrupted_says_error(tmp_path, monkeypatch, capsys):
    import signal

    from apf_mujoco.bench.reproduce import command
    from apf_mujoco.output import Interrupted

    def interrupted(*args, **kwargs):
        raise Interrupted(signal.SIGTERM)

    monkeypatch.setattr(command, "reproduce", interrupted)
    assert cli.main(_reproduce(str(tmp_path / "res"))) == 128 + signal.SIGTERM
    err = capsys.readouterr().err
    assert err == f"error: interrupted by SIGTERM; {tmp_path / 'res'} is left as it was\n"


# ------------------------------------------------- long names, symlinks, name clashes


def test_a_name_near_the_limit_still_gets_its_temporary_file(work, capsys):
    """255 bytes is a valid name; its temporary file's name must fit too."""
    name = "b" * 250 + ".json"
    assert cli.main(["plan", "same.yaml", "--case", "vertex", "--json", name]) == 0
    assert json.loads((work / name).read_text())[0]["case"] == "vertex"


def test_links_into_missing_folders_are_refused(work, capsys, no_work, no_reproduce_work):
    """The folders at the far end of a symlink are never made (neither /nonexist/dir)."""
    (work / "far.json").symlink_to(work / "missing" / "dir" / "x.json")
    (work / "nowhere").symlink_to(work / "missing" / "dir")
    (work / "far.mp4").symlink_to(work / "missing" / "dir" / "v.mp4")
    before = _files(work)
    link = "is a symbolic link to"
    _fails(["plan", "same.yaml", "--json", "far.json"], capsys, f"--json path 'far.json' {link}")
    _fails(["plan", "same.yaml", "--plot", "nowhere/p.png"], capsys, "'nowhere/p.png': its folder")
    _fails(["run", "small.yaml", "--case", "still", "--video", "far.mp4"], capsys, link)
    _fails(_reproduce("nowhere"), capsys, "--out path 'nowhere/results.json': its folder")
    assert _files(work) == before
    assert not (work / "missing").exists()


def test_a_name_clash_under_case_is_worded_for_it(work, capsys, no_work):
    """'{case}' is in the path already: the advice is to rename a case."""
    argv = ["run", "small.yaml", "--case", "a/b", "--case", "a_b", "--video", "x/{case}.mp4"]
    _fails(argv, capsys, "both names are 'a_b' once made file-safe")
    err_free = capsys.readouterr()
    assert "put '{case}'" not in err_free.err
