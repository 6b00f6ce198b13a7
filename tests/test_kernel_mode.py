"""Compiled or interpreted kernels (apf_mujoco.planning.kernel_mode).

The first command after installing runs the kernels' Python source while one
background process compiles them; these tests hold it to the same results as
the compiled kernels (plans and a driven episode that switches half-way, to the
bit), to never compiling anything while interpreted, and to one background
compile at a time that ends in the compiled kernels.
"""

from __future__ import annotations

import dataclasses
import io
import json
import os
import subprocess
import sys
from contextlib import redirect_stderr
from pathlib import Path
from typing import ClassVar

import numpy as np
import pytest
from conftest import example_scenario
from numba.core.dispatcher import Dispatcher

from apf_mujoco import cli
from apf_mujoco.bench.families import family_scenario
from apf_mujoco.planning import kernel_mode
from apf_mujoco.planning.planners import plan_case, warm_up
from apf_mujoco.planning.world import WorldView


@pytest.fixture
def interpreted():
    """The kernels' Python source for one test; the compiled kernels after it."""
    warm_up()  # compiled first, so that the comparisons have their reference
    kernel_mode.use_interpreted()
    try:
        yield
    finally:
        kernel_mode.use_compiled()
        kernel_mode._State.background = False


def _plans(scenario, cases, world=None):
    out = []
    for case in cases:
        res = plan_case(scenario, case, world=world) if world else plan_case(scenario, case)
        out.append((res.success, res.reason, np.asarray(res.path), np.asarray(res.apf_path)))
    return out


def _same(a, b) -> bool:
    return all(
        x[0] == y[0] and x[1] == y[1] and np.array_equal(x[2], y[2]) and np.array_equal(x[3], y[3])
        for x, y in zip(a, b, strict=True)
    )


def _dispatchers_left() -> list[str]:
    """Names of the package's modules (and their classes) still bound to a dispatcher."""
    left = []
    for name, module in list(sys.modules.items()):
        if module is None or not name.startswith("apf_mujoco"):
            continue
        for attr, value in list(vars(module).items()):
            if isinstance(value, Dispatcher):
                left.append(f"{name}.{attr}")
            elif isinstance(value, type) and value.__module__ == name:
                inside = vars(value).items()
                left += [f"{name}.{attr}.{a}" for a, v in inside if isinstance(v, Dispatcher)]
            elif isinstance(value, (tuple, list)):
                left += [f"{name}.{attr}[]" for v in value if isinstance(v, Dispatcher)]
    return left


def test_interpreted_kernels_plan_the_same_paths_to_the_bit(interpreted):
    assert kernel_mode.mode() == "interpreted"
    assert _dispatchers_left() == []
    kernel_mode.use_compiled()
    assert _dispatchers_left() != []  # the scan sees dispatchers where there are any

    scn = example_scenario("paper_like")
    worlds = [(scn, scn.cases, None)]
    for family in ("maze", "dense_grid"):  # the geodesic escape, the finer grids
        fam = family_scenario(family, size=20.0, seed=0, n_cases=2)
        worlds.append((fam, fam.cases, WorldView.from_shapes(*_shapes(fam))))
    compiled = [_plans(s, cases, w) for s, cases, w in worlds]
    kernel_mode.use_interpreted()
    assert kernel_mode.mode() == "interpreted"
    for (s, cases, w), ref in zip(worlds, compiled, strict=True):
        if w is not None:  # a fresh view: its memoised searches made interpreted too
            w = WorldView.from_shapes(*_shapes(s))
        assert _same(_plans(s, cases, w), ref), s.name
    assert all(r[0] for ref in compiled for r in ref)  # every case reached, both ways


def _shapes(scn):
    return scn.world_size, scn.robot.radius, scn.obstacles


def test_an_episode_that_switches_to_compiled_half_way_drives_the_same_path(
    interpreted, monkeypatch
):
    from apf_mujoco.sim.episode import run_episode

    scn = example_scenario("paper_like")
    case = next(c for c in scn.cases if c.name == "c5")
    case = dataclasses.replace(case, knowledge="unknown")
    kernel_mode.use_compiled()
    ref = run_episode(scn, case)
    assert ref.success and ref.n_control_steps > 60

    kernel_mode.use_interpreted()
    kernel_mode._State.background = True  # as if a background compile ran
    calls = {"n": 0}

    def ready_after_40_steps(sensed: bool = True) -> bool:
        calls["n"] += 1
        return calls["n"] > 40

    monkeypatch.setattr(kernel_mode, "kernels_ready", ready_after_40_steps)
    monkeypatch.setattr(kernel_mode, "CHECK_EVERY_S", 0.0)
    start = kernel_mode.mark()
    mixed = run_episode(scn, case)
    assert kernel_mode.since(start) == "interpreted, then compiled"
    assert 40 < calls["n"] < ref.n_control_steps  # switched inside the episode
    assert mixed.success and mixed.n_control_steps == ref.n_control_steps
    assert np.array_equal(np.asarray(mixed.path), np.asarray(ref.path))


