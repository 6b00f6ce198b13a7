"""Figures in the style of the seed paper (Li, Tamura, Yamashita, Asama 2013).

============================  ==================================================
:func:`draw_world`            the world, its static and moving obstacles
:func:`plot_plans`            Fig. 13: APF point sequences (blue) and RS paths (red)
:func:`plot_bar_per_case`     Figs. 14, 15, 17: a grouped bar chart per case
:func:`plot_parameter_study`  Figs. 22-24: one line per series over a parameter
:func:`plot_episode`          one MuJoCo episode: driven, planned, APF, target
============================  ==================================================

Everything is headless: figures are :class:`matplotlib.figure.Figure` objects
rendered by the Agg backend, never pyplot windows, so no display is needed and
no global figure state is touched. Matplotlib (the ``plot`` extra) is imported
lazily, inside the functions, through :func:`apf_mujoco.extras.require`, so
importing this module is cheap and a missing matplotlib is one clear error
naming the extra. Every ``plot_*`` function writes the format its path's
extension names (:data:`apf_mujoco.output.PLOT_FORMATS`: ``.png``, ``.jpg``/``.jpeg``,
``.pdf``, ``.svg``; anything else is a :class:`~apf_mujoco.output.OutputError`
before any drawing) atomically (a temporary file in the target directory, then
:func:`os.replace`), creates missing parent directories and returns the path.

Run ``python -m apf_mujoco.bench.plotting SCENARIO OUT.png`` to plan every known case
of a scenario file and draw them all in one figure.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from apf_mujoco.extras import require
from apf_mujoco.output import PLOT_FORMATS, atomic_path, output_format
from apf_mujoco.planning.scenario import Box, Case, Cylinder, Scenario

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    from apf_mujoco.planning.planners import PlanResult

__all__ = [
    "APF_COLOR",
    "DPI",
    "DRIVEN_COLOR",
    "FAILED_COLOR",
    "OPTIMUM_COLOR",
    "RS_COLOR",
    "TARGET_COLOR",
    "draw_world",
    "main",
    "plot_bar_per_case",
    "plot_episode",
    "plot_parameter_study",
    "plot_plans",
]

DPI = 120
RS_COLOR = "#e00000"  # the regression-search path: red, as in the paper
APF_COLOR = "#0033ee"  # the improved-APF point sequence: blue
OPTIMUM_COLOR = "#1a9a1a"  # the true shortest path: green, dashed
FAILED_COLOR = "#8c8c8c"  # a plan that did not reach its goal: grey, dashed
DRIVEN_COLOR = "#000000"  # the trajectory the simulated robot drove
TARGET_COLOR = "#ff8c00"  # the moving target's trail
MARKER_COLOR = "#222222"  # start (circle) and goal (star)
STATIC_FACE, STATIC_EDGE = "0.55", "0.25"
MOVING_FACE, MOVING_EDGE = "0.85", "0.45"


# ------------------------------------------------------------------------ helpers


def _matplotlib(what: str = "plotting") -> None:
    """Import matplotlib or raise :class:`~apf_mujoco.extras.MissingExtraError` (extra ``plot``)."""
    require("matplotlib", "plot", what)


def _start(path: str | os.PathLike[str] | None) -> None:
    """Checks before drawing: matplotlib is there, ``path`` names a format we write."""
    _matplotlib()
    if path is not None:
        output_format(path, PLOT_FORMATS, "plot")


def _new_figure(width: float, height: float) -> Figure:
    """A pyplot-free figure (rendered by Agg on save; no display needed)."""
    _matplotlib()
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), dpi=DPI, layout="constrained")


#: Per format: extra ``savefig`` arguments (no timestamps, so reruns give equal files).
_SAVE_KW: dict[str, dict[str, Any]] = {
    "png": {},
    "jpeg": {"pil_kwargs": {"quality": 92}},
    "pdf": {"metadata": {"CreationDate": None}},
    "svg": {"metadata": {"Date": None}},
}


def _save(fig: Figure, path: str | os.PathLike[str]) -> Path:
    """Write ``fig`` to ``path`` in the format of its extension, atomically.

    Creates parent directories; :class:`~apf_mujoco.output.OutputError` for an
    extension not in :data:`~apf_mujoco.output.PLOT_FORMATS`, and its
    :class:`~apf_mujoco.output.WriteError` when writing fails (a full disk).
    """
    import matplotlib

    fmt = output_format(path, PLOT_FORMATS, "plot")
    # a fixed salt makes the SVG's element ids, and so the file, the same on every run
    with matplotlib.rc_context({"svg.hashsalt": "apf-mujoco"}), atomic_path(path, "plot") as tmp:
        fig.savefig(tmp, format=fmt, dpi=DPI, facecolor="white", **_SAVE_KW[fmt])
    return Path(path)


def _points(a: object, what: str) -> np.ndarray:
    """``a`` as a float (N, 2) array (N may be 0); ValueError if it is not one."""
    arr = np.asarray(a, dtype=np.float64)
    if arr.size == 0:
        return np.zeros((0, 2))
    if arr.ndim == 1 and arr.shape[0] == 2:
        arr = arr[None]
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"{what} must be an (N, 2) array of points, got shape {arr.shape}")
    return arr


def _shape_patch(shape: Box | Cylinder, **style: Any) -> Patch:
    from matplotlib.patches import Circle, Polygon

    if isinstance(shape, Cylinder):
        return Circle(shape.center, shape.radius, **style)
    return Polygon(shape.corners(), closed=True, **style)


def _mark_start_goal(ax: Axes, start: Sequence[float], goal: Sequence[float]) -> None:
    ax.plot(*start, "o", ms=7, mfc="white", mec=MARKER_COLOR, mew=1.6, zorder=6)
    ax.plot(*goal, "*", ms=12, mfc=MARKER_COLOR, mec="white", mew=0.6, zorder=6)


def _label_near(ax: Axes, xy: Sequence[float], text: str, world: Sequence[float]) -> None:
    """A small boxed label next to ``xy``, on the side facing the world's middle."""
    right = xy[0] > world[0] / 2.0
    top = xy[1] > world[1] / 2.0
    ax.annotate(
        text,
        xy=(xy[0], xy[1]),
        xytext=(-7 if right else 7, -7 if top else 7),
        textcoords="offset points",
        ha="right" if right else "left",
        va="top" if top else "bottom",
        fontsize=8,
        zorder=7,
        bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.8},
    )


