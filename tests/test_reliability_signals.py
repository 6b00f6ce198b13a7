"""Signals wherever they land (issue 27): in compiled code, in a library that
swallows the interruption, after the outputs are committed, during the start-up
imports; and pool workers that outlive a killed parent.

Each case runs a small child Python that makes the signal land exactly where the
case is about (a profile hook on numba's callback, an import hook, a patched
step of the command), so that nothing depends on timing; the waits are for
events (a line, a file, a process gone) with generous limits.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from processes import alive
from processes import children as _children

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")

ENV = {**os.environ, "MUJOCO_GL": "osmesa", "PYOPENGL_PLATFORM": "osmesa"}
#: Seconds to wait for an event (generous: a busy machine, a cold compile cache).
LIMIT_S = 600.0
#: Seconds orphaned pool workers may take to end (the watchdog looks every second).
WORKERS_LIMIT_S = float(os.environ.get("APF_TEST_WORKERS_LIMIT_S", "60"))


def _default_signals() -> None:
    """In the child: the signals at their default, whatever this run inherited."""
    for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(s, signal.SIG_DFL)


def _child(code: str, *args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", code, *args],
        cwd=cwd,
        env=ENV,
        capture_output=True,
        text=True,
        timeout=LIMIT_S,
        preexec_fn=_default_signals,
        check=False,
    )


def _one_line(done: subprocess.CompletedProcess, signum: int) -> None:
    """Ended as ``signum``: exit 128 + n, one line naming it, no traceback."""
    err = done.stderr
    assert done.returncode == 128 + signum, (done.returncode, err)
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert err.startswith("error: interrupted") and signal.Signals(signum).name in err, err


# ------------------------------------------------------------ in compiled code

#: SIGTERM just as compiled code calls back into Python: numba boxes each array it
#: returns through ``_numba_unpickle``; an exception raised in the first of two
#: comes out of the compiled call as ``SystemError: ... returned a result with an
#: exception set`` (what a 100 m maze plan hit in 13 of 30 tries). ``converted``:
#: the handler's deferral switched off, so that the ``SystemError`` itself must end
#: the command as the signal.
COMPILED = """
import os, signal, sys, time
import numpy as np
from numba import njit
import apf_mujoco.cli.plan as plan
from apf_mujoco import cli, output

if sys.argv[1] == "converted":
    output._CALLBACK_MODULES = ("no module",)

@njit(cache=False)
def pair(a):
    return a.copy(), a.copy()

def in_the_callback(frame, event, arg):
    caller = frame.f_back.f_globals.get("__name__", "") if frame.f_back else ""
    if event == "call" and frame.f_code.co_name == "_numba_unpickle" and caller == __name__:
        sys.setprofile(None)
        os.kill(os.getpid(), signal.SIGTERM)

def plan_results(*args, **kwargs):
    a = np.zeros(3)
    pair(a)  # compiled before the hook
    sys.setprofile(in_the_callback)
    start = time.monotonic()
    while time.monotonic() < start + 60:
        pair(a)
    raise SystemExit("the signal was lost")

plan.plan_results = plan_results
sys.exit(cli.main(["plan", "traps", "--json", "out.json"]))
"""


@pytest.mark.parametrize("how", ["deferred", "converted"])
def test_a_signal_in_compiled_code_ends_as_the_signal(how, tmp_path):
    (tmp_path / "out.json").write_text("old")
    done = _child(COMPILED, how, cwd=tmp_path)
    _one_line(done, signal.SIGTERM)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.json"]
    assert (tmp_path / "out.json").read_text() == "old"


# --------------------------------------------- swallowed on the way, or after the commit

#: The interruption raised inside ctypes' conversion of an argument becomes a
#: ``ctypes.ArgumentError``, which PyOpenGL's dispatch catches ("an answer we
#: cannot read"): the signal was lost and the run ended with exit 0.
SWALLOWED = """
import ctypes, os, signal, sys
import apf_mujoco.cli.plan as plan
from apf_mujoco import cli

real = plan.plan_results

