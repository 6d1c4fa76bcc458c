"""People extraction (paper section 2.1): footage frame -> the person's matte.

Each mode turns a frame into a soft foreground score in [0, 1]. A common
clean-up then thresholds it to a binary mask, removes specks and holes with
morphology, keeps the person (the largest component, or the one nearest the
person of the previous frame) and returns a soft alpha for compositing: the
score inside the kept region, feathered at its edge.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import cv2
import numpy as np

from ..errors import BakeError
from .footage import Footage
from .matte_check import iou, sample_indices
from .person_matte import (OTHERS_WARN, Model, PersonFinder, PersonMatter, PersonStats, parse_person,
                           smooth_boxes)
from .stages import run_ahead

MODES = ("auto", "person", "plate", "median", "mog2", "knn", "chroma", "color", "alpha")

# Named colour ranges for `--segment color` in OpenCV HSV (H 0..180, S and V 0..255).
COLOR_PRESETS = {
    "purple": ((120, 40, 30), (165, 255, 255)),
    "red": ((0, 80, 40), (10, 255, 255)),
    "green": ((40, 60, 40), (85, 255, 255)),
    "blue": ((95, 80, 40), (125, 255, 255)),
    "yellow": ((20, 80, 60), (35, 255, 255)),
}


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
EDGE_FRACTION = 0.015  # soft-edge zone refined against a plate, as a fraction of the crop height
BRIDGE_FRACTION = 0.06  # horizontal gaps up to this fraction of the person's height are filled
PART_REACH = 0.08  # components this close to the body (fraction of its height) are part of the person


def _ellipse(radius: int) -> np.ndarray:
    d = 2 * radius + 1
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (d, d))


def _smoothstep(x: np.ndarray, lo: float, hi: float) -> np.ndarray:
    t = np.clip((x - lo) / (hi - lo), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def smoothstep_lut(lo: float, hi: float, invert: bool = False) -> np.ndarray:
    """A 256-entry float32 table of smoothstep(v, lo, hi) for v = 0..255 (``cv2.LUT``)."""
    t = _smoothstep(np.arange(256, dtype=np.float32), lo, hi).astype(np.float32)
    return 1.0 - t if invert else t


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


class Scorer:
    """Base class: ``score(frame)`` gives the foreground score in [0, 1]."""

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


def estimate_median_plate(footage: Footage, samples: int = 60) -> tuple[np.ndarray, np.ndarray]:
    """The temporal median of ``samples`` frames spread over the clip, and those frames."""
    frames = footage.sample(samples)
    if not frames:
        raise BakeError(f"{footage.source} has no frames to estimate a background from")
    stack = np.stack([f[..., :3] for f in frames])
    k = len(stack) // 2  # the (upper) median, by partial sort, in uint8
    return np.partition(stack, k, axis=0)[k], stack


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
    contrast = cv2.dilate(diff, _ellipse(width + 1))
    hard_out = (alpha == 0).view(np.uint8)
    near_out = cv2.dilate(hard_out, _ellipse(width)).astype(bool)
    outside = (hard_out.astype(bool) | ((diff < lo) & near_out)).view(np.uint8)
    edge = cv2.dilate(outside, _ellipse(width)).astype(bool) & (alpha > 0) & (contrast >= min_contrast)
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


def decontaminate(colour: np.ndarray, alpha: np.ndarray, plate: np.ndarray) -> np.ndarray:
    """Remove the background's share from the soft edge: F = (C - (1 - a) B) / a.

    A pixel at the person's edge mixes their colour with the plate's; stored
    as it is, the plate shows as a light or dark rim wherever the sprite is
    composited over something else. Pixels under 5 % alpha keep their colour
    (the division would only amplify noise); the result is clipped to 0..255.
    """
    a = alpha.astype(np.float32)[..., None] * np.float32(1 / 255)
    c = colour.astype(np.float32)
    b = plate.astype(np.float32)
    edge = (a > 0.05) & (a < 0.999)
    f = np.where(edge, (c - (1.0 - a) * b) / np.maximum(a, 0.05), c)
    return np.clip(f + 0.5, 0, 255).astype(np.uint8)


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


class PersonScorer(Scorer):
    """The learned person matte (:mod:`.person_matte`): no plate, no screen needed."""

    name = "person"
    description = ("learned person matte (MediaPipe selfie segmentation on the frame, then on a crop "
                   "around the person; guided-filter edge at source resolution)")

    def __init__(self, person: str | None = None, refine: str = "guided", steady: bool = True):
        self.choose = parse_person(person)
        self.refine, self.steady = refine, steady
        self.finder: PersonFinder | None = None
        self.matter: PersonMatter | None = None

    def prepare(self, footage=None):
        """Load the two networks (one per stage): a missing or corrupt model fails here, before any work."""
        self.finder = PersonFinder(Model(), self.choose)
        self.matter = PersonMatter(Model(), refine=self.refine, steady=self.steady)

    def for_chunk(self):
        """A fresh scorer of the same choice: each chunk loads its own networks and tracks on its own.
        With others in view, a chunk takes the person its choice picks at the chunk's first frame."""
        twin = copy.copy(self)
        twin.finder = twin.matter = None
        return twin

    def start(self, footage):
        if self.finder is None:
            self.prepare()

    def stats(self):
        return self.finder.stats if self.finder is not None else None

    def score(self, frame):
        """One frame on its own (no look-ahead: its box is not smoothed over later frames)."""
        if self.finder is None:
            self.prepare()
        return self.matter(self.finder(frame)).full()

    def stream(self, frames):
        if self.finder is None:
            self.prepare()
        found = smooth_boxes(run_ahead(frames, self.finder, depth=4, name="peopletex-find"))
        for matte in run_ahead(found, self.matter, depth=4, name="peopletex-matte"):
            yield matte.frame, matte.full()

    def notes(self, stats=()):
        stats = [s for s in stats if s is not None]
        if not stats:
            return []
        st = PersonStats(frames=sum(s.frames for s in stats), found=sum(s.found for s in stats),
                         with_others=sum(s.with_others for s in stats),
                         most_others=max(s.most_others for s in stats))
        if st.with_others < max(2, OTHERS_WARN * st.frames):
            return []  # a frame or two: the find pass mistaking something for a person
        more = "another person was" if st.most_others == 1 else f"up to {st.most_others} other people were"
        return [f"{more} in view in {st.with_others} of {st.frames} frames; the largest at the start was "
                "baked and tracked (choose another with --person left/right/centre/x,y or --roi)"]

    def finish_frame(self, frame, alpha, origin):
        colour = frame[..., :3]
        return decontaminate(colour, alpha, local_background(colour, alpha)), alpha


