"""The person's matte and the clean-up that makes it from a foreground score (paper section 2.1).

Every segmentation mode is a :class:`Scorer`: it turns a frame into a soft
foreground score in [0, 1]. :func:`clean_mask`, shared by every mode, then
thresholds it to a binary mask, removes specks and holes with morphology,
keeps the person (the largest component, or the one nearest the person of
the previous frame) and returns a :class:`Matte` with a soft alpha for
compositing: the score inside the kept region, feathered at its edge.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import cv2
import numpy as np

from .footage import Footage


@dataclass
class SegmentSettings:
    """Settings of the clean-up shared by every mode (defaults documented in docs/baking.md)."""

    threshold: float = 0.5  # score above which a pixel is the person
    min_area: float = 0.002  # smallest person, as a fraction of the frame area
    open_px: int | None = None  # radius of the opening that removes specks; None: 1 per 240 px
    close_px: int | None = None  # radius of the closing that fills small holes; None: 1 per 120 px

    def radii(self, h: int, w: int) -> tuple[int, int]:
        """Opening and closing radii for an h x w frame (thin limbs survive in small footage)."""
        side = min(h, w)
        o = self.open_px if self.open_px is not None else max(1, round(side / 240))
        c = self.close_px if self.close_px is not None else max(1, round(side / 120))
        return o, c
    feather_px: float = 1.0  # softness of the alpha edge


@dataclass
class Matte:
    """One frame's segmentation, held in a region around the person.

    ``mask`` and ``alpha`` cover the region of interest whose top-left corner
    in the frame is ``origin``; outside it the frame is background. The
    region is the person's bounding box plus a margin wide enough for the
    soft edge and the crop padding.
    """

    shape: tuple[int, int]  # (H, W) of the frame
    bbox: tuple[int, int, int, int] | None  # x, y, w, h; None when no person
    origin: tuple[int, int] = (0, 0)  # (x0, y0) of the region in the frame
    mask: np.ndarray | None = None  # (h, w) bool, region
    alpha: np.ndarray | None = None  # (h, w) uint8 0..255, region

    def full(self, what: str = "alpha") -> np.ndarray:
        """``alpha`` (uint8) or ``mask`` (bool) over the whole frame."""
        dtype = np.uint8 if what == "alpha" else bool
        out = np.zeros(self.shape, dtype)
        if self.bbox is not None:
            part = getattr(self, what)
            x0, y0 = self.origin
            out[y0 : y0 + part.shape[0], x0 : x0 + part.shape[1]] = part
        return out


MARGIN = 8  # pixels around the bbox kept in a Matte (>= crop padding + soft edge)
ANALYSIS_SIDE = 360  # frames larger than this are analysed at a reduced scale
BRIDGE_FRACTION = 0.06  # horizontal gaps up to this fraction of the person's height are filled
PART_REACH = 0.08  # components this close to the body (fraction of its height) are part of the person


def ellipse(radius: int) -> np.ndarray:
    """An elliptical structuring element of ``radius`` (a disc ``2 * radius + 1`` across)."""
    d = 2 * radius + 1
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (d, d))


def _smoothstep(x: np.ndarray, lo: float, hi: float) -> np.ndarray:
    t = np.clip((x - lo) / (hi - lo), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def smoothstep_lut(lo: float, hi: float, invert: bool = False) -> np.ndarray:
    """A 256-entry float32 table of smoothstep(v, lo, hi) for v = 0..255 (``cv2.LUT``)."""
    t = _smoothstep(np.arange(256, dtype=np.float32), lo, hi).astype(np.float32)
    return 1.0 - t if invert else t


class PixelScore:
    """A score that is a function of each pixel alone, worked out only where :func:`clean_mask`
    reads it: every ``f``-th pixel, and the person's region. The same values as
    ``fn(frame)`` there, for a fraction of the pixels.
    """

    def __init__(self, frame: np.ndarray, fn, planes_fn=None):
        self.frame = frame
        self.fn = fn  # image (h, w, c) -> score (h, w) float32, pixel by pixel
        self.planes_fn = planes_fn  # optional: the same score from the first three channels' planes
        self.shape = frame.shape[:2]

    def sampled(self, f: int) -> np.ndarray:
        """The score at every ``f``-th pixel of every ``f``-th row (``score[::f, ::f]``)."""
        h, w = self.shape
        if f > 1 and h % f == 0 and w % f == 0:
            if self.planes_fn is not None and self.frame.ndim == 3 and self.frame.shape[2] >= 3 \
                    and self.frame.flags.c_contiguous:
                # Every f-th row, its pixels taken f at a time as one pixel of f times the channels:
                # the first three channels of each are the sampled pixel's, which OpenCV copies
                # straight into three planes (no image of the sampled pixels to split again).
                c = self.frame.shape[2]
                runs = self.frame.reshape(h, w // f, c * f)[::f]
                planes = [np.empty((h // f, w // f), np.uint8) for _ in range(3)]
                cv2.mixChannels([runs], planes, [0, 0, 1, 1, 2, 2])
                return self.planes_fn(*planes)
            # OpenCV's nearest-neighbour shrink by a whole factor takes exactly those pixels,
            # several times faster than numpy's strided copy of a colour frame
            picked = cv2.resize(self.frame, (w // f, h // f), interpolation=cv2.INTER_NEAREST)
        else:
            picked = np.ascontiguousarray(self.frame[::f, ::f])
        return self.fn(picked)

    def region(self, y0: int, y1: int, x0: int, x1: int) -> np.ndarray:
        """The score of ``frame[y0:y1, x0:x1]`` (copied first: OpenCV is slower on a strided view)."""
        return self.fn(np.ascontiguousarray(self.frame[y0:y1, x0:x1]))


def _sampled(score, f: int) -> np.ndarray:
    return score.sampled(f) if isinstance(score, PixelScore) else score[::f, ::f]


def _region(score, y0: int, y1: int, x0: int, x1: int) -> np.ndarray:
    return score.region(y0, y1, x0, x1) if isinstance(score, PixelScore) else score[y0:y1, x0:x1]


class Scorer:
    """Base class: ``score(frame)`` gives the foreground score in [0, 1].

    The frame pass reads scores through :meth:`scores`, where a scorer whose score is a function of
    each pixel alone hands out :class:`PixelScore`, worked out only where it is read.
    """

    name = "?"
    description = ""
    chosen: str | None = None  # why --segment auto chose this scorer, when it weighed others
    chunkable = True  # a frame's score depends on a short past only: the pass may restart it per chunk

    def prepare(self, footage: Footage) -> None:
        """Look at the footage before the main pass (estimate a plate, learn a model)."""

    def for_chunk(self) -> "Scorer":
        """A copy, prepared, to score one chunk of the clip with (:mod:`.frame_pass`), in this
        process or sent to another: it holds nothing that cannot be pickled."""
        return copy.copy(self)

    def start(self, footage: Footage) -> None:
        """Get ready to score the frames of ``footage`` (a chunk of the clip), in order."""

    def stats(self):
        """What the scorer counted over the frames it scored, for :meth:`notes` (None: nothing)."""
        return None

    def score(self, frame: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def stream(self, frames):
        """``(frame, score)`` for each frame, in order; a scorer may compute ahead on threads."""
        for frame in frames:
            yield frame, self.score(frame)

    def scores(self, frames):
        """As :meth:`stream`, for :func:`clean_mask` alone: a score may be a :class:`PixelScore`."""
        return self.stream(frames)

    def notes(self, stats=()) -> list[str]:
        """Warnings about what the scorer saw over the clip (others in view, say), from the
        :meth:`stats` of every chunk."""
        return []

    def finish_frame(self, frame: np.ndarray, alpha: np.ndarray, origin: tuple[int, int]) -> np.ndarray:
        """The colour to store for a crop of a frame whose top-left is ``origin``.

        Chroma keying removes spill here; background subtraction refines the
        soft edge against the plate and removes the plate's colour from it.
        Returns ``(colour, alpha)``.
        """
        return frame[..., :3], alpha


def grid_components(grid: np.ndarray, open_r: int, close_r: int):
    """``grid`` (uint8 0/1) opened by a disc of ``open_r``, closed by one of ``close_r``, and its
    8-connected components: ``cv2.connectedComponentsWithStats``'s ``(n, labels, stats, centroids)``.

    The work is done on the bounding box of the set pixels, widened by ``2 * close_r + 1`` and
    its corner put on even coordinates, which gives the whole grid's result: the opening cannot
    grow past the set pixels; where the box cuts the grid, OpenCV pads the closing's erosion with
    ones, but a pixel whose disc reaches past the cut also reaches a pixel more than ``close_r``
    from every set pixel, which the dilation left 0; and the labelling scans 2 x 2 blocks aligned
    as in the whole grid, so it numbers the components in the same order. Outside the box the
    labels are 0; the background's own stats (label 0) are the box's.
    """
    x, y, bw, bh = cv2.boundingRect(grid)
    pad = 2 * close_r + 1
    x0, y0 = max(0, x - pad) & ~1, max(0, y - pad) & ~1
    x1, y1 = min(grid.shape[1], x + bw + pad), min(grid.shape[0], y + bh + pad)
    box = grid[y0:y1, x0:x1]
    if open_r:
        box = cv2.morphologyEx(box, cv2.MORPH_OPEN, ellipse(open_r))
    if close_r:
        box = cv2.morphologyEx(box, cv2.MORPH_CLOSE, ellipse(close_r))
    n, box_labels, stats, centroids = cv2.connectedComponentsWithStats(box, connectivity=8)
    labels = np.zeros(grid.shape, np.int32)
    labels[y0:y1, x0:x1] = box_labels
    stats[:, 0] += x0
    stats[:, 1] += y0
    centroids += (x0, y0)
    return n, labels, stats, centroids


@dataclass
class _Grid:
    """The components of the thresholded score on every ``f``-th pixel, cleaned at that scale."""

    f: int
    labels: np.ndarray
    stats: np.ndarray
    centroids: np.ndarray
    candidates: list[int]  # the components of at least person size


def _grid(score, settings: SegmentSettings, open_px: int, close_px: int) -> _Grid:
    """Components are found on every f-th pixel of a large frame, cleaned by morphology at that
    scale; the person's outline is then refined at full resolution inside its region only."""
    h, w = score.shape
    f = max(1, max(h, w) // ANALYSIS_SIDE)
    small = (_sampled(score, f) > settings.threshold).view(np.uint8)
    so, sc = max(0, round(open_px / f)), max(0, round(close_px / f))
    n, labels, stats, centroids = grid_components(small, so, sc)
    min_area = settings.min_area * h * w / (f * f)
    areas = stats[:, cv2.CC_STAT_AREA]
    return _Grid(f, labels, stats, centroids, [i for i in range(1, n) if areas[i] >= min_area])


def _grid_box(grid: _Grid, i: int) -> tuple[int, int, int, int]:
    x, y, bw, bh = grid.stats[i, :4]
    return x, y, x + bw, y + bh


def _person_parts(grid: _Grid, close_px: int, previous: tuple[float, float] | None) -> list[int]:
    """The person's components, the body first: the largest, or with ``previous`` the one of
    person size nearest it; then the parts whose box lies near the body's (lower legs cut off
    by a band where the trousers match the skirting board)."""
    areas = grid.stats[:, cv2.CC_STAT_AREA]
    if previous is not None and len(grid.candidates) > 1:
        largest = max(areas[i] for i in grid.candidates)
        big = [i for i in grid.candidates if areas[i] >= 0.3 * largest]
        prev = np.asarray(previous) / grid.f
        keep = min(big, key=lambda i: np.hypot(*(grid.centroids[i] - prev)))
    else:
        keep = max(grid.candidates, key=lambda i: areas[i])
    kx0, ky0, kx1, ky1 = _grid_box(grid, keep)
    reach = max(3 / grid.f, close_px * 2 / grid.f, PART_REACH * (ky1 - ky0))
    kept = [keep]
    for i in grid.candidates:
        if i == keep:
            continue
        x0, y0, x1, y1 = _grid_box(grid, i)
        if x0 <= kx1 + reach and x1 >= kx0 - reach and y0 <= ky1 + reach and y1 >= ky0 - reach:
            kept.append(i)
    return kept


def _person_region(grid: _Grid, kept: list[int], shape: tuple[int, int]) -> tuple[int, int, int, int]:
    """``(x0, y0, x1, y1)``: the kept parts' box in frame pixels with the margin, inside the frame."""
    f = grid.f
    boxes = np.array([_grid_box(grid, i) for i in kept]) * f
    margin = MARGIN + f
    return (max(0, boxes[:, 0].min() - margin), max(0, boxes[:, 1].min() - margin),
            min(shape[1], boxes[:, 2].max() + margin), min(shape[0], boxes[:, 3].max() + margin))


def _outline(grid: _Grid, kept: list[int], local: np.ndarray, region: tuple[int, int, int, int],
             settings: SegmentSettings, open_px: int, close_px: int) -> np.ndarray:
    """The person's mask (bool) over the region: the kept grid components, refined at full
    resolution by the score's own threshold and morphology where the grid is reduced."""
    f = grid.f
    ox0, oy0, ox1, oy1 = region
    lab = grid.labels[oy0 // f : -(-oy1 // f), ox0 // f : -(-ox1 // f)]
    parts = lab == kept[0]
    for i in kept[1:]:
        parts |= lab == i
    if f == 1:
        return parts
    # each grid pixel repeated f x f (OpenCV's nearest enlargement by a whole factor: the
    # same pixels as np.repeat along both axes, in a fraction of its time)
    rh, rw = parts.shape
    up = cv2.resize(parts.view(np.uint8), (rw * f, rh * f), interpolation=cv2.INTER_NEAREST)
    up = up[oy0 - (oy0 // f) * f :, ox0 - (ox0 // f) * f :][: oy1 - oy0, : ox1 - ox0]
    up = cv2.dilate(up, ellipse(f))
    part = (local > settings.threshold).view(np.uint8)
    if open_px:
        part = cv2.morphologyEx(part, cv2.MORPH_OPEN, ellipse(open_px))
    if close_px:
        part = cv2.morphologyEx(part, cv2.MORPH_CLOSE, ellipse(close_px))
    return part.astype(bool) & up.astype(bool)


def _bridge(mask: np.ndarray, height: int) -> np.ndarray:
    """Thin horizontal bands where the person matches the background (dark trousers across a
    dark skirting board) filled by a closing with a short vertical line, which does not join
    the legs side by side; closed with background beyond the region's edges (OpenCV's own
    border would let the closing's erosion keep what its dilation pushed up to the frame's
    bottom edge)."""
    bridge = max(3, int(round(BRIDGE_FRACTION * height)))
    pad = bridge
    padded = cv2.copyMakeBorder(mask.view(np.uint8), pad, pad, 0, 0, cv2.BORDER_CONSTANT, value=0)
    padded = cv2.morphologyEx(padded, cv2.MORPH_CLOSE, cv2.getStructuringElement(cv2.MORPH_RECT, (1, bridge)))
    return padded[pad:-pad].astype(bool)


def _soft_alpha(local: np.ndarray, mask: np.ndarray, settings: SegmentSettings) -> np.ndarray:
    """Soft alpha (uint8): opaque inside the person, the raw score in a thin band at the edge,
    feathered, and nothing beyond the band."""
    sc = np.clip(local, 0.0, 1.0)
    m8 = mask.view(np.uint8)
    inner = cv2.erode(m8, ellipse(1)).astype(np.float32)
    band = cv2.dilate(m8, ellipse(2)).astype(np.float32)
    soft = np.maximum(inner, sc * band)
    if settings.feather_px > 0:
        soft = np.maximum(cv2.GaussianBlur(soft, (0, 0), settings.feather_px), inner) * band
    soft *= np.float32(255.0)  # in place: soft * 255 + 0.5, at most 255, truncated
    soft += np.float32(0.5)
    return np.minimum(soft, np.float32(255.0), out=soft).astype(np.uint8)


def clean_mask(score: np.ndarray, settings: SegmentSettings,
               previous: tuple[float, float] | None = None) -> Matte:
    """Threshold, clean and keep the person (paper section 2.1).

    Parameters
    ----------
    score : ndarray (H, W) float32, or PixelScore
        Foreground score in [0, 1].
    settings : SegmentSettings
    previous : (x, y), optional
        The person's centroid in the previous frame: among components of
        person size, the nearest one is kept (tracking) instead of the largest.

    Parts of the person that the threshold split off (a hand, a foot) are
    kept when their bounding box lies within a few pixels of the body's.
    Everything after the connected components works in a region around the
    person, so the cost of the soft edge does not grow with the frame.
    """
    h, w = score.shape
    open_px, close_px = settings.radii(h, w)
    grid = _grid(score, settings, open_px, close_px)
    if not grid.candidates:
        return Matte((h, w), None)
    kept = _person_parts(grid, close_px, previous)
    ox0, oy0, ox1, oy1 = region = _person_region(grid, kept, (h, w))
    local = _region(score, oy0, oy1, ox0, ox1)
    mask = _outline(grid, kept, local, region, settings, open_px, close_px)
    if not mask.any():
        return Matte((h, w), None)
    bx, by, bw, bh = cv2.boundingRect(mask.view(np.uint8))
    # a body in one piece is left as it is
    if len(kept) > 1 or cv2.connectedComponents(mask.view(np.uint8))[0] > 2:
        mask = _bridge(mask, bh)
    return Matte((h, w), (int(ox0 + bx), int(oy0 + by), int(bw), int(bh)), (int(ox0), int(oy0)), mask,
                 _soft_alpha(local, mask, settings))
