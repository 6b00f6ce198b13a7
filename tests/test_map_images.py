"""Map images as the ROS reader decodes them: PGM by our reader, the rest through Pillow.

Every kind a map_server map may come as -- 8- and 16-bit binary PGM, plain PGM,
a ``maxval`` below 255, PNG grey, RGB, RGBA, palette, 1-bit and 16-bit -- gives
exactly the samples written and their maxval; a broken image is one error naming
the file.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from apf_mujoco.maps import MapImportError
from apf_mujoco.maps.files import MAX_MAP_SIDE
from apf_mujoco.maps.images import _read_image

RNG = np.random.default_rng(7)
GREY = RNG.integers(0, 256, (37, 53), dtype=np.uint8)
GREY16 = RNG.integers(0, 65536, (37, 53), dtype=np.uint16)


def _pgm(path: Path, pixels: np.ndarray, maxval: int, plain: bool = False) -> Path:
    rows, cols = pixels.shape
    head = f"{'P2' if plain else 'P5'}\n# a comment\n{cols} {rows}\n{maxval}\n".encode()
    if plain:
        body = "\n".join(" ".join(map(str, r)) for r in pixels).encode() + b"\n"
    else:
        body = pixels.astype(">u2" if maxval > 255 else np.uint8).tobytes()
    path.write_bytes(head + body)
    return path


@pytest.mark.parametrize(
    "name, pixels, maxval, plain",
    [
        ("p5-8.pgm", GREY, 255, False),
        ("p5-16.pgm", GREY16, 65535, False),
        ("p5-100.pgm", GREY % 101, 100, False),
        ("p5-1000.pgm", GREY16 % 1001, 1000, False),
        ("p2-8.pgm", GREY, 255, True),
        ("p2-16.pgm", GREY16, 65535, True),
    ],
)
def test_pgm_samples_and_maxval_are_exact(tmp_path, name, pixels, maxval, plain):
    got, got_max = _read_image(_pgm(tmp_path / name, pixels, maxval, plain))
    assert got_max == maxval and got.shape == pixels.shape
    assert np.array_equal(got, pixels)


def _png(path: Path, image: Image.Image) -> Path:
    image.save(path)
    return path


def test_png_grey_rgb_rgba_and_16_bit_are_exact(tmp_path):
    rgb = np.dstack([GREY, 255 - GREY, GREY // 2])
    rgba = np.dstack([rgb, RNG.integers(0, 256, GREY.shape, dtype=np.uint8)])
    for name, array, maxval in (
        ("grey.png", GREY, 255),
        ("rgb.png", rgb, 255),
        ("rgba.png", rgba, 255),
        ("grey16.png", GREY16, 65535),
    ):
        path = tmp_path / name
        Image.fromarray(array).save(path)
        got, got_max = _read_image(path)
        assert got_max == maxval, name
        assert got.dtype == (np.uint16 if maxval > 255 else np.uint8), name
        assert np.array_equal(got, array), name


def test_png_palette_is_its_colours_and_1_bit_is_0_or_255(tmp_path):
    colours = np.array([[0, 0, 0], [255, 255, 255], [205, 205, 205], [10, 200, 30]], np.uint8)
    index = RNG.integers(0, 4, GREY.shape, dtype=np.uint8)
    pal = Image.fromarray(index, mode="P")
    pal.putpalette(colours.ravel().tolist())
    got, maxval = _read_image(_png(tmp_path / "palette.png", pal))
    assert maxval == 255 and np.array_equal(got, colours[index])
    bits = GREY > 127
    got, maxval = _read_image(_png(tmp_path / "bits.png", Image.fromarray(bits)))
    assert maxval == 255 and np.array_equal(got, np.where(bits, 255, 0))


def test_other_formats_go_through_pillow_too(tmp_path):
    Image.fromarray(GREY).save(tmp_path / "m.bmp")
    got, maxval = _read_image(tmp_path / "m.bmp")
    assert maxval == 255 and np.array_equal(got, GREY)


@pytest.mark.parametrize(
    "name, data, message",
    [
        ("junk.png", b"\x89PNG\r\n\x1a\n not really", "junk.png: unreadable image"),
        ("text.png", b"hello", "not a PGM, PNG or other image format Pillow reads"),
        ("empty.png", b"", "empty.png: unreadable image: the file is empty"),
        ("short.pgm", b"P5\n12 8\n255\n" + bytes(10), "unreadable image: truncated PGM: 10"),
        ("p2.pgm", b"P2\n3 1\n255\n1 2\n", "unreadable image: plain PGM has 2 pixel values"),
    ],
)
def test_a_broken_image_is_one_error_naming_the_file(tmp_path, name, data, message):
    (tmp_path / name).write_bytes(data)
    with pytest.raises(MapImportError, match=message) as caught:
        _read_image(tmp_path / name)
    assert "\n" not in str(caught.value)


def test_a_truncated_png_and_an_odd_mode_are_errors(tmp_path):
    full = _png(tmp_path / "full.png", Image.fromarray(GREY)).read_bytes()
    (tmp_path / "cut.png").write_bytes(full[: len(full) // 2])
    with pytest.raises(MapImportError, match=r"cut\.png: unreadable image: "):
        _read_image(tmp_path / "cut.png")
    Image.fromarray(GREY.astype(np.float32)).save(tmp_path / "float.tiff")
    with pytest.raises(MapImportError, match=r"float\.tiff: unreadable image: unsupported pixel"):
        _read_image(tmp_path / "float.tiff")


def test_a_png_too_large_is_refused_on_its_header(tmp_path):
    """The side is checked before the pixels are decoded."""
    big = Image.new("1", (MAX_MAP_SIDE + 1, 2))
    with pytest.raises(MapImportError, match=r"wide\.png: map too large: 4097 x 2 cells"):
        _read_image(_png(tmp_path / "wide.png", big))
