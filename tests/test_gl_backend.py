"""The OpenGL backend is chosen when the first renderer is made, never on import:
importing the package, the env and the CLI leaves ``MUJOCO_GL`` and
``PYOPENGL_PLATFORM`` unset (RL training with PyTorch loads no GL library), a render
still works afterwards, and a user's ``MUJOCO_GL`` is respected.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from apf_mujoco.sim.render.gl_backend import choose_backend

_GL_VARS = ("MUJOCO_GL", "PYOPENGL_PLATFORM")

_PROBE = """
import json, os, sys
VARS = ("MUJOCO_GL", "PYOPENGL_PLATFORM")
seen = {}
def note(what):
    seen[what] = {k: os.environ.get(k) for k in VARS}
import apf_mujoco, apf_mujoco.sim, apf_mujoco.cli
note("import apf_mujoco, apf_mujoco.sim, apf_mujoco.cli")
rl = "--rl" in sys.argv
if rl:
    import gymnasium
    import apf_mujoco.envs
    note("import apf_mujoco.envs")
    env = gymnasium.make("apf_mujoco/OmniNav-v0", case="c3", render_mode="rgb_array",
                         width=160, height=120)
    env.reset(seed=0)
    env.step(env.action_space.sample())
    note("make, reset, step")
    import apf_mujoco.sim.render, apf_mujoco.sim.episode, apf_mujoco.sim.scene
    note("import apf_mujoco.sim.render, .episode, .scene")
    loaded = [m for m in ("OpenGL", "mujoco.egl", "mujoco.osmesa") if m in sys.modules]
    frame = env.render()
    backend = env.unwrapped._renderer.gl_backend
else:
    from apf_mujoco.planning.scenario import load_scenario
    from apf_mujoco.sim.render import EpisodeRenderer
    from apf_mujoco.sim.scene import build_scene
    scn = load_scenario("paper_like")
    loaded = [m for m in ("OpenGL", "mujoco.egl", "mujoco.osmesa") if m in sys.modules]
    with EpisodeRenderer(build_scene(scn, scn.cases[0]), width=160, height=120) as r:
        frame = r.render()
        backend = r.gl_backend
print(json.dumps({"seen": seen, "gl_loaded_before_render": loaded, "backend": backend,
                  "frame_std": float(frame.std())}))
"""


def _child(code: str, args, env: dict[str, str], cwd=None) -> subprocess.CompletedProcess:
    """``python -c code args`` in a fresh process with ``env``."""
    return subprocess.run(
        [sys.executable, "-c", code, *args],
        capture_output=True,
        text=True,
        env=env,
        cwd=cwd,
        timeout=600,
        check=False,
    )


def _run(extra_env: dict[str, str], *args: str) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in (*_GL_VARS, "DISPLAY")}
    env.pop("WAYLAND_DISPLAY", None)
    env.update(extra_env)
    out = _child(_PROBE, args, env)
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="headless Linux")
def test_imports_make_reset_step_set_no_gl_backend_and_a_render_still_works():
    pytest.importorskip("gymnasium")
    got = _run({}, "--rl")
    for what, values in got["seen"].items():
        assert values == {"MUJOCO_GL": None, "PYOPENGL_PLATFORM": None}, what
    assert got["gl_loaded_before_render"] == []  # no GL library until the first frame
    assert got["backend"] in ("egl", "osmesa")
    assert got["frame_std"] > 10.0  # a real picture


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="headless Linux")
def test_a_users_mujoco_gl_is_respected():
    got = _run({"MUJOCO_GL": "osmesa"})
    assert got["backend"] == "osmesa" and got["frame_std"] > 10.0
    assert got["seen"]["import apf_mujoco, apf_mujoco.sim, apf_mujoco.cli"] == {
        "MUJOCO_GL": "osmesa",
        "PYOPENGL_PLATFORM": None,
    }


def test_the_choice_of_backend():
    headless: dict[str, str] = {}
    # the user's MUJOCO_GL, as it is
    assert choose_backend({"MUJOCO_GL": "OSMesa"}, "linux") == "osmesa"
    assert choose_backend({"MUJOCO_GL": "glfw"}, "linux") == "glfw"
    # PYOPENGL_PLATFORM fixed to a headless platform (by the user, or an earlier renderer)
    assert choose_backend({"PYOPENGL_PLATFORM": "osmesa"}, "linux") == "osmesa"
    assert choose_backend({"PYOPENGL_PLATFORM": "egl"}, "linux") == "egl"
    # a display, or another OS: MuJoCo's own default
    assert choose_backend({"DISPLAY": ":0"}, "linux") == "default"
    assert choose_backend(headless, "darwin") == "default"
    # headless Linux: EGL where a child process renders with it, else OSMesa
    assert choose_backend(headless, "linux") in ("egl", "osmesa")


def test_nothing_in_the_package_sets_a_gl_variable():
    from pathlib import Path

    import apf_mujoco

    root = Path(apf_mujoco.__file__).parent
    for path in root.rglob("*.py"):
        text = path.read_text(encoding="utf-8")
        for var in _GL_VARS:
            for pattern in (f'environ["{var}"] =', f"environ['{var}'] =", f'setdefault("{var}"'):
                assert pattern not in text, f"{path.relative_to(root)} sets {var}"


def test_a_mujoco_gl_that_mujoco_refuses_is_named_not_a_traceback(tmp_path):
    from apf_mujoco.sim import mujoco_gl_problem

    assert mujoco_gl_problem({}, "Linux") is None
    assert mujoco_gl_problem({"MUJOCO_GL": " EGL "}, "Linux") is None
    assert mujoco_gl_problem({"MUJOCO_GL": "disable"}, "Linux") is None
    assert "MUJOCO_GL='bogus'" in mujoco_gl_problem({"MUJOCO_GL": "bogus"}, "Linux")
    assert mujoco_gl_problem({"MUJOCO_GL": "egl"}, "Darwin") is not None  # Linux only
    # import mujoco raises RuntimeError on it: run (video or not), sweep --mode run and
    # reproduce load MuJoCo, so they name it first (a fresh process: mujoco not loaded)
    env = {k: v for k, v in os.environ.items() if k not in _GL_VARS}
    env["MUJOCO_GL"] = "bogus"
    main = "from apf_mujoco.cli import main; raise SystemExit(main())"
    for args in (
        ["run", "paper_like", "--case", "c1", "--no-progress"],
        ["sweep", "--mode", "run", "--scenarios", "traps", "--out", "x.jsonl", "--jobs", "1"],
    ):
        out = _child(main, args, env, cwd=tmp_path)
        assert out.returncode == 2, out.stderr[-2000:]
        lines = out.stderr.strip().splitlines()
        assert len(lines) == 1 and "MUJOCO_GL='bogus'" in lines[0], out.stderr[-2000:]
