"""Fuzzing the scenario loader: any input either loads into a valid Scenario or
raises one ScenarioError whose message is one line naming the source -- never
another exception, a hang or unbounded memory.

* Hypothesis mutates the packaged examples (byte flips, truncation, inserted
  aliases, huge numbers, NUL and control bytes, deep nesting, ...), feeds random
  bytes, and builds random or mutated Python structures for
  :func:`scenario_from_dict`. Each input runs under an alarm of
  ``SECONDS_PER_INPUT`` and an address-space limit of ``MEMORY_PER_INPUT``
  above what the process already uses.
* A fixed corpus of the inputs that once hung, ate gigabytes or escaped as
  tracebacks runs through ``apf-mujoco plan`` in a subprocess with
  ``RLIMIT_AS`` = ``CORPUS_MEMORY`` and a ``CORPUS_TIMEOUT``: exit 2, one
  ``error:`` line naming the file and the field.
"""

from __future__ import annotations

import copy
import dataclasses
import itertools
import json
import math
import os
import re
import resource
import signal
import subprocess
import sys
import unicodedata
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest
import yaml
from conftest import EXAMPLE_DIR
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from apf_mujoco.planning.mechanisms import MECHANISMS
from apf_mujoco.planning.scenario import (
    MAX_CASES,
    MAX_MOVING_OBSTACLES,
    MAX_NAME_LENGTH,
    MAX_OBSTACLES,
    MAX_PATH_POINTS,
    MAX_RAYS,
    MAX_WORLD_SIDE,
    Scenario,
    ScenarioError,
    load_scenario,
    scenario_from_dict,
)

SECONDS_PER_INPUT = 5.0
MEMORY_PER_INPUT = 1 << 30  # bytes of address space
CORPUS_MEMORY = 1 << 30
CORPUS_TIMEOUT = 90.0  # s: a hang guard, not a speed target (the inputs once took 118 s and 271 s;
# the 15 MB ones take 15-30 s here, most of it parsing the file twice)

FUZZ = settings(
    max_examples=150,
    deadline=None,  # bounded by the alarm instead
    database=None,  # nothing written into the repository
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)


# ------------------------------------------------------------------- the per-input bound


class InputTooSlowError(Exception):
    """An input ran longer than SECONDS_PER_INPUT (a hang)."""


def _on_alarm(signum: int, frame: object) -> None:
    raise InputTooSlowError(f"one input ran longer than {SECONDS_PER_INPUT} s")


def _address_space() -> int | None:
    try:
        with open("/proc/self/status", encoding="ascii") as status:
            for line in status:
                if line.startswith("VmSize:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return None


@contextmanager
def bounded() -> Iterator[None]:
    """Run the body under an alarm and an address-space limit (restored afterwards)."""
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    used = _address_space()
    if used is not None:
        limit = used + MEMORY_PER_INPUT
        if hard != resource.RLIM_INFINITY:
            limit = min(limit, hard)
        resource.setrlimit(resource.RLIMIT_AS, (limit, hard))
    previous = signal.signal(signal.SIGALRM, _on_alarm)
    signal.setitimer(signal.ITIMER_REAL, SECONDS_PER_INPUT)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))


def _numbers(value: object) -> Iterator[float]:
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        yield value
    elif isinstance(value, (tuple, list, frozenset)):
        for item in value:
            yield from _numbers(item)
    elif dataclasses.is_dataclass(value) and not isinstance(value, type):
        for f in dataclasses.fields(value):
            yield from _numbers(getattr(value, f.name))