def _legend_handles(
    failed: Sequence[str], *, apf_label: str | None, rs: bool, optimum: bool
) -> list[Any]:
    """Proxy artists: one legend entry per style (and one per failed plan)."""
    from matplotlib.lines import Line2D

    handles: list[Any] = []
    if apf_label:
        handles.append(Line2D([], [], color=APF_COLOR, lw=0.9, marker=".", ms=3, label=apf_label))
    if rs:
        handles.append(
            Line2D(
                [], [], color=RS_COLOR, lw=2.0, marker="o", ms=3.5, label="regression search path"
            )
        )
    if optimum:
        handles.append(Line2D([], [], color=OPTIMUM_COLOR, lw=1.6, ls="--", label="shortest path"))
    handles += [
        Line2D([], [], ls="", marker="o", ms=7, mfc="white", mec=MARKER_COLOR, label="start"),
        Line2D([], [], ls="", marker="*", ms=11, color=MARKER_COLOR, label="goal"),
    ]
    for text in failed:
        handles.append(
            Line2D([], [], color=FAILED_COLOR, lw=1.4, ls="--", marker="x", ms=6, label=text)
        )
    return handles


# -------------------------------------------------------------------------- world


def draw_world(ax: Axes, scenario: Scenario, *, moving_t: float | None = 0.0) -> Axes:
    """Draw the world of ``scenario`` into ``ax`` and return ``ax``.

    The world border is a black frame; static boxes (rotated by their yaw) and
    cylinders are filled grey. Moving obstacles are drawn lighter and hatched
    where they are at time ``moving_t`` (seconds), with their motion path
    dotted; ``moving_t=None`` leaves them out. The axes get equal aspect, the
    world as limits, metre labels and a light grid below everything.
    """
    _matplotlib()
    from matplotlib.patches import Rectangle

    w, h = scenario.world_size
    for shape in scenario.obstacles:
        ax.add_patch(_shape_patch(shape, fc=STATIC_FACE, ec=STATIC_EDGE, lw=0.8, zorder=2))
    if moving_t is not None:
        for mover in scenario.moving_obstacles:
            route = np.asarray(mover.motion.path)
            ax.plot(route[:, 0], route[:, 1], ls=":", lw=0.8, color=MOVING_EDGE, zorder=2)
            ax.add_patch(
                _shape_patch(
                    mover.shape_at(moving_t),
                    fc=MOVING_FACE,
                    ec=MOVING_EDGE,
                    hatch="///",
                    lw=0.8,
                    zorder=2,
                )
            )
    ax.add_patch(Rectangle((0.0, 0.0), w, h, fill=False, ec="black", lw=1.6, zorder=3))
    ax.set_xlim(0.0, w)
    ax.set_ylim(0.0, h)
    ax.set_aspect("equal")
    ax.set_axisbelow(True)
    ax.grid(True, color="0.85", lw=0.5)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    return ax


