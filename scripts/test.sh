#!/usr/bin/env bash
# The whole test run (the README's one test command; .ci/run calls it):
#
#   1. scripts/setup.sh: .venv with the package (editable) and its [dev] extras
#   2. ruff check, ruff format --check
#   3. pytest in .venv
#   4. pytest again in .venv-np2, less the tests marked single_env (processes,
#      signals, files, parsing: tests/conftest.py): Python 3.12 (else 3.13)
#      with numpy 2 (extremitypathfinder 2.8 needs numpy >= 2.3 there; 2.7 pins numpy < 2
#      on Python < 3.12). Without such a Python: the default one with the newest
#      numpy its [dev] extras allow, and skipped when that is .venv's numpy.
#   5. the wheel: built from a copy of the sources, installed with [video] into a
#      fresh environment outside the repository, then from an empty folder
#      `apf-mujoco run paper_like --case c1 --json r.json --video c1.mp4`.
#
# .venv-np2 (with its compiled kernels warmed up) and the wheel's environment
# are installed, and the wheel's runs (step 5) made, in the background while
# step 3 runs; the pytest runs themselves go one after the other.
#
# Arguments go to both pytest runs. APF_TEST_QUICK=1 stops after step 3;
# APF_NP2_PYTHON=/path/to/python3.12 picks the interpreter of step 4.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)

export MUJOCO_GL="${MUJOCO_GL:-osmesa}"
export PYOPENGL_PLATFORM="${PYOPENGL_PLATFORM:-osmesa}"
quick=${APF_TEST_QUICK:-0}
timings=()
stage_start=$SECONDS
stage_done() {
  timings+=("$(printf '%-28s %4ds' "$1" $((SECONDS - stage_start)))")
  stage_start=$SECONDS
}
report_timings() {
  echo "test: stage timings"
  local t
  for t in "${timings[@]}"; do echo "test:   $t"; done
}

# run_pytest PYTHON ARGS...: pytest, where collecting no test (exit 5) fails too.
run_pytest() {
  local py=$1 rc=0
  shift
  "$py" -m pytest "$@" || rc=$?
  if [ "$rc" -eq 5 ]; then
    echo "test: pytest ran no test ($py)" >&2
    exit 1
  fi
  [ "$rc" -eq 0 ] || exit "$rc"
}

versions() { # versions PYTHON: one line of what this environment resolved
  "$1" - <<'EOF'
import importlib.metadata as md
import sys

def v(name):
    try:
        return md.version(name)
    except md.PackageNotFoundError:
        return "-"

names = ("numpy", "numba", "mujoco", "shapely", "extremitypathfinder", "ompl", "scipy")
print(f"Python {sys.version.split()[0]}: " + ", ".join(f"{n} {v(n)}" for n in names))
EOF
}

# The interpreter for the numpy-2 environment: Python 3.12 (else 3.13) that can
# make a virtual environment; pyenv's shims only answer with PYENV_VERSION set,
# so its installed versions are looked at directly too.
find_np2_python() {
  local c v cands=()
  if [ -n "${APF_NP2_PYTHON:-}" ]; then cands+=("$APF_NP2_PYTHON"); fi
  for v in 3.12 3.13; do
    while IFS= read -r c; do cands+=("$c"); done < <(type -ap "python$v" 2>/dev/null || true)
    if command -v pyenv >/dev/null 2>&1; then
      for c in "$(pyenv root)/versions/$v".*/bin/"python$v"; do
        if [ -x "$c" ]; then cands+=("$c"); fi
      done
    fi
  done
  for c in ${cands[@]+"${cands[@]}"}; do
    if "$c" -c 'import ensurepip, sys, venv; sys.exit(sys.version_info < (3, 12))' \
      >/dev/null 2>&1; then
      echo "$c"
      return 0
    fi
  done
  return 1
}

# bg_time STAGE T0: a timing line of the background preparation.
bg_time() { printf '%-28s %4ds   (background)\n' "$1" $((SECONDS - $2)) >>"$tmp/bg.times"; }

