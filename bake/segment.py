"""People extraction (paper section 2.1): footage frame -> the person's matte.

Each mode turns a frame into a soft foreground score in [0, 1]. A common
clean-up then thresholds it to a binary mask, removes specks and holes with
morphology, keeps the person (the largest component, or the one nearest the
person of the previous frame) and returns a soft alpha for compositing: the
score inside the kept region, feathered at its edge.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..errors import BakeError
from .footage import Footage

MODES = ("auto", "plate", "median", "mog2", "knn", "chroma", "color", "alpha")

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
    open_px: int = 2  # radius of the opening that removes specks
    close_px: int = 4  # radius of the closing that fills small holes
    feather_px: float = 1.0  # softness of the alpha edge


@dataclass
class Matte:
    """One frame's segmentation: binary mask, soft alpha and the person's bbox."""

    mask: np.ndarray  # (H, W) bool
    alpha: np.ndarray  # (H, W) uint8, 0..255
    bbox: tuple[int, int, int, int] | None  # x, y, w, h; None when no person


def _ellipse(radius: int) -> np.ndarray:
    d = 2 * radius + 1
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (d, d))


def _smoothstep(x: np.ndarray, lo: float, hi: float) -> np.ndarray:
    t = np.clip((x - lo) / (hi - lo), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def color_difference(frame: np.ndarray, plate: np.ndarray) -> np.ndarray:
    """Per-pixel colour distance between a frame and a plate, 0..~441 (float32).

    A light blur first keeps sensor and compression noise from reading as motion.
    """
    a = cv2.GaussianBlur(frame[..., :3], (3, 3), 0).astype(np.float32)
    b = cv2.GaussianBlur(plate[..., :3], (3, 3), 0).astype(np.float32)
    d = a - b
    return np.sqrt(np.einsum("...c,...c->...", d, d))


class Scorer:
    """Base class: ``score(frame)`` gives the foreground score in [0, 1]."""

    name = "?"
    description = ""

    def prepare(self, footage: Footage) -> None:
        """Look at the footage before the main pass (estimate a plate, learn a model)."""

    def score(self, frame: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def finish_frame(self, frame: np.ndarray, alpha: np.ndarray) -> np.ndarray:
        """The colour to store for a frame (chroma keying removes spill here)."""
        return frame[..., :3]


class PlateScorer(Scorer):
    """Background subtraction against a clean plate (``--background IMG``)."""

    name = "plate"

    def __init__(self, plate: np.ndarray, lo: float = 18.0, hi: float = 40.0):
        self.plate = plate
        self.lo, self.hi = lo, hi
        self.description = f"background plate, colour distance {lo:g}..{hi:g}"

    def score(self, frame):
        if frame.shape[:2] != self.plate.shape[:2]:
            raise BakeError(
                f"the background image is {self.plate.shape[1]}x{self.plate.shape[0]} but the "
                f"footage frames are {frame.shape[1]}x{frame.shape[0]}: give a plate of the same size "
                "(and the same --roi)"
            )
        return _smoothstep(color_difference(frame, self.plate), self.lo, self.hi)


def estimate_median_plate(footage: Footage, samples: int = 60) -> tuple[np.ndarray, np.ndarray]:
    """The temporal median of ``samples`` frames spread over the clip, and those frames."""
    frames = footage.sample(samples)
    if not frames:
        raise BakeError(f"{footage.source} has no frames to estimate a background from")
    stack = np.stack([f[..., :3] for f in frames])
    return np.median(stack, axis=0).astype(np.uint8), stack


def check_median_plate(plate: np.ndarray, stack: np.ndarray, scorer: "PlateScorer",
                       settings: SegmentSettings) -> None:
    """Refuse a median plate that has the actor in it.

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
        areas.append(float(matte.mask.sum()))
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
    if reason:
        raise BakeError(
            "cannot estimate a clean background plate from this footage: the actor never leaves "
            f"part of the frame, so the temporal median contains them ({reason}). "
            "Give a clean plate with --background IMG, a matte with --segment alpha, "
            "or key the colour with --segment chroma/color"
        )


class MedianScorer(PlateScorer):
    """Background subtraction against a plate estimated from the footage itself."""

    name = "median"

    def __init__(self, settings: SegmentSettings):
        self.settings = settings
        self.plate = None
        self.lo, self.hi = 18.0, 40.0
        self.description = "background plate estimated as the temporal median of the footage"

    def prepare(self, footage):
        plate, stack = estimate_median_plate(footage)
        self.plate = plate
        check_median_plate(plate, stack, self, self.settings)


