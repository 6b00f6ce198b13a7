"""Fuzz the signals (issue 27): SIGINT, SIGTERM or SIGHUP at a random moment.

Each case starts one real ``apf-mujoco`` command in a subprocess of its own
(``plan`` of a 100 m maze with ``--json``, ``run`` with ``--json`` and
``--video``, ``sweep`` in this process or with two pool workers, ``generate``,
``import-map``, a reproduction of seconds with one or two workers), in a
folder of its own that may already hold the command's outputs from before, and
sends it a random one of SIGINT (to its process group, as a terminal's Ctrl-C does),
SIGTERM or SIGHUP after a random delay: from its first moments to a little
after the time the same command takes uninterrupted (measured first), so that
some land while it starts, plans, renders, writes or exits. Every case must end
as the command line's rules say (``apf_mujoco.cli.main``):

* exit 0 with every output complete (JSON that parses, a scenario that loads,
  an MP4 that begins as one, a sweep file of whole lines, all worlds done, a
  results folder); or
* exit 128 + the signal with one line on stderr saying it was interrupted;
  the outputs that were there before byte for byte as they were (the sweep:
  its old lines kept, every line whole), no new output (the sweep may have
  appended whole lines);

and in both, no traceback, no temporary file left, and no child process
(ffmpeg, pool workers) still running once it has ended. A signal in the first
``--min-delay`` seconds would arrive before Python runs any of our code (the
interpreter's own start), which no program can handle::

    python scripts/fuzz_signals.py --cases 60 --seed 1

Exit status: 0 when no case broke a rule, 1 otherwise (each finding printed
with the command line, the signal and the delay that showed it), 2 for bad
options.
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import random
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
ENV = {**os.environ, "MUJOCO_GL": "osmesa", "PYOPENGL_PLATFORM": "osmesa"}
#: The sweep's grid: worlds of 12 m, one case each.
SWEEP_SEEDS = 12
#: What tells a sweep's worlds apart (``apf_mujoco.bench.sweep.key_of``).
WORLD_KEY = ("mode", "family", "size", "seed", "planner", "knowledge")


#: ``reproduce`` in seconds (one static case, one moving target, two values of k);
#: ``-c`` so that the spawned workers do not run it again.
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
sys.exit(cli.main())
"""


@dataclass
class Command:
    """One command line, the outputs it writes (name -> kind) and what it may find."""

    name: str
    argv: list[str]
    outputs: dict[str, str]
    before: dict[str, Any]  # outputs there before the run: bytes (a folder: its files)


#: A folder that an earlier ``reproduce`` wrote (what it may replace): its files.
OLD_RESULTS = {
    "results.json": json.dumps(
        {"meta": {"paper": "old", "package_version": "0"}, "figures": [], "old": True}
    ).encode(),
    "results.md": b"# old\n",
}


def _folder_files(folder: Path) -> dict[str, bytes]:
    """A folder's files: name (relative) -> bytes."""
    return {
        str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()
    }


def _write_folder(folder: Path, files: dict[str, bytes]) -> None:
    folder.mkdir()
    for name, data in files.items():
        (folder / name).write_bytes(data)


def _python() -> list[str]:
    return [sys.executable, "-m", "apf_mujoco"]


def _old_outputs(kinds: dict[str, str], rng: random.Random, inputs: Path) -> dict[str, Any]:
    """Outputs from before, half of the time: an old JSON list, an old scenario, an
    old 'video', or a sweep file of two whole lines (from the set-up's sweep)."""
    if rng.random() < 0.5:
        return {}
    old = {
        "json": lambda: b'[{"old": true}]\n',
        "yaml": lambda: b"# an old scenario\nformat: 1\n",
        "mp4": lambda: b"\x00\x00\x00\x18ftypold video",
        "jsonl": lambda: b"".join((inputs / "old.jsonl").read_bytes().splitlines(True)[:2]),
        "folder": lambda: dict(OLD_RESULTS),
    }
    return {name: old[kind]() for name, kind in kinds.items()}