def check_valid(scn: Scenario) -> None:
    """What a loaded scenario promises (SCENARIO.md plus our limits)."""
    assert isinstance(scn, Scenario)
    assert all(math.isfinite(v) for v in _numbers(scn))
    w, h = scn.world_size
    assert 0 < w <= MAX_WORLD_SIDE and 0 < h <= MAX_WORLD_SIDE
    assert 1 <= len(scn.cases) <= MAX_CASES
    assert len(scn.obstacles) <= MAX_OBSTACLES
    assert len(scn.moving_obstacles) <= MAX_MOVING_OBSTACLES
    assert 4 <= scn.sensing.rays <= MAX_RAYS
    for name in (scn.name, *(c.name for c in scn.cases)):
        assert 0 < len(name) <= MAX_NAME_LENGTH and name.strip()
        assert not any(unicodedata.category(ch) in ("Cc", "Cs", "Zl", "Zp") for ch in name)
        assert len(name.splitlines()) == 1
        name.encode("utf-8")  # writable: no unpaired surrogates
    r = scn.robot.radius
    for case in scn.cases:
        for x, y in (case.start, case.goal):
            assert r - 1e-9 <= x <= w - r + 1e-9 and r - 1e-9 <= y <= h - r + 1e-9
        if case.target_motion is not None:
            assert len(case.target_motion.path) <= MAX_PATH_POINTS


def check_outcome(load: Callable[[], Scenario], source: str) -> str:
    """``load()`` gives a valid Scenario or one ScenarioError naming ``source``."""
    with bounded():
        try:
            scn = load()
        except ScenarioError as err:
            error: ScenarioError | None = err
        else:
            error = None
    if error is None:
        check_valid(scn)
        return "loaded"
    message = str(error)
    assert error.source == source
    shown = source if source.isprintable() else repr(source)  # a name with a newline, say
    assert message.startswith(f"{shown}: "), message
    assert len(message.splitlines()) == 1, message
    assert len(message) < 1000, message
    assert message == f"{shown}: {error.field}: {error.problem}" or not error.field
    return "rejected"


# ----------------------------------------------------------------------------- seeds

SEED_FILES = sorted(EXAMPLE_DIR.glob("*.yaml"))
SEED_TEXTS = [p.read_bytes() for p in SEED_FILES]
SEED_DOCS = [yaml.safe_load(t) for t in SEED_TEXTS]
# every key of the format, in one small valid document
FULL: dict[str, Any] = {
    "format": 1,
    "name": "full",
    "world": {"size": [10.0, 10.0]},
    "robot": {"radius": 0.2, "max_speed": 1.0},
    "params": {"k": 0.3, "d": 3.0, "eta": 2.0, "rho0": 0.5, "d_ob": 0.4, "step": 0.1},
    "tuning": {"avoid_radius": 0.3, "stall_steps": 60, "without": ["force_test"]},
    "sensing": {"range": 3.0, "rays": 72},
    "obstacles": [
        {"type": "box", "center": [5.0, 5.0], "size": [2.0, 1.0], "yaw": 0.3},
        {"type": "cylinder", "center": [2.0, 8.0], "radius": 0.5},
    ],
    "moving_obstacles": [
        {"type": "cylinder", "radius": 0.3, "path": [[1, 3], [9, 3]], "speed": 0.5, "loop": True},
        {"type": "box", "size": [0.5, 0.5], "path": [[8, 2], [8, 8]], "speed": 1},
    ],
    "cases": [
        {
            "name": "a",
            "start": [1.0, 1.0],
            "goal": [9.0, 9.0],
            "knowledge": "partial",
            "target_motion": {"path": [[9.0, 9.0], [9.0, 1.0]], "speed": 0.1},
            "time_limit": 60.0,
        },
        {"name": "b", "start": [1.0, 9.0], "goal": [9.0, 1.0]},
    ],
}
SEED_DOCS.append(FULL)
SEED_BYTES = [(t, ".yaml") for t in SEED_TEXTS]
SEED_BYTES += [(json.dumps(d, indent=1).encode(), ".json") for d in SEED_DOCS]
SEED_BYTES.append((yaml.safe_dump(FULL).encode(), ".yaml"))