class Pointer:
    @property
    def _as_parameter_(self):
        os.kill(os.getpid(), signal.SIGTERM)
        for _ in range(1000):  # the handler runs in here
            pass
        return 0

def plan_results(*args, **kwargs):
    try:
        ctypes.cast(Pointer(), ctypes.c_void_p)
    except ctypes.ArgumentError:
        pass
    return real(*args, **kwargs)

plan.plan_results = plan_results
sys.exit(cli.main(["plan", "traps", "--case", "u-trap", "--json", "out.json"]))
"""


def test_an_interruption_a_library_swallows_still_ends_the_command(tmp_path):
    (tmp_path / "out.json").write_text("old")
    done = _child(SWALLOWED, cwd=tmp_path)
    _one_line(done, signal.SIGTERM)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.json"]
    assert (tmp_path / "out.json").read_text() == "old"  # nothing committed after it


#: SIGTERM once the outputs are committed: while the command prints what it wrote
#: (``inside``), or after ``main`` returned, as the console script's
#: ``sys.exit(main())`` exits (``after``).
COMMITTED = """
import os, signal, sys
import apf_mujoco.cli.plan as plan
from apf_mujoco import cli

def term():
    os.kill(os.getpid(), signal.SIGTERM)
    for _ in range(100000):  # the handler (or the default action) runs in here
        pass

if sys.argv[1] == "inside":
    real = plan.finish
    def finish(*args):
        term()
        return real(*args)
    plan.finish = finish
sys.argv[1:] = ["plan", "traps", "--case", "u-trap", "--json", "out.json"]
status = cli.main()
term()
sys.exit(status)
"""


@pytest.mark.parametrize("when", ["inside", "after"])
def test_a_signal_after_the_commit_is_ignored(when, tmp_path):
    """The rule (``apf_mujoco.cli.main``): the outputs are complete, so the command
    ends with its own status; never 128 + n with the outputs replaced."""
    (tmp_path / "out.json").write_text("old")
    done = _child(COMMITTED, when, cwd=tmp_path)
    assert done.returncode == 0, (done.returncode, done.stderr)
    assert done.stderr == ""
    assert "results written to out.json" in done.stdout
    assert '"case": "u-trap"' in (tmp_path / "out.json").read_text()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.json"]


# ------------------------------------------------------------- start-up imports

#: Ctrl-C as numpy starts loading, in the console script (``from apf_mujoco.cli
#: import main; sys.exit(main())``) and in ``python -m apf_mujoco``.
START_UP = """
import os, runpy, signal, sys

class CtrlC:
    @staticmethod
    def find_spec(name, path=None, target=None):
        if name == "numpy":
            sys.meta_path.remove(CtrlC)
            os.kill(os.getpid(), signal.SIGINT)
        return None

sys.meta_path.insert(0, CtrlC)
sys.argv[1:] = ["plan", "traps"]
if os.environ["HOW"] == "module":
    runpy.run_module("apf_mujoco", run_name="__main__")
from apf_mujoco.cli import main
sys.exit(main())
"""


@pytest.mark.parametrize("how", ["script", "module"])
def test_ctrl_c_during_the_start_up_imports_is_one_line(how, tmp_path, monkeypatch):
    monkeypatch.setitem(ENV, "HOW", how)
    done = _child(START_UP, cwd=tmp_path)
    _one_line(done, signal.SIGINT)


# ------------------------------------------------------------------ pool workers


def _wait_until(ready, what: str, limit: float = LIMIT_S) -> None:
    deadline = time.monotonic() + limit
    while not ready():
        assert time.monotonic() < deadline, f"{what} after {limit} s"
        time.sleep(0.05)


def _kill_all(pids: set[int]) -> None:
    for pid in pids:
        if alive(pid):
            os.kill(pid, signal.SIGKILL)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_kill_9_of_the_sweep_ends_its_pool_workers(tmp_path):
    """They were still running 18 minutes later (227 MB each)."""
    out = tmp_path / "s.jsonl"
    argv = [sys.executable, "-m", "apf_mujoco", "sweep", "--out", str(out), "--sizes", "12"]
    argv += ["--seeds", "0:200", "--cases", "1", "--jobs", "2", "--no-progress"]
    proc = subprocess.Popen(
        argv, cwd=tmp_path, env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        start_new_session=True,
    )  # fmt: skip
    workers: set[int] = set()
    try:
        _wait_until(lambda: proc.poll() is not None or (out.exists() and out.stat().st_size),
                    "no line written")  # fmt: skip
        assert proc.poll() is None, "the sweep ended"
        workers = _children(proc.pid)
        assert len(workers) >= 2, workers
        proc.kill()
        proc.wait()
        gone = lambda: not any(alive(p) for p in workers)  # noqa: E731
        _wait_until(gone, "workers left running", WORKERS_LIMIT_S)
    finally:
        proc.kill()
        _kill_all(workers)


#: A pool whose worker watches its parent without Linux's parent-death signal
#: (the portable watchdog alone): the child prints the worker's pid and waits.
WATCHDOG = """
import functools, multiprocessing, os, sys, time
from concurrent.futures import ProcessPoolExecutor
from apf_mujoco.bench._cli import end_with_parent

