"""Reading footage: a video file, a folder or glob of images, or RGBA images.

:func:`open_footage` checks the input up front (it exists, it decodes, it has
frames in the requested range) and returns a :class:`Footage` that yields
frames one at a time, so a long clip is never held in memory.
"""

from __future__ import annotations

import contextlib
import glob
import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from ..asset_format import MAX_FPS, MIN_FPS
from ..errors import BakeError
from .stages import run_ahead

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp")
DEFAULT_FPS = 30.0
"""The frame rate of an image sequence given none, and of a video whose own is missing or nonsense."""

# FFmpeg's own log lines ("moov atom not found") would print before the bake's one-line
# error; its level is read when OpenCV first opens a video. A user's own setting wins.
os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")


@contextlib.contextmanager
def quiet_opencv():
    """OpenCV's own warnings silenced for a block (a probe whose failure the bake reports itself)."""
    logging = cv2.utils.logging
    level = logging.getLogLevel()
    logging.setLogLevel(logging.LOG_LEVEL_SILENT)
    try:
        yield
    finally:
        logging.setLogLevel(level)


def read_image(path: str, flags: int = cv2.IMREAD_UNCHANGED) -> np.ndarray | None:
    """``cv2.imread`` without OpenCV's warning line when the file cannot be read (None then)."""
    with quiet_opencv():
        return cv2.imread(path, flags)


@dataclass(frozen=True)
class Roi:
    """A region of interest in source pixels: bake one person out of a wider shot."""

    x: int
    y: int
    w: int
    h: int

    @classmethod
    def parse(cls, text: str) -> "Roi":
        try:
            x, y, w, h = (int(v) for v in text.split(","))
        except ValueError:
            raise BakeError(f"--roi {text!r} is not x,y,w,h (four integers in source pixels)") from None
        if w <= 0 or h <= 0 or x < 0 or y < 0:
            raise BakeError(f"--roi {text!r} needs x, y >= 0 and w, h > 0")
        return cls(x, y, w, h)


class Footage:
    """Frames of one clip, in order, as BGR or BGRA ``uint8`` arrays.

    Parameters
    ----------
    source : str
        What the frames come from, for messages.
    fps : float
        Frames per second.
    size : tuple of int
        (width, height) of a frame after the region of interest is applied.
    start, end : int
        The range of source frames to read, end exclusive.
    has_alpha : bool
        True when frames carry a matte (4 channels).
    """

    def __init__(self, source, fps, size, start, end, has_alpha, reader, roi=None, reader_at=None, kind=None):
        self.source = source
        self.fps = float(fps)
        self.size = size
        self.start = start
        self.end = end
        self.has_alpha = has_alpha
        self.roi = roi
        self._reader = reader
        self._reader_at = reader_at
        self._kind = kind  # ("video", path) or ("images", paths): how another process opens it again

    def window(self, a: int, b: int) -> "Footage":
        """Frames ``a`` to ``b`` (end exclusive) of this footage, as footage of their own."""
        if not 0 <= a < b <= len(self):
            raise ValueError(f"window {a}..{b} is outside 0..{len(self)}")
        return Footage(self.source, self.fps, self.size, self.start + a, self.start + b, self.has_alpha,
                       self._reader, self.roi, self._reader_at, self._kind)

    def __reduce__(self):
        """Footage travels to another process (a bake worker) as how to open it again: the
        worker reads the same file, so it must reach the same path."""
        if self._kind is None:
            raise TypeError(f"footage {self.source} cannot be sent to another process")
        return (_reopen, (self._kind, self.source, self.fps, self.size, self.start, self.end,
                          self.has_alpha, self.roi))

    def __len__(self) -> int:
        return self.end - self.start

    def _crop(self, frame: np.ndarray) -> np.ndarray:
        if self.roi is None:
            return frame
        r = self.roi
        return frame[r.y : r.y + r.h, r.x : r.x + r.w]

    def __iter__(self) -> Iterator[np.ndarray]:
        for frame in self._reader(self.start, self.end):
            yield self._crop(frame)

    def prefetch(self, depth: int = 8) -> Iterator[np.ndarray]:
        """The frames in order, decoded on a background thread ``depth`` frames ahead.

        Decoding releases the GIL, so it overlaps the segmentation of earlier
        frames on another core. An error in the reader is raised here, in order.
        """
        return run_ahead(self, depth=depth, name="peopletex-footage")

    def sample_positions(self, count: int) -> list[int]:
        """The positions (from 0, sorted) of about ``count`` frames spread evenly over the clip."""
        n = len(self)
        return sorted(set(np.linspace(0, n - 1, min(count, n)).round().astype(int).tolist()))

    def sample(self, count: int) -> list[np.ndarray]:
        """About ``count`` frames spread evenly over the clip (for plate estimation)."""
        at = self.frames_at(self.sample_positions(count))
        return list(at.values())

    def frames_at(self, positions: list[int]) -> dict[int, np.ndarray]:
        """The frames at ``positions`` (from 0, sorted), by position; a frame the reader could not
        decode is left out."""
        if self._reader_at is not None:
            got = self._reader_at([self.start + p for p in positions])
            return {p - self.start: self._crop(f) for p, f in got}
        wanted = set(positions)
        return {i: f for i, f in enumerate(self) if i in wanted}

    def reads_through(self, count: int) -> bool:
        """Whether sampling ``count`` frames decodes every frame from the first sample to the last
        anyway: a video whose samples lie no more than :data:`SEEK_GAP` frames apart, which are
        reached by reading on (so more samples between them cost no more decoding)."""
        if self._kind is None or self._kind[0] != "video" or self._reader_at is None:
            return False
        positions = self.sample_positions(count)
        return all(b - a <= SEEK_GAP for a, b in zip(positions, positions[1:]))