SNIPPETS = [
    "&a ", "*a", "*b", "&a [x, x, x, x, x, x, x, x]", "&b [*a, *a, *a, *a, *a, *a, *a, *a]",
    "[*b, *b, *b, *b, *b, *b, *b, *b]", "<<: *a\n", "&a [*a]", "\x00", "\x1b", "\x07", "\x85",
    "\u2028", "\ufeff", "\t", "\r", "\n", "\n  ", "- ", ": ", "? ", "{", "}", "[", "]", ",",
    "'", '"', '"\\0"', '"\\x1b\\n"', '"\\ud800"', "#", "!!python/object:os.system ",
    "!!binary ", "!!set ", "!!omap ", "!!timestamp ", "!!float ", "!!int ", "!!str ",
    "!foo ", "%YAML 1.1\n", "---\n", "...\n", "~", "null", "yes", ".nan", "-.inf",
    "1e999", "-1e-400", "1.0e+7", "1.0e-7", "1000000000", "9" * 400, "9" * 5000,
    "0x" + "f" * 300, "1:2:3", "2001-12-14", "[" * 60, "{a: " * 60, "junk: 1\n",
    "name: x\n", "rays: 1000000000", "step: 1.0e-7", "size: [1.0e+7, 1.0e+7]",
    "\"format\": 1, ", "{\"a\": 1}", "\\u0000",
]  # fmt: skip
NUMBERS = [
    "0", "-0.0", "-1", "1e-300", "1e300", "1.0e+7", "1.0e-7", "1000000000", "9" * 30,
    "9" * 5000, ".nan", ".inf", "NaN", "Infinity", "true", "null", "'3'", "1_0", "0o17",
]  # fmt: skip
NUMBER = re.compile(rb"-?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?")


@st.composite
def mutated_files(draw: st.DrawFn) -> tuple[bytes, str]:
    """A packaged example (YAML or as JSON), mutated a few times."""
    seed, suffix = draw(st.sampled_from(SEED_BYTES))
    data = bytearray(seed)
    for _ in range(draw(st.integers(1, 5))):
        op = draw(
            st.sampled_from(["flip", "cut", "insert", "insert", "delete", "repeat", "number"])
        )
        i = draw(st.integers(0, len(data)))
        if op == "flip" and data:
            data[min(i, len(data) - 1)] = draw(st.integers(0, 255))
        elif op == "cut":
            del data[i:]
        elif op == "insert":
            data[i:i] = draw(st.sampled_from(SNIPPETS)).encode("utf-8", "surrogatepass")
        elif op == "delete":
            del data[i : draw(st.integers(i, min(len(data), i + 40)))]
        elif op == "repeat":
            piece = data[i : draw(st.integers(i, min(len(data), i + 30)))]
            data[i:i] = piece * draw(st.integers(2, 200))
        elif op == "number":
            found = list(NUMBER.finditer(data))
            if found:
                m = draw(st.sampled_from(found))
                data[m.start() : m.end()] = draw(st.sampled_from(NUMBERS)).encode()
    if draw(st.booleans()):
        suffix = draw(st.sampled_from([".yaml", ".json", ".yml", ""]))
    return bytes(data), suffix


@pytest.fixture(scope="module")
def fuzz_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


def _load_bytes(directory: Path, data: bytes, suffix: str) -> str:
    path = directory / f"fuzz_input{suffix}"
    path.write_bytes(data)
    return check_outcome(lambda: load_scenario(path), str(path))


@FUZZ
@given(mutated_files())
def test_mutated_example_files(fuzz_dir: Path, file: tuple[bytes, str]) -> None:
    event(_load_bytes(fuzz_dir, *file))


@settings(FUZZ, max_examples=100)
@given(
    st.one_of(
        st.binary(max_size=400),
        st.text(max_size=300).map(lambda t: t.encode("utf-8", "surrogatepass")),
    ),
    st.sampled_from([".yaml", ".json"]),
)
def test_random_bytes(fuzz_dir: Path, data: bytes, suffix: str) -> None:
    event(_load_bytes(fuzz_dir, data, suffix))


