"""The Beier-Neely morph's parameters and the alpha conversions the renderer and the exporter use.

``MorphParams`` holds the three weight parameters of the feature-line morph (Beier and Neely
1992) that ``shaders/batch.frag`` draws; ``MIN_LINE_LENGTH`` is the length below which a line
takes no part in a warp. ``premultiply`` and ``unpremultiply`` convert between straight-alpha
and premultiplied uint8 RGBA. The plain numpy morph the shaders are held to is in
``tests/reference_morph.py``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: Lines shorter than this (in pixels), in either image, take no part in a warp.
MIN_LINE_LENGTH = 1e-3


@dataclass(frozen=True, slots=True)
class MorphParams:
    """The three Beier-Neely weight parameters.

    The weight of line ``i`` at point X is ``(length**p / (a + dist)) ** b``
    (Beier and Neely 1992, "transformation with multiple pairs of lines").

    Parameters
    ----------
    a : float
        Distance offset in pixels, > 0. Small values give the line
        near-total control of pixels on it; larger ones a smoother warp.
    b : float
        Falloff exponent, >= 0; the paper suggests 0.5 to 2. Large values
        make each pixel follow mostly its nearest line.
    p : float
        Length exponent, >= 0; the paper suggests 0 to 1. 0 weights all
        lines alike; 1 lets longer lines pull harder.
    """

    a: float = 1.0
    b: float = 2.0
    p: float = 0.5

    def __post_init__(self):
        if not (math.isfinite(self.a) and self.a > 0):
            raise ValueError(f"morph parameter a must be a finite number > 0 (pixels), got {self.a!r}")
        if not (math.isfinite(self.b) and self.b >= 0):
            raise ValueError(f"morph parameter b must be a finite number >= 0, got {self.b!r}")
        if not (math.isfinite(self.p) and self.p >= 0):
            raise ValueError(f"morph parameter p must be a finite number >= 0, got {self.p!r}")


DEFAULT_PARAMS = MorphParams()


# --------------------------------------------------------------------------- alpha

def premultiply(rgba: np.ndarray) -> np.ndarray:
    """Straight-alpha uint8 RGBA (h, w, 4) -> premultiplied uint8, rounded to nearest.

    ``round(c * a / 255)`` is computed exactly in integers (no ties exist).
    This is what the texture cache uploads.
    """
    rgba = np.asarray(rgba)
    if rgba.dtype != np.uint8 or rgba.ndim != 3 or rgba.shape[2] != 4:
        raise ValueError(f"expected a uint8 RGBA image of shape (h, w, 4), got {rgba.dtype} {rgba.shape}")
    a = rgba[..., 3:4].astype(np.uint32)
    out = np.empty(rgba.shape, np.uint8)
    out[..., :3] = (rgba[..., :3].astype(np.uint32) * a + 127) // 255
    out[..., 3] = rgba[..., 3]
    return out


def unpremultiply(rgba: np.ndarray) -> np.ndarray:
    """Premultiplied uint8 RGBA -> straight-alpha uint8 (colour 0 where alpha is 0)."""
    rgba = np.asarray(rgba)
    if rgba.dtype != np.uint8 or rgba.shape[-1] != 4:
        raise ValueError(f"expected uint8 RGBA with 4 channels last, got {rgba.dtype} {rgba.shape}")
    a = rgba[..., 3:4].astype(np.uint32)
    c = rgba[..., :3].astype(np.uint32)
    safe = np.maximum(a, 1)
    straight = np.minimum((c * 255 + safe // 2) // safe, 255)
    out = np.empty(rgba.shape, np.uint8)
    out[..., :3] = np.where(a > 0, straight, 0)
    out[..., 3] = rgba[..., 3]
    return out
