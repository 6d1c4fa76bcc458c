"""Headless rendering of one sprite to a video or an RGBA PNG sequence.

``peopletex render ASSET -o out.mp4 --perform kick,wave`` plays an asset's
sprite (:class:`peopletex.Sprite`) under a list of action commands and draws
every frame with the :class:`~peopletex.runtime.renderer.Renderer` in a
standalone EGL context, so no display is needed. Each output frame shows the
sprite at time ``k / fps`` and is followed by one ``update(1 / fps)``; the
joins are hidden by the renderer's Beier-Neely morphs (section 3.2 of the
paper). ``-o DIR/%05d.png`` writes straight-alpha RGBA PNGs, transparent
where there is no person unless a background is given, for compositing tools.

:func:`render` takes plain values (the command line over it is
:mod:`peopletex.cli.render`). The context comes from
:mod:`~peopletex.runtime.gl_context`, the sprite's place from
:mod:`~peopletex.runtime.stage` and the output is written by a
:class:`~peopletex.runtime.frame_sink.FrameSink`; the defaults are in
:mod:`~peopletex.runtime.defaults`.
"""

from __future__ import annotations

import math
import sys
from contextlib import nullcontext
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import RenderError
from .defaults import (DEFAULT_BACKGROUND, DEFAULT_SECONDS, DEFAULT_SEED, MAX_AUTO_SECONDS, MAX_FPS,
                       MAX_SECONDS, PROGRESS_FRAMES, TAIL_SECONDS)
from .frame_sink import FrameSink, storable_size
from .gl_context import headless_context
from .stage import Background, check_size, stage_for

__all__ = ["RenderResult", "check_positive", "render"]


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


def render(asset, output, *, perform=(), seconds: float | None = None, size: tuple[int, int] | None = None,
           background: Background | None = None, seed: int = DEFAULT_SEED, fps: float | None = None,
           random: bool = False, progress: bool | None = None, ctx=None, log=None) -> RenderResult:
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
        :data:`~peopletex.runtime.defaults.TAIL_SECONDS` (at most
        :data:`~peopletex.runtime.defaults.MAX_AUTO_SECONDS`), or
        :data:`~peopletex.runtime.defaults.DEFAULT_SECONDS` when nothing is performed.
    size : (int, int), optional
        Output width and height; default the footage's size (for a video, each odd side one
        pixel less: its codec stores even sizes only, :data:`~.frame_sink.VIDEO_SIZES`).
    background : colour, image or None
        Straight RGB(A) colour in [0, 1] or a uint8 image (stretched over the
        frame). None: :data:`~peopletex.runtime.defaults.DEFAULT_BACKGROUND`
        for a video, transparent for PNGs.
    seed : int
        The sprite's random seed (random mode).
    fps : float, optional
        Output frame rate; default the asset's. The sprite's clock advances
        ``1 / fps`` per frame, so the footage keeps its speed at any rate.
    random : bool
        Random mode: idle playback takes forks at random (a video texture).
    progress : bool, optional
        Show a tqdm bar; default for renders of
        :data:`~peopletex.runtime.defaults.PROGRESS_FRAMES` or more frames when
        stderr is a terminal.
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

    log = log or (lambda line: print(line, file=sys.stderr))
    own_asset = not isinstance(asset, Asset)
    if own_asset:
        asset = load(asset)
    try:
        fps = check_positive("--fps", fps, MAX_FPS) or float(asset.fps)
        seconds = check_positive("--seconds", seconds, MAX_SECONDS)
        # the footage's size, where it is the default, as the output's codec stores it (odd sides made even)
        size = storable_size(output, asset.source_size) if size is None else check_size(size)
        actions = list(perform)
        sprite = _performing(asset, actions, seed, random)  # raises UnknownActionError before any output is made
        total = _most_frames(seconds, fps, bool(actions))
        tail = max(1, round(TAIL_SECONDS * fps))

        sink = FrameSink(output, size, fps)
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


def _performing(asset, actions: list, seed, random):
    """A sprite of ``asset`` with ``actions`` given to it: the first performed, the rest queued."""
    from .sprite import Sprite

    sprite = Sprite(asset, seed=int(seed), random=bool(random), max_pending=max(8, len(actions)))
    for i, name in enumerate(actions):
        sprite.perform(name, queue=i > 0)
    return sprite


def _most_frames(seconds: float | None, fps: float, performs: bool) -> int:
    """Frames :func:`render` writes at most: ``seconds`` long where given, else
    :data:`~peopletex.runtime.defaults.MAX_AUTO_SECONDS` when actions are performed (the render
    stops earlier, once they have played) and :data:`~peopletex.runtime.defaults.DEFAULT_SECONDS`
    when none are."""
    if seconds is not None:
        return max(1, round(seconds * fps))
    if performs:
        return max(1, round(MAX_AUTO_SECONDS * fps))
    return max(1, round(DEFAULT_SECONDS * fps))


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


def check_positive(name: str, value, hi: float) -> float | None:
    """``value`` as a float above 0 and at most ``hi`` (None stays None); ``name`` is the option in errors."""
    if value is None:
        return None
    v = float(value)
    if not (math.isfinite(v) and 0 < v <= hi):
        raise RenderError(f"{name} {value!r} must be a number above 0 and at most {hi:g}")
    return v
