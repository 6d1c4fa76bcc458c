"""Generated footage: :class:`SampleFootage`, its frames drawn on demand with their truth, and :func:`generate`."""

from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Iterator, Sequence
from typing import Any

import cv2
import numpy as np

from ..errors import PeopletexError
from .actions import ACTION_POSES, ACTIONS, IDLE, WALKS, rest_pose, sidestep, walk
from .backgrounds import BACKGROUNDS, make_background
from .figure import FIGURES, NOT_JOINTS, REACH, Figure, Pose, joint_positions
from .paint import figure_ops, paint
from .script import ScriptItem, Segment, default_script, user_script

DEFAULT_FRAMES = 600

# Where the figure stands in the frame.
_HEIGHT = 0.68  # the standing height S as a fraction of the frame height
_GROUND = 0.93  # the ground line (soles), as a fraction of the frame height


class _FrameView(Sequence):
    """Lazy, read-only sequence of rendered frames or masks."""

    def __init__(self, footage: "SampleFootage", what: str) -> None:
        self._footage, self._what = footage, what

    def __len__(self) -> int:
        return len(self._footage)

    def __getitem__(self, i):  # type: ignore[override]
        get = self._footage.frame if self._what == "frame" else self._footage.mask
        if isinstance(i, slice):
            return [get(k) for k in range(*i.indices(len(self)))]
        return get(i)

    def __iter__(self) -> Iterator[np.ndarray]:
        get = self._footage.frame if self._what == "frame" else self._footage.mask
        for k in range(len(self)):
            yield get(k)