def test_a_plan_that_switches_to_compiled_inside_it_finds_the_same_path(interpreted, monkeypatch):
    """A long interpreted plan does not outlast the compile: it switches at the
    next point where no kernel runs (the APF's loop, a search resumed, a map's
    preparation), and the plan is the compiled one to the bit."""
    fam = family_scenario("maze", size=20.0, seed=1, n_cases=3)
    kernel_mode.use_compiled()
    ref = _plans(fam, fam.cases, WorldView.from_shapes(*_shapes(fam)))
    for i, case in enumerate(fam.cases):
        kernel_mode.use_interpreted()
        kernel_mode._State.background = True

        def ready_at_the_second_look(sensed=True, calls={"n": 0}) -> bool:  # noqa: B006 -- a counter per case
            calls["n"] += 1
            return calls["n"] >= 2

        monkeypatch.setattr(kernel_mode, "kernels_ready", ready_at_the_second_look)
        monkeypatch.setattr(kernel_mode, "CHECK_EVERY_S", 0.0)
        start = kernel_mode.mark()
        world = WorldView.from_shapes(*_shapes(fam))
        got = _plans(fam, [case], world)
        assert kernel_mode.since(start) == "interpreted, then compiled", case.name
        assert _same(got, [ref[i]]), case.name


def test_an_interpreted_command_compiles_nothing(tmp_path):
    """With an empty cache and the Python source asked for, a plan and an unknown
    world's episode leave no compiled kernel in the cache (numba writes an index
    file for every kernel it compiles)."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache"), kernel_mode.ENV: "interpreted"}
    for argv in (
        ["plan", "paper_like", "--case", "c1", "--json", "p.json"],
        ["run", "paper_like", "--case", "c5", "--knowledge", "unknown", "--json", "r.json"],
    ):
        done = subprocess.run(
            [sys.executable, "-m", "apf_mujoco", *argv],
            cwd=tmp_path,
            env=env,
            capture_output=True,
            text=True,
            timeout=600,
        )
        assert done.returncode == 0, done.stderr
        assert "background" not in done.stderr  # asked for: no compile started
    rows = json.loads((tmp_path / "p.json").read_text()) + json.loads(
        (tmp_path / "r.json").read_text()
    )
    assert [r["kernels"] for r in rows] == ["interpreted", "interpreted"]
    assert all(r["success"] for r in rows)
    compiled = list((tmp_path / "cache").rglob("*.nbi"))
    assert compiled == [], compiled[:5]


# ------------------------------------------------------------------ the choice


@pytest.fixture
def cold_cache(tmp_path, monkeypatch):
    """An empty cache folder, the default mode, and no kernel loaded in this process."""
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv(kernel_mode.ENV, "auto")
    monkeypatch.setattr(kernel_mode, "_compiled_already", lambda: False)
    yield tmp_path
    kernel_mode.use_compiled()
    kernel_mode._State.background = False


class _FakeCompile:
    """Stands in for the background compile's process (records what it was given)."""

    started: ClassVar[list[list[str]]] = []

    def __init__(self, argv, **kwargs):
        _FakeCompile.started.append(argv)
        self.pid = os.getpid()  # alive for as long as the test runs
        self.env = kwargs["env"]


def test_a_cold_cache_runs_interpreted_beside_one_background_compile(cold_cache, monkeypatch):
    _FakeCompile.started = []
    monkeypatch.setattr(kernel_mode.subprocess, "Popen", _FakeCompile)
    err = io.StringIO()
    with redirect_stderr(err):
        assert kernel_mode.choose_kernels(allow_interpreted=True) == "interpreted"
    assert len(_FakeCompile.started) == 1
    argv = _FakeCompile.started[0]
    assert argv[1:3] == ["-m", "apf_mujoco.planning.compile_kernels"]
    lock = Path(argv[3])
    assert lock.parent == cold_cache and lock.read_text().strip() == str(os.getpid())
    notice = err.getvalue()
    assert "compiling them in the background" in notice and kernel_mode.ENV in notice

    # another command meanwhile: the same compile, not a second one
    kernel_mode.use_compiled()
    kernel_mode._State.background = False
    with redirect_stderr(io.StringIO()):
        assert kernel_mode.choose_kernels(allow_interpreted=True) == "interpreted"
    assert len(_FakeCompile.started) == 1

    # not before the compile is done, then at the first look after it
    monkeypatch.setattr(kernel_mode, "CHECK_EVERY_S", 0.0)
    assert not kernel_mode.switch_when_ready() and kernel_mode.mode() == "interpreted"
    kernel_mode.mark_ready()
    assert kernel_mode.switch_when_ready() and kernel_mode.mode() == "compiled"
    # ready: the next command compiles nothing and starts compiled
    kernel_mode._State.background = False
    assert kernel_mode.choose_kernels(allow_interpreted=True) == "compiled"
    assert len(_FakeCompile.started) == 1


