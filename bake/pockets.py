"""Pockets of background inside the learned matte's outline, cut out by colour.

The selfie model fills the floor between a person's feet or legs, and the
wall between an arm and the body, when the gap is a few of its cells. Such a
pocket has the colour of the background just outside the person, and not the
colour of the person around it. Both are estimated locally, at a reduced
scale:

- **background**: the mean colour of the clear pixels (probability under
  :data:`CLEAR`) in a ring up to :data:`RING` of the person's height outside
  the matte, averaged with a Gaussian window :data:`WINDOW` of the height wide
  (a normalised convolution), so the floor near the feet is compared with the
  floor, the wall with the wall;
- **person**: the same over the matte's pixels that do *not* look like that
  background.

A pixel inside the matte is a pocket where it lies within :data:`NEAR` (Lab
units) of the local background, :data:`RATIO` times closer to it than to
the local person colour, and between parts of the person that do not look
like the background: such a pixel within :data:`GAP` of the height on its
left and on its right, in its row. So a gap between the legs or between an
arm and the body is cut, while a shoe the colour of the floor, at the end of
a leg with nothing of the person beside it, is not. Dark trousers against a dark floor are close to the
floor but just as close to the trousers around them, so they stay. Pocket
pixels take the probability to zero, softly: the cut is made on the reduced
grid and enlarged bilinearly.
"""

from __future__ import annotations

import cv2
import numpy as np

LEVEL = 0.5  # probability above which a pixel is inside the matte
CLEAR = 0.05  # probability under which a pixel outside it is background
RING = 0.12  # the background's ring reaches this share of the person's height beyond the matte
WINDOW = 0.08  # Gaussian sigma of the local colour means, as a share of the person's height
NEAR = 14.0  # Lab distance under which a pixel has the local background's colour
RATIO = 2.0  # ... and it is a pocket only where it is this many times closer to it than to the person
GAP = 0.2  # ... and where the rest of the person lies within this share of the height on both sides
SUPPORT = 0.003  # a local mean needs at least this weight of pixels behind it (else no cut there)
ANALYSIS_SIDE = 160  # the colours are compared on a grid about this many pixels on its longer side
MIN_HEIGHT = 24  # people shorter than this (source pixels) are left as they are


def _mean(values: np.ndarray, weight: np.ndarray, sigma: float) -> tuple[np.ndarray, np.ndarray]:
    """The Gaussian-weighted local mean of ``values`` (h, w, 3) over ``weight`` (h, w), and the weight
    behind each mean (the blurred weight)."""
    k = (0, 0)
    wsum = cv2.GaussianBlur(weight, k, sigma, borderType=cv2.BORDER_REPLICATE)
    vsum = cv2.GaussianBlur(values * weight[..., None], k, sigma, borderType=cv2.BORDER_REPLICATE)
    return vsum / np.maximum(wsum, 1e-6)[..., None], wsum


def flanked(person: np.ndarray, reach: int) -> np.ndarray:
    """The pixels (bool) with a ``person`` pixel within ``reach`` to their left and one within ``reach``
    to their right, in their own row (a pixel of the person is flanked by itself)."""
    line = np.ones((1, reach + 1), np.uint8)
    p = person.astype(np.uint8)
    from_left = cv2.dilate(p, line, anchor=(reach, 0), borderType=cv2.BORDER_CONSTANT, borderValue=0)
    from_right = cv2.dilate(p, line, anchor=(0, 0), borderType=cv2.BORDER_CONSTANT, borderValue=0)
    return (from_left & from_right).astype(bool)


def pocket_grid(lab: np.ndarray, prob: np.ndarray, height: float) -> np.ndarray:
    """The pocket pixels (bool) of a grid: ``lab`` (h, w, 3) float32 Lab colours, ``prob`` (h, w)
    float32 the matte's probability, ``height`` the person's height in grid pixels."""
    inside = prob > LEVEL
    ring_r = max(1, int(round(RING * height)))
    near_matte = cv2.dilate(inside.view(np.uint8), cv2.getStructuringElement(
        cv2.MORPH_ELLIPSE, (2 * ring_r + 1, 2 * ring_r + 1))).astype(bool)
    clear = (prob < CLEAR) & near_matte
    sigma = max(1.0, WINDOW * height)
    bg, bg_w = _mean(lab, clear.astype(np.float32), sigma)
    d_bg = np.linalg.norm(lab - bg, axis=-1)
    bg_like = inside & (d_bg < NEAR) & (bg_w > SUPPORT)
    person = (inside & ~bg_like).astype(np.float32)
    fg, fg_w = _mean(lab, person, sigma)
    d_fg = np.linalg.norm(lab - fg, axis=-1)
    reach = max(1, int(round(GAP * height)))
    between = flanked(person, reach)
    # where no person pixel is near, the person's colour is unknown: nothing is cut
    return bg_like & between & (fg_w > SUPPORT) & (RATIO * d_bg < d_fg)


def grid_size(shape: tuple[int, int]) -> tuple[int, tuple[int, int]]:
    """The reduction ``f`` and the grid's (width, height) for a probability of ``shape`` (h, w)."""
    h, w = shape
    f = max(1, int(np.ceil(max(h, w) / ANALYSIS_SIDE)))
    return f, (max(1, w // f), max(1, h // f))


def grid_colours(image: np.ndarray) -> np.ndarray:
    """The Lab colours (float32) of the BGR ``image`` on the grid :func:`cut_pockets` compares them
    on: what it would make of the image itself, made beforehand (on another thread, say)."""
    _, size = grid_size(image.shape[:2])
    small_i = cv2.resize(np.ascontiguousarray(image[..., :3]), size, interpolation=cv2.INTER_AREA)
    return cv2.cvtColor(small_i.astype(np.float32) * np.float32(1 / 255), cv2.COLOR_BGR2Lab)


def cut_pockets(image: np.ndarray, prob: np.ndarray, lab: np.ndarray | None = None) -> np.ndarray:
    """``prob`` (h, w) float32 over the BGR ``image`` (h, w, 3) with its background pockets taken to
    zero: a new array, or ``prob`` itself where there is no person or no pocket. ``lab``: the
    image's :func:`grid_colours`, where already made."""
    h, w = prob.shape
    f, size = grid_size((h, w))
    small_p = cv2.resize(prob, size, interpolation=cv2.INTER_AREA)
    rows = np.flatnonzero((small_p > LEVEL).any(axis=1))
    if rows.size == 0 or (rows[-1] - rows[0] + 1) * f < MIN_HEIGHT:
        return prob
    if lab is None:
        lab = grid_colours(image)
    elif lab.shape[:2] != small_p.shape:
        raise ValueError(f"cut_pockets: colours on a {lab.shape[1]}x{lab.shape[0]} grid for a "
                         f"{size[0]}x{size[1]} one")
    pocket = pocket_grid(lab, small_p, float(rows[-1] - rows[0] + 1))
    if not pocket.any():
        return prob
    keep = cv2.resize(1.0 - pocket.astype(np.float32), (w, h), interpolation=cv2.INTER_LINEAR)
    return prob * keep
