"""Plain references for the per-frame pass's fast kernels, worked over the whole image.

The baker works on the part of each frame where the person is (``bake/matte.py``
``grid_components``); these compute the straightforward way, and the tests hold
the fast ones to them.
"""

from __future__ import annotations

import cv2
import numpy as np


def grid_components_reference(grid: np.ndarray, open_r: int, close_r: int):
    """The whole grid opened, closed and labelled (8-connected)."""
    def disc(r):
        return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))

    if open_r:
        grid = cv2.morphologyEx(grid, cv2.MORPH_OPEN, disc(open_r))
    if close_r:
        grid = cv2.morphologyEx(grid, cv2.MORPH_CLOSE, disc(close_r))
    return cv2.connectedComponentsWithStats(grid, connectivity=8)
