"""Decoding a ROS map image into its samples and their maxval: PGM (P5 binary or P2
plain, read here) or anything imageio reads (PNG, BMP, ...), from bytes read once
and measured (:mod:`apf_mujoco.maps.files`)."""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np

from apf_mujoco.maps.errors import _fail, _one_line
from apf_mujoco.maps.files import MAX_IMAGE_BYTES, _check_side, _read_bytes

_PNM_TOKEN = re.compile(rb"(?:\s|#[^\n\r]*)*([^\s#]+)")


def _read_image(path: Path) -> tuple[np.ndarray, int]:
    data = _read_bytes(path, MAX_IMAGE_BYTES, "map image")
    if data[:2] in (b"P2", b"P5"):
        return _read_pgm(path, data)
    if not data:
        raise _fail(path, "unreadable image: the file is empty")
    return _read_other_image(path, data)


def _read_pgm(path: Path, data: bytes) -> tuple[np.ndarray, int]:
    """A P5 (binary) or P2 (plain) PGM: its samples (rows, cols) and maxval."""
    rows, cols, maxval, raster = _pgm_header(path, data)
    n = rows * cols
    if data[:2] == b"P5":
        pixels = _p5_pixels(path, raster, rows, cols, maxval)
    else:
        pixels = _p2_pixels(path, raster, rows, cols)
    if n and int(pixels.max()) > maxval:
        raise _fail(
            path, f"unreadable image: a pixel value {int(pixels.max())} above maxval {maxval}"
        )
    return pixels.reshape(rows, cols), maxval


def _pgm_header(path: Path, data: bytes) -> tuple[int, int, int, bytes]:
    """A PGM's ``(rows, cols, maxval)`` and the bytes after its header (the raster)."""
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
    return rows, cols, maxval, data[pos + 1 :]


def _p5_pixels(path: Path, raster: bytes, rows: int, cols: int, maxval: int) -> np.ndarray:
    """The samples of a binary (P5) PGM raster: one byte each, two (big-endian) above 255."""
    n = rows * cols
    width = 1 if maxval < 256 else 2
    if len(raster) < n * width:
        raise _fail(
            path,
            f"unreadable image: truncated PGM: {len(raster)} bytes of pixels, "
            f"{n * width} expected for {cols} x {rows}",
        )
    dtype = np.uint8 if width == 1 else np.dtype(">u2")
    return np.frombuffer(raster, dtype=dtype, count=n).astype(np.uint16 if width == 2 else np.uint8)


def _p2_pixels(path: Path, raster: bytes, rows: int, cols: int) -> np.ndarray:
    """The samples of a plain (P2) PGM raster: decimal numbers, ``#`` comments allowed."""
    n = rows * cols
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
    return pixels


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