# ----------------------------------------------------------- structures for from_dict

WORDS = [
    "format", "name", "world", "size", "cases", "robot", "radius", "max_speed", "params",
    "tuning", "sensing", "range", "rays", "obstacles", "moving_obstacles", "type", "box",
    "cylinder", "center", "yaw", "path", "speed", "loop", "start", "goal", "knowledge",
    "known", "partial", "unknown", "target_motion", "time_limit", "without", "step", "k",
    "stall_steps", "contour_max_steps", "budget_perimeters", *MECHANISMS,
    "", " ", "a\x00b", "c\nd", "\u2028", "\ud800", "x" * 300,
]  # fmt: skip
# (Hypothesis prints examples: beyond 4300 digits Python refuses to; the limit tests go further)
HUGE_INTS = [10**400, -(10**4000), 2**63, 2**1024, 3600, 3601, 10**9]
LEAVES = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-5, 100),
    st.integers(),
    st.sampled_from(HUGE_INTS),
    st.floats(),
    st.sampled_from([1e-7, 1e7, 1e300, -1e300, 0.2, 9.0, 10_000.0, 10_000.5]),
    st.text(max_size=12),
    st.sampled_from(WORDS),
    st.binary(max_size=4),
)
KEYS = st.one_of(st.sampled_from(WORDS), st.text(max_size=6), st.integers(), st.none())
VALUES = st.recursive(
    LEAVES,
    lambda inner: st.one_of(
        st.lists(inner, max_size=6),
        st.dictionaries(KEYS, inner, max_size=6),
        st.tuples(inner, inner),
        st.frozensets(st.integers(0, 9) | st.text(max_size=3), max_size=3),
    ),
    max_leaves=30,
)


def _slots(root: object) -> list[tuple[Any, Any]]:
    """Every (container, key) position of the lists and dicts in ``root``, each once."""
    slots: list[tuple[Any, Any]] = []
    seen: set[int] = set()
    todo = [root]
    while todo:
        node = todo.pop()
        if id(node) in seen or not isinstance(node, (dict, list)):
            continue
        seen.add(id(node))
        keys = list(node) if isinstance(node, dict) else list(range(len(node)))
        for key in keys:
            slots.append((node, key))
            todo.append(node[key])
    return slots


def _shared_bomb(levels: int) -> list[Any]:
    value: list[Any] = [1.0] * 9
    for _ in range(levels):
        value = [value] * 9
    return value


@st.composite
def mutated_documents(draw: st.DrawFn) -> object:
    """A valid document with a few positions replaced, removed, added or aliased."""
    doc = copy.deepcopy(draw(st.sampled_from(SEED_DOCS)))
    for _ in range(draw(st.integers(1, 4))):
        slots = _slots(doc)
        if not slots:
            break
        node, key = draw(st.sampled_from(slots))
        op = draw(st.sampled_from(["replace", "replace", "delete", "add", "alias", "repeat"]))
        if op == "replace":
            node[key] = draw(VALUES)
        elif op == "delete":
            del node[key]
        elif op == "add" and isinstance(node, dict):
            node[draw(KEYS)] = draw(VALUES)
        elif op == "alias":  # shared structure, as YAML aliases build it
            node[key] = draw(st.sampled_from([doc, node, _shared_bomb(30), [node[key]] * 9]))
        elif op == "repeat" and isinstance(node, list) and node:
            node.extend([node[-1]] * draw(st.sampled_from([10, 1000, 20_000])))
    return doc


@FUZZ
@given(VALUES)
def test_random_structures(data: object) -> None:
    event(check_outcome(lambda: scenario_from_dict(data, "<fuzz>"), "<fuzz>"))


