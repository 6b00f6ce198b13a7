"""Grid maps -> scenarios: ROS ``map_server`` maps and MovingAI benchmark maps.

Two map formats are read into a :class:`GridMap` (a boolean grid, row 0 at the
top, as in the image or the text), and :func:`import_map` turns one into a
:class:`~apf_mujoco.planning.scenario.Scenario` (``SCENARIO.md``):

* **ROS map_server** (:func:`read_ros_map`): a YAML file with ``image``
  (relative to the YAML file), ``resolution`` (m per cell), ``origin``
  ``[x, y, yaw]``, ``negate``, ``occupied_thresh``, ``free_thresh`` and an
  optional ``mode`` (``trinary``, the default, ``scale`` or ``raw``). The image
  is a PGM (P5 binary or P2 plain, read here) or anything imageio reads (PNG,
  ...). As map_server does: a pixel's value ``v`` is the average of its
  channels (in ``trinary`` mode alpha included, as map_server does; in the
  other modes without it), ``p = (255 - v) / 255`` (``v / 255`` when
  ``negate``), the cell is occupied when ``p > occupied_thresh``, free when
  ``p < free_thresh``, unknown otherwise. In ``raw`` mode the value itself
  (``255 - v`` when ``negate``) is the occupancy in percent: 0..100 is
  thresholded the same way, anything above 100 is unknown.
* **MovingAI** (:func:`read_movingai_map`): ``type octile``, ``height H``,
  ``width W``, ``map``, then H rows of W characters; ``.``, ``G`` and ``S``
  are passable, ``@``, ``O``, ``T`` and ``W`` blocked. An optional ``.scen``
  file (:func:`read_scen`; ``version 1``, then one tab-separated problem a
  line: ``bucket map width height start_x start_y goal_x goal_y
  optimal_length``, x the column, y the row from the top) gives the cases.

Unknown cells are obstacles unless ``unknown="free"``. The world is the map's
extent with its lower-left corner at (0, 0) and its border a wall; the
occupied cells become few boxes (:func:`~apf_mujoco.planning.occupancy.cells_to_boxes`).
A ROS origin pose is not a field of the scenario format: it is only reported
(:meth:`ImportResult.summary`, and a comment at the head of a written YAML
file): the world point ``(u, v)`` is the ROS map-frame point ``(x + u cos yaw
- v sin yaw, y + u sin yaw + v cos yaw)``, so any yaw is imported exactly.

Cases: the ``.scen`` problems (start and goal at the cell centres, named
``scen-<line>``; ``max_cases`` and ``bucket`` select some; a pair whose start
or goal is not valid under SCENARIO.md -- a blocked cell, or one too close to
an obstacle for the robot -- is skipped and counted), explicit start/goal pairs
(``case-<i>``, world coordinates; an invalid one is an error), and, when there
are no others or when asked for, random solvable ones (``random-<i>``,
deterministic under ``seed``: start and goal are cell centres in one connected
component of free C-space).

Every bad input raises :class:`MapImportError` (a ``ValueError``) with one
line naming the file and what is wrong. The work is bounded: at most
:data:`MAX_MAP_SIDE` cells a side, files of bounded size, and the scenario
limits (``MAX_*`` of :mod:`apf_mujoco.planning.scenario`).
"""

from __future__ import annotations

import math
import os
import re
import stat
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numba import njit

from apf_mujoco.planning.occupancy import cells_to_boxes
from apf_mujoco.planning.scenario import (
    KNOWLEDGE_LEVELS,
    MAX_CASES,
    MAX_NAME_LENGTH,
    MAX_OBSTACLES,
    MAX_ROBOT_RADIUS,
    MAX_TIME_LIMIT,
    MAX_WORLD_SIDE,
    Scenario,
    ScenarioError,
    scenario_from_dict,
)
from apf_mujoco.planning.world import WorldView

__all__ = [
    "MAX_MAP_SIDE",
    "GridMap",
    "ImportResult",
    "MapImportError",
    "ScenPair",
    "cell_center",
    "import_map",
    "read_map",
    "read_movingai_map",
    "read_ros_map",
    "read_scen",
]

#: Most cells along either side of a map.
MAX_MAP_SIDE = 4096
#: Largest map YAML file read (bytes).
MAX_YAML_BYTES = 1 << 20
#: Largest MovingAI ``.map`` or ``.scen`` file read (bytes).
MAX_TEXT_BYTES = 64 << 20
#: Largest image file read (bytes); a plain (P2) PGM is text and may be long.
MAX_IMAGE_BYTES = 256 << 20
#: Random cases: start and goal at least this far apart, as a fraction of the
#: world's smaller side (when the component allows it).
RANDOM_SEPARATION = 0.25
#: Random cases keep this much C-space clearance (m) beyond the robot radius.
RANDOM_MARGIN = 1e-6
#: Random cases: the most cells the robot radius may span (the validity test of
#: a cell costs time in proportion).
MAX_REACH_CELLS = 256
#: Case points with a C-space clearance down to this (m, negative) are valid:
#: well within the scenario loader's tolerance for a point exactly robot.radius away.
POINT_TOLERANCE = 1e-10

