"""Scenarios back to files: plain data in the v1 format (``SCENARIO.md``) and YAML.

:func:`scenario_to_dict` turns a scenario into plain data (dicts, lists,
floats) that round-trips through
:func:`~apf_mujoco.planning.scenario.scenario_from_dict`; :func:`scenario_yaml`
is its YAML text and :func:`write_scenario` writes that atomically.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml

from apf_mujoco.output import atomic_path
from apf_mujoco.planning.scenario import (
    Box,
    Case,
    MovingObstacle,
    Obstacle,
    PathMotion,
    Scenario,
)

__all__ = [
    "SCENARIO_SUFFIXES",
    "scenario_to_dict",
    "scenario_yaml",
    "shape_to_dict",
    "write_scenario",
]


def shape_to_dict(shape: Obstacle) -> dict[str, Any]:
    """A box or cylinder as a v1 ``obstacles`` entry."""
    if isinstance(shape, Box):
        return {
            "type": "box",
            "center": [float(shape.center[0]), float(shape.center[1])],
            "size": [float(shape.size[0]), float(shape.size[1])],
            "yaw": float(shape.yaw),
        }
    return {
        "type": "cylinder",
        "center": [float(shape.center[0]), float(shape.center[1])],
        "radius": float(shape.radius),
    }


def _points(path: Sequence[Sequence[float]]) -> list[list[float]]:
    return [[float(p[0]), float(p[1])] for p in path]


def _motion_dict(motion: PathMotion) -> dict[str, Any]:
    return {"path": _points(motion.path), "speed": float(motion.speed), "loop": bool(motion.loop)}


def _moving_dict(m: MovingObstacle) -> dict[str, Any]:
    d = shape_to_dict(m.shape)
    del d["center"]  # a moving obstacle starts at its path's first point
    d.update(_motion_dict(m.motion))
    return d


def _case_dict(case: Case) -> dict[str, Any]:
    d: dict[str, Any] = {
        "name": case.name,
        "start": [float(case.start[0]), float(case.start[1])],
        "goal": [float(case.goal[0]), float(case.goal[1])],
        "knowledge": case.knowledge,
    }
    if case.target_motion is not None:
        d["target_motion"] = _motion_dict(case.target_motion)
    d["time_limit"] = float(case.time_limit)
    return d


def scenario_to_dict(scn: Scenario) -> dict[str, Any]:
    """Plain data (dicts, lists, floats) for ``scn`` in the v1 file format.

    Every field is written out, so ``scenario_from_dict(scenario_to_dict(s))``
    equals ``s`` (apart from ``source``).
    """
    p = scn.params
    data: dict[str, Any] = {
        "format": 1,
        "name": scn.name,
        "world": {"size": [float(scn.world_size[0]), float(scn.world_size[1])]},
        "robot": {"radius": float(scn.robot.radius), "max_speed": float(scn.robot.max_speed)},
        "params": {
            "k": float(p.k),
            "d": float(p.d),
            "eta": float(p.eta),
            "rho0": float(p.rho0),
            "d_ob": float(p.d_ob),
            "d_gr": float(p.d_gr),
            "D0": float(p.D0),
            "step": float(p.step),
        },
        "sensing": {"range": float(scn.sensing.range), "rays": int(scn.sensing.rays)},
        "obstacles": [shape_to_dict(o) for o in scn.obstacles],
    }
    if scn.moving_obstacles:
        data["moving_obstacles"] = [_moving_dict(m) for m in scn.moving_obstacles]
    data["cases"] = [_case_dict(c) for c in scn.cases]
    return data


# ------------------------------------------------------------------------------- YAML


class _Dumper(yaml.SafeDumper):
    """Block style for mappings, flow style (``[x, y]``) for lists of numbers."""


def _represent_list(dumper: yaml.SafeDumper, data: list[Any]) -> yaml.SequenceNode:
    flow = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in data)
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flow)


def _represent_dict(dumper: yaml.SafeDumper, data: dict[str, Any]) -> yaml.MappingNode:
    flow = all(not isinstance(v, (dict, list)) or _flat(v) for v in data.values()) and (
        "type" in data
    )
    return dumper.represent_mapping("tag:yaml.org,2002:map", data.items(), flow_style=flow)


def _flat(v: object) -> bool:
    return isinstance(v, list) and all(isinstance(x, (int, float)) for x in v)


_Dumper.add_representer(list, _represent_list)
_Dumper.add_representer(dict, _represent_dict)


def scenario_yaml(scn: Scenario, header: str | None = None) -> str:
    """The YAML text of ``scn`` (floats written with full precision)."""
    text = yaml.dump(scenario_to_dict(scn), Dumper=_Dumper, sort_keys=False, width=200)
    if header:
        text = "".join(f"# {line}\n" for line in header.splitlines()) + text
    return text


#: File endings of scenario files: YAML, or JSON for ``.json``.
SCENARIO_SUFFIXES = (".yaml", ".yml", ".json")


def write_scenario(scn: Scenario, path: str | os.PathLike[str], header: str | None = None) -> Path:
    """Write ``scn`` as a scenario file, atomically (see :func:`atomic_path`): JSON
    when ``path`` ends in ``.json`` (no header then), YAML otherwise."""
    if Path(path).suffix.lower() == ".json":
        text = json.dumps(scenario_to_dict(scn), indent=1) + "\n"
    else:
        text = scenario_yaml(scn, header)
    with atomic_path(path, "scenario") as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)
