"""``apf-mujoco``: plan, drive and render the improved APF + RS from the command line.

Exit codes (SCENARIO.md): 0 when every selected case succeeded, 1 when any
failed to reach its goal, 2 for bad input or usage or an output that could not
be written (one clear message on stderr, never a traceback), 128 + the signal
number when stopped by SIGINT (130), SIGTERM (143) or SIGHUP (129).

Every check of the command line -- output formats (by extension), video size
and frame rate, missing extras, the planner against every selected case,
output paths that cannot be written or that would replace an input or another
output (case names put into ``--video`` paths made safe first) -- runs before
any work starts (before MuJoCo is loaded, before anything is planned).

Outputs are all or nothing: every file is written to a temporary file beside
it and all are renamed into place only once the last one is complete; an
error, a full disk or a signal removes them and leaves the old files as they
were.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from apf_mujoco import __version__
from apf_mujoco.bench._cli import whole_number
from apf_mujoco.extras import MissingExtraError, require
from apf_mujoco.output import (
    JSON_FORMATS,
    PLOT_FORMATS,
    VIDEO_FORMATS,
    VIDEO_FPS,
    VIDEO_SIDE,
    Interrupted,
    OutputError,
    check_distinct,
    check_writable,
    output_format,
    remove_temps,
    safe_name,
    signals_raise,
    staged,
    write_json,
)
from apf_mujoco.planning.mechanisms import MECHANISMS
from apf_mujoco.planning.planners import DEFAULT_PLANNER, PLANNERS, PlannerError, plan_case
from apf_mujoco.planning.scenario import RULE_SETS, ScenarioError, load_scenario
from apf_mujoco.planning.world import WorldView

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2

#: ``run --camera`` choices (the names of apf_mujoco.sim.render.CAMERAS; no MuJoCo import).
CAMERAS = ("top_down", "tracking")


class UsageError(Exception):
    """Bad command-line input; its message is printed as is."""


def _fmt(x: float, spec: str) -> str:
    return format(x, spec) if math.isfinite(x) else "-"


def plan_results(scenario, cases, planner: str) -> list[dict]:
    """Plan every case (geometry only) and return SCENARIO.md result records."""
    from apf_mujoco.planning.planners import warm_up

    warm_up()
    out = []
    for case in cases:
        # geometry-only planning: the static map at t=0 (sensing needs `run`)
        known = case if case.knowledge == "known" else _as_known(case)
        world = WorldView.for_case(scenario, known)
        res = plan_case(scenario, case, planner, world=world)
        out.append(
            {
                "scenario": scenario.name,
                "case": case.name,
                "planner": planner,
                "success": bool(res.success),
                "collided": False,
                "path_length": res.path_length,
                "plan_time_ms": res.plan_time_ms,
                "prepare_ms": res.prepare_ms,
                "sim_time_s": 0.0,
                "reason": res.reason,
                "path": res.path.tolist(),
                "apf_path": res.apf_path.tolist(),
                "apf_path_length": res.apf_length,
                "min_clearance": res.min_clearance(world),
                "wall_follows": res.wall_follows,
                "direction": res.direction,
                "tuning": scenario.tuning.as_dict(),
                "_result": res,
            }
        )
    return out


def _as_known(case):
    import dataclasses

    return dataclasses.replace(case, knowledge="known")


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


# ------------------------------------------------------------------ checks up front


def _check_options(args: argparse.Namespace) -> None:
    """Formats (by extension) and extras of the outputs asked for; nothing is loaded yet."""
    for flag in ("json", "plot", "video"):
        if getattr(args, flag, None) == "":
            raise UsageError(f"--{flag}: empty path")
    if args.json:
        output_format(args.json, JSON_FORMATS, "--json")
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


def _check_outputs(args: argparse.Namespace, videos: Sequence[str] = ()) -> None:
    """Every output is writable, none is the scenario input or another output."""
    outputs = [(f"--{flag}", getattr(args, flag)) for flag in ("json", "plot")]
    outputs = [(what, p) for what, p in outputs if p]
    outputs += [("--video", v) for v in videos]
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


# ------------------------------------------------------------------------ commands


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


def cmd_plan(args: argparse.Namespace) -> int:
    _check_options(args)
    scenario = _switch_off(load_scenario(args.scenario), args.without, args.rules)
    cases = scenario.select_cases(args.case)
    _check_outputs(args)
    rows = plan_results(scenario, cases, args.planner)
    print_table(rows)
    written = []
    with staged():  # all outputs or none
        if args.plot:
            from apf_mujoco.bench.plotting import plot_plans

            plot_plans(
                scenario,
                [(c, r["_result"]) for c, r in zip(cases, rows, strict=True)],
                args.plot,
                title=f"{scenario.name}: {args.planner}",
            )
            written.append(f"plot written to {args.plot}")
        if args.json:
            records = [{k: v for k, v in r.items() if k != "_result"} for r in rows]
            write_json(args.json, records, "--json")
            written.append(f"results written to {args.json}")
    print(*written, sep="\n", end="\n" if written else "")
    return EXIT_OK if all(r["success"] for r in rows) else EXIT_FAILED


def _video_path(template: str, case_name: str, n_cases: int) -> str:
    """``--video`` for one case: ``{case}`` is replaced; several cases get a suffix.

    The case name is made safe first (:func:`~apf_mujoco.output.safe_name`), so
    it never adds a folder nor leaves the one asked for (``../x`` becomes ``___x``).
    """
    name = safe_name(case_name)
    if "{case}" in template:
        return template.replace("{case}", name)
    if n_cases == 1:
        return template
    p = Path(template)
    return str(p.with_name(f"{p.stem}_{name}{p.suffix}"))


def _video_paths(template: str, cases) -> dict[str, str]:
    """``--video`` per case name; :class:`UsageError` when two cases would share a file."""
    videos: dict[str, str] = {}
    by_path: dict[str, str] = {}
    for c in cases:
        path = _video_path(template, c.name, len(cases))
        if path in by_path:
            # only file-safe names can collide: the cases' own names are distinct, and
            # '{case}' or the '_<case>' suffix puts each into its path
            raise UsageError(
                f"--video {template!r}: cases {by_path[path]!r} and {c.name!r} would both be "
                f"recorded to {path!r}: both names are {safe_name(c.name)!r} once made "
                "file-safe (characters outside A-Z a-z 0-9 . _ - become '_'); rename one "
                "of the cases"
            )
        by_path[path] = c.name
        videos[c.name] = path
    return videos


def _open_viewer(scenario, case, args: argparse.Namespace):
    """``--viewer``: the scene of ``case`` and a window showing it, or :class:`UsageError`
    (no window could open) before anything of the case is simulated."""
    from apf_mujoco.sim.scene import build_scene
    from apf_mujoco.sim.viewer import LiveViewer, ViewerError

    scene = build_scene(scenario, case)
    try:
        live = LiveViewer(
            scene,
            planner=args.planner,
            camera=args.camera,
            show_rays=args.rays,
            speed=args.viewer_speed,
            fps=args.fps,
        )
    except ViewerError as e:
        raise UsageError(str(e)) from None
    return scene, live


def _drive_case(scenario, case, args: argparse.Namespace, video: str | None, show: bool | None):
    """One case of :func:`drive_cases`: its observers (progress, video, viewer), the
    episode, and the observers closed (a video kept only when the episode ended)."""
    import contextlib

    from apf_mujoco.sim.episode import run_episode
    from apf_mujoco.sim.progress import EpisodeProgress, chain_observers

    with contextlib.ExitStack() as stack:
        observers = [
            stack.enter_context(
                EpisodeProgress(case.name, enabled=show, time_limit=case.time_limit)
            )
        ]
        if video is not None:
            from apf_mujoco.sim.render import VideoObserver

            recorder = VideoObserver(
                video,
                width=args.width,
                height=args.height,
                fps=args.fps,
                camera=args.camera,
                show_rays=args.rays,
                progress=False,  # shown above
                planner=args.planner,
            )
            observers.append(stack.enter_context(recorder))
        scene = None
        if getattr(args, "viewer", False):
            scene, live = _open_viewer(scenario, case, args)
            observers.append(stack.enter_context(live))
        return run_episode(
            scenario,
            case,
            args.planner,
            seed=args.seed,
            scene=scene,
            observer=chain_observers(*observers),
        )


def drive_cases(scenario, cases, args: argparse.Namespace, videos: dict[str, str]) -> list:
    """Drive every case in MuJoCo (recording those in ``videos``, showing each live
    with ``--viewer``); ``(case, result)`` pairs.

    Unless ``--no-progress``, stderr shows the cases done and each episode's
    simulated time against its expected length (planned path / robot speed;
    :class:`~apf_mujoco.sim.progress.EpisodeProgress`): a bar on a terminal,
    a plain line every few seconds otherwise.
    """
    # The first import of MuJoCo happens here (PyOpenGL keeps the importing frames
    # alive): the observers live in _drive_case's frame, never in this one.
    import apf_mujoco.sim.episode  # noqa: F401
    from apf_mujoco.sim.progress import Progress

    show = False if getattr(args, "no_progress", False) else None
    results = []
    with Progress("cases", len(cases), "cases", enabled=show if len(cases) > 1 else False) as bar:
        for done, case in enumerate(cases):
            bar.set_postfix(case.name)
            res = _drive_case(scenario, case, args, videos.get(case.name), show)
            results.append((case, res))
            bar.update_to(done + 1)
    return results


def cmd_run(args: argparse.Namespace) -> int:
    _check_options(args)
    scenario = _switch_off(load_scenario(args.scenario), args.without, args.rules)
    cases = scenario.select_cases(args.case)
    _check_planner(scenario, cases, args.planner)
    videos = _video_paths(args.video, cases) if args.video else {}
    _check_outputs(args, list(videos.values()))

    written = []
    with staged():  # every video, the plot and the JSON, or none of them
        results = drive_cases(scenario, cases, args, videos)
        rows = [{**res.to_json_dict(), "tuning": scenario.tuning.as_dict()} for _, res in results]
        print_table(rows, RUN_COLUMNS, noun="target")
        written += [f"video written to {v}" for v in videos.values()]
        if args.plot:
            from apf_mujoco.bench.plotting import plot_episode

            case, res = results[0]
            plot_episode(
                scenario,
                case,
                np.asarray(res.path),
                np.asarray(res.planned_path),
                np.asarray(res.apf_path),
                args.plot,
                title=f"{scenario.name}/{case.name}: {args.planner}",
            )
            written.append(f"plot written to {args.plot}")
        if args.json:
            write_json(args.json, rows, "--json")
            written.append(f"results written to {args.json}")
    print(*written, sep="\n", end="\n" if written else "")
    return EXIT_OK if all(r["success"] for r in rows) else EXIT_FAILED


# -------------------------------------------------------------------------- parser


def _speed_factor(text: str) -> float:
    """An argparse ``type``: a finite number >= 0 (``--viewer-speed``)."""
    try:
        v = float(text)
    except ValueError:
        v = math.nan
    if not (math.isfinite(v) and v >= 0.0):
        raise argparse.ArgumentTypeError(
            f"expected a finite number >= 0 (1: real time, 0: as fast as possible), got {text!r}"
        )
    return v


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one clear line, exit 2, no traceback
        raise UsageError(f"{self.prog}: {message}")


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """argparse's defaults formatter, quiet for options without a default (None) and flags."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        if action.default is None or action.default is False:
            return action.help
        return super()._get_help_string(action)

    def _split_lines(self, text: str, width: int) -> list[str]:
        import textwrap

        # never break planner names like improved-apf-rs at their hyphens
        text = " ".join(text.split())
        return textwrap.wrap(text, width, break_on_hyphens=False)