#: ROS map YAML keys: required, then optional.
_ROS_REQUIRED = ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh")
_ROS_OPTIONAL = ("mode",)
_ROS_MODES = ("trinary", "scale", "raw")
#: MovingAI terrain: passable, and every character allowed.
_PASSABLE = b".GS"
_TERRAIN = b".GS@OTW"

_FREE, _OCCUPIED, _UNKNOWN = 0, 1, 2


class MapImportError(ValueError):
    """A bad map, scenario or option: one line ``{file}: {what is wrong}``."""


def _shown(path: str | os.PathLike[str]) -> str:
    text = os.fspath(path)
    return text if text.isprintable() else repr(text)


def _fail(path: str | os.PathLike[str], problem: str) -> MapImportError:
    return MapImportError(f"{_shown(path)}: {problem}")


# ------------------------------------------------------------------------ data


@dataclass(frozen=True, eq=False)
class GridMap:
    """A map as cells: ``occupied[row, col]``, row 0 the top row.

    ``cell_size`` is the map's own (ROS ``resolution``; 1.0 for MovingAI);
    ``origin`` the ROS pose ``(x, y, yaw)`` of the lower-left corner (zeros for
    MovingAI); ``unknown`` the number of unknown cells, made ``unknown_as``
    (``"occupied"`` or ``"free"``) in ``occupied``; ``files`` every file read.
    """

    occupied: np.ndarray
    cell_size: float
    source: str
    kind: str
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    unknown: int = 0
    unknown_as: str = "occupied"
    files: tuple[str, ...] = ()

    @property
    def shape(self) -> tuple[int, int]:
        rows, cols = self.occupied.shape
        return int(rows), int(cols)


@dataclass(frozen=True)
class ScenPair:
    """One problem of a MovingAI ``.scen`` file (cells: x the column, y the row from the top)."""

    line: int
    bucket: int
    start: tuple[int, int]
    goal: tuple[int, int]
    optimal_length: float


@dataclass(frozen=True, eq=False)
class ImportResult:
    """What :func:`import_map` made: the scenario and how it was made."""

    scenario: Scenario
    grid: GridMap
    cell_size: float
    boxes: int
    skipped: tuple[int, ...] = ()  # .scen lines of the pairs skipped
    skip_reason: str = ""
    files: tuple[str, ...] = ()

    @property
    def cells(self) -> int:
        """Occupied cells of the map."""
        return int(np.count_nonzero(self.grid.occupied))

    def origin_text(self) -> str:
        """Where the world's (0, 0) is in the ROS map frame ('' for MovingAI)."""
        if self.grid.kind != "ros":
            return ""
        x, y, yaw = self.grid.origin
        return f"the world's (0, 0) is the ROS map origin ({x:g}, {y:g}, yaw {yaw:g})"

    def _unknown_text(self) -> str:
        n = self.grid.unknown
        if not n:
            return ""
        if self.grid.unknown_as == "occupied":
            return f", {n} of them unknown"
        return f"; {n} unknown made free"

    def summary(self) -> str:
        """One line: cells, boxes, cases, skipped pairs, world size (and the ROS origin)."""
        rows, cols = self.grid.shape
        w, h = self.scenario.world_size
        n = len(self.scenario.cases)
        parts = [
            f"{cols} x {rows} cells ({self.cells} occupied{self._unknown_text()}) "
            f"-> {_count(self.boxes, 'box', 'boxes')}",
            _count(n, "case", "cases"),
        ]
        if self.skipped:
            parts.append(
                f"{_count(len(self.skipped), 'scen pair', 'scen pairs')} skipped "
                f"({self.skip_reason}; first at line {self.skipped[0]})"
            )
        parts.append(f"world {w:g} x {h:g} m (cells of {self.cell_size:g} m)")
        if self.origin_text():
            parts.append(self.origin_text())
        return "; ".join(parts)

    def header(self) -> str:
        """The comment written at the head of the scenario YAML."""
        rows, cols = self.grid.shape
        kind = "a ROS map_server map" if self.grid.kind == "ros" else "a MovingAI map"
        lines = [
            f"imported by apf-mujoco import-map from {kind}: {Path(self.grid.source).name}",
            f"{cols} x {rows} cells of {self.cell_size:g} m, {self.cells} occupied "
            f"-> {_count(self.boxes, 'box', 'boxes')}; the map's lower-left corner is the "
            "world's (0, 0)",
        ]
        if self.grid.kind == "ros":
            x, y, yaw = self.grid.origin
            if yaw == 0.0:
                frame = f"({x:g} + u, {y:g} + v)"
            else:
                frame = (
                    f"({x:g} + u cos({yaw:g}) - v sin({yaw:g}), "
                    f"{y:g} + u sin({yaw:g}) + v cos({yaw:g}))"
                )
            lines.append(f"ROS map origin ({x:g}, {y:g}, yaw {yaw:g}): world (u, v) is {frame}")
        return "\n".join(lines)


