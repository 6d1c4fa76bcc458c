"""Normalized silhouettes for frame-to-frame comparison (paper section 3.1).

The paper compares two frames after aligning their centroids and scaling the
second frame's bounding box to the first's. Here every frame is resampled
once onto a fixed grid centred on its centroid and scaled by its own
bounding box, which puts all frames in one shared frame of reference: a
comparison then is one dot product, and a whole comparison matrix one matrix
product. (Scaling both to a common grid instead of the second to the first
changes each error only by the first frame's scale, the same for its whole
row; the argmin the paper takes is unchanged up to that row weight.)

The "silhouette" is, as in the paper, the frame's grey levels with the
background removed (grey times alpha), not just the binary mask: it keeps
the limbs that cross in front of the body.
"""

from __future__ import annotations

import cv2
import numpy as np

GRID = (24, 40)  # width, height of the normalized silhouette


def normalized_silhouette(frame_bgr: np.ndarray, alpha: np.ndarray,
                          bbox: tuple[int, int, int, int], centroid: tuple[float, float],
                          grid: tuple[int, int] = GRID) -> np.ndarray:
    """Resample grey x alpha around the centroid, scaled by the bbox, to a flat float32 vector.

    The grid spans the centroid plus or minus the bounding box's width and
    height, so the whole person fits whatever their centroid's place in the box.
    """
    x, y, w, h = bbox
    cx, cy = centroid
    gw, gh = grid
    # Affine map from grid pixel centres to source pixels.
    sx, sy = 2.0 * w / gw, 2.0 * h / gh
    m = np.array([[sx, 0.0, cx - w + 0.5 * sx - 0.5], [0.0, sy, cy - h + 0.5 * sy - 0.5]])
    grey = cv2.cvtColor(frame_bgr[..., :3], cv2.COLOR_BGR2GRAY).astype(np.float32) / 255.0
    sil = grey * (alpha.astype(np.float32) / 255.0)
    # Blur to the grid's sampling rate first so that downsampling does not alias.
    k = max(sx, sy) / 2.0
    if k > 0.7:
        sil = cv2.GaussianBlur(sil, (0, 0), k)
    out = cv2.warpAffine(sil, m, (gw, gh), flags=cv2.WARP_INVERSE_MAP | cv2.INTER_LINEAR,
                         borderMode=cv2.BORDER_CONSTANT, borderValue=0.0)
    return out.reshape(-1)


def comparison_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Silhouette-to-silhouette errors xi[f, g] = |a_f - b_g|^2 / D, batched (BLAS).

    Parameters
    ----------
    a, b : ndarray (F, D), (G, D)
        Normalized silhouettes of two frame sequences.

    Returns
    -------
    ndarray (F, G) float32
        Mean squared difference per grid pixel (0 = identical).
    """
    a = np.asarray(a, np.float32)
    b = np.asarray(b, np.float32)
    d = a.shape[1]
    xi = np.einsum("ij,ij->i", a, a)[:, None] + np.einsum("ij,ij->i", b, b)[None, :] - 2.0 * (a @ b.T)
    return np.maximum(xi, 0.0) / d


def comparison_matrix_reference(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The same, one pair at a time (the plain reference the tests hold it to)."""
    out = np.empty((len(a), len(b)), np.float64)
    for f in range(len(a)):
        for g in range(len(b)):
            diff = a[f].astype(np.float64) - b[g].astype(np.float64)
            out[f, g] = (diff * diff).sum() / a.shape[1]
    return out
