"""Root motion: how far the person's feet travel in the footage, frame to frame.

A game moves a character through its world; a sprite of a person who walks in
the footage must move with the walk or its feet slide. The baker stores, per
frame, the displacement of the soles since the frame before (source pixels;
the game scales them to its world), as the ``root_motion`` field of the asset.

1. The soles point of a frame (:func:`soles_x`): the mean x of the mask in its
   lowest :data:`SOLE_BAND` of the person's height. A foot lifted for a kick
   leaves the band, so the standing foot carries the point; walking, it moves
   with the feet on the ground.
2. The soles track is smoothed with a running median over
   :data:`SMOOTH_SECONDS`, so the matte's edge jitter does not become motion.
3. Standing still is not motion: a frame whose soles moved less than
   :data:`STILL_HEIGHTS` of the person's height over :data:`STILL_SECONDS`
   around it (the camera still, the person standing, swaying or moving the
   arms) gets no displacement, so an idle sprite does not drift.
4. The vertical displacement is that of the floor under the feet (the
   grounded feet anchor, :func:`.pipeline.ground_anchors`), so a jump does not
   lift the character: only walking toward or away from the camera does.

Frames without a person, and the first after one, have no displacement.
"""

from __future__ import annotations

import numpy as np

SOLE_BAND = 0.06
SMOOTH_SECONDS = 0.2
STILL_SECONDS = 0.5
STILL_HEIGHTS = 0.03


def soles_x(mask: np.ndarray, origin_x: float) -> float:
    """The mean x (frame pixels) of ``mask`` (bool, a region at ``origin_x``) in its lowest rows."""
    rows = np.flatnonzero(mask.any(axis=1))
    if len(rows) == 0:
        return float("nan")
    top, bottom = rows[0], rows[-1] + 1
    band = max(2, int(round(SOLE_BAND * (bottom - top))))
    ys, xs = np.nonzero(mask[max(top, bottom - band):bottom])
    return float(origin_x + xs.mean())


def _running_median(v: np.ndarray, half: int) -> np.ndarray:
    out = v.copy()
    n = len(v)
    for i in np.flatnonzero(np.isfinite(v)):
        part = v[max(0, i - half): min(n, i + half + 1)]
        out[i] = np.nanmedian(part)
    return out


def root_motion(soles: np.ndarray, floor_y: np.ndarray, height: float, fps: float) -> np.ndarray:
    """Per-frame (dx, dy) of the feet since the frame before, float32 (N, 2); see the module docstring.

    Parameters
    ----------
    soles : ndarray (N,)
        The soles point's x per frame (NaN without a person).
    floor_y : ndarray (N,)
        The floor under the feet per frame (the grounded anchor's y; NaN without a person).
    height : float
        The person's typical height in pixels (the median box height).
    fps : float
    """
    n = len(soles)
    out = np.zeros((n, 2), np.float32)
    if n < 2:
        return out
    half = max(1, int(round(SMOOTH_SECONDS * fps / 2)))
    x = _running_median(np.asarray(soles, np.float64), half)
    y = np.asarray(floor_y, np.float64)
    d = np.zeros((n, 2))
    d[1:, 0] = x[1:] - x[:-1]
    d[1:, 1] = y[1:] - y[:-1]
    d[~np.isfinite(d).all(axis=1)] = 0.0
    w = max(1, int(round(STILL_SECONDS * fps / 2)))
    cx = np.concatenate([[0.0], np.cumsum(d[:, 0])])
    cy = np.concatenate([[0.0], np.cumsum(d[:, 1])])
    lo = np.clip(np.arange(n) - w, 0, n)
    hi = np.clip(np.arange(n) + w + 1, 0, n)
    travel = np.hypot(cx[hi] - cx[lo], cy[hi] - cy[lo])
    d[travel < STILL_HEIGHTS * max(height, 1.0)] = 0.0
    out[:] = d
    return out
