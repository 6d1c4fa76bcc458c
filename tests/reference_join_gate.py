"""Plain versions of the join gate's masks and overlaps (bake/join_gate.py), for small inputs."""

from __future__ import annotations

import math

import numpy as np

from peopletex.bake.join_gate import STANCE_CELL, STANCE_LEVEL, STANCE_SPAN_X, STANCE_SPAN_Y, stance_shape
from peopletex.bake.silhouette import GRID


def stance_mask_reference(sil_row, bbox_w, bbox_h, centroid, feet, height, grid=GRID) -> np.ndarray:
    """One frame's stance mask, (H, W) bool: each mask cell's centre carried back to the
    silhouette grid and sampled bilinearly there (zero outside the grid), one cell at a time."""
    gw, gh = grid
    mw, mh = stance_shape()
    img = np.asarray(sil_row, np.float64).reshape(gh, gw)
    cx, cy = round(centroid[0]), round(centroid[1])
    sx, sy = 2.0 * bbox_w / gw, 2.0 * bbox_h / gh
    cell = STANCE_CELL * height
    out = np.zeros((mh, mw), bool)

    def at(r, c):
        return img[r, c] if 0 <= r < gh and 0 <= c < gw else 0.0

    for v in range(mh):
        for u in range(mw):
            # the cell's centre in source pixels, then in grid index units (centres at whole numbers)
            x = feet[0] + STANCE_SPAN_X[0] * height + (u + 0.5) * cell
            y = feet[1] + STANCE_SPAN_Y[0] * height + (v + 0.5) * cell
            j = (x - (cx - bbox_w)) / sx - 0.5
            i = (y - (cy - bbox_h)) / sy - 0.5
            j0, i0 = math.floor(j), math.floor(i)
            fj, fi = j - j0, i - i0
            val = ((1 - fi) * ((1 - fj) * at(i0, j0) + fj * at(i0, j0 + 1))
                   + fi * ((1 - fj) * at(i0 + 1, j0) + fj * at(i0 + 1, j0 + 1)))
            out[v, u] = val > STANCE_LEVEL
    return out


def overlap_reference(a: np.ndarray, b: np.ndarray) -> float:
    """Intersection over union of two boolean masks (0 for two empty ones)."""
    a, b = np.asarray(a, bool), np.asarray(b, bool)
    union = (a | b).sum()
    return float((a & b).sum() / union) if union else 0.0


def frame_overlap_reference(fa, fb, mirror_b: bool) -> float:
    """The full-resolution overlap of two placed frames, counted as sets of pixels: each person
    pixel (alpha over 127) of a crop at column c, row r becomes the whole-pixel point (round(x -
    feet_x) + c, round(y - feet_y) + r), rounding halves up; mirrored, a point's x becomes -x - 1
    (the pixel [x, x + 1) mirrored about the feet is [-x - 1, -x)). IoU of the two sets; 0 where
    both are empty or a feet point is not finite."""
    def points(f, mirrored):
        offs = (f.x - f.feet_x, f.y - f.feet_y)
        if not all(math.isfinite(v) for v in offs):
            return None
        ox, oy = (math.floor(v + 0.5) for v in offs)
        alpha = np.asarray(f.rgba)[..., 3]
        out = set()
        for r in range(alpha.shape[0]):
            for c in range(alpha.shape[1]):
                if alpha[r, c] > 127:
                    x = ox + c
                    out.add((-x - 1 if mirrored else x, oy + r))
        return out

    a, b = points(fa, False), points(fb, mirror_b)
    if a is None or b is None:
        return 0.0
    union = len(a | b)
    return len(a & b) / union if union else 0.0