def _scenario_help() -> str:
    from apf_mujoco import scenarios

    names = ", ".join(scenarios.names())
    packaged = f"the name of a packaged scenario ({names})" if names else "a packaged scenario name"
    return f"scenario file (YAML or JSON, see SCENARIO.md) or {packaged}"


def _formats(formats) -> str:
    return ", ".join(formats)


PLANNER_HELP = (
    "planner: apf (traditional APF), improved-apf (improved fields and wall-following), "
    "improved-apf-rs (plus regression search), bidirectional-apf (both directions, the "
    "shorter improved-APF path kept, as in the paper's Section 5.2), bidirectional-apf-rs "
    "(both directions, the shorter RS path kept)"
)
WITHOUT_HELP = (
    "switch a mechanism of the method off (ablation), repeatable; one of: "
    + ", ".join(MECHANISMS)
    + " (see docs/method_notes.md)"
)
RULES_HELP = (
    "rule set (default: the scenario's tuning.rules, ours unless it says otherwise): "
    "'ours' escapes along the way to the goal on a known map and erases loops before RS; "
    "'paper' is the paper's method alone (Fig. 7's shorter side, RS at exactly D0)"
)
EPILOG = (
    "Exit status: 0 when every case reached its goal, 1 when any did not, "
    "2 for bad input or usage or an output that could not be written (one message "
    "on stderr), 128 + the signal number when stopped by a signal (130 for Ctrl-C, "
    "143 for SIGTERM); outputs are written all or none."
)


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="apf-mujoco",
        description=__doc__.splitlines()[0].replace("``", ""),
        epilog=EPILOG,
        formatter_class=HelpFormatter,
    )
    p.add_argument(
        "--version",
        action="version",
        version=f"apf-mujoco {__version__}",
        help="print 'apf-mujoco VERSION' and exit",
    )
    sub = p.add_subparsers(
        dest="command",
        required=True,
        parser_class=_Parser,
        title="commands",
        metavar="COMMAND",
        help="'apf-mujoco COMMAND --help' lists the options of COMMAND",
    )
    _add_plan_command(sub)
    _add_run_command(sub)
    _add_import_map_command(sub)
    from apf_mujoco.bench.sweep import add_sweep_commands

    add_sweep_commands(sub, HelpFormatter)  # sweep, sweep-summary
    # commands with parsers of their own (their --help lists their options)
    for name, (_, text) in DELEGATED.items():
        sub.add_parser(name, help=text, add_help=False)
    return p


