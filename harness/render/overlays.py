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

__all__ = [
    "blend",
    "blend_labels",
    "label_overlay",
    "legend_overlay",
    "place_labels",
    "text_overlay",
]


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


def legend_overlay(
    names: Sequence[str],
    size: int = 16,
    values: Sequence[str] | None = None,
    header: str | None = None,
) -> np.ndarray:
    """(h, w, 4) uint8 RGBA: one line per UAV, a swatch of its colour, its name and, with
    ``values``, its value (a wingman's formation error) in a column to the right; ``header``
    a first line saying what the values are."""
    from PIL import Image, ImageDraw

    font = _font(size)
    line = int(size * 1.4)
    pad = size // 2
    col = max(int(font.getlength(str(n))) for n in names) + line + 2 * pad
    vals = [""] * len(names) if values is None else [str(v) for v in values]
    extra = max(int(font.getlength(v)) for v in vals)
    width = col + (extra + pad if extra else 0)
    top = line if header else 0
    if header:
        width = max(width, int(font.getlength(header)) + 2 * pad)
    height = top + line * len(names) + 2 * pad - (line - size)
    img = Image.new("RGBA", (width, height), (0, 0, 0, 140))
    draw = ImageDraw.Draw(img)
    if header:
        draw.text((width - pad - font.getlength(header), pad), header, font=font,
                  fill=(200, 200, 200, 255))  # fmt: skip
    for i, (name, value) in enumerate(zip(names, vals, strict=True)):
        y = pad + top + i * line
        rgb = tuple(int(255 * c) for c in uav_color(i))
        draw.rectangle((pad, y + 2, pad + size - 4, y + size - 2), fill=(*rgb, 255))
        draw.text((pad + line - 4, y), str(name), font=font, fill=(255, 255, 255, 255))
        if value:
            draw.text((width - pad - font.getlength(value), y), value, font=font,
                      fill=(255, 255, 255, 255))  # fmt: skip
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


def place_labels(anchors: np.ndarray, sizes: np.ndarray, width: int, height: int) -> np.ndarray:
    """(K, 2) int top-left corners (column, row) of K labels of ``sizes`` (K, 2: w, h) px, each
    near its anchor (column, row; NaN: not placed, NaN out) and overlapping no other label.

    Greedy, in order: the first of ``_SPOTS`` (to the right of the anchor, level with it, then
    nudged up and down by half a line at a time; then the same to the left; then centred above
    and below) whose box is inside the image, clear of the labels placed so far and of the
    other anchors; if none is, the first spot moved down (or up near the bottom) a line at a
    time until it is clear (a box placed that way may leave the image, never overlap)."""
    anchors = np.asarray(anchors, float)
    out = np.full((len(anchors), 2), np.nan)
    placed: list[tuple[int, int, int, int]] = []
    for k, ((ax, ay), (w, h)) in enumerate(zip(anchors, np.asarray(sizes, int), strict=True)):
        if not (np.isfinite(ax) and np.isfinite(ay)):
            continue
        others = np.delete(anchors, k, axis=0)
        spots = [(int(ax + dx * w + ox), int(ay + dy * h + oy)) for dx, dy, ox, oy in _SPOTS]
        box = next(
            (s for s in spots if _inside(s, w, h, width, height) and _clear(s, w, h, placed)
             and not _covers(s, w, h, others)),
            None,
        )  # fmt: skip
        if box is None:
            step = h + 1 if spots[0][1] + h < height / 2 else -(h + 1)
            box = spots[0]
            while not _clear(box, w, h, placed):
                box = (box[0], box[1] + step)
        placed.append((*box, w, h))
        out[k] = box
    return out


# (fraction of the label's width, of its height, px, px) from the anchor to the top-left corner
_NUDGES = (-1.0, 0.0, -1.5, 0.5, -2.0, 1.0, -2.5, 1.5)  # of a line: above, below, further
_SPOTS = (
    *((0.0, dy, 4, 0) for dy in _NUDGES),
    *((-1.0, dy, -4, 0) for dy in _NUDGES),
    (-0.5, -1.0, 0, -8),
    (-0.5, 0.0, 0, 8),
)


def _covers(at, w, h, points: np.ndarray, pad: int = 6) -> bool:
    x, y = at
    p = points[np.all(np.isfinite(points), axis=1)]
    return bool(np.any((p[:, 0] > x - pad) & (p[:, 0] < x + w + pad)
                       & (p[:, 1] > y - pad) & (p[:, 1] < y + h + pad)))  # fmt: skip


def _inside(at, w, h, width, height) -> bool:
    return at[0] >= 0 and at[1] >= 0 and at[0] + w <= width and at[1] + h <= height


def _clear(at, w, h, placed) -> bool:
    x, y = at
    return all(x + w <= px or px + pw <= x or y + h <= py or py + ph <= y
               for px, py, pw, ph in placed)  # fmt: skip


def blend_labels(img: np.ndarray, names, pixels: np.ndarray, size: int) -> np.ndarray:
    """Each name's ``label_overlay`` beside its pixel (column, row) of ``pixels`` (K, 2),
    placed by ``place_labels`` so that no two overlap; NaN pixels (behind the camera) skipped.
    Returns the boxes drawn (K, 4: column, row, width, height; NaN rows for the skipped)."""
    sprites = [label_overlay(str(n), size) for n in names]
    sizes = np.array([(s.shape[1], s.shape[0]) for s in sprites]).reshape(-1, 2)
    at = place_labels(pixels, sizes, img.shape[1], img.shape[0])
    for sprite, (x, y) in zip(sprites, at, strict=True):
        if np.isfinite(x):
            blend(img, sprite, int(x), int(y))
    return np.concatenate([at, np.where(np.isfinite(at[:, :1]), sizes, np.nan)], axis=1)
