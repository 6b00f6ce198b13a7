"""``apf-mujoco``: plan, drive and render the improved APF + RS from the command line.

Exit codes (SCENARIO.md): 0 when every selected case succeeded, 1 when any
failed to reach its goal, 2 for bad input or usage (one clear message on
stderr, never a traceback).
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence

import numpy as np

from apf_mujoco.output import OutputError, check_writable, write_json
from apf_mujoco.planning.planners import DEFAULT_PLANNER, PLANNERS, PlannerError, plan_case
from apf_mujoco.planning.scenario import ScenarioError, load_scenario
from apf_mujoco.planning.world import WorldView

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2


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
                "sim_time_s": 0.0,
                "reason": res.reason,
                "path": res.path.tolist(),
                "apf_path": res.apf_path.tolist(),
                "apf_path_length": res.apf_length,
                "min_clearance": res.min_clearance(world),
                "wall_follows": res.wall_follows,
                "direction": res.direction,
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


def _check_outputs(args: argparse.Namespace) -> None:
    """Fail before any work when an output path cannot be written."""
    for flag in ("json", "plot"):
        if getattr(args, flag, None):
            check_writable(getattr(args, flag), f"--{flag}")


def cmd_plan(args: argparse.Namespace) -> int:
    _check_outputs(args)
    scenario = load_scenario(args.scenario)
    cases = scenario.select_cases(args.case)
    rows = plan_results(scenario, cases, args.planner)
    print_table(rows)
    if args.plot:
        from apf_mujoco.bench.plotting import plot_plans

        plot_plans(
            scenario,
            [(c, r["_result"]) for c, r in zip(cases, rows, strict=True)],
            args.plot,
            title=f"{scenario.name}: {args.planner}",
        )
        print(f"plot written to {args.plot}")
    if args.json:
        write_json(args.json, [{k: v for k, v in r.items() if k != "_result"} for r in rows])
        print(f"results written to {args.json}")
    return EXIT_OK if all(r["success"] for r in rows) else EXIT_FAILED


def _video_path(template: str, case_name: str, n_cases: int) -> str:
    """``--video`` for one case: ``{case}`` is replaced; several cases get a suffix."""
    if "{case}" in template:
        return template.replace("{case}", case_name)
    if n_cases == 1:
        return template
    from pathlib import Path

    p = Path(template)
    return str(p.with_name(f"{p.stem}_{case_name}{p.suffix or '.mp4'}"))


def cmd_run(args: argparse.Namespace) -> int:
    _check_outputs(args)
    scenario = load_scenario(args.scenario)
    cases = scenario.select_cases(args.case)
    videos = {}
    if args.video:
        for c in cases:
            videos[c.name] = check_writable(_video_path(args.video, c.name, len(cases)), "--video")
    from tqdm import tqdm

    from apf_mujoco.sim.episode import run_episode

    rows, results = [], []
    bar = tqdm(
        cases, desc="cases", unit="case", disable=None if len(cases) > 1 else True, leave=False
    )
    for case in bar:
        bar.set_postfix_str(case.name)
        kw = dict(seed=args.seed)
        if case.name in videos:
            from apf_mujoco.sim.render import record_episode

            res = record_episode(
                scenario,
                case,
                videos[case.name],
                args.planner,
                width=args.width,
                height=args.height,
                fps=args.fps,
                camera=args.camera,
                show_rays=args.rays,
                **kw,
            )
        else:
            res = run_episode(scenario, case, args.planner, **kw)
        results.append((case, res))
        rows.append(res.to_json_dict())
    bar.close()
    print_table(rows, RUN_COLUMNS, noun="target")
    for v in videos.values():
        print(f"video written to {v}")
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
        print(f"plot written to {args.plot}")
    if args.json:
        write_json(args.json, rows)
        print(f"results written to {args.json}")
    return EXIT_OK if all(r["success"] for r in rows) else EXIT_FAILED


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if v <= 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {v}")
    return v


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one clear line, exit 2, no traceback
        raise UsageError(f"{self.prog}: {message}")


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="apf-mujoco", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    pl = sub.add_parser("plan", help="plan cases geometrically (no simulation)")
    pl.add_argument("scenario", help="scenario file (YAML or JSON, see SCENARIO.md)")
    pl.add_argument("--case", action="append", metavar="NAME", help="case to plan (repeatable)")
    pl.add_argument("--planner", choices=PLANNERS, default=DEFAULT_PLANNER)
    pl.add_argument("--json", metavar="PATH", help="write the results as a JSON list")
    pl.add_argument("--plot", metavar="PATH", help="write a PNG of the plans (paper Fig. 13)")
    pl.set_defaults(func=cmd_plan)

    from apf_mujoco.planning.replanning import REPLANNERS

    ru = sub.add_parser("run", help="drive cases in MuJoCo (headless), optionally as videos")
    ru.add_argument("scenario", help="scenario file (YAML or JSON, see SCENARIO.md)")
    ru.add_argument("--case", action="append", metavar="NAME", help="case to run (repeatable)")
    ru.add_argument(
        "--planner",
        choices=sorted(set(PLANNERS) | set(REPLANNERS)),
        default=DEFAULT_PLANNER,
        help="planner (replanning cases accept apf, improved-apf, improved-apf-rs)",
    )
    ru.add_argument("--json", metavar="PATH", help="write the results as a JSON list")
    ru.add_argument("--plot", metavar="PATH", help="PNG of the first case's driven path")
    ru.add_argument(
        "--video",
        metavar="PATH",
        help="MP4 per case ('{case}' in PATH is replaced by the case name)",
    )
    ru.add_argument("--camera", choices=("top_down", "tracking"), default="top_down")
    ru.add_argument("--width", type=_positive_int, default=640)
    ru.add_argument("--height", type=_positive_int, default=480)
    ru.add_argument("--fps", type=_positive_int, default=30)
    ru.add_argument("--rays", action="store_true", help="draw the rangefinder rays and hits")
    ru.add_argument("--seed", type=int, default=0, help="seed of wall-following rule (d)")
    ru.set_defaults(func=cmd_run)

    # commands with parsers of their own (their --help lists their options)
    for name, text in DELEGATED.items():
        sub.add_parser(name, help=text[1], add_help=False)
    return p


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


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in DELEGATED:
        import importlib

        module = importlib.import_module(DELEGATED[argv[0]][0])
        return module.main(argv[1:], prog=f"apf-mujoco {argv[0]}")
    try:
        args = build_parser().parse_args(argv)
        return args.func(args)
    except (UsageError, ScenarioError, PlannerError, OutputError, _render_error()) as e:
        print(f"error: {e}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