def _count(n: int, one: str, many: str) -> str:
    return f"{n} {one if n == 1 else many}"


def cell_center(col: int, row: int, rows: int, cell_size: float) -> tuple[float, float]:
    """World point of the centre of cell ``(col, row)`` (row 0 the top row) of a map of
    ``rows`` rows with its lower-left corner at (0, 0)."""
    return ((col + 0.5) * cell_size, (rows - row - 0.5) * cell_size)


# ----------------------------------------------------------------------- files


def _read_bytes(path: str | os.PathLike[str], limit: int, what: str) -> bytes:
    """The bytes of a regular file, at most ``limit`` of them (a FIFO is refused, not read)."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
        with open(fd, "rb") as stream:
            mode = os.fstat(fd).st_mode
            if stat.S_ISDIR(mode):
                raise IsADirectoryError
            if not stat.S_ISREG(mode):
                raise _fail(path, f"not a regular file (a {what} must be a file)")
            data = stream.read(limit + 1)
    except MapImportError:
        raise
    except FileNotFoundError:
        raise _fail(path, f"{what} not found") from None
    except IsADirectoryError:
        raise _fail(path, f"is a directory, not a {what}") from None
    except OSError as err:
        raise _fail(path, f"cannot read the {what}: {err.strerror or err}") from None
    except ValueError:  # a NUL in the name
        raise _fail(path, "not a valid file name") from None
    if len(data) > limit:
        raise _fail(path, f"{what} too large: more than {limit} bytes")
    return data


def _text_lines(path: str | os.PathLike[str], limit: int, what: str) -> list[str]:
    data = _read_bytes(path, limit, what)
    try:
        text = data.decode("ascii")
    except UnicodeDecodeError as err:
        raise _fail(path, f"not ASCII text (byte {err.start + 1}): not a {what}") from None
    return text.replace("\r\n", "\n").replace("\r", "\n").split("\n")


def _check_side(path: str | os.PathLike[str], rows: int, cols: int) -> None:
    if rows < 1 or cols < 1:
        raise _fail(path, f"empty map: {cols} x {rows} cells")
    if rows > MAX_MAP_SIDE or cols > MAX_MAP_SIDE:
        raise _fail(
            path,
            f"map too large: {cols} x {rows} cells (at most {MAX_MAP_SIDE} a side)",
        )


# ------------------------------------------------------------------ ROS images

_PNM_TOKEN = re.compile(rb"(?:\s|#[^\n\r]*)*([^\s#]+)")


def _read_pgm(path: Path, data: bytes) -> tuple[np.ndarray, int]:
    """A P5 (binary) or P2 (plain) PGM: its samples (rows, cols) and maxval."""
    pos = 2
    values = []
    for name in ("width", "height", "maxval"):
        m = _PNM_TOKEN.match(data, pos)
        if m is None:
            raise _fail(path, f"unreadable image: PGM header ends before its {name}")
        try:
            values.append(int(m.group(1)))
        except ValueError:
            raise _fail(
                path, f"unreadable image: PGM {name} is not a number: {m.group(1)[:20]!r}"
            ) from None
        pos = m.end()
    cols, rows, maxval = values
    if not 1 <= maxval <= 65535:
        raise _fail(path, f"unreadable image: PGM maxval must be 1..65535, got {maxval}")
    _check_side(path, rows, cols)
    if pos >= len(data) or not data[pos : pos + 1].isspace():
        raise _fail(path, "unreadable image: no pixel data after the PGM header")
    raster = data[pos + 1 :]
    n = rows * cols
    if data[:2] == b"P5":
        width = 1 if maxval < 256 else 2
        if len(raster) < n * width:
            raise _fail(
                path,
                f"unreadable image: truncated PGM: {len(raster)} bytes of pixels, "
                f"{n * width} expected for {cols} x {rows}",
            )
        dtype = np.uint8 if width == 1 else np.dtype(">u2")
        pixels = np.frombuffer(raster, dtype=dtype, count=n).astype(
            np.uint16 if width == 2 else np.uint8
        )
    else:
        if b"#" in raster:
            raster = re.sub(rb"#[^\n\r]*", b" ", raster)
        if re.search(rb"[^0-9\s]", raster):
            bad = re.search(rb"[^0-9\s]", raster).group()  # type: ignore[union-attr]
            raise _fail(path, f"unreadable image: plain PGM holds a non-digit {bad!r}")
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            try:
                pixels = np.fromstring(raster.decode("ascii"), dtype=np.int64, sep=" ")
            except (ValueError, DeprecationWarning):
                raise _fail(path, "unreadable image: bad plain PGM pixel values") from None
        if len(pixels) != n:
            raise _fail(
                path,
                f"unreadable image: plain PGM has {len(pixels)} pixel values, "
                f"{n} expected for {cols} x {rows}",
            )
    if n and int(pixels.max()) > maxval:
        raise _fail(
            path, f"unreadable image: a pixel value {int(pixels.max())} above maxval {maxval}"
        )
    return pixels.reshape(rows, cols), maxval


def _read_other_image(path: Path, data: bytes) -> tuple[np.ndarray, int]:
    """Any other image through imageio (PNG, BMP, ...): samples and their maxval.

    Decoded from the bytes already read (and measured), not from the file again.
    """
    import imageio.v3 as iio

    hint = path.suffix.lower() or None  # picks the plugin (Pillow for .png)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # plugins tried on the way may warn
            props = iio.improps(data, index=0, extension=hint)
    except Exception as err:  # imageio raises many kinds (even SyntaxError for a bad PNG)
        why = _one_line(err)
        if "backend" in why:  # no plugin recognised the bytes
            why = "not a PGM, PNG or other image format imageio reads"
        raise _fail(path, f"unreadable image: {why}") from None
    shape = tuple(props.shape)
    if len(shape) not in (2, 3) or (len(shape) == 3 and shape[2] not in (1, 2, 3, 4)):
        raise _fail(path, f"unreadable image: unsupported image layout {shape}")
    _check_side(path, int(shape[0]), int(shape[1]))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            pixels = np.asarray(iio.imread(data, index=0, extension=hint))
    except Exception as err:
        raise _fail(path, f"unreadable image: {_one_line(err)}") from None
    if pixels.dtype == np.bool_:
        return pixels.astype(np.uint8) * np.uint8(255), 255
    if pixels.dtype == np.uint8:
        return pixels, 255
    if pixels.dtype == np.uint16:
        return pixels, 65535
    raise _fail(path, f"unreadable image: unsupported pixel type {pixels.dtype}")


def _read_image(path: Path) -> tuple[np.ndarray, int]:
    data = _read_bytes(path, MAX_IMAGE_BYTES, "map image")
    if data[:2] in (b"P2", b"P5"):
        return _read_pgm(path, data)
    if not data:
        raise _fail(path, "unreadable image: the file is empty")
    return _read_other_image(path, data)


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


# --------------------------------------------------------------------- ROS YAML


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


def _describe(value: object) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return f"boolean {str(value).lower()}"
    if isinstance(value, str):
        return f"string {value[:40]!r}"
    if isinstance(value, (list, tuple)):
        return f"a list of {len(value)}"
    if isinstance(value, dict):
        return "a mapping"
    return f"{type(value).__name__} {str(value)[:40]}"


def _one_line(err: BaseException) -> str:
    text = " ".join(str(err).split()) or type(err).__name__
    return text if len(text) <= 200 else text[:197] + "..."


def read_ros_map(path: str | os.PathLike[str], unknown: str = "occupied") -> GridMap:
    """A ROS map_server map (its YAML file): the occupied cells, unknown ones made
    ``unknown`` (``"occupied"`` or ``"free"``). See the module docstring."""
    _check_unknown(unknown)
    yaml_path = Path(path)
    data = _read_bytes(yaml_path, MAX_YAML_BYTES, "map YAML file")
    try:
        doc = yaml.safe_load(data.decode("utf-8-sig"))
    except UnicodeDecodeError:
        raise _fail(yaml_path, "not UTF-8 text: not a map YAML file") from None
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        problem = getattr(err, "problem", None) or "cannot parse"
        raise _fail(yaml_path, f"YAML syntax error{where}: {problem}") from None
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
    mode = doc.get("mode", "trinary")
    if mode not in _ROS_MODES:
        raise _fail(
            yaml_path, f"mode: must be one of {', '.join(_ROS_MODES)}, got {_describe(mode)}"
        )
    image_path = Path(image)
    if not image_path.is_absolute():
        image_path = yaml_path.parent / image_path
    try:
        exists = image_path.exists()
    except (OSError, ValueError):
        exists = False
    if not exists:
        raise _fail(yaml_path, f"image: file not found: {_shown(image_path)}")
    pixels, maxval = _read_image(image_path)
    classes = _classify(pixels, maxval, mode, bool(negate), occ_th, free_th)
    is_unknown = classes == _UNKNOWN
    occupied = classes == _OCCUPIED
    if unknown == "occupied":
        occupied |= is_unknown
    return GridMap(
        occupied=occupied,
        cell_size=resolution,
        source=os.fspath(path),
        kind="ros",
        origin=(pose[0], pose[1], pose[2]),
        unknown=int(np.count_nonzero(is_unknown)),
        unknown_as=unknown,
        files=(os.fspath(path), os.fspath(image_path)),
    )


def _check_unknown(unknown: str) -> None:
    if unknown not in ("occupied", "free"):
        raise MapImportError(f"unknown: must be 'occupied' or 'free', got {unknown!r}")


# --------------------------------------------------------------------- MovingAI


def read_movingai_map(path: str | os.PathLike[str]) -> GridMap:
    """A MovingAI ``.map`` file: ``.``, ``G``, ``S`` passable; ``@ O T W`` blocked."""
    lines = _text_lines(path, MAX_TEXT_BYTES, "MovingAI map")
    header: dict[str, int] = {}
    i = 0
    # line 1: type octile; then height and width in any order; then 'map'
    for i, raw in enumerate(lines):
        words = raw.split()
        where = f"line {i + 1}"
        if not words and i > 0:
            continue
        if i == 0:
            if words != ["type", "octile"]:
                raise _fail(
                    path, f"{where}: expected 'type octile' (a MovingAI map), got {raw[:40]!r}"
                )
            continue
        if words == ["map"]:
            break
        if len(words) != 2 or words[0] not in ("height", "width") or words[0] in header:
            raise _fail(path, f"{where}: expected 'height H', 'width W' or 'map', got {raw[:40]!r}")
        try:
            header[words[0]] = int(words[1])
        except ValueError:
            raise _fail(
                path, f"{where}: {words[0]} must be a whole number, got {words[1][:20]!r}"
            ) from None
    else:
        raise _fail(path, "no 'map' line: the header ends before the map")
    for key in ("height", "width"):
        if key not in header:
            raise _fail(path, f"header: missing '{key}'")
    rows, cols = header["height"], header["width"]
    _check_side(path, rows, cols)
    body = lines[i + 1 :]
    while body and not body[-1].strip():
        body.pop()
    if len(body) < rows:
        raise _fail(path, f"{len(body)} map rows, height {rows} expected")
    if len(body) > rows:
        raise _fail(path, f"line {i + 2 + rows}: more rows than the height {rows}")
    for r, row in enumerate(body):
        row = row.rstrip()
        if len(row) != cols:
            raise _fail(
                path, f"line {i + 2 + r}: row of {len(row)} characters, width {cols} expected"
            )
        body[r] = row
    cells = np.frombuffer("".join(body).encode("ascii"), dtype=np.uint8).reshape(rows, cols)
    known = np.isin(cells, np.frombuffer(_TERRAIN, dtype=np.uint8))
    if not known.all():
        r, c = (int(v) for v in np.argwhere(~known)[0])
        raise _fail(
            path,
            f"line {i + 2 + r}, column {c + 1}: unknown terrain {chr(cells[r, c])!r} "
            f"(passable . G S, blocked @ O T W)",
        )
    passable = np.isin(cells, np.frombuffer(_PASSABLE, dtype=np.uint8))
    return GridMap(
        occupied=~passable,
        cell_size=1.0,
        source=os.fspath(path),
        kind="movingai",
        files=(os.fspath(path),),
    )


def read_scen(path: str | os.PathLike[str], grid: GridMap | None = None) -> list[ScenPair]:
    """The problems of a MovingAI ``.scen`` file (``version 1``), each checked against
    ``grid``'s size when given (cells inside the map, width and height equal)."""
    lines = _text_lines(path, MAX_TEXT_BYTES, "MovingAI scenario file")
    n = 0
    while n < len(lines) and not lines[n].strip():
        n += 1
    if n == len(lines) or lines[n].split() not in (["version", "1"], ["version", "1.0"]):
        got = lines[n][:40] if n < len(lines) else ""
        raise _fail(
            path, f"line {n + 1}: expected 'version 1' (a MovingAI .scen file), got {got!r}"
        )
    pairs = []
    for k in range(n + 1, len(lines)):
        raw = lines[k]
        if not raw.strip():
            continue
        where = f"line {k + 1}"
        fields = raw.rstrip("\n").split("\t")
        if len(fields) != 9:
            fields = raw.split()
        if len(fields) != 9:
            raise _fail(
                path,
                f"{where}: expected 9 tab-separated fields (bucket map width height start_x "
                f"start_y goal_x goal_y optimal_length), got {len(fields)}",
            )
        try:
            bucket, width, height, sx, sy, gx, gy = (int(fields[j]) for j in (0, 2, 3, 4, 5, 6, 7))
            optimal = float(fields[8])
        except ValueError:
            raise _fail(
                path,
                f"{where}: bucket, sizes and coordinates must be whole numbers, "
                "optimal_length a number",
            ) from None
        if not (math.isfinite(optimal) and optimal >= 0.0) or bucket < 0:
            raise _fail(path, f"{where}: bucket and optimal_length must be >= 0")
        if grid is not None:
            rows, cols = grid.shape
            if (width, height) != (cols, rows):
                raise _fail(
                    path,
                    f"{where}: map size {width} x {height} does not match the map "
                    f"({cols} x {rows})",
                )
            for label, x, y in (("start", sx, sy), ("goal", gx, gy)):
                if not (0 <= x < cols and 0 <= y < rows):
                    raise _fail(
                        path, f"{where}: {label} ({x}, {y}) outside the {cols} x {rows} map"
                    )
        pairs.append(ScenPair(k + 1, bucket, (sx, sy), (gx, gy), optimal))
    return pairs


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