# prepare: what steps 4 and 5 install, run in the background beside step 3
# (installing is mostly waiting for the disk and the network; the warm-up and
# the wheel's runs use the core that step 3 leaves free).
prepare() {
  local np2_py t0=$SECONDS extra=() whl
  if np2_py=$(find_np2_python); then
    extra=(APF_PIP_EXTRA='numpy>=2')
  else
    np2_py=${PYTHON:-python3}
    echo "test: no Python >= 3.12 found (APF_NP2_PYTHON sets one): .venv-np2 gets" \
      "the newest numpy that $np2_py allows with [dev]"
  fi
  env APF_VENV=.venv-np2 PYTHON="$np2_py" ${extra[@]+"${extra[@]}"} bash scripts/setup.sh
  bg_time "setup (.venv-np2)" "$t0"
  t0=$SECONDS
  warm_kernels "$root/.venv-np2/bin/apf-mujoco"
  bg_time "kernel warm-up (.venv-np2)" "$t0"

  # The wheel, from a copy of the sources: building in the tree would leave
  # build/, whose stale files would end up in later wheels.
  t0=$SECONDS
  mkdir "$tmp/src" "$tmp/dist"
  cp -R pyproject.toml README.md apf_mujoco models "$tmp/src/"
  find "$tmp/src" -name __pycache__ -prune -exec rm -rf {} +
  .venv/bin/python -m pip wheel -q --disable-pip-version-check --no-deps -w "$tmp/dist" "$tmp/src"
  whl=$(ls "$tmp"/dist/apf_mujoco-*.whl)
  echo "test: built $(basename "$whl")"
  "${PYTHON:-python3}" -m venv "$tmp/venv"
  "$tmp/venv/bin/python" -m pip install -q --disable-pip-version-check "${whl}[video]"
  bg_time "wheel build + install" "$t0"
  t0=$SECONDS
  wheel_runs
  bg_time "wheel runs (json + video)" "$t0"
}

# warm_kernels APF_MUJOCO: plan and drive a few packaged cases once, so that the
# compiled kernels (numba's cache, one per Python version) are there when that
# environment's pytest run starts: done beside step 3, on the other core. Only a
# warm-up: what fails here is left to the tests to find.
warm_kernels() {
  local cli=$1 d
  d=$(mktemp -d "$tmp/warm.XXXXXX")
  (
    cd "$d"
    export APF_MUJOCO_KERNELS=compiled # compile here, not in the background
    "$cli" plan paper_like || true
    "$cli" plan traps || true
    "$cli" run sensed_rules --case rule-a || true
    "$cli" run dynamic --case partial || true
  ) >/dev/null 2>&1 || true
}

# numpy2_tests ARGS...: step 4.
numpy2_tests() {
  local np_main np_second
  echo "test: .venv-np2: $(versions .venv-np2/bin/python)"
  np_main=$(.venv/bin/python -c 'import numpy; print(numpy.__version__)')
  np_second=$(.venv-np2/bin/python -c 'import numpy; print(numpy.__version__)')
  if [ "$np_main" = "$np_second" ]; then
    echo "test: SKIPPED the second pytest run: numpy $np_second is .venv's too"
  else
    # The tests marked single_env (processes, signals, files, parsing: see
    # tests/conftest.py) ran in step 3 and are not run again here.
    run_pytest .venv-np2/bin/python -p no:cacheprovider -m "not single_env" "$@"
  fi
}

