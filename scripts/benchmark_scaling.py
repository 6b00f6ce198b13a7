"""Plan time against obstacle count and world size: the kernels' spatial index.

The compiled kernels (:mod:`apf_mujoco.planning.geometry`) answer each query
from a uniform grid of the obstacles, so a query costs time in proportion to
the obstacles near it. This measures, in one run and side by side, the index
and the plain loops over all obstacles (``packed_world.USE_INDEX`` off, the
kernels as they were before the index), on the same worlds and cases -- and
checks that both give the same paths, to the bit:

1. **scaling**: plan time (median, p90, max over the cases) of sparse cluttered
   worlds -- uniformly placed poles (cylinders of radius 0.05-0.15 m, 70 %) and
   crates (rotated boxes, sides 0.1-0.3 m), where the APF is rarely stuck -- for
   every obstacle count and world side (combinations denser than
   ``--max-density`` obstacles per m^2 are left out). Every case has its start
   and goal ``--separation`` apart (default 10-20 m), so a plan walks about the
   same way in every world and its time shows what a step costs there. The
   ``stops`` column counts the cases whose APF got stuck and escaped by
   wall-following (its time is mostly free-space geometry, not the kernels);
   ``no-stop`` is the median of the others;
2. **random worlds** of :func:`apf_mujoco.bench.random_worlds.random_scenario`
   (its obstacle density, 0.08 per m^2);
3. **free space**: building the free-space polygons
   (:meth:`WorldView.free_space`) of a 5000-obstacle world, with each merge
   (the paper's rules: ``cascaded``; ours: ``components``);
4. **replanning**: one :class:`~apf_mujoco.planning.replanning.Replanner` update
   per control step, as the MuJoCo episode makes them (72 rangefinder rays,
   simulated here without MuJoCo), in a 600-obstacle world, per knowledge level;
5. **maps** (not run by default: minutes to an hour): big known maps of the
   world families (:mod:`apf_mujoco.bench.map_speed`) -- per family and side,
   our plan time and length / optimal beside grid A* (pyastar2d, with
   line-of-sight smoothing) and OMPL RRTConnect, the replanning update time
   and the peak memory, and the log-log slope of the plan time against the
   side (``--plot``: that plot);
6. **sensed** (not run by default: minutes): MuJoCo episodes of the world
   families as unknown (or ``--sensed-knowledge partial``) worlds
   (:mod:`apf_mujoco.bench.sensed_speed`) -- the real-time factor and the
   replanning time per control step, beside the same runs with the seen map's
   search started over at every new way (``seen_map_update`` off).

Plans are warm: the kernels are compiled first
(:func:`apf_mujoco.planning.planners.warm_up`) and each world's view, with its
free space at clearance 0 (the reachability check), is built before its cases
are timed (section 3 times that build). Times depend on the machine and its load.

Usage: ``python scripts/benchmark_scaling.py [--quick] [--cases N]
[--brute-cases N] [--counts 10 100 1000 5000] [--sizes 20 50 100 200]
[--separation 10 20] [--no-brute] [--sections scaling random freespace replan maps]
[--rules paper] [--json OUT.json] [--map-families maze rooms grid forest paper_like]
[--map-sizes 20 50 100 200] [--map-seeds 1] [--map-cases 3] [--no-peers]
[--optimum-time-limit 60] [--plot OUT.png] [--sensed-sizes 100 200]
[--sensed-time-limit 120] [--sensed-knowledge unknown]`` (``--quick``: a few
cases, no plain loops beyond 1000 obstacles, about a minute; ``maps`` and
``sensed`` run only when named).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import statistics
import sys
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from apf_mujoco.bench.families import FAMILIES
from apf_mujoco.bench.map_speed import map_speed_markdown, run_map_speed
from apf_mujoco.bench.random_worlds import GenerationError, random_scenario
from apf_mujoco.bench.scenario_writer import shape_to_dict
from apf_mujoco.bench.sensed_speed import run_sensed_speed, sensed_speed_markdown
from apf_mujoco.output import write_json
from apf_mujoco.planning import packed_world
from apf_mujoco.planning.perception import simulate_scan
from apf_mujoco.planning.planners import plan, warm_up
from apf_mujoco.planning.replanning import Replanner
from apf_mujoco.planning.scenario import Box, Cylinder, Params, Scenario, Tuning, scenario_from_dict
from apf_mujoco.planning.world import MERGES, WorldView, merge_for

ROBOT_RADIUS = 0.2


def forest(seed: int, n: int, size: float) -> list[Box | Cylinder]:
    """``n`` poles (70 %) and rotated crates anywhere in the world."""
    rng = np.random.default_rng(seed)
    shapes: list[Box | Cylinder] = []
    for _ in range(n):
        c = (float(rng.uniform(0.0, size)), float(rng.uniform(0.0, size)))
        if rng.random() < 0.7:
            shapes.append(Cylinder(c, float(rng.uniform(0.05, 0.15))))
        else:
            s = rng.uniform(0.1, 0.3, 2)
            shapes.append(Box(c, (float(s[0]), float(s[1])), float(rng.uniform(-1.6, 1.6))))
    return shapes


def build(size: Sequence[float], shapes, *, index: bool, border: bool = True) -> WorldView:
    """A world view with the kernels' index on or off."""
    old = packed_world.USE_INDEX
    packed_world.USE_INDEX = index
    try:
        return WorldView.from_shapes(tuple(size), ROBOT_RADIUS, shapes, border=border)
    finally:
        packed_world.USE_INDEX = old


