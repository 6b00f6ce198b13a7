"""Fuzz the command line's inputs and the sweep files (issue 27).

Each case runs one ``apf-mujoco`` command in this process, on inputs drawn
from a seeded generator:

* ``sweep-summary`` on random and mutated JSON-lines rows (a random type in a
  random field, truncated lines, huge numbers, NaN, Unicode, deep nesting,
  empty files, directories, FIFOs, missing files, several shards);
* ``sweep`` resuming such files, with a full disk injected at a random write
  of the output (ENOSPC, EDQUOT, EFBIG or EIO, after a partial write or at the
  fsync), then run again to resume;
* ``sweep``, ``generate`` and ``import-map`` with random arguments, and
  ``generate``, ``import-map`` and ``sweep-summary --md`` under a random
  file-size limit (a disk that fills at a random write, as the kernel does it).

A run under a file-size limit always follows a run of the same command
without it: a disk that fills while numba saves a kernel it has just compiled
(a cold cache) is a traceback from numba's cache, outside the commands' code
(found by this fuzz, left to the kernels' owners).

The sweeps run no world: the executor's ``run_world`` is replaced by a fake
that returns a small valid row at once. Every case must end as the command
line's rules say: exit 0 with the right outputs (checked here independently
of the code under test where it can be), or exit 2 with one line on stderr
starting ``error:`` and no traceback -- never an exception, a hang (a case
has ``--timeout`` seconds) or another status::

    python scripts/fuzz_inputs.py --cases 500 --seed 1

Exit status: 0 when no case broke a rule, 1 otherwise (each finding printed
with the command that shows it), 2 for bad options.
"""

from __future__ import annotations

import argparse
import contextlib
import errno
import io
import json
import math
import os
import random
import resource
import signal
import sys
import tempfile
import traceback
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from apf_mujoco import __version__, cli
from apf_mujoco.bench.families import FAMILIES
from apf_mujoco.bench.sweep import SweepConfig, SweepError, config_from_args, executors
from apf_mujoco.bench.sweep.grid import MAX_WORLDS, WorldKey
from apf_mujoco.planning.mechanisms import MECHANISMS
from apf_mujoco.planning.planners import PLANNERS
from apf_mujoco.planning.scenario import KNOWLEDGE_LEVELS, RULE_SETS, load_scenario

#: Seconds a case may take before it counts as a hang.
TIMEOUT_S = 60.0


class Hang(BaseException):
    """A case ran past its time (raised by SIGALRM; no ``except Exception`` stops it)."""


@dataclass
class Outcome:
    status: int | None
    out: str
    err: str
    crash: str = ""  # the traceback of an exception that escaped the command


@dataclass
class Case:
    """One command: its arguments, what it is, and the check of its outcome."""

    kind: str
    argv: list[str]
    check: Callable[[Outcome], str | None] = lambda o: None
    setup: Callable[[], contextlib.AbstractContextManager] = contextlib.nullcontext
    after: Callable[[Outcome], list[Case]] = lambda o: []
    #: A file-size limit (bytes) for a second run, after one without it: the disk
    #: fills at a random write of ``outputs``, whose old contents must be kept.
    limit: int | None = None
    outputs: list[Path] = field(default_factory=list)


@dataclass
class Report:
    cases: int = 0
    by_kind: dict[str, int] = field(default_factory=dict)
    statuses: dict[int, int] = field(default_factory=dict)
    skipped: int = 0
    findings: list[str] = field(default_factory=list)


# ------------------------------------------------------------------ running


def _on_alarm(signum: int, frame: object) -> None:
    raise Hang


def run_cli(argv: Sequence[str], timeout: float) -> Outcome:
    """``apf-mujoco argv`` in this process, its output captured, stopped after ``timeout``."""
    out, err = io.StringIO(), io.StringIO()
    old = signal.signal(signal.SIGALRM, _on_alarm)
    signal.setitimer(signal.ITIMER_REAL, timeout)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            status = cli.main(list(argv))
        crash = ""
    except Hang:
        status, crash = None, f"no end within {timeout:g} s (a hang)"
    except BaseException:  # every escape is a finding
        status, crash = None, traceback.format_exc(limit=-3)
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
    return Outcome(status, out.getvalue(), err.getvalue(), crash)