def _reopen(kind, source, fps, size, start, end, has_alpha, roi) -> Footage:
    what, where = kind
    if what == "video":
        if not os.access(where, os.R_OK):
            raise BakeError(f"a bake worker cannot read the footage {where}: workers must reach the same path")
        reader, reader_at = _video_reader(where), _video_reader_at(where)
    else:
        reader, reader_at = _image_reader(where), _image_reader_at(where)
    return Footage(source, fps, size, start, end, has_alpha, reader, roi, reader_at, kind)


#: FFmpeg's decoding threads for the frames the per-frame pass reads. The pass decodes on a
#: thread of its own beside the segmentation, which takes far longer per frame, so more decoding
#: threads win no time, and they cost CPU the other workers need (measured in docs/baking.md,
#: "Where the work runs").
DECODE_THREADS = 1


def _video_reader(path: str):
    def read(start: int, end: int) -> Iterator[np.ndarray]:
        cap = cv2.VideoCapture(path, cv2.CAP_ANY, [cv2.CAP_PROP_N_THREADS, DECODE_THREADS])
        try:
            if start:
                cap.set(cv2.CAP_PROP_POS_FRAMES, start)
            for _ in range(start, end):
                ok, frame = cap.read()
                if not ok:
                    break
                yield frame
        finally:
            cap.release()

    return read


SEEK_GAP = 500  # frames: nearer samples are reached by reading on, farther ones by seeking


def _video_reader_at(path: str):
    """Frames at sorted positions. Seeking a compressed video decodes from the last
    keyframe, which in camera footage can be hundreds of frames back, so nearby
    samples are reached by grabbing (demuxing) the frames between instead."""

    def read(positions: list[int]) -> list[tuple[int, np.ndarray]]:
        cap = cv2.VideoCapture(path)
        out = []
        here = 0
        try:
            for p in sorted(positions):
                if p - here > SEEK_GAP or p < here:
                    cap.set(cv2.CAP_PROP_POS_FRAMES, p)
                    here = p
                while here < p and cap.grab():
                    here += 1
                ok, frame = cap.read()
                here += 1
                if ok:
                    out.append((p, frame))
        finally:
            cap.release()
        return out

    return read


def _image_reader(paths: list[str]):
    def read(start: int, end: int) -> Iterator[np.ndarray]:
        for p in paths[start:end]:
            img = read_image(p)
            if img is None:
                raise BakeError(f"cannot read image {p}: the file is not an image OpenCV can decode")
            yield _to_bgr_or_bgra(img, p)

    return read


def _image_reader_at(paths: list[str]):
    read_range = _image_reader(paths)

    def read(positions: list[int]) -> list[tuple[int, np.ndarray]]:
        return [(p, f) for p in positions for f in read_range(p, p + 1)]

    return read


def _to_bgr_or_bgra(img: np.ndarray, name: str) -> np.ndarray:
    if img.dtype == np.uint16:
        img = (img >> 8).astype(np.uint8)
    if img.dtype != np.uint8:
        raise BakeError(f"{name}: images must be 8 or 16 bits per channel, not {img.dtype}")
    if img.ndim == 2:
        return cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
    return img