def cases(
    world: WorldView, n: int, seed: int, separation: Sequence[float] | None = None
) -> list[tuple[np.ndarray, np.ndarray]]:
    """``n`` start-goal pairs in one free component, ``separation`` (lo, hi)
    apart (default: at least a third of the world's side)."""
    rng = np.random.default_rng(seed)
    W, H = world.size
    lo, hi = separation if separation is not None else (min(W, H) / 3, math.inf)
    out: list[tuple[np.ndarray, np.ndarray]] = []
    for _ in range(500 * n):
        if len(out) == n:
            break
        s = rng.uniform(0.5, (W - 0.5, H - 0.5))
        g = rng.uniform(0.5, (W - 0.5, H - 0.5))
        if not lo <= float(np.hypot(*(s - g))) <= hi:
            continue
        if world.clearance(s) < 0.05 or world.clearance(g) < 0.05:
            continue
        if world.connected(s, g):
            out.append((s, g))
    return out


def timed_plans(world, pairs, tuning, planner) -> tuple[list[float], list[Any]]:
    times, results = [], []
    for s, g in pairs:
        t0 = time.perf_counter()
        res = plan(world, s, g, Params(), planner, tuning)
        times.append((time.perf_counter() - t0) * 1e3)
        results.append(res)
    return times, results


def stats(times: Sequence[float]) -> dict[str, float]:
    if not times:
        return {"median": math.nan, "p90": math.nan, "max": math.nan}
    return {
        "median": statistics.median(times),
        "p90": float(np.percentile(times, 90)),
        "max": max(times),
    }


def same(a, b) -> bool:
    return (
        a.success == b.success
        and a.reason == b.reason
        and a.path.tobytes() == b.path.tobytes()
        and a.apf_path.tobytes() == b.apf_path.tobytes()
    )


def _fmt(s: dict[str, float]) -> str:
    if not math.isfinite(s["median"]):
        return f"{'-':>26}"
    return f"{s['median']:8.2f}{s['p90']:9.2f}{s['max']:9.1f}"


def compare(label, shapes, size, args, tuning, seed, separation=None) -> dict[str, Any]:
    """Index vs plain loops on one world: plan times and whether the paths agree."""
    world = build(size, shapes, index=True)
    world.free_space(0.0, merge=merge_for(tuning.rules))
    pairs = cases(world, args.cases, seed, separation)
    t_index, r_index = timed_plans(world, pairs, tuning, args.planner)
    calm = [t for t, r in zip(t_index, r_index, strict=True) if r.wall_follows == 0]
    rec: dict[str, Any] = {
        "world": label,
        "obstacles": len(shapes),
        "size": list(size),
        "cases": len(pairs),
        "success": sum(r.success for r in r_index),
        "stops": sum(r.wall_follows > 0 for r in r_index),
        "no_stop_median_ms": statistics.median(calm) if calm else math.nan,
        "index_ms": stats(t_index),
        "index_times": t_index,
    }
    if not args.no_brute and pairs and len(shapes) <= args.brute_max:
        plain = build(size, shapes, index=False)
        plain.free_space(0.0, merge=merge_for(tuning.rules))
        k = min(len(pairs), args.brute_cases)
        t_brute, r_brute = timed_plans(plain, pairs[:k], tuning, args.planner)
        rec["brute_ms"] = stats(t_brute)
        rec["brute_times"] = t_brute
        # the same cases side by side: the median of the per-case ratios
        rec["ratio"] = statistics.median(b / a for a, b in zip(t_index, t_brute, strict=False))
        rec["identical"] = all(same(a, b) for a, b in zip(r_index, r_brute, strict=False))
    return rec