if __name__ == "__main__":
    init = functools.partial(end_with_parent, pdeathsig=False, every_s=0.1)
    ctx = multiprocessing.get_context("spawn")
    pool = ProcessPoolExecutor(1, mp_context=ctx, initializer=init)
    print(pool.submit(os.getpid).result(), flush=True)
    time.sleep(600)
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_the_watchdog_ends_a_worker_whose_parent_died(tmp_path):
    script = tmp_path / "pool.py"
    script.write_text(WATCHDOG)
    proc = subprocess.Popen(
        [sys.executable, str(script)], env=ENV, stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL, text=True, start_new_session=True,
    )  # fmt: skip
    worker: set[int] = set()
    try:
        worker = {int(proc.stdout.readline())}
        assert all(alive(p) for p in worker)
        proc.kill()
        proc.wait()
        gone = lambda: not any(alive(p) for p in worker)  # noqa: E731
        _wait_until(gone, "the worker left running", WORKERS_LIMIT_S)
    finally:
        proc.kill()
        _kill_all(worker)


# ------------------------------------------------------------------ a short fuzz


def test_a_short_seeded_signal_fuzz_finds_nothing(capsys, monkeypatch):
    """A few cases of ``scripts/fuzz_signals.py`` (the full run: ``--cases 60``)."""
    import importlib.util

    path = Path(__file__).resolve().parents[1] / "scripts" / "fuzz_signals.py"
    spec = importlib.util.spec_from_file_location("fuzz_signals", path)
    fuzz = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, "fuzz_signals", fuzz)
    spec.loader.exec_module(fuzz)
    status = fuzz.main(["--cases", "4", "--seed", "5", "--commands", "generate,import-map"])
    out = capsys.readouterr().out
    assert status == 0 and "0 finding(s)" in out, out


# ------------------------------------------------- the families benchmark command
#: SIGTERM while the families benchmark runs (``python -m
#: apf_mujoco.bench.family_benchmark``, which no ``apf-mujoco`` main wraps): the
#: run stops, one line names the signal, exit 143, the folder is left as it was.
FAMILIES_SIGTERM = """
import os, signal, sys
import apf_mujoco.bench.family_benchmark.command as command

real = command.run_family_benchmark

def run_family_benchmark(cfg, progress=True):
    os.kill(os.getpid(), signal.SIGTERM)
    return real(cfg, progress=progress)

command.run_family_benchmark = run_family_benchmark
sys.exit(command.main(["--out", "bench", "--families", "paper_like", "--sizes", "20",
                       "--seeds", "0", "--cases", "1", "--no-ompl", "--quiet"]))
"""


def test_the_families_benchmark_ends_as_the_signal_and_writes_nothing(tmp_path):
    (tmp_path / "bench").mkdir()
    (tmp_path / "bench" / "families.md").write_text("old")
    done = _child(FAMILIES_SIGTERM, cwd=tmp_path)
    _one_line(done, signal.SIGTERM)
    assert sorted(p.name for p in (tmp_path / "bench").iterdir()) == ["families.md"]
    assert (tmp_path / "bench" / "families.md").read_text() == "old"
