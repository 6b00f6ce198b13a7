"""The command line of the world families: write one family world as a scenario file.

:func:`main` writes one world with
:func:`~apf_mujoco.bench.scenario_writer.write_scenario` (:func:`write_family`,
which ``python -m apf_mujoco.bench.random_worlds --family`` uses too)::

    python -m apf_mujoco.bench.families --family maze --size 20 --seed 1 --out maze.yaml
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml

from apf_mujoco.bench._cli import Parser, int_at_least, parse_args
from apf_mujoco.bench.families.generator import family_scenario
from apf_mujoco.bench.families.options import MAX_SIZE, MIN_SIZE
from apf_mujoco.bench.families.registry import FAMILIES
from apf_mujoco.bench.scenario_writer import SCENARIO_SUFFIXES, write_scenario
from apf_mujoco.output import OutputError, check_writable
from apf_mujoco.planning.scenario import MAX_CASES

__all__ = ["build_parser", "main", "world_side", "write_family"]


def _option(text: str) -> tuple[str, object]:
    """``KEY=VALUE``; the value is read as YAML (``0.3``, ``[0.1, 0.4]``, ``null``)."""
    key, sep, value = text.partition("=")
    if not sep or not key.strip():
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    try:
        parsed = yaml.safe_load(value)
    except yaml.YAMLError:
        raise argparse.ArgumentTypeError(f"{key}: cannot read value {value!r}") from None
    if isinstance(parsed, list):
        parsed = tuple(parsed)
    return key.strip(), parsed


def world_side(text: str) -> float:
    """An argparse ``type``: a world side in :data:`MIN_SIZE`..:data:`MAX_SIZE` m."""
    try:
        v = float(text)
    except ValueError:
        v = math.nan
    if not (math.isfinite(v) and MIN_SIZE <= v <= MAX_SIZE):
        raise argparse.ArgumentTypeError(
            f"expected a world side in {MIN_SIZE:g}..{MAX_SIZE:g} m, got {text!r}"
        )
    return v


def build_parser(prog: str | None = None) -> argparse.ArgumentParser:
    """The argument parser of :func:`main` (errors raise instead of exiting)."""
    ap = Parser(
        prog=prog or "python -m apf_mujoco.bench.families",
        description=f"Write a seeded world of a family ({', '.join(FAMILIES)}) "
        "with solvable cases as a scenario file.",
    )
    ap.add_argument("--family", choices=FAMILIES, required=True, help="world family")
    ap.add_argument("--out", required=True, metavar="OUT.yaml", help="scenario file to write")
    ap.add_argument("--size", type=world_side, default=20.0, help="world side in m (square world)")
    ap.add_argument("--seed", type=int_at_least(0), default=0, help="random seed")
    ap.add_argument(
        "--cases", type=int_at_least(1), default=5, help=f"number of cases, at most {MAX_CASES}"
    )
    ap.add_argument("--robot-radius", type=float, default=0.2, help="robot radius in m")
    ap.add_argument(
        "--option",
        "-o",
        type=_option,
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a family option (e.g. loops=0.1, density=0.3, radius=[0.1,0.3]); repeatable",
    )
    return ap


def write_family(
    out: str, family: str, *, size: float, seed: int, n_cases: int, name: str, **kw: Any
) -> int:
    """Generate and write one family world; 0, or 2 after printing one error line."""
    if Path(out).suffix.lower() not in SCENARIO_SUFFIXES:
        print(
            f"error: {name}: {out}: a scenario file ends in " + ", ".join(SCENARIO_SUFFIXES),
            file=sys.stderr,
        )
        return 2
    try:
        check_writable(out, "scenario")
        scn = family_scenario(family, size=size, seed=seed, n_cases=n_cases, **kw)
        header = f"{family} world: seed {seed}, size {size:g} x {size:g}, cases {n_cases}"
        path = write_scenario(scn, out, header=header)
    except (ValueError, OutputError) as err:  # GenerationError, ScenarioError
        print(f"error: {name}: {err}", file=sys.stderr)
        return 2
    print(f"wrote {path} ({len(scn.obstacles)} obstacles, {len(scn.cases)} case(s))")
    return 0


def main(argv: Sequence[str] | None = None, prog: str | None = None) -> int:
    """Command line: write one family world; 0 on success, 2 on bad arguments."""
    ap = build_parser(prog)
    args = parse_args(ap, argv, prefix=f"error: {ap.prog}")
    if isinstance(args, int):
        return args
    return write_family(
        args.out,
        args.family,
        size=args.size,
        seed=args.seed,
        n_cases=args.cases,
        name=ap.prog,
        robot_radius=args.robot_radius,
        **dict(args.option),
    )