def _rule_problem(o: Outcome) -> str | None:
    """What breaks the rules of every command: exit 0, or 2 with one error line."""
    if o.crash:
        return o.crash.strip().splitlines()[-1] if "hang" not in o.crash else o.crash
    if o.status not in (0, 2):
        return f"exit status {o.status}"
    if "Traceback" in o.err or "Traceback" in o.out:
        return "a traceback in the output"
    if o.status == 2 and not (o.err.startswith("error: ") and o.err.count("\n") == 1):
        return f"exit 2 without exactly one error line: {o.err[:300]!r}"
    return None


def _snapshot(paths: Sequence[Path]) -> list[bytes | None]:
    return [p.read_bytes() if p.is_file() else None for p in paths]


def _limited(case: Case) -> Case:
    """``case`` again under its file-size limit: a failed write keeps the old outputs."""
    before = _snapshot(case.outputs)

    def check(o: Outcome) -> str | None:
        if o.status == 2 and _snapshot(case.outputs) != before:
            return "a write that failed (a full disk) changed the old output"
        return case.check(o)

    @contextlib.contextmanager
    def setup() -> Iterator[None]:
        with case.setup(), _file_limit(case.limit):
            yield

    return Case(f"{case.kind}-full-disk", case.argv, check, setup=setup)


def run_case(case: Case, report: Report, timeout: float, verbose: bool) -> None:
    report.cases += 1
    report.by_kind[case.kind] = report.by_kind.get(case.kind, 0) + 1
    with case.setup():
        o = run_cli(case.argv, timeout)
    problem = _rule_problem(o)
    if problem is None:
        try:
            problem = case.check(o)
        except Exception:  # a check that cannot run is a finding too
            problem = "the check failed: " + traceback.format_exc(limit=-2).strip()
    if o.status is not None:
        report.statuses[o.status] = report.statuses.get(o.status, 0) + 1
    if problem is not None:
        shown = " ".join(_shell(a) for a in case.argv)
        report.findings.append(f"[{case.kind}] apf-mujoco {shown}\n    {problem}")
        if verbose:
            print(report.findings[-1], file=sys.stderr)
        return
    more = case.after(o)
    if case.limit is not None:  # (after a first run: the kernels are compiled and cached)
        more.append(_limited(case))
    for again in more:
        run_case(again, report, timeout, verbose)


def _shell(arg: str) -> str:
    return arg if arg and all(c.isalnum() or c in "-_./:,=" for c in arg) else repr(arg)


# ---------------------------------------------------------------- sweep rows


def fake_run_world(key: Any, settings: Any) -> dict[str, Any]:
    """A small valid row of ``key`` at once (the fuzz tests files, not the planner)."""
    key = WorldKey(*key)
    case = {
        "case": "c1",
        "success": True,
        "reason": "",
        "collided": False,
        "path_length_m": 11.0,
        "plan_time_ms": 1.0,
        "min_clearance_m": 0.1,
        "optimal_m": 10.0,
        "optimum_status": "ok",
        "ratio": 1.1,
        "sim_time_s": 12.0,
        "control_steps": 240,
    }
    return {
        "sweep_format": 1,
        **key._asdict(),
        "settings": dict(settings),
        "version": __version__,
        "host": "fuzz",
        "world": f"{key.family}-{key.seed}",
        "obstacles": 1,
        "cases": [case],
    }


@contextlib.contextmanager
def fake_worlds() -> Iterator[None]:
    real = executors.run_world
    executors.run_world = fake_run_world
    try:
        yield
    finally:
        executors.run_world = real


def random_case_record(rng: random.Random, mode: str) -> dict[str, Any]:
    ok = rng.random() < 0.7
    status = rng.choice(("ok", "ok", "ok", "timeout", "unreachable", "skipped"))
    rec: dict[str, Any] = {
        "case": f"c{rng.randint(1, 9)}",
        "success": ok,
        "reason": "" if ok else rng.choice(("stuck", "collision", "error")),
        "collided": not ok and rng.random() < 0.3,
        "path_length_m": rng.uniform(5, 50) if ok else None,
        "plan_time_ms": rng.choice((None, rng.uniform(0, 1e3))),
        "min_clearance_m": rng.choice((None, rng.uniform(-0.01, 1.0))),
        "optimum_status": status,
        "ratio": rng.uniform(1.0, 2.0) if ok and status == "ok" else None,
    }
    if mode == "run":
        rec.update(
            sim_time_s=rng.uniform(1, 100),
            control_steps=rng.randint(1, 5000),
            replan_ms_median=rng.choice((None, rng.uniform(0, 50))),
        )
    return rec