def _count_video_frames(path: str) -> tuple[int, float, tuple[int, int]]:
    with quiet_opencv():
        cap = cv2.VideoCapture(path)
    if not cap.isOpened():
        raise BakeError(
            f"cannot open {path} as video: it is not a format OpenCV can read "
            "(try converting it to .mp4, or pass a folder of images)"
        )
    try:
        fps = cap.get(cv2.CAP_PROP_FPS) or 0.0
        ok, frame = cap.read()
        if not ok or frame is None:
            raise BakeError(f"{path} holds no frames that can be decoded")
        count = int(cap.get(cv2.CAP_PROP_FRAME_COUNT) or 0)
        if count <= 0:  # some containers do not say; count by reading
            count = 1
            while cap.grab():
                count += 1
        h, w = frame.shape[:2]
    finally:
        cap.release()
    if not (MIN_FPS <= fps <= MAX_FPS):
        fps = DEFAULT_FPS  # missing or nonsense metadata
    return count, float(fps), (w, h)


def _image_list(spec: str) -> list[str]:
    if os.path.isdir(spec):
        names = sorted(
            str(p) for p in Path(spec).iterdir() if p.suffix.lower() in IMAGE_SUFFIXES
        )
    elif any(c in spec for c in "*?["):
        names = sorted(p for p in glob.glob(spec) if Path(p).suffix.lower() in IMAGE_SUFFIXES)
    else:
        return []
    return names


def open_footage(
    spec: str | os.PathLike,
    *,
    start: int = 0,
    end: int | None = None,
    roi: Roi | None = None,
    fps: float | None = None,
) -> Footage:
    """Open footage for baking, checking it before any work is done.

    Parameters
    ----------
    spec : str or path
        A video file, a folder of images, or a glob pattern of images.
    start, end : int
        Source frame range (end exclusive; None for the whole clip).
    roi : Roi, optional
        Crop every frame to this region first.
    fps : float, optional
        Frame rate for image sequences (default 30); overrides a video's own.

    Raises
    ------
    BakeError
        The input is missing, unreadable, not video, empty, or the range or
        region of interest does not fit it.
    """
    spec = os.fspath(spec)
    images = _image_list(spec)
    if images:
        first = read_image(images[0])
        if first is None:
            raise BakeError(f"cannot read image {images[0]}: not an image OpenCV can decode")
        first = _to_bgr_or_bgra(first, images[0])
        count, rate, size = len(images), DEFAULT_FPS if fps is None else fps, (first.shape[1], first.shape[0])
        has_alpha = first.ndim == 3 and first.shape[2] == 4
        reader = _image_reader(images)
        reader_at = _image_reader_at(images)
        kind = ("images", images)
    elif os.path.isdir(spec) or any(c in spec for c in "*?["):
        raise BakeError(f"{spec} holds no images ({', '.join(IMAGE_SUFFIXES)})")
    elif not os.path.exists(spec):
        raise BakeError(f"footage {spec} does not exist: give a video file, a folder or a glob of images")
    elif not os.access(spec, os.R_OK):
        raise BakeError(f"footage {spec} cannot be read: check its permissions")
    elif os.path.getsize(spec) == 0:
        raise BakeError(f"footage {spec} is an empty file (zero bytes)")
    else:
        img = read_image(spec) if spec.lower().endswith(IMAGE_SUFFIXES) else None
        if img is not None:
            raise BakeError(f"{spec} is a single image; pass a folder or glob of images, or a video")
        count, rate, size = _count_video_frames(spec)
        rate = rate if fps is None else fps
        has_alpha = False
        reader = _video_reader(spec)
        reader_at = _video_reader_at(spec)
        kind = ("video", os.path.abspath(spec))
    end = count if end is None else min(end, count)
    if start < 0 or start >= count:
        raise BakeError(f"--start {start} is outside the clip, which has {count} frames (0..{count - 1})")
    if end <= start:
        raise BakeError(f"the frame range {start}..{end} is empty (the clip has {count} frames)")
    if roi is not None:
        if roi.x + roi.w > size[0] or roi.y + roi.h > size[1]:
            raise BakeError(
                f"--roi {roi.x},{roi.y},{roi.w},{roi.h} does not fit inside the {size[0]}x{size[1]} frame"
            )
        size = (roi.w, roi.h)
    return Footage(spec, rate, size, start, end, has_alpha, reader, roi, reader_at, kind)
