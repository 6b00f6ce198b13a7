"""The head-up display drawn onto frames (Pillow, which imageio requires): case,
planner, world knowledge, simulated time and speed, and a legend of the colours
drawn in the frame, on a dimmed panel at the top left.

Its static part is drawn once (again only when the legend changes) and blended
with integer arithmetic; each frame adds just the two numbers.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from apf_mujoco.sim.render.style import LEGEND, OUTLINE_RGBA, OVERLAY_PIXELS

#: Panel background: black at this opacity (0..255), text white.
_PANEL_ALPHA = 150


def _font(size: int) -> Any:
    """Pillow's own font at ``size`` pixels (its bitmap font on Pillow < 10.1)."""
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)
    except (TypeError, OSError, ImportError):  # no size argument, or no FreeType
        return ImageFont.load_default()


def _text_size(font: Any, text: str) -> tuple[int, int]:
    try:
        _, _, right, bottom = font.getbbox(text)
        return int(right), int(bottom)
    except AttributeError:  # Pillow < 9.2 bitmap fonts
        return font.getsize(text)


def _rgb255(rgba: Sequence[float]) -> tuple[int, int, int]:
    return tuple(min(255, round(255 * float(c))) for c in rgba[:3])


class Hud:
    """Text and legend drawn onto frames: case, planner, knowledge, simulated time,
    speed and the legend of the colours, on a dimmed panel at the top left.

    The panel without the two numbers is drawn once per legend (Pillow) and
    blended with integer arithmetic; each frame adds only the numbers (their
    images are kept for the values seen). Frames too small for the panel (it
    would take more than 40 % of the width: narrower than about 220 pixels) get
    none; frames too low for the legend get the text alone.
    """

    def __init__(
        self,
        width: int,
        height: int,
        rows: Sequence[tuple[str, str]],
        legend_keys: Sequence[str] = tuple(LEGEND),
    ) -> None:
        from PIL import Image, ImageDraw

        self._image, self._draw = Image, ImageDraw
        self.frame_size = (width, height)
        k = height / 480.0
        self.font = _font(max(8, round(13 * k)))
        self.pad = max(2, round(5 * k))
        self.gap = max(3, round(7 * k))
        _, text_h = _text_size(self.font, "Ag")
        self.line_h = text_h + max(2, round(4 * k))
        self.rows = [
            (label, value if len(value) <= 24 else value[:23] + "…") for label, value in rows
        ]
        self.dynamic = ("time", "speed")
        labels = [r[0] for r in self.rows] + list(self.dynamic)
        self.label_w = max(_text_size(self.font, t)[0] for t in labels)
        self.value_w = max(
            [_text_size(self.font, v)[0] for _, v in self.rows]
            + [_text_size(self.font, "9999.9 s")[0], _text_size(self.font, "99.99 m/s")[0]]
        )
        self.swatch_w = max(8, round(20 * k))
        legend_w = (
            self.swatch_w
            + self.gap
            + max(_text_size(self.font, LEGEND[key][0])[0] for key in legend_keys)
        )
        self.width = 2 * self.pad + max(self.label_w + self.gap + self.value_w, legend_w)
        self.text_h = 2 * self.pad + self.line_h * (len(self.rows) + len(self.dynamic))
        # a panel wider than 40 % of the frame would hide more than it tells
        self.enabled = self.width <= 0.4 * width and self.text_h <= 0.6 * height
        self._layers: dict[tuple[str, ...], tuple[np.ndarray, np.ndarray]] = {}
        self._numbers: dict[str, np.ndarray] = {}

    @property
    def value_x(self) -> int:
        """x of the numbers inside the panel."""
        return self.pad + self.label_w + self.gap

    def _height(self, legend: tuple[str, ...]) -> int:
        if not legend:
            return self.text_h
        h = self.text_h + self.line_h * len(legend) + self.pad
        return h if h <= self.frame_size[1] - 2 * self.pad else self.text_h

    def _layer(self, legend: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
        """``(255 - alpha, rgb * alpha)`` of the panel without its numbers (uint16)."""
        if legend in self._layers:
            return self._layers[legend]
        ph = self._height(legend)
        img = self._image.new("RGBA", (self.width, ph), (0, 0, 0, _PANEL_ALPHA))
        draw = self._draw.Draw(img)
        white, grey = (255, 255, 255, 255), (200, 200, 200, 255)
        y = self.pad
        for label, value in self.rows:
            draw.text((self.pad, y), label, fill=grey, font=self.font)
            draw.text((self.value_x, y), value, fill=white, font=self.font)
            y += self.line_h
        for label in self.dynamic:
            draw.text((self.pad, y), label, fill=grey, font=self.font)
            y += self.line_h
        if ph > self.text_h:
            k = self.frame_size[1] / 480.0
            y += self.pad
            for key in legend:
                label, rgba, kind, size = LEGEND[key]
                colour = (*_rgb255(rgba), 255)
                cy = y + self.line_h // 2
                x0, x1 = self.pad, self.pad + self.swatch_w
                if kind == "line":
                    half = max(1, round(OVERLAY_PIXELS[size] * k))
                    draw.rectangle((x0, cy - half, x1, cy + half - 1), fill=colour)
                else:
                    r = max(3, min(self.line_h // 2 - 1, round(OVERLAY_PIXELS[size] * k)))
                    cx = (x0 + x1) // 2
                    rim = (*_rgb255(OUTLINE_RGBA), 255)
                    draw.ellipse((cx - r - 1, cy - r - 1, cx + r + 1, cy + r + 1), fill=rim)
                    draw.ellipse((cx - r, cy - r, cx + r, cy + r), fill=colour)
                draw.text((x1 + self.gap, y), label, fill=white, font=self.font)
                y += self.line_h
        # out = (frame * (255 - a) + rgb * a) / 255, as (frame * inv + premul) >> 8
        arr = np.asarray(img, dtype=np.float64)
        alpha = np.repeat(arr[..., 3:4], 3, axis=2) * (256.0 / 255.0)
        inv = np.rint(256.0 - alpha).astype(np.uint16)
        premul = np.rint(arr[..., :3] * alpha).astype(np.uint16)
        layer = (inv, premul)
        self._layers[legend] = layer
        return layer

    def _number(self, text: str) -> np.ndarray:
        """The mask (line_h, value_w, 3) of ``text`` in white, 0..256 (cached)."""
        mask = self._numbers.get(text)
        if mask is None:
            img = self._image.new("L", (self.value_w, self.line_h))
            self._draw.Draw(img).text((0, 0), text, fill=255, font=self.font)
            m = np.asarray(img, dtype=np.float64) * (256.0 / 255.0)
            mask = np.rint(np.repeat(m[..., None], 3, axis=2)).astype(np.uint16)
            if len(self._numbers) >= 512:
                self._numbers.clear()
            self._numbers[text] = mask
        return mask

    def draw(self, frame: np.ndarray, time_s: float, speed: float, legend: tuple[str, ...]) -> None:
        """Draw the panel onto ``frame`` (height, width, 3) uint8, in place."""
        if not self.enabled:
            return
        inv, premul = self._layer(legend)
        ph, pw = inv.shape[:2]
        x, y = self.pad, self.pad
        region = frame[y : y + ph, x : x + pw]
        tmp = np.multiply(region, inv, dtype=np.uint16)
        tmp += premul
        tmp >>= 8
        region[:] = tmp
        for i, text in enumerate((f"{time_s:.1f} s", f"{speed:.2f} m/s")):
            row = len(self.rows) + i
            ty, tx = y + self.pad + row * self.line_h, x + self.value_x
            sub = frame[ty : ty + self.line_h, tx : tx + self.value_w]
            m = self._number(text)[: sub.shape[0], : sub.shape[1]]
            # white over the panel: sub + (255 - sub) * m / 256
            tmp = np.subtract(255, sub, dtype=np.uint16)
            tmp *= m
            tmp >>= 8
            sub += tmp.astype(np.uint8)