@settings(FUZZ, max_examples=300)
@given(mutated_documents())
def test_mutated_documents(data: object) -> None:
    event(check_outcome(lambda: scenario_from_dict(data, "<fuzz>"), "<fuzz>"))


def test_the_seeds_themselves_load() -> None:
    for doc in SEED_DOCS:
        assert check_outcome(lambda d=doc: scenario_from_dict(d, "<seed>"), "<seed>") == "loaded"


# ------------------------------------------------------------------ the nasty corpus

_WORKER = r"""
import contextlib, io, json, resource, sys, time
resource.setrlimit(resource.RLIMIT_AS, (int(sys.argv[2]), resource.RLIM_INFINITY))
from apf_mujoco.cli import main
from apf_mujoco.planning.scenario import ScenarioError, load_scenario
out = {}
t0 = time.perf_counter()
try:
    load_scenario(sys.argv[1])
    out["loaded"] = True
except ScenarioError as err:
    out.update(loaded=False, field=err.field, problem=err.problem, message=str(err))
out["seconds"] = time.perf_counter() - t0
err_text = io.StringIO()
with contextlib.redirect_stderr(err_text), contextlib.redirect_stdout(io.StringIO()):
    out["exit"] = main(["plan", sys.argv[1]])
out["stderr"] = err_text.getvalue()
out["max_rss_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps(out))
"""

_OK_CASE = "cases: [{name: c, start: [1, 1], goal: [9, 9]}]\n"


def _alias_bomb() -> str:
    """A ~490-byte file whose name is a 10-level nested alias list (9**10 leaves)."""
    levels = ["&a [x, x, x, x, x, x, x, x, x]"]
    letters = "abcdefghij"
    for prev, cur in itertools.pairwise(letters):
        levels.append(f"&{cur} [" + ", ".join([f"*{prev}"] * 9) + "]")
    return "format: 1\nname: [" + ", ".join(levels) + "]\nworld: {size: [10, 10]}\n" + _OK_CASE


def _world(extra: str = "", size: str = "10, 10", name: str = "n") -> str:
    return f"format: 1\nname: {name}\nworld: {{size: [{size}]}}\n{extra}{_OK_CASE}"