def print_header() -> None:
    head = (
        f"{'world':<10}{'obst':>6}{'side':>6}{'cases':>6}{'ok':>4}{'stops':>6}"
        f"{'index: median':>15}{'p90':>9}{'max ms':>9}{'no-stop':>9}"
        f"{'brute: median':>15}{'p90':>9}{'max ms':>9}{'ratio':>8}{'same':>6}"
    )
    print(head)
    print("-" * len(head))


def print_row(r: dict[str, Any]) -> None:
    brute = r.get("brute_ms", {"median": math.nan})
    ratio = f"{r['ratio']:7.0f}x" if "ratio" in r else f"{'-':>8}"
    ident = {True: "yes", False: "NO"}.get(r.get("identical"), "-")
    calm = r["no_stop_median_ms"]
    calm_s = f"{calm:9.2f}" if math.isfinite(calm) else f"{'-':>9}"
    print(
        f"{r['world']:<10}{r['obstacles']:>6}{r['size'][0]:>6.0f}{r['cases']:>6}"
        f"{r['success']:>4}{r['stops']:>6}   {_fmt(r['index_ms'])}{calm_s}"
        f"   {_fmt(brute)}{ratio}{ident:>6}"
    )
    sys.stdout.flush()


def section_scaling(args, tuning) -> list[dict[str, Any]]:
    lo, hi = args.separation
    print(
        f"\n1. plan time (ms), poles and crates (0.1-0.3 m), start and goal {lo:g}-{hi:g} m apart"
    )
    print_header()
    out = []
    for size in args.sizes:
        for n in args.counts:
            if n / size**2 > args.max_density:
                continue
            seed = n * 1000 + int(size)
            shapes = forest(seed, n, size)
            rec = compare("forest", shapes, (size, size), args, tuning, seed, args.separation)
            out.append(rec)
            print_row(rec)
    return out


def section_random(args, tuning) -> list[dict[str, Any]]:
    print("\n2. plan time (ms), random_scenario worlds (boxes 0.3-4 m, cylinders 0.2-1.5 m)")
    print_header()
    out = []
    for n in args.random_counts:
        side = max(20.0, round(math.sqrt(n / 0.08), 1))
        for seed in range(args.random_worlds):
            try:
                scn = random_scenario(seed, n_obstacles=n, size=(side, side), solvable=None)
            except GenerationError:
                continue
            rec = compare(f"random-{seed}", list(scn.obstacles), (side, side), args, tuning, seed)
            out.append(rec)
            print_row(rec)
    return out


def section_freespace(args) -> dict[str, Any]:
    n, size = args.freespace_obstacles, 100.0
    shapes = forest(7, n, size)
    print(
        f"\n3. free-space polygons, {n} obstacles in {size:.0f} x {size:.0f} m "
        "(best of the repeats; both merges side by side)"
    )
    rec: dict[str, Any] = {"obstacles": n}
    for offset in (0.0, Params().D0):
        for merge in MERGES:
            times = []
            for _ in range(args.freespace_repeats):
                world = WorldView.from_shapes((size, size), ROBOT_RADIUS, shapes)
                t0 = time.perf_counter()
                polys = world.obstacle_polygons(ROBOT_RADIUS + offset)
                t1 = time.perf_counter()
                world.free_space(offset, merge=merge)
                t2 = time.perf_counter()
                times.append((t1 - t0, t2 - t0))
            grow = min(t[0] for t in times)
            whole = min(t[1] for t in times)
            rec[f"offset_{offset:g}_{merge}"] = {"polygons_s": grow, "free_space_s": whole}
            print(
                f"   offset {offset:.2f} m, merge {merge:<10}: {whole:.3f} s (of which the "
                f"{len(polys)} grown polygons {grow:.3f} s, the rest the union and difference)"
            )
    return rec


