"""The gate every join passes: two frames a viewer would see as one pose.

The transition search (paper section 3.1) takes the best consecutive pair of
each place, however bad it is; its silhouettes are centroid-aligned and
scaled by their own boxes, so a man standing upright and the same man bent
double can compare well once each is stretched to its box. The runtime draws
a sprite standing on its feet, unscaled: what the viewer sees across a join
is the two frames overlaid at their feet points. So the gate compares
exactly that: each frame's person placed with its feet at one point, at the
clip's scale, and the overlap of the two (intersection over union). A pair
of frames overlapping less than the gate is never joined, whatever its
silhouette error; a mirrored join compares the second frame's mirror image.

The masks are made from the normalized silhouettes the comparisons already
hold (:mod:`.silhouette`: the grid around each frame's centroid, scaled by
its box), resampled into a grid around the feet in units of the clip's median
person height, so the gate costs one small warp a frame and one matrix
product per comparison, beside the comparisons' own.
"""

from __future__ import annotations

import cv2
import numpy as np

from .silhouette import GRID

STANCE_CELL = 0.05  # side of a stance mask's cell, in median person heights
STANCE_SPAN_X = (-1.0, 1.0)  # the mask's extent about the feet, in person heights (kicks reach far)
STANCE_SPAN_Y = (-1.6, 0.3)  # ... above (negative) and below the feet point (jumps rise)
STANCE_LEVEL = 0.2  # a grid value above this is person (the silhouette is alpha x (1 + grey) / 2)


def stance_shape() -> tuple[int, int]:
    """(width, height) of a stance mask in cells."""
    w = int(round((STANCE_SPAN_X[1] - STANCE_SPAN_X[0]) / STANCE_CELL))
    h = int(round((STANCE_SPAN_Y[1] - STANCE_SPAN_Y[0]) / STANCE_CELL))
    return w, h


def stance_masks(sil: np.ndarray, valid: np.ndarray, features: dict[str, np.ndarray],
                 feet_x: np.ndarray, feet_y: np.ndarray, height: float,
                 grid: tuple[int, int] = GRID) -> np.ndarray:
    """Every frame's person as a binary mask around its feet point, (N, W * H) float32 of 0 and 1.

    ``sil`` holds the normalized silhouettes: the span centroid +- the box's width and height,
    resampled onto ``grid``. Each is warped (bilinearly) onto a grid of :data:`STANCE_CELL`
    median heights (``height``, source pixels) whose origin is the frame's feet point, and
    thresholded at :data:`STANCE_LEVEL`. Frames without a person give an empty mask.
    """
    gw, gh = grid
    mw, mh = stance_shape()
    n = len(sil)
    out = np.zeros((n, mh, mw), np.float32)
    cell = STANCE_CELL * float(height)
    cx_all = np.asarray(features["centroid_x"], np.float64)
    cy_all = np.asarray(features["centroid_y"], np.float64)
    bw_all = np.asarray(features["bbox_w"], np.float64)
    bh_all = np.asarray(features["bbox_h"], np.float64)
    for i in np.flatnonzero(valid):
        w, h = bw_all[i], bh_all[i]
        if not (np.isfinite(w) and np.isfinite(h) and w > 0 and h > 0 and np.isfinite(feet_x[i])):
            continue
        cx, cy = round(cx_all[i]), round(cy_all[i])
        sx, sy = 2.0 * w / gw, 2.0 * h / gh  # source pixels per grid cell
        x0 = feet_x[i] + STANCE_SPAN_X[0] * height  # the mask's left and top edges, source pixels
        y0 = feet_y[i] + STANCE_SPAN_Y[0] * height
        # grid index j (centre at source x = cx - w + (j + 0.5) sx) to mask index u
        # (centre at x0 + (u + 0.5) cell): u = j sx / cell + (cx - w + sx / 2 - x0) / cell - 1/2
        m = np.array([[sx / cell, 0.0, (cx - w + 0.5 * sx - x0) / cell - 0.5],
                      [0.0, sy / cell, (cy - h + 0.5 * sy - y0) / cell - 0.5]])
        img = sil[i].reshape(gh, gw).astype(np.float32)
        warped = cv2.warpAffine(img, m, (mw, mh), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
        out[i] = warped > STANCE_LEVEL
    return out.reshape(n, -1)


def mirror_stances(masks: np.ndarray) -> np.ndarray:
    """Each stance mask mirrored left to right about the feet point (the mask's centre column)."""
    mw, mh = stance_shape()
    return np.ascontiguousarray(masks.reshape(len(masks), mh, mw)[:, :, ::-1].reshape(len(masks), -1))


def overlap_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Intersection over union of every mask of ``a`` with every mask of ``b``, (F, G) float32.

    Counts of cells are whole numbers, so the float64 product is exact. Two empty masks
    overlap 0."""
    a64, b64 = np.asarray(a, np.float64), np.asarray(b, np.float64)
    inter = a64 @ b64.T
    union = a64.sum(1)[:, None] + b64.sum(1)[None, :] - inter
    with np.errstate(invalid="ignore", divide="ignore"):
        iou = np.where(union > 0, inter / np.maximum(union, 1.0), 0.0)
    return iou.astype(np.float32)


def frame_overlap(fa, fb, mirror_b: bool) -> float:
    """The overlap of two asset frames as the viewer sees them across a join, at full resolution.

    ``fa`` and ``fb`` are :class:`~peopletex.bake.join_flow.PlacedFrame` values (the crops as the
    asset stores them, RGBA). Each crop's person (alpha over 127) is placed with its feet point at
    the origin, its offset rounded to whole pixels; ``mirror_b`` mirrors ``fb``'s person left to
    right about its feet (a mirrored join). The intersection over union of the two; 0 where both
    are empty or a feet point is not finite (no person there to join)."""
    ma = np.asarray(fa.rgba)[..., 3] > 127
    mb = np.asarray(fb.rgba)[..., 3] > 127
    offs = (fa.x - fa.feet_x, fa.y - fa.feet_y, fb.x - fb.feet_x, fb.y - fb.feet_y)
    if not all(np.isfinite(v) for v in offs):
        return 0.0
    xa, ya, xb, yb = (int(np.floor(v + 0.5)) for v in offs)
    if mirror_b:
        mb = mb[:, ::-1]
        xb = -(xb + mb.shape[1])
    # the two masks' common box; each is cut to it and compared in place
    x0, y0 = max(xa, xb), max(ya, yb)
    x1 = min(xa + ma.shape[1], xb + mb.shape[1])
    y1 = min(ya + ma.shape[0], yb + mb.shape[0])
    inter = 0
    if x1 > x0 and y1 > y0:
        inter = int(np.count_nonzero(ma[y0 - ya:y1 - ya, x0 - xa:x1 - xa] & mb[y0 - yb:y1 - yb, x0 - xb:x1 - xb]))
    union = int(np.count_nonzero(ma)) + int(np.count_nonzero(mb)) - inter
    return inter / union if union > 0 else 0.0
