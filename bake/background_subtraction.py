"""Background subtraction: the person is where the frame differs from the empty scene.

The empty scene is a clean plate given with the footage (:class:`PlateScorer`),
the temporal median of the footage itself, where the actor leaves every part
of the frame (:class:`MedianScorer`, with the check that refuses a median
that holds the actor), or one of OpenCV's adaptive models learned frame by
frame (:class:`SubtractorScorer`). Against a plate the soft edge is refined
and the plate's colour removed from it (:func:`refine_edge_alpha`,
:func:`drop_plate_pockets`, :func:`decontaminate`).
"""

from __future__ import annotations

import cv2
import numpy as np

from ..errors import BakeError
from .footage import Footage
from .matte import BRIDGE_FRACTION, Scorer, SegmentSettings, clean_mask, ellipse, smoothstep_lut

EDGE_FRACTION = 0.015  # soft-edge zone refined against a plate, as a fraction of the crop height


def color_difference(frame: np.ndarray, plate_blurred: np.ndarray) -> np.ndarray:
    """Per-pixel colour difference of a frame and a plate: the largest channel difference, uint8.

    A light blur of the difference keeps sensor and compression noise from
    reading as motion.
    """
    return cv2.GaussianBlur(channel_difference(frame, plate_blurred), (3, 3), 0)