def _scenario(shapes, size, start, goal, knowledge) -> Scenario:
    return scenario_from_dict(
        {
            "format": 1,
            "name": "benchmark-replan",
            "world": {"size": [size, size]},
            "robot": {"radius": ROBOT_RADIUS},
            "obstacles": [shape_to_dict(s) for s in shapes],
            "cases": [
                {
                    "name": "c1",
                    "start": [float(start[0]), float(start[1])],
                    "goal": [float(goal[0]), float(goal[1])],
                    "knowledge": knowledge,
                }
            ],
        }
    )


def replan_episode(scn: Scenario, steps: int, index: bool, dt: float = 0.05):
    """Drive a point robot along every plan (``max_speed * dt`` per control step),
    replanning each step with a 72-ray scan; update times (ms) and the plans."""
    old = packed_world.USE_INDEX
    packed_world.USE_INDEX = index
    try:
        case = scn.cases[0]
        rp = Replanner(scn, case, "improved-apf-rs", tuning=scn.tuning)
        q = np.array(case.start, dtype=float)
        goal = np.array(case.goal, dtype=float)
        times, paths = [], []
        for k in range(steps):
            scan = None
            if case.knowledge != "known":
                scan = simulate_scan(
                    q, scn.obstacles, scn.sensing.range, scn.sensing.rays, world_size=scn.world_size
                )
            t0 = time.perf_counter()
            res = rp.update(k * dt, q, goal, scan)
            times.append((time.perf_counter() - t0) * 1e3)
            paths.append(res.path)
            q = _advance(q, res.path, scn.robot.max_speed * dt)
            if float(np.hypot(*(q - goal))) < 0.05:
                break
        return times, paths
    finally:
        packed_world.USE_INDEX = old


def _advance(q: np.ndarray, path: np.ndarray, v: float) -> np.ndarray:
    left = v
    p = q.copy()
    for i in range(1, len(path)):
        seg = path[i] - p
        length = float(np.hypot(*seg))
        if length >= left:
            return p + seg * (left / length)
        left -= length
        p = path[i].copy()
    return p


def section_replan(args) -> list[dict[str, Any]]:
    n, size = args.replan_obstacles, 50.0
    shapes = forest(11, n, size)
    world = WorldView.from_shapes((size, size), ROBOT_RADIUS, shapes)
    (s, g), *_ = cases(world, 1, 11, args.separation)
    print(
        f"\n4. replanning, {n} obstacles in {size:.0f} x {size:.0f} m, 72 rays: ms per update "
        f"({args.replan_steps} control steps)"
    )
    head = (
        f"{'knowledge':<10}{'updates':>8}{'index: median':>15}{'p90':>9}{'max ms':>9}"
        f"{'brute: median':>15}{'p90':>9}{'max ms':>9}{'ratio':>8}{'same':>6}"
    )
    print(head)
    print("-" * len(head))
    out = []
    for knowledge in ("known", "partial", "unknown"):
        for index in (True, False):  # compile whatever this needs before timing
            replan_episode(_scenario(shapes, size, s, g, knowledge), 3, index)
        scn = _scenario(shapes, size, s, g, knowledge)
        t_index, p_index = replan_episode(scn, args.replan_steps, True)
        rec: dict[str, Any] = {
            "knowledge": knowledge,
            "updates": len(t_index),
            "index_ms": stats(t_index),
        }
        line = f"{knowledge:<10}{len(t_index):>8}   {_fmt(rec['index_ms'])}"
        if not args.no_brute:
            scn_b = _scenario(shapes, size, s, g, knowledge)  # its own cached views
            t_brute, p_brute = replan_episode(scn_b, args.replan_steps, False)
            rec["brute_ms"] = stats(t_brute)
            rec["ratio"] = rec["brute_ms"]["median"] / rec["index_ms"]["median"]
            rec["identical"] = len(p_index) == len(p_brute) and all(
                a.tobytes() == b.tobytes() for a, b in zip(p_index, p_brute, strict=True)
            )
            line += f"   {_fmt(rec['brute_ms'])}{rec['ratio']:7.0f}x"
            line += f"{'yes' if rec['identical'] else 'NO':>6}"
        print(line)
        sys.stdout.flush()
        out.append(rec)
    return out


