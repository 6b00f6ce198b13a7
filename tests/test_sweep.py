"""``apf-mujoco sweep``: one line per world, resume, shards, executors, summary, bad options.

Small worlds (12 m, one case each) keep the module fast; the reference sweep is
run once in this process and every other way of running the same grid (resumed,
sharded, in a local pool, on Ray) must give the same rows apart from timings.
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
from processes import alive

from apf_mujoco import cli
from apf_mujoco.bench.sweep import (
    SweepConfig,
    SweepError,
    comparable,
    key_of,
    parse_seeds,
    parse_shard,
    read_rows,
    run_sweep,
    summarize,
    summary_markdown,
)

#: Three families, two seeds, one 12 m world each: six worlds.
SMALL = dict(families=("maze", "rooms", "forest"), sizes=(12.0,), seeds=(0, 2), cases=1)


def _lines(path: Path) -> list[dict]:
    raw = path.read_bytes()
    assert raw.endswith(b"\n"), "the file must end with a complete line"
    return [json.loads(line) for line in raw.splitlines()]


def _by_key(rows) -> dict:
    return {key_of(r): comparable(r) for r in rows}


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> tuple[Path, list[dict]]:
    """The uninterrupted sweep of SMALL, in this process (also compiles the kernels
    once, so that worker processes load them from the cache)."""
    from apf_mujoco.planning.planners import warm_up

    warm_up()
    out = tmp_path_factory.mktemp("ref") / "ref.jsonl"
    report = run_sweep(SweepConfig(**SMALL), out)
    assert report.done == 6 and report.skipped == 0
    return out, _lines(out)


# ---------------------------------------------------------------------- the grid


def test_seed_and_shard_syntax():
    assert parse_seeds("3:7") == (3, 7)  # half-open: 3, 4, 5, 6
    assert parse_seeds("5") == (5, 6)
    assert parse_shard("1/4") == (1, 4)
    for bad in ("7:3", "3:3", "-1:2", "a:b", "1:"):
        with pytest.raises(ValueError):
            parse_seeds(bad)
    for bad in ("4/4", "-1/2", "0/0", "1", "a/b"):
        with pytest.raises(ValueError):
            parse_shard(bad)
    cfg = SweepConfig(**{**SMALL, "seeds": (3, 7)})
    assert sorted({k.seed for k in cfg.worlds()}) == [3, 4, 5, 6]


def test_the_grid_order_does_not_depend_on_the_option_order():
    a = SweepConfig(**{**SMALL, "planners": ("apf", "improved-apf-rs"), "shard": (1, 3)})
    b = SweepConfig(
        **{
            **SMALL,
            "families": tuple(reversed(SMALL["families"])),
            "planners": ("improved-apf-rs", "apf"),
            "shard": (1, 3),
        }
    )
    assert a.worlds() == b.worlds() and len(a.grid()) == 12


def test_shards_are_balanced_and_stable_when_the_grid_grows():
    small = SweepConfig(seeds=(0, 40), planners=("apf", "improved-apf-rs"))
    shards = [
        SweepConfig(seeds=(0, 40), planners=("apf", "improved-apf-rs"), shard=(i, 4))
        for i in range(4)
    ]
    parts = [set(c.worlds()) for c in shards]
    total = 40 * 2 * len(small.families)  # seeds x planners x families
    assert sum(map(len, parts)) == len(set().union(*parts)) == len(small.grid()) == total
    for part in parts:
        assert 0.7 * total / 4 <= len(part) <= 1.3 * total / 4  # about a quarter each
        assert {k.family for k in part} == set(small.families)
    more = SweepConfig(seeds=(0, 80), planners=("apf", "improved-apf-rs"), shard=(1, 4))
    assert parts[1] <= set(more.worlds())  # more seeds: no world changes its shard


# ------------------------------------------------------------------- one line each


def test_a_sweep_writes_one_line_per_world(reference):
    _, rows = reference
    cfg = SweepConfig(**SMALL)
    assert len(rows) == len(cfg.worlds()) == 6
    assert [key_of(r) for r in rows] == cfg.worlds()  # in process: in grid order
    for row in rows:
        assert row["settings"] == cfg.settings() and row["obstacles"] > 0
        assert "error" not in row
        (case,) = row["cases"]
        assert case["optimum_status"] == "ok"
        if case["success"]:
            # the planned path is checked free of collisions, so never shorter than the optimum
            assert not case["collided"] and case["min_clearance_m"] >= -1e-6
            assert case["ratio"] == pytest.approx(case["path_length_m"] / case["optimal_m"])
            assert case["ratio"] >= 1.0 - 1e-6
        else:
            assert case["ratio"] is None and case["reason"]
    assert sum(r["cases"][0]["success"] for r in rows) >= 5  # easy 12 m worlds


def test_the_command_line_appends_and_skips(tmp_path, capsys):
    out = tmp_path / "cli.jsonl"

    def argv(seeds: str) -> list[str]:
        options = ["--families", "rooms", "--sizes", "12", "--seeds", seeds, "--cases", "1"]
        return ["sweep", "--out", str(out), *options, "--jobs", "1", "--no-progress"]

    assert cli.main(argv("0:2")) == 0
    text = capsys.readouterr().out
    assert "| rooms | 12 | improved-apf-rs | known | 2 |" in text
    assert "0 already in" in text and len(_lines(out)) == 2
    assert cli.main(argv("0:3")) == 0  # one seed more
    text = capsys.readouterr().out
    assert "2 already in" in text and "1 run in" in text
    assert [r["seed"] for r in _lines(out)] == [0, 1, 2]


# -------------------------------------------------------------------------- resume


def test_resume_after_a_truncated_last_line(reference, tmp_path):
    ref_path, ref_rows = reference
    lines = ref_path.read_bytes().splitlines(keepends=True)
    out = tmp_path / "cut.jsonl"
    out.write_bytes(b"".join(lines[:3]) + lines[3][: len(lines[3]) // 2])  # a write cut short
    report = run_sweep(SweepConfig(**SMALL), out)
    assert (report.skipped, report.done, report.dropped_tail) == (3, 3, len(lines[3]) // 2)
    rows = _lines(out)
    assert len(rows) == 6 and len({key_of(r) for r in rows}) == 6  # no duplicates
    assert _by_key(rows) == _by_key(ref_rows)


def test_an_interrupted_sweep_keeps_complete_lines_and_resumes(reference, tmp_path):
    _, ref_rows = reference
    out = tmp_path / "stop.jsonl"

    def stop_after_two(done, todo, row):
        if done == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(SweepConfig(**SMALL), out, progress=stop_after_two)
    assert len(_lines(out)) == 2
    report = run_sweep(SweepConfig(**SMALL), out)
    assert (report.skipped, report.done) == (2, 4)
    assert _by_key(_lines(out)) == _by_key(ref_rows)


def test_rows_of_other_settings_are_refused(reference, tmp_path):
    ref_path, _ = reference
    out = tmp_path / "mixed.jsonl"
    out.write_bytes(ref_path.read_bytes())
    with pytest.raises(SweepError, match=r"cases=1 .*cases=2") as err:
        run_sweep(SweepConfig(**{**SMALL, "cases": 2}), out)
    assert err.value.option == "--out"
    assert out.read_bytes() == ref_path.read_bytes()  # untouched
    # rows of the other mode do not clash: a run-mode sweep may share the file
    cfg = SweepConfig(**{**SMALL, "families": ("forest",), "seeds": (0, 1), "mode": "run"})
    assert cfg.settings() != SweepConfig(**SMALL).settings()
    assert len(cfg.worlds()) == 1


# -------------------------------------------------------------------------- shards


def test_shards_partition_the_grid(reference, tmp_path):
    _, ref_rows = reference
    parts = []
    for i in (0, 1):
        out = tmp_path / f"shard{i}.jsonl"
        run_sweep(SweepConfig(**SMALL, shard=(i, 2)), out)
        parts.append(_by_key(_lines(out)))
    assert parts[0] and parts[1] and not set(parts[0]) & set(parts[1])
    assert {**parts[0], **parts[1]} == _by_key(ref_rows)
    rows, notes = read_rows([tmp_path / "shard0.jsonl", tmp_path / "shard1.jsonl"])
    assert _by_key(rows) == _by_key(ref_rows) and notes == []


# ---------------------------------------------------------------------- executors


@pytest.fixture(scope="module")
def ray_session():
    """One local Ray instance for the module (its workers are slow to start)."""
    ray = pytest.importorskip("ray")
    # address="local": a new instance, even where a cluster runs (or a stale file names one)
    ray.init(address="local", num_cpus=2, include_dashboard=False, logging_level="WARNING")
    yield ray
    ray.shutdown()


def test_a_local_pool_and_ray_give_the_rows_of_this_process(reference, tmp_path, ray_session):
    _, ref_rows = reference
    pool = run_sweep(SweepConfig(**SMALL), tmp_path / "pool.jsonl", jobs=2)
    assert pool.executor == "local pool of 2"
    on_ray = run_sweep(SweepConfig(**SMALL), tmp_path / "ray.jsonl", ray="auto")
    assert on_ray.executor.startswith("Ray")
    assert ray_session.is_initialized()  # the caller's connection is left open
    for name in ("pool", "ray"):
        rows = _lines(tmp_path / f"{name}.jsonl")
        assert len(rows) == 6
        assert _by_key(rows) == _by_key(ref_rows), name


# ------------------------------------------------------------------------ run mode


def test_run_mode_drives_the_cases_in_mujoco(tmp_path):
    cfg = SweepConfig(
        families=("forest",),
        sizes=(12.0,),
        seeds=(0, 1),
        cases=1,
        mode="run",
        knowledge=("known", "partial"),
    )
    report = run_sweep(cfg, tmp_path / "run.jsonl")
    known, partial = (r["cases"][0] for r in report.rows)
    for case in (known, partial):
        assert case["success"] and case["reason"] == ""
        assert not case["collided"] and case["contacts"] == []  # MuJoCo's contacts
        assert case["control_steps"] > 0 and case["sim_time_s"] > 0
        assert case["min_clearance_m"] > 0
        # the episode ends within goal_tol (0.1 m) of the goal
        assert case["driven_length_m"] >= case["optimal_m"] - 0.1
    assert known["n_plans"] == 1 and known["replan_ms_median"] is None
    assert partial["n_plans"] > 1 and partial["replan_ms_median"] > 0  # replanned each step
    table = summary_markdown(report.rows)
    assert "Run mode (MuJoCo):" in table and "| forest | 12 | improved-apf-rs | partial |" in table


# ------------------------------------------------------------------------- summary


def test_the_summary_has_a_row_per_family(reference, tmp_path, capsys):
    ref_path, rows = reference
    summary = summarize(rows)
    assert [s["family"] for s in summary] == ["maze", "rooms", "forest"]
    for s in summary:
        mine = [r for r in rows if r["family"] == s["family"]]
        assert (s["worlds"], s["cases"]) == (2, 2)
        assert s["successes"] == sum(c["success"] for r in mine for c in r["cases"])
        ratios = [c["ratio"] for r in mine for c in r["cases"] if c["success"]]
        assert s["ratio_max"] == pytest.approx(max(ratios))
    md, png = tmp_path / "s.md", tmp_path / "s.png"
    argv = ["sweep-summary", str(ref_path), "--md", str(md)]
    if _have("matplotlib"):
        argv += ["--plot", str(png)]
    assert cli.main(argv) == 0
    text = capsys.readouterr().out
    for family in ("maze", "rooms", "forest"):
        assert f"| {family} | 12 | improved-apf-rs | known | 2 |" in text
    assert md.read_text() in text
    if _have("matplotlib"):
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _have(module: str) -> bool:
    import importlib.util

    return importlib.util.find_spec(module) is not None


# --------------------------------------------------------------------- bad options

BAD = [
    (["--seeds", "5:3"], "--seeds"),
    (["--seeds", "x"], "--seeds"),
    (["--seeds", "-1:2"], "--seeds"),
    (["--shard", "2/2"], "--shard"),
    (["--shard", "-1/2"], "--shard"),
    (["--shard", "1"], "--shard"),
    (["--families", "moon"], "--families"),
    (["--planners", "rrt"], "--planners"),
    (["--knowledge", "psychic"], "--knowledge"),
    (["--knowledge", "unknown"], "--knowledge"),  # plan mode: the static map only
    (["--mode", "run", "--knowledge", "unknown", "--planners", "bidirectional-apf"], "--planners"),
    (["--jobs", "0"], "--jobs"),
    (["--sizes", "1"], "--sizes"),
    (["--ray", ""], "--ray"),
    (["--movers", "2"], "--movers"),  # plan mode: the static map only
    (["--mode", "run", "--movers", "-1"], "--movers"),
    (["--mode", "run", "--movers", "99"], "--movers"),
]


@pytest.mark.parametrize(("extra", "needle"), BAD, ids=[" ".join(a) for a, _ in BAD])
def test_bad_options_exit_2_naming_the_option(extra, needle, tmp_path, capsys):
    out = tmp_path / "never.jsonl"
    assert cli.main(["sweep", "--out", str(out), *extra]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1 and needle in err, err
    assert not out.exists()


def test_bad_outputs_exit_2_naming_out(reference, tmp_path, capsys):
    ref_path, _ = reference
    garbage = tmp_path / "garbage.jsonl"
    garbage.write_text('{"not": "a sweep"}\n')
    other = tmp_path / "other.jsonl"
    other.write_bytes(ref_path.read_bytes())
    folder = tmp_path / "folder.jsonl"
    folder.mkdir()
    cases = [
        (tmp_path / "x.json", "extension"),
        (folder, "directory"),
        (garbage, "line 1 is not a sweep row"),
        (other, "cases=1"),  # written by a sweep of other settings
    ]
    for out, needle in cases:
        argv = ["sweep", "--out", str(out), "--families", "maze", "--sizes", "12", "--cases", "2"]
        assert cli.main(argv) == 2
        err = capsys.readouterr().err
        assert err.startswith("error: --out") and err.count("\n") == 1, err
        assert needle in err, err
    assert garbage.read_text() == '{"not": "a sweep"}\n' and not (tmp_path / "x.json").exists()
    assert cli.main(["sweep-summary", str(tmp_path / "missing.jsonl")]) == 2
    assert "missing.jsonl" in capsys.readouterr().err


# ------------------------------------------------------------------------- Ctrl-C


def _children(pid: int) -> set[int]:
    """Every descendant of ``pid`` (Linux /proc)."""
    parents: dict[int, int] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                stat = Path(f"/proc/{entry}/stat").read_text()
            except OSError:
                continue
            parents[int(entry)] = int(stat.rsplit(")", 1)[1].split()[1])
    out, frontier = set(), {pid}
    while frontier:
        frontier = {p for p, pp in parents.items() if pp in frontier} - out
        out |= frontier
    return out


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_ctrl_c_keeps_complete_lines_and_ends_the_pool(reference, tmp_path):
    out = tmp_path / "ctrl-c.jsonl"
    argv = [sys.executable, "-m", "apf_mujoco", "sweep", "--out", str(out), "--sizes", "12"]
    argv += ["--seeds", "0:200", "--cases", "1", "--jobs", "2", "--no-progress"]
    proc = subprocess.Popen(
        argv,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        start_new_session=True,
        # SIGINT at its default, even where this run inherited it ignored (a
        # shell's background job): the sweep keeps an ignored signal ignored
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        # events, not clocks: the first line (the workers may first compile the
        # kernels, for minutes on a loaded machine), then the end
        _wait_until(lambda: out.exists() and out.stat().st_size, proc, "no line written")
        workers = _children(proc.pid)
        assert workers, "the pool has no workers"
        os.killpg(proc.pid, signal.SIGINT)  # what a terminal's Ctrl-C does
        _, err = proc.communicate(timeout=SIGNAL_LIMIT_S)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    text = err.decode()
    assert text.count("\n") == 1 and "interrupted" in text and "resume" in text, text
    rows = _lines(out)  # every line complete
    assert 1 <= len(rows) < 1000 and len({key_of(r) for r in rows}) == len(rows)
    _wait_until(lambda: not any(alive(p) for p in workers), None, "pool workers left running")


#: Seconds the signal tests wait for an event (generous: a busy machine, a cold cache).
SIGNAL_LIMIT_S = 600.0


def _wait_until(ready, proc: subprocess.Popen | None, failure: str) -> None:
    """Poll until ``ready()``; fail with ``failure`` after :data:`SIGNAL_LIMIT_S`
    or when ``proc`` ends first."""
    deadline = time.monotonic() + SIGNAL_LIMIT_S
    while not ready():
        if proc is not None and proc.poll() is not None:
            pytest.fail(f"{failure}: the sweep ended first: {proc.communicate()}")
        assert time.monotonic() < deadline, f"{failure} after {SIGNAL_LIMIT_S} s"
        time.sleep(0.05)


def test_movers_are_driven_and_recorded(tmp_path):
    """``--movers``: the worlds get moving cylinders across their ways, the
    setting is in every row (and absent at 0, so older files stay resumable),
    and the run records say how the cases ended."""
    cfg = SweepConfig(
        families=("rooms",), sizes=(12.0,), seeds=(1, 2), cases=1, mode="run",
        knowledge=("unknown",), movers=2,
    )  # fmt: skip
    assert "movers" not in SweepConfig(**SMALL).settings()
    report = run_sweep(cfg, tmp_path / "movers.jsonl")
    (row,) = report.rows
    assert row["settings"]["movers"] == 2
    (case,) = row["cases"]
    assert case["success"] and not case["collided"], case["reason"]
    assert case["wall_rules"] and case["stood_still_s"] < 1.0
    assert case["goal_winding_deg"] >= 0.0
