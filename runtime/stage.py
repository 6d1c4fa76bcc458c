"""Where a sprite stands in a target picture, and what is drawn behind it.

:func:`stage_for` places one sprite in a target of a given size (the
offline renderer's frames, the window's framebuffer), whose sides
:func:`check_size` holds to the runtime's limits (:func:`parse_size` reads one from
``WIDTHxHEIGHT`` text); :data:`Background` is what may be drawn behind it, and
:func:`read_background` reads an image file as one.
"""

from __future__ import annotations

import operator
import os
import re
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..errors import RenderError
from .defaults import MAX_SIDE

__all__ = ["Background", "Stage", "check_size", "parse_size", "read_background", "stage_for"]

#: What is drawn behind a sprite: a straight RGB or RGBA colour in [0, 1], or a uint8
#: (h, w, 3) RGB or (h, w, 4) RGBA image stretched over the target.
Background = tuple[float, ...] | np.ndarray


class Stage(NamedTuple):
    """Where a sprite stands in a target: feet at ``(x, y)``, drawn at ``scale``."""

    x: float
    y: float
    scale: float


def check_size(size) -> tuple[int, int]:
    """``(width, height)`` as two ints, each side from 1 to :data:`~peopletex.runtime.defaults.MAX_SIDE`.

    Raises
    ------
    RenderError
        Not two whole numbers, or a side out of range.
    """
    try:
        w, h = (operator.index(v) for v in size)
    except (TypeError, ValueError):
        raise RenderError(f"--size {size!r} is not two whole numbers (width, height)") from None
    if not (1 <= w <= MAX_SIDE and 1 <= h <= MAX_SIDE):
        raise RenderError(f"--size {w}x{h}: each side must be 1 to {MAX_SIDE} pixels")
    return w, h


def parse_size(text: str) -> tuple[int, int]:
    """``"1280x720"`` -> ``(1280, 720)``: :func:`check_size` of ``WIDTHxHEIGHT`` text.

    Raises
    ------
    RenderError
        Not ``WIDTHxHEIGHT`` with whole numbers from 1 to
        :data:`~peopletex.runtime.defaults.MAX_SIDE`.
    """
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", str(text))
    if not m:
        raise RenderError(f"--size {text!r} is not WIDTHxHEIGHT, for example 1280x720")
    return check_size((int(m.group(1)), int(m.group(2))))


def stage_for(asset, size: tuple[int, int]) -> Stage:
    """Place one sprite in a ``size = (width, height)`` target.

    The source frame is fitted into the target (uniform scale, centred), the
    sprite stands at the horizontal centre, and its feet sit at the height the
    actor's feet had in the footage (the median over the frames with a person).
    The sprite stays planted there: a fork that jumps to an occurrence filmed
    elsewhere in the frame does not move it (the paper's comparison aligns the
    centroids of the two frames, section 3.1; playback keeps the feet where they stand).
    """
    sw, sh = (float(v) for v in asset.source_size)
    w, h = float(size[0]), float(size[1])
    scale = min(w / sw, h / sh)
    placements = np.asarray(asset.placements)
    live = placements[:, 2] > 0
    feet = np.asarray(asset.anchors)[live, 3] if live.any() else np.array([sh])
    feet = feet[np.isfinite(feet)]
    fy = float(np.median(feet)) if feet.size else sh
    return Stage(w / 2.0, (h - sh * scale) / 2.0 + fy * scale, scale)


def read_background(path: str | os.PathLike) -> np.ndarray:
    """Read an image file as uint8 RGB (or RGBA), for a background.

    Raises
    ------
    RenderError
        Missing, or not an image OpenCV can decode.
    """
    import cv2

    p = Path(path)
    if not p.is_file():
        raise RenderError(f"background image {p} does not exist (give an image file, #rrggbb or r,g,b)")
    img = cv2.imread(str(p), cv2.IMREAD_UNCHANGED)
    if img is None or img.ndim not in (2, 3):
        raise RenderError(f"cannot read background image {p}: not an image OpenCV can decode")
    if img.dtype != np.uint8:  # 16-bit PNGs and the like
        img = (img.astype(np.float64) * (255.0 / np.iinfo(img.dtype).max)).round().astype(np.uint8)
    if img.ndim == 2:
        img = cv2.cvtColor(img, cv2.COLOR_GRAY2RGB)
    elif img.shape[2] == 4:
        img = cv2.cvtColor(img, cv2.COLOR_BGRA2RGBA)
    else:
        img = cv2.cvtColor(img[..., :3], cv2.COLOR_BGR2RGB)
    return np.ascontiguousarray(img)
