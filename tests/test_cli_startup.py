"""The command line builds the parser of the command it runs alone: a one-case
``plan`` imports neither the sweep's modules nor the replanner's (some 80 ms
of its start), and parses as the parser of every command does."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from apf_mujoco import cli

_NOT_FOR_PLAN = ("apf_mujoco.bench.sweep", "apf_mujoco.planning.replanning", "apf_mujoco.cli.run")


def test_a_plan_imports_neither_the_sweep_nor_the_replanner(tmp_path):
    argv = ["plan", "paper_like", "--case", "c1", "--json", str(tmp_path / "r.json")]
    script = (
        "import json, sys\n"
        "from apf_mujoco.cli import main\n"
        f"status = main({argv!r})\n"
        f"print(json.dumps([status, [m for m in {_NOT_FOR_PLAN!r} if m in sys.modules]]))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=600, check=True
    )
    status, loaded = json.loads(out.stdout.strip().splitlines()[-1])
    assert status == 0 and loaded == []
    assert json.loads((tmp_path / "r.json").read_text())[0]["success"] is True


@pytest.mark.parametrize(
    "argv",
    [
        ["plan", "paper_like", "--case", "c2", "--planner", "apf", "--rules", "paper"],
        ["plan", "s.yaml", "--case", "-.5,-0.5,2,0.5", "--frame", "map"],
        ["run", "paper_like", "--case", "c1", "--knowledge", "unknown"],
        ["import-map", "m.pgm", "--out", "o.yaml"],
        ["sweep", "--out", "s.jsonl"],
        ["sweep-summary", "a.jsonl"],
    ],
)
def test_the_commands_own_parser_parses_as_the_whole_one(argv):
    whole = vars(cli.build_parser().parse_args(argv))
    own = vars(cli.build_parser(argv[0]).parse_args(argv))
    assert own.keys() == whole.keys()
    assert {k: v for k, v in own.items() if k != "func"} == {
        k: v for k, v in whole.items() if k != "func"
    }
    assert own["func"] is whole["func"]


@pytest.mark.parametrize(
    ("argv", "says"),
    [
        (["plan"], "the following arguments are required: scenario"),
        (["plan", "s.yaml", "--planner", "nope"], "argument --planner"),
        (["bogus"], "invalid choice: 'bogus'"),
    ],
)
def test_usage_errors_are_the_same_one_line(argv, says, capsys):
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert says in err and len(err.strip().splitlines()) == 1