def local_background(colour: np.ndarray, alpha: np.ndarray, radius: int = 6) -> np.ndarray:
    """The background's colour behind each pixel, guessed from the transparent pixels near it.

    With no plate, the colour that the soft edge mixes with the person is
    taken as the mean of the fully transparent pixels within ``radius``;
    where there are none, the pixel's own colour (so :func:`decontaminate`
    leaves it unchanged).
    """
    bg = (alpha == 0).astype(np.float32)
    k = (2 * radius + 1, 2 * radius + 1)
    weight = cv2.boxFilter(bg, -1, k, normalize=True)
    c = colour.astype(np.float32)
    mean = cv2.boxFilter(c * bg[..., None], -1, k, normalize=True) / np.maximum(weight, 1e-6)[..., None]
    return np.where((weight > 0.02)[..., None], mean, c)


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


class ChromaScorer(Scorer):
    """Green- or blue-screen keying with spill suppression."""

    name = "chroma"

    def __init__(self, screen: str = "auto", lo: float = 10.0, hi: float = 36.0):
        self.screen = screen
        self._lut = smoothstep_lut(lo, hi, invert=True)
        self.description = f"chroma key ({screen} screen)"

    def prepare(self, footage):
        if self.screen == "auto":
            self.screen = detect_screen(footage.sample(8)) or "green"
        self.description = f"chroma key ({self.screen} screen)"

    def score(self, frame):
        b, g, r = cv2.split(frame[..., :3])
        key, other = (g, cv2.max(r, b)) if self.screen == "green" else (b, cv2.max(r, g))
        screenness = cv2.subtract(key, other)  # how much greener (bluer), saturating at 0
        return cv2.LUT(screenness, self._lut)

    def finish_frame(self, frame, alpha, origin):
        out = frame[..., :3].copy()
        c = 1 if self.screen == "green" else 0
        o1, o2 = (2, 0) if self.screen == "green" else (2, 1)
        limit = np.maximum(out[..., o1], out[..., o2])
        np.minimum(out[..., c], limit, out=out[..., c])  # spill: no pixel greener than its other channels
        return out, alpha