def random_row(rng: random.Random, settings: dict[str, dict[str, Any]]) -> dict[str, Any]:
    mode = rng.choice(("plan", "plan", "run"))
    row: dict[str, Any] = {
        "sweep_format": 1,
        "mode": mode,
        "family": rng.choice(FAMILIES),
        "size": rng.choice((12.0, 20.0, 7.5, 20)),
        "seed": rng.randint(0, 6),
        "planner": rng.choice(PLANNERS),
        "knowledge": "known" if mode == "plan" else rng.choice(KNOWLEDGE_LEVELS),
        "settings": dict(settings[mode]),
        "version": __version__,
        "host": "fuzz",
        "world": "w",
        "obstacles": rng.randint(0, 50),
        "cases": [random_case_record(rng, mode) for _ in range(rng.randint(0, 3))],
    }
    if rng.random() < 0.1:
        row["error"], row["cases"] = "GenerationError: no world", []
    return row


WEIRD_VALUES: list[Any] = [
    "x", None, [1, 2], {}, {"a": 1}, True, False, 0, -1, 1.5, 1e308, -1e308, 10**30,
    "", "🙂 unicode ✓", "\ud800", "big", "fast", ["apf"], "NaN", "12", 2**63, [], [[]],
    "a" * 5000,
]  # fmt: skip
#: Raw JSON texts that ``json.dumps`` would not write.
RAW_VALUES = ["NaN", "Infinity", "-Infinity", "1e400", "-1e400", "1" * 5000, "[" * 3000]


def mutate_row(rng: random.Random, row: dict[str, Any]) -> tuple[str, bool]:
    """A mutated line of ``row`` (no newline), and whether it may still be valid."""
    row = json.loads(json.dumps(row))
    how = rng.random()
    fields = [k for k in row if k != "cases"] + ["cases"]
    case_fields = [(j, k) for j, c in enumerate(row["cases"]) for k in c]
    raw = None
    if how < 0.45 and case_fields and rng.random() < 0.6:
        j, k = rng.choice(case_fields)
        target, name = row["cases"][j], k
    elif how < 0.45:
        target, name = row, rng.choice(fields)
    elif how < 0.55:
        target, name = row, rng.choice(fields)
        del target[name]
        return json.dumps(row), name in ("version", "host", "world", "obstacles")
    elif how < 0.65 and row["cases"]:
        row["cases"][rng.randrange(len(row["cases"]))] = rng.choice(WEIRD_VALUES)
        return json.dumps(row), False
    elif how < 0.75:
        text = json.dumps(row)
        cut = rng.randrange(len(text))
        return text[:cut] + rng.choice(("", "\x00", "\xff", "}", "é")), False
    elif how < 0.85:
        target, name, raw = row, rng.choice(fields), rng.choice(RAW_VALUES)
    else:
        target, name = row, f"extra_{rng.randint(0, 9)}"
        target[name] = rng.choice(WEIRD_VALUES)
        return json.dumps(row), True
    if raw is not None:
        target[name] = "@@RAW@@"
        return json.dumps(row).replace('"@@RAW@@"', raw), False
    target[name] = rng.choice(WEIRD_VALUES)
    return json.dumps(row), False


def _distinct_keys(paths: Sequence[Path]) -> set[tuple] | None:
    """The keys of the complete lines of ``paths`` read independently (None when a
    complete line is not a JSON object with a world key of the right types)."""
    keys = set()
    for p in paths:
        for line in p.read_bytes().splitlines(keepends=True):
            if not line.endswith(b"\n") or not line.strip():
                continue
            try:
                row = json.loads(line)
                names = [row[k] for k in ("mode", "family", "planner", "knowledge")]
                size, seed, cases = row["size"], row["seed"], row["cases"]
            except (ValueError, TypeError, KeyError, RecursionError):
                return None
            if not all(isinstance(n, str) for n in names) or isinstance(seed, bool):
                return None
            if not isinstance(size, (int, float)) or isinstance(size, bool):
                return None
            if not isinstance(seed, int) or not isinstance(cases, list):
                return None
            if not all(isinstance(c, dict) and isinstance(c.get("success"), bool) for c in cases):
                return None
            keys.add((names[0], names[1], float(size), seed, names[2], names[3]))
    return keys


def _table_worlds(text: str) -> int:
    """The worlds column summed over the summary's tables."""
    total = 0
    for line in text.splitlines():
        if line.startswith("| ") and not line.startswith("| family"):
            total += int(line.split("|")[5])
    return total