JSON_HELP = "write the results as a JSON list to PATH (a .json file)"


def _add_plan_command(sub) -> None:
    """``apf-mujoco plan``: its options."""
    scenario_help = _scenario_help()
    json_help = JSON_HELP
    pl = sub.add_parser(
        "plan",
        help="plan cases geometrically (no simulation)",
        description="Plan cases on the static map (geometry only, no MuJoCo) and print a table.",
        epilog=EPILOG,
        formatter_class=HelpFormatter,
    )
    pl.add_argument("scenario", help=scenario_help)
    pl.add_argument(
        "--case",
        action="append",
        metavar="NAME",
        help="case to plan, repeatable (default: every case of the scenario)",
    )
    pl.add_argument("--planner", choices=PLANNERS, default=DEFAULT_PLANNER, help=PLANNER_HELP)
    pl.add_argument(
        "--without", action="append", metavar="MECHANISM", choices=MECHANISMS, help=WITHOUT_HELP
    )
    pl.add_argument("--rules", choices=RULE_SETS, help=RULES_HELP)
    pl.add_argument("--json", metavar="PATH", help=json_help)
    pl.add_argument(
        "--plot",
        metavar="PATH",
        help="draw the plans (paper Fig. 13) to PATH; its extension picks the format "
        f"({_formats(PLOT_FORMATS)}; needs the plot extra)",
    )
    pl.set_defaults(func=cmd_plan)


