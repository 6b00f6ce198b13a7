"""``apf-mujoco run``: drive cases in MuJoCo (headless, or live in a viewer window),
print a table and optionally record videos, draw the driven path and write the
results (JSON) and the driven paths (``--path-out``); every output or none of
them. ``--knowledge`` overrides every case's knowledge, ``--frame map`` reports
points in the scenario's map frame."""

from __future__ import annotations

import argparse

import numpy as np

from apf_mujoco.bench._cli import whole_number
from apf_mujoco.cli.checks import _check_options, _check_outputs, _check_planner, _switch_off
from apf_mujoco.cli.map_frame import (
    per_case_path,
    per_case_paths,
    records_in_frame,
    select_cases,
    write_path_files,
)
from apf_mujoco.cli.parsing import (
    PLANNER_HELP,
    UsageError,
    _formats,
    _speed_factor,
    add_case_command,
)
from apf_mujoco.cli.results import RUN_COLUMNS, finish, print_table, write_results
from apf_mujoco.output import VIDEO_FORMATS, VIDEO_FPS, VIDEO_SIDE, staged
from apf_mujoco.planning import kernel_mode
from apf_mujoco.planning.planners import PLANNERS
from apf_mujoco.planning.scenario import KNOWLEDGE_LEVELS, load_scenario

#: ``run --camera`` choices (the names of apf_mujoco.sim.render.CAMERAS; no MuJoCo import).
CAMERAS = ("top_down", "tracking")


def _video_path(template: str, case_name: str, n_cases: int) -> str:
    """``--video`` for one case: ``{case}`` is replaced; several cases get a suffix
    (:func:`~apf_mujoco.cli.map_frame.per_case_path`)."""
    return per_case_path(template, case_name, n_cases)


def _video_paths(template: str, cases) -> dict[str, str]:
    """``--video`` per case name; :class:`UsageError` when two cases would share a file."""
    return per_case_paths(template, cases, "--video", "recorded")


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
    with ``--viewer``); ``(case, result, kernels)`` triples (``kernels``: how the
    kernels ran, :func:`~apf_mujoco.planning.kernel_mode.since`).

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
    kernel_mode.choose_kernels(allow_interpreted=True)  # a fresh install: no wait
    results = []
    with Progress("cases", len(cases), "cases", enabled=show if len(cases) > 1 else False) as bar:
        for done, case in enumerate(cases):
            bar.set_postfix(case.name)
            start = kernel_mode.mark()
            res = _drive_case(scenario, case, args, videos.get(case.name), show)
            results.append((case, res, kernel_mode.since(start)))
            bar.update_to(done + 1)
    return results


def cmd_run(args: argparse.Namespace) -> int:
    from apf_mujoco.sim import mujoco_gl_problem

    _check_options(args)
    problem = mujoco_gl_problem()  # MuJoCo refuses an unknown MUJOCO_GL on import
    if problem:
        raise UsageError(problem)
    scenario = _switch_off(load_scenario(args.scenario), args.without, args.rules)
    scenario, cases = select_cases(scenario, args.case, args.frame, args.knowledge)
    _check_planner(scenario, cases, args.planner)
    videos = _video_paths(args.video, cases) if args.video else {}
    path_files = per_case_paths(args.path_out, cases, "--path-out") if args.path_out else {}
    _check_outputs(args, list(videos.values()), list(path_files.values()))

    written = []
    with staged():  # every video, the plot, the JSON and the paths, or none of them
        results = drive_cases(scenario, cases, args, videos)
        rows = [
            {**res.to_json_dict(), "tuning": scenario.tuning.as_dict(), "kernels": kernels}
            for _, res, kernels in results
        ]
        rows = records_in_frame(rows, scenario, cases, args.frame)
        print_table(rows, RUN_COLUMNS, noun="target")
        written += [f"video written to {v}" for v in videos.values()]
        if args.plot:
            from apf_mujoco.bench.plotting import plot_episode

            case, res, _ = results[0]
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
        write_path_files(path_files, rows, written)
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
    ru.add_argument(
        "--knowledge",
        choices=KNOWLEDGE_LEVELS,
        help="override the knowledge of every case run (SCENARIO.md: known, partial or "
        "unknown; default: each case's own)",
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