# -------------------------------------------------------------- the case kinds


def _settings() -> dict[str, dict[str, Any]]:
    plan = SweepConfig(families=("maze",), cases=1).settings()
    run = SweepConfig(families=("maze",), cases=1, mode="run").settings()
    return {"plan": plan, "run": run}


def _special_file(rng: random.Random, d: Path, name: str) -> Path | None:
    """Now and then a path that is no regular file (None: make a regular one)."""
    p = d / name
    pick = rng.random()
    if pick < 0.04 and hasattr(os, "mkfifo"):
        os.mkfifo(p)
    elif pick < 0.07:
        p.mkdir()
    elif pick < 0.09:
        pass  # missing
    elif pick < 0.11:
        p.write_bytes(bytes(rng.randrange(256) for _ in range(rng.randint(0, 300))))
    else:
        return None
    return p


def summary_case(rng: random.Random, d: Path, settings: dict) -> Case:
    files: list[Path] = []
    for i in range(rng.choice((1, 1, 1, 2, 3))):
        special = _special_file(rng, d, f"s{i}.jsonl")
        if special is not None:
            files.append(special)
            continue
        lines = []
        for _ in range(rng.randint(0, 6)):
            row = random_row(rng, settings)
            if rng.random() < 0.3:
                text, _ = mutate_row(rng, row)
            else:
                text = json.dumps(row)
            lines.append(text + "\n")
            if rng.random() < 0.1:
                lines.append(rng.choice(("\n", "   \n", lines[-1])))
        data = "".join(lines)
        if lines and rng.random() < 0.15:  # a write cut short
            data = data[: rng.randrange(len(data))]
        path = d / f"s{i}.jsonl"
        path.write_bytes(data.encode("utf-8", "surrogatepass"))
        files.append(path)
    argv = ["sweep-summary", *map(str, files)]
    md = plot = None
    if rng.random() < 0.2:
        md = d / rng.choice(("s.md", "s.txt", "sub/s.md", "s0.jsonl"))
        argv += ["--md", str(md)]
    if rng.random() < 0.03:
        plot = d / rng.choice(("s.png", "s.svg", "s.gif"))
        argv += ["--plot", str(plot)]
    limit = _maybe_limit(rng) if md is not None else None

    def check(o: Outcome) -> str | None:
        if o.status != 0:
            return None
        if not all(f.is_file() for f in files):
            return "exit 0 on a path that is no regular file (or none at all)"
        keys = _distinct_keys(files)
        if keys is None:
            return "exit 0 on a file whose complete lines are not all sweep rows"
        if _table_worlds(o.out) != len(keys):
            return f"the tables count {_table_worlds(o.out)} worlds, the files hold {len(keys)}"
        if md is not None and md.read_text(encoding="utf-8") not in o.out:
            return "--md differs from what was printed"
        if plot is not None and plot.suffix == ".png" and plot.read_bytes()[:4] != b"\x89PNG":
            return "--plot wrote no PNG"
        return None

    return Case("sweep-summary", argv, check, limit=limit, outputs=[md] if md else [])


def _grid_options(rng: random.Random) -> tuple[list[str], SweepConfig]:
    seeds = sorted(rng.sample(range(0, 8), 2))
    sizes = rng.sample(("12", "20", "7.5"), rng.randint(1, 2))
    family = rng.choice(FAMILIES)
    opts = ["--families", family, "--sizes", *sizes, "--seeds", f"{seeds[0]}:{seeds[1]}"]
    opts += ["--cases", "1", "--jobs", "1", "--no-progress"]
    cfg = SweepConfig(
        families=(family,), sizes=tuple(map(float, sizes)), seeds=tuple(seeds), cases=1
    )
    return opts, cfg


