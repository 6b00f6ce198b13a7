"""Decoding a ROS map image into its samples and their maxval: PGM (P5 binary or P2
plain, read here) or anything Pillow reads (PNG, BMP, ...), from bytes read once
and measured (:mod:`apf_mujoco.maps.files`).

The PGM reader is ours, not Pillow's, for measured reasons (README, map import):
on a 4000 x 4000 map Pillow is several times slower on plain (P2) and 16-bit PGM
(it decodes 16-bit samples into 32-bit integers), and it rescales a ``maxval``
below 255 to 0..255 -- inexactly, and thousands of times slower -- where
map_server's thresholds need the samples and their ``maxval`` as they are.
"""

from __future__ import annotations

import io
import re
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from apf_mujoco.maps.errors import MapImportError, _fail, _one_line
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


#: Pillow's pixel modes read as they are, and those converted first (to what).
_MODES_AS_THEY_ARE = ("1", "L", "LA", "RGB", "RGBA", "I;16", "I;16L", "I;16B")
_MODES_CONVERTED = {
    "PA": "RGBA",
    "La": "LA",
    "RGBa": "RGBA",
    "RGBX": "RGB",
    "CMYK": "RGB",
    "YCbCr": "RGB",
    "LAB": "RGB",
    "HSV": "RGB",
}


def _read_other_image(path: Path, data: bytes) -> tuple[np.ndarray, int]:
    """Any other image through Pillow (PNG, BMP, ...): samples and their maxval.

    Decoded from the bytes already read (and measured), not from the file again;
    the side is checked on the header, before the pixels are decoded. A palette
    image becomes its palette's colours (RGB or RGBA), a 1-bit one 0 and 255,
    16-bit grey stays 16-bit (maxval 65535); other colour spaces become RGB.
    """
    from PIL import Image, UnidentifiedImageError

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # e.g. Pillow's notes on odd chunks
            with Image.open(io.BytesIO(data)) as image:
                _check_side(path, int(image.height), int(image.width))
                image.load()
                pixels = _pixels(path, image)
    except MapImportError:
        raise
    except UnidentifiedImageError:
        raise _fail(
            path, "unreadable image: not a PGM, PNG or other image format Pillow reads"
        ) from None
    except Exception as err:  # Pillow raises many kinds (OSError, SyntaxError, ValueError)
        raise _fail(path, f"unreadable image: {_one_line(err)}") from None
    if pixels.ndim not in (2, 3) or (pixels.ndim == 3 and pixels.shape[2] not in (1, 2, 3, 4)):
        raise _fail(path, f"unreadable image: unsupported image layout {pixels.shape}")
    if pixels.dtype == np.bool_:
        return pixels.astype(np.uint8) * np.uint8(255), 255
    if pixels.dtype == np.uint8:
        return pixels, 255
    if pixels.dtype.kind == "u" and pixels.dtype.itemsize == 2:
        return pixels.astype(np.uint16, copy=False), 65535
    raise _fail(path, f"unreadable image: unsupported pixel type {pixels.dtype}")


def _pixels(path: Path, image: Any) -> np.ndarray:
    """The samples of a decoded Pillow image, in one of the modes map_server's are."""
    mode = image.mode
    if mode == "P":
        image = image.convert(image.palette.mode if image.palette else "RGB")
    elif mode == "I" and image.format == "PNG":  # 16-bit grey, as Pillow may decode it
        image = image.convert("I;16")
    elif mode in _MODES_CONVERTED:
        image = image.convert(_MODES_CONVERTED[mode])
    elif mode not in _MODES_AS_THEY_ARE:
        raise _fail(
            path,
            f"unreadable image: unsupported pixel mode {mode} (grey, grey and alpha, RGB, "
            "RGBA, palette, 1-bit or 16-bit grey)",
        )
    return np.asarray(image)
