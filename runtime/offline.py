"""Headless rendering of one sprite to a video or an RGBA PNG sequence.

``peopletex render ASSET -o out.mp4 --perform kick,wave`` plays an asset's
sprite (:class:`peopletex.Sprite`) under a list of action commands and draws
every frame with the :class:`~peopletex.runtime.renderer.Renderer` in a
standalone EGL context, so no display is needed. Each output frame shows the
sprite at time ``k / fps`` and is followed by one ``update(1 / fps)``; the
joins are hidden by the renderer's Beier-Neely morphs (section 3.2 of the
paper). ``-o DIR/%05d.png`` writes straight-alpha RGBA PNGs, transparent
where there is no person unless a background is given, for compositing tools.

The helpers here (:func:`parse_size`, :func:`stage_for`, :func:`read_background`)
are shared with the window (:mod:`peopletex.runtime.window`).
"""

from __future__ import annotations

import argparse
import math
import os
import re
import sys
from contextlib import contextmanager, nullcontext
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..errors import RenderError

__all__ = [
    "EglBinding",
    "headless_context",
    "RenderResult",
    "Stage",
    "parse_actions",
    "parse_background",
    "parse_size",
    "read_background",
    "render",
    "run",
    "stage_for",
    "standalone_context",
]

#: Length of a render with no ``--perform`` and no ``--seconds``.
DEFAULT_SECONDS = 5.0

#: With ``--perform`` and no ``--seconds``: footage kept after the last action ends.
TAIL_SECONDS = 0.5

#: A render without ``--seconds`` stops here even if the actions have not all played.
MAX_AUTO_SECONDS = 600.0

#: Longest render ``--seconds`` allows (an hour).
MAX_SECONDS = 3600.0

#: Background of a video when none is given: a dark slate grey (straight RGB in [0, 1]).
DEFAULT_BACKGROUND = (0.13, 0.14, 0.16)

#: Renders of at least this many frames show a progress bar (on a terminal).
PROGRESS_FRAMES = 90

#: Largest output side in pixels.
MAX_SIDE = 8192

#: Video containers and the FOURCC written into each.
VIDEO_CODECS = {".mp4": "mp4v", ".m4v": "mp4v", ".mov": "mp4v", ".avi": "MJPG"}


# ----------------------------------------------------------------------- parsing


def parse_size(text: str) -> tuple[int, int]:
    """``"1280x720"`` -> ``(1280, 720)``.

    Raises
    ------
    RenderError
        Not ``WIDTHxHEIGHT`` with whole numbers from 1 to :data:`MAX_SIDE`.
    """
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", str(text))
    if not m:
        raise RenderError(f"--size {text!r} is not WIDTHxHEIGHT, for example 1280x720")
    w, h = int(m.group(1)), int(m.group(2))
    if not (1 <= w <= MAX_SIDE and 1 <= h <= MAX_SIDE):
        raise RenderError(f"--size {w}x{h}: each side must be 1 to {MAX_SIDE} pixels")
    return w, h


def parse_actions(text: str | None) -> list[str]:
    """``"kick,wave"`` -> ``["kick", "wave"]`` (empty items are an error)."""
    if text is None:
        return []
    names = [s.strip() for s in str(text).split(",")]
    if not names or any(not n for n in names):
        raise RenderError(f"--perform {text!r} must be action names separated by commas, e.g. kick,wave")
    return names


def parse_background(text: str | None):
    """A ``--background`` value: None, an RGB colour tuple, or an RGB image array.

    Accepts ``#rrggbb``, three floats ``r,g,b`` in [0, 1], or the path of an
    image file OpenCV can read (returned as uint8 (h, w, 3) RGB, or (h, w, 4)
    RGBA when the file has alpha).
    """
    if text is None:
        return None
    s = str(text).strip()
    m = re.fullmatch(r"#([0-9a-fA-F]{6})", s)
    if m:
        v = int(m.group(1), 16)
        return ((v >> 16) / 255.0, ((v >> 8) & 255) / 255.0, (v & 255) / 255.0)
    number = r"(?:\d+(?:\.\d*)?|\.\d+)"
    if re.fullmatch(rf"{number}\s*,\s*{number}\s*,\s*{number}", s):
        vals = tuple(float(x) for x in s.split(","))
        if not all(0.0 <= v <= 1.0 for v in vals):
            raise RenderError(f"--background {text!r}: a colour r,g,b needs three numbers in [0, 1]")
        return vals
    return read_background(s)