def _add_run_command(sub) -> None:
    """``apf-mujoco run``: its options."""
    from apf_mujoco.planning.replanning import REPLANNERS

    scenario_help = _scenario_help()
    json_help = JSON_HELP

    side_lo, side_hi = VIDEO_SIDE
    fps_lo, fps_hi = VIDEO_FPS
    ru = sub.add_parser(
        "run",
        help="drive cases in MuJoCo (headless), optionally as videos",
        description="Drive cases in MuJoCo (headless) and print a table; optionally record "
        "videos and draw the driven path.",
        epilog=EPILOG,
        formatter_class=HelpFormatter,
    )
    ru.add_argument("scenario", help=scenario_help)
    ru.add_argument(
        "--case",
        action="append",
        metavar="NAME",
        help="case to run, repeatable (default: every case of the scenario)",
    )
    ru.add_argument(
        "--planner",
        choices=sorted(set(PLANNERS) | set(REPLANNERS)),
        default=DEFAULT_PLANNER,
        help=f"{PLANNER_HELP}; cases that replan every step (unknown or moving things) "
        f"accept {', '.join(REPLANNERS)}",
    )
    ru.add_argument(
        "--without", action="append", metavar="MECHANISM", choices=MECHANISMS, help=WITHOUT_HELP
    )
    ru.add_argument("--rules", choices=RULE_SETS, help=RULES_HELP)
    ru.add_argument("--json", metavar="PATH", help=json_help)
    ru.add_argument(
        "--plot",
        metavar="PATH",
        help="draw the first case's driven path to PATH; its extension picks the format "
        f"({_formats(PLOT_FORMATS)}; needs the plot extra)",
    )
    ru.add_argument(
        "--video",
        metavar="PATH",
        help=f"record every case as a video ({_formats(VIDEO_FORMATS)}, H.264); '{{case}}' in "
        "PATH is replaced by the case name, otherwise several cases get '_<case>' before "
        "the extension (needs the video extra)",
    )
    ru.add_argument(
        "--camera",
        choices=CAMERAS,
        default="top_down",
        help="video camera (and the viewer's): the whole world from above, or one following "
        "the robot",
    )
    ru.add_argument(
        "--width",
        type=whole_number(side_lo, side_hi, even=True),
        default=640,
        metavar="PIXELS",
        help=f"video width, an even number in {side_lo}..{side_hi}",
    )
    ru.add_argument(
        "--height",
        type=whole_number(side_lo, side_hi, even=True),
        default=480,
        metavar="PIXELS",
        help=f"video height, an even number in {side_lo}..{side_hi}",
    )
    ru.add_argument(
        "--fps",
        type=whole_number(fps_lo, fps_hi),
        default=30,
        help=f"video frames (--viewer: window updates) per simulated second, {fps_lo}..{fps_hi}",
    )
    ru.add_argument("--rays", action="store_true", help="draw the rangefinder rays and hits")
    ru.add_argument(
        "--viewer",
        action="store_true",
        help="show each case live in MuJoCo's viewer window, with the plan, the driven path, "
        "the robot and the target drawn in (needs a display; headless, use --video instead)",
    )
    ru.add_argument(
        "--viewer-speed",
        type=_speed_factor,
        default=1.0,
        metavar="FACTOR",
        help="--viewer: simulated seconds shown per wall-clock second (1: real time, 0: as "
        "fast as possible); slower planning and physics run as fast as they can",
    )
    ru.add_argument(
        "--no-progress",
        action="store_true",
        help="no progress on stderr (otherwise a bar on a terminal, else a line every few "
        "seconds: simulated time against the expected episode length)",
    )
    ru.add_argument(
        "--seed",
        type=int,
        default=0,
        help="seed of the wall-following direction choice (rule d)",
    )
    ru.set_defaults(func=cmd_run)


