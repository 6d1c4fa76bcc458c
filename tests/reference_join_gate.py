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