def read_background(path: str | os.PathLike) -> np.ndarray:
    """Read an image file as uint8 RGB (or RGBA), for a background.

    Raises
    ------
    RenderError
        Missing, or not an image OpenCV can decode.
    """
    import cv2

    p = Path(path)
    if not p.is_file():
        raise RenderError(f"background image {p} does not exist (give an image file, #rrggbb or r,g,b)")
    img = cv2.imread(str(p), cv2.IMREAD_UNCHANGED)
    if img is None or img.ndim not in (2, 3):
        raise RenderError(f"cannot read background image {p}: not an image OpenCV can decode")
    if img.dtype != np.uint8:  # 16-bit PNGs and the like
        img = (img.astype(np.float64) * (255.0 / np.iinfo(img.dtype).max)).round().astype(np.uint8)
    if img.ndim == 2:
        img = cv2.cvtColor(img, cv2.COLOR_GRAY2RGB)
    elif img.shape[2] == 4:
        img = cv2.cvtColor(img, cv2.COLOR_BGRA2RGBA)
    else:
        img = cv2.cvtColor(img[..., :3], cv2.COLOR_BGR2RGB)
    return np.ascontiguousarray(img)


def _positive(name: str, value, hi: float) -> float:
    if value is None:
        return None
    v = float(value)
    if not (math.isfinite(v) and 0 < v <= hi):
        raise RenderError(f"{name} {value!r} must be a number above 0 and at most {hi:g}")
    return v


# ------------------------------------------------------------------------- stage


class Stage(NamedTuple):
    """Where a sprite stands in a target: feet at ``(x, y)``, drawn at ``scale``."""

    x: float
    y: float
    scale: float


def stage_for(asset, size: tuple[int, int]) -> Stage:
    """Place one sprite in a ``size = (width, height)`` target.

    The source frame is fitted into the target (uniform scale, centred), the
    sprite stands at the horizontal centre, and its feet sit at the height the
    actor's feet had in the footage (the median over the frames with a person).
    The sprite stays planted there: a fork that jumps to an occurrence filmed
    elsewhere in the frame does not move it (paper section 3.2).
    """
    sw, sh = (float(v) for v in asset.source_size)
    w, h = float(size[0]), float(size[1])
    scale = min(w / sw, h / sh)
    placements = np.asarray(asset.placements)
    live = placements[:, 2] > 0
    feet = np.asarray(asset.anchors)[live, 3] if live.any() else np.array([sh])
    feet = feet[np.isfinite(feet)]
    fy = float(np.median(feet)) if feet.size else sh
    return Stage(w / 2.0, (h - sh * scale) / 2.0 + fy * scale, scale)


# ------------------------------------------------------------------------ output


class _FrameSink:
    """Writes frames to a video (cv2.VideoWriter) or to numbered RGBA PNGs."""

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
        self.writer = cv2.VideoWriter(str(p), cv2.VideoWriter_fourcc(*fourcc), float(fps), tuple(size))
        if not self.writer.isOpened():
            raise RenderError(f"cannot open a {fourcc!r} video writer for {p}; try an .avi file "
                              "or a PNG pattern like DIR/%05d.png")

    @property
    def wants_alpha(self) -> bool:
        return self.pattern is not None

    @staticmethod
    def _make_parent(p: Path) -> None:
        try:
            p.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise RenderError(f"cannot make the output folder {p.parent}: {exc.strerror}") from None

    def write(self, rgba: np.ndarray) -> None:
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
        if self.writer is not None:
            self.writer.release()
            self.writer = None
            if self.count and (not self.path.is_file() or self.path.stat().st_size == 0):
                raise RenderError(f"the video writer made no file at {self.path}; try an .avi file "
                                  "or a PNG pattern like DIR/%05d.png")


# ------------------------------------------------------------------------ render


class EglBinding:
    """Remembers the EGL context current on this thread, to make it current again later.

    ``moderngl.create_standalone_context(backend="egl")`` makes its new context
    current, and releasing it leaves none current, so a caller's own context
    (a game's, or the test suite's) would be left unbound. :func:`render`
    saves the binding before making its context and restores it after.
    Under libglvnd a thread also cannot have an EGL and a GLX context current
    together (``glXMakeCurrent`` fails with BadAccess and Xlib exits the
    process), so the window :meth:`park` s the EGL context while it is open.
    Where there is no ``libEGL.so.1`` nothing can be current and every method
    does nothing.
    """

    _EGL_DRAW, _EGL_READ = 0x3059, 0x305A

    def __init__(self):
        self.saved = None
        self.lib = None
        try:
            import ctypes

            lib = ctypes.CDLL("libEGL.so.1")
        except OSError:
            return
        vp = ctypes.c_void_p
        for name in ("eglGetCurrentContext", "eglGetCurrentDisplay", "eglGetCurrentSurface"):
            getattr(lib, name).restype = vp
        lib.eglGetCurrentSurface.argtypes = [ctypes.c_int]
        lib.eglMakeCurrent.argtypes = [vp, vp, vp, vp]
        lib.eglMakeCurrent.restype = ctypes.c_uint
        self.lib = lib

    def save(self) -> None:
        """Remember the current display, surfaces and context (if any)."""
        lib = self.lib
        if lib is None or not lib.eglGetCurrentContext():
            self.saved = None
            return
        self.saved = (lib.eglGetCurrentDisplay(), lib.eglGetCurrentSurface(self._EGL_DRAW),
                      lib.eglGetCurrentSurface(self._EGL_READ), lib.eglGetCurrentContext())

    def park(self) -> None:
        """Save, then leave no EGL context current on this thread."""
        self.save()
        if self.saved is not None and not self.lib.eglMakeCurrent(self.saved[0], None, None, None):
            self.saved = None

    def restore(self) -> None:
        """Make the saved context current again (once)."""
        if self.saved is not None:
            saved, self.saved = self.saved, None
            self.lib.eglMakeCurrent(*saved)