def resume_case(rng: random.Random, d: Path, settings: dict) -> Case:
    """``sweep`` resuming a file of rows (some mutated, maybe cut short), and a full
    disk at a random write of it now and then; then the same command again."""
    opts, cfg = _grid_options(rng)
    out = d / "out.jsonl"
    lines = []
    for key in rng.sample(cfg.worlds(), rng.randint(0, len(cfg.worlds()))):
        text = json.dumps(fake_run_world(key, cfg.settings()))
        if rng.random() < 0.15:
            text, _ = mutate_row(rng, json.loads(text))
        lines.append(text + "\n")
    data = "".join(lines)
    if lines and rng.random() < 0.2:
        data = data[: rng.randrange(len(data))]
    out.write_bytes(data.encode("utf-8", "surrogatepass"))
    before = out.read_bytes()
    argv = ["sweep", "--out", str(out), *opts]
    disk = _full_disk(rng, out) if rng.random() < 0.5 else contextlib.nullcontext

    def check(o: Outcome) -> str | None:
        raw = out.read_bytes() if out.exists() else b""
        if raw and not raw.endswith(b"\n") and o.status == 0:
            return "the file does not end at a complete line"
        if o.status == 2 and "resume" in o.err:  # a failed write: complete lines kept
            if raw and not raw.endswith(b"\n"):
                return "after a failed write the file ends in half a line"
            return None
        if o.status == 2 and raw != before:
            return "a refused sweep changed its output"
        if o.status == 0:
            keys = _distinct_keys([out])
            if keys is None:
                return "exit 0 but the file holds lines that are no rows"
            missing = {tuple(k) for k in cfg.worlds()} - keys
            if missing:
                return f"exit 0 but {len(missing)} world(s) of the grid are not in the file"
        return None

    def again(o: Outcome) -> list[Case]:
        if o.status == 2 and "resume" in o.err:
            return [Case("sweep-resumed", argv, check, setup=fake_worlds)]
        return []

    @contextlib.contextmanager
    def setup() -> Iterator[None]:
        with fake_worlds(), disk():
            yield

    return Case("sweep-resume", argv, check, setup=setup, after=again)