def _commands(inputs: Path) -> dict[str, Callable[[random.Random], Command]]:
    """The commands fuzzed, each drawing its own variation."""

    def plan(rng: random.Random) -> Command:
        outs = {"p.json": "json"}
        argv = [*_python(), "plan", str(inputs / "maze.yaml"), "--json", "p.json"]
        return Command("plan", argv, outs, _old_outputs(outs, rng, inputs))

    def run(rng: random.Random) -> Command:
        outs = {"r.json": "json", "v.mp4": "mp4"}
        argv = [*_python(), "run", "traps", "--case", "u-trap", "--json", "r.json"]
        argv += ["--video", "v.mp4", "--width", "64", "--height", "48", "--no-progress"]
        return Command("run", argv, outs, _old_outputs(outs, rng, inputs))

    def sweep(rng: random.Random) -> Command:
        outs = {"s.jsonl": "jsonl"}
        argv = [*_python(), "sweep", "--out", "s.jsonl", "--sizes", "12", "--cases", "1"]
        argv += ["--seeds", f"0:{SWEEP_SEEDS}", "--jobs", rng.choice(["1", "2"]), "--no-progress"]
        return Command("sweep", argv, outs, _old_outputs(outs, rng, inputs))

    def generate(rng: random.Random) -> Command:
        outs = {"g.yaml": "yaml"}
        argv = [*_python(), "generate", "g.yaml", "--seed", str(rng.randrange(1000))]
        argv += rng.choice([["--family", "maze", "--size", "40", "40"], ["--cases", "3"]])
        return Command("generate", argv, outs, _old_outputs(outs, rng, inputs))

    def reproduce(rng: random.Random) -> Command:
        outs = {"res": "folder"}
        argv = [sys.executable, "-c", TINY_REPRODUCE, "reproduce", "--out", "res", "--fast"]
        argv += ["--no-progress", "--workers", rng.choice(["1", "2"])]
        return Command("reproduce", argv, outs, _old_outputs(outs, rng, inputs))

    def import_map(rng: random.Random) -> Command:
        outs = {"i.yaml": "yaml"}
        argv = [*_python(), "import-map", str(inputs / "m.map"), "--out", "i.yaml"]
        argv += ["--random-cases", "3", "--seed", str(rng.randrange(1000))]
        return Command("import-map", argv, outs, _old_outputs(outs, rng, inputs))

    return {"plan": plan, "run": run, "sweep": sweep, "generate": generate,
            "import-map": import_map, "reproduce": reproduce}  # fmt: skip


def _set_up(inputs: Path, names: list[str]) -> None:
    """The inputs the commands ``names`` need: a 100 m maze (``plan``), a 64 x 64
    grid map (``import-map``), a sweep file of whole lines (``sweep``)."""
    if "plan" in names:
        subprocess.run(
            [*_python(), "generate", str(inputs / "maze.yaml"), "--family", "maze",
             "--size", "100", "100", "--cases", "3"],
            env=ENV, check=True, capture_output=True,
        )  # fmt: skip
    rng = random.Random(7)
    rows = ["".join("@" if rng.random() < 0.15 else "." for _ in range(64)) for _ in range(64)]
    header = "type octile\nheight 64\nwidth 64\nmap\n"
    (inputs / "m.map").write_text(header + "\n".join(rows) + "\n")
    if "sweep" in names:
        subprocess.run(
            [*_python(), "sweep", "--out", str(inputs / "old.jsonl"), "--sizes", "12",
             "--cases", "1", "--seeds", "0:2", "--no-progress"],
            env=ENV, check=True, capture_output=True,
        )  # fmt: skip


# ------------------------------------------------------------------ processes


def _parents() -> dict[int, int]:
    out = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            out[int(stat.parent.name)] = int(stat.read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, ValueError, IndexError):
            continue
    return out


def _descendants(pid: int) -> set[int]:
    parents, out, frontier = _parents(), set(), {pid}
    while frontier:
        frontier = {p for p, pp in parents.items() if pp in frontier} - out
        out |= frontier
    return out


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def _run(cmd: Command, folder: Path, signum: int, delay: float, timeout: float) -> dict:
    """Run ``cmd`` in ``folder``, send ``signum`` after ``delay`` s; what happened."""
    proc = subprocess.Popen(
        cmd.argv, cwd=folder, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        start_new_session=True,
        preexec_fn=lambda: [signal.signal(s, signal.SIG_DFL) for s in SIGNALS],
    )  # fmt: skip
    kids: set[int] = set()
    start = time.monotonic()
    looked = 0.0
    while (now := time.monotonic()) < start + delay and proc.poll() is None:
        if now - looked > 0.1:  # reading /proc is not free on a small machine
            kids |= _descendants(proc.pid)
            looked = now
        time.sleep(min(0.01, max(0.0, start + delay - now)))
    sent = proc.poll() is None
    if sent:
        if signum == signal.SIGINT:
            os.killpg(proc.pid, signum)  # a terminal's Ctrl-C
        else:
            proc.send_signal(signum)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        kids |= _descendants(proc.pid)
        proc.kill()
        out, err = proc.communicate()
        return {"hang": True, "kids": kids, "rc": None, "err": err.decode(), "sent": sent,
                "took": time.monotonic() - start}  # fmt: skip
    deadline = time.monotonic() + 30
    while any(_alive(k) for k in kids) and time.monotonic() < deadline:
        time.sleep(0.05)
    left = {k for k in kids if _alive(k)}
    for k in left:
        os.kill(k, signal.SIGKILL)
    return {"hang": False, "left": left, "rc": proc.returncode, "err": err.decode(),
            "out": out.decode(), "sent": sent, "took": time.monotonic() - start}  # fmt: skip


