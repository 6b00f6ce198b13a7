"""apf_mujoco.output: up-front checks of output paths, formats and video settings."""

from __future__ import annotations

import os
import stat

import pytest

from apf_mujoco.output import (
    JSON_FORMATS,
    PLOT_FORMATS,
    VIDEO_FORMATS,
    VIDEO_FPS,
    VIDEO_SIDE,
    OutputError,
    atomic_path,
    check_distinct,
    check_fps,
    check_frame_size,
    check_writable,
    output_format,
    write_json,
)


@pytest.mark.parametrize(
    ("name", "formats", "fmt"),
    [
        ("a.png", PLOT_FORMATS, "png"),
        ("a.JPG", PLOT_FORMATS, "jpeg"),
        ("dir.v/a.jpeg", PLOT_FORMATS, "jpeg"),
        ("a.pdf", PLOT_FORMATS, "pdf"),
        ("a.svg", PLOT_FORMATS, "svg"),
        ("a.mp4", VIDEO_FORMATS, "mp4"),
        ("a.json", JSON_FORMATS, "json"),
    ],
)
def test_output_format_by_extension(name, formats, fmt):
    assert output_format(name, formats, "--x") == fmt


@pytest.mark.parametrize(
    ("name", "needle"),
    [("a", "has no file extension"), ("a.gif", "unsupported extension '.gif'"), (".png", "no")],
)
def test_output_format_refuses_others(name, needle):
    with pytest.raises(OutputError, match="use one of") as e:
        output_format(name, PLOT_FORMATS, "--plot")
    assert needle in str(e.value) and str(e.value).startswith("--plot path")


def test_frame_size_and_fps_bounds():
    lo, hi = VIDEO_SIDE
    check_frame_size(lo, hi)
    check_frame_size(640, 480)
    for w, h in [(lo - 2, 480), (hi + 2, 480), (641, 480), (640, 0), (640.0, 480)]:
        with pytest.raises(OutputError, match="not an even number of pixels"):
            check_frame_size(w, h)
    check_fps(VIDEO_FPS[0])
    check_fps(VIDEO_FPS[1])
    for fps in (0, VIDEO_FPS[1] + 1, 29.97):
        with pytest.raises(OutputError, match="frame rate"):
            check_fps(fps)


def test_check_distinct_outputs_and_inputs(tmp_path):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    a.write_text("{}")
    check_distinct([("--json", b), ("--plot", tmp_path / "b.png")], [("scenario", a)])
    with pytest.raises(OutputError, match="is the scenario"):
        check_distinct([("--json", a)], [("scenario", a)])
    with pytest.raises(OutputError, match="is also the --plot path"):
        check_distinct([("--plot", b), ("--json", tmp_path / "x" / ".." / "b.json")])
    # symbolic and hard links name the same file
    (tmp_path / "sym.json").symlink_to(a)
    os.link(a, tmp_path / "hard.json")
    for other in ("sym.json", "hard.json"):
        with pytest.raises(OutputError, match="an output must not replace an input"):
            check_distinct([("--json", tmp_path / other)], [("scenario", a)])
    # a dangling link to a file not yet there is compared by where it points
    (tmp_path / "dangling.mp4").symlink_to(tmp_path / "new.mp4")
    with pytest.raises(OutputError, match="give each output its own file"):
        check_distinct([("--video", tmp_path / "new.mp4"), ("--video", tmp_path / "dangling.mp4")])


def test_check_writable_refuses_special_files(tmp_path):
    fifo = tmp_path / "pipe.json"
    os.mkfifo(fifo)
    with pytest.raises(OutputError, match="not a regular file"):
        check_writable(fifo, "--json")
    (tmp_path / "d.json").mkdir()
    with pytest.raises(OutputError, match="is a directory"):
        check_writable(tmp_path / "d.json", "--json")
    (tmp_path / "file").write_text("")
    with pytest.raises(OutputError, match="is not a directory"):
        check_writable(tmp_path / "file" / "r.json", "--json")


def test_a_path_naming_a_folder_is_refused(tmp_path):
    for path in ("r.json/", "r.json/.", "new/r.json/..", "./", "../"):
        with pytest.raises(OutputError, match="names a folder; give a file name"):
            check_writable(f"{tmp_path}/{path}" if "r.json" in path else path, "--json")
    check_writable(tmp_path / "r.json", "--json")  # the same name without the slash
    assert not list(tmp_path.iterdir())


def test_a_replaced_file_keeps_its_mode(tmp_path):
    out = tmp_path / "r.json"
    out.write_text("old")
    out.chmod(0o604)
    write_json(out, [1])
    assert out.read_text().startswith("[") and stat.S_IMODE(out.stat().st_mode) == 0o604
    umask = os.umask(0o077)
    try:
        write_json(tmp_path / "new.json", [1])
    finally:
        os.umask(umask)
    assert stat.S_IMODE((tmp_path / "new.json").stat().st_mode) == 0o600


def test_writes_go_through_a_symlink_and_keep_it(tmp_path):
    real = tmp_path / "real"
    real.mkdir()
    (real / "r.json").write_text("old")
    link = tmp_path / "r.json"
    link.symlink_to(real / "r.json")
    write_json(link, [1, 2])
    assert link.is_symlink() and (real / "r.json").read_text().startswith("[")
    assert sorted(p.name for p in real.iterdir()) == ["r.json"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.json", "real"]


def test_atomic_path_leaves_nothing_on_error(tmp_path):
    target = tmp_path / "new" / "f.svg"
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("boom")
    assert not target.exists()
    assert not target.parent.exists()  # the folder made for it is gone too
    assert not list(tmp_path.iterdir())