def test_a_lock_whose_compile_has_gone_is_taken_over(cold_cache, monkeypatch):
    gone = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], stdout=-1)
    _FakeCompile.started = []
    monkeypatch.setattr(kernel_mode.subprocess, "Popen", _FakeCompile)
    lock = kernel_mode._file("compiling")
    lock.write_text(gone.stdout.decode())
    with redirect_stderr(io.StringIO()):
        assert kernel_mode.choose_kernels(allow_interpreted=True) == "interpreted"
    assert len(_FakeCompile.started) == 1
    assert lock.read_text().strip() == str(os.getpid())


@pytest.mark.parametrize("why", ["compiled asked", "not allowed", "compile failed"])
def test_the_kernels_compile_first_when(why, cold_cache, monkeypatch):
    _FakeCompile.started = []
    monkeypatch.setattr(kernel_mode.subprocess, "Popen", _FakeCompile)
    allow = True
    if why == "compiled asked":
        monkeypatch.setenv(kernel_mode.ENV, "compiled")
    elif why == "not allowed":
        allow = False  # the Python API, benchmarks, sweeps
    else:
        kernel_mode._file("failed").write_text("RuntimeError: no\n")
    assert kernel_mode.choose_kernels(allow_interpreted=allow) == "compiled"
    assert _FakeCompile.started == []


def test_a_bad_mode_is_one_line_naming_the_variable(monkeypatch):
    monkeypatch.setenv(kernel_mode.ENV, "fast")
    err = io.StringIO()
    with redirect_stderr(err):
        assert cli.main(["plan", "paper_like", "--case", "c1"]) == 2
    text = err.getvalue().strip()
    assert text.count("\n") == 0 and "APF_MUJOCO_KERNELS='fast'" in text, text
    assert "auto, compiled, interpreted" in text


def test_the_planner_marks_the_cache_ready_once_every_kernel_is_loaded(tmp_path, monkeypatch):
    import apf_mujoco.planning.planners as planners

    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(planners, "_marked", set())
    assert not kernel_mode.kernels_ready()
    warm_up(sensed=True)
    assert kernel_mode.kernels_ready(sensed=False) and kernel_mode.kernels_ready()
    assert sorted(tmp_path.iterdir()) == sorted(
        [kernel_mode._file("ready"), kernel_mode._file("ready-plans")]
    )


def test_a_plan_command_switches_once_the_plans_kernels_are_compiled(cold_cache, monkeypatch):
    """The background compile marks the plans' kernels first: a ``plan``
    command switches then, a ``run`` (sensed worlds too) once all are there."""
    monkeypatch.setattr(kernel_mode.subprocess, "Popen", _FakeCompile)
    monkeypatch.setattr(kernel_mode, "CHECK_EVERY_S", 0.0)
    loaded = []  # what the planner's loader is asked for after the switch
    monkeypatch.setattr(kernel_mode._State, "on_switch", [loaded.append])
    for sensed in (False, True):
        kernel_mode._file("ready-plans").unlink(missing_ok=True)
        kernel_mode._file("compiling").unlink(missing_ok=True)
        with redirect_stderr(io.StringIO()):
            assert (
                kernel_mode.choose_kernels(allow_interpreted=True, sensed=sensed) == "interpreted"
            )
        kernel_mode.mark_ready(sensed=False)
        assert kernel_mode.switch_when_ready() is not sensed
        assert kernel_mode.mode() == ("interpreted" if sensed else "compiled")
        kernel_mode.use_compiled()
        kernel_mode._State.background = False
    assert loaded == [False]  # a plan command loads no sensed-world kernel


def test_the_background_compile_gives_up_its_lock_and_records_a_failure(cold_cache, monkeypatch):
    import apf_mujoco.planning.compile_kernels as compile_kernels

    lock = kernel_mode._file("compiling")
    lock.write_text(f"{os.getpid()}\n")

    def broken(sensed: bool) -> None:
        raise RuntimeError("LLVM ran out of memory")

    monkeypatch.setattr(compile_kernels, "warm_up", broken)
    with pytest.raises(RuntimeError):
        compile_kernels.main([str(lock)])
    assert not lock.exists()
    assert kernel_mode._file("failed").read_text() == "RuntimeError: LLVM ran out of memory\n"
    # the next command compiles in the foreground, where the failure shows
    assert kernel_mode.choose_kernels(allow_interpreted=True) == "compiled"
    kernel_mode.mark_ready()  # a later compile that works clears the record
    assert not kernel_mode._file("failed").exists()
