"""Signals: SIGTERM, SIGHUP and SIGINT while outputs are being written.

Each test runs the real CLI in a subprocess, waits until it has started writing
(its temporary file or folder appears), sends the signal and checks the
documented outcome: exit status 128 + the signal number, one ``error:`` /
``interrupted`` line on stderr and no traceback, no temporary file left, no
output replaced, and no child process (ffmpeg, pool workers) left running.

Every wait is for an event (a file, a child process, the exit), with limits
generous enough for a busy machine and a cold compile cache; none is a fixed
sleep.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import scenario_path
from processes import alive
from processes import children as _children

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")

ENV = {**os.environ, "MUJOCO_GL": "osmesa", "PYOPENGL_PLATFORM": "osmesa"}


def _start(args: list[str], cwd: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, *args],
        cwd=cwd,
        env=ENV,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=_default_signals,
    )


def _default_signals() -> None:
    """In the child: the signals at their default, whatever this run inherited
    (a shell running us in the background ignores SIGINT, ``nohup`` SIGHUP, and
    the CLI keeps a signal ignored that it finds ignored)."""
    for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(s, signal.SIG_DFL)


#: Seconds to wait for an event: a cold compile cache on a loaded machine takes minutes.
LIMIT_S = 600.0


def _wait_for(proc: subprocess.Popen, ready, what: str, timeout: float = LIMIT_S) -> set[int]:
    """Poll until ``ready()``; the process's children seen meanwhile."""
    seen: set[int] = set()
    end = time.monotonic() + timeout
    while not ready():
        seen |= _children(proc.pid)
        if proc.poll() is not None:
            out, err = proc.communicate()
            pytest.fail(f"exited {proc.returncode} before {what}:\n{out}\n{err}")
        if time.monotonic() > end:
            proc.kill()
            pytest.fail(f"no {what} after {timeout} s")
        time.sleep(0.02)
    return seen | _children(proc.pid)


def _all_gone(pids: set[int], timeout: float = 120.0) -> bool:
    """Whether every process of ``pids`` has ended within ``timeout`` (a killed
    child may take a moment to go on a loaded machine)."""
    end = time.monotonic() + timeout
    while any(alive(pid) for pid in pids):
        if time.monotonic() > end:
            return False
        time.sleep(0.05)
    return True


def _stop(proc: subprocess.Popen, signum: int) -> tuple[str, str]:
    proc.send_signal(signum)
    try:
        out, err = proc.communicate(timeout=LIMIT_S)
    except subprocess.TimeoutExpired:
        proc.kill()
        raise
    assert proc.returncode == 128 + signum, (proc.returncode, err)
    assert "Traceback" not in err, err
    assert len(err.strip().splitlines()) == 1, err
    assert signal.Signals(signum).name in err, err
    return out, err


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGHUP, signal.SIGINT])
def test_run_video_interrupted_leaves_no_temp_file(signum, tmp_path):
    (tmp_path / "r.json").write_text("old")  # an old output: kept as it was
    args = ["-m", "apf_mujoco", "run", str(scenario_path("traps")), "--case", "u-trap"]
    args += ["--video", "v.mp4", "--json", "r.json", "--width", "64", "--height", "48"]
    args += ["--no-progress"]  # a slow machine would print a progress line every few seconds
    proc = _start(args, tmp_path)
    found: set[int] = set()

    def writing() -> bool:  # the temporary video is there and ffmpeg is running
        kids = _children(proc.pid)
        found.update(kids)
        return bool(kids) and any(tmp_path.glob(".v.mp4.*"))

    seen = _wait_for(proc, writing, "ffmpeg") | found
    _, err = _stop(proc, signum)
    assert err.startswith("error: interrupted by ")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.json"]
    assert (tmp_path / "r.json").read_text() == "old"
    assert seen and _all_gone(seen), "ffmpeg left running"


# A reproduction of seconds (one static case, one moving target, two values of k);
# ``-c`` so that the spawned workers do not rerun it.
TINY_REPRODUCE = """
import dataclasses, sys
from apf_mujoco import cli
from apf_mujoco.bench.reproduce import runner

full = runner.run_config
def tiny(fast=False, seed=0, scenario_dir=None):
    return dataclasses.replace(
        full(True, seed, scenario_dir), static_cases=("c3",), moving_cases=("d2",),
        repeats=1, cold_repeats=1, rrtconnect_runs=1, rrtstar_runs=1,
        rrtstar_budget_s=0.005, equal_time_runs=1, param_cases=("c3",),
        param_values=(("k", (0.3, 0.6)),))
runner.run_config = tiny
sys.exit(cli.main(sys.argv[1:]))
"""


def _old_results(out: Path) -> dict[str, bytes]:
    out.mkdir()
    old = {"meta": {"paper": "old", "package_version": "0"}, "figures": [], "old": True}
    files = {"results.json": json.dumps(old).encode(), "fig13_paths.png": b"old"}
    for name, data in files.items():
        (out / name).write_bytes(data)
    return files


@pytest.mark.parametrize(
    ("signum", "workers", "when"),
    [
        (signal.SIGTERM, 2, "running"),  # the pool's workers must end too
        (signal.SIGINT, 1, "writing"),  # Ctrl-C while the figures are drawn
    ],
)
def test_reproduce_interrupted_keeps_the_old_folder(signum, workers, when, tmp_path):
    out = tmp_path / "res"
    before = _old_results(out)
    args = ["-c", TINY_REPRODUCE, "reproduce", "--out", "res", "--fast", "--no-progress"]
    proc = _start([*args, "--workers", str(workers)], tmp_path)
    if when == "writing":
        seen = _wait_for(proc, lambda: any(tmp_path.glob(".res.new-*")), "temporary folder")
    else:
        # the pool's workers are up (the resource tracker is a child too)
        seen = _wait_for(proc, lambda: len(_children(proc.pid)) > workers, "workers")
    _, err = _stop(proc, signum)
    assert err.startswith(f"error: interrupted by {signal.Signals(signum).name}; res is left")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["res"]  # no temporary folder
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert _all_gone(seen), "worker processes left running"
