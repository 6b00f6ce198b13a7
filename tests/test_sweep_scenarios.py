"""``apf-mujoco sweep --scenarios FILE ...``: the user's own scenario files as families.

Two small scenario files are written by ``apf-mujoco import-map`` from tiny
MovingAI grids; a sweep over them must give a row per (file, planner, knowledge)
holding every case of the file, skip them on a rerun, split them among shards,
give the same rows in a local pool and on Ray, and be read by ``sweep-summary``.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from apf_mujoco import cli
from apf_mujoco.bench.sweep import (
    SweepConfig,
    SweepError,
    comparable,
    key_of,
    read_rows,
    run_sweep,
    summary_markdown,
)
from apf_mujoco.bench.sweep.rows import row_problem
from apf_mujoco.planning.scenario import load_scenario

MAZE = "type octile\nheight 7\nwidth 9\nmap\n" + "\n".join(
    [".........", ".@@@@@@@.", ".......@.", "@@@@@@.@.", ".......@.", ".@@@@@@@.", "........."]
)
BLOCKS = "type octile\nheight 6\nwidth 8\nmap\n" + "\n".join(
    ["........", "..@@....", "..@@..@.", "......@.", ".@@...@.", "........"]
)
PLANNERS = ("improved-apf-rs", "apf", "improved-apf")


def _lines(path: Path) -> list[dict]:
    raw = path.read_bytes()
    assert raw.endswith(b"\n")
    return [json.loads(line) for line in raw.splitlines()]


def _by_key(rows) -> dict:
    return {key_of(r): comparable(r) for r in rows}


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> tuple[Path, Path]:
    """maze.yaml (2 cases) and blocks.yaml (3 cases), written by import-map."""
    from apf_mujoco.planning.planners import warm_up

    warm_up()
    folder = tmp_path_factory.mktemp("maps")
    out = []
    for name, text, n in (("maze", MAZE, 2), ("blocks", BLOCKS, 3)):
        (folder / f"{name}.map").write_text(text + "\n")
        argv = ["import-map", str(folder / f"{name}.map"), "--random-cases", str(n)]
        assert cli.main([*argv, "--out", str(folder / f"{name}.yaml")]) == 0
        out.append(folder / f"{name}.yaml")
    return out[0], out[1]


def _config(files, **kw) -> SweepConfig:
    return SweepConfig(
        **{"families": (), "scenarios": tuple(map(str, files)), "planners": PLANNERS, **kw}
    )


@pytest.fixture(scope="module")
def reference(files, tmp_path_factory) -> tuple[Path, list[dict]]:
    """The sweep of both files x three planners, in this process."""
    out = tmp_path_factory.mktemp("ref") / "ref.jsonl"
    report = run_sweep(_config(files), out)
    assert report.done == 6 and report.skipped == 0
    return out, _lines(out)


def test_every_case_of_every_file_is_a_record(files, reference):
    _, rows = reference
    assert len(rows) == 6 and all(row_problem(r) is None for r in rows)
    for path in files:
        scn = load_scenario(path)
        mine = [r for r in rows if r["family"] == f"file:{path.stem}"]
        assert sorted(r["planner"] for r in mine) == sorted(PLANNERS)
        for r in mine:
            assert [c["case"] for c in r["cases"]] == [c.name for c in scn.cases]
            assert [tuple(c["start"]) for c in r["cases"]] == [c.start for c in scn.cases]
            assert r["size"] == max(scn.world_size) and r["seed"] == 0
            assert r["knowledge"] == "known" and r["mode"] == "plan"
            assert r["scenario_file"] == str(path) and len(r["scenario_sha256"]) == 64
            assert r["obstacles"] == len(scn.obstacles) and not r.get("error")
    ok = [c for r in rows if r["planner"] == "improved-apf-rs" for c in r["cases"]]
    assert len(ok) == 5 and all(c["success"] and c["ratio"] >= 1 - 1e-9 for c in ok)


def test_a_rerun_skips_the_files_worlds(files, reference, tmp_path):
    ref_out, ref_rows = reference
    out = tmp_path / "again.jsonl"
    out.write_bytes(ref_out.read_bytes())
    report = run_sweep(_config(files), out)
    assert (report.done, report.skipped, report.total) == (0, 6, 6)
    assert out.read_bytes() == ref_out.read_bytes()
    # a new planner later: only its worlds run, into the same file
    wider = _config(files, planners=(*PLANNERS, "bidirectional-apf-rs"))
    report = run_sweep(wider, out)
    assert (report.done, report.skipped) == (2, 6)
    assert _by_key(_lines(out)[:6]) == _by_key(ref_rows)


def test_shards_partition_the_files_worlds(files, reference, tmp_path):
    _, ref_rows = reference
    parts = []
    for i in range(3):
        out = tmp_path / f"shard{i}.jsonl"
        report = run_sweep(_config(files, shard=(i, 3)), out)
        parts.append(_by_key(_lines(out)) if report.total else {})
    assert sum(map(len, parts)) == 6
    assert all(not set(a) & set(b) for j, a in enumerate(parts) for b in parts[j + 1 :])
    assert {k: v for p in parts for k, v in p.items()} == _by_key(ref_rows)


def test_files_and_generated_families_together(files, tmp_path):
    """Generated worlds go x sizes x seeds; the files' do not."""
    cfg = _config(
        files, families=("maze",), sizes=(12.0,), seeds=(0, 2), cases=1, planners=("apf",)
    )
    assert cfg.grid_size() == 4
    assert [k.family for k in cfg.grid()] == ["file:maze", "file:blocks", "maze", "maze"]
    rows = run_sweep(cfg, tmp_path / "mixed.jsonl").rows
    assert [len(r["cases"]) for r in rows] == [2, 3, 1, 1]
    assert all("scenario_file" not in r for r in rows[2:])


