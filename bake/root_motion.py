"""Root motion: how far the person travels in the footage, frame to frame.

A game moves a character through its world; a sprite of a person who walks in
the footage must move with the walk or its feet slide. The renderer draws each
frame with its feet anchor (``anchors[:, 2:4]``) at the sprite's position, so a
foot planted in the footage stays still on screen exactly when the sprite moves
by the anchor's own displacement. The baker stores that displacement per frame
(source pixels; the game scales them to its world) as the asset's
``root_motion``, where the person is travelling, and nothing where they are not:

1. Travelling is told by the feet, not the anchor: the soles point of a frame
   (:func:`soles_x`) is the mean x of the mask in its lowest :data:`SOLE_BAND`
   of the person's height, smoothed with a running median over
   :data:`SMOOTH_SECONDS`. A foot lifted for a kick leaves the band, so a kick,
   a wave or a squat done in place does not move it.
2. A frame whose soles moved less than :data:`STILL_HEIGHTS` of the person's
   height over the :data:`STILL_SECONDS` around it (the camera still, the
   person standing, swaying or moving in place) gets no displacement, so an
   idle sprite does not drift.
3. Elsewhere the displacement is the feet anchor's: horizontally its x,
   vertically the floor under the feet (the grounded anchor), so a jump does
   not lift the character and walking toward or away from the camera does.

Frames without a person, and the first after one, have no displacement.
"""

from __future__ import annotations

import cv2
import numpy as np

from .features import running_median

SOLE_BAND = 0.06
SMOOTH_SECONDS = 0.2
STILL_SECONDS = 0.5
STILL_HEIGHTS = 0.03


def soles_x(mask: np.ndarray, origin_x: float) -> float:
    """The mean x (frame pixels) of ``mask`` (bool, a region at ``origin_x``) in its lowest rows."""
    m8 = mask.view(np.uint8)
    rows = np.flatnonzero(cv2.reduce(m8, 1, cv2.REDUCE_SUM, dtype=cv2.CV_32S).ravel())
    if len(rows) == 0:
        return float("nan")
    top, bottom = rows[0], rows[-1] + 1
    band = max(2, int(round(SOLE_BAND * (bottom - top))))
    # the mean x of the band's set pixels, from its column counts (a whole-number sum: exact)
    cols = cv2.reduce(m8[max(top, bottom - band):bottom], 0, cv2.REDUCE_SUM, dtype=cv2.CV_32S).ravel()
    return float(origin_x + int(cols @ np.arange(len(cols))) / int(cols.sum()))


def root_motion(soles: np.ndarray, anchor_x: np.ndarray, floor_y: np.ndarray, height: float,
                fps: float) -> np.ndarray:
    """Per-frame (dx, dy) of the feet anchor where the person travels, float32 (N, 2); see the module docstring.

    Parameters
    ----------
    soles : ndarray (N,)
        The soles point's x per frame (NaN without a person): tells travelling from standing.
    anchor_x, floor_y : ndarray (N,)
        The feet anchor's x and the floor under the feet per frame (NaN without a person).
    height : float
        The person's typical height in pixels (the median box height).
    fps : float
    """
    n = len(soles)
    out = np.zeros((n, 2), np.float32)
    if n < 2:
        return out
    half = max(1, int(round(SMOOTH_SECONDS * fps / 2)))
    feet = running_median(soles, half)
    step = np.zeros(n)
    step[1:] = feet[1:] - feet[:-1]
    step[~np.isfinite(step)] = 0.0
    w = max(1, int(round(STILL_SECONDS * fps / 2)))
    c = np.concatenate([[0.0], np.cumsum(step)])
    lo = np.clip(np.arange(n) - w, 0, n)
    hi = np.clip(np.arange(n) + w + 1, 0, n)
    travelling = np.abs(c[hi] - c[lo]) >= STILL_HEIGHTS * max(height, 1.0)
    x = np.asarray(anchor_x, np.float64)
    y = np.asarray(floor_y, np.float64)
    d = np.zeros((n, 2))
    d[1:, 0] = x[1:] - x[:-1]
    d[1:, 1] = y[1:] - y[:-1]
    d[~np.isfinite(d).all(axis=1)] = 0.0
    d[~travelling] = 0.0
    out[:] = d
    return out
