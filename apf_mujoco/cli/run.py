"""``apf-mujoco run``: drive cases in MuJoCo (headless, or live in a viewer window),
print a table and optionally record videos, draw the driven path and write the
results (JSON); every output or none of them."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from apf_mujoco.bench._cli import whole_number
from apf_mujoco.cli.checks import _check_options, _check_outputs, _check_planner, _switch_off
from apf_mujoco.cli.parsing import (
    PLANNER_HELP,
    UsageError,
    _formats,
    _speed_factor,
    add_case_command,
)
from apf_mujoco.cli.results import RUN_COLUMNS, finish, print_table, write_results
from apf_mujoco.output import VIDEO_FORMATS, VIDEO_FPS, VIDEO_SIDE, safe_name, staged
from apf_mujoco.planning.planners import PLANNERS
from apf_mujoco.planning.scenario import load_scenario

#: ``run --camera`` choices (the names of apf_mujoco.sim.render.CAMERAS; no MuJoCo import).
CAMERAS = ("top_down", "tracking")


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


def _drawing_options(args: argparse.Namespace) -> dict:
    """What the video and the viewer both draw: the camera, the rays, the planner's name."""
    return {"camera": args.camera, "show_rays": args.rays, "planner": args.planner}


def _open_viewer(scenario, case, args: argparse.Namespace):
    """``--viewer``: the scene of ``case`` and a window showing it, or :class:`UsageError`
    (no window could open) before anything of the case is simulated."""
    from apf_mujoco.sim.scene import build_scene
    from apf_mujoco.sim.viewer import LiveViewer, ViewerError

    scene = build_scene(scenario, case)
    try:
        live = LiveViewer(scene, speed=args.viewer_speed, fps=args.fps, **_drawing_options(args))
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
                progress=False,  # shown above
                **_drawing_options(args),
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
            write_results(args.json, rows, written)
    return finish(written, rows)


# -------------------------------------------------------------------------- parser


def add_run_command(sub) -> None:
    """``apf-mujoco run``: its options."""
    from apf_mujoco.planning.replanning import REPLANNERS

    ru = add_case_command(
        sub,
        "run",
        summary="drive cases in MuJoCo (headless), optionally as videos",
        description="Drive cases in MuJoCo (headless) and print a table; optionally record "
        "videos and draw the driven path.",
        planners=sorted(set(PLANNERS) | set(REPLANNERS)),
        planner_help=f"{PLANNER_HELP}; cases that replan every step (unknown or moving things) "
        f"accept {', '.join(REPLANNERS)}",
        plot_help="draw the first case's driven path",
    )
    _add_video_arguments(ru)
    _add_episode_arguments(ru)
    ru.set_defaults(func=cmd_run)


def _add_video_arguments(ru: argparse.ArgumentParser) -> None:
    """``run``: the video (and the viewer's camera, frame rate and rays)."""
    side_lo, side_hi = VIDEO_SIDE
    fps_lo, fps_hi = VIDEO_FPS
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
    for side, default in (("width", 640), ("height", 480)):
        ru.add_argument(
            f"--{side}",
            type=whole_number(side_lo, side_hi, even=True),
            default=default,
            metavar="PIXELS",
            help=f"video {side}, an even number in {side_lo}..{side_hi}",
        )
    ru.add_argument(
        "--fps",
        type=whole_number(fps_lo, fps_hi),
        default=30,
        help=f"video frames (--viewer: window updates) per simulated second, {fps_lo}..{fps_hi}",
    )
    ru.add_argument("--rays", action="store_true", help="draw the rangefinder rays and hits")


def _add_episode_arguments(ru: argparse.ArgumentParser) -> None:
    """``run``: the live viewer, the progress shown and the seed of the episodes."""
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
