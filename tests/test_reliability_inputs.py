"""Issue 27's causes in the sweep files and the CLI's inputs: a full disk during a
sweep, malformed rows, empty files, FIFOs, a grid too large to build, more
obstacles than a scenario holds, and a short seeded run of scripts/fuzz_inputs.py.

The sweeps here run no world: ``run_world`` is replaced by a fake that returns
a small valid row at once, so what is tested is the file, not the planner.
"""

from __future__ import annotations

import errno
import importlib.util
import json
import os
import resource
import signal
import sys
import threading
from pathlib import Path

import pytest

from apf_mujoco import __version__, cli
from apf_mujoco.bench import random_worlds
from apf_mujoco.bench.sweep import SweepConfig, SweepError, executors, key_of
from apf_mujoco.bench.sweep.grid import MAX_WORLDS
from apf_mujoco.bench.world_generation import GenerationError
from apf_mujoco.planning.planners import PLANNERS
from apf_mujoco.planning.scenario import MAX_OBSTACLES

ROOT = Path(__file__).resolve().parents[1]
#: A sweep of four worlds (one family, one size, four seeds).
GRID = ["--families", "maze", "--sizes", "12", "--cases", "1", "--jobs", "1", "--no-progress"]


def fake_row(key, settings) -> dict:
    """A valid row of ``key``, as ``run_world`` writes one (about 400 bytes)."""
    case = {
        "case": "c1",
        "success": True,
        "reason": "",
        "collided": False,
        "path_length_m": 11.0,
        "plan_time_ms": 1.5,
        "min_clearance_m": 0.1,
        "optimal_m": 10.0,
        "optimum_status": "ok",
        "ratio": 1.1,
        "note": "x" * 200,
    }
    return {
        "sweep_format": 1,
        **key._asdict(),
        "settings": dict(settings),
        "version": __version__,
        "host": "test",
        "world": f"maze-{key.seed}",
        "obstacles": 3,
        "cases": [case],
    }


@pytest.fixture
def fake_worlds(monkeypatch):
    """Every world of a sweep is :func:`fake_row`, made in no time."""
    monkeypatch.setattr(executors, "run_world", fake_row)
    import tqdm  # noqa: F401 (imported before any file-size limit is set)


def _lines(path: Path) -> list[dict]:
    raw = path.read_bytes()
    assert not raw or raw.endswith(b"\n"), "the file must end at a complete line"
    return [json.loads(line) for line in raw.splitlines()]


def _one_error_line(err: str) -> str:
    assert err.startswith("error: ") and err.count("\n") == 1, err
    assert "Traceback" not in err
    return err


def _sweep(out: Path, seeds: str = "0:4") -> list[str]:
    return ["sweep", "--out", str(out), "--seeds", seeds, *GRID]


# ------------------------------------------------------------ 2. a full disk