@contextmanager
def headless_context():
    """A :func:`standalone_context` for a ``with`` block, released at its end.

    Whatever EGL context was current before (a caller's own) is current again
    afterwards (see :class:`EglBinding`).
    """
    binding = EglBinding()
    binding.save()
    ctx = standalone_context()
    try:
        yield ctx
    finally:
        ctx.release()
        binding.restore()


def standalone_context():
    """A headless moderngl context (EGL; Mesa's llvmpipe where there is no GPU).

    Raises
    ------
    RenderError
        No EGL OpenGL 3.3 context can be made on this machine.
    """
    import moderngl

    try:
        return moderngl.create_standalone_context(backend="egl")
    except Exception as exc:  # moderngl raises plain Exception for every driver failure
        raise RenderError(
            f"cannot make a headless OpenGL 3.3 context through EGL ({exc}); install Mesa's EGL "
            "(Debian/Ubuntu: libegl1 libegl-mesa0 libgl1-mesa-dri)"
        ) from None


@dataclass
class RenderResult:
    """What :func:`render` wrote."""

    path: Path                 #: the video, or the PNG pattern
    frames: int                #: frames written
    size: tuple[int, int]      #: width, height
    fps: float
    events: list = field(default_factory=list)   #: every sprite event, in order
    morph_frames: int = 0      #: frames that showed a morph
    complete: bool = True      #: False when the performed actions had not all ended

    @property
    def seconds(self) -> float:
        return self.frames / self.fps

    def summary(self) -> str:
        starts = [f"{e.action} at {e.time:.2f}s" for e in self.events if e.kind == "started"]
        forks = sum(e.kind == "transition" for e in self.events)
        text = (f"wrote {self.path}: {self.frames} frames, {self.size[0]}x{self.size[1]} at "
                f"{self.fps:g} fps ({self.seconds:.2f} s); {forks} joins morphed")
        if starts:
            text += "; started " + ", ".join(starts)
        return text


def render(asset, output, *, perform=(), seconds: float | None = None, size=None, background=None,
           seed: int = 0, fps: float | None = None, random: bool = False, progress: bool | None = None,
           ctx=None, log=None) -> RenderResult:
    """Render a sprite of ``asset`` performing ``perform`` to ``output``.

    Parameters
    ----------
    asset : peopletex.Asset or path
    output : str or path
        A video (``.mp4``/``.m4v``/``.mov`` as mp4v, ``.avi`` as MJPG) or a
        PNG pattern such as ``DIR/%05d.png`` (RGBA, straight alpha).
    perform : sequence of str
        Actions, played one after another (the first with ``perform``, the rest
        queued behind it).
    seconds : float, optional
        Length. Default: until the last action has ended plus
        :data:`TAIL_SECONDS` (at most :data:`MAX_AUTO_SECONDS`), or
        :data:`DEFAULT_SECONDS` when nothing is performed.
    size : (int, int), optional
        Output width and height; default the footage's size.
    background : colour, image or None
        Straight RGB(A) colour in [0, 1] or a uint8 image (stretched over the
        frame). None: :data:`DEFAULT_BACKGROUND` for a video, transparent for PNGs.
    seed : int
        The sprite's random seed (random mode).
    fps : float, optional
        Output frame rate; default the asset's. The sprite's clock advances
        ``1 / fps`` per frame, so the footage keeps its speed at any rate.
    random : bool
        Random mode: idle playback takes forks at random (a video texture).
    progress : bool, optional
        Show a tqdm bar; default for renders of :data:`PROGRESS_FRAMES` or more
        frames when stderr is a terminal.
    ctx : moderngl.Context, optional
        Default: a new standalone EGL context (released afterwards).
    log : callable, optional
        Called with a line of text for warnings (default: print to stderr).

    Raises
    ------
    UnknownActionError
        A name in ``perform`` the asset does not know (the message lists them).
    RenderError
        Bad size, rate, length or output, or no headless OpenGL.
    """
    from ..asset_format import Asset, load
    from .sprite import Sprite

    log = log or (lambda line: print(line, file=sys.stderr))
    own_asset = not isinstance(asset, Asset)
    if own_asset:
        asset = load(asset)
    try:
        fps = _positive("--fps", fps, 1000.0) or float(asset.fps)
        seconds = _positive("--seconds", seconds, MAX_SECONDS)
        if size is None:
            size = tuple(int(v) for v in asset.source_size)
        elif isinstance(size, str):
            size = parse_size(size)
        else:
            size = parse_size(f"{size[0]}x{size[1]}")
        actions = list(perform)
        sprite = Sprite(asset, seed=int(seed), random=bool(random), max_pending=max(8, len(actions)))
        for i, name in enumerate(actions):  # raises UnknownActionError before any output is made
            sprite.perform(name, queue=i > 0)
        if seconds is not None:
            total = max(1, round(seconds * fps))
        elif actions:
            total = max(1, round(MAX_AUTO_SECONDS * fps))
        else:
            total = max(1, round(DEFAULT_SECONDS * fps))
        tail = max(1, round(TAIL_SECONDS * fps))

        sink = _FrameSink(output, size, fps)
        if background is None:
            background = (0.0, 0.0, 0.0, 0.0) if sink.wants_alpha else DEFAULT_BACKGROUND
        opaque = not sink.wants_alpha or _is_opaque(background)
        try:
            with headless_context() if ctx is None else nullcontext(ctx) as gl:
                return _render_frames(gl, asset, sprite, sink, size, fps, background, opaque, total, tail,
                                      seconds is not None or not actions, len(actions), progress, log)
        finally:
            sink.close()  # closed already unless the context could not be made
    finally:
        if own_asset:
            asset.close()