def detect_screen(frames: list[np.ndarray]) -> str | None:
    """'green' or 'blue' when the frame border is mostly that screen colour, else None."""
    if not frames:
        return None
    border = []
    for f in frames:
        f = f[..., :3].astype(np.int16)
        border.append(np.concatenate([f[0], f[-1], f[:, 0], f[:, -1]]))
    px = np.concatenate(border)
    b, g, r = px[:, 0], px[:, 1], px[:, 2]
    if np.mean(g - np.maximum(r, b) > 30) > 0.7:
        return "green"
    if np.mean(b - np.maximum(r, g) > 30) > 0.7:
        return "blue"
    return None


class ColorScorer(Scorer):
    """Colour tracking: the person is what lies in an HSV range (e.g. a coloured suit)."""

    name = "color"

    def __init__(self, spec: str = "purple"):
        self.lo, self.hi = parse_color_range(spec)
        self._lo, self._hi = np.array(self.lo, np.uint8), np.array(self.hi, np.uint8)
        self.description = f"colour tracking, HSV {self.lo}..{self.hi}"

    def score(self, frame):
        hsv = cv2.cvtColor(np.ascontiguousarray(frame[..., :3]), cv2.COLOR_BGR2HSV)
        inside = cv2.inRange(hsv, self._lo, self._hi)
        return cv2.GaussianBlur(inside, (3, 3), 0).astype(np.float32) * np.float32(1 / 255)


def parse_color_range(spec: str) -> tuple[tuple[int, int, int], tuple[int, int, int]]:
    """A preset name, or 'h,s,v:h,s,v' in OpenCV HSV (H 0..180)."""
    if spec in COLOR_PRESETS:
        return COLOR_PRESETS[spec]
    try:
        lo_s, hi_s = spec.split(":")
        lo = tuple(int(v) for v in lo_s.split(","))
        hi = tuple(int(v) for v in hi_s.split(","))
        if len(lo) != 3 or len(hi) != 3:
            raise ValueError
        for v, top in zip(lo + hi, (180, 255, 255) * 2):
            if not 0 <= v <= top:
                raise ValueError
    except ValueError:
        raise BakeError(
            f"--color {spec!r} is neither a preset ({', '.join(COLOR_PRESETS)}) nor "
            "'h,s,v:h,s,v' in OpenCV HSV (H 0..180, S and V 0..255)"
        ) from None
    return lo, hi


class AlphaScorer(Scorer):
    """The input carries its own matte: RGBA frames, or a separate matte clip."""

    name = "alpha"
    description = "matte supplied with the footage"

    def __init__(self, matte: Footage | None = None):
        self.matte = matte
        self._matte_iter = None

    def prepare(self, footage):
        if self.matte is None and not footage.has_alpha:
            raise BakeError(
                f"--segment alpha needs a matte: {footage.source} has no alpha channel; "
                "give RGBA PNGs or --matte PATH (a mask video or images)"
            )
        self._first = footage.start  # the clip's first frame: chunks find their matte frames from it
        if self.matte is not None:
            if len(self.matte) < len(footage):
                raise BakeError(
                    f"the matte has {len(self.matte)} frames but the footage range has {len(footage)}"
                )
            self._matte_iter = iter(self.matte)

    def for_chunk(self):
        twin = copy.copy(self)
        twin._matte_iter = None
        return twin

    def start(self, footage):
        if self.matte is not None:  # the matte's frames of the chunk: frame k of the footage is frame k of it
            a = footage.start - self._first
            self._matte_iter = iter(self.matte.window(a, a + len(footage)))

    def score(self, frame):
        if self._matte_iter is not None:
            m = next(self._matte_iter)
            m = m[..., 3] if m.ndim == 3 and m.shape[2] == 4 else (m if m.ndim == 2 else m[..., 1])
            if m.shape[:2] != frame.shape[:2]:
                raise BakeError("the matte frames are not the same size as the footage frames")
            return m.astype(np.float32) / 255.0
        return frame[..., 3].astype(np.float32) / 255.0