def _only_on(target: Path, real):
    """``real`` (os.write or os.fsync) failing with ENOSPC on ``target``'s third line:
    a write writes half of it first; an fsync fails after the line was written."""

    def fake(fd, *args):
        try:
            same = os.fstat(fd).st_ino == target.stat().st_ino
        except OSError:
            same = False
        if same and target.read_bytes().count(b"\n") >= (2 if args else 3):
            if args:  # a write: half of it reaches the file, then the disk is full
                data = bytes(args[0])
                real(fd, data[: len(data) // 2])
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real(fd, *args)

    return fake


@pytest.mark.parametrize("where", ["write", "fsync"])
def test_a_full_disk_ends_the_sweep_at_a_complete_line_and_it_resumes(
    where, fake_worlds, tmp_path, monkeypatch, capsys
):
    out = tmp_path / "full.jsonl"
    with monkeypatch.context() as full:
        full.setattr(os, where, _only_on(out, getattr(os, where)))
        assert cli.main(_sweep(out)) == 2
    err = _one_error_line(capsys.readouterr().err)
    assert str(out) in err and "No space left on device" in err and "resume" in err, err
    assert len(_lines(out)) == 2  # the line cut short is cut off again
    assert cli.main(_sweep(out)) == 0  # room again: the same command carries on
    assert "2 already in" in capsys.readouterr().out
    rows = _lines(out)
    assert sorted(r["seed"] for r in rows) == [0, 1, 2, 3]


@pytest.mark.skipif(not hasattr(resource, "RLIMIT_FSIZE"), reason="no file-size limit")
def test_a_write_cut_short_by_the_kernel_is_cut_off_the_file(fake_worlds, tmp_path, capsys):
    """A real short write: the file-size limit lets half a line through, then refuses
    (EFBIG, as a full disk's ENOSPC); no OSError traceback from closing the file."""
    out = tmp_path / "limit.jsonl"
    assert cli.main(_sweep(out, "0:1")) == 0
    capsys.readouterr()
    one = out.stat().st_size
    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    old = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (one + one // 2, hard))
    try:
        status = cli.main(_sweep(out))
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))
        signal.signal(signal.SIGXFSZ, old)
    assert status == 2
    err = _one_error_line(capsys.readouterr().err)
    assert str(out) in err and "cannot write" in err, err
    assert len(_lines(out)) == 1 and out.stat().st_size == one
    assert cli.main(_sweep(out)) == 0 and len(_lines(out)) == 4


# ------------------------------------------------------- 3. malformed rows

GOOD = fake_row(key_of({"mode": "plan", "family": "maze", "size": 12.0, "seed": 9,
                        "planner": "improved-apf-rs", "knowledge": "known"}),
                SweepConfig(families=("maze",), sizes=(12.0,), cases=1).settings())  # fmt: skip


def _set(path: tuple, value):
    def change(row: dict) -> dict:
        row = json.loads(json.dumps(row))
        target = row
        for part in path[:-1]:
            target = target[part]
        target[path[-1]] = value
        return row

    return change


MALFORMED = [
    ("cases-item-string", _set(("cases", 0), "x"), "cases[0]"),
    ("cases-item-null", _set(("cases", 0), None), "cases[0]"),
    ("cases-item-list", _set(("cases", 0), [1, 2]), "cases[0]"),
    ("ratio-string", _set(("cases", 0, "ratio"), "big"), "cases[0].ratio"),
    ("plan-time-string", _set(("cases", 0, "plan_time_ms"), "fast"), "cases[0].plan_time_ms"),
    ("planner-list", _set(("planner",), ["apf"]), "planner"),
    ("success-string", _set(("cases", 0, "success"), "yes"), "cases[0].success"),
    ("status-null", _set(("cases", 0, "optimum_status"), None), "cases[0].optimum_status"),
    ("size-string", _set(("size",), "12"), "size"),
    ("seed-float", _set(("seed",), 1.5), "seed"),
    ("mode-unknown", _set(("mode",), "fly"), "mode"),
    ("error-number", _set(("error",), 5), "error"),
    ("settings-list", _set(("settings",), [1]), "settings"),
    ("cases-object", _set(("cases",), {"a": 1}), "cases"),
]


@pytest.mark.parametrize(
    ("change", "field"), [m[1:] for m in MALFORMED], ids=[m[0] for m in MALFORMED]
)
def test_a_malformed_row_is_one_error_naming_file_line_and_field(change, field, tmp_path, capsys):
    path = tmp_path / "bad.jsonl"
    path.write_text(json.dumps(GOOD) + "\n" + json.dumps(change(GOOD)) + "\n")
    assert cli.main(["sweep-summary", str(path)]) == 2
    err = _one_error_line(capsys.readouterr().err)
    assert "not a sweep row" in err and "line 2" in err and str(path) in err, err
    assert f"({field}:" in err, err


def test_a_malformed_row_stops_a_resumed_sweep_too(fake_worlds, tmp_path, capsys):
    out = tmp_path / "bad.jsonl"
    text = json.dumps(_set(("cases", 0, "ratio"), "big")(GOOD)) + "\n"
    out.write_text(text)
    assert cli.main(_sweep(out)) == 2
    err = _one_error_line(capsys.readouterr().err)
    assert "--out" in err and "line 1 is not a sweep row (cases[0].ratio:" in err, err
    assert out.read_text() == text  # untouched


# ------------------------------------------------ 4, 8, 16. files and options


@pytest.mark.skipif(importlib.util.find_spec("matplotlib") is None, reason="no matplotlib")
def test_an_empty_file_with_plot_is_one_error(tmp_path, capsys):
    empty = tmp_path / "empty.jsonl"
    empty.write_bytes(b"")
    png = tmp_path / "e.png"
    assert cli.main(["sweep-summary", str(empty), "--plot", str(png)]) == 2
    err = _one_error_line(capsys.readouterr().err)
    assert "--plot" in err and "no sweep rows" in err and str(empty) in err
    assert not png.exists()
    assert cli.main(["sweep-summary", str(empty)]) == 0  # a summary of nothing is fine
    assert "No sweep rows." in capsys.readouterr().out


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs")
def test_a_fifo_is_refused_not_waited_on(tmp_path, capsys):
    fifo = tmp_path / "f.jsonl"
    os.mkfifo(fifo)
    done = threading.Event()

    def unblock() -> None:
        """Were the FIFO opened for reading, open and close its other end (EOF)."""
        while not done.wait(0.05):
            try:
                os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))
            except OSError:  # no reader (ENXIO): nothing waits on it
                continue

    helper = threading.Thread(target=unblock, daemon=True)
    helper.start()
    try:
        status = cli.main(["sweep-summary", str(fifo)])
    finally:
        done.set()
        helper.join()
    assert status == 2
    err = _one_error_line(capsys.readouterr().err)
    assert str(fifo) in err and "not a regular file" in err, err
    folder = tmp_path / "d.jsonl"
    folder.mkdir()
    assert cli.main(["sweep-summary", str(folder)]) == 2
    assert "directory" in _one_error_line(capsys.readouterr().err)


