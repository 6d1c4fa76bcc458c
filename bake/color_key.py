"""Keying by colour: a green or blue screen, or a suit of one colour.

:class:`ChromaScorer` keys a green or blue screen (which one is found from
the frame border by :func:`detect_screen`) and removes its spill;
:class:`ColorScorer` is the paper's colour tracking: the person is what lies
in an HSV range, a preset of :data:`COLOR_PRESETS` or one given.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..errors import BakeError
from .matte import PixelScore, Scorer, smoothstep_lut

# Named colour ranges for `--segment color` in OpenCV HSV (H 0..180, S and V 0..255).
COLOR_PRESETS = {
    "purple": ((120, 40, 30), (165, 255, 255)),
    "red": ((0, 80, 40), (10, 255, 255)),
    "green": ((40, 60, 40), (85, 255, 255)),
    "blue": ((95, 80, 40), (125, 255, 255)),
    "yellow": ((20, 80, 60), (35, 255, 255)),
}


SCREEN_SAMPLES = 8  # frames spread over the clip whose border tells a green or blue screen


class ChromaScorer(Scorer):
    """Green- or blue-screen keying with spill suppression."""

    name = "chroma"

    def __init__(self, screen: str = "auto", lo: float = 10.0, hi: float = 36.0):
        self.screen = screen
        self._lut = smoothstep_lut(lo, hi, invert=True)
        self.description = f"chroma key ({screen} screen)"

    def prepare(self, footage):
        if self.screen == "auto":
            self.screen = detect_screen(footage.sample(SCREEN_SAMPLES)) or "green"
        self.description = f"chroma key ({self.screen} screen)"

    def score(self, frame):
        return self._key(*cv2.split(frame[..., :3]))

    def _key(self, b, g, r):
        """The score from the colour planes."""
        key, other = (g, cv2.max(r, b)) if self.screen == "green" else (b, cv2.max(r, g))
        screenness = cv2.subtract(key, other)  # how much greener (bluer), saturating at 0
        return cv2.LUT(screenness, self._lut)

    def scores(self, frames):
        # The key is a function of each pixel alone: worked out only where the clean-up reads it.
        for frame in frames:
            yield frame, PixelScore(frame, self.score, self._key)

    def finish_frame(self, frame, alpha, origin):
        # spill: no pixel greener (bluer) than the larger of its other two channels
        b, g, r = cv2.split(frame[..., :3])
        if self.screen == "green":
            g = cv2.min(g, cv2.max(r, b))
        else:
            b = cv2.min(b, cv2.max(r, g))
        return cv2.merge((b, g, r)), alpha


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