def clean_mask(score: np.ndarray, settings: SegmentSettings,
               previous: tuple[float, float] | None = None) -> Matte:
    """Threshold, clean and keep the person (paper section 2.1).

    Parameters
    ----------
    score : ndarray (H, W) float32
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
    binary = (score > settings.threshold).view(np.uint8)
    open_px, close_px = settings.radii(h, w)
    # Components are found on every f-th pixel of a large frame, cleaned by
    # morphology at that scale; the person's outline is then refined at full
    # resolution inside its region only.
    f = max(1, max(h, w) // ANALYSIS_SIDE)
    small = np.ascontiguousarray(binary[::f, ::f]) if f > 1 else binary
    so, sc = max(0, round(open_px / f)), max(0, round(close_px / f))
    if so:
        small = cv2.morphologyEx(small, cv2.MORPH_OPEN, _ellipse(so))
    if sc:
        small = cv2.morphologyEx(small, cv2.MORPH_CLOSE, _ellipse(sc))
    n, labels, stats, centroids = cv2.connectedComponentsWithStats(small, connectivity=8)
    min_area = settings.min_area * h * w / (f * f)
    areas = stats[:, cv2.CC_STAT_AREA]
    candidates = [i for i in range(1, n) if areas[i] >= min_area]
    if not candidates:
        return Matte((h, w), None)
    if previous is not None and len(candidates) > 1:
        largest = max(areas[i] for i in candidates)
        big = [i for i in candidates if areas[i] >= 0.3 * largest]
        prev = np.asarray(previous) / f
        keep = min(big, key=lambda i: np.hypot(*(centroids[i] - prev)))
    else:
        keep = max(candidates, key=lambda i: areas[i])
    def box(i):
        x, y, bw, bh = stats[i, :4]
        return x, y, x + bw, y + bh

    kx0, ky0, kx1, ky1 = box(keep)
    # Parts within a small fraction of the body's height belong to it (lower
    # legs cut off by a band where the trousers match the skirting board).
    reach = max(3 / f, close_px * 2 / f, PART_REACH * (ky1 - ky0))
    kept = [keep]
    for i in candidates:
        if i == keep:
            continue
        x0, y0, x1, y1 = box(i)
        if x0 <= kx1 + reach and x1 >= kx0 - reach and y0 <= ky1 + reach and y1 >= ky0 - reach:
            kept.append(i)
    boxes = np.array([box(i) for i in kept]) * f
    margin = MARGIN + f
    ox0, oy0 = max(0, boxes[:, 0].min() - margin), max(0, boxes[:, 1].min() - margin)
    ox1, oy1 = min(w, boxes[:, 2].max() + margin), min(h, boxes[:, 3].max() + margin)
    lab = labels[oy0 // f : -(-oy1 // f), ox0 // f : -(-ox1 // f)]
    region = lab == kept[0]
    for i in kept[1:]:
        region |= lab == i
    if f > 1:
        up = np.repeat(np.repeat(region.view(np.uint8), f, axis=0), f, axis=1)
        up = up[oy0 - (oy0 // f) * f :, ox0 - (ox0 // f) * f :][: oy1 - oy0, : ox1 - ox0]
        up = cv2.dilate(np.ascontiguousarray(up), _ellipse(f))
        part = binary[oy0:oy1, ox0:ox1]
        if open_px:
            part = cv2.morphologyEx(part, cv2.MORPH_OPEN, _ellipse(open_px))
        if close_px:
            part = cv2.morphologyEx(part, cv2.MORPH_CLOSE, _ellipse(close_px))
        mask = part.astype(bool) & up.astype(bool)
        if not mask.any():
            return Matte((h, w), None)
    else:
        mask = region
    bx, by, bw, bh = cv2.boundingRect(mask.view(np.uint8))
    bbox = (int(ox0 + bx), int(oy0 + by), int(bw), int(bh))
    # Bridge thin horizontal bands where the person matches the background
    # (dark trousers across a dark skirting board) and the body came apart:
    # a closing with a short vertical line fills them without joining the
    # legs side by side. A body in one piece is left as it is.
    if len(kept) > 1 or cv2.connectedComponents(mask.view(np.uint8))[0] > 2:
        bridge = max(3, int(round(BRIDGE_FRACTION * bh)))
        mask = cv2.morphologyEx(mask.view(np.uint8), cv2.MORPH_CLOSE,
                                cv2.getStructuringElement(cv2.MORPH_RECT, (1, bridge))).astype(bool)
    # Soft alpha: opaque inside the person, the raw score in a thin band at
    # the edge, feathered, and nothing beyond the band.
    sc = np.clip(score[oy0:oy1, ox0:ox1], 0.0, 1.0)
    m8 = mask.view(np.uint8)
    inner = cv2.erode(m8, _ellipse(1)).astype(np.float32)
    band = cv2.dilate(m8, _ellipse(2)).astype(np.float32)
    soft = np.maximum(inner, sc * band)
    if settings.feather_px > 0:
        soft = np.maximum(cv2.GaussianBlur(soft, (0, 0), settings.feather_px), inner) * band
    alpha = np.clip(soft * 255.0 + 0.5, 0, 255).astype(np.uint8)
    return Matte((h, w), bbox, (int(ox0), int(oy0)), mask, alpha)


AUTO_PLATE_IOU = 0.9  # the median plate's matte must overlap the learned one this much (docs/baking.md)
AUTO_CHECK_FRAMES = 12  # sampled frames on which the two are compared


def choose_plate_or_person(footage: Footage, settings: SegmentSettings, person: str | None) -> Scorer:
    """``--segment auto`` with no matte, plate or screen: a median plate where it is clean, else the learned matte.

    The temporal median is the paper's background subtraction and gives edges
    refined against a true plate, but only where the actor leaves every part
    of the frame. It is used when it passes its own check and its matte
    overlaps the learned person matte with IoU of at least
    :data:`AUTO_PLATE_IOU` on sampled frames; otherwise the learned matte is
    used and :attr:`Scorer.chosen` says why.
    """
    plate, stack = estimate_median_plate(footage)
    median = MedianScorer(settings, plate)
    learned = PersonScorer(person)
    problem = median_plate_problem(plate, stack, median, settings)
    if problem is None:
        picks = stack[sorted(sample_indices(len(stack), AUTO_CHECK_FRAMES))]
        ious = []
        probe = PersonScorer(person, steady=False)
        for frame in picks:
            a = clean_mask(median.score(frame), settings)
            b = clean_mask(probe.score(frame), settings)
            if a.bbox is not None or b.bbox is not None:
                ious.append(iou(a.full("mask"), b.full("mask")))
        overlap = float(np.median(ious)) if ious else 0.0
        if overlap >= AUTO_PLATE_IOU:
            median.chosen = (f"auto chose the median plate: its matte overlaps the learned person matte "
                             f"with IoU {overlap:.2f} on {len(ious)} sampled frames")
            return median
        learned.chosen = (f"auto chose the learned person matte: the median plate's matte overlaps it with "
                          f"IoU {overlap:.2f} on {len(ious)} sampled frames, under {AUTO_PLATE_IOU:g}")
        return learned
    learned.chosen = f"auto chose the learned person matte: the median plate is not clean ({problem})"
    return learned


def make_scorer(mode: str, footage: Footage, *, background: np.ndarray | None = None,
                color: str = "purple", matte: Footage | None = None,
                settings: SegmentSettings | None = None, person: str | None = None) -> Scorer:
    """The scorer for ``mode``; ``auto`` picks one from what the input offers."""
    settings = settings or SegmentSettings()
    if mode not in MODES:
        raise BakeError(f"--segment {mode!r} is not a mode; choose one of {', '.join(MODES)}")
    screen = "auto"  # a chroma scorer detects it in prepare() unless auto mode already did
    if mode == "auto":
        if footage.has_alpha or matte is not None:
            mode = "alpha"
        elif background is not None:
            mode = "plate"
        elif (screen := detect_screen(footage.sample(8))):
            mode = "chroma"
        else:
            return choose_plate_or_person(footage, settings, person)
    if mode == "person":
        return PersonScorer(person)
    if mode == "plate":
        if background is None:
            raise BakeError("--segment plate needs --background IMG, an image of the empty scene")
        return PlateScorer(background)
    if mode == "median":
        return MedianScorer(settings)
    if mode in ("mog2", "knn"):
        return SubtractorScorer(mode)
    if mode == "chroma":
        return ChromaScorer(screen)
    if mode == "color":
        return ColorScorer(color)
    return AlphaScorer(matte)