# ---------------------------------------------------------------------------- plans


def _draw_plan(
    ax: Axes,
    case: Case,
    result: PlanResult,
    optimum: np.ndarray | None,
) -> None:
    """One case's APF points, RS path, optional optimum, start and goal."""
    apf = _points(result.apf_path, f"{case.name}: apf_path")
    rs = _points(result.path, f"{case.name}: path")
    if _same(apf, rs):  # a planner without RS drives the APF points themselves
        rs = np.zeros((0, 2))
    if optimum is not None and len(optimum) >= 2:
        ax.plot(optimum[:, 0], optimum[:, 1], color=OPTIMUM_COLOR, lw=1.6, ls="--", zorder=3)
    if result.success:
        if len(apf):
            ax.plot(apf[:, 0], apf[:, 1], color=APF_COLOR, lw=0.9, marker=".", ms=2.5, zorder=4)
        if len(rs):
            ax.plot(rs[:, 0], rs[:, 1], color=RS_COLOR, lw=2.0, marker="o", ms=3.5, zorder=5)
    else:
        # the longer of the two shows how far the planner got before it gave up
        tried = apf if len(apf) >= len(rs) else rs
        if len(tried):
            ax.plot(tried[:, 0], tried[:, 1], color=FAILED_COLOR, lw=1.4, ls="--", zorder=4)
            ax.plot(*tried[-1], "x", color=FAILED_COLOR, ms=9, mew=2.2, zorder=6)
    _mark_start_goal(ax, case.start, case.goal)


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and bool(np.array_equal(a, b))


def _failure_text(case: Case, result: PlanResult) -> str:
    return f"{case.name}: failed ({result.reason or 'unknown reason'})"


