"""MovingAI benchmark maps (``.map``) and their problems (``.scen``).

A map: ``type octile``, ``height H``, ``width W``, ``map``, then H rows of W
characters; ``.``, ``G`` and ``S`` are passable, ``@``, ``O``, ``T`` and ``W``
blocked. A ``.scen`` file: ``version 1``, then one tab-separated problem a line:
``bucket map width height start_x start_y goal_x goal_y optimal_length``, x the
column, y the row from the top.

Text after the well-formed part of a file -- after the map's ``height`` rows, or
after the last problem of a ``.scen`` file (lines that do not start with a
bucket number), as some published collections carry -- is ignored with a
:class:`MapTextWarning` naming the file and the line it starts on. Anything
wrong inside the well-formed part (a row of the wrong length, a malformed
problem followed by more problems) stays an error.
"""

from __future__ import annotations

import math
import os
import warnings
from dataclasses import dataclass

import numpy as np

from apf_mujoco.maps.errors import _fail
from apf_mujoco.maps.files import MAX_MAP_SIDE, MAX_TEXT_BYTES, _check_side, _text_lines
from apf_mujoco.maps.grid import GridMap

#: MovingAI terrain: passable, and every character allowed.
_PASSABLE = b".GS"
_TERRAIN = b".GS@OTW"


class MapTextWarning(UserWarning):
    """Text after the well-formed part of a MovingAI file, ignored; shown as
    ``{file}:{line}: MapTextWarning: ...`` (the line where the ignored text starts)."""


def _warn_ignored(path: str | os.PathLike[str], line: int, problem: str) -> None:
    """Warn that the text of ``path`` from ``line`` on was ignored (located at that line,
    as a compiler names a place in a file). The warning carries ``filename`` and
    ``lineno`` too, for a program that turns warnings into errors (``-W error``)."""
    warning = MapTextWarning(problem)
    warning.filename, warning.lineno = os.fspath(path), line
    warnings.warn_explicit(warning, MapTextWarning, warning.filename, line)


@dataclass(frozen=True)
class ScenPair:
    """One problem of a MovingAI ``.scen`` file (cells: x the column, y the row from the top)."""

    line: int
    bucket: int
    start: tuple[int, int]
    goal: tuple[int, int]
    optimal_length: float


def read_movingai_map(path: str | os.PathLike[str]) -> GridMap:
    """A MovingAI ``.map`` file: ``.``, ``G``, ``S`` passable; ``@ O T W`` blocked."""
    lines = _text_lines(path, MAX_TEXT_BYTES, "MovingAI map")
    rows, cols, i = _movingai_header(path, lines)
    _check_side(path, rows, cols)
    cells = _movingai_cells(path, lines[i + 1 :], i + 2, rows, cols)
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


def _movingai_header(path: str | os.PathLike[str], lines: list[str]) -> tuple[int, int, int]:
    """``(height, width, index of the 'map' line)`` of a map's header."""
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
    return header["height"], header["width"], i


def _movingai_cells(
    path: str | os.PathLike[str], body: list[str], first_line: int, rows: int, cols: int
) -> np.ndarray:
    """The map rows (``body``, from line number ``first_line``) as a (rows, cols) byte grid."""
    body = list(body)
    while body and not body[-1].strip():
        body.pop()
    if len(body) < rows:
        raise _fail(path, f"{len(body)} map rows, height {rows} expected")
    extra, body = body[rows:], body[:rows]
    for r, row in enumerate(body):
        row = row.rstrip()
        if len(row) != cols:
            raise _fail(
                path, f"line {first_line + r}: row of {len(row)} characters, width {cols} expected"
            )
        body[r] = row
    if extra:  # text after the rows (the blank lines at the end were dropped above)
        start = first_line + rows + next(k for k, text in enumerate(extra) if text.strip())
        _warn_ignored(
            path,
            start,
            f"ignored {sum(1 for text in extra if text.strip())} line(s) of text after the "
            f"{rows} map rows of the header's height, from line {start} to "
            f"{first_line + rows + len(extra) - 1}",
        )
    return np.frombuffer("".join(body).encode("ascii"), dtype=np.uint8).reshape(rows, cols)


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
    numbered = [(k + 1, lines[k]) for k in range(n + 1, len(lines)) if lines[k].strip()]
    end = _end_of_problems(numbered)
    pairs = [_scen_pair(path, line, raw, grid) for line, raw in numbered[:end]]
    if end < len(numbered):  # warned once the problems are known to be good
        first, last = numbered[end][0], numbered[-1][0]
        _warn_ignored(
            path,
            first,
            f"ignored {len(numbered) - end} line(s) of text after the last problem, "
            f"from line {first} to {last} (a problem line starts with its bucket number)",
        )
    return pairs