def channel_difference(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The largest per-channel absolute difference of two BGR images, uint8."""
    d = cv2.absdiff(np.ascontiguousarray(a[..., :3]), np.ascontiguousarray(b[..., :3]))
    c0, c1, c2 = cv2.split(d)
    return cv2.max(cv2.max(c0, c1), c2)


def blur_plate(plate: np.ndarray) -> np.ndarray:
    """The plate as :func:`color_difference` wants it (contiguous BGR)."""
    return np.ascontiguousarray(plate[..., :3])


class PlateScorer(Scorer):
    """Background subtraction against a clean plate (``--background IMG``)."""

    name = "plate"

    def __init__(self, plate: np.ndarray, lo: float = 14.0, hi: float = 32.0):
        self.plate = plate
        self.lo, self.hi = lo, hi
        self._blurred = blur_plate(plate)
        self._lut = smoothstep_lut(lo, hi)
        self.description = f"background plate, colour difference {lo:g}..{hi:g}"

    def score(self, frame):
        if frame.shape[:2] != self.plate.shape[:2]:
            raise BakeError(
                f"the background image is {self.plate.shape[1]}x{self.plate.shape[0]} but the "
                f"footage frames are {frame.shape[1]}x{frame.shape[0]}: give a plate of the same size "
                "(and the same --roi)"
            )
        return cv2.LUT(color_difference(frame, self._blurred), self._lut)

    def finish_frame(self, frame, alpha, origin):
        x, y = origin
        h, w = alpha.shape
        plate = self.plate[y : y + h, x : x + w]
        # Motion blur and compression smear the edge over more pixels in a taller person.
        diff = channel_difference(frame, plate).astype(np.float32)
        alpha = refine_edge_alpha(diff, alpha, width=max(3, round(EDGE_FRACTION * h)),
                                  lo=self.lo, min_contrast=3 * self.hi)
        alpha = drop_plate_pockets(frame[..., :3], diff, alpha, self.lo, self.hi,
                                   reach=max(3, round(BRIDGE_FRACTION * h)))
        return decontaminate(frame[..., :3], alpha, plate), alpha


PLATE_SAMPLES = 60  # frames spread over the clip that the median plate is taken from


def estimate_median_plate(footage: Footage, samples: int = PLATE_SAMPLES,
                          frames: list[np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The temporal median of ``samples`` frames spread over the clip, and those frames
    (``frames``: those already read, ``footage.sample(samples)``)."""
    if frames is None:
        frames = footage.sample(samples)
    if not frames:
        raise BakeError(f"{footage.source} has no frames to estimate a background from")
    stack = np.stack([f[..., :3] for f in frames])
    return upper_median(stack), stack


#: Pixels :func:`upper_median` works on at a time (its counts stay in the CPU's caches).
MEDIAN_BLOCK_PIXELS = 1 << 15


def upper_median(stack: np.ndarray) -> np.ndarray:
    """The upper median of ``stack`` (uint8, (n, ...)) along its first axis: the value of rank
    ``n // 2`` counted from 0 (``np.partition(stack, n // 2, axis=0)[n // 2]``), exactly.

    Found a bit at a time from the top (a radix select): a value's next bit is 1 where fewer
    than ``n // 2 + 1`` samples lie below the value with that bit set. Eight passes of one
    comparison and one count, a block of pixels at a time, several times faster than the
    partial sort (measured in docs/baking.md, "Auto's choice and the plate test").
    """
    if stack.dtype != np.uint8 or stack.ndim < 1 or len(stack) == 0:
        raise ValueError(f"upper_median needs a non-empty uint8 stack, got {stack.dtype} {stack.shape}")
    n = len(stack)
    k = n // 2
    flat = stack.reshape(n, -1)
    out = np.empty(flat.shape[1], np.uint8)
    count = np.uint8 if n < 256 else np.uint16 if n < 65536 else np.uint32
    below_buf = np.empty((n, min(MEDIAN_BLOCK_PIXELS, flat.shape[1])), bool)
    for a in range(0, flat.shape[1], MEDIAN_BLOCK_PIXELS):
        block = flat[:, a : a + MEDIAN_BLOCK_PIXELS]
        below = below_buf[:, : block.shape[1]]
        value = np.zeros(block.shape[1], np.uint8)
        for bit in (128, 64, 32, 16, 8, 4, 2, 1):
            trial = value | np.uint8(bit)
            np.less(block, trial, out=below)
            np.copyto(value, trial, where=np.add.reduce(below.view(np.uint8), axis=0, dtype=count) <= k)
        out[a : a + block.shape[1]] = value
    return out.reshape(stack.shape[1:])


def check_median_plate(plate: np.ndarray, stack: np.ndarray, scorer: "PlateScorer",
                       settings: SegmentSettings) -> None:
    """Refuse a median plate that has the actor in it (see :func:`median_plate_problem`)."""
    reason = median_plate_problem(plate, stack, scorer, settings)
    if reason:
        raise BakeError(
            "cannot estimate a clean background plate from this footage: the actor never leaves "
            f"part of the frame, so the temporal median contains them ({reason}). "
            "Use --segment person (the learned person matte), give a clean plate with --background IMG, "
            "a matte with --segment alpha, or key the colour with --segment chroma/color"
        )


def median_plate_problem(plate: np.ndarray, stack: np.ndarray, scorer: "PlateScorer",
                         settings: SegmentSettings) -> str | None:
    """Why a median plate has the actor in it, or None when it looks clean.

    When the actor never leaves some region, the temporal median keeps them in
    the "background": only the parts that move (arms, fists) differ from it.
    The sign is that the foreground found against the plate is not one person
    of steady size: in most frames it is missing or a fraction of the person's
    full extent (the union of everything that ever moved). A clip whose actor
    crosses the frame gives, frame after frame, a foreground that is a large
    part of its own bounding box.
    """
    h, w = plate.shape[:2]
    areas, boxes = [], []
    for frame in stack:
        matte = clean_mask(scorer.score(frame), settings)
        if matte.bbox is None:
            areas.append(0.0)
            continue
        areas.append(float(np.count_nonzero(matte.mask)))
        boxes.append(matte.bbox)
    areas = np.asarray(areas)
    found = areas > 0
    reason = None
    if found.mean() < 0.5:
        reason = f"a person stands out from it in only {found.mean():.0%} of sampled frames"
    else:
        heights = np.array([b[3] for b in boxes], dtype=float)
        bottoms = np.array([b[1] + b[3] for b in boxes], dtype=float)
        # A whole person has a steady height and keeps their feet on the
        # floor; a blob that is only a moving limb does neither.
        spread = np.percentile(heights, 90) / max(1.0, np.percentile(heights, 10))
        wander = (np.percentile(bottoms, 90) - np.percentile(bottoms, 10)) / max(1.0, np.median(heights))
        if spread > 2.0:
            reason = (
                f"the foreground found against it changes height {spread:.1f}x from frame to frame, "
                "as moving limbs do when the body stays in the plate"
            )
        elif wander > 0.5:
            reason = (
                f"the bottom of the foreground found against it wanders by {wander:.0%} of its height, "
                "as moving limbs do when the body and feet stay in the plate"
            )
        elif np.median(heights) < 0.1 * h:
            reason = "the foreground found against it is too small to be a whole person"
    return reason


def refine_edge_alpha(diff: np.ndarray, alpha: np.ndarray, width: int = 2,
                      lo: float = 14.0, min_contrast: float = 96.0) -> np.ndarray:
    """Alpha at the person's edge from how far each pixel is from the plate.

    ``diff`` is the frame's :func:`channel_difference` from the plate (float32).
    A pixel mixing person and plate in proportion a differs from the plate
    by a times the person's own contrast there; that contrast is taken as the
    largest difference nearby (inside the person). Only pixels within
    ``width`` of the background (outside the matte, or matching the plate to
    within ``lo``) are changed, only where the person stands out from the
    plate by ``min_contrast`` or more (a low contrast leaves the estimate to
    noise: dark trousers on a dark floor keep their matte), and only ever made
    more transparent, so a person with the plate's colour inside stays whole.
    """
    contrast = cv2.dilate(diff, ellipse(width + 1))
    hard_out = (alpha == 0).view(np.uint8)
    near_out = cv2.dilate(hard_out, ellipse(width)).astype(bool)
    outside = (hard_out.astype(bool) | ((diff < lo) & near_out)).view(np.uint8)
    edge = cv2.dilate(outside, ellipse(width)).astype(bool) & (alpha > 0) & (contrast >= min_contrast)
    est = np.clip(diff / np.maximum(contrast, 1.0) * 255.0 + 0.5, 0, 255).astype(np.uint8)
    out = alpha.copy()
    out[edge] = np.minimum(alpha[edge], est[edge])
    return out


def drop_plate_pockets(colour, diff, alpha, lo, hi, reach) -> np.ndarray:
    """Make pockets of plate inside the matte transparent again.

    ``diff`` is the frame's :func:`channel_difference` from the plate (float32).

    Closing the matte (and bridging a band where the person matches the
    plate) also fills pockets of background, such as the wall seen between
    crossing legs. A pixel that matches the plate (difference under ``lo``)
    and is much further from the colour of the confident person pixels
    around it (difference over ``hi``, within ``reach``) than from the plate
    is such a pocket. Where no confident person pixel is near, it is kept.
    """
    c = np.ascontiguousarray(colour).astype(np.float32)
    sure = ((diff > hi) & (alpha > 0)).astype(np.float32)
    k = (2 * reach + 1, 2 * reach + 1)
    den = cv2.boxFilter(sure, -1, k, normalize=True)
    num = cv2.boxFilter(c * sure[..., None], -1, k, normalize=True)
    local = num / np.maximum(den, 1e-6)[..., None]
    to_person = np.abs(c - local).max(axis=2)
    pocket = (alpha > 0) & (diff < lo) & (den > 0.05) & (to_person > diff + 2 * hi)
    out = alpha.copy()
    out[pocket] = 0
    return out


EDGE_ALPHA = (13, 254)  # the soft edge in 8-bit alpha: 0.05 < a < 0.999, where decontaminate works


def edge_pixels(alpha: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(rows, columns) of the soft edge: the pixels whose alpha is strictly between 5 % and 99.9 %."""
    lo, hi = EDGE_ALPHA
    # OpenCV's range test and point list, in the row-major order np.nonzero gives, at a sixth
    # of the time of two comparisons, their "and" and np.nonzero on a large crop
    points = cv2.findNonZero(cv2.inRange(alpha, lo, hi))
    if points is None:
        empty = np.empty(0, np.intp)
        return empty, empty.copy()
    points = points.reshape(-1, 2)
    return points[:, 1].astype(np.intp), points[:, 0].astype(np.intp)


def unmix(colour: np.ndarray, alpha: np.ndarray, background: np.ndarray) -> np.ndarray:
    """F = (C - (1 - a) B) / a for a list of edge pixels: colours (n, 3), alphas (n,) uint8,
    backgrounds (n, 3); clipped to 0..255."""
    a = alpha.astype(np.float32)[:, None] * np.float32(1 / 255)
    f = (colour.astype(np.float32) - (1.0 - a) * background.astype(np.float32)) / np.maximum(a, 0.05)
    return np.clip(f + 0.5, 0, 255).astype(np.uint8)


def decontaminate(colour: np.ndarray, alpha: np.ndarray, plate: np.ndarray | None = None) -> np.ndarray:
    """Remove the background's share from the soft edge: F = (C - (1 - a) B) / a.

    A pixel at the person's edge mixes their colour with the background's (B:
    the ``plate``, or with none the :func:`local_background`); stored as it
    is, the background shows as a light or dark rim wherever the sprite is
    composited over something else. Only the edge (:func:`edge_pixels`) is
    worked on: pixels under 5 % alpha keep their colour (the division would
    only amplify noise), and so do opaque ones. The reference over the whole
    crop is ``tests/reference_matting.py``.
    """
    out = np.array(colour, np.uint8)
    rows, cols = edge_pixels(alpha)
    if rows.size:
        behind = plate[rows, cols] if plate is not None else local_background(out, alpha, rows, cols)
        out[rows, cols] = unmix(out[rows, cols], alpha[rows, cols], behind)
    return out


def local_background(colour: np.ndarray, alpha: np.ndarray, rows: np.ndarray, cols: np.ndarray,
                     radius: int = 6) -> np.ndarray:
    """The background's colour behind each of the pixels (rows, cols), guessed from the
    transparent pixels near it: (n, 3) float32.

    With no plate, the colour that the soft edge mixes with the person is
    taken as the mean of the fully transparent pixels within ``radius`` (a
    square window, mirrored at the crop's border); where fewer than 2 % of the
    window are transparent, the pixel's own colour, so :func:`unmix` leaves it
    as it is. The window sums are OpenCV's running box sums (whole numbers, in
    32-bit integers) over the crop, read at the edge pixels; the reference over
    the whole crop is ``tests/reference_matting.py``.
    """
    r = radius
    k = 2 * r + 1
    clear = (alpha == 0).view(np.uint8)
    behind = cv2.bitwise_and(colour, colour, mask=clear)

    def window_sums(img):
        return cv2.boxFilter(img, cv2.CV_32S, (k, k), normalize=False, borderType=cv2.BORDER_REFLECT_101)

    n = window_sums(clear)[rows, cols]
    own = colour[rows, cols].astype(np.float32)
    mean = window_sums(behind)[rows, cols].astype(np.float32) / np.maximum(n, 1).astype(np.float32)[:, None]
    return np.where((n > 0.02 * k * k)[:, None], mean, own)


class MedianScorer(PlateScorer):
    """Background subtraction against a plate estimated from the footage itself."""

    name = "median"

    def __init__(self, settings: SegmentSettings, plate: np.ndarray | None = None):
        super().__init__(np.zeros((1, 1, 3), np.uint8) if plate is None else plate)
        self.settings = settings
        self.description = "background plate estimated as the temporal median of the footage"
        self._estimated = plate is not None  # estimated and checked already (by --segment auto)

    def prepare(self, footage):
        if not self._estimated:
            plate, stack = estimate_median_plate(footage)
            self.plate, self._blurred = plate, blur_plate(plate)
            check_median_plate(plate, stack, self, self.settings)
            self._estimated = True


class SubtractorScorer(Scorer):
    """OpenCV's adaptive background models (MOG2 or KNN), warmed up on the whole clip."""

    def __init__(self, kind: str):
        self.name = kind
        self.kind = kind
        self.description = f"OpenCV {kind.upper()} background subtractor"
        self.model = None

    chunkable = False  # the model learns the scene frame by frame: one pass over the whole clip

    def _new(self):
        if self.kind == "mog2":
            model = cv2.createBackgroundSubtractorMOG2(history=500, varThreshold=16, detectShadows=True)
            # Only the dominant colour of a pixel is background: a person who
            # covers it for a third of the clip must not become part of it.
            model.setBackgroundRatio(0.6)
            return model
        return cv2.createBackgroundSubtractorKNN(history=500, dist2Threshold=400.0, detectShadows=True)

    def prepare(self, footage):
        self.model = self._new()
        for frame in footage.sample(120):
            self.model.apply(frame[..., :3], learningRate=-1)

    def score(self, frame):
        fg = self.model.apply(frame[..., :3], learningRate=0.002)
        return (fg == 255).astype(np.float32)  # 127 marks shadows: background