def plot_plans(
    scenario: Scenario,
    results: Sequence[tuple[Case, PlanResult]],
    path: str | os.PathLike[str],
    *,
    title: str | None = None,
    optimum: Mapping[str, np.ndarray] | None = None,
    per_case: bool = False,
) -> Path:
    """Draw planned paths on the world (the paper's Fig. 13) and write a figure.

    For each ``(case, result)`` the APF point sequence (``result.apf_path``) is
    a thin blue line of dots and the path to drive (``result.path``, the RS
    path) a thicker red line with its anchors marked; ``optimum[case.name]``,
    when given, a green dashed line. The start is a hollow circle, the goal a
    star, and the case name sits next to the start. A failed plan is a grey
    dashed line with an ``x`` where it stopped, its reason in the label and the
    legend. All cases share one figure (as in Fig. 13); ``per_case=True`` gives
    a grid of subplots, one per case, titled with the path lengths.

    Returns the written path.
    """
    if not results:
        raise ValueError("plot_plans needs at least one (case, result) pair")
    _start(path)
    optimum = {k: _points(v, f"optimum[{k!r}]") for k, v in (optimum or {}).items()}
    planner = results[0][1].planner
    if title is None:
        title = f"{scenario.name}: {planner}"
    failed = [_failure_text(c, r) for c, r in results if not r.success]
    drawn = [r for _, r in results if r.success]  # failed plans are drawn grey
    any_rs = any(not _same(_points(r.apf_path, ""), _points(r.path, "")) for r in drawn)
    apf_label = ("APF points" if planner == "apf" else "improved APF points") if drawn else None
    handles = _legend_handles(failed, apf_label=apf_label, rs=any_rs, optimum=bool(optimum))
    w, h = scenario.world_size
    aspect = h / w

    if not per_case:
        fig = _new_figure(9.0, max(4.0, 6.6 * aspect))
        ax = fig.add_subplot()
        draw_world(ax, scenario)
        labels: dict[tuple[float, float], list[str]] = {}
        for case, result in results:
            _draw_plan(ax, case, result, optimum.get(case.name))
            text = case.name if result.success else f"{case.name} \u2717 {result.reason}"
            labels.setdefault((round(case.start[0], 6), round(case.start[1], 6)), []).append(text)
        for xy, names in labels.items():  # cases sharing a start share one label
            _label_near(ax, xy, ", ".join(names), scenario.world_size)
        ax.set_title(title)
        fig.legend(handles=handles, loc="outside right upper", fontsize=8)
        return _save(fig, path)

    n = len(results)
    ncols = math.ceil(math.sqrt(n))
    nrows = math.ceil(n / ncols)
    fig = _new_figure(3.4 * ncols + 2.4, 3.4 * nrows * aspect + 0.6)
    axes = fig.subplots(nrows, ncols, squeeze=False)
    for ax, (case, result) in zip(axes.flat, results, strict=False):
        draw_world(ax, scenario)
        _draw_plan(ax, case, result, optimum.get(case.name))
        if result.success:
            sub = f"{case.name}: RS {result.path_length:.2f} m, APF {result.apf_length:.2f} m"
            if case.name in optimum and len(optimum[case.name]) >= 2:
                best = float(np.hypot(*np.diff(optimum[case.name], axis=0).T).sum())
                sub += f", opt {best:.2f} m"
        else:
            sub = _failure_text(case, result)
        ax.set_title(sub, fontsize=8)
        ax.tick_params(labelsize=7)
        ax.set_xlabel("x [m]", fontsize=7)
        ax.set_ylabel("y [m]", fontsize=7)
    for ax in axes.flat[n:]:
        ax.set_axis_off()
    fig.suptitle(title)
    fig.legend(handles=handles, loc="outside right upper", fontsize=8)
    return _save(fig, path)


# ---------------------------------------------------------------------------- charts


def _series_arrays(series: Mapping[str, Sequence[float]], n: int, what: str) -> list[np.ndarray]:
    if not series:
        raise ValueError("series must name at least one series")
    out = []
    for name, values in series.items():
        arr = np.asarray(values, dtype=np.float64).reshape(-1)
        if len(arr) != n:
            raise ValueError(f"series {name!r} has {len(arr)} values for {n} {what}")
        out.append(np.where(np.isfinite(arr), arr, np.nan))
    return out