def test_the_summary_reads_the_files_rows(reference, tmp_path, capsys):
    ref_out, ref_rows = reference
    rows, notes = read_rows([ref_out])
    assert _by_key(rows) == _by_key(ref_rows) and notes == []
    text = summary_markdown(rows)
    assert "| file:blocks | 8 | improved-apf-rs | known | 1 | 3/3 (100 %)" in text
    assert "| file:maze | 9 | improved-apf-rs | known | 1 | 2/2 (100 %)" in text
    assert "Scenario files: file:blocks (" in text
    assert cli.main(["sweep-summary", str(ref_out), "--md", str(tmp_path / "s.md")]) == 0
    assert "file:maze" in capsys.readouterr().out and "file:maze" in (tmp_path / "s.md").read_text()


def test_the_command_line_runs_the_files(files, reference, tmp_path, capsys):
    ref_out, _ = reference
    out = tmp_path / "cli.jsonl"
    out.write_bytes(ref_out.read_bytes())
    argv = ["sweep", "--out", str(out), "--scenarios", *map(str, files), "--jobs", "1"]
    assert cli.main([*argv, "--planners", *PLANNERS, "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "6 worlds; 6 already in" in text and "file:maze" in text


def test_a_changed_file_is_refused_on_resume(files, reference, tmp_path, capsys):
    ref_out, _ = reference
    out = tmp_path / "changed.jsonl"
    out.write_bytes(ref_out.read_bytes())
    changed = tmp_path / "maze.yaml"
    changed.write_text(files[0].read_text() + "# edited\n")
    with pytest.raises(SweepError, match=r"--scenarios: .*maze\.yaml.* were run from"):
        run_sweep(_config([changed, files[1]]), out)
    assert out.read_bytes() == ref_out.read_bytes()


@pytest.mark.parametrize(
    "write, argv_files, needle",
    [
        (
            {"bad.yaml": "format: 1\nname: b\nworld: {size: [10, -1]}\ncases: []\n"},
            ["bad.yaml"],
            "--scenarios: {d}/bad.yaml: world.size",
        ),
        ({}, ["nothere.yaml"], "--scenarios: {d}/nothere.yaml: file not found"),
        (
            {"a/maze.yaml": None, "b/maze.yaml": None},
            ["a/maze.yaml", "b/maze.yaml"],
            "would both be the family file:maze",
        ),
    ],
)
def test_bad_files_are_one_error_before_any_work(
    files, tmp_path, capsys, write, argv_files, needle
):
    for name, text in write.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(files[0].read_text() if text is None else text)
    out = tmp_path / "o.jsonl"
    argv = ["sweep", "--out", str(out), "--scenarios", *(str(tmp_path / f) for f in argv_files)]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle.format(d=tmp_path) in err, err
    assert "Traceback" not in err and not out.exists()


def test_a_file_row_must_name_its_file():
    row = {
        "sweep_format": 1,
        "mode": "plan",
        "family": "file:maze",
        "size": 9.0,
        "seed": 0,
        "planner": "apf",
        "knowledge": "known",
        "settings": {},
        "cases": [],
    }
    assert row_problem(row) == "scenario_file: expected a string, got null"
    row["scenario_file"] = "maze.yaml"
    assert row_problem(row).startswith("scenario_sha256: expected 64 hexadecimal digits")
    row["scenario_sha256"] = "0" * 64
    assert row_problem(row) is None
    assert row_problem({**row, "family": "file:"}).startswith("family: expected file:<name>")
    assert row_problem({**row, "family": "maze2"}).startswith("family: unknown")


def test_run_mode_gives_the_files_cases_the_sweeps_knowledge(files, tmp_path):
    cfg = SweepConfig(
        families=(),
        scenarios=(str(files[0]),),
        mode="run",
        knowledge=("unknown",),
        optimum="none",
        time_limit=60.0,
    )
    (row,) = run_sweep(cfg, tmp_path / "run.jsonl").rows
    assert row["family"] == "file:maze" and row["knowledge"] == "unknown"
    assert len(row["cases"]) == 2 and row_problem(row) is None
    # replanned from the rangefinders every step: many plans, not the one of a known map
    assert all(c["n_plans"] > 1 for c in row["cases"]), [c["n_plans"] for c in row["cases"]]


def test_a_local_pool_gives_the_rows_of_this_process(files, reference, tmp_path):
    _, ref_rows = reference
    report = run_sweep(_config(files), tmp_path / "pool.jsonl", jobs=2)
    assert report.executor == "local pool of 2"
    assert _by_key(_lines(tmp_path / "pool.jsonl")) == _by_key(ref_rows)


def test_ray_gives_the_rows_of_this_process(files, reference, tmp_path):
    ray = pytest.importorskip("ray")
    _, ref_rows = reference
    ray.init(address="local", num_cpus=2, include_dashboard=False, logging_level="WARNING")
    try:
        report = run_sweep(_config(files), tmp_path / "ray.jsonl", ray="auto")
    finally:
        ray.shutdown()
    assert report.executor.startswith("Ray")
    assert _by_key(_lines(tmp_path / "ray.jsonl")) == _by_key(ref_rows)
