"""``apf-mujoco import-map``: turn a grid map (ROS map_server or MovingAI) into a scenario
file (:func:`apf_mujoco.maps.import_map`), every check of the command line first."""

from __future__ import annotations

import argparse
import math

from apf_mujoco.bench._cli import positive_number, whole_number
from apf_mujoco.cli.parsing import EXIT_OK, HelpFormatter, UsageError
from apf_mujoco.output import check_distinct, check_writable, output_format

#: Options passed to import_map under their own names (the map and --case aside).
IMPORT_OPTIONS = (
    "scen",
    "robot_radius",
    "cell_size",
    "unknown",
    "knowledge",
    "max_cases",
    "bucket",
    "random_cases",
    "seed",
    "name",
)


def _case_pair(text: str) -> tuple[float, ...]:
    """An argparse ``type``: ``X0,Y0,X1,Y1``, four finite numbers (``--case``)."""
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 4 or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(
            f"expected X0,Y0,X1,Y1 (four finite numbers, metres), got {text!r}"
        )
    return values


def add_import_map_command(sub) -> None:
    """``apf-mujoco import-map``: its options."""
    im = sub.add_parser(
        "import-map",
        help="turn a grid map (ROS map_server or MovingAI) into a scenario file",
        description="Turn a grid map into a scenario file: a ROS map_server map (its YAML "
        "file and PGM/PNG image) or a MovingAI .map with an optional .scen. Occupied cells "
        "become few boxes; the map's lower-left corner is the world's (0, 0) and its border "
        "the world's border.",
        epilog="Exit status: 0 when the scenario file was written, 2 for a bad map, scenario "
        "file or option, or an output that could not be written (one message on stderr).",
        formatter_class=HelpFormatter,
    )
    _add_map_arguments(im)
    _add_case_arguments(im)
    im.set_defaults(func=cmd_import_map)


def _add_map_arguments(im: argparse.ArgumentParser) -> None:
    """``import-map``: the map, the scenario file written, and how the map is read."""
    im.add_argument(
        "map", metavar="MAP", help="ROS map_server YAML file (.yaml, .yml) or MovingAI map (.map)"
    )
    im.add_argument(
        "--out", required=True, metavar="PATH", help="scenario file to write (.yaml, .yml, .json)"
    )
    im.add_argument(
        "--scen",
        metavar="FILE",
        help="MovingAI scenario file (version 1): its problems become cases scen-<line>; "
        "problems whose start or goal the robot cannot stand on are skipped and counted",
    )
    im.add_argument(
        "--robot-radius", type=positive_number, default=0.2, metavar="R", help="robot radius (m)"
    )
    im.add_argument(
        "--cell-size",
        type=positive_number,
        metavar="S",
        help="metres per cell (default: the YAML resolution; 1 for a MovingAI map)",
    )
    im.add_argument(
        "--unknown",
        choices=("occupied", "free"),
        default="occupied",
        help="what the unknown cells of a ROS map become",
    )


def _add_case_arguments(im: argparse.ArgumentParser) -> None:
    """``import-map``: the cases (and the scenario's name)."""
    from apf_mujoco.planning.scenario import KNOWLEDGE_LEVELS, MAX_CASES

    im.add_argument(
        "--knowledge",
        choices=KNOWLEDGE_LEVELS,
        default="known",
        help="what the robot knows of the map in each case (SCENARIO.md)",
    )
    im.add_argument(
        "--case",
        action="append",
        type=_case_pair,
        metavar="X0,Y0,X1,Y1",
        help="a case case-<i> from (X0, Y0) to (X1, Y1) in world metres; repeatable",
    )
    im.add_argument(
        "--max-cases",
        type=whole_number(1, MAX_CASES),
        metavar="N",
        help="take only the first N valid --scen problems",
    )
    im.add_argument(
        "--bucket", type=whole_number(0, 2**31), metavar="B", help="take only --scen bucket B"
    )
    im.add_argument(
        "--random-cases",
        type=whole_number(1, MAX_CASES),
        metavar="N",
        help="add N random solvable cases random-<i> (default: 10 when there are no others)",
    )
    im.add_argument(
        "--seed", type=whole_number(0, 2**63 - 1), default=0, help="seed of the random cases"
    )
    im.add_argument("--name", help="scenario name (default: the map file's name)")


def cmd_import_map(args: argparse.Namespace) -> int:
    from apf_mujoco.bench.scenario_writer import SCENARIO_SUFFIXES, write_scenario
    from apf_mujoco.maps import MapImportError, import_map

    if args.scen is None and (args.max_cases is not None or args.bucket is not None):
        raise UsageError("--max-cases and --bucket select problems of a --scen file; give --scen")
    output_format(args.out, {s: s[1:] for s in SCENARIO_SUFFIXES}, "--out")
    inputs = [("map", args.map)] + ([("--scen file", args.scen)] if args.scen else [])
    check_distinct([("--out", args.out)], inputs)
    check_writable(args.out, "--out")
    options = {key: getattr(args, key) for key in IMPORT_OPTIONS}
    try:
        result = import_map(args.map, cases=args.case or (), **options)
    except MapImportError as e:
        raise UsageError(str(e)) from None
    check_distinct([("--out", args.out)], [("map file", f) for f in result.files])
    write_scenario(result.scenario, args.out, header=result.header())
    print(f"imported {args.map}: {result.summary()}; wrote {args.out}")
    return EXIT_OK