def _looks_like_a_problem(raw: str) -> bool:
    """Whether a ``.scen`` line starts as a problem does: with a whole bucket number."""
    words = raw.split(None, 1)
    try:
        int(words[0])
    except (IndexError, ValueError):
        return False
    return True


def _end_of_problems(numbered: list[tuple[int, str]]) -> int:
    """How many of the non-blank ``.scen`` lines are problems (well-formed or not): up to
    the first line that does not start like one, when no later line does (text after the
    problems); all of them otherwise, so a bad line among problems stays an error."""
    like = [_looks_like_a_problem(raw) for _, raw in numbered]
    for k in range(len(numbered)):
        if not like[k]:
            return len(numbered) if any(like[k:]) else k
    return len(numbered)


#: The fields of a ``.scen`` problem line, in order.
_SCEN_FIELDS = (
    "bucket",
    "map",
    "width",
    "height",
    "start_x",
    "start_y",
    "goal_x",
    "goal_y",
    "optimal_length",
)


def _scen_number(
    path: str | os.PathLike[str], where: str, name: str, text: str, whole: bool
) -> int | float:
    """One number of a ``.scen`` line: a whole number >= 0, or (``optimal_length``) a
    finite number >= 0; an error naming the file, the line and the field otherwise."""
    shown = repr(text.strip()[:20])
    try:
        value = int(text) if whole else float(text)
    except ValueError:
        what = "a whole number" if whole else "a number"
        raise _fail(path, f"{where}: {name} must be {what}, got {shown}") from None
    if not whole and not math.isfinite(value):
        raise _fail(path, f"{where}: {name} must be a finite number, got {shown}")
    if value < 0 and name in ("bucket", "width", "height", "optimal_length"):
        raise _fail(path, f"{where}: {name} must be >= 0, got {shown}")
    return value


def _longest_path(rows: int, cols: int) -> float:
    """An upper bound of any shortest path on a ``cols`` x ``rows`` octile map: every
    cell visited once, by diagonal moves (a side at most MAX_MAP_SIDE when unknown)."""
    cells = max(1, min(rows, MAX_MAP_SIDE)) * max(1, min(cols, MAX_MAP_SIDE))
    return cells * math.sqrt(2.0)


def _scen_pair(path: str | os.PathLike[str], line: int, raw: str, grid: GridMap | None) -> ScenPair:
    """The problem on line ``line`` of a ``.scen`` file (checked against ``grid``)."""
    where = f"line {line}"
    fields = raw.rstrip("\n").split("\t")
    if len(fields) != 9:
        fields = raw.split()
    if len(fields) != 9:
        raise _fail(
            path,
            f"{where}: expected 9 tab-separated fields (bucket map width height start_x "
            f"start_y goal_x goal_y optimal_length), got {len(fields)}",
        )
    values = []
    for j, name in enumerate(_SCEN_FIELDS):
        if j == 1:  # the map's name: not read
            continue
        values.append(_scen_number(path, where, name, fields[j], whole=j != 8))
    bucket, width, height, sx, sy, gx, gy, optimal = values
    if grid is not None:
        rows, cols = grid.shape
        if (width, height) != (cols, rows):
            raise _fail(
                path,
                f"{where}: map size {width} x {height} does not match the map ({cols} x {rows})",
            )
        for label, x, y in (("start", sx, sy), ("goal", gx, gy)):
            if not (0 <= x < cols and 0 <= y < rows):
                raise _fail(path, f"{where}: {label} ({x}, {y}) outside the {cols} x {rows} map")
    longest = _longest_path(height, width)
    if optimal > longest:
        raise _fail(
            path,
            f"{where}: optimal_length {fields[8].strip()[:20]!r} is longer than any path on a "
            f"{width} x {height} map (at most {longest:.6g}, through every cell)",
        )
    return ScenPair(line, bucket, (sx, sy), (gx, gy), optimal)
