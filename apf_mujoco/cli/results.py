"""How the ``plan`` and ``run`` commands report their results: the table (one line per
case, then how many reached their goal or target), the ``--json`` file, the lines
naming each output written, and the exit status."""

from __future__ import annotations

import math
import sys

from apf_mujoco.cli.parsing import EXIT_FAILED, EXIT_OK
from apf_mujoco.output import write_json


def _fmt(x: float, spec: str) -> str:
    return format(x, spec) if math.isfinite(x) else "-"


def _num(key: str, spec: str):
    def get(r: dict) -> str:
        v = r.get(key)
        return _fmt(float(v) if v is not None else math.nan, spec)

    return get


def _ok(r: dict) -> str:
    return "yes" if r["success"] else "NO"


def _reason(r: dict) -> str:
    return r["reason"] or "-"


def _rtf(r: dict) -> str:
    wall = r.get("wall_time_s")
    return _fmt(r["sim_time_s"] / wall if wall else math.nan, ".0f")


#: (header, width, cell) per column of the `plan` and `run` tables.
PLAN_COLUMNS = (
    ("case", -20, lambda r: r["case"]),
    ("ok", -4, _ok),
    ("reason", -22, _reason),
    ("length m", 9, _num("path_length", ".2f")),
    ("plan ms", 8, _num("plan_time_ms", ".2f")),
    ("prep ms", 8, _num("prepare_ms", ".1f")),
    ("min clr m", 9, _num("min_clearance", ".3f")),
)
RUN_COLUMNS = (
    ("case", -18, lambda r: r["case"]),
    ("ok", -4, _ok),
    ("reason", -14, _reason),
    ("driven m", 8, _num("path_length", ".2f")),
    ("plan ms", 8, _num("plan_time_ms", ".2f")),
    ("sim s", 6, _num("sim_time_s", ".1f")),
    ("steps", 6, lambda r: str(r["n_control_steps"])),
    ("min clr", 7, _num("min_clearance", ".3f")),
    ("RTF", 6, _rtf),
)


def print_table(rows: list[dict], columns=PLAN_COLUMNS, noun="goal", stream=None) -> None:
    """One line per case, then how many reached their goal/target."""
    stream = stream or sys.stdout

    def line(cells):
        return " ".join(
            f"{c:<{-w}}" if w < 0 else f"{c:>{w}}"
            for c, (_, w, _) in zip(cells, columns, strict=True)
        )

    head = line([h for h, _, _ in columns])
    print(head, file=stream)
    print("-" * len(head), file=stream)
    for r in rows:
        print(line([cell(r) for _, _, cell in columns]), file=stream)
    n_ok = sum(r["success"] for r in rows)
    print(f"{n_ok}/{len(rows)} cases reached the {noun}", file=stream)
    slow = [r["case"] for r in rows if r.get("kernels", "compiled") != "compiled"]
    if slow:
        print(
            f"(plan ms of {len(slow)} case(s) are the kernels' Python source's, run while they "
            "compiled in the background: see 'kernels' in the JSON)",
            file=stream,
        )


def write_results(path: str, records: list[dict], written: list[str]) -> None:
    """``--json``: the result records written to ``path`` (noted in ``written``)."""
    write_json(path, records, "--json")
    written.append(f"results written to {path}")


def finish(written: list[str], rows: list[dict]) -> int:
    """Print a line per output written; the exit status: 0 when every case succeeded."""
    print(*written, sep="\n", end="\n" if written else "")
    return EXIT_OK if all(r["success"] for r in rows) else EXIT_FAILED
