"""Every check of a ``plan`` or ``run`` command line that runs before any work starts:
output formats (by extension) and extras, output paths, the planner against every
selected case (before MuJoCo is loaded, before anything is planned); and the
``--without``/``--rules`` tuning applied to the scenario."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

from apf_mujoco.cli.parsing import UsageError, _one_line
from apf_mujoco.extras import require
from apf_mujoco.output import (
    JSON_FORMATS,
    PATH_FORMATS,
    PLOT_FORMATS,
    VIDEO_FORMATS,
    check_distinct,
    check_writable,
    output_format,
)


def _check_options(args: argparse.Namespace) -> None:
    """Formats (by extension) and extras of the outputs asked for; nothing is loaded yet."""
    for flag in ("json", "plot", "video", "path_out"):
        if getattr(args, flag, None) == "":
            raise UsageError(f"--{flag.replace('_', '-')}: empty path")
    if args.json:
        output_format(args.json, JSON_FORMATS, "--json")
    if getattr(args, "path_out", None):
        output_format(args.path_out, PATH_FORMATS, "--path-out")
    if args.plot:
        output_format(args.plot, PLOT_FORMATS, "--plot")
        require("matplotlib", "plot", "--plot")
    if getattr(args, "video", None):
        output_format(args.video, VIDEO_FORMATS, "--video")
        ffmpeg = require("imageio_ffmpeg", "video", "--video")
        try:
            ffmpeg.get_ffmpeg_exe()
        except RuntimeError as e:  # imageio-ffmpeg without its bundled binary
            raise UsageError(f"--video needs an ffmpeg executable: {_one_line(e)}") from None
    if getattr(args, "viewer", False):
        from apf_mujoco.sim.viewer import display_problem  # no MuJoCo import

        if args.video:
            raise UsageError(
                "--viewer and --video cannot be used together (the window and the offscreen "
                "video would each need OpenGL at once); record with --video, then play the MP4"
            )
        problem = display_problem()
        if problem:
            raise UsageError(problem)


def _input_file(scenario_arg: str) -> Path:
    """The file ``load_scenario(scenario_arg)`` reads (a packaged one for a bare name)."""
    p = Path(scenario_arg)
    if not p.exists():
        from apf_mujoco.planning.scenario import packaged_scenario

        return packaged_scenario(scenario_arg) or p
    return p


def _check_outputs(
    args: argparse.Namespace, videos: Sequence[str] = (), paths: Sequence[str] = ()
) -> None:
    """Every output (``videos`` and ``--path-out`` ``paths`` per case) is writable,
    none is the scenario input or another output."""
    outputs = [(f"--{flag}", getattr(args, flag)) for flag in ("json", "plot")]
    outputs = [(what, p) for what, p in outputs if p]
    outputs += [("--video", v) for v in videos]
    outputs += [("--path-out", p) for p in paths]
    check_distinct(outputs, [("scenario input", _input_file(args.scenario))])
    for what, p in outputs:
        check_writable(p, what)


def _check_planner(scenario, cases, planner: str) -> None:
    """Cases that replan every step accept only the replanning planners (fail before MuJoCo)."""
    from apf_mujoco.planning.replanning import REPLANNERS

    if planner in REPLANNERS:
        return
    for case in cases:  # the same rule as apf_mujoco.sim.episode.needs_replanning
        if case.target_motion is not None or case.knowledge != "known" or scenario.moving_obstacles:
            raise UsageError(
                f"case {case.name!r} replans every step and planner {planner!r} "
                f"cannot replan every step; choose one of: {', '.join(REPLANNERS)}"
            )


def _switch_off(scenario, names: Sequence[str] | None, rules: str | None = None):
    """``scenario`` with the ``--without`` mechanisms switched off as well, and
    the ``--rules`` rule set when given."""
    import dataclasses

    tuning = scenario.tuning
    if names:
        tuning = dataclasses.replace(tuning, without=tuning.without | frozenset(names))
    if rules is not None:
        tuning = dataclasses.replace(tuning, rules=rules)
    if tuning is scenario.tuning:
        return scenario
    return dataclasses.replace(scenario, tuning=tuning)