# ------------------------------------------------------------------ the rules


def _complete(kind: str, data: Any) -> str | None:
    """Why ``data`` is not a complete output of ``kind`` (None: it is)."""
    try:
        if kind == "json":
            json.loads(data)
        elif kind == "yaml":
            doc = yaml.safe_load(data)
            if not isinstance(doc, dict) or "obstacles" not in doc:
                return "not a scenario"
        elif kind == "mp4":
            if data[4:8] != b"ftyp" or len(data) < 1000:
                return "not an MP4"
        elif kind == "jsonl":
            return _whole_lines(data)
        elif kind == "folder":
            figures = json.loads(data["results.json"])["figures"]
            if "results.md" not in data or any(f not in data for f in figures):
                return "is not a complete results folder"
    except (ValueError, KeyError) as err:
        return f"does not parse: {err!r}"
    return None


def _whole_lines(data: bytes) -> str | None:
    if data and not data.endswith(b"\n"):
        return "ends in half a line"
    for line in data.splitlines():
        json.loads(line)
    return None


def _read(path: Path) -> Any:
    return _folder_files(path) if path.is_dir() else path.read_bytes()


def _temp_files(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob(".*"))


def _judge(cmd: Command, folder: Path, signum: int, got: dict) -> list[str]:
    """The rules this case broke (empty: none)."""
    if got["hang"]:
        return ["did not end (a hang)"]
    problems = []
    rc, err = got["rc"], got["err"]
    if "Traceback" in err:
        problems.append("a traceback on stderr")
    if got["left"]:
        problems.append(f"child processes left running: {sorted(got['left'])}")
    if temps := _temp_files(folder):
        problems.append(f"temporary files left: {temps}")
    now = {n: _read(folder / n) for n in cmd.outputs if (folder / n).exists()}
    if rc == 0:
        problems += _judge_done(cmd, now, got["out"])
    elif rc == 128 + signum:
        if len(err.strip().splitlines()) != 1 or "interrupted" not in err:
            problems.append(f"not one 'interrupted' line on stderr: {err.strip()!r}")
        problems += _judge_interrupted(cmd, now)
    else:
        problems.append(f"exit status {rc} (expected 0 or {128 + signum}): {err.strip()[-300:]!r}")
    return problems


def _judge_done(cmd: Command, now: dict[str, Any], stdout: str) -> list[str]:
    problems = []
    for name, kind in cmd.outputs.items():
        if name not in now:
            problems.append(f"exit 0 without {name}")
        elif why := _complete(kind, now[name]):
            problems.append(f"exit 0 and {name} {why}")
    if cmd.name == "sweep" and "s.jsonl" in now and not problems:
        rows = [json.loads(line) for line in now["s.jsonl"].splitlines()]
        keys = {tuple(r[k] for k in WORLD_KEY) for r in rows}
        said = re.search(r"sweep: (\d+) worlds", stdout)
        if len(keys) != len(rows) or said is None or int(said.group(1)) != len(keys):
            problems.append(f"exit 0 with {len(rows)} rows, {len(keys)} worlds in s.jsonl")
    return problems


def _judge_interrupted(cmd: Command, now: dict[str, Any]) -> list[str]:
    problems = []
    for name, kind in cmd.outputs.items():
        old = cmd.before.get(name)
        if kind == "jsonl":
            data = now.get(name, b"")
            if old is not None and not data.startswith(old):
                problems.append(f"interrupted and {name} lost its old lines")
            if why := _whole_lines(data):
                problems.append(f"interrupted and {name} {why}")
        elif old is None and name in now:
            problems.append(f"interrupted and yet {name} was written")
        elif old is not None and now.get(name) != old:
            problems.append(f"interrupted and the old {name} was replaced")
    return problems