def _big_list(key: str, megabytes: int) -> bytes:
    return f"format: 1\n{key}: [".encode() + b"1, " * (megabytes * 2**20 // 3) + b"1]\n"


def _many_lists() -> bytes:
    inner = b"[" + b"1, " * 9_999 + b"1]"
    return b"format: 1\nobstacles: [" + b", ".join([inner] * 500) + b"]\n"


def _json_list(key: str, megabytes: int) -> bytes:
    return f'{{"format": 1, "{key}": ['.encode() + b"1," * (megabytes * 2**19) + b"1]}"


_MOVER_ON_GOAL = (
    "moving_obstacles: [{type: cylinder, radius: 0.5, path: [[9, 9], [5, 5]], speed: 1}]\n"
)
# libyaml stops at its own depth of 1000, reading ahead of the events; PyYAML does not
_DEEPEST = (
    ("", "maximum nesting depth") if yaml.__with_libyaml__ else ("name" + "[0]" * 49, "nested")
)

# (id, file name, content, field, text in the problem)
CORPUS: list[tuple[str, str, Callable[[], str | bytes], str, str]] = [
    ("alias-bomb", "bomb.yaml", _alias_bomb, "name[5][6]", "expands the document beyond 500000"),
    (
        "nul-byte",
        "nul.yaml",
        lambda: "format: 1\nname: a\x00b\n",
        "",
        "line 2, column 8: character U+0000",
    ),
    (
        "escape-byte",
        "esc.yaml",
        lambda: _world(name="n\x1b[2J"),
        "",
        "line 2, column 8: character U+001B",
    ),
    (
        "escaped-nul",
        "enul.yaml",
        lambda: _world(name='"n\\0"'),
        "name",
        "must not contain control characters",
    ),
    (
        "50mb-unknown-key",
        "big50.yaml",
        lambda: _big_list("junk", 50),
        "",
        "file too large: 52428818 bytes",
    ),
    ("15mb-unknown-key", "big15.yaml", lambda: _big_list("junk", 15), "junk", "unknown key"),
    (
        "15mb-known-key",
        "obst15.yaml",
        lambda: _big_list("obstacles", 15),
        "obstacles",
        "too many items",
    ),
    ("15mb-json-unknown-key", "big15.json", lambda: _json_list("junk", 15), "junk", "unknown key"),
    ("many-lists", "lists.yaml", _many_lists, "", "document too large: more than 500000 values"),
    (
        "deep-nesting",
        "deep.yaml",
        lambda: _world(name="[" * 200),
        "name" + "[0]" * 49,
        "nested too deeply",
    ),
    ("deepest-nesting", "deepest.yaml", lambda: _world(name="[" * 10**6), *_DEEPEST),
    (
        "deep-json",
        "deep.json",
        lambda: '{"name": ' + "[" * 10**5 + "]" * 10**5 + "}",
        "",
        "nested too deeply",
    ),
    ("huge-integer", "int.yaml", lambda: "format: " + "9" * 10**6 + "\n", "", "cannot parse"),
    (
        "huge-world",
        "world.yaml",
        lambda: _world(size="1.0e+7, 1.0e+7"),
        "world.size",
        "at most 10000 m",
    ),
    (
        "tiny-step",
        "step.yaml",
        lambda: _world("params: {step: 1.0e-7}\n"),
        "params.step",
        "too small",
    ),
    (
        "billion-rays",
        "rays.yaml",
        lambda: _world("sensing: {rays: 1000000000}\n"),
        "sensing.rays",
        "<= 3600",
    ),
    (
        "moving-obstacle-on-goal",
        "mov.yaml",
        lambda: _world(_MOVER_ON_GOAL),
        "cases[0].goal",
        "inside moving obstacle moving_obstacles[0]",
    ),
]


def test_corpus_ids_are_unique() -> None:
    assert len({c[0] for c in CORPUS}) == len(CORPUS)


def _limit_memory() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (CORPUS_MEMORY, resource.RLIM_INFINITY))


@pytest.mark.parametrize(
    ("name", "make", "field", "problem"),
    [pytest.param(n, m, f, p, id=i) for i, n, m, f, p in CORPUS],
)
def test_nasty_input_is_rejected_quickly_in_bounded_memory(
    tmp_path: Path, name: str, make: Callable[[], str | bytes], field: str, problem: str
) -> None:
    content = make()
    path = tmp_path / name
    path.write_bytes(content.encode() if isinstance(content, str) else content)
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    done = subprocess.run(
        [sys.executable, "-c", _WORKER, str(path), str(CORPUS_MEMORY)],
        capture_output=True,
        text=True,
        timeout=CORPUS_TIMEOUT,  # a hang fails here
        env=env,
        check=False,
    )
    assert done.returncode == 0, done.stderr[-2000:]  # no MemoryError, no traceback
    out = json.loads(done.stdout)
    assert out["loaded"] is False
    assert out["field"] == field, out["message"]
    assert problem in out["problem"], out["message"]
    assert out["message"].startswith(f"{path}: ")
    assert out["exit"] == 2
    assert out["stderr"] == f"error: {out['message']}\n"  # one line, file and field
    print(f"{name}: {out['seconds']:.3f} s, max RSS {out['max_rss_mib']:.0f} MiB")


@settings(FUZZ, max_examples=60)
@given(st.text(max_size=40))
def test_random_file_names(fuzz_dir: Path, name: str) -> None:
    """Whatever the name (NUL, newline, too long, a folder, ``..``): one error or a load."""
    source = str(fuzz_dir / name)
    event(check_outcome(lambda: load_scenario(source), source))