# ---------------------------------------------------------------- valid cells


@njit(cache=True)
def _valid_cells(occupied: np.ndarray, reach: float) -> np.ndarray:
    """Free cells whose centre is at least ``reach`` cells from every occupied cell
    (as a square) and from the map's border (outside counts as occupied)."""
    rows, cols = occupied.shape
    k = int(reach + 0.5) + 1
    far = k + 1
    # vertical: cells to the nearest occupied cell in the same column (capped),
    # the border above row 0 and below the last row counting as occupied
    vert = np.empty((rows, cols), dtype=np.int32)
    for r in range(rows):
        for c in range(cols):
            if occupied[r, c]:
                vert[r, c] = 0
            else:
                vert[r, c] = min(far, r + 1 if r == 0 else vert[r - 1, c] + 1)
    below = np.empty(cols, dtype=np.int32)
    for r in range(rows - 1, -1, -1):
        for c in range(cols):
            if occupied[r, c]:
                below[c] = 0
            else:
                below[c] = min(far, 1 if r == rows - 1 else below[c] + 1)
                vert[r, c] = min(vert[r, c], below[c])
    reach2 = reach * reach
    valid = np.zeros((rows, cols), dtype=np.bool_)
    for r in range(rows):
        for c in range(cols):
            if occupied[r, c]:
                continue
            ok = True
            for dc in range(0, k + 1):
                dx = max(dc - 0.5, 0.0)
                if dx * dx >= reach2:
                    break
                for side in (-1, 1):
                    if dc == 0 and side == 1:
                        continue
                    cc = c + side * dc
                    v = 0 if cc < 0 or cc >= cols else vert[r, cc]
                    dy = max(v - 0.5, 0.0)
                    if dx * dx + dy * dy < reach2:
                        ok = False
                        break
                if not ok:
                    break
            valid[r, c] = ok
    return valid