def section_maps(args) -> dict[str, Any]:
    seeds = list(range(args.map_seeds))
    print(
        f"\n5. known maps: {', '.join(args.map_families)} at "
        f"{', '.join(f'{s:g}' for s in args.map_sizes)} m, {len(seeds)} seed(s), "
        f"{args.map_cases} cases each (progress on stderr)"
    )
    sys.stdout.flush()
    report = run_map_speed(
        args.map_families,
        args.map_sizes,
        seeds,
        args.map_cases,
        peers=not args.no_peers,
        replan_steps=args.replan_steps,
        optimum_time_limit=args.optimum_time_limit,
    )
    print(map_speed_markdown(report))
    sys.stdout.flush()
    if args.plot:
        plot_maps(report, args.plot)
        print(f"plot: {args.plot}")
    return report


def section_sensed(args) -> dict[str, Any]:
    print(
        f"\n6. sensed worlds in MuJoCo ({args.sensed_knowledge}): "
        f"{', '.join(args.map_families)} at {', '.join(f'{s:g}' for s in args.sensed_sizes)} m "
        f"(progress on stderr)"
    )
    sys.stdout.flush()
    report = run_sensed_speed(
        args.map_families,
        args.sensed_sizes,
        knowledge=args.sensed_knowledge,
        time_limit=args.sensed_time_limit,
    )
    print(sensed_speed_markdown(report))
    sys.stdout.flush()
    return report


