"""Where rendered frames go: a video file or a numbered RGBA PNG sequence.

:class:`FrameSink` takes the output the command line's ``-o`` names (a video
by its suffix, or a pattern such as ``DIR/%05d.png``) and writes each frame
given to it; the offline renderer and the demos write through it.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..errors import RenderError

__all__ = ["FrameSink", "VIDEO_CODECS", "VIDEO_SIZES", "storable_size"]

#: Video containers and the FOURCC written into each.
VIDEO_CODECS = {".mp4": "mp4v", ".m4v": "mp4v", ".mov": "mp4v", ".avi": "MJPG"}

#: The frame sizes a codec stores as given: (smallest side, largest side, whether each side must be
#: even). OpenCV's writers drop the last column or row of an odd side without a word (both codecs,
#: measured: 15x9 is read back as 14x8); MPEG-4 part 2 (mp4v) takes at most 8,191 pixels a side.
VIDEO_SIZES = {"mp4v": (2, 8190, True), "MJPG": (2, 8192, True)}


def storable_size(output: str | os.PathLike, size: tuple[int, int]) -> tuple[int, int]:
    """The size nearest below ``size`` that ``output``'s codec stores as given (:data:`VIDEO_SIZES`):
    each side within the codec's range and, where it must be, even. For a default size (the
    footage's); a size the caller gives is checked as it is, never changed."""
    codec = VIDEO_CODECS.get(Path(os.fspath(output)).suffix.lower()) if "%" not in os.fspath(output) else None
    if codec not in VIDEO_SIZES:
        return tuple(int(v) for v in size)
    lo, hi, even = VIDEO_SIZES[codec]
    sides = [min(max(int(v), lo), hi) for v in size]
    return tuple(v - (v % 2) if even else v for v in sides)


class FrameSink:
    """Writes frames to a video (cv2.VideoWriter) or to numbered RGBA PNGs.

    Parameters
    ----------
    output : str or path
        A video, its codec chosen by the suffix (:data:`VIDEO_CODECS`: ``.mp4``,
        ``.m4v`` and ``.mov`` as mp4v, ``.avi`` as MJPG), or a pattern with one
        number in it such as ``DIR/%05d.png`` for RGBA PNGs numbered from 0.
        Missing folders are made.
    size : (int, int)
        Width and height of every frame.
    fps : float
        Frame rate written into a video.

    Raises
    ------
    RenderError
        An output that is neither a video nor a PNG pattern, a folder that
        cannot be made, or a video writer OpenCV cannot open.

    Notes
    -----
    :meth:`write` takes a uint8 (h, w, 4) RGBA frame: a video keeps its RGB,
    a PNG all four channels (:attr:`wants_alpha` says which); :attr:`count`
    counts the frames written and :attr:`path` is the video or the pattern.
    :meth:`close` finishes the video and raises :class:`RenderError` if the
    writer made no file.
    """

    def __init__(self, output: str | os.PathLike, size: tuple[int, int], fps: float):
        import cv2

        self._cv2 = cv2
        s = os.fspath(output)
        self.size = size
        self.count = 0
        self.writer = None
        self.pattern = None
        if "%" in s:
            try:
                first = s % 0
            except (TypeError, ValueError):
                raise RenderError(f"-o {s!r} is not a usable file pattern: give one like DIR/%05d.png") from None
            if Path(first).suffix.lower() != ".png":
                raise RenderError(f"-o {s!r}: a numbered sequence is written as PNG, e.g. DIR/%05d.png")
            self.pattern = s
            self.path = Path(s)
            self._make_parent(Path(first))
            return
        p = Path(s)
        suffix = p.suffix.lower()
        if suffix == ".png":
            raise RenderError(f"-o {s!r}: give a numbered pattern such as {p.with_suffix('')}/%05d.png "
                              "for an RGBA PNG sequence")
        if suffix not in VIDEO_CODECS:
            raise RenderError(f"-o {s!r}: the output must be a video ({', '.join(VIDEO_CODECS)}) "
                              "or a PNG pattern like DIR/%05d.png")
        self._make_parent(p)
        self.path = p
        fourcc = VIDEO_CODECS[suffix]
        self._check_size(fourcc, size, s)
        self.writer = cv2.VideoWriter(str(p), cv2.VideoWriter_fourcc(*fourcc), float(fps), tuple(size))
        if not self.writer.isOpened():
            raise RenderError(f"cannot open a {fourcc!r} video writer for {p}; try an .avi file "
                              "or a PNG pattern like DIR/%05d.png")

    @property
    def wants_alpha(self) -> bool:
        """True for a PNG sequence, which keeps the alpha channel; False for a video."""
        return self.pattern is not None

    @staticmethod
    def _check_size(fourcc: str, size, output: str) -> None:
        """Refuse a size the codec would not store as given (:data:`VIDEO_SIZES`)."""
        if fourcc not in VIDEO_SIZES:
            return
        lo, hi, even = VIDEO_SIZES[fourcc]
        w, h = (int(v) for v in size)
        if all(lo <= v <= hi and (not even or v % 2 == 0) for v in (w, h)):
            return
        rule = f"{'even ' if even else ''}sizes from {lo}x{lo} to {hi}x{hi}"
        raise RenderError(f"-o {output!r}: a {fourcc} video stores {rule}, not {w}x{h}; give such a --size, "
                          "or write an .avi file or a PNG pattern like DIR/%05d.png")

    @staticmethod
    def _make_parent(p: Path) -> None:
        try:
            p.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise RenderError(f"cannot make the output folder {p.parent}: {exc.strerror}") from None

    def write(self, rgba: np.ndarray) -> None:
        """Write one uint8 (h, w, 4) RGBA frame."""
        cv2 = self._cv2
        if self.pattern is not None:
            name = self.pattern % self.count
            bgra = np.ascontiguousarray(rgba[..., [2, 1, 0, 3]])
            if not cv2.imwrite(name, bgra, [cv2.IMWRITE_PNG_COMPRESSION, 1]):
                raise RenderError(f"could not write {name}: check the folder is writable")
        else:
            self.writer.write(np.ascontiguousarray(rgba[..., 2::-1]))
        self.count += 1

    def close(self) -> None:
        """Finish the video (safe to call twice); a PNG sequence needs nothing more."""
        if self.writer is not None:
            self.writer.release()
            self.writer = None
            if self.count and (not self.path.is_file() or self.path.stat().st_size == 0):
                raise RenderError(f"the video writer made no file at {self.path}; try an .avi file "
                                  "or a PNG pattern like DIR/%05d.png")
