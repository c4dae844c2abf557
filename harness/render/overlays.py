"""Image overlays burned into the renders and the video: a clock, a legend of the UAV colours,
and their alpha blending. Text is rasterised with Pillow (matplotlib's own dependency) with
matplotlib's DejaVu font; the legend and the UAV labels are made once, the clock per frame
(~0.1 ms). The UAV labels are blended here rather than drawn by MuJoCo (``mjGEOM_LABEL``):
five of those cost llvmpipe about 3.5 ms of CPU a 960 x 540 frame, the blends about 0.1 ms."""

from __future__ import annotations

import functools
from collections.abc import Sequence

import numpy as np

from ..figures.style import uav_color

__all__ = ["blend", "blend_labels", "label_overlay", "legend_overlay", "text_overlay"]


@functools.lru_cache(maxsize=8)
def _font(size: int):
    from matplotlib import font_manager
    from PIL import ImageFont

    return ImageFont.truetype(font_manager.findfont("DejaVu Sans"), size)


def text_overlay(text: str, size: int = 20) -> np.ndarray:
    """(h, w, 4) uint8 RGBA: white ``text`` on a translucent dark box."""
    from PIL import Image, ImageDraw

    font = _font(size)
    left, top, right, bottom = font.getbbox(text)
    pad = size // 3
    img = Image.new("RGBA", (right - left + 2 * pad, bottom - top + 2 * pad), (0, 0, 0, 140))
    ImageDraw.Draw(img).text((pad - left, pad - top), text, font=font, fill=(255, 255, 255, 255))
    return np.asarray(img)


@functools.lru_cache(maxsize=64)
def label_overlay(text: str, size: int = 16) -> np.ndarray:
    """(h, w, 4) uint8 RGBA: white ``text`` with a thin dark outline, no box (a UAV's name
    beside its marker; made once per name and size)."""
    from PIL import Image, ImageDraw

    font = _font(size)
    left, top, right, bottom = font.getbbox(text, stroke_width=1)
    img = Image.new("RGBA", (right - left + 2, bottom - top + 2), (0, 0, 0, 0))
    ImageDraw.Draw(img).text(
        (1 - left, 1 - top), text, font=font, fill=(255, 255, 255, 255),
        stroke_width=1, stroke_fill=(20, 20, 20, 200),
    )  # fmt: skip
    out = np.asarray(img)
    out.setflags(write=False)  # shared by every frame
    return out


def legend_overlay(names: Sequence[str], size: int = 16) -> np.ndarray:
    """(h, w, 4) uint8 RGBA: one line per UAV, a swatch of its colour and its name."""
    from PIL import Image, ImageDraw

    font = _font(size)
    line = int(size * 1.4)
    pad = size // 2
    width = max(int(font.getlength(str(n))) for n in names) + line + 2 * pad
    img = Image.new("RGBA", (width, line * len(names) + 2 * pad - (line - size)), (0, 0, 0, 140))
    draw = ImageDraw.Draw(img)
    for i, name in enumerate(names):
        y = pad + i * line
        rgb = tuple(int(255 * c) for c in uav_color(i))
        draw.rectangle((pad, y + 2, pad + size - 4, y + size - 2), fill=(*rgb, 255))
        draw.text((pad + line - 4, y), str(name), font=font, fill=(255, 255, 255, 255))
    return np.asarray(img)


def blend(img: np.ndarray, overlay: np.ndarray, x: int, y: int) -> np.ndarray:
    """Alpha-blend an RGBA overlay onto the RGB ``img`` (in place) with its top-left at x, y
    (negative: from the right / bottom edge); clipped to the image."""
    h, w = img.shape[:2]
    x = x if x >= 0 else w + x - overlay.shape[1]
    y = y if y >= 0 else h + y - overlay.shape[0]
    x0, y0 = max(x, 0), max(y, 0)
    x1, y1 = min(x + overlay.shape[1], w), min(y + overlay.shape[0], h)
    if x1 <= x0 or y1 <= y0:
        return img
    ov = overlay[y0 - y : y1 - y, x0 - x : x1 - x]
    a = ov[..., 3:4].astype(np.float32) / 255.0
    region = img[y0:y1, x0:x1]
    region[:] = (region * (1 - a) + ov[..., :3] * a + 0.5).astype(np.uint8)
    return img


def blend_labels(img: np.ndarray, names, pixels: np.ndarray, size: int) -> np.ndarray:
    """Each name's ``label_overlay`` with its bottom-left corner at its pixel (column, row) of
    ``pixels`` (K, 2); NaN pixels (behind the camera) skipped."""
    for name, (x, y) in zip(names, pixels, strict=True):
        if np.isfinite(x) and np.isfinite(y):
            sprite = label_overlay(name, size)
            blend(img, sprite, int(x), int(y) - sprite.shape[0])
    return img
