"""Paths for ROS: a polyline as a ``nav_msgs/Path`` (YAML) or as CSV, written and read.

A path of ``[x, y]`` points (in the frame named ``frame_id``: ``map`` for an
imported ROS map's map frame, :mod:`apf_mujoco.planning.frames`) becomes

* **YAML shaped as** ``nav_msgs/msg/Path`` (what ``ros2 topic echo`` prints and
  ``ros2 topic pub /plan nav_msgs/msg/Path "$(cat path.yaml)"`` takes):
  ``header: {stamp: {sec, nanosec}, frame_id}`` and ``poses``, a list of
  ``geometry_msgs/PoseStamped``: ``{header, pose: {position: {x, y, z},
  orientation: {x, y, z, w}}}``. ``z`` is 0; the orientation is the yaw about
  z along the path (:func:`path_yaws`) as a unit quaternion. The stamps are 0
  (ROS: "the latest transform");
* **CSV** with the header row ``x,y,yaw``, one pose a row.

:func:`read_path` reads either back (a CSV may leave the ``yaw`` column out).
Bad files raise :class:`~apf_mujoco.maps.errors.MapImportError` with one line
naming the file and what is wrong; files are read boundedly
(:data:`MAX_PATH_FILE_BYTES`, regular files only).
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import yaml
from numpy.typing import ArrayLike

from apf_mujoco.maps.errors import _describe, _fail, _one_line
from apf_mujoco.output import PATH_FORMATS, atomic_path, output_format
from apf_mujoco.planning.scenario.regular_file import NotRegularFileError, read_regular_file
from apf_mujoco.planning.scenario.safe_yaml import _StrictLoader

__all__ = [
    "MAX_PATH_FILE_BYTES",
    "PathFile",
    "path_csv",
    "path_message",
    "path_yaml",
    "path_yaws",
    "read_path",
    "write_path",
]

#: The largest path file :func:`read_path` reads (bytes).
MAX_PATH_FILE_BYTES = 64 * 2**20


class PathFile(NamedTuple):
    """A path read back: its ``(n, 2)`` points, ``(n,)`` yaws and frame (``""`` for CSV)."""

    points: np.ndarray
    yaws: np.ndarray
    frame_id: str


def _as_points(points: ArrayLike) -> np.ndarray:
    p = np.array(points, dtype=np.float64)
    if p.size == 0:
        return p.reshape(0, 2)
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"points: expected an (n, 2) array of [x, y], got shape {p.shape}")
    if not np.isfinite(p).all():
        raise ValueError("points: every coordinate must be finite")
    return p


def path_yaws(points: ArrayLike) -> np.ndarray:
    """The heading (rad, about z) at each point: towards the next point that differs
    from it; the last point keeps the heading of the last move (0 when nothing moves)."""
    p = _as_points(points)
    n = len(p)
    yaws = np.zeros(n)
    if n < 2:
        return yaws
    d = np.diff(p, axis=0)
    moves = np.flatnonzero(np.hypot(d[:, 0], d[:, 1]) > 0.0)
    if not len(moves):
        return yaws
    heading = np.arctan2(d[moves, 1], d[moves, 0])
    # point i looks along the first move at or after it; past the last move, the last one
    j = np.searchsorted(moves, np.arange(n), side="left")
    return heading[np.minimum(j, len(moves) - 1)]


def _header(frame_id: str) -> dict[str, Any]:
    return {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": frame_id}


def path_message(points: ArrayLike, frame_id: str = "map") -> dict[str, Any]:
    """The path as plain data shaped as a ``nav_msgs/msg/Path`` (see the module docstring)."""
    p = _as_points(points)
    poses = []
    for (x, y), yaw in zip(p.tolist(), path_yaws(p).tolist(), strict=True):
        poses.append(
            {
                "header": _header(frame_id),
                "pose": {
                    "position": {"x": x, "y": y, "z": 0.0},
                    "orientation": {
                        "x": 0.0,
                        "y": 0.0,
                        "z": math.sin(yaw / 2.0),
                        "w": math.cos(yaw / 2.0),
                    },
                },
            }
        )
    return {"header": _header(frame_id), "poses": poses}


def path_yaml(points: ArrayLike, frame_id: str = "map") -> str:
    """:func:`path_message` as YAML text (block style, the innermost mappings in flow
    style; floats with full precision)."""
    return yaml.safe_dump(
        path_message(points, frame_id), sort_keys=False, default_flow_style=None, width=200
    )


def path_csv(points: ArrayLike) -> str:
    """The path as CSV: the header row ``x,y,yaw``, then one row a point (full precision)."""
    p = _as_points(points)
    rows = ["x,y,yaw"]
    yaws = path_yaws(p).tolist()
    rows += [f"{x!r},{y!r},{a!r}" for (x, y), a in zip(p.tolist(), yaws, strict=True)]
    return "\n".join(rows) + "\n"


def write_path(
    file: str | os.PathLike[str], points: ArrayLike, frame_id: str = "map", what: str = "path"
) -> Path:
    """Write ``points`` to ``file`` atomically (:func:`~apf_mujoco.output.atomic_path`):
    a ``nav_msgs/Path`` YAML for ``.yaml``/``.yml``, CSV for ``.csv``
    (:data:`~apf_mujoco.output.PATH_FORMATS`; another extension is an
    :class:`~apf_mujoco.output.OutputError` naming ``what``)."""
    kind = output_format(file, PATH_FORMATS, what)
    text = path_yaml(points, frame_id) if kind == "yaml" else path_csv(points)
    with atomic_path(file, what) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(file)


def _read_text(file: Path) -> str:
    try:
        raw, size = read_regular_file(file, MAX_PATH_FILE_BYTES)
    except NotRegularFileError:
        raise _fail(file, "not a regular file") from None
    except FileNotFoundError:
        raise _fail(file, "file not found") from None
    except IsADirectoryError:
        raise _fail(file, "is a directory, not a path file") from None
    except (OSError, ValueError) as err:
        raise _fail(file, f"cannot read file: {_one_line(err)}") from None
    if len(raw) > MAX_PATH_FILE_BYTES:
        raise _fail(file, f"file too large: {size} bytes (at most {MAX_PATH_FILE_BYTES})")
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise _fail(file, "not UTF-8 text") from None


def read_path(file: str | os.PathLike[str]) -> PathFile:
    """A path file written by :func:`write_path` (or by ROS, as YAML), read back: a
    ``nav_msgs/Path`` YAML (``.yaml``/``.yml``) or a CSV with the header row
    ``x,y[,yaw]`` (a missing ``yaw`` column is :func:`path_yaws` of the points)."""
    path = Path(file)
    suffix = path.suffix.lower()
    if suffix not in PATH_FORMATS:
        raise _fail(path, f"unknown path format: use one of {', '.join(PATH_FORMATS)}")
    text = _read_text(path)
    if PATH_FORMATS[suffix] == "csv":
        return _read_csv(path, text)
    try:
        doc = yaml.load(text, Loader=_StrictLoader)  # a safe loader
    except (yaml.YAMLError, RecursionError, ValueError) as err:
        raise _fail(path, f"YAML error: {_one_line(err)}") from None
    return _read_message(path, doc)


def _number(path: Path, field: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _fail(path, f"{field}: must be a number, got {_describe(value)}")
    v = float(value)
    if not math.isfinite(v):
        raise _fail(path, f"{field}: must be finite, got {v!r}")
    return v


def _mapping(path: Path, field: str, value: object, keys: tuple[str, ...]) -> dict[Any, Any]:
    if not isinstance(value, dict):
        raise _fail(path, f"{field}: must be a mapping, got {_describe(value)}")
    for key in keys:
        if key not in value:
            raise _fail(path, f"{field}.{key}: missing required key")
    return value


def _read_message(path: Path, doc: object) -> PathFile:
    top = _mapping(path, "nav_msgs/Path", doc, ("header", "poses"))
    header = _mapping(path, "header", top["header"], ("frame_id",))
    frame_id = header["frame_id"]
    if not isinstance(frame_id, str):
        raise _fail(path, f"header.frame_id: must be a string, got {_describe(frame_id)}")
    poses = top["poses"]
    if not isinstance(poses, list):
        raise _fail(path, f"poses: must be a list, got {_describe(poses)}")
    points = np.zeros((len(poses), 2))
    yaws = np.zeros(len(poses))
    for i, item in enumerate(poses):
        field = f"poses[{i}].pose"
        pose = _mapping(path, field, _mapping(path, f"poses[{i}]", item, ("pose",))["pose"], ())
        pos = _mapping(path, f"{field}.position", pose.get("position"), ("x", "y"))
        points[i] = [_number(path, f"{field}.position.{k}", pos[k]) for k in ("x", "y")]
        q = pose.get("orientation")
        if q is not None:
            q = _mapping(path, f"{field}.orientation", q, ("z", "w"))
            z, w = (_number(path, f"{field}.orientation.{k}", q[k]) for k in ("z", "w"))
            yaws[i] = 2.0 * math.atan2(z, w)
    return PathFile(points, (yaws + math.pi) % (2.0 * math.pi) - math.pi, frame_id)


def _read_csv(path: Path, text: str) -> PathFile:
    lines = [line.strip() for line in text.splitlines() if line.strip()]
    if not lines:
        raise _fail(path, "empty: expected the header row x,y[,yaw]")
    head = [h.strip().lower() for h in lines[0].split(",")]
    if head not in (["x", "y"], ["x", "y", "yaw"]):
        raise _fail(path, f"header row must be x,y or x,y,yaw, got {lines[0][:60]!r}")
    rows = []
    for n, line in enumerate(lines[1:], 2):
        cells = line.split(",")
        if len(cells) != len(head):
            raise _fail(path, f"line {n}: expected {len(head)} values, got {len(cells)}")
        try:
            values = [float(c) for c in cells]
        except ValueError:
            raise _fail(path, f"line {n}: not a number in {line[:60]!r}") from None
        if not all(math.isfinite(v) for v in values):
            raise _fail(path, f"line {n}: values must be finite")
        rows.append(values)
    data = np.array(rows, dtype=np.float64).reshape(-1, len(head))
    points = data[:, :2].copy()
    yaws = data[:, 2].copy() if len(head) == 3 else path_yaws(points)
    return PathFile(points, yaws, "")
