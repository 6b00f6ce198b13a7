"""ROS ``map_server`` maps: the YAML file, and its image classified as map_server does.

The YAML file holds ``image`` (relative to the YAML file), ``resolution`` (m
per cell), ``origin`` ``[x, y, yaw]``, ``negate``, ``occupied_thresh``,
``free_thresh`` and an optional ``mode`` (``trinary``, the default, ``scale`` or
``raw``). The image is a PGM or anything imageio reads
(:mod:`apf_mujoco.maps.images`). As map_server does: a pixel's value ``v`` is the
average of its channels (in ``trinary`` mode alpha included, as map_server does;
in the other modes without it), ``p = (255 - v) / 255`` (``v / 255`` when
``negate``), the cell is occupied when ``p > occupied_thresh``, free when
``p < free_thresh``, unknown otherwise. In ``raw`` mode the value itself
(``255 - v`` when ``negate``) is the occupancy in percent: 0..100 is
thresholded the same way, anything above 100 is unknown.

The YAML is read as ROS reads it (yaml-cpp): ``5e-2`` and ``-1e1`` are numbers
(YAML 1.1 would read an exponent without a dot as a string), and a key given
twice is an error naming it (the scenario loader's strict safe loader,
:mod:`apf_mujoco.planning.scenario.safe_yaml`).
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import yaml

from apf_mujoco.maps.errors import MapImportError, _describe, _fail, _one_line, _shown
from apf_mujoco.maps.files import MAX_YAML_BYTES, _read_bytes
from apf_mujoco.maps.grid import GridMap
from apf_mujoco.maps.images import _read_image
from apf_mujoco.planning.scenario.safe_yaml import _StrictLoader

#: ROS map YAML keys: required, then optional.
_ROS_REQUIRED = ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh")
_ROS_OPTIONAL = ("mode",)
_ROS_MODES = ("trinary", "scale", "raw")

_FREE, _OCCUPIED, _UNKNOWN = 0, 1, 2


class _RosFields(NamedTuple):
    """The checked values of a map YAML file (``image`` as written in it)."""

    image: str
    resolution: float
    origin: tuple[float, float, float]
    negate: bool
    occupied_thresh: float
    free_thresh: float
    mode: str


def read_ros_map(path: str | os.PathLike[str], unknown: str = "occupied") -> GridMap:
    """A ROS map_server map (its YAML file): the occupied cells, unknown ones made
    ``unknown`` (``"occupied"`` or ``"free"``). See the module docstring."""
    _check_unknown(unknown)
    yaml_path = Path(path)
    fields = _ros_fields(yaml_path, _load_yaml(yaml_path))
    image_path = _image_file(yaml_path, fields.image)
    pixels, maxval = _read_image(image_path)
    classes = _classify(
        pixels, maxval, fields.mode, fields.negate, fields.occupied_thresh, fields.free_thresh
    )
    is_unknown = classes == _UNKNOWN
    occupied = classes == _OCCUPIED
    if unknown == "occupied":
        occupied |= is_unknown
    return GridMap(
        occupied=occupied,
        cell_size=fields.resolution,
        source=os.fspath(path),
        kind="ros",
        origin=fields.origin,
        unknown=int(np.count_nonzero(is_unknown)),
        unknown_as=unknown,
        files=(os.fspath(path), os.fspath(image_path)),
    )


def _check_unknown(unknown: str) -> None:
    if unknown not in ("occupied", "free"):
        raise MapImportError(f"unknown: must be 'occupied' or 'free', got {unknown!r}")


def _load_yaml(yaml_path: Path) -> dict[Any, Any]:
    """The YAML file parsed: a mapping of known keys holding every required one."""
    data = _read_bytes(yaml_path, MAX_YAML_BYTES, "map YAML file")
    try:
        doc = yaml.load(data.decode("utf-8-sig"), Loader=_StrictLoader)  # a safe loader
    except UnicodeDecodeError:
        raise _fail(yaml_path, "not UTF-8 text: not a map YAML file") from None
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        problem = _one_line(getattr(err, "problem", None) or "cannot parse")
        kind = (
            "YAML error"
            if isinstance(err, yaml.constructor.ConstructorError)
            else "YAML syntax error"
        )
        raise _fail(yaml_path, f"{kind}{where}: {problem}") from None
    except RecursionError:
        raise _fail(yaml_path, "YAML nested too deeply") from None
    except Exception as err:  # a value PyYAML's constructors choke on (a huge integer)
        raise _fail(yaml_path, f"YAML error: cannot parse: {_one_line(err)}") from None
    if not isinstance(doc, dict):
        raise _fail(yaml_path, f"must be a YAML mapping of map keys, got {_describe(doc)}")
    allowed = (*_ROS_REQUIRED, *_ROS_OPTIONAL)
    for key in doc:
        if key not in allowed:
            raise _fail(yaml_path, f"{str(key)[:40]}: unknown key (allowed: {', '.join(allowed)})")
    for key in _ROS_REQUIRED:
        if key not in doc:
            raise _fail(yaml_path, f"{key}: missing required key")
    return doc


def _ros_fields(yaml_path: Path, doc: dict[Any, Any]) -> _RosFields:
    """Every value of the YAML file checked, in the order of the keys."""
    image = doc["image"]
    if not isinstance(image, str) or not image.strip():
        raise _fail(yaml_path, f"image: must be a file name, got {_describe(image)}")
    resolution = _number(yaml_path, "resolution", doc["resolution"])
    if resolution <= 0.0:
        raise _fail(yaml_path, f"resolution: must be > 0 (m per cell), got {resolution:g}")
    origin = doc["origin"]
    if not isinstance(origin, list) or len(origin) != 3:
        raise _fail(yaml_path, f"origin: must be a list [x, y, yaw], got {_describe(origin)}")
    pose = tuple(_number(yaml_path, f"origin[{i}]", v) for i, v in enumerate(origin))
    negate = doc["negate"]
    if negate not in (0, 1) or isinstance(negate, float):
        raise _fail(yaml_path, f"negate: must be 0 or 1, got {_describe(negate)}")
    occ_th, free_th = _thresholds(yaml_path, doc)
    mode = doc.get("mode", "trinary")
    if mode not in _ROS_MODES:
        raise _fail(
            yaml_path, f"mode: must be one of {', '.join(_ROS_MODES)}, got {_describe(mode)}"
        )
    return _RosFields(
        image, resolution, (pose[0], pose[1], pose[2]), bool(negate), occ_th, free_th, mode
    )


def _thresholds(yaml_path: Path, doc: dict[Any, Any]) -> tuple[float, float]:
    """``(occupied_thresh, free_thresh)``: each in [0, 1], free below occupied."""
    thresholds = {}
    for key in ("occupied_thresh", "free_thresh"):
        v = _number(yaml_path, key, doc[key])
        if not 0.0 <= v <= 1.0:
            raise _fail(yaml_path, f"{key}: must be in [0, 1], got {v:g}")
        thresholds[key] = v
    occ_th, free_th = thresholds["occupied_thresh"], thresholds["free_thresh"]
    if free_th >= occ_th:
        raise _fail(
            yaml_path,
            f"free_thresh ({free_th:g}) must be below occupied_thresh ({occ_th:g})",
        )
    return occ_th, free_th


def _image_file(yaml_path: Path, image: str) -> Path:
    """The image file (``image`` relative to the YAML file), which must exist."""
    image_path = Path(image)
    if not image_path.is_absolute():
        image_path = yaml_path.parent / image_path
    try:
        exists = image_path.exists()
    except (OSError, ValueError):
        exists = False
    if not exists:
        raise _fail(yaml_path, f"image: file not found: {_shown(image_path)}")
    return image_path


def _number(path: Path, key: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _fail(path, f"{key}: must be a number, got {_describe(value)}")
    try:
        v = float(value)
    except OverflowError:
        v = math.inf
    if not math.isfinite(v):
        raise _fail(path, f"{key}: must be finite, got {_describe(value)}")
    return v


def _classify(
    pixels: np.ndarray, maxval: int, mode: str, negate: bool, occ_th: float, free_th: float
) -> np.ndarray:
    """Cell classes (free, occupied, unknown) of an image, as map_server reads it.

    The channel sum of a pixel is an integer, so each class is looked up in a
    table over every possible sum (exact and memory-light).
    """
    if pixels.ndim == 3:
        channels = pixels.shape[2]
        if mode != "trinary" and channels in (2, 4):
            pixels = pixels[..., : channels - 1]  # alpha left out (map_server)
            channels -= 1
        sums = pixels.sum(axis=2, dtype=np.int32)
    else:
        channels = 1
        sums = pixels  # unsigned integers: an index into the table as they are
    value = np.arange(channels * maxval + 1, dtype=np.float64) / channels * (255.0 / maxval)
    table = np.full(len(value), _UNKNOWN, dtype=np.uint8)
    if mode == "raw":
        percent = 255.0 - value if negate else value
        occ, known = percent / 100.0, percent <= 100.0
    else:
        occ = value / 255.0 if negate else (255.0 - value) / 255.0
        known = np.ones(len(value), dtype=bool)
    table[known & (occ > occ_th)] = _OCCUPIED
    table[known & (occ < free_th)] = _FREE
    return table[sums]