def plot_bar_per_case(
    labels: Sequence[str],
    series: Mapping[str, Sequence[float]],
    path: str | os.PathLike[str],
    *,
    ylabel: str,
    title: str,
    logy: bool = False,
) -> Path:
    """A grouped bar chart, one group per label, one bar colour per series.

    For the paper's Fig. 14 (path length per case), Fig. 15 (planning time per
    case) and Fig. 17 (time steps to catch a moving target). Every series needs
    one value per label; non-finite values (a failed case) get no bar but an
    ``x`` on the axis. ``logy`` uses a logarithmic y axis. Returns the path.
    """
    labels = [str(s) for s in labels]
    n = len(labels)
    if n == 0:
        raise ValueError("plot_bar_per_case needs at least one label")
    _start(path)
    values = _series_arrays(series, n, "labels")
    k = len(values)
    width = 0.8 / k
    x = np.arange(n, dtype=np.float64)
    fig = _new_figure(min(14.0, max(6.0, 0.5 * n * k**0.5 + 2.5)), 4.2)
    ax = fig.add_subplot()
    for i, (name, vals) in enumerate(zip(series, values, strict=True)):
        pos = x - 0.4 + width * (i + 0.5)
        ok = np.isfinite(vals)
        bars = ax.bar(pos[ok], vals[ok], width * 0.92, label=name, zorder=3)
        missing = pos[~ok]
        if len(missing):
            color = bars.patches[0].get_facecolor() if bars.patches else "0.3"
            ax.plot(missing, np.zeros(len(missing)), "x", color=color, ms=7, mew=2, zorder=4)
    ax.set_xticks(x, labels)
    if n > 8 and max(len(s) for s in labels) > 3:
        ax.tick_params(axis="x", labelrotation=45)
    if logy:
        ax.set_yscale("log")
    ax.set_xlim(-0.6, n - 0.4)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.set_axisbelow(True)
    ax.grid(True, axis="y", color="0.85", lw=0.5)
    ax.legend(fontsize=8)
    return _save(fig, path)


_MARKERS = ("o", "s", "^", "D", "v", "P", "X", "<", ">", "h")


def plot_parameter_study(
    xs: Sequence[float],
    series: Mapping[str, Sequence[float]],
    path: str | os.PathLike[str],
    *,
    xlabel: str,
    ylabel: str,
    title: str,
) -> Path:
    """A line plot with markers, one line per series over ``xs`` (Figs. 22-24).

    Every series needs one value per x; non-finite values leave a gap.
    Returns the written path.
    """
    x = np.asarray(xs, dtype=np.float64).reshape(-1)
    if len(x) == 0:
        raise ValueError("plot_parameter_study needs at least one x value")
    _start(path)
    values = _series_arrays(series, len(x), "x values")
    fig = _new_figure(6.4, 4.2)
    ax = fig.add_subplot()
    for i, (name, vals) in enumerate(zip(series, values, strict=True)):
        ax.plot(x, vals, marker=_MARKERS[i % len(_MARKERS)], ms=5, lw=1.5, label=name)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, color="0.85", lw=0.5)
    ax.legend(fontsize=8)
    return _save(fig, path)


# --------------------------------------------------------------------------- episode


def plot_episode(
    scenario: Scenario,
    case: Case,
    driven: np.ndarray,
    planned: np.ndarray | None,
    apf: np.ndarray | None,
    path: str | os.PathLike[str],
    *,
    target_trail: np.ndarray | None = None,
    title: str | None = None,
    moving_t: float | None = 0.0,
) -> Path:
    """Draw one simulated episode on the world and write a figure.

    ``driven`` (the robot centre over time) is black, with the robot's disc at
    its last position; ``planned`` (the RS path) red with anchors; ``apf`` (the
    APF point sequence) thin blue; ``target_trail`` (a moving target's
    positions) orange with a diamond where it ended. Moving obstacles are drawn
    where they are at ``moving_t`` (``None``: left out). Returns the path.
    """
    _start(path)
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle

    drv = _points(driven, "driven")
    w, h = scenario.world_size
    fig = _new_figure(8.6, max(4.0, 6.4 * h / w))
    ax = fig.add_subplot()
    draw_world(ax, scenario, moving_t=moving_t)
    handles: list[Any] = []
    if apf is not None and len(a := _points(apf, "apf")):
        ax.plot(a[:, 0], a[:, 1], color=APF_COLOR, lw=0.9, marker=".", ms=2.5, zorder=4)
        handles.append(Line2D([], [], color=APF_COLOR, lw=0.9, marker=".", label="APF points"))
    if planned is not None and len(p := _points(planned, "planned")):
        ax.plot(p[:, 0], p[:, 1], color=RS_COLOR, lw=1.8, marker="o", ms=3.5, zorder=5)
        handles.append(Line2D([], [], color=RS_COLOR, lw=1.8, marker="o", label="planned (RS)"))
    if target_trail is not None and len(tt := _points(target_trail, "target_trail")):
        ax.plot(tt[:, 0], tt[:, 1], color=TARGET_COLOR, lw=2.0, zorder=5)
        ax.plot(*tt[-1], "D", color=TARGET_COLOR, mec="black", mew=0.6, ms=6, zorder=7)
        handles.append(Line2D([], [], color=TARGET_COLOR, lw=2.0, label="target trail"))
    if len(drv):
        ax.plot(drv[:, 0], drv[:, 1], color=DRIVEN_COLOR, lw=1.6, zorder=6)
        ax.add_patch(
            Circle(drv[-1], scenario.robot.radius, fill=False, ec=DRIVEN_COLOR, lw=1.2, zorder=6)
        )
        handles.append(Line2D([], [], color=DRIVEN_COLOR, lw=1.6, label="driven"))
    _mark_start_goal(ax, case.start, case.goal)
    _label_near(ax, case.start, case.name, scenario.world_size)
    handles += [
        Line2D([], [], ls="", marker="o", ms=7, mfc="white", mec=MARKER_COLOR, label="start"),
        Line2D([], [], ls="", marker="*", ms=11, color=MARKER_COLOR, label="goal (target start)"),
    ]
    ax.set_title(title if title is not None else f"{scenario.name} / {case.name}")
    fig.legend(handles=handles, loc="outside right upper", fontsize=8)
    return _save(fig, path)


