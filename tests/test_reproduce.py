"""The reproduction of the paper's evaluation (Figs. 13-17, 22-26) and the OMPL peers.

One fast reproduction runs once for the module, over an old results folder; the
checks read what it wrote. Determinism is checked on a tiny run, once in-process
and once with two workers; the tiny run also serves the checks of ``--scenarios``
and of an interrupted run.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from apf_mujoco import scenarios
from apf_mujoco.bench import peers, report
from apf_mujoco.bench.reproduce import (
    FIGURES,
    PAPER,
    PEER_LABELS,
    RunConfig,
    machine_description,
    main,
    reproduce,
    run_config,
    scenario_file,
    summary_table,
    without_timing,
)
from apf_mujoco.bench.reproduce import jobs as reproduce_jobs
from apf_mujoco.planning.scenario import Box, load_scenario
from apf_mujoco.planning.world import WorldView

PNG = b"\x89PNG\r\n\x1a\n"
TOL = 1e-6
#: What an earlier run wrote to results.json (reproduce replaces only its own output).
OLD_JSON = json.dumps(
    {"meta": {"paper": "old", "package_version": "0"}, "figures": [], "stale": True}
).encode()


def _old_results(out: Path) -> dict[str, bytes]:
    """Make ``out`` an old results folder; its files by name."""
    out.mkdir()
    files = {"results.json": OLD_JSON, "results.md": b"# old\n", FIGURES[0]: PNG}
    for name, content in files.items():
        (out / name).write_bytes(content)
    return files


def _contents(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in folder.iterdir()}


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    out = tmp_path_factory.mktemp("reproduce") / "results"
    _old_results(out)
    reproduce(out, fast=True, workers=2, progress=False)
    return out, json.loads((out / "results.json").read_text())


def _tiny(seed: int = 3) -> RunConfig:
    """A run of seconds: one static case, one moving target, two parameter values."""
    return dataclasses.replace(
        run_config(fast=True, seed=seed),
        static_cases=("c3",),
        moving_cases=("d2",),
        repeats=1,
        cold_repeats=1,
        rrtconnect_runs=2,
        rrtstar_budget_s=0.005,
        equal_time_runs=1,
        param_cases=("c3",),
        param_values=(("k", (0.3, 0.6)),),
    )


def _finite(x: Any) -> bool:
    return isinstance(x, (int, float)) and math.isfinite(x)


# --------------------------------------------------------------------------- outputs


def test_every_table_and_figure_is_written(run: tuple[Path, dict[str, Any]]) -> None:
    out, data = run
    for name in FIGURES:
        f = out / name
        assert f.is_file(), name
        assert f.read_bytes()[:8] == PNG, name
        assert f.stat().st_size > 1024, name
    assert data["figures"] == list(FIGURES)
    md = (out / "results.md").read_text()
    for title in ("Figs. 13-15", "At equal time", "Fig. 17", "Figs. 22-24", "Figs. 25-26"):
        assert title in md
    for name in FIGURES:
        assert f"({name})" in md  # every figure is linked from the tables
    assert "32.12" in md and "20.06" in md  # the paper's means stand beside ours


def test_an_old_results_folder_is_replaced_whole(run: tuple[Path, dict[str, Any]]) -> None:
    out, data = run
    assert sorted(p.name for p in out.iterdir()) == sorted(["results.md", "results.json", *FIGURES])
    assert "stale" not in data and (out / "results.md").read_bytes() != b"# old\n"
    assert [p.name for p in out.parent.iterdir()] == ["results"]  # no temporary folder left
    assert out.stat().st_mode & 0o777 == 0o777 & ~_umask()  # not mkdtemp's 0700


def test_the_packaged_scenarios_are_the_default(run: tuple[Path, dict[str, Any]]) -> None:
    _, data = run
    assert data["static"]["file"] == "paper_like.yaml"
    assert data["moving"]["file"] == "dynamic.yaml"
    cfg = run_config(fast=True)
    assert cfg.scenario_dir is None
    assert cfg.static_file == scenarios.path("paper_like")
    assert cfg.moving_file == scenarios.path("dynamic")


def test_header_names_the_run(run: tuple[Path, dict[str, Any]]) -> None:
    _, data = run
    meta = data["meta"]
    assert meta["seed"] == 0 and meta["fast"] is True and meta["workers"] == 2
    assert meta["machine"] == machine_description()
    assert meta["package_version"] and meta["date"] and meta["wall_time_s"] > 0


def test_static_cases(run: tuple[Path, dict[str, Any]]) -> None:
    _, data = run
    cases = data["static"]["cases"]
    assert [c["case"] for c in cases] == ["c1", "c2", "c3"]
    for c in cases:
        ours = c["planners"]
        assert ours["improved-apf-rs"]["success"] and ours["improved-apf"]["success"]
        # RS only ever shortens the APF point sequence
        assert ours["improved-apf-rs"]["length_m"] <= ours["improved-apf"]["length_m"] + 1e-9
        rs = ours["improved-apf-rs"]
        assert rs["length_m"] <= rs["apf_length_m"] + 1e-9
        for p, row in ours.items():
            assert row["plan_time_ms"] > 0 and row["plan_time_cold_ms"] > 0, p
            if row["success"]:
                assert row["ratio"] >= 1 - TOL, (c["case"], p)
                assert row["ratio"] == pytest.approx(row["length_m"] / c["shortest_m"])


def test_peers_are_never_shorter_than_the_optimum(run: tuple[Path, dict[str, Any]]) -> None:
    _, data = run
    assert data["static"]["peers"]["available"]
    for c in data["static"]["cases"]:
        for k in PEER_LABELS:
            row = c["peers"][k]
            assert row["successes"] >= 1, (c["case"], k)
            assert row["ratio"] >= 1 - TOL and row["min_ratio"] >= 1 - TOL, (c["case"], k)
            for length in row["lengths_m"]:
                assert length / c["shortest_m"] >= 1 - TOL
    eq = data["equal_time"]
    assert eq["runs"] == sum(c["runs"] for c in eq["cases"])
    for c, st in zip(eq["cases"], data["static"]["cases"], strict=True):
        assert c["budget_ms"] >= 1.0
        assert c["budget_ms"] >= st["planners"]["improved-apf-rs"]["plan_time_ms"]
        for length in c["lengths_m"]:
            assert length / st["shortest_m"] >= 1 - TOL


def test_means_follow_from_the_cases(run: tuple[Path, dict[str, Any]]) -> None:
    _, data = run
    st = data["static"]
    means = st["means"]
    rows = {p: [c["planners"][p] for c in st["cases"]] for p in st["cases"][0]["planners"]}
    rows |= {k: [c["peers"][k] for c in st["cases"]] for k in PEER_LABELS}
    for key, per_case in rows.items():
        ok = [r for r in per_case if r["success"]]
        m = means[key]
        assert m["cases"] == len(per_case) and m["successes"] == len(ok), key
        assert m["plan_time_ms"] == pytest.approx(np.mean([r["plan_time_ms"] for r in per_case]))
        if ok:
            assert m["length_m"] == pytest.approx(np.mean([r["length_m"] for r in ok])), key
            assert m["ratio"] == pytest.approx(np.mean([r["ratio"] for r in ok])), key
            assert m["max_ratio"] == pytest.approx(max(r["ratio"] for r in ok)), key
        else:
            assert m["length_m"] is None  # NaN is written as null
    assert means["shortest_m"] == pytest.approx(np.mean([c["shortest_m"] for c in st["cases"]]))
    assert st["paper"] == PAPER
    text = summary_table(data)
    assert "32.12 m, 2.1 ms" in text and "20.06 m, 3.6 ms" in text
    assert f"{means['improved-apf-rs']['length_m']:.2f}" in text


def test_moving_targets_are_caught(run: tuple[Path, dict[str, Any]]) -> None:
    _, data = run
    cases = data["moving"]["cases"]
    assert cases, "the fast run drives one moving-target case"
    for c in cases:
        for p, r in c["planners"].items():
            assert r["n_control_steps"] > 0, (c["case"], p)
            assert r["success"], (c["case"], p, r["reason"])


def test_parameter_study_and_bidirectional(run: tuple[Path, dict[str, Any]]) -> None:
    _, data = run
    studies = data["parameters"]["studies"]
    assert set(studies) == {"k", "eta", "rho0"}
    for param, study in studies.items():
        assert len(study["values"]) == 3
        assert len(study["length_m"]) == 6  # 2 planners x 3 cases
        for key, lengths in study["length_m"].items():
            assert len(lengths) == 3
            for length, ok in zip(lengths, study["success"][key], strict=True):
                assert (length is not None) == ok, (param, key)
        for case in data["parameters"]["cases"]:  # RS never lengthens, whatever the parameter
            for a, b in zip(
                study["length_m"][f"improved-apf-rs {case}"],
                study["length_m"][f"improved-apf {case}"],
                strict=True,
            ):
                if a is not None and b is not None:
                    assert a <= b + 1e-9
    for b in data["bidirectional"]["cases"]:
        assert b["bidirectional_m"] <= b["one_way_m"] + 1e-9  # the shorter of two is kept
        assert b["length_ratio"] <= 1 + 1e-9 and b["time_ratio"] > 0


# ----------------------------------------------------------------------- determinism


def test_same_seed_same_numbers_whatever_the_workers(tmp_path: Path) -> None:
    tiny = _tiny()
    a = reproduce(tmp_path / "a", workers=1, progress=False, config=tiny)
    b = reproduce(tmp_path / "b", workers=2, progress=False, config=tiny)
    ja = json.loads((tmp_path / "a" / "results.json").read_text())
    jb = json.loads((tmp_path / "b" / "results.json").read_text())
    assert without_timing(ja) == without_timing(jb)
    assert without_timing(ja)["static"]["cases"][0]["peers"]["RRTConnect"]["lengths_m"]
    assert a["meta"]["seed"] == b["meta"]["seed"] == 3


# ------------------------------------------------------------------------------- CLI


def test_main_rejects_bad_arguments(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--workers", "0", "--out", str(tmp_path)]) == 2
    assert main(["--fast"]) == 2  # --out is required
    assert main(["--out", str(tmp_path), "--bogus"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 3 and all(line.startswith("error: ") for line in err.splitlines())
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    assert main(["--out", str(blocker), "--fast"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not a directory" in err


def test_help_shows_the_defaults(capsys: pytest.CaptureFixture[str]) -> None:
    from apf_mujoco.bench import random_worlds

    assert main(["--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())  # unwrapped
    assert "worker processes (default: 2)" in text
    assert "random seed (default: 0)" in text
    assert "(default: False)" in text  # --fast, --no-progress
    assert "(default: the scenarios packaged with apf_mujoco)" in text
    assert "(default: None)" not in text  # --out is required, --scenarios says what None means
    assert random_worlds.main(["--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    for default in ("5-40", "20 20", "yes", "known", "200", "1", "0"):
        assert f"(default: {default})" in text, default


def test_a_folder_that_is_not_results_is_never_replaced(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "notes.txt").write_text("mine")
    assert main(["--out", str(tmp_path), "--fast"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no results.json" in err
    assert _contents(tmp_path) == {"notes.txt": b"mine"}


# ---------------------------------------------------------------------- --scenarios


def test_scenarios_are_read_from_the_folder_given(tmp_path: Path) -> None:
    folder = tmp_path / "mine"
    folder.mkdir()
    for name, new_name in (("paper_like", "static-copy"), ("dynamic", "moving-copy")):
        line = f"name: {load_scenario(name).name}\n"
        text = scenarios.path(name).read_text(encoding="utf-8")
        assert text.count(line) == 1
        text = text.replace(line, f"name: {new_name}\n")
        (folder / f"{name}.yaml").write_text(text, encoding="utf-8")
    data = reproduce(
        tmp_path / "out", workers=1, progress=False, config=_tiny(), scenario_dir=folder
    )
    assert data["static"]["scenario"] == "static-copy"
    assert data["moving"]["scenario"] == "moving-copy"
    md = (tmp_path / "out" / "results.md").read_text()
    assert summary_table(data).startswith("static-copy: means over 1 static cases")
    assert "`paper_like.yaml`, 1 cases" in md


def test_bad_scenarios_folder_is_one_error_before_any_work(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    assert main(["--out", str(out), "--scenarios", str(tmp_path / "missing")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--scenarios" in err and "not a folder" in err
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["--out", str(out), "--fast", "--scenarios", str(empty)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "paper_like.yaml" in err and "not found" in err
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["empty"]


def test_scenarios_dot_without_the_files_is_the_error_of_its_absolute_path(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """``--scenarios .`` once named ``paper_like.yaml`` relative to nothing, which loaded
    the packaged scenario instead (exit 0); now it is refused as its absolute path is."""
    from apf_mujoco.bench.reproduce import command

    def never(*args: object, **kwargs: object) -> None:
        raise AssertionError("the reproduction ran")

    monkeypatch.setattr(command, "reproduce", never)
    monkeypatch.chdir(tmp_path)
    errors = []
    for folder in (".", str(tmp_path)):
        assert main(["--out", str(tmp_path / "out"), "--fast", "--scenarios", folder]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "paper_like.yaml and dynamic.yaml not found" in err, err
        errors.append(err.replace(repr(folder), "FOLDER"))
    assert errors[0] == errors[1]
    (tmp_path / "paper_like.yaml").write_text(scenarios.path("paper_like").read_text())
    assert main(["--out", str(tmp_path / "out"), "--scenarios", "."]) == 2
    err = capsys.readouterr().err
    assert "dynamic.yaml not found" in err and "paper_like.yaml" not in err.split("(")[0]


# ------------------------------------------------------------------------ interrupts


def _interrupt(*args: object, **kwargs: object) -> None:
    raise KeyboardInterrupt


@pytest.mark.parametrize(
    ("module", "where"),
    [(reproduce_jobs, "_job_static"), (report, "markdown")],  # while running; while writing
)
def test_an_interrupted_run_leaves_the_old_results(
    module: Any, where: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "results"
    before = _old_results(out)
    drawn_in: list[Path] = []
    figures = report.figures

    def spy(folder: Path, *args: Any) -> list[str]:
        drawn_in.append(folder)
        return figures(folder, *args)

    monkeypatch.setattr(report, "figures", spy)
    monkeypatch.setattr(module, where, _interrupt)
    with pytest.raises(KeyboardInterrupt):
        reproduce(out, workers=1, progress=False, config=_tiny())
    assert _contents(out) == before
    assert [p.name for p in tmp_path.iterdir()] == ["results"]  # the temporary folder is gone
    if where == "markdown":  # the figures had been drawn, into a folder beside ``out``
        assert len(drawn_in) == 1 and drawn_in[0].parent == out.parent and drawn_in[0] != out


def test_main_interrupted_is_one_line_and_exit_130(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "results"
    before = _old_results(out)
    monkeypatch.setattr(reproduce_jobs, "_job_optimum", _interrupt)
    assert main(["--out", str(out), "--fast", "--workers", "1", "--no-progress"]) == 130
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.count("\n") == 1 and "interrupted" in captured.err
    assert "Traceback" not in captured.err
    assert _contents(out) == before
    assert [p.name for p in tmp_path.iterdir()] == ["results"]


# ----------------------------------------------------------------------------- peers


def _wall_world() -> WorldView:
    return WorldView.from_shapes((6.0, 6.0), 0.2, [Box((3.0, 2.5), (0.4, 5.0))])


@pytest.mark.parametrize("planner", peers.PEER_PLANNERS)
def test_ompl_peer_keeps_the_clearance(planner: str) -> None:
    world = _wall_world()
    res = peers.plan_ompl(
        world, (1.0, 1.0), (5.0, 1.0), planner=planner, clearance=0.2, time_limit=0.5, seed=7
    )
    assert res.success and res.planner == planner
    assert np.allclose(res.path[0], (1.0, 1.0)) and np.allclose(res.path[-1], (5.0, 1.0))
    for a, b in zip(res.path[:-1], res.path[1:], strict=True):
        assert world.segment_clearance(a, b) >= 0.2 - 1e-9
    assert res.length == pytest.approx(float(np.hypot(*np.diff(res.path, axis=0).T).sum()))
    assert res.length > 8.0  # round the wall, not through it
    assert res.plan_time_ms > 0


def test_ompl_peer_is_seeded() -> None:
    world = _wall_world()
    a, b = (
        peers.plan_ompl(world, (1.0, 1.0), (5.0, 1.0), clearance=0.2, seed=11) for _ in range(2)
    )
    assert np.array_equal(a.path, b.path)


def test_ompl_peer_goal_closer_than_the_clearance() -> None:
    world = _wall_world()
    goal = (3.5, 5.0)  # 0.1 m from the wall's rim in C-space: exempt as an end point
    assert 0.0 < world.clearance(goal) < 0.2
    res = peers.plan_ompl(world, (1.0, 1.0), goal, clearance=0.2, seed=0)
    assert res.success


def test_ompl_missing_is_an_import_error() -> None:
    assert issubclass(peers.OMPLUnavailableError, ImportError)
    with pytest.raises(ValueError, match="unknown OMPL peer"):
        peers.plan_ompl(_wall_world(), (1.0, 1.0), (5.0, 1.0), planner="PRM", clearance=0.2)


def test_jobs_plan_with_the_scenario_tuning(tmp_path: Path) -> None:
    """The static and parameter jobs plan with the scenario file's ``tuning:``: a
    step budget of 0.05 world perimeters (16 steps) fails every improved plan of c3."""
    from apf_mujoco.bench.reproduce import jobs as rp

    text = scenario_file("paper_like").read_text(encoding="utf-8")
    (tmp_path / "paper_like.yaml").write_text(
        text + "\ntuning: {budget_perimeters: 0.05}\n", encoding="utf-8"
    )
    (tmp_path / "dynamic.yaml").write_text(
        scenario_file("dynamic").read_text(encoding="utf-8"), encoding="utf-8"
    )
    cfg = dataclasses.replace(_tiny(), scenario_dir=tmp_path)
    static = rp._job_static(dataclasses.replace(cfg, equal_time_runs=0), "c3")
    for p in ("improved-apf", "improved-apf-rs", "bidirectional-apf-rs"):
        assert static["planners"][p]["reason"] == "max_steps", p
    params = rp._job_param(cfg, "k", 0.3)
    assert all(not r["success"] and r["reason"] == "max_steps" for r in params.values())
    default = rp._job_param(_tiny(), "k", 0.3)
    assert all(r["success"] for r in default.values())


def test_families_and_both_rule_sets_are_reported(tmp_path: Path) -> None:
    """``--families``: the known-map families with both rule sets and the OMPL
    peers side by side, in families.md/json; results.md compares the rule sets."""
    from apf_mujoco.bench.families import FAMILIES
    from apf_mujoco.bench.peers import ompl_available

    data = reproduce(
        tmp_path / "r", workers=1, progress=False, config=_tiny(), families=True, fast=True
    )
    md = (tmp_path / "r" / "results.md").read_text()
    assert "Rule sets: ours and the paper's" in md
    case = data["static"]["cases"][0]
    assert set(case["rules"]) == {"ours", "paper"}
    fam = (tmp_path / "r" / "families.md").read_text()
    rows = data["families"]["summary"]
    assert {r["family"] for r in rows} == set(FAMILIES)
    labels = {r["planner"] for r in rows}
    assert any("paper" in p for p in labels) and any("ours" in p for p in labels), labels
    if ompl_available():
        assert any("RRTConnect" in p for p in labels) and any("RRTstar" in p for p in labels)
    for family in FAMILIES:
        assert f"| {family} |" in fam
    # the default rules solve every solvable case of the families
    for r in rows:
        if "ours" in r["planner"]:
            assert r["successes"] == r["solvable"], r