# ------------------------------------------------------------------ the run


def _durations(commands: dict, names: list[str], work: Path, timeout: float) -> dict[str, float]:
    """How long each command takes uninterrupted (it must end with exit 0)."""
    out = {}
    for name in names:
        folder = work / f"time-{name}"
        folder.mkdir()
        cmd = commands[name](random.Random(0))
        start = time.monotonic()
        done = subprocess.run(cmd.argv, cwd=folder, env=ENV, capture_output=True,
                              timeout=timeout, check=False)  # fmt: skip
        if done.returncode != 0:
            raise SystemExit(f"{name} fails uninterrupted: {done.stderr.decode()[-500:]}")
        out[name] = time.monotonic() - start
    return out


def build_parser() -> argparse.ArgumentParser:
    """The options of :func:`main`."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cases", type=int, default=10, help="cases to run (default: 10)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default: 0)")
    p.add_argument("--commands", default="plan,run,sweep,generate,import-map,reproduce",
                   help="comma-separated commands to fuzz (default: all six)")  # fmt: skip
    p.add_argument("--min-delay", type=float, default=0.1,
                   help="earliest signal in s (default: 0.1: the interpreter's start)")  # fmt: skip
    p.add_argument("--timeout", type=float, default=300.0, help="seconds per case (default: 300)")
    p.add_argument("--keep", action="store_true", help="keep the work folder")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Run the fuzz; 0 when no case broke a rule, 1 otherwise, 2 for bad options."""
    p = build_parser()
    try:
        args = p.parse_args(argv)
    except SystemExit as exit_:
        return 2 if exit_.code else 0
    names = [n.strip() for n in args.commands.split(",") if n.strip()]
    work = Path(tempfile.mkdtemp(prefix="fuzz-signals-"))
    inputs = work / "inputs"
    inputs.mkdir()
    commands = _commands(inputs)
    if args.cases < 0 or not names or any(n not in commands for n in names):
        print(f"error: --cases >= 0 and --commands from {', '.join(commands)}", file=sys.stderr)
        return 2
    try:
        _set_up(inputs, names)
        took = _durations(commands, names, work, args.timeout)
        findings = _fuzz(args, names, commands, took, work)
    finally:
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)
    return 1 if findings else 0


def _fuzz(args: argparse.Namespace, names: list[str], commands: dict, took: dict,
          work: Path) -> list[str]:  # fmt: skip
    rng = random.Random(args.seed)
    tally: collections.Counter[tuple[str, str]] = collections.Counter()
    findings = []
    for i in range(args.cases):
        name = rng.choice(names)
        cmd = commands[name](rng)
        signum = rng.choice(SIGNALS)
        delay = rng.uniform(args.min_delay, 1.2 * took[name])
        folder = work / f"case-{i}"
        folder.mkdir()
        for out_name, data in cmd.before.items():
            if cmd.outputs[out_name] == "folder":
                _write_folder(folder / out_name, data)
            else:
                (folder / out_name).write_bytes(data)
        got = _run(cmd, folder, signum, delay, args.timeout)
        outcome = "hang" if got["hang"] else f"exit {got['rc']}"
        outcome += "" if got["sent"] else " (ended before the signal)"
        tally[(name, outcome)] += 1
        for problem in _judge(cmd, folder, signum, got):
            shown = ["<a tiny reproduce>" if "\n" in a else a for a in cmd.argv[2:]]
            what = f"{' '.join(shown)} with {signal.Signals(signum).name}"
            when = (
                f"after {delay:.2f} s" if got["sent"] else f"(not sent: ended first, {delay:.2f} s)"
            )
            line = f"case {i}: {what} {when} (old: {sorted(cmd.before)}): {problem}"
            line += f" [ended after {got['took']:.1f} s]"
            findings.append(line)
            print(line, flush=True)
        shutil.rmtree(folder, ignore_errors=True)
    print(f"{args.cases} cases (seed {args.seed}); uninterrupted: "
          + ", ".join(f"{n} {t:.1f} s" for n, t in took.items()))  # fmt: skip
    for (name, outcome), n in sorted(tally.items()):
        print(f"  {name:<10} {outcome:<34} {n}")
    print(f"{len(findings)} finding(s)")
    return findings


if __name__ == "__main__":
    sys.exit(main())
