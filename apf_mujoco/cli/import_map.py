"""``apf-mujoco import-map``: turn a grid map (ROS map_server or MovingAI) into a scenario
file (:func:`apf_mujoco.maps.import_map`), every check of the command line first.

The file written (:func:`write_imported_scenario`) holds the scenario in full and
our extensions of the format: a ROS map's ``world.origin`` (its map frame) and
``tuning.inflation`` (``--inflation``)."""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

from apf_mujoco.bench._cli import positive_number, whole_number
from apf_mujoco.cli.parsing import EXIT_OK, HelpFormatter, UsageError, parse_case_pair
from apf_mujoco.output import check_distinct, check_writable, output_format

if TYPE_CHECKING:
    from apf_mujoco.maps import ImportResult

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
    "frame",
    "inflation",
)


#: ``--case``'s type: ``X0,Y0,X1,Y1``, four finite numbers.
_case_pair = parse_case_pair


def _inflation(text: str) -> float:
    """An argparse ``type``: a number in ``[0, MAX_INFLATION]`` (``--inflation``, metres;
    the bound of ``tuning.inflation``)."""
    from apf_mujoco.planning.scenario.limits import MAX_INFLATION

    try:
        v = float(text)
    except ValueError:
        v = math.nan
    if not (math.isfinite(v) and 0.0 <= v <= MAX_INFLATION):
        raise argparse.ArgumentTypeError(
            f"expected a number of metres in [0, {MAX_INFLATION:g}], got {text!r}"
        )
    return v


def add_import_map_command(sub) -> None:
    """``apf-mujoco import-map``: its options."""
    im = sub.add_parser(
        "import-map",
        help="turn a grid map (ROS map_server or MovingAI) into a scenario file",
        description="Turn a grid map into a scenario file: a ROS map_server map (its YAML "
        "file and PGM/PNG image) or a MovingAI .map with an optional .scen. Occupied cells "
        "become few boxes; the map's lower-left corner is the world's (0, 0) and its border "
        "the world's border. A ROS map's scenario records that corner's position in the map "
        "frame as world.origin, so plan and run can work in map coordinates (--frame map).",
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
    im.add_argument(
        "--inflation",
        type=_inflation,
        metavar="M",
        help="write tuning: {inflation: M} into the scenario: the clearance (m) the planner "
        "prefers to keep from obstacles, as Nav2's inflation_radius (default: none)",
    )


def _add_case_arguments(im: argparse.ArgumentParser) -> None:
    """``import-map``: the cases (and the scenario's name)."""
    from apf_mujoco.planning.frames import FRAMES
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
        help="a case case-<i> from (X0, Y0) to (X1, Y1), metres in the --frame; repeatable",
    )
    im.add_argument(
        "--frame",
        choices=FRAMES,
        default="world",
        help="frame of --case: 'world' (the map's lower-left corner at 0, 0) or 'map' (the ROS "
        "map's own frame, which the scenario records as world.origin)",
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


def imported_scenario_data(result: ImportResult) -> dict[str, Any]:
    """The data of the scenario file ``import-map`` writes for ``result``: the scenario
    in full (:func:`~apf_mujoco.bench.scenario_writer.scenario_to_dict`) with our
    extensions: ``world.origin`` (a ROS map's map frame) and the ``tuning`` values
    that differ from the defaults (``inflation``)."""
    from apf_mujoco.bench.scenario_writer import scenario_to_dict
    from apf_mujoco.planning.scenario import Tuning

    scn = result.scenario
    data = scenario_to_dict(scn)
    if result.origin is not None:
        data["world"]["origin"] = [float(v) for v in scn.origin]
    defaults, values = Tuning().as_dict(), scn.tuning.as_dict()
    tuning = {k: v for k, v in values.items() if v != defaults[k]}
    if tuning:
        cases = data.pop("cases")
        data["tuning"] = tuning
        data["cases"] = cases
    return data


def write_imported_scenario(
    result: ImportResult, path: str | os.PathLike[str], header: bool = True
) -> Path:
    """Write the scenario of ``result`` (:func:`imported_scenario_data`) to ``path``,
    atomically: JSON for ``.json``, else YAML with ``result.header()`` as its first
    comment lines (when ``header``)."""
    import json

    import yaml

    from apf_mujoco.bench.scenario_writer import _Dumper
    from apf_mujoco.output import atomic_path

    data = imported_scenario_data(result)
    if Path(path).suffix.lower() == ".json":
        text = json.dumps(data, indent=1) + "\n"
    else:
        text = yaml.dump(data, Dumper=_Dumper, sort_keys=False, width=200)
        if header:
            text = "".join(f"# {line}\n" for line in result.header().splitlines()) + text
    with atomic_path(path, "scenario") as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def cmd_import_map(args: argparse.Namespace) -> int:
    from apf_mujoco.bench.scenario_writer import SCENARIO_SUFFIXES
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
    write_imported_scenario(result, args.out)
    print(f"imported {args.map}: {result.summary()}; wrote {args.out}")
    return EXIT_OK
