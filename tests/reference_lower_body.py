"""Plain references for the learned matte's closer look at the feet and its pocket cut.

``bake/lower_body.py`` blends the lower crop's probability in with array
slices, and ``bake/pockets.py`` finds pockets with OpenCV's Gaussian blur and
morphology; these compute the same pixel by pixel, the straightforward way.
"""

from __future__ import annotations

import cv2
import numpy as np


def blend_reference(prob: np.ndarray, near: np.ndarray, side: int, crop_xy: tuple[int, int],
                    region_xy: tuple[int, int], ramp: float, side_ramp: float, agree: float,
                    feet=None, ends=False) -> np.ndarray:
    """Each pixel of ``prob`` (a region whose top-left in the frame is ``region_xy``) that a square crop
    of ``side`` at ``crop_xy`` covers: p + w s (q - p), q the crop's ``near`` (side x side) there, d =
    |2 q - 1|, s = f where q > p (f: ``feet`` at the pixel's row of the crop, 0 without),
    elsewhere d, or 0 when of the pixels with w > 0.5 and p > 0.5 under a share ``agree`` have q > 0.5;
    w the smoothstep of the row's distance from the crop's top over ``ramp * side`` times that of the
    column's distance from the nearer side edge over ``side_ramp * side``. With ``ends`` (and
    ``feet``): s = 0 where q > p at a pixel with p <= 0.5 that has a pixel of p > 0.5 under the crop
    somewhere on its left and somewhere on its right in its row, and d is times f, or 0 where the
    pixel has no pixel under the crop that stays the person (q > 0.5, and p + w s (q - p) > 0.5 where
    q > p, else p > 0.5) at or left of it and none at or right of it in its row."""
    out = prob.astype(np.float64).copy()

    def step(t):
        t = min(1.0, max(0.0, t))
        return t * t * (3 - 2 * t)

    cx, cy = crop_xy
    rx, ry = region_xy
    cells = []
    for r in range(prob.shape[0]):
        for c in range(prob.shape[1]):
            i, j = ry + r - cy, rx + c - cx
            if 0 <= i < side and 0 <= j < side:
                cells.append((r, c, i, j))
    weights = {}
    for r, c, i, j in cells:
        weights[r, c] = step(i / max(1.0, ramp * side)) * step(min(j, side - 1 - j) / max(1.0, side_ramp * side))
    found = [(r, c, i, j) for r, c, i, j in cells if weights[r, c] > 0.5 and prob[r, c] > 0.5]
    kept = sum(1 for r, c, i, j in found if near[i, j] > 0.5) / max(1, len(found))
    def add_factor(r, c, i):
        f = 0.0 if feet is None else float(feet[i])
        if feet is not None and ends:
            row = [cc for rr, cc, _, _ in cells if rr == r and prob[rr, cc] > 0.5]
            if prob[r, c] <= 0.5 and any(cc < c for cc in row) and any(cc > c for cc in row):
                f = 0.0  # between two parts of the person in the row: not added
        return f

    stays = set()  # with ends: the pixels the close look and the result (additions made) call the person
    for r, c, i, j in cells:
        q, p = float(near[i, j]), float(prob[r, c])
        after = p + weights[r, c] * add_factor(r, c, i) * (q - p) if q > p else p
        if q > 0.5 and after > 0.5:
            stays.add((r, c))
    for r in range(prob.shape[0]):
        for c in range(prob.shape[1]):
            i, j = ry + r - cy, rx + c - cx  # the pixel's row and column in the crop
            if not (0 <= i < side and 0 <= j < side):
                continue
            w = step(i / max(1.0, ramp * side)) * step(min(j, side - 1 - j) / max(1.0, side_ramp * side))
            q = float(near[i, j])
            d = abs(2 * q - 1)
            f = add_factor(r, c, i)
            if feet is not None and ends:
                row = [cc for rr, cc in stays if rr == r]
                flanked = any(cc <= c for cc in row) and any(cc >= c for cc in row)
                d = d * float(feet[i]) if flanked else 0.0
            s = f if q > out[r, c] else (d if kept >= agree else 0.0)
            out[r, c] += w * s * (q - out[r, c])
    return out


def _gaussian_mean(values, weight, sigma):
    """Gaussian-weighted sums of values * weight and of weight, the image's edge pixels repeated
    beyond it, with OpenCV's own kernel for ``sigma`` (its size as GaussianBlur picks it for floats)."""
    k = int(round(sigma * 4 * 2 + 1)) | 1
    g = cv2.getGaussianKernel(k, sigma, cv2.CV_64F)[:, 0]
    r = k // 2
    h, w = weight.shape

    def blur(x):
        pad = np.pad(x, [(r, r), (r, r)] + [(0, 0)] * (x.ndim - 2), mode="edge")
        out = np.zeros_like(x, dtype=np.float64)
        for a in range(k):
            for b in range(k):
                out += g[a] * g[b] * pad[a : a + h, b : b + w]
        return out

    wsum = blur(weight.astype(np.float64))
    vsum = blur(values.astype(np.float64) * weight[..., None])
    return vsum / np.maximum(wsum, 1e-6)[..., None], wsum


def _disc(radius):
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius + 1, 2 * radius + 1)).astype(bool)