# ------------------------------------------------------------------------------ main


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m apf_mujoco.bench.plotting SCENARIO OUT.png``: plan and draw the known cases."""
    from apf_mujoco.extras import MissingExtraError
    from apf_mujoco.output import OutputError, check_distinct, check_writable
    from apf_mujoco.planning.planners import DEFAULT_PLANNER, PLANNERS, plan_case
    from apf_mujoco.planning.scenario import ScenarioError, load_scenario

    parser = argparse.ArgumentParser(
        prog="python -m apf_mujoco.bench.plotting",
        description="Plan every known case of a scenario and draw them in one figure.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    parser.add_argument("scenario", help="scenario file (YAML or JSON) or packaged scenario name")
    parser.add_argument(
        "out", help=f"figure to write; its extension picks the format ({', '.join(PLOT_FORMATS)})"
    )
    parser.add_argument("--planner", choices=PLANNERS, default=DEFAULT_PLANNER, help="planner")
    parser.add_argument(
        "--case", action="append", dest="cases", help="only this case (repeat; default: all)"
    )
    parser.add_argument("--per-case", action="store_true", help="one subplot per case")
    parser.add_argument("--shortest", action="store_true", help="also draw the shortest paths")
    args = parser.parse_args(argv)
    try:
        _start(args.out)
        check_writable(args.out, "plot")
        if Path(args.scenario).exists():
            check_distinct([("plot", args.out)], [("scenario", args.scenario)])
        scn = load_scenario(args.scenario)
        cases = [c for c in scn.select_cases(args.cases) if c.knowledge == "known"]
    except (ScenarioError, OutputError, MissingExtraError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    if not cases:
        print(f"error: {args.scenario}: no known-world cases to plan", file=sys.stderr)
        return 2
    results = [(c, plan_case(scn, c, args.planner)) for c in cases]
    optimum: dict[str, np.ndarray] | None = None
    if args.shortest:
        from apf_mujoco.bench.shortest_path import shortest_path
        from apf_mujoco.planning.world import WorldView

        optimum = {}
        for c in cases:
            best = shortest_path(WorldView.for_case(scn, c), c.start, c.goal)
            if best.reachable:
                optimum[c.name] = best.path
    try:
        out = plot_plans(scn, results, args.out, optimum=optimum, per_case=args.per_case)
    except OutputError as err:  # a WriteError: the disk is full, say
        print(f"error: {err}", file=sys.stderr)
        return 2
    except OSError as err:
        print(f"error: cannot write {args.out}: {err.strerror or err}", file=sys.stderr)
        return 2
    ok = sum(r.success for _, r in results)
    print(f"{out}: {ok}/{len(results)} cases reached the goal ({args.planner})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
