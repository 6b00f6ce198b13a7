"""``apf-mujoco plan``: plan cases on the static map (geometry only, no MuJoCo),
print a table and optionally write the results (JSON), the paths (``--path-out``)
and draw the plans; points in the world or the map frame (``--frame``)."""

from __future__ import annotations

import argparse

from apf_mujoco.cli.checks import _check_options, _check_outputs, _switch_off
from apf_mujoco.cli.map_frame import (
    per_case_paths,
    records_in_frame,
    select_cases,
    write_path_files,
)
from apf_mujoco.cli.parsing import PLANNER_HELP, add_case_command
from apf_mujoco.cli.results import finish, print_table, write_results
from apf_mujoco.output import staged
from apf_mujoco.planning import kernel_mode
from apf_mujoco.planning.planners import PLANNERS, plan_case
from apf_mujoco.planning.scenario import load_scenario
from apf_mujoco.planning.world import WorldView


def plan_results(scenario, cases, planner: str) -> list[dict]:
    """Plan every case (geometry only) and return SCENARIO.md result records."""
    from apf_mujoco.planning.planners import warm_up

    kernel_mode.choose_kernels(allow_interpreted=True, sensed=False)  # a fresh install: no wait
    warm_up(sensed=False)  # geometry only: the sensed kernels are not used
    out = []
    for case in cases:
        # geometry-only planning: the static map at t=0 (sensing needs `run`)
        known = case if case.knowledge == "known" else _as_known(case)
        world = WorldView.for_case(scenario, known)
        start = kernel_mode.mark()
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
                "kernels": kernel_mode.since(start),
                "_result": res,
            }
        )
    return out


def _as_known(case):
    import dataclasses

    return dataclasses.replace(case, knowledge="known")


def cmd_plan(args: argparse.Namespace) -> int:
    _check_options(args)
    scenario = _switch_off(load_scenario(args.scenario), args.without, args.rules)
    scenario, cases = select_cases(scenario, args.case, args.frame)
    path_files = per_case_paths(args.path_out, cases, "--path-out") if args.path_out else {}
    _check_outputs(args, paths=list(path_files.values()))
    rows = plan_results(scenario, cases, args.planner)
    rows = records_in_frame(rows, scenario, cases, args.frame)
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
            write_results(args.json, records, written)
        write_path_files(path_files, rows, written)
    return finish(written, rows)


def add_plan_command(sub) -> None:
    """``apf-mujoco plan``: its options."""
    pl = add_case_command(
        sub,
        "plan",
        summary="plan cases geometrically (no simulation)",
        description="Plan cases on the static map (geometry only, no MuJoCo) and print a table.",
        planners=PLANNERS,
        planner_help=PLANNER_HELP,
        plot_help="draw the plans (paper Fig. 13)",
    )
    pl.set_defaults(func=cmd_plan)