def _dilate(mask, radius):
    """Each pixel set where any pixel of the disc around it is (outside the image: unset)."""
    d = _disc(radius)
    h, w = mask.shape
    pad = np.pad(mask, radius, constant_values=False)
    out = np.zeros_like(mask)
    for a, b in zip(*np.nonzero(d)):
        out |= pad[a : a + h, b : b + w]
    return out


def _erode(mask, radius):
    """Each pixel set where every pixel of the disc around it is (outside the image: set)."""
    d = _disc(radius)
    h, w = mask.shape
    pad = np.pad(mask, radius, constant_values=True)
    out = np.ones_like(mask)
    for a, b in zip(*np.nonzero(d)):
        out &= pad[a : a + h, b : b + w]
    return out


def pocket_grid_reference(lab, prob, height, level, clear_level, ring, window, near, ratio, gap, support):
    """The pockets of a grid, as :func:`peopletex.bake.pockets.pocket_grid` defines them, step by step."""
    inside = prob > level
    ring_r = max(1, int(round(ring * height)))
    clear = (prob < clear_level) & _dilate(inside, ring_r)
    sigma = max(1.0, window * height)
    bg, bg_w = _gaussian_mean(lab, clear.astype(np.float64), sigma)
    d_bg = np.sqrt(((lab - bg) ** 2).sum(-1))
    bg_like = inside & (d_bg < near) & (bg_w > support)
    person = inside & ~bg_like
    fg, fg_w = _gaussian_mean(lab, person.astype(np.float64), sigma)
    d_fg = np.sqrt(((lab - fg) ** 2).sum(-1))
    reach = max(1, int(round(gap * height)))
    h, w = person.shape
    between = np.zeros_like(person)
    for r in range(h):
        for c in range(w):
            between[r, c] = person[r, max(0, c - reach) : c + 1].any() and person[r, c : c + reach + 1].any()
    return bg_like & between & (fg_w > support) & (ratio * d_bg < d_fg)


def floor_pieces_reference(before: np.ndarray, after: np.ndarray, image: np.ndarray, height: float,
                           shoe_depth: float, shoe_width: float, near: float, share: float,
                           ring_share: float, clear_level: float, level: float = 0.5):
    """Where ``bake/lower_body.floor_pieces`` undoes the close look's additions, the slow way: the
    added pixels (after > level >= before) grouped into 8-connected pieces by a flood fill; a piece
    is floor where its rows span over ``shoe_depth * height`` or its columns over ``shoe_width *
    height``, or where at least ``share`` of its pixels lie within ``near`` Lab units of the mean
    colour of the clear pixels (both under ``clear_level``) that OpenCV's elliptic element of radius
    r = max(2, round(ring_share * height)) centred on some piece pixel covers (a piece with no such
    pixel is kept). Undone: the pixels with after > before that the elliptic element of radius
    max(2, round(ring_share * height / 2)) centred on a floor piece's pixel covers. None where
    nothing is undone."""
    h, w = before.shape
    added = (after > level) & (before <= level)
    label = np.zeros((h, w), int)
    pieces = []
    for r0 in range(h):
        for c0 in range(w):
            if not added[r0, c0] or label[r0, c0]:
                continue
            label[r0, c0] = len(pieces) + 1
            todo, px = [(r0, c0)], []
            while todo:
                r, c = todo.pop()
                px.append((r, c))
                for dr in (-1, 0, 1):
                    for dc in (-1, 0, 1):
                        rr, cc = r + dr, c + dc
                        if 0 <= rr < h and 0 <= cc < w and added[rr, cc] and not label[rr, cc]:
                            label[rr, cc] = len(pieces) + 1
                            todo.append((rr, cc))
            pieces.append(px)

    def element(radius):
        k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius + 1, 2 * radius + 1))
        return [(i - radius, j - radius) for i in range(2 * radius + 1) for j in range(2 * radius + 1) if k[i, j]]

    lab = cv2.cvtColor(image[..., :3].astype(np.float32) / 255, cv2.COLOR_BGR2Lab).astype(np.float64)
    ring = element(max(2, int(round(ring_share * height))))
    clear = (after < clear_level) & (before < clear_level)
    floor = []
    for px in pieces:
        rows = [r for r, _ in px]
        cols = [c for _, c in px]
        if max(rows) - min(rows) + 1 > shoe_depth * height or max(cols) - min(cols) + 1 > shoe_width * height:
            floor.append(px)
            continue
        around = {(r + i, c + j) for r, c in px for i, j in ring
                  if 0 <= r + i < h and 0 <= c + j < w and clear[r + i, c + j]}
        if not around:
            continue
        bg = np.mean([lab[p] for p in around], axis=0)
        close = sum(1 for p in px if np.linalg.norm(lab[p] - bg) < near)
        if close >= share * len(px):
            floor.append(px)
    if not floor:
        return None
    undo = np.zeros((h, w), bool)
    for px in floor:
        for r, c in px:
            for i, j in element(max(2, int(round(0.5 * ring_share * height)))):
                if 0 <= r + i < h and 0 <= c + j < w and after[r + i, c + j] > before[r + i, c + j]:
                    undo[r + i, c + j] = True
    return undo
