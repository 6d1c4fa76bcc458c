"""Plain references for the per-frame pass's fast kernels, worked over the whole image.

The baker works on the part of each frame where the person is (``bake/matte.py``
``grid_components``, ``bake/silhouette.py`` ``normalized_silhouette``); these
compute the straightforward way, and the tests hold the fast ones to them.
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


def normalized_silhouette_reference(frame_bgr: np.ndarray, matte, centroid, grid=(24, 40)) -> np.ndarray:
    """alpha x (1 + grey) / 2 pasted into the span of the centroid plus or minus the box's width
    and height, shrunk to the grid in one ``cv2.resize`` (interpolated where the box is smaller)."""
    x, y, w, h = matte.bbox
    cx, cy = int(round(centroid[0])), int(round(centroid[1]))
    ox, oy = matte.origin
    rh, rw = matte.alpha.shape
    grey = cv2.cvtColor(np.ascontiguousarray(frame_bgr[oy : oy + rh, ox : ox + rw, :3]), cv2.COLOR_BGR2GRAY)
    sil = (grey.astype(np.float32) / 255 + 1) * matte.alpha.astype(np.float32) / 255 / 2
    canvas = np.zeros((2 * h, 2 * w), np.float32)
    for yy in range(rh):
        for xx in range(rw):
            u, v = ox + xx - (cx - w), oy + yy - (cy - h)
            if 0 <= u < 2 * w and 0 <= v < 2 * h:
                canvas[v, u] = sil[yy, xx]
    interp = cv2.INTER_AREA if 2 * w >= grid[0] and 2 * h >= grid[1] else cv2.INTER_LINEAR
    return cv2.resize(canvas, grid, interpolation=interp).reshape(-1)
