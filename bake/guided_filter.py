"""The guided filter with a colour guide, its coefficients worked out at a reduced scale.

The filter (He, Sun and Tang, 2010) fits, in every window, the output as a
linear function of the guide's three channels; each pixel's output is the
mean of the fits of the windows that hold it. Those fits vary slowly, so they
can be made at 1/s of the size, scaled back up and applied to the guide at
full resolution (He and Sun, "Fast Guided Filter", 2015): the edge still
follows the full-resolution image, at about 1/s^2 of the cost of the box
filters. At ``scale`` 1 it is the plain filter, the same as OpenCV's
``cv2.ximgproc.guidedFilter`` to float rounding (the tests hold it to that).
"""

from __future__ import annotations

import cv2
import numpy as np

_CHANNEL_SUM = np.ones((1, 3), np.float32)
MIN_SCALED_RADIUS = 2  # the window radius, in reduced pixels, below which the scale is not reduced further


def reduction(radius: int, wanted: int) -> int:
    """The scale to work at: ``wanted``, or less where the window would shrink below
    :data:`MIN_SCALED_RADIUS` reduced pixels."""
    return max(1, min(int(wanted), int(radius) // MIN_SCALED_RADIUS))


class GuideWindows:
    """The guided filter's part that depends on the guide alone, made once per guide: the guide at
    full resolution and at the working scale, its window means and the inverse of each window's
    regularised 3x3 covariance (by cofactors, with its determinant). :func:`guided_filter` takes it
    for any number of sources; it may be made on another thread while the source is being made."""

    def __init__(self, guide: np.ndarray, radius: int, eps: float, scale: int = 1):
        h, w = guide.shape[:2]
        self.shape, self.radius, self.eps, self.scale = (h, w), int(radius), float(eps), int(scale)
        self.g = g = guide.astype(np.float32)
        if scale > 1:
            self.small = (max(1, round(w / scale)), max(1, round(h / scale)))
            gs = cv2.resize(g, self.small, interpolation=cv2.INTER_AREA)
            r = max(1, round(radius / scale))
        else:
            self.small, gs, r = (w, h), g, int(radius)
        self.gs, self.k = gs, (2 * r + 1, 2 * r + 1)
        self.mg = mg = self.mean(gs)  # (hs, ws, 3)
        # The guide's 3x3 covariance in each window, its six distinct entries.
        pairs = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))
        c = {(i, j): self.mean(gs[..., i] * gs[..., j]) - mg[..., i] * mg[..., j] for i, j in pairs}
        e = np.float32(eps)
        a00, a01, a02 = c[0, 0] + e, c[0, 1], c[0, 2]
        a11, a12, a22 = c[1, 1] + e, c[1, 2], c[2, 2] + e
        # (Sigma + eps I)^-1 by cofactors: a = inverse . cov(guide, src) in guided_filter.
        self.i00 = i00 = a11 * a22 - a12 * a12
        self.i01 = i01 = a02 * a12 - a01 * a22
        self.i02 = i02 = a01 * a12 - a02 * a11
        self.i11 = a00 * a22 - a02 * a02
        self.i12 = a01 * a02 - a00 * a12
        self.i22 = a00 * a11 - a01 * a01
        self.det = a00 * i00 + a01 * i01 + a02 * i02

    def mean(self, x: np.ndarray) -> np.ndarray:
        """The window mean, mirrored at the border as OpenCV's filter does."""
        return cv2.boxFilter(x, -1, self.k, normalize=True, borderType=cv2.BORDER_REFLECT)

    def fits(self, guide: np.ndarray, radius: int, eps: float, scale: int) -> bool:
        """Whether these windows are those :func:`guided_filter` would make for these arguments."""
        return (guide.shape[:2] == self.shape and int(radius) == self.radius and float(eps) == self.eps
                and int(scale) == self.scale)


def guided_filter(guide: np.ndarray, src: np.ndarray, radius: int, eps: float, scale: int = 1,
                  windows: GuideWindows | None = None) -> np.ndarray:
    """``src`` (h, w) float32 filtered with ``guide`` (h, w, 3) uint8 as the guide.

    ``radius`` is the window's radius in full-resolution pixels, ``eps`` the
    regularisation in the guide's units squared (0..255); the coefficients are
    made at 1/``scale`` of the size. ``windows``: the guide's own part, made
    beforehand for these arguments (:class:`GuideWindows`). Returns float32 (h, w), unclipped.
    """
    h, w = src.shape
    if windows is None:
        windows = GuideWindows(guide, radius, eps, scale)
    elif not windows.fits(guide, radius, eps, scale):
        raise ValueError("guided_filter: the windows were made for another guide, radius, eps or scale")
    gw = windows
    p = np.asarray(src, np.float32)
    ps = cv2.resize(p, gw.small, interpolation=cv2.INTER_AREA) if scale > 1 else p
    mean, gs, mg = gw.mean, gw.gs, gw.mg
    mp = mean(ps)
    cov_gp = mean(gs * ps[..., None]) - mg * mp[..., None]
    v0, v1, v2 = cov_gp[..., 0], cov_gp[..., 1], cov_gp[..., 2]
    i00, i01, i02, i11, i12, i22 = gw.i00, gw.i01, gw.i02, gw.i11, gw.i12, gw.i22
    a = np.stack([i00 * v0 + i01 * v1 + i02 * v2,
                  i01 * v0 + i11 * v1 + i12 * v2,
                  i02 * v0 + i12 * v1 + i22 * v2], axis=-1) / gw.det[..., None]
    b = mp - (a * mg).sum(axis=-1)
    ma, mb = mean(a), mean(b)
    if scale > 1:
        ma = cv2.resize(ma, (w, h), interpolation=cv2.INTER_LINEAR)
        mb = cv2.resize(mb, (w, h), interpolation=cv2.INTER_LINEAR)
    # The full-resolution step is one multiply and a channel sum (OpenCV's, several times numpy's speed).
    return cv2.transform(cv2.multiply(ma, gw.g), _CHANNEL_SUM).reshape(h, w) + mb