def _add_import_map_command(sub) -> None:
    """``apf-mujoco import-map``: its options."""
    from apf_mujoco.planning.scenario import KNOWLEDGE_LEVELS, MAX_CASES

    def positive(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            v = math.nan
        if not (math.isfinite(v) and v > 0.0):
            raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text!r}")
        return v

    def pair(text: str) -> tuple[float, ...]:
        try:
            values = tuple(float(v) for v in text.split(","))
        except ValueError:
            values = ()
        if len(values) != 4 or not all(math.isfinite(v) for v in values):
            raise argparse.ArgumentTypeError(
                f"expected X0,Y0,X1,Y1 (four finite numbers, metres), got {text!r}"
            )
        return values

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
        "--robot-radius", type=positive, default=0.2, metavar="R", help="robot radius (m)"
    )
    im.add_argument(
        "--cell-size",
        type=positive,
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
        "--knowledge",
        choices=KNOWLEDGE_LEVELS,
        default="known",
        help="what the robot knows of the map in each case (SCENARIO.md)",
    )
    im.add_argument(
        "--case",
        action="append",
        type=pair,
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
    im.set_defaults(func=cmd_import_map)


def cmd_import_map(args: argparse.Namespace) -> int:
    from apf_mujoco.bench.scenario_writer import SCENARIO_SUFFIXES, write_scenario
    from apf_mujoco.map_import import MapImportError, import_map

    if args.scen is None and (args.max_cases is not None or args.bucket is not None):
        raise UsageError("--max-cases and --bucket select problems of a --scen file; give --scen")
    output_format(args.out, {s: s[1:] for s in SCENARIO_SUFFIXES}, "--out")
    inputs = [("map", args.map)] + ([("--scen file", args.scen)] if args.scen else [])
    check_distinct([("--out", args.out)], inputs)
    check_writable(args.out, "--out")
    try:
        result = import_map(
            args.map,
            scen=args.scen,
            robot_radius=args.robot_radius,
            cell_size=args.cell_size,
            unknown=args.unknown,
            knowledge=args.knowledge,
            cases=args.case or (),
            max_cases=args.max_cases,
            bucket=args.bucket,
            random_cases=args.random_cases,
            seed=args.seed,
            name=args.name,
        )
    except MapImportError as e:
        raise UsageError(str(e)) from None
    check_distinct([("--out", args.out)], [("map file", f) for f in result.files])
    write_scenario(result.scenario, args.out, header=result.header())
    print(f"imported {args.map}: {result.summary()}; wrote {args.out}")
    return EXIT_OK


#: Sub-commands handled by another module's ``main(argv)``.
DELEGATED = {
    "reproduce": (
        "apf_mujoco.bench.reproduce",
        "regenerate the paper's experiments, peers and the optimum into a results folder",
    ),
    "generate": (
        "apf_mujoco.bench.random_worlds",
        "write a seeded random world as a scenario file",
    ),
}


def _render_error() -> type[Exception]:
    """RenderError when the MuJoCo layer was loaded (no mujoco import otherwise)."""
    mod = sys.modules.get("apf_mujoco.sim.render")
    return mod.RenderError if mod is not None else UsageError


def _one_line(e: BaseException) -> str:
    """The message of ``e`` on one line (stderr gets exactly one line)."""
    return " ".join(part.strip() for part in str(e).splitlines() if part.strip())


def main(argv: Sequence[str] | None = None) -> int:
    try:
        with signals_raise():
            return _main(argv)
    except Interrupted as e:
        print(f"error: interrupted by {e.name}; no output written", file=sys.stderr)
        return e.status
    except KeyboardInterrupt:
        remove_temps()
        print("error: interrupted; no output written", file=sys.stderr)
        return 130


def _main(argv: Sequence[str] | None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in DELEGATED:
        import importlib

        try:
            module = importlib.import_module(DELEGATED[argv[0]][0])
            return module.main(argv[1:], prog=f"apf-mujoco {argv[0]}")
        except MissingExtraError as e:
            print(f"error: {_one_line(e)}", file=sys.stderr)
            return EXIT_USAGE
    try:
        try:
            args = build_parser().parse_args(argv)
        except SystemExit as e:  # --help, --version
            return e.code if isinstance(e.code, int) else EXIT_OK
        return args.func(args)
    except (
        UsageError,
        ScenarioError,
        PlannerError,
        OutputError,
        MissingExtraError,
        _render_error(),
    ) as e:
        print(f"error: {_one_line(e)}", file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":
    sys.exit(main())
