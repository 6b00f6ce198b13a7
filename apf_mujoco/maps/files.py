"""Reading map files with bounded work: regular files only, of bounded size and side.

A FIFO is refused, not read; a file larger than its limit is refused after
``limit + 1`` bytes; a map has at most :data:`MAX_MAP_SIDE` cells a side.
"""

from __future__ import annotations

import os

from apf_mujoco.maps.errors import _fail
from apf_mujoco.planning.scenario.regular_file import NotRegularFileError, read_regular_file

#: Most cells along either side of a map.
MAX_MAP_SIDE = 4096
#: Largest map YAML file read (bytes).
MAX_YAML_BYTES = 1 << 20
#: Largest MovingAI ``.map`` or ``.scen`` file read (bytes).
MAX_TEXT_BYTES = 64 << 20
#: Largest image file read (bytes); a plain (P2) PGM is text and may be long.
MAX_IMAGE_BYTES = 256 << 20


def _read_bytes(path: str | os.PathLike[str], limit: int, what: str) -> bytes:
    """The bytes of a regular file, at most ``limit`` of them (a FIFO is refused, not read;
    :func:`~apf_mujoco.planning.scenario.regular_file.read_regular_file`)."""
    try:
        data, _ = read_regular_file(path, limit)
    except NotRegularFileError:
        raise _fail(path, f"not a regular file (a {what} must be a file)") from None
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