# wheel_runs: step 5 in the environment that prepare installed the wheel into.
wheel_runs() {
  local venv=$tmp/venv
  echo "test: wheel venv: $(versions "$venv/bin/python")"
  mkdir "$tmp/work"
  cd "$tmp/work"
  "$venv/bin/python" - <<'EOF'
# the core install: robot model from the wheel, bench modules import without extras
import sys
from pathlib import Path

from apf_mujoco.sim.scene import DEFAULT_ROBOT_XML

assert DEFAULT_ROBOT_XML.is_file() and "site-packages" in DEFAULT_ROBOT_XML.parts, DEFAULT_ROBOT_XML
import apf_mujoco.bench.peers as peers
import apf_mujoco.bench.shortest_path  # noqa: F401

assert not peers.ompl_available()
assert "scipy" not in sys.modules, "the core imported scipy"
print(f"test: wheel: robot model {Path(*DEFAULT_ROBOT_XML.parts[-3:])} found, bench imports")
EOF
  # One run writes both. A fresh install's first run does not wait for the
  # compiler: it runs the kernels' Python source while they compile in the
  # background (apf_mujoco.planning.kernel_mode); the second run, once they are
  # cached, runs them compiled and must drive the same path.
  export NUMBA_CACHE_DIR=$tmp/wheel-kernels # fresh whatever ran before on this machine
  "$venv/bin/apf-mujoco" run paper_like --case c1 --json r.json --video c1.mp4 \
    --width 320 --height 240 --fps 10 2>first.err
  cat first.err
  grep -q "compiling them in the background" first.err
  "$venv/bin/python" - <<'EOF'
import time

from apf_mujoco.planning import kernel_mode

t0 = time.monotonic()
while not kernel_mode.kernels_ready():  # generous: CI machines can be busy
    assert time.monotonic() - t0 < 1800, "the background compile did not finish in 30 min"
    failed = kernel_mode._file("failed")
    assert not failed.is_file(), failed.read_text()
    time.sleep(2)
print(f"test: wheel: background compile done, {time.monotonic() - t0:.0f} s after the first run")
EOF
  "$venv/bin/apf-mujoco" run paper_like --case c1 --json r2.json
  "$venv/bin/python" - <<'EOF'
import json

rows, again = json.load(open("r.json")), json.load(open("r2.json"))
assert rows and all(r.get("success") is True for r in rows), rows
assert [r["kernels"] for r in rows] == ["interpreted"], [r["kernels"] for r in rows]
assert [r["kernels"] for r in again] == ["compiled"], [r["kernels"] for r in again]
assert [r["path"] for r in rows] == [r["path"] for r in again], "another path compiled"
print(f"test: wheel: r.json: {len(rows)} run(s), success; interpreted, then compiled: same path")
EOF
  "$venv/bin/python" - <<'EOF'
import os

import imageio.v2 as imageio

size = os.path.getsize("c1.mp4")
assert size > 0, "empty video"
reader = imageio.get_reader("c1.mp4")
frames = sum(1 for _ in reader)
shape = reader.get_data(0).shape
assert frames > 1 and shape[0] > 0 and shape[1] > 0, (frames, shape)
print(f"test: wheel: c1.mp4: {size} bytes, {frames} frames of {shape[1]}x{shape[0]}")
EOF
  cd "$root"
}

# ----------------------------------------------------------------- 1-2
bash scripts/setup.sh
stage_done "setup (.venv)"
.venv/bin/ruff check .
.venv/bin/ruff format --check .
stage_done "ruff"

tmp=$(mktemp -d "${TMPDIR:-/tmp}/apf-test.XXXXXX")
bg_pid=
cleanup() {
  if [ -n "$bg_pid" ]; then kill -- -"$bg_pid" 2>/dev/null || true; fi
  rm -rf "$tmp"
}
trap cleanup EXIT

if [ "$quick" != 1 ]; then
  echo "test: installing .venv-np2 and the wheel in the background (log shown after pytest)"
  set -m # its own process group, so that cleanup can stop all of it
  prepare </dev/null >"$tmp/bg.log" 2>&1 &
  bg_pid=$!
  set +m
fi

# ----------------------------------------------------------------- 3
echo "test: .venv: $(versions .venv/bin/python)"
run_pytest .venv/bin/python "$@"
stage_done "pytest (.venv)"

if [ "$quick" = 1 ]; then
  echo "test: APF_TEST_QUICK=1: skipped the numpy-2 environment and the wheel check"
  report_timings
  exit 0
fi

bg_rc=0
wait "$bg_pid" || bg_rc=$?
bg_pid=
echo "test: ---- background: .venv-np2 and the wheel ----"
cat "$tmp/bg.log"
echo "test: ---- end of background ----"
while IFS= read -r t; do timings+=("$t"); done <"$tmp/bg.times" || true
stage_done "waiting for the background"
if [ "$bg_rc" -ne 0 ]; then
  echo "test: the background stage (.venv-np2, the wheel and its runs) failed (exit $bg_rc)" >&2
  exit "$bg_rc"
fi

# ----------------------------------------------------------------- 4
numpy2_tests "$@"
stage_done "pytest (.venv-np2)"

# ----------------------------------------------------------------- 5
# (the wheel's runs ran in the background, beside step 3: their lines are above)
report_timings
echo "test: all stages passed"