def plot_maps(report: dict[str, Any], out: str) -> None:
    """Log-log plot of the median plan time against the side, per family:
    ours solid, grid A* (query + smoothing) dashed in the same colour."""
    from apf_mujoco.extras import require

    require("matplotlib", "plot", "--plot")
    import matplotlib
    import matplotlib.ticker

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 5))
    for k, (family, s) in enumerate(report["slopes"].items()):
        colour = f"C{k}"
        ax.plot(s["sizes"], s["plan_ms_median"], "o-", color=colour, label=f"{family}: ours")
        if any(math.isfinite(v) for v in s["astar_ms_median"]):
            ax.plot(s["sizes"], s["astar_ms_median"], "s--", color=colour, label=f"{family}: A*")
    ax.set_xscale("log")
    ax.set_yscale("log")
    sides = sorted({x for s in report["slopes"].values() for x in s["sizes"]})
    ax.set_xticks(sides, [f"{x:g}" for x in sides])
    ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax.set_xlabel("world side (m)")
    ax.set_ylabel("median plan time (ms)")
    ax.set_title("Known maps: ours (solid) and grid A* + smoothing (dashed)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)


def _add_world_options(ap: argparse.ArgumentParser) -> None:
    """The options of the scaling, random, free-space and replanning sections."""
    ap.add_argument("--quick", action="store_true", help="few cases, no 5000-obstacle brute force")
    ap.add_argument("--cases", type=int, default=10, help="cases per world (default 10)")
    ap.add_argument(
        "--brute-cases",
        type=int,
        default=None,
        help="of them planned with the plain loops too (default: all)",
    )
    ap.add_argument(
        "--brute-max",
        type=int,
        default=10**9,
        help="plain loops only in worlds of at most this many obstacles",
    )
    ap.add_argument("--counts", type=int, nargs="+", default=[10, 100, 1000, 5000])
    ap.add_argument("--sizes", type=float, nargs="+", default=[20.0, 50.0, 100.0, 200.0])
    ap.add_argument(
        "--separation",
        type=float,
        nargs=2,
        default=(10.0, 20.0),
        metavar=("LO", "HI"),
        help="start-goal distance of the scaling cases (m, default 10 20)",
    )
    ap.add_argument(
        "--max-density",
        type=float,
        default=0.6,
        help="leave out worlds with more obstacles per m^2 (default 0.6)",
    )
    ap.add_argument("--random-counts", type=int, nargs="+", default=[40, 150, 600])
    ap.add_argument("--random-worlds", type=int, default=3, help="random_scenario worlds per count")
    ap.add_argument("--freespace-obstacles", type=int, default=5000)
    ap.add_argument("--freespace-repeats", type=int, default=2)
    ap.add_argument("--replan-obstacles", type=int, default=600)
    ap.add_argument("--replan-steps", type=int, default=200)
    ap.add_argument("--planner", default="improved-apf-rs")
    ap.add_argument(
        "--rules",
        default=None,
        help="tuning.rules (when this version has it): 'paper' or 'ours' (default: its default)",
    )
    ap.add_argument("--no-brute", action="store_true", help="the index only")


def _add_section_options(ap: argparse.ArgumentParser) -> None:
    """Which sections run, the maps section's options, and the outputs."""
    ap.add_argument(
        "--sections",
        nargs="+",
        default=["scaling", "random", "freespace", "replan"],
        choices=["scaling", "random", "freespace", "replan", "maps", "sensed"],
        help="sections to run (default: all but maps and sensed, which are slow)",
    )
    ap.add_argument(
        "--sensed-sizes",
        type=float,
        nargs="+",
        default=[100.0, 200.0],
        help="sensed: world sides, m (default 100 200)",
    )
    ap.add_argument(
        "--sensed-time-limit",
        type=float,
        default=120.0,
        help="sensed: simulated s per episode at most (default 120)",
    )
    ap.add_argument(
        "--sensed-knowledge",
        choices=["unknown", "partial"],
        default="unknown",
        help="sensed: what the robot knows of the map (default unknown)",
    )
    ap.add_argument(
        "--map-families",
        nargs="+",
        choices=FAMILIES,
        default=list(FAMILIES),
        help="maps: world families (default: all)",
    )
    ap.add_argument(
        "--map-sizes",
        type=float,
        nargs="+",
        default=[20.0, 50.0, 100.0, 200.0],
        help="maps: world sides, m (default 20 50 100 200)",
    )
    ap.add_argument(
        "--map-seeds", type=int, default=1, help="maps: seeds per world, 0.. (default 1: seed 0)"
    )
    ap.add_argument("--map-cases", type=int, default=3, help="maps: cases per world (default 3)")
    ap.add_argument("--no-peers", action="store_true", help="maps: no grid A*, no RRTConnect")
    ap.add_argument(
        "--optimum-time-limit",
        type=float,
        default=60.0,
        help="maps: s per case for the optimum (default 60)",
    )
    ap.add_argument("--plot", metavar="OUT.png", help="maps: log-log plot of plan ms vs side")
    ap.add_argument("--json", metavar="OUT.json", help="also write every measurement")


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    _add_world_options(ap)
    _add_section_options(ap)
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    if args.map_seeds < 1 or args.map_cases < 1:
        ap.error("--map-seeds and --map-cases: at least 1")
    if args.plot and "maps" not in args.sections:
        ap.error("--plot: draws the maps section; add --sections maps")
    if args.brute_cases is None:
        args.brute_cases = args.cases
    if args.quick:
        args.cases = min(args.cases, 4)
        args.brute_cases = min(args.brute_cases, 2)
        args.random_worlds = min(args.random_worlds, 1)
        args.replan_steps = min(args.replan_steps, 60)
        args.freespace_repeats = 1
        args.brute_max = min(args.brute_max, 1000)
    tuning = Tuning(plan_time_budget_s=3600.0)  # the plain loops must not run out of time
    if args.rules is not None:
        if "rules" not in {f.name for f in dataclasses.fields(Tuning)}:
            ap.error("--rules: this version's Tuning has no rules")
        tuning = dataclasses.replace(tuning, rules=args.rules)
    t0 = time.perf_counter()
    warm_up()
    print(f"kernels loaded in {time.perf_counter() - t0:.1f} s; planner {args.planner}")
    report: dict[str, Any] = {"planner": args.planner}
    if "scaling" in args.sections:
        report["scaling"] = section_scaling(args, tuning)
    if "random" in args.sections:
        report["random"] = section_random(args, tuning)
    if "freespace" in args.sections:
        report["freespace"] = section_freespace(args)
    if "replan" in args.sections:
        report["replan"] = section_replan(args)
    if "maps" in args.sections:
        report["maps"] = section_maps(args)
    if "sensed" in args.sections:
        report["sensed"] = section_sensed(args)
    if args.json:
        write_json(args.json, report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