@njit(cache=True)
def _components(valid: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """4-connected components of ``valid``: ``(labels, members, first)``.

    ``labels`` is the flat grid of component labels (-1 outside ``valid``);
    ``members`` the flat indices of the valid cells grouped by label (in the
    order of a breadth-first search from the component's first cell in reading
    order), component ``k`` being ``members[first[k]:first[k + 1]]``.
    """
    rows, cols = valid.shape
    labels = np.full(rows * cols, -1, dtype=np.int32)
    members = np.empty(rows * cols, dtype=np.int32)  # the BFS queue, then the groups
    first = np.zeros(rows * cols + 1, dtype=np.int32)
    n = 0
    tail = 0
    for q0 in range(rows * cols):
        if not valid[q0 // cols, q0 % cols] or labels[q0] >= 0:
            continue
        first[n] = tail
        labels[q0] = n
        head = tail
        members[tail] = q0
        tail += 1
        while head < tail:
            q = members[head]
            head += 1
            r, c = q // cols, q % cols
            for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1)):
                rr, cc = r + dr, c + dc
                if 0 <= rr < rows and 0 <= cc < cols and valid[rr, cc]:
                    k = rr * cols + cc
                    if labels[k] < 0:
                        labels[k] = n
                        members[tail] = k
                        tail += 1
        n += 1
    first[n] = tail
    return labels, members[:tail].copy(), first[: n + 1].copy()


