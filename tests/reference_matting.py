"""Plain references for the baker's edge decontamination, worked over the whole crop.

The baker works on the soft edge's pixels alone (``bake/background_subtraction.py``
``decontaminate``, ``unmix`` and ``local_background``);
these compute every pixel the straightforward way, and the tests hold the fast
ones to them.
"""

from __future__ import annotations

import cv2
import numpy as np


def decontaminate_reference(colour: np.ndarray, alpha: np.ndarray, plate: np.ndarray) -> np.ndarray:
    """F = (C - (1 - a) B) / a where 0.05 < a < 0.999, else C; clipped to 0..255."""
    a = alpha.astype(np.float32)[..., None] * np.float32(1 / 255)
    c = colour.astype(np.float32)
    b = plate.astype(np.float32)
    edge = (a > 0.05) & (a < 0.999)
    f = np.where(edge, (c - (1.0 - a) * b) / np.maximum(a, 0.05), c)
    return np.clip(f + 0.5, 0, 255).astype(np.uint8)


def local_background_reference(colour: np.ndarray, alpha: np.ndarray, radius: int = 6) -> np.ndarray:
    """Per pixel, the mean colour of the fully transparent pixels in the (2r+1)^2 window around it
    (mirrored at the border), or the pixel's own colour where under 2 % of the window is transparent."""
    bg = (alpha == 0).astype(np.float32)
    k = (2 * radius + 1, 2 * radius + 1)
    weight = cv2.boxFilter(bg, -1, k, normalize=True)
    c = colour.astype(np.float32)
    mean = cv2.boxFilter(c * bg[..., None], -1, k, normalize=True) / np.maximum(weight, 1e-6)[..., None]
    return np.where((weight > 0.02)[..., None], mean, c)


def edge_pixels_reference(alpha: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(rows, columns), row by row, of the pixels whose alpha is from 13 to 254."""
    return np.nonzero((alpha >= 13) & (alpha <= 254))


def window_means_reference(colour: np.ndarray, alpha: np.ndarray, rows, cols, radius: int = 6) -> np.ndarray:
    """:func:`local_background` at (rows, cols), its window sums from integral images of the crop
    mirrored by ``radius`` (the four-corner difference at each pixel)."""
    r, k = radius, 2 * radius + 1
    clear = (alpha == 0).astype(np.uint8)
    behind = colour * clear[..., None]
    count = cv2.integral(cv2.copyMakeBorder(clear, r, r, r, r, cv2.BORDER_REFLECT_101))
    total = cv2.integral(cv2.copyMakeBorder(behind, r, r, r, r, cv2.BORDER_REFLECT_101))

    def window(sums):
        return sums[rows + k, cols + k] - sums[rows, cols + k] - sums[rows + k, cols] + sums[rows, cols]

    n = window(count)
    own = colour[rows, cols].astype(np.float32)
    mean = window(total).astype(np.float32) / np.maximum(n, 1).astype(np.float32)[:, None]
    return np.where((n > 0.02 * k * k)[:, None], mean, own)
