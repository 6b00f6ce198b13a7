"""Grid map -> scenario: :func:`import_map` (and :func:`read_map`, a map by its extension).

Unknown cells are obstacles unless ``unknown="free"``. The world is the map's
extent with its lower-left corner at (0, 0) and its border a wall; the
occupied cells become few boxes (:func:`~apf_mujoco.planning.occupancy.cells_to_boxes`).

The map frame. A ROS map keeps its ``map`` frame as the scenario's
``world.origin`` (our extension of the format): the map-frame position of the
world's (0, 0), which is the lower-left corner of the grid read -- the ROS
origin's ``(x, y)`` (a reader that crops or pads a grid moves
:attr:`GridMap.origin <apf_mujoco.maps.grid.GridMap.origin>` with it). That is
exact when the world is the map frame shifted: origin yaw 0 and the map's own
resolution. A rotated origin (yaw != 0) or another ``cell_size`` is imported as
before, but ``world.origin`` is not written (it holds a translation only): the
summary and the file's header say so and give the exact relation, the world
point ``(u, v)`` being the ROS map-frame point ``(x + s u cos yaw - s v sin yaw,
y + s u sin yaw + s v cos yaw)`` with ``s = resolution / cell_size``; cases in
map coordinates (``frame="map"``) are then refused. A MovingAI map has no map
frame: its map frame is the world frame.

The cases are drawn by :mod:`apf_mujoco.maps.cases`; the work is bounded by the
scenario limits (``MAX_*`` of :mod:`apf_mujoco.planning.scenario`).
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from apf_mujoco.maps.cases import _explicit_cases, _random_cases, _scen_cases
from apf_mujoco.maps.errors import MapImportError, _fail
from apf_mujoco.maps.grid import GridMap
from apf_mujoco.maps.movingai import read_movingai_map
from apf_mujoco.maps.result import ImportResult
from apf_mujoco.maps.ros import _check_unknown, read_ros_map
from apf_mujoco.planning.frames import FRAMES
from apf_mujoco.planning.occupancy import cells_to_boxes
from apf_mujoco.planning.scenario import (
    KNOWLEDGE_LEVELS,
    MAX_CASES,
    MAX_NAME_LENGTH,
    MAX_OBSTACLES,
    MAX_ROBOT_RADIUS,
    MAX_WORLD_SIDE,
    Scenario,
    ScenarioError,
    Tuning,
    scenario_from_dict,
)
from apf_mujoco.planning.world import WorldView


def read_map(path: str | os.PathLike[str], unknown: str = "occupied") -> GridMap:
    """A map by its extension: ``.yaml``/``.yml`` ROS map_server, ``.map`` MovingAI."""
    suffix = Path(path).suffix.lower()
    if suffix in (".yaml", ".yml"):
        return read_ros_map(path, unknown)
    if suffix == ".map":
        _check_unknown(unknown)
        return read_movingai_map(path)
    raise _fail(
        path,
        "unknown map format: give a ROS map_server YAML file (.yaml, .yml) "
        "or a MovingAI map (.map)",
    )


def import_map(
    path: str | os.PathLike[str],
    *,
    scen: str | os.PathLike[str] | None = None,
    robot_radius: float = 0.2,
    cell_size: float | None = None,
    unknown: str = "occupied",
    knowledge: str = "known",
    cases: Sequence[Sequence[float]] = (),
    max_cases: int | None = None,
    bucket: int | None = None,
    random_cases: int | None = None,
    seed: int = 0,
    name: str | None = None,
    frame: str = "world",
    inflation: float | None = None,
) -> ImportResult:
    """Read the map at ``path`` (and a MovingAI ``scen``) and build its scenario.

    ``cell_size`` (m per cell) defaults to the map's own (the ROS
    ``resolution``; 1.0 for MovingAI). ``cases`` are explicit ``(x0, y0, x1,
    y1)`` start/goal pairs in world coordinates. ``max_cases`` and ``bucket``
    select ``.scen`` problems (the first ``max_cases`` valid ones of that
    bucket). ``random_cases`` adds that many random solvable cases (seeded by
    ``seed``); by default 10 when there are no other cases, else none. Every
    case gets ``knowledge`` and a time limit long enough to drive the world
    (:func:`~apf_mujoco.maps.cases._time_limit`). The scenario is named ``name``
    (default: the map file's name without its extension).

    ``frame`` says where the explicit ``cases`` are given: ``"world"`` (the
    world's lower-left corner at (0, 0)) or ``"map"`` (a ROS map's own frame;
    see the module docstring). A ROS map's scenario records ``world.origin``
    (:attr:`ImportResult.origin`, :attr:`Scenario.origin`). ``inflation`` (m),
    when given, is written as the scenario's ``tuning.inflation`` (the
    clearance the planner prefers to keep from obstacles).
    """
    source = os.fspath(path)
    _check_options(robot_radius, cell_size, knowledge, max_cases, bucket, random_cases, seed)
    if scen is None and (max_cases is not None or bucket is not None):
        raise MapImportError("max_cases and bucket select .scen problems: give a .scen file")
    check_frame_option(frame)
    tuning = _tuning_data(inflation)
    grid = read_map(path, unknown)
    cs = float(cell_size if cell_size is not None else grid.cell_size)
    origin, why_not = _map_origin(grid, cs)
    if frame == "map" and cases and origin is None:
        raise _fail(source, f"cases in the map frame (frame 'map'): {why_not}")
    world = _world(grid, cs, robot_radius, source)
    out: list[dict[str, Any]] = []
    skipped: tuple[int, ...] = ()
    if scen is not None:
        out, skipped = _scen_cases(scen, grid, world, cs, knowledge, max_cases, bucket)
    shift = origin if frame == "map" and origin is not None else (0.0, 0.0)
    out += _explicit_cases(cases, world, knowledge, shift)
    n_random = random_cases if random_cases is not None else (0 if out else 10)
    if n_random:
        out += _random_cases(grid, world, cs, knowledge, n_random, seed)
    if len(out) > MAX_CASES:
        raise _fail(
            scen if scen is not None else source,
            f"too many cases: {len(out)}, a scenario holds at most {MAX_CASES} "
            "(select some with max_cases or bucket)",
        )
    data = _scenario_data(
        name if name is not None else _default_name(source), world, robot_radius, out
    )
    scenario = _scenario(source, data, origin, tuning)
    return ImportResult(
        scenario=scenario,
        grid=grid,
        cell_size=cs,
        boxes=len(world.boxes),
        skipped=skipped,
        skip_reason=_skip_reason(robot_radius) if skipped else "",
        files=(*grid.files, *(() if scen is None else (os.fspath(scen),))),
        origin=origin,
        origin_note=why_not,
    )


def _scenario(
    source: str,
    data: dict[str, Any],
    origin: tuple[float, float] | None,
    tuning: dict[str, float],
) -> Scenario:
    """The scenario of ``data`` with ``world.origin`` and ``tuning``, validated."""
    if origin is not None:
        data["world"]["origin"] = list(origin)
    if tuning:
        data["tuning"] = tuning
    try:
        return scenario_from_dict(data, source=f"<imported {Path(source).name}>")
    except ScenarioError as err:
        raise _fail(source, f"the imported scenario is not valid: {err}") from None


def check_frame_option(frame: str) -> None:
    """``frame`` must be ``"world"`` or ``"map"`` (:data:`~apf_mujoco.planning.frames.FRAMES`)."""
    if frame not in FRAMES:
        raise MapImportError(f"frame: must be one of {', '.join(FRAMES)}, got {frame!r}")


def _tuning_data(inflation: float | None) -> dict[str, float]:
    """The scenario's ``tuning`` block: ``inflation`` when given (checked by the loader)."""
    if inflation is None:
        return {}
    if (
        isinstance(inflation, bool)
        or not isinstance(inflation, (int, float))
        or not math.isfinite(inflation)
        or inflation < 0
    ):
        raise MapImportError(f"inflation: must be a finite number >= 0 (m), got {inflation!r}")
    if "inflation" not in {f.name for f in dataclasses.fields(Tuning)}:
        raise MapImportError("inflation: this version's planner has no tuning.inflation")
    return {"inflation": float(inflation)}