def _full_disk(rng: random.Random, target: Path) -> Callable[[], Any]:
    """A context that fails the ``k``-th write or fsync of ``target`` (its inode)."""
    k = rng.randint(0, 4)
    code = rng.choice((errno.ENOSPC, errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EIO))
    partial = rng.random() < 0.6

    @contextlib.contextmanager
    def ctx() -> Iterator[None]:
        real_write, real_fsync = os.write, os.fsync
        calls = [0]

        def ours(fd: int) -> bool:
            try:
                return os.fstat(fd).st_ino == target.stat().st_ino
            except OSError:
                return False

        def write(fd: int, data: Any) -> int:
            if ours(fd):
                calls[0] += 1
                if calls[0] > k:
                    if partial and len(data) > 1 and calls[0] == k + 1:
                        return real_write(fd, bytes(data)[: len(data) // 2])
                    raise OSError(code, os.strerror(code))
            return real_write(fd, data)

        def fsync(fd: int) -> None:
            if ours(fd):
                calls[0] += 1
                if calls[0] > k and not partial:
                    raise OSError(code, os.strerror(code))
            return real_fsync(fd)

        os.write, os.fsync = write, fsync
        try:
            yield
        finally:
            os.write, os.fsync = real_write, real_fsync

    return ctx


def _maybe_limit(rng: random.Random) -> int | None:
    """A random file-size limit (bytes) now and then: the disk fills at a random write."""
    return rng.choice((0, 1, 100, 700, 3000, 20000)) if rng.random() < 0.3 else None


@contextlib.contextmanager
def _file_limit(limit: int | None) -> Iterator[None]:
    if limit is None or not hasattr(resource, "RLIMIT_FSIZE"):
        yield
        return
    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    old = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (limit, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))
        signal.signal(signal.SIGXFSZ, old)


def _pick(rng: random.Random, good: Sequence[str], bad: Sequence[str]) -> str:
    """A good value, or now and then (the case's own rate, ``rng.bad``) a bad one."""
    return rng.choice(bad) if rng.random() < getattr(rng, "bad", 0.1) else rng.choice(good)


def sweep_args_case(rng: random.Random, d: Path, settings: dict) -> Case | None:
    """``sweep`` with random options (its worlds faked); a grid too large to run here
    is left out, but one larger than MAX_WORLDS must be refused at once."""
    argv = ["sweep", "--out", str(d / _pick(rng, ["s.jsonl"], ["s.json", "", "d.jsonl"]))]
    (d / "d.jsonl").mkdir()
    seeds = _pick(rng, ["0:2", "1", "3:5"], ["3:1", "x", "-1:2", "0:100000", "0:100001", "7:7"])
    argv += ["--seeds", seeds]
    sizes = ["12", "20", "5", "1000"]
    bad_sizes = ["4.9", "1001", "nan", "inf", "x", "-12", "1e-300"]
    if rng.random() < 0.05:
        argv += ["--sizes", *map(str, range(5, 401))]
    elif rng.random() < 0.7:
        argv += ["--sizes", *[_pick(rng, sizes, bad_sizes) for _ in range(rng.randint(1, 2))]]
    if rng.random() < 0.7:
        fams = [_pick(rng, FAMILIES, ["moon", ""]) for _ in range(rng.randint(1, 2))]
        argv += ["--families", *fams]
    if rng.random() < 0.4:
        argv += ["--planners", *[_pick(rng, PLANNERS, ["rrt"]) for _ in range(rng.randint(1, 3))]]
    mode = _pick(rng, ["plan", "plan", "run"], ["fly"])
    argv += ["--mode", mode]
    if rng.random() < 0.3:
        argv += ["--knowledge", *rng.sample([*KNOWLEDGE_LEVELS, "psychic"], rng.randint(1, 2))]
    for option, good, bad in (
        ("--cases", ["1", "2"], ["0", "1001", "x"]),
        ("--shard", ["0/1", "1/3", "0/2"], ["3/3", "x", "-1/2", "0/0"]),
        ("--movers", ["0", "1"], ["-1", "21", "x"]),
        ("--optimum", ["visibility", "none"], ["best"]),
        ("--optimum-time-limit", ["30", "0.5"], ["0", "nan", "-1", "1e7"]),
        ("--time-limit", ["60"], ["0", "inf"]),
        ("--rules", list(RULE_SETS), ["x"]),
        ("--without", list(MECHANISMS), ["x"]),
        ("--jobs", ["1"], ["0", "x", "-2"]),
    ):
        if rng.random() < 0.3:
            argv += [option, _pick(rng, good, bad)]
    if "--jobs" not in argv:
        argv += ["--jobs", "1"]
    if rng.random() < 0.03:
        argv += ["--ray", ""]
    argv.append("--no-progress")
    expected = _expected_worlds(argv)
    if expected == "skip":
        return None

    def check(o: Outcome) -> str | None:
        if expected == "too-large":
            if o.status != 2 or "worlds" not in o.err:
                return "a grid over MAX_WORLDS was not refused at once"
            return None
        if o.status == 0 and isinstance(expected, list) and expected:
            keys = _distinct_keys([Path(argv[2])])
            if keys is None or {tuple(k) for k in expected} - keys:
                return "exit 0 but the shard's worlds are not all in the file"
        return None

    return Case("sweep-args", argv, check, setup=fake_worlds)


def _expected_worlds(argv: Sequence[str]) -> Any:
    """The shard's worlds of ``argv`` when small, ``"too-large"``, ``"skip"`` (a grid
    too long to run here), or None (the options are bad: any exit 2 will do)."""
    from apf_mujoco.cli import build_parser

    try:
        with contextlib.redirect_stderr(io.StringIO()):
            args = build_parser().parse_args(list(argv))
    except BaseException:  # argparse's SystemExit or our UsageError
        return None
    a, b = args.seeds
    n = b - a
    for values in (args.families or FAMILIES, args.sizes, args.planners, args.knowledge):
        n *= len(set(values or [1]))
    if n > MAX_WORLDS:
        return "too-large"
    if n > 400:
        return "skip"
    try:
        return config_from_args(args).worlds()
    except SweepError:
        return None


def generate_case(rng: random.Random, d: Path, settings: dict) -> Case:
    (d / "dir.yaml").mkdir()
    out_name = _pick(rng, ["w.yaml", "w.json", "w.yml", "sub/w.yaml"], ["w.txt", "dir.yaml", ""])
    out = d / out_name
    argv = ["generate", str(out)]
    obstacles = _pick(
        rng,
        ["0", "5", "5-40", "3-3", "0-0", " 7 ", "60-80"],
        ["40-5", "10001", "100000", "10000000", "-3", "x", "1-", "1e3", "5-10001", "9" * 30],
    )
    if rng.random() < 0.05:
        obstacles = "10000"
    family = rng.random() < 0.15
    if not family and rng.random() < 0.8:
        argv += ["--obstacles", obstacles]
    w = _pick(rng, ["20", "12", "30"], ["0", "-1", "nan", "inf", "1e300", "0.3", "x", "2e4"])
    h = w if family or rng.random() < 0.5 else _pick(rng, ["20", "15"], ["0", "1e-9"])
    if rng.random() < 0.8:
        argv += ["--size", w, h]
    cases = _pick(rng, ["1", "2", "3"], ["0", "1001", "x", "-1"])
    argv += ["--cases", cases, "--max-tries", _pick(rng, ["1", "2"], ["0", "x"])]
    argv += ["--seed", _pick(rng, ["0", "1", "7", str(2**40)], ["-1", "x", "1e3"])]
    if rng.random() < 0.3:
        argv += ["--solvable", _pick(rng, ["yes", "no", "any"], ["maybe"])]
    if rng.random() < 0.3:
        argv += ["--knowledge", _pick(rng, list(KNOWLEDGE_LEVELS), ["psychic"])]
    if family:
        argv += ["--family", _pick(rng, FAMILIES, ["moon"])]
    limit = _maybe_limit(rng)

    def check(o: Outcome) -> str | None:
        if o.status != 0:
            return None
        scn = load_scenario(out)
        n_cases = int(argv[argv.index("--cases") + 1])
        if len(scn.cases) != n_cases:
            return f"--cases {n_cases} but the file holds {len(scn.cases)}"
        if "--obstacles" in argv and "--family" not in argv:
            text = argv[argv.index("--obstacles") + 1].strip()
            lo, _, hi = text.partition("-") if "-" in text[1:] else (text, "", text)
            n = len(scn.obstacles)
            no = "--solvable" in argv and argv[argv.index("--solvable") + 1] == "no"
            if n < int(lo) or (not no and n > int(hi)):
                return f"--obstacles {text} but the world holds {n}"
        return None

    return Case("generate", argv, check, limit=limit, outputs=[out])


MAZE = "type octile\nheight 7\nwidth 9\nmap\n" + "\n".join(
    [".........", ".@@@@@@@.", ".......@.", "@@@@@@.@.", ".......@.", ".@@@@@@@.", "........."]
)


def _mutated_text(rng: random.Random, text: str) -> str:
    chars = list(text)
    for _ in range(rng.randint(1, 4)):
        i = rng.randrange(len(chars))
        chars[i] = rng.choice(["@", ".", "\n", "x", "9", " ", "\t", "é", "99999999999"])
    return "".join(chars)


def _scen_line(rng: random.Random) -> str:
    good = ["0", "maze.map", "9", "7", "0", "0", "8", "6", "20.5"]
    weird = ["1e308", "inf", "nan", "-1", "x", "", "99999999999999999999", "1.5", "-0", "1e-300"]
    fields = [rng.choice(weird) if rng.random() < 0.15 else v for v in good]
    if rng.random() < 0.05:
        fields = fields[: rng.randint(0, 8)]
    return "\t".join(fields)


def _ros_files(rng: random.Random, d: Path) -> Path:
    rows = [" ".join(rng.choice(("254", "0", "205")) for _ in range(8)) for _ in range(6)]
    pgm = "P2\n8 6\n255\n" + "\n".join(rows) + "\n"
    if rng.random() < 0.15:
        pgm = rng.choice(
            ("P5\n100000 100000\n255\n", "P2\n8 6\n0\n", "P2\n-8 6\n255\n", _mutated_text(rng, pgm))
        )
    (d / "m.pgm").write_text(pgm)
    values = {
        "image": "m.pgm",
        "resolution": rng.choice(("0.5", "5e-1", "1", "2.0e0")),
        "origin": rng.choice(("[0.0, 0.0, 0.0]", "[-1e1, 0, 0]", "[1, 2, 0.5]")),
        "negate": "0",
        "occupied_thresh": "0.65",
        "free_thresh": "0.196",
    }
    weird = ["x", "1e400", "-1", "[1, 2]", "{a: 1}", "null", "true", ".nan", "0x10", "1:30", "''"]
    for key in list(values):
        if rng.random() < 0.1:
            values[key] = rng.choice(weird)
    lines = [f"{k}: {v}" for k, v in values.items()]
    if rng.random() < 0.1:
        lines.append(rng.choice(lines))  # a key given twice
    if rng.random() < 0.05:
        lines.append("mode: " + rng.choice(("trinary", "raw", "scale", "fancy")))
    path = d / "m.yaml"
    path.write_text("\n".join(lines) + "\n")
    return path


def import_map_case(rng: random.Random, d: Path, settings: dict) -> Case:
    argv = ["import-map"]
    if rng.random() < 0.5:
        mp = d / "maze.map"
        mp.write_text(_mutated_text(rng, MAZE) if rng.random() < 0.3 else MAZE)
        argv.append(str(_special_file(rng, d, "other.map") or mp))
        if rng.random() < 0.6:
            sc = d / "maze.scen"
            lines = [_scen_line(rng) for _ in range(rng.randint(0, 4))]
            head = "version 1\n" if rng.random() < 0.95 else "version 2\n"
            sc.write_text(head + "\n".join(lines) + "\n")
            argv += ["--scen", str(sc)]
    else:
        argv.append(str(_ros_files(rng, d)))
    out = d / _pick(rng, ["o.yaml", "o.json"], ["o.txt", "maze.map", "m.pgm"])
    argv += ["--out", str(out)]
    for option, good, bad in (
        ("--robot-radius", ["0.2", "0.5", "0.05"], ["0", "-1", "nan", "1e300", "200", "x"]),
        ("--cell-size", ["1", "0.5", "2"], ["0", "1e-9", "1e300", "inf"]),
        ("--random-cases", ["1", "3"], ["0", "1001", "x"]),
        *(
            [("--max-cases", ["1", "2"], ["0", "x"]), ("--bucket", ["0", "1"], ["-1", "x"])]
            if "--scen" in argv or rng.random() < 0.05
            else []
        ),
        ("--case", ["1,1,8,6", "0.5,0.5,3.5,0.5"], ["1,1,8", "nan,1,2,3", "1e400,1,2,3"]),
        ("--seed", ["0", "5"], ["-1", "x"]),
        ("--name", ["m", "unicode ✓"], ["", "\x00", "x" * 300]),
        ("--unknown", ["occupied", "free"], ["maybe"]),
        ("--knowledge", list(KNOWLEDGE_LEVELS), ["psychic"]),
    ):
        if rng.random() < 0.25:
            argv += [option, _pick(rng, good, bad)]
    limit = _maybe_limit(rng)

    def check(o: Outcome) -> str | None:
        if o.status == 0:
            load_scenario(out)
            if not o.out.startswith("imported "):
                return f"exit 0 without the summary line: {o.out[:100]!r}"
        return None

    return Case("import-map", argv, check, limit=limit, outputs=[out])


KINDS: list[tuple[float, Callable[..., Case | None]]] = [
    (0.35, summary_case),
    (0.2, resume_case),
    (0.15, sweep_args_case),
    (0.15, generate_case),
    (0.15, import_map_case),
]


# --------------------------------------------------------------------- main


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="fuzz_inputs.py", description=__doc__.splitlines()[0] if __doc__ else None
    )
    ap.add_argument("--cases", type=int, default=100, help="cases to run (default: 100)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the inputs (default: 0)")
    ap.add_argument(
        "--timeout", type=float, default=TIMEOUT_S, help="seconds a case may take (a hang)"
    )
    ap.add_argument("--quiet", action="store_true", help="print the findings and the count only")
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``--cases`` seeded cases; 0 when none broke a rule, 1 otherwise."""
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as e:
        return e.code if isinstance(e.code, int) else 2
    if args.cases < 0 or not (math.isfinite(args.timeout) and args.timeout > 0):
        print("error: --cases must be >= 0 and --timeout > 0", file=sys.stderr)
        return 2
    rng = random.Random(args.seed)
    settings = _settings()
    report = Report()
    weights = [w for w, _ in KINDS]
    with tempfile.TemporaryDirectory(prefix="apf-fuzz-") as top:
        for n in range(args.cases):
            d = Path(top) / f"case{n}"
            d.mkdir()
            make = rng.choices([k for _, k in KINDS], weights)[0]
            own = random.Random(rng.getrandbits(64))
            own.bad = own.choice((0.0, 0.0, 0.04, 0.15))  # how often an option is bad
            case = make(own, d, settings)
            if case is None:
                report.skipped += 1
                continue
            run_case(case, report, args.timeout, verbose=not args.quiet)
    kinds = ", ".join(f"{k} {v}" for k, v in sorted(report.by_kind.items()))
    statuses = ", ".join(f"exit {k}: {v}" for k, v in sorted(report.statuses.items()))
    print(
        f"fuzz_inputs: {report.cases} cases (seed {args.seed}; {kinds}; {statuses}; "
        f"{report.skipped} grids too long to run left out): {len(report.findings)} finding(s)"
    )
    if report.findings and args.quiet:
        print("\n".join(report.findings), file=sys.stderr)
    return 1 if report.findings else 0


if __name__ == "__main__":
    sys.exit(main())
