"""Plain references for the per-frame pass's fast kernels, worked over the whole image.

The baker works on the part of each frame where the person is (``bake/matte.py``
``grid_components``, ``bake/silhouette.py`` ``normalized_silhouette``) and fills
a crop's transparent pixels with OpenCV's resizes (``asset_format/image_codecs.py``
``_fill_transparent``); these compute the straightforward way, and the tests hold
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


def _bilinear_x8(img: np.ndarray) -> np.ndarray:
    """``img`` (h, w, c) scaled up 8 times, bilinearly, pixel centres aligned, edges held."""
    def axis(n):
        pos = np.clip((np.arange(8 * n) + 0.5) / 8 - 0.5, 0, n - 1)
        lo = np.floor(pos).astype(int)
        hi = np.minimum(lo + 1, n - 1)
        return lo, hi, pos - lo

    (y0, y1, fy), (x0, x1, fx) = axis(img.shape[0]), axis(img.shape[1])
    fy, fx = fy[:, None, None], fx[None, :, None]
    rows = img[y0] * (1 - fy) + img[y1] * fy
    return rows[:, x0] * (1 - fx) + rows[:, x1] * fx


def fill_transparent_reference(rgb: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """Visible pixels (alpha > 0) as they are; the others the visible colour's mean over their
    8 x 8 block (the crop zero-padded to whole blocks; the block means of colour and of
    visibility each rounded to a whole level first, as the fill keeps them in uint8), scaled
    up bilinearly; blocks with nothing visible take the crop's mean visible colour."""
    h, w = alpha.shape
    visible = alpha > 0
    if visible.all():
        return rgb
    if not visible.any():
        return np.zeros_like(rgb)
    bh, bw = -(-h // 8), -(-w // 8)
    seen = np.zeros((8 * bh, 8 * bw, 1))
    seen[:h, :w, 0] = visible * 255.0
    colour = np.zeros((8 * bh, 8 * bw, 3))
    colour[:h, :w] = rgb * visible[..., None]

    def block_means(img):
        return np.round(img.reshape(bh, 8, bw, 8, -1).mean(axis=(1, 3)))

    weight, means = block_means(seen), block_means(colour)
    fallback = means.sum(axis=(0, 1)) * 255 / weight.sum()
    avg = np.where(weight > 0.5, means * 255 / np.maximum(weight, 0.5), fallback)
    avg = np.clip(avg + 0.5, 0, 255).astype(np.uint8)
    up = np.clip(np.round(_bilinear_x8(avg.astype(np.float64))), 0, 255).astype(np.uint8)[:h, :w]
    return np.where(visible[..., None], rgb, up)


def mask_moments_reference(mask: np.ndarray) -> tuple[float, float, float]:
    """(m00, m10, m01) of a bool mask: OpenCV's moments of the binary image."""
    mom = cv2.moments(mask.view(np.uint8), binaryImage=True)
    return mom["m00"], mom["m10"], mom["m01"]


def soles_x_reference(mask: np.ndarray, origin_x: float, band_fraction: float) -> float:
    """The mean x (plus ``origin_x``) of the set pixels in the mask's lowest ``band_fraction`` of
    its rows from the first set row to the last (at least 2 rows)."""
    ys, xs = np.nonzero(mask)
    if len(ys) == 0:
        return float("nan")
    top, bottom = ys.min(), ys.max() + 1
    band = max(2, int(round(band_fraction * (bottom - top))))
    low = ys >= max(top, bottom - band)
    return float(origin_x + xs[low].mean())


def spill_reference(bgr: np.ndarray, screen: str) -> np.ndarray:
    """The key channel (green, or blue for a blue screen) of each pixel lowered to the larger of
    the other two, where it is above it."""
    out = bgr[..., :3].astype(np.int32)
    c = 1 if screen == "green" else 0
    others = [k for k in range(3) if k != c]
    out[..., c] = np.minimum(out[..., c], np.maximum(out[..., others[0]], out[..., others[1]]))
    return out.astype(np.uint8)


def shade_reference(colour: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """alpha x (1 + grey) / 2 worked per pixel in float32: grey / 255 + 1, times alpha x 0.5 / 255."""
    grey = cv2.cvtColor(np.ascontiguousarray(colour[..., :3]), cv2.COLOR_BGR2GRAY)
    out = grey * np.float32(1 / 255.0) + np.float32(1.0)
    return out * (alpha.astype(np.float32) * np.float32(0.5 / 255.0))