def _random_pairs(
    occupied: np.ndarray, cell_size: float, radius: float, n: int, seed: int, source: str
) -> list[tuple[tuple[int, int], tuple[int, int]]]:
    """``n`` start/goal cells ``((col, row), (col, row))``, each pair in one component.

    A cell is valid when its centre keeps the robot radius (plus
    :data:`RANDOM_MARGIN`) from every occupied cell and the border. Two valid
    cells next to each other are joined by a straight segment that keeps that
    clearance too (its clearance from any cell square is least at an end), so
    cells of one 4-connected component of valid cells are connected in free
    C-space: every pair is solvable. Starts are uniform over the valid cells of
    components of two cells or more; the goal is the farthest of a few cells
    drawn from the start's component, redrawn (a few times) until it is at
    least :data:`RANDOM_SEPARATION` of the map's smaller side away.
    """
    reach = (radius + RANDOM_MARGIN) / cell_size
    if reach > MAX_REACH_CELLS:
        raise _fail(
            source,
            f"random cases: the robot radius ({radius:g} m) spans {reach:.0f} cells of "
            f"{cell_size:g} m, at most {MAX_REACH_CELLS} supported; give the cases instead",
        )
    valid = _valid_cells(occupied, reach)
    labels, members, first = _components(valid)
    sizes = np.diff(first)
    starts = members[sizes[labels[members]] >= 2]
    if not len(starts):
        raise _fail(
            source,
            f"no two connected free cells keep the robot radius ({radius:g} m) from the "
            "obstacles: no random case can be made (use a smaller robot radius or a larger "
            "cell size)",
        )
    rows, cols = occupied.shape
    sep = RANDOM_SEPARATION * min(rows, cols)  # in cells
    rng = np.random.default_rng(seed)
    pairs = []
    for _ in range(n):
        best = (-1.0, -1, -1)
        for _try in range(64):
            s = int(starts[rng.integers(len(starts))])
            group = members[first[labels[s]] : first[labels[s] + 1]]
            goals = group[rng.integers(len(group), size=8)]
            goals = goals[goals != s]
            if len(goals):
                d = np.hypot(goals // cols - s // cols, goals % cols - s % cols)
                j = int(np.argmax(d))
                if d[j] > best[0]:
                    best = (float(d[j]), s, int(goals[j]))
                if best[0] >= sep:
                    break
        if best[1] < 0:  # only two-cell components, every draw the start itself
            s = int(starts[0])
            group = members[first[labels[s]] : first[labels[s] + 1]]
            best = (0.0, s, int(group[group != s][0]))
        _, s, g = best
        pairs.append(((s % cols, s // cols), (g % cols, g // cols)))
    return pairs


# ---------------------------------------------------------------------- import


def _time_limit(world: tuple[float, float], optimal: float = 0.0) -> float:
    """Simulated seconds a case gets: the default 120 s, or longer in a large
    world: twice its width plus height (or three times a known optimal path
    length) at the default top speed of 1 m/s; at most MAX_TIME_LIMIT."""
    need = max(2.0 * (world[0] + world[1]), 3.0 * optimal) / 1.0
    return float(min(MAX_TIME_LIMIT, max(120.0, math.ceil(need))))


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
) -> ImportResult:
    """Read the map at ``path`` (and a MovingAI ``scen``) and build its scenario.

    ``cell_size`` (m per cell) defaults to the map's own (the ROS
    ``resolution``; 1.0 for MovingAI). ``cases`` are explicit ``(x0, y0, x1,
    y1)`` start/goal pairs in world coordinates. ``max_cases`` and ``bucket``
    select ``.scen`` problems (the first ``max_cases`` valid ones of that
    bucket). ``random_cases`` adds that many random solvable cases (seeded by
    ``seed``); by default 10 when there are no other cases, else none. Every
    case gets ``knowledge`` and a time limit long enough to drive the world
    (:func:`_time_limit`). The scenario is named ``name`` (default: the map
    file's name without its extension). See the module docstring.
    """
    source = os.fspath(path)
    _check_options(robot_radius, cell_size, knowledge, max_cases, bucket, random_cases, seed)
    if scen is None and (max_cases is not None or bucket is not None):
        raise MapImportError("max_cases and bucket select .scen problems: give a .scen file")
    grid = read_map(path, unknown)
    cs = float(cell_size if cell_size is not None else grid.cell_size)
    world = _world(grid, cs, robot_radius, source)
    out: list[dict[str, Any]] = []
    skipped: tuple[int, ...] = ()
    if scen is not None:
        out, skipped = _scen_cases(scen, grid, world, cs, knowledge, max_cases, bucket)
    out += _explicit_cases(cases, world, knowledge)
    n_random = random_cases if random_cases is not None else (0 if out else 10)
    if n_random:
        out += _random_cases(grid, world, cs, knowledge, n_random, seed)
    if len(out) > MAX_CASES:
        raise _fail(
            scen if scen is not None else source,
            f"too many cases: {len(out)}, a scenario holds at most {MAX_CASES} "
            "(select some with max_cases or bucket)",
        )
    data = {
        "format": 1,
        "name": name if name is not None else _default_name(source),
        "world": {"size": list(world.size)},
        "robot": {"radius": float(robot_radius)},
        "obstacles": [
            {"type": "box", "center": list(b.center), "size": list(b.size)} for b in world.boxes
        ],
        "cases": out,
    }
    try:
        scenario = scenario_from_dict(data, source=f"<imported {Path(source).name}>")
    except ScenarioError as err:
        raise _fail(source, f"the imported scenario is not valid: {err}") from None
    return ImportResult(
        scenario=scenario,
        grid=grid,
        cell_size=cs,
        boxes=len(world.boxes),
        skipped=skipped,
        skip_reason=(
            f"start or goal blocked or closer than the robot radius ({robot_radius:g} m) "
            "to an obstacle"
        )
        if skipped
        else "",
        files=(*grid.files, *(() if scen is None else (os.fspath(scen),))),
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


def _scen_cases(
    scen: str | os.PathLike[str],
    grid: GridMap,
    world: WorldView,
    cs: float,
    knowledge: str,
    max_cases: int | None,
    bucket: int | None,
) -> tuple[list[dict[str, Any]], tuple[int, ...]]:
    """The cases of the valid ``.scen`` problems (of ``bucket``, at most ``max_cases``)
    and the lines of the invalid ones skipped on the way."""
    pairs = read_scen(scen, grid)
    if bucket is not None:
        chosen = [p for p in pairs if p.bucket == bucket]
        if not chosen:
            have = sorted({p.bucket for p in pairs})
            shown = f"{have[0]}..{have[-1]}" if have else "none"
            raise _fail(scen, f"no problem in bucket {bucket} (buckets: {shown})")
        pairs = chosen
    if not pairs:
        raise _fail(scen, "no problems in the file")
    rows = grid.shape[0]
    starts = [cell_center(*p.start, rows, cs) for p in pairs]
    goals = [cell_center(*p.goal, rows, cs) for p in pairs]
    ok = world.clearances(np.array(starts + goals, dtype=np.float64)) >= -POINT_TOLERANCE
    ok = ok[: len(pairs)] & ok[len(pairs) :]
    out: list[dict[str, Any]] = []
    skipped: list[int] = []
    for p, s, g, good in zip(pairs, starts, goals, ok, strict=True):
        if max_cases is not None and len(out) >= max_cases:
            break
        if not good:
            skipped.append(p.line)
            continue
        limit = _time_limit(world.size, p.optimal_length * cs)
        out.append(_case(f"scen-{p.line}", s, g, knowledge, limit))
    if not out:
        raise _fail(
            scen,
            f"none of its {len(pairs)} problems is valid: every start or goal is blocked "
            f"or closer than the robot radius ({world.robot_radius:g} m) to an obstacle",
        )
    return out, tuple(skipped)


def _explicit_cases(
    cases: Sequence[Sequence[float]], world: WorldView, knowledge: str
) -> list[dict[str, Any]]:
    """Cases ``case-<i>`` of explicit start/goal pairs; an invalid point is an error."""
    out = []
    for i, pair in enumerate(cases, 1):
        start, goal = _explicit_pair(i, pair)
        for label, p in (("start", start), ("goal", goal)):
            if world.clearance(p) < -POINT_TOLERANCE:
                raise MapImportError(
                    f"case {i} ({_xy(start)} -> {_xy(goal)}): the {label} {_xy(p)} is "
                    + _why_invalid(p, world)
                )
        out.append(_case(f"case-{i}", start, goal, knowledge, _time_limit(world.size)))
    return out


def _random_cases(
    grid: GridMap, world: WorldView, cs: float, knowledge: str, n: int, seed: int
) -> list[dict[str, Any]]:
    """Cases ``random-<i>``: solvable start/goal pairs at cell centres (seeded)."""
    rows = grid.shape[0]
    pairs = _random_pairs(grid.occupied, cs, world.robot_radius, n, seed, grid.source)
    out = []
    for i, (s, g) in enumerate(pairs, 1):
        start, goal = cell_center(*s, rows, cs), cell_center(*g, rows, cs)
        out.append(_case(f"random-{i}", start, goal, knowledge, _time_limit(world.size)))
    return out


def _case(
    name: str, start: Sequence[float], goal: Sequence[float], knowledge: str, time_limit: float
) -> dict[str, Any]:
    return {
        "name": name,
        "start": [float(start[0]), float(start[1])],
        "goal": [float(goal[0]), float(goal[1])],
        "knowledge": knowledge,
        "time_limit": time_limit,
    }


def _explicit_pair(
    i: int, pair: Sequence[float]
) -> tuple[tuple[float, float], tuple[float, float]]:
    try:
        x0, y0, x1, y1 = (float(v) for v in pair)
    except (TypeError, ValueError):
        raise MapImportError(
            f"case {i}: expected four numbers x0, y0, x1, y1, got {pair!r}"
        ) from None
    if not all(math.isfinite(v) for v in (x0, y0, x1, y1)):
        raise MapImportError(f"case {i}: coordinates must be finite, got {pair!r}")
    return (x0, y0), (x1, y1)


def _xy(p: Sequence[float]) -> str:
    return f"({p[0]:g}, {p[1]:g})"


def _why_invalid(p: Sequence[float], world: WorldView) -> str:
    w, h = world.size
    radius = world.robot_radius
    if not (0.0 <= p[0] <= w and 0.0 <= p[1] <= h):
        return f"outside the {w:g} x {h:g} m world"
    if min(p[0], w - p[0], p[1], h - p[1]) < radius:
        return f"closer than the robot radius ({radius:g} m) to the world border"
    return f"inside or closer than the robot radius ({radius:g} m) to an obstacle"


def _default_name(source: str) -> str:
    """The map file's stem, made printable and short (a scenario name)."""
    stem = Path(source).stem or "map"
    text = "".join(ch if ch.isprintable() and ch.isascii() else "_" for ch in stem)
    return text[: min(MAX_NAME_LENGTH, 64)].strip() or "map"