def test_mixed_settings_name_what_sweep_summary_can_do(tmp_path, capsys):
    a, b = tmp_path / "a.jsonl", tmp_path / "b.jsonl"
    a.write_text(json.dumps(GOOD) + "\n")
    other = _set(("settings", "cases"), 2)(_set(("seed",), 10)(GOOD))
    b.write_text(json.dumps(other) + "\n")
    assert cli.main(["sweep-summary", str(a), str(b)]) == 2
    err = _one_error_line(capsys.readouterr().err)
    assert "cases=1" in err and "cases=2" in err, err
    assert "--out" not in err and "one sweep-summary each" in err, err


# ------------------------------------------------------------ 7. the grid


def test_a_grid_too_large_is_refused_before_it_is_built(tmp_path, capsys):
    sizes = [str(s) for s in range(5, 401)]
    with pytest.raises(SweepError, match=r"the grid has \d+ worlds") as err:
        SweepConfig(seeds=(0, 100_000), sizes=tuple(map(float, sizes)), planners=PLANNERS)
    assert err.value.option == "--seeds" and str(MAX_WORLDS) in str(err.value)
    out = tmp_path / "never.jsonl"
    argv = ["sweep", "--out", str(out), "--seeds", "0:100000", "--sizes", *sizes]
    assert cli.main([*argv, "--planners", *PLANNERS]) == 2
    err_text = _one_error_line(capsys.readouterr().err)
    assert "--seeds" in err_text and "worlds" in err_text and not out.exists()


def test_a_shard_is_picked_while_the_grid_is_enumerated():
    """The shard's worlds, made without the whole grid, are the grid's own, in its order."""
    for shard in ((0, 1), (1, 3), (4, 7)):
        cfg = SweepConfig(seeds=(3, 40), sizes=(12.0, 7.5), planners=PLANNERS[:3], shard=shard)
        i, n = shard
        assert cfg.worlds() == [k for k in cfg.grid() if k.shard(n) == i]
        assert cfg.grid_size() == len(cfg.grid())


# ------------------------------------------------------ 6. generate --obstacles


def test_more_obstacles_than_a_scenario_holds_is_an_immediate_error(tmp_path, capsys):
    out = tmp_path / "w.yaml"
    for count in ("100000", "10000000", f"5-{MAX_OBSTACLES + 1}"):
        assert random_worlds.main([str(out), "--obstacles", count, "--max-tries", "1"]) == 2
        err = _one_error_line(capsys.readouterr().err)
        assert "--obstacles" in err and str(MAX_OBSTACLES) in err, err
    assert not out.exists()
    with pytest.raises(GenerationError, match=f"at most {MAX_OBSTACLES}"):
        random_worlds.random_scenario(0, n_obstacles=MAX_OBSTACLES + 1, max_tries=1)


def test_the_most_obstacles_allowed_end_in_bounded_time(tmp_path, capsys):
    """One try of a 10,000-obstacle world: written, or one error line (no hang)."""
    out = tmp_path / "w.yaml"
    status = random_worlds.main([str(out), "--obstacles", str(MAX_OBSTACLES), "--max-tries", "1"])
    captured = capsys.readouterr()
    if status == 0:
        assert f"({MAX_OBSTACLES} obstacles" in captured.out and out.exists()
    else:
        assert status == 2 and "1 tries" in _one_error_line(captured.err)


# ----------------------------------------------------------------- the fuzz


def test_a_short_seeded_fuzz_run_finds_nothing():
    spec = importlib.util.spec_from_file_location(
        "fuzz_inputs", ROOT / "scripts" / "fuzz_inputs.py"
    )
    fuzz = importlib.util.module_from_spec(spec)
    sys.modules["fuzz_inputs"] = fuzz
    try:
        spec.loader.exec_module(fuzz)
        assert fuzz.main(["--cases", "150", "--seed", "7", "--quiet"]) == 0
    finally:
        sys.modules.pop("fuzz_inputs", None)


def test_a_full_disk_outside_any_command_is_one_line(monkeypatch, capsys):
    """A full disk where no command handles it (numba saving a freshly compiled
    kernel, found by scripts/fuzz_inputs.py with a cold cache): one line naming
    the file and what to do, exit 1, no traceback."""
    import errno

    import apf_mujoco.cli.plan as plan_cmd
    from apf_mujoco.cli import main

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device", "cache/_search.nbi")

    monkeypatch.setattr(plan_cmd, "plan_case", full)
    assert main(["plan", "traps", "--case", "u-trap"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith("error: No space left on device (cache/_search.nbi)")
    assert "NUMBA_CACHE_DIR" in err