class SubtractorScorer(Scorer):
    """OpenCV's adaptive background models (MOG2 or KNN), warmed up on the whole clip."""

    def __init__(self, kind: str):
        self.name = kind
        self.kind = kind
        self.description = f"OpenCV {kind.upper()} background subtractor"
        self.model = None

    def _new(self):
        if self.kind == "mog2":
            return cv2.createBackgroundSubtractorMOG2(history=500, varThreshold=16, detectShadows=True)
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

    def __init__(self, screen: str = "auto", lo: float = 0.04, hi: float = 0.14):
        self.screen = screen
        self.lo, self.hi = lo, hi
        self.description = f"chroma key ({screen} screen)"

    def prepare(self, footage):
        if self.screen == "auto":
            self.screen = detect_screen(footage.sample(8)) or "green"
        self.description = f"chroma key ({self.screen} screen)"

    def _channels(self, frame):
        f = frame[..., :3].astype(np.float32) / 255.0
        b, g, r = f[..., 0], f[..., 1], f[..., 2]
        return (g, np.maximum(r, b)) if self.screen == "green" else (b, np.maximum(r, g))

    def score(self, frame):
        key, other = self._channels(frame)
        screenness = key - other  # how much greener (bluer) than the other channels
        return 1.0 - _smoothstep(screenness, self.lo, self.hi)

    def finish_frame(self, frame, alpha):
        out = frame[..., :3].copy()
        c = 1 if self.screen == "green" else 0
        o1, o2 = (2, 0) if self.screen == "green" else (2, 1)
        limit = np.maximum(out[..., o1], out[..., o2])
        np.minimum(out[..., c], limit, out=out[..., c])  # spill: no pixel greener than its other channels
        return out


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
        self.description = f"colour tracking, HSV {self.lo}..{self.hi}"

    def score(self, frame):
        hsv = cv2.cvtColor(frame[..., :3], cv2.COLOR_BGR2HSV)
        inside = cv2.inRange(hsv, np.array(self.lo, np.uint8), np.array(self.hi, np.uint8))
        return cv2.GaussianBlur(inside, (3, 3), 0).astype(np.float32) / 255.0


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
        if self.matte is not None:
            if len(self.matte) < len(footage):
                raise BakeError(
                    f"the matte has {len(self.matte)} frames but the footage range has {len(footage)}"
                )
            self._matte_iter = iter(self.matte)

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
    score : ndarray (H, W) float
        Foreground score in [0, 1].
    settings : SegmentSettings
    previous : (x, y), optional
        The person's centroid in the previous frame: among components of
        person size, the nearest one is kept (tracking) instead of the largest.
    """
    h, w = score.shape
    binary = (score > settings.threshold).astype(np.uint8)
    if settings.open_px:
        binary = cv2.morphologyEx(binary, cv2.MORPH_OPEN, _ellipse(settings.open_px))
    if settings.close_px:
        binary = cv2.morphologyEx(binary, cv2.MORPH_CLOSE, _ellipse(settings.close_px))
    n, labels, stats, centroids = cv2.connectedComponentsWithStats(binary, connectivity=8)
    min_area = settings.min_area * h * w
    candidates = [i for i in range(1, n) if stats[i, cv2.CC_STAT_AREA] >= min_area]
    if not candidates:
        return Matte(np.zeros((h, w), bool), np.zeros((h, w), np.uint8), None)
    if previous is not None and len(candidates) > 1:
        largest = max(stats[i, cv2.CC_STAT_AREA] for i in candidates)
        big = [i for i in candidates if stats[i, cv2.CC_STAT_AREA] >= 0.3 * largest]
        keep = min(big, key=lambda i: np.hypot(*(centroids[i] - previous)))
    else:
        keep = max(candidates, key=lambda i: stats[i, cv2.CC_STAT_AREA])
    # Parts of the person that the threshold split off (a hand, a foot) are
    # kept when they lie close to the main body.
    main = labels == keep
    near = cv2.dilate(main.astype(np.uint8), _ellipse(max(3, settings.close_px * 2))).astype(bool)
    mask = main.copy()
    for i in candidates:
        if i != keep and np.any(near & (labels == i)):
            mask |= labels == i
    ys, xs = np.nonzero(mask)
    bbox = (int(xs.min()), int(ys.min()), int(xs.max() - xs.min() + 1), int(ys.max() - ys.min() + 1))
    # Soft alpha: the raw score where it is confident, feathered at the edge,
    # limited to a thin band around the kept mask so nothing else leaks in.
    band = cv2.dilate(mask.astype(np.uint8), _ellipse(2)).astype(np.float32)
    soft = np.clip(score, 0.0, 1.0) * band
    soft = np.maximum(soft, mask.astype(np.float32) * np.clip(score, 0.5, 1.0))
    if settings.feather_px > 0:
        soft = cv2.GaussianBlur(soft, (0, 0), settings.feather_px) * band
    alpha = np.clip(soft * 255.0 + 0.5, 0, 255).astype(np.uint8)
    return Matte(mask, alpha, bbox)


def make_scorer(mode: str, footage: Footage, *, background: np.ndarray | None = None,
                color: str = "purple", matte: Footage | None = None,
                settings: SegmentSettings | None = None) -> Scorer:
    """The scorer for ``mode``; ``auto`` picks one from what the input offers."""
    settings = settings or SegmentSettings()
    if mode not in MODES:
        raise BakeError(f"--segment {mode!r} is not a mode; choose one of {', '.join(MODES)}")
    if mode == "auto":
        if footage.has_alpha or matte is not None:
            mode = "alpha"
        elif background is not None:
            mode = "plate"
        elif detect_screen(footage.sample(8)):
            mode = "chroma"
        else:
            mode = "median"
    if mode == "plate":
        if background is None:
            raise BakeError("--segment plate needs --background IMG, an image of the empty scene")
        return PlateScorer(background)
    if mode == "median":
        return MedianScorer(settings)
    if mode in ("mog2", "knn"):
        return SubtractorScorer(mode)
    if mode == "chroma":
        return ChromaScorer()
    if mode == "color":
        return ColorScorer(color)
    return AlphaScorer(matte)
