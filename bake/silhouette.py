"""Normalized silhouettes for frame-to-frame comparison (paper section 3.1).

The paper compares two frames after aligning their centroids and scaling the
second frame's bounding box to the first's. Here every frame is resampled
once onto a fixed grid centred on its centroid and scaled by its own
bounding box, which puts all frames in one shared frame of reference: a
comparison then is one dot product, and a whole comparison matrix one matrix
product. (Scaling both to a common grid instead of the second to the first
changes each error only by the first frame's scale, the same for its whole
row; the argmin the paper takes is unchanged up to that row weight.)

The "silhouette" is the matte and the frame's grey levels with the background
removed, half each (alpha x (1 + grey) / 2): the grey half keeps the limbs
that cross in front of the body (the paper's background-removed image), the
alpha half keeps the shape of a person dressed in black, whose grey levels
alone are nearly zero.
"""

from __future__ import annotations

import cv2
import numpy as np

GRID = (24, 40)  # width, height of the normalized silhouette


def normalized_silhouette(frame_bgr: np.ndarray, matte, centroid: tuple[float, float],
                          grid: tuple[int, int] = GRID) -> np.ndarray:
    """Grey x alpha around the centroid, scaled by the bbox, as a flat float32 vector.

    The grid spans the centroid plus or minus the bounding box's width and
    height, so the whole person fits whatever their centroid's place in the
    box. Area averaging (``INTER_AREA``) does the downsampling without aliasing.
    It shrinks the span's width on the rows the person's region covers alone,
    then its height, the other rows being empty: two one-way passes that cost a
    fraction of one over the whole span.
    """
    x, y, w, h = matte.bbox
    cx, cy = int(round(centroid[0])), int(round(centroid[1]))
    ox, oy = matte.origin
    rh, rw = matte.alpha.shape
    # The span's top-left is (cx - w, cy - h); the region's part inside it, in frame pixels.
    cx0, cy0 = cx - w, cy - h
    sx0, sy0 = max(ox, cx0), max(oy, cy0)
    sx1, sy1 = min(ox + rw, cx0 + 2 * w), min(oy + rh, cy0 + 2 * h)
    if sx1 <= sx0 or sy1 <= sy0:
        return np.zeros(grid[0] * grid[1], np.float32)
    band = np.zeros((sy1 - sy0, 2 * w), np.float32)
    _shade(frame_bgr[sy0:sy1, sx0:sx1], matte.alpha[sy0 - oy : sy1 - oy, sx0 - ox : sx1 - ox],
           band[:, sx0 - cx0 : sx1 - cx0])
    if not (2 * w >= grid[0] and 2 * h >= grid[1]):  # a box smaller than the grid: interpolated up
        canvas = np.zeros((2 * h, 2 * w), np.float32)
        canvas[sy0 - cy0 : sy1 - cy0] = band
        return cv2.resize(canvas, grid, interpolation=cv2.INTER_LINEAR).reshape(-1)
    span = np.zeros((2 * h, grid[0]), np.float32)
    span[sy0 - cy0 : sy1 - cy0] = cv2.resize(band, (grid[0], sy1 - sy0), interpolation=cv2.INTER_AREA)
    return cv2.resize(span, grid, interpolation=cv2.INTER_AREA).reshape(-1)


# The two factors of the shade for every 8-bit level, each rounded to float32 as the per-pixel
# arithmetic rounds it: 1 + grey / 255, and alpha x 0.5 / 255.
_GREY_FACTOR = (np.arange(256, dtype=np.float32) * np.float32(1 / 255.0) + np.float32(1.0)).reshape(1, 256)
_ALPHA_FACTOR = (np.arange(256, dtype=np.float32) * np.float32(0.5 / 255.0)).reshape(1, 256)


def _shade(colour: np.ndarray, alpha: np.ndarray, out: np.ndarray) -> None:
    """``out`` (float32) = alpha x (1 + grey) / 2 of a crop's colour (BGR, maybe with a fourth
    channel) and alpha (uint8, 0..255 for 0..1): half shape, half shading, so a person in black
    still has a silhouette and the limbs in front of the body still show.

    Each factor is a function of one 8-bit level, so it is looked up (``cv2.LUT``) instead of
    worked out per pixel; multiplying the two is the last float32 step the per-pixel arithmetic
    takes, so the values are the same bit for bit."""
    grey = cv2.cvtColor(np.ascontiguousarray(colour[..., :3]), cv2.COLOR_BGR2GRAY)
    np.multiply(cv2.LUT(grey, _GREY_FACTOR), cv2.LUT(np.ascontiguousarray(alpha), _ALPHA_FACTOR), out=out)


LEVELS = 65535  # a silhouette value v in [0, 1] is compared as the whole number round(v x LEVELS)


def comparison_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Silhouette-to-silhouette errors xi[f, g] = |a_f - b_g|^2 / D, batched (BLAS).

    Each value is first taken to the nearest of :data:`LEVELS` + 1 levels (a step of 1.5e-5: the
    errors move by at most 3e-7 on the 9,000-frame clip, the size of the float32 arithmetic's own
    rounding they replace) and the sums are done on those whole
    numbers in float64: every product and every partial sum is a whole number under 2^53, so the
    matrix product is exact whatever order the sums are taken in. The result therefore does not
    depend on the BLAS library's threads, its blocking or the processor's kernels, nor on which
    rows are computed together: an asset's transitions do not change with the machine's cores.

    Parameters
    ----------
    a, b : ndarray (F, D), (G, D)
        Normalized silhouettes of two frame sequences, values in [0, 1].

    Returns
    -------
    ndarray (F, G) float32
        Mean squared difference per grid pixel (0 = identical).
    """
    qa = levels(a)
    qb = levels(b)
    d = qa.shape[1]
    xi = qa @ qb.T
    xi *= -2.0
    xi += np.einsum("ij,ij->i", qa, qa)[:, None]
    xi += np.einsum("ij,ij->i", qb, qb)[None, :]
    xi *= 1.0 / (d * float(LEVELS) * float(LEVELS))
    return xi.astype(np.float32)


def levels(sil: np.ndarray) -> np.ndarray:
    """Silhouette values in [0, 1] as whole numbers of :data:`LEVELS` (float64, exact).

    Area averaging may leave a value an ulp outside [0, 1]; such values are clipped. Anything
    further out (or not a number) is not a silhouette and raises ``ValueError``."""
    sil = np.asarray(sil)
    q = np.multiply(sil, float(LEVELS), dtype=np.float64)
    if q.size:
        lo, hi = float(sil.min()), float(sil.max())
        if not (lo >= -1e-3 and hi <= 1.001):
            raise ValueError(f"silhouette values must lie in [0, 1], not [{lo}, {hi}]")
        if lo < 0.0 or hi > 1.0:
            np.clip(q, 0.0, float(LEVELS), out=q)
    return np.rint(q, out=q)