def _map_origin(grid: GridMap, cs: float) -> tuple[tuple[float, float] | None, str]:
    """``world.origin`` of the map's scenario: the map-frame position of the world's
    (0, 0), the grid's lower-left corner; or None and why it cannot be written."""
    if grid.kind != "ros":
        return None, "a MovingAI map has no map frame (give the cases in world coordinates)"
    x, y, yaw = grid.origin
    if yaw != 0.0:
        return None, (
            f"the ROS origin is rotated (yaw {yaw:g} rad) and world.origin holds a "
            "translation only; give the cases in world coordinates"
        )
    if cs != grid.cell_size:
        return None, (
            f"cells of {cs:g} m instead of the map's {grid.cell_size:g} m scale the world "
            "against the map frame; give the cases in world coordinates"
        )
    return (float(x), float(y)), ""


def _scenario_data(
    name: str, world: WorldView, robot_radius: float, cases: list[dict[str, Any]]
) -> dict[str, Any]:
    """The scenario of ``world`` and ``cases`` as the data of a scenario file (SCENARIO.md)."""
    return {
        "format": 1,
        "name": name,
        "world": {"size": list(world.size)},
        "robot": {"radius": float(robot_radius)},
        "obstacles": [
            {"type": "box", "center": list(b.center), "size": list(b.size)} for b in world.boxes
        ],
        "cases": cases,
    }