def _render_frames(ctx, asset, sprite, sink, size, fps, background, opaque, total, tail, fixed, n_actions,
                   progress, log) -> RenderResult:
    """The frame loop of :func:`render`: draw, write, update, until the end.

    ``fixed``: stop after ``total`` frames; else stop ``tail`` frames after the
    ``n_actions``-th performed action has ended (at most ``total`` frames).
    """
    from .renderer import Renderer
    from .views import MorphView

    result = RenderResult(sink.path, 0, size, fps)
    renderer = None
    bar = None
    try:
        renderer = Renderer(ctx, size=size)
        bg = renderer.background_image(background) if isinstance(background, np.ndarray) else background
        place = stage_for(asset, size)
        dt = 1.0 / fps
        ended, stop_at = 0, total if fixed else None
        show = progress if progress is not None else (total >= PROGRESS_FRAMES and sys.stderr.isatty())
        if show:
            from tqdm import tqdm

            bar = tqdm(total=stop_at, unit="frame", desc="render", leave=False, file=sys.stderr)
        k = 0
        while k < (stop_at if stop_at is not None else total):
            view = sprite.current
            result.morph_frames += isinstance(view, MorphView) and 0.0 < view.t < 1.0
            renderer.draw([(asset, view, place.x, place.y, place.scale)], background=bg)
            sink.write(renderer.read_rgba(premultiplied=opaque))
            k += 1
            if bar is not None:
                bar.update(1)
            sprite.update(dt)
            for ev in sprite.poll_events():
                result.events.append(ev)
                if ev.kind in ("finished", "interrupted") and ev.action is not None:
                    ended += 1
            if stop_at is None and ended >= n_actions:
                stop_at = min(total, k + tail)
        result.frames = k
        if not fixed and ended < n_actions:
            result.complete = False
            log(f"warning: stopped after {MAX_AUTO_SECONDS:g} s with {n_actions - ended} "
                "performed actions not yet played; give --seconds")
    finally:
        if bar is not None:
            bar.close()
        try:
            sink.close()
        finally:
            if renderer is not None:
                renderer.release()
    return result


def _is_opaque(background) -> bool:
    if isinstance(background, np.ndarray):
        return background.shape[2] == 3 or bool((background[..., 3] == 255).all())
    return len(background) == 3 or float(background[3]) >= 1.0


def run(args: argparse.Namespace) -> int:
    """``peopletex render``: the command line over :func:`render`."""
    from ..asset_format import load

    actions = parse_actions(args.perform)
    size = parse_size(args.size) if args.size is not None else None
    background = parse_background(args.background)
    _positive("--fps", args.fps, 1000.0)
    _positive("--seconds", args.seconds, MAX_SECONDS)
    with load(args.asset) as asset:
        result = render(asset, args.output, perform=actions, seconds=args.seconds, size=size,
                        background=background, seed=args.seed, fps=args.fps, random=args.random,
                        progress=False if args.quiet else None)
    if not args.quiet:
        print(result.summary())
    return 0