class SampleFootage:
    """Generated footage of a person, rendered on demand, with its ground truth.

    Made by :func:`generate`. Holds only the background, the camera-noise bank and
    the script; frame ``i`` is drawn when asked for, so footage of any length is
    cheap to hold. Immutable and safe to read from several threads.

    Attributes
    ----------
    fps : float
    size : tuple of int
        ``(width, height)`` in pixels, OpenCV's order.
    n_frames : int
    seed : int
    background_name : str
    background : ndarray
        ``(H, W, 3)`` uint8 BGR clean plate: the background without the person and
        without camera noise (read-only).
    script : tuple of ScriptItem
        Every frame's item: the actions and the rests between them.
    segments : list of Segment
        The true action segments ``(action, start, end)``, end exclusive, in order.
    frames, masks : Sequence of ndarray
        Lazy sequences over :meth:`frame` and :meth:`mask`.
    """

    def __init__(self, script: list[ScriptItem], n_frames: int, size: tuple[int, int], fps: float,
                 seed: int, background: str, noise: float, figure: Figure | None = None,
                 height: float = _HEIGHT) -> None:
        self.fps = float(fps)
        self.size = (int(size[0]), int(size[1]))
        self.n_frames = int(n_frames)
        self.seed = int(seed)
        self.background_name = background
        self.noise = float(noise)
        self.script: tuple[ScriptItem, ...] = tuple(script)
        self.segments: list[Segment] = [Segment(it.action, it.start, it.end)
                                        for it in self.script if it.action != IDLE]
        self._starts = [it.start for it in self.script]
        w, h = self.size
        self.ground = _GROUND * h
        self.figure = figure or FIGURES["ada"]
        self.scale = min(height * h, 0.5 * w * (1 - 2 * self._max_drift()) / REACH)
        self._cx0 = 0.5 * w
        rngs = [np.random.default_rng([self.seed, k]) for k in range(3)]
        bg = make_background(background, self.size, rngs[0], self.ground)
        bg.setflags(write=False)
        self.background = bg
        self._noise_bank: list[tuple[np.ndarray, np.ndarray]] = []
        self._noise_at = np.zeros((self.n_frames, 3), np.int64)
        if self.noise > 0:
            pad = max(8, min(w, h) // 6)
            for _ in range(4):
                g = np.clip(np.round(rngs[1].standard_normal((h + pad, w + pad, 3)) * self.noise),
                            -math.ceil(3 * self.noise), math.ceil(3 * self.noise)).astype(np.int16)
                self._noise_bank.append((np.clip(g, 0, 255).astype(np.uint8), np.clip(-g, 0, 255).astype(np.uint8)))
            self._noise_at[:, 0] = rngs[2].integers(0, len(self._noise_bank), self.n_frames)
            self._noise_at[:, 1:] = rngs[2].integers(0, pad + 1, (self.n_frames, 2))
        self.frames = _FrameView(self, "frame")
        self.masks = _FrameView(self, "mask")

    def _max_drift(self) -> float:
        return max((abs(it.x) for it in self.script), default=0.0)

    # -- sequence protocol
    def __len__(self) -> int:
        return self.n_frames

    def __iter__(self) -> Iterator[np.ndarray]:
        for i in range(self.n_frames):
            yield self.frame(i)

    def __getitem__(self, i: int) -> np.ndarray:
        return self.frame(i)

    def __repr__(self) -> str:
        return (f"SampleFootage({self.n_frames} frames, {self.size[0]}x{self.size[1]}, {self.fps:g} fps, "
                f"{self.background_name}, seed {self.seed}, {len(self.segments)} segments)")

    # -- the truth
    def _index(self, i: int) -> int:
        if not isinstance(i, (int, np.integer)) or isinstance(i, bool):
            raise TypeError(f"frame index must be an integer, not {type(i).__name__}")
        i = int(i)
        if i < 0:
            i += self.n_frames
        if not 0 <= i < self.n_frames:
            raise IndexError(f"frame {i} is outside 0..{self.n_frames - 1}")
        return i

    def item_at(self, i: int) -> ScriptItem:
        """The script item that frame ``i`` belongs to."""
        i = self._index(i)
        return self.script[bisect_right(self._starts, i) - 1]

    def action_at(self, i: int) -> str:
        """The action performed at frame ``i`` (:data:`IDLE` in a rest)."""
        return self.item_at(i).action

    def _pose(self, i: int) -> Pose:
        k = bisect_right(self._starts, i) - 1
        item = self.script[k]
        p = rest_pose(i / self.fps)
        w = self.size[0]
        tau = (i - item.start + 0.5) / item.frames
        x0 = self.script[k - 1].x if k > 0 else 0.0  # where a rest or a walk sets out from
        if item.action == IDLE:
            sidestep(p, tau, x0 * w, item.x * w, self.scale)
        elif item.action in WALKS:
            walk(p, tau, x0 * w, item.x * w, self.scale, w)
        else:
            p.x = item.x * w
            ACTION_POSES[item.action](p, tau, item.amplitude)
        return p

    def joints(self, i: int) -> dict[str, tuple[float, float]]:
        """Joint positions of frame ``i`` in pixels: pelvis, neck, head, and per side
        (``_l`` image left, ``_r`` image right) shoulder, elbow, wrist, hand, hip, knee, ankle."""
        j = joint_positions(self._pose(self._index(i)), self.scale, self._cx0, self.ground, self.figure)
        return {k: (float(v[0]), float(v[1])) for k, v in j.items() if k not in NOT_JOINTS}

    def _ops(self, i: int) -> list[tuple]:
        return figure_ops(joint_positions(self._pose(i), self.scale, self._cx0, self.ground, self.figure),
                          self.scale, self.figure)

    def _noisy(self, img: np.ndarray, i: int) -> np.ndarray:
        if not self._noise_bank:
            return img
        k, dy, dx = self._noise_at[i]
        pos, neg = self._noise_bank[k]
        h, w = img.shape[:2]
        cv2.add(img, pos[dy:dy + h, dx:dx + w], dst=img)
        cv2.subtract(img, neg[dy:dy + h, dx:dx + w], dst=img)
        return img

    def render(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """Frame ``i`` and its mask in one go: ``((H, W, 3) uint8 BGR, (H, W) uint8 alpha)``."""
        i = self._index(i)
        ops = self._ops(i)
        frame = self.background.copy()
        paint(frame, ops)
        mask = np.zeros(frame.shape[:2], np.uint8)
        paint(mask, ops, mask=True)
        return self._noisy(frame, i), mask

    def frame(self, i: int) -> np.ndarray:
        """Frame ``i`` as a video read would give it: ``(H, W, 3)`` uint8 BGR, camera noise included."""
        i = self._index(i)
        frame = self.background.copy()
        paint(frame, self._ops(i))
        return self._noisy(frame, i)

    def mask(self, i: int) -> np.ndarray:
        """The person's true alpha in frame ``i``: ``(H, W)`` uint8, 0 background, 255 person,
        antialiased in between. ``frame = background * (1 - a) + person * a + noise``."""
        i = self._index(i)
        mask = np.zeros((self.size[1], self.size[0]), np.uint8)
        paint(mask, self._ops(i), mask=True)
        return mask

    def bbox(self, i: int, threshold: int = 128) -> tuple[int, int, int, int]:
        """Tight box ``(x, y, w, h)`` of the pixels whose alpha is at least ``threshold``."""
        return tuple(int(v) for v in cv2.boundingRect((self.mask(i) >= threshold).astype(np.uint8)))  # type: ignore[return-value]

    def bboxes(self, threshold: int = 128) -> np.ndarray:
        """``(n_frames, 4)`` int32 array of :meth:`bbox` for every frame."""
        return np.array([self.bbox(i, threshold) for i in range(self.n_frames)], np.int32).reshape(-1, 4)

    def truth(self) -> dict[str, Any]:
        """The ground truth as a JSON-ready dict (segments, script, settings)."""
        return {
            "fps": self.fps,
            "size": list(self.size),
            "frames": self.n_frames,
            "seed": self.seed,
            "background": self.background_name,
            "noise": self.noise,
            "actions": list(ACTIONS),
            "segments": [[s.action, s.start, s.end] for s in self.segments],
            "script": [{"action": it.action, "start": it.start, "end": it.end,
                        "amplitude": round(it.amplitude, 4), "x": round(it.x, 4)} for it in self.script],
        }


def _checked(size, fps, background: str, figure: str, height, noise, drift) -> tuple[int, int]:
    """The settings of :func:`generate` checked, in its order; returns ``size`` as ``(w, h)``."""
    try:
        w, h = (int(size[0]), int(size[1]))
    except (TypeError, ValueError, IndexError):
        raise PeopletexError(f"size must be (width, height), not {size!r}") from None
    if not (32 <= w <= 8192 and 32 <= h <= 8192):
        raise PeopletexError(f"size {w}x{h} is outside 32 to 8192 pixels a side")
    if not (isinstance(fps, (int, float)) and math.isfinite(fps) and 1 <= fps <= 1000):
        raise PeopletexError(f"fps must be a number from 1 to 1000, not {fps!r}")
    if background not in BACKGROUNDS:
        raise PeopletexError(f"unknown background {background!r}: use one of {', '.join(BACKGROUNDS)}")
    if figure not in FIGURES:
        raise PeopletexError(f"unknown figure {figure!r}: use one of {', '.join(FIGURES)}")
    if not (isinstance(height, (int, float)) and 0.2 <= height <= 0.8):
        raise PeopletexError(f"height must be 0.2 to 0.8 of the frame height, not {height!r}")
    if not (isinstance(noise, (int, float)) and 0 <= noise <= 50):
        raise PeopletexError(f"noise must be 0 to 50 grey levels, not {noise!r}")
    if not (0 <= drift <= 0.2):
        raise PeopletexError(f"drift must be 0 to 0.2 of the width, not {drift!r}")
    return w, h


def generate(seconds: float | None = None, n_frames: int | None = None, size: tuple[int, int] = (320, 240),
             fps: float = 30.0, seed: int = 0, background: str = "green", script: Sequence[Any] | None = None,
             noise: float = 2.0, drift: float = 0.03, figure: str = "ada",
             height: float = _HEIGHT) -> SampleFootage:
    """Make footage of a figure performing the built-in actions.

    Parameters
    ----------
    seconds : float, optional
        Length in seconds; overrides ``n_frames``.
    n_frames : int, optional
        Length in frames. Default 600, or the script's length when ``script`` is given.
    size : (int, int)
        ``(width, height)`` in pixels, each 32 to 8192.
    fps : float
        Frames per second; the actions last a fixed time (:data:`ACTION_SECONDS`), so
        a lower rate gives fewer frames per action.
    seed : int
        Seeds the script, the backgrounds and the camera noise: the same seed and
        settings give byte-identical frames.
    background : {"green", "plain", "textured"}
        A green screen with uneven lighting, a grey wall with a floor, or a noisy
        textured plate. The clean plate is :attr:`SampleFootage.background`.
    script : sequence, optional
        Entries ``(action, frames[, amplitude[, x]])``, dicts with those keys, or
        :class:`ScriptItem`, played back to back (``x``: position as a fraction of the
        width from the centre; :data:`IDLE` rests walk between positions). Padded with
        rest or cut (the cut segment is clipped) to ``n_frames`` when that is given.
        Default: shuffled rounds of all :data:`ACTIONS`, at least :data:`MIN_REPEATS`
        of each when the footage is long enough (:func:`min_frames`), each
        repetition varied in tempo and amplitude by up to 10 % and in position by
        up to ``drift``, with rests of varying length between.
    noise : float
        Standard deviation of the per-frame camera noise in grey levels (Gaussian,
        clipped at 3 sigma); 0 for none.
    drift : float
        Largest horizontal offset of a repetition from the centre, as a fraction of the width.
    figure : str
        Who performs: a name of :data:`FIGURES` (``"ada"``, or the stockier ``"ben"``).
    height : float
        The figure's standing height as a fraction of the frame height, 0.2 to 0.8
        (less when the frame is too narrow for the widest pose).

    Returns
    -------
    SampleFootage

    Notes
    -----
    The figure's standing height is 68 % of the frame height (less when the frame
    is too narrow for the kick), its soles on a ground line at 93 % of the height.
    """
    w, h = _checked(size, fps, background, figure, height, noise, drift)
    if seconds is not None:
        if not (isinstance(seconds, (int, float)) and seconds > 0):
            raise PeopletexError(f"seconds must be positive, not {seconds!r}")
        n_frames = max(1, int(round(seconds * fps)))
    if n_frames is not None and (not isinstance(n_frames, (int, np.integer)) or n_frames < 1):
        raise PeopletexError(f"n_frames must be a positive integer, not {n_frames!r}")
    if script is None:
        n = DEFAULT_FRAMES if n_frames is None else int(n_frames)
        items = default_script(n, float(fps), np.random.default_rng([int(seed), 99]), drift)
    else:
        items, n = user_script(script, None if n_frames is None else int(n_frames))
    return SampleFootage(items, n, (w, h), float(fps), int(seed), background, float(noise),
                         FIGURES[figure], float(height))