def _skip_reason(robot_radius: float) -> str:
    return (
        f"start or goal blocked or closer than the robot radius ({robot_radius:g} m) to an obstacle"
    )


def _check_options(
    robot_radius: float,
    cell_size: float | None,
    knowledge: str,
    max_cases: int | None,
    bucket: int | None,
    random_cases: int | None,
    seed: int,
) -> None:
    for label, v in (("robot_radius", robot_radius), ("cell_size", cell_size)):
        if v is None:
            continue
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
            raise MapImportError(f"{label}: must be a finite number > 0, got {v!r}")
    if robot_radius > MAX_ROBOT_RADIUS:
        raise MapImportError(
            f"robot_radius: must be at most {MAX_ROBOT_RADIUS:g} m, got {robot_radius:g}"
        )
    if knowledge not in KNOWLEDGE_LEVELS:
        raise MapImportError(
            f"knowledge: must be one of {', '.join(KNOWLEDGE_LEVELS)}, got {knowledge!r}"
        )
    for label, v, lo in (
        ("max_cases", max_cases, 1),
        ("bucket", bucket, 0),
        ("random_cases", random_cases, 1),
        ("seed", seed, 0),
    ):
        if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < lo):
            raise MapImportError(f"{label}: must be a whole number >= {lo}, got {v!r}")


def _world(grid: GridMap, cs: float, robot_radius: float, source: str) -> WorldView:
    """The world of the map: its extent, its occupied cells as boxes, the border a wall."""
    rows, cols = grid.shape
    width, height = cols * cs, rows * cs
    if max(width, height) > MAX_WORLD_SIDE:
        raise _fail(
            source,
            f"world too large: {cols} x {rows} cells of {cs:g} m is {width:g} x {height:g} m, "
            f"a side may be at most {MAX_WORLD_SIDE:g} m (a smaller cell size)",
        )
    if 2.0 * robot_radius >= min(width, height):
        raise _fail(
            source,
            f"the robot (radius {robot_radius:g} m) does not fit in the {width:g} x {height:g} m "
            "world",
        )
    boxes = cells_to_boxes(grid.occupied, cs)
    if len(boxes) > MAX_OBSTACLES:
        raise _fail(
            source,
            f"map too complex: its {int(np.count_nonzero(grid.occupied))} occupied cells merge "
            f"into {len(boxes)} boxes, a scenario holds at most {MAX_OBSTACLES} obstacles",
        )
    return WorldView.from_shapes((width, height), robot_radius, boxes)


def _default_name(source: str) -> str:
    """The map file's stem, made printable and short (a scenario name)."""
    stem = Path(source).stem or "map"
    text = "".join(ch if ch.isprintable() and ch.isascii() else "_" for ch in stem)
    return text[: min(MAX_NAME_LENGTH, 64)].strip() or "map"
