"""Draw sprites, still frames and Beier-Neely morphs, with moderngl.

:class:`Renderer` draws a list of :class:`DrawItem` (asset, view, x, y,
scale, flip) over a background colour or image into a framebuffer, in list
order (later items over earlier ones), with premultiplied alpha. Runs of
consecutive still-frame items of one asset are drawn as one instanced draw
call; each morphing item is one draw call.

Detail levels: a sprite drawn smaller than its footage reads its frames at
a detail level (``Asset.frame(i, level)``, each side 1/2**level): level
``floor(log2(1 / scale) - 0.25)`` (:data:`DETAIL_BIAS`), at most ``max_level``, so a
texel covers a little under one target pixel. A JPEG crop decodes that much faster, uploads
1/4**level of the texels, and samples a block average of the crop instead of
skipping over most of its pixels. Each level of an asset has its own
:class:`TextureCache`.

Placement (the contract's renderer rule): a sprite at world position
``(x, y)`` (target pixels, origin top-left, y down) maps its frame's feet
point to ``(x, y)``; a source offset ``d`` from the feet lands at
``(x, y) + scale * (flip ? -d.x : d.x, d.y)``. For a morph each frame is
anchored by its own feet and the lines are taken relative to each frame's
feet before they are blended (section 3.2 of the paper; see
``docs/renderer.md`` and :mod:`peopletex.runtime.morph_reference`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from ..asset_format.values import MAX_DETAIL_LEVEL, is_detail_level
from ..errors import AssetError, RenderError
from .morph_reference import (
    DEFAULT_PARAMS,
    MIN_LINE_LENGTH,
    MorphParams,
    premultiply,
    unpremultiply,
)
from .shader_loader import ProgramCache
from .texture_cache import DEFAULT_SLOTS, CacheStats, TextureCache
from .views import FrameView, MorphView

#: Most line pairs one morph may use (uniform arrays of the morph shader).
MAX_MORPH_LINES = 64

#: A morph quad covers both frames' crops plus this fraction of their size on each side.
DEFAULT_MORPH_MARGIN = 0.25

_FLOATS_PER_INSTANCE = 10  # x, y, scale, flip sign, crop x, crop y, w, h, layer, crop pixels per texel


#: Octaves a sprite must shrink past a level's own scale before it reads that level:
#: ``floor(log2(1 / scale) - DETAIL_BIAS)``. Bilinear sampling of block means blurs over two
#: texels, so a texel a little under a target pixel is closest to the true picture (measured in
#: ``bench/detail_levels.py``; the table is in docs/renderer.md, "Detail levels").
DETAIL_BIAS = 0.25


def detail_level(scale: float, max_level: int = MAX_DETAIL_LEVEL, bias: float = DETAIL_BIAS) -> int:
    """The detail level a sprite drawn at ``scale`` reads its frames at, from 0 to ``max_level``:
    ``floor(log2(1 / scale) - bias)``; with the default bias a texel covers at most 2**-0.25
    (0.84) target pixels."""
    level = 0
    limit = 2.0 ** -bias
    while level < max_level and scale * (2 << level) <= limit:
        level += 1
    return level


class DrawItem(NamedTuple):
    """One sprite to draw: ``view`` of ``asset`` with its feet at world ``(x, y)``."""

    asset: Any
    view: FrameView | MorphView
    x: float
    y: float
    scale: float = 1.0
    flip: bool = False


@dataclass
class DrawStats:
    """What one :meth:`Renderer.draw` did."""

    sprites: int = 0        #: items that put pixels down (empty frames do not)
    draw_calls: int = 0     #: sprite and morph draw calls (the background not counted)
    uploads: int = 0        #: frames decoded and uploaded
    decode_s: float = 0.0   #: time decoding frames
    upload_s: float = 0.0   #: time writing them into the texture array


class BackgroundImage:
    """A background picture uploaded once (see :meth:`Renderer.background_image`)."""

    def __init__(self, ctx, image):
        img = _as_rgba8(image, "background image")
        h, w = img.shape[:2]
        self.size = (w, h)
        self.texture = ctx.texture((w, h), 4, np.ascontiguousarray(premultiply(img)).tobytes())
        self.texture.repeat_x = False
        self.texture.repeat_y = False

    def release(self) -> None:
        if self.texture is not None:
            self.texture.release()
            self.texture = None


class Renderer:
    """Draws peopletex sprites with one moderngl context.

    Parameters
    ----------
    ctx : moderngl.Context
        A standalone (EGL) context for headless work, or a window's.
    size : (int, int), optional
        Width and height of the renderer's own offscreen framebuffer, the
        default target of :meth:`draw` and :meth:`read_rgba`.
    cache_slots : int, optional
        Full-size frames of each asset kept on the GPU (see
        :class:`TextureCache`; default ``DEFAULT_SLOTS`` or the frame count).
        At detail level L the same memory holds 4**L times as many frames,
        and the level's cache gets that many slots (never more than the
        asset has frames).
    cache_bytes : int, optional
        The most GPU memory each asset's frames may take at each detail
        level in use (default 256 MiB).
    morph_params : MorphParams, optional
        The Beier-Neely weights a, b, p.
    morph_margin : float, optional
        How far beyond the two crops a morph is drawn, as a fraction of
        their size; warped pixels beyond it are cut off.
    max_level : int, optional
        The coarsest detail level sprites drawn small read their frames at
        (:func:`detail_level`; default
        :data:`~peopletex.asset_format.values.MAX_DETAIL_LEVEL`); 0 draws
        every sprite from its full-size crops.
    detail_bias : float, optional
        Octaves past a level's own scale before a sprite reads it (default
        :data:`DETAIL_BIAS`, 0.25, the closest to the true picture as
        measured); larger is sharper, smaller is smoother and cheaper.

    Notes
    -----
    :meth:`draw` sets blending to premultiplied "over" (``ONE,
    ONE_MINUS_SRC_ALPHA``) and turns depth testing and face culling off.
    Everything the renderer makes (programs, textures, buffers) is released
    by :meth:`release`.
    """

    def __init__(self, ctx, size=(640, 480), *, cache_slots: int | None = None, cache_bytes: int | None = None,
                 morph_params: MorphParams = DEFAULT_PARAMS, morph_margin: float = DEFAULT_MORPH_MARGIN,
                 max_level: int = MAX_DETAIL_LEVEL, detail_bias: float = DETAIL_BIAS):
        if not isinstance(morph_params, MorphParams):
            raise TypeError(f"morph_params must be a MorphParams, got {type(morph_params).__name__}")
        if not (math.isfinite(morph_margin) and morph_margin >= 0):
            raise RenderError(f"morph_margin must be a finite number >= 0, got {morph_margin!r}")
        if not is_detail_level(max_level):
            raise RenderError(f"max_level must be a whole number 0..{MAX_DETAIL_LEVEL}, got {max_level!r}")
        if cache_slots is not None and (isinstance(cache_slots, bool) or not isinstance(cache_slots, (int, np.integer))
                                        or cache_slots < 2):
            raise RenderError(f"a texture cache needs at least 2 slots (a morph shows two frames), got {cache_slots!r}")
        if isinstance(detail_bias, bool) or not isinstance(detail_bias, (int, float, np.integer, np.floating)) \
                or not math.isfinite(detail_bias):
            raise RenderError(f"detail_bias must be a finite number of octaves, got {detail_bias!r}")
        self.ctx = ctx
        self.max_level = int(max_level)
        self.detail_bias = float(detail_bias)
        self.morph_params = morph_params
        self.morph_margin = float(morph_margin)
        self.cache_slots = cache_slots
        self.cache_bytes = cache_bytes
        self.programs = ProgramCache(ctx)
        self._caches: dict[tuple[int, int], tuple[Any, TextureCache]] = {}  # (id(asset), level)
        self._quad = ctx.buffer(np.array([0, 0, 1, 0, 0, 1, 1, 1], dtype="f4").tobytes())
        self._instances = None
        self._sprite_vao = None
        self._morph_vaos: dict[tuple[int, MorphParams], tuple[Any, Any]] = {}  # (lines, weights) -> program, vao
        self._morph_uniforms: dict[int, dict] = {}  # id(program) -> the seldom-changing uniforms last set
        self._flat_lines = flat_line_limit(ctx.info)  # morphs with at most this many pairs read them flat
        self._blit_vao = None
        self.framebuffer = None
        self.size = None
        self.resize(size)
        self.last_stats = DrawStats()

    # ----------------------------------------------------------------- targets

    def resize(self, size) -> None:
        """Make the offscreen framebuffer ``size = (width, height)`` (contents are lost)."""
        w, h = _check_size(size)
        if self.size == (w, h) and self.framebuffer is not None:
            return
        self._release_framebuffer()
        color = self.ctx.texture((w, h), 4)
        self.framebuffer = self.ctx.framebuffer(color_attachments=[color])
        self.size = (w, h)

    def _release_framebuffer(self) -> None:
        fbo = self.framebuffer
        if fbo is None:
            return
        if self.ctx.fbo is fbo:
            # moderngl rebinds "the bound framebuffer" after making another
            # one; it must not be a released one.
            (self.ctx.screen or self.ctx.detect_framebuffer(0)).use()
        for att in fbo.color_attachments:
            att.release()
        fbo.release()
        self.framebuffer = None

    def read_rgba(self, premultiplied: bool = False, target=None, size=None) -> np.ndarray:
        """The target's pixels as uint8 (height, width, 4), top row first.

        Parameters
        ----------
        premultiplied : bool
            False (default): straight alpha, as image files hold it.
            True: the premultiplied values the framebuffer holds.
        target : moderngl.Framebuffer, optional
            Default: the renderer's offscreen framebuffer.
        size : (int, int), optional
            Region to read, from the target's top-left; default its size.
        """
        fbo = self.framebuffer if target is None else target
        w, h = _check_size(size if size is not None else fbo.size)
        raw = fbo.read(viewport=(0, 0, w, h), components=4, alignment=1)
        if fbo is self.ctx.screen:
            # moderngl's read() selects GL_COLOR_ATTACHMENT0 as the read buffer even on
            # the default framebuffer, which GL refuses (GL_INVALID_OPERATION) while
            # still reading the back buffer; take that error off the queue here.
            err = self.ctx.error
            if err not in ("GL_NO_ERROR", "GL_INVALID_OPERATION"):
                raise RenderError(f"reading the window's framebuffer failed: {err}")
        img = np.frombuffer(raw, dtype=np.uint8).reshape(h, w, 4)[::-1].copy()
        return img if premultiplied else unpremultiply(img)

    # ------------------------------------------------------------------ assets

    def cache(self, asset, level: int = 0) -> TextureCache:
        """The GPU frame cache of ``asset`` at detail ``level`` (made on first use)."""
        key = (id(asset), int(level))
        entry = self._caches.get(key)
        if entry is None or entry[0] is not asset:
            if entry is not None:  # another asset at a reused id: the old one is gone
                entry[1].release()
            entry = (asset, TextureCache(self.ctx, asset, self._slots_at(asset, level), self.cache_bytes, level))
            self._caches[key] = entry
        return entry[1]

    def _slots_at(self, asset, level: int) -> int | None:
        """Slots of ``asset``'s cache at ``level``: the memory of ``cache_slots`` full-size frames."""
        if level == 0:
            return self.cache_slots
        full = DEFAULT_SLOTS if self.cache_slots is None else self.cache_slots
        return max(2, min(full << (2 * level), len(asset.placements)))

    def cache_stats(self, asset) -> CacheStats:
        """``asset``'s cache counters, summed over its detail levels."""
        total = CacheStats()
        for (key, _), (owner, cache) in self._caches.items():
            if key == id(asset) and owner is asset:
                for name, value in vars(cache.stats).items():
                    setattr(total, name, getattr(total, name) + value)
        return total

    def prefetch(self, asset, frames, scale=1.0) -> int:
        """Begin decoding ``asset``'s ``frames`` for a later draw, on the shared decode pool
        (:meth:`TextureCache.prefetch`): pass what the sprites will show next (``Sprite.upcoming``)
        after each draw, and the next draw finds them decoded. ``scale``, the scale they will be
        drawn at, picks the detail level (:func:`detail_level`): one number for every frame, or
        one per frame. Returns how many decodes began."""
        frames = list(frames)
        scales = [scale] * len(frames) if np.ndim(scale) == 0 else list(scale)
        if len(scales) != len(frames):
            raise RenderError(f"prefetch got {len(frames)} frames but {len(scales)} scales; give one scale, or one per frame")
        by_level: dict[int, list[int]] = {}
        for f, s in zip(frames, scales):
            by_level.setdefault(detail_level(float(s), self.max_level, self.detail_bias), []).append(f)
        return sum(self.cache(asset, level).prefetch(fs) for level, fs in by_level.items())

    def forget(self, asset) -> None:
        """Free ``asset``'s GPU frames at every level (they are uploaded again if drawn later)."""
        for key in [k for k in self._caches if k[0] == id(asset)]:
            self._caches.pop(key)[1].release()

    def background_image(self, image) -> BackgroundImage:
        """Upload a background picture once, to pass to :meth:`draw` every frame.

        ``image`` is uint8 (h, w, 3) RGB or (h, w, 4) straight RGBA; it is
        stretched over the whole target with bilinear filtering.
        """
        bg = BackgroundImage(self.ctx, image)
        bg.texture.filter = (_gl().LINEAR, _gl().LINEAR)
        return bg

    # -------------------------------------------------------------------- draw

    def draw(self, items, background=(0.0, 0.0, 0.0, 0.0), target=None, size=None) -> DrawStats:
        """Draw ``items`` over ``background`` into ``target``.

        Parameters
        ----------
        items : iterable of DrawItem or tuples ``(asset, view, x, y[, scale[, flip]])``
            ``view`` is a :class:`FrameView` or :class:`MorphView`; drawn in order.
        background : colour, image, BackgroundImage or None
            A colour: 3 or 4 floats in [0, 1], straight alpha. An image:
            uint8 (h, w, 3 or 4), uploaded for this call only (pass a
            :meth:`background_image` to upload once). None: draw over what
            the target holds.
        target : moderngl.Framebuffer, optional
            Default: the offscreen framebuffer. A window passes ``ctx.screen``.
        size : (int, int), optional
            Target size in pixels; default ``target.size`` (a window passes
            its framebuffer size after a resize).

        Returns
        -------
        DrawStats
            Also kept as :attr:`last_stats`.
        """
        gl = _gl()
        ctx = self.ctx
        fbo = self.framebuffer if target is None else target
        width, height = _check_size(size if size is not None else fbo.size)
        items = [_as_item(it, i) for i, it in enumerate(items)]

        fbo.use()
        fbo.viewport = (0, 0, width, height)
        ctx.disable(gl.DEPTH_TEST | gl.CULL_FACE)
        ctx.enable(gl.BLEND)
        ctx.blend_func = gl.ONE, gl.ONE_MINUS_SRC_ALPHA
        ctx.blend_equation = gl.FUNC_ADD
        self._draw_background(background, fbo)

        stats = DrawStats()
        before = {}
        groups = self._plan(items, before)
        layers_all = {}
        for cache, frames in _frames_by_cache(groups).values():
            live = {f for f in frames if not cache.is_empty(f)}
            if len(live) <= cache.capacity:
                layers_all[id(cache)] = cache.prepare(frames)
        for kind, cache, group in groups:
            layers = layers_all.get(id(cache))
            if layers is None:
                layers = cache.prepare(_group_frames(kind, group))
            if kind == "frames":
                n = self._draw_frames(cache, group, layers, (width, height))
            else:
                n = self._draw_morph(cache, group[0], layers, (width, height))
            stats.sprites += n
            stats.draw_calls += 1 if n else 0
        for cache, s0 in before.values():
            s1 = cache.stats
            stats.uploads += s1.uploads - s0.uploads
            stats.decode_s += s1.decode_s - s0.decode_s
            stats.upload_s += s1.upload_s - s0.upload_s
        self.last_stats = stats
        return stats

    def _plan(self, items, before):
        """Items -> draw groups ``(kind, cache, items)``: runs of frame items of one asset at one
        detail level that fit its cache, and lone morphs."""
        groups = []
        live: set[int] = set()  # distinct non-empty frames of the last frame group
        for it in items:
            cache = self.cache(it.asset, detail_level(it.scale, self.max_level, self.detail_bias))
            if id(cache) not in before:
                before[id(cache)] = (cache, _copy_stats(cache.stats))
            if isinstance(it.view, MorphView):
                # The end weights are the end frames: draw them as still frames
                # (exactly the same pixels, and instanced with their neighbours).
                v = it.view
                if v.t <= 0.0:
                    it = it._replace(view=FrameView(v.frame_a, v.mirrored))
                elif v.t >= 1.0:
                    it = it._replace(view=FrameView(v.frame_b, v.mirrored != v.mirror_b))
                else:
                    groups.append(("morph", cache, [it]))
                    continue
            last = groups[-1] if groups else None
            f = it.view.frame
            new = () if cache.is_empty(f) or f in live else (f,)
            if last is not None and last[0] == "frames" and last[1] is cache:
                if len(live) + len(new) <= cache.capacity:
                    last[2].append(it)
                    live.update(new)
                    continue
            groups.append(("frames", cache, [it]))
            live = set() if cache.is_empty(f) else {f}
        return groups

    def _draw_background(self, background, fbo) -> None:
        if background is None:
            return
        if isinstance(background, BackgroundImage):
            self._blit(background.texture)
            return
        if isinstance(background, np.ndarray) and background.ndim == 3:
            bg = self.background_image(background)
            try:
                self._blit(bg.texture)
            finally:
                bg.release()
            return
        r, g, b, a = _check_colour(background)
        fbo.clear(r * a, g * a, b * a, a)

    def _blit(self, texture) -> None:
        gl = _gl()
        prog = self.programs.get("blit.vert", "blit.frag")
        if self._blit_vao is None:
            self._blit_vao = self.ctx.vertex_array(prog, [])
        prog["u_image"].value = 1
        texture.use(1)
        self.ctx.disable(gl.BLEND)  # the background replaces what was there
        try:
            self._blit_vao.render(gl.TRIANGLES, vertices=3)
        finally:
            self.ctx.enable(gl.BLEND)

    def _draw_frames(self, cache: TextureCache, group, layers, target_size) -> int:
        placements = np.asarray(cache.asset.placements)
        anchors = np.asarray(cache.asset.anchors)
        rows = []
        for it in group:
            f = it.view.frame
            x, y, w, h = (float(v) for v in placements[f])
            if w == 0 or h == 0:
                continue
            fx, fy = float(anchors[f, 2]), float(anchors[f, 3])
            flip = bool(it.flip) != bool(it.view.mirrored)
            rows.append((it.x, it.y, it.scale, -1.0 if flip else 1.0, x - fx, y - fy, w, h, layers[f], cache.texel))
        if not rows:
            return 0
        data = np.asarray(rows, dtype="f4")
        prog = self.programs.get("sprite.vert", "sprite.frag")
        self._ensure_instances(prog, data.nbytes)
        self._instances.write(data.tobytes())
        prog["u_target_size"].value = tuple(float(v) for v in target_size)
        prog["u_frames"].value = 0
        cache.use(0)
        self._sprite_vao.render(_gl().TRIANGLE_STRIP, vertices=4, instances=len(rows))
        return len(rows)

    def _ensure_instances(self, prog, nbytes: int) -> None:
        if self._instances is not None and self._instances.size >= nbytes:
            return
        cap = 64 * _FLOATS_PER_INSTANCE * 4
        while cap < nbytes:
            cap *= 2
        if self._sprite_vao is not None:
            self._sprite_vao.release()
        if self._instances is not None:
            self._instances.release()
        self._instances = self.ctx.buffer(reserve=cap, dynamic=True)
        self._sprite_vao = self.ctx.vertex_array(
            prog,
            [(self._quad, "2f", "in_corner"), (self._instances, "4f 4f 2f/i", "in_place", "in_crop", "in_texture")],
        )

    def _draw_morph(self, cache: TextureCache, item: DrawItem, layers, target_size) -> int:
        view = item.view
        asset = cache.asset
        placements = np.asarray(asset.placements)
        anchors = np.asarray(asset.anchors)
        fa, fb = view.frame_a, view.frame_b
        # Plain floats: a morph's set-up is a few dozen numbers, where numpy's per-call cost would
        # be most of the renderer's time in a crowd of morphing sprites.
        xa, ya, wa, ha = (float(v) for v in placements[fa])
        xb, yb, wb, hb = (float(v) for v in placements[fb])
        feet_ax, feet_ay = (float(v) for v in anchors[fa, 2:4])
        feet_bx, feet_by = (float(v) for v in anchors[fb, 2:4])
        crop_a = (xa - feet_ax, ya - feet_ay)
        crop_b = (xb - feet_bx, yb - feet_by)
        # Each frame with a crop, and the crop's rectangle relative to the feet.
        framed = []
        if wa > 0 and ha > 0:
            framed.append(("a", (crop_a[0], crop_a[1], crop_a[0] + wa, crop_a[1] + ha)))
        if wb > 0 and hb > 0:
            if view.mirror_b:  # frame b's crop, mirrored about its feet
                framed.append(("b", (-(crop_b[0] + wb), crop_b[1], -crop_b[0], crop_b[1] + hb)))
            else:
                framed.append(("b", (crop_b[0], crop_b[1], crop_b[0] + wb, crop_b[1] + hb)))
        if not framed:
            return 0
        lines = np.asarray(view.lines, dtype=np.float64)
        if lines.size == 0:
            lines = lines.reshape(0, 8)
        if lines.ndim != 2 or lines.shape[1] != 8:
            raise AssetError(f"morph lines must have shape (L, 8), got {lines.shape}")
        if not np.isfinite(lines).all():
            raise AssetError(f"a morph from frame {fa} to {fb} has a line with a non-finite coordinate")
        if len(lines) > MAX_MORPH_LINES:
            raise AssetError(
                f"a morph from frame {fa} to {fb} has {len(lines)} line pairs; "
                f"the renderer takes at most {MAX_MORPH_LINES}: bake with fewer morph lines"
            )
        # Pairs with a line too short to warp along are left out for both frames (the reference's rule),
        # here rather than in the shader, whose loop then runs a count fixed when it is compiled.
        rel_a, rel_b, mid = placed_pairs(lines.tolist(), (feet_ax, feet_ay), (feet_bx, feet_by), float(view.t))
        # The quad: both crops (and the blended lines), plus a margin.
        x0 = min([box[0] for _, box in framed] + [v for m in mid for v in m[0::2]])
        y0 = min([box[1] for _, box in framed] + [v for m in mid for v in m[1::2]])
        x1 = max([box[2] for _, box in framed] + [v for m in mid for v in m[0::2]])
        y1 = max([box[3] for _, box in framed] + [v for m in mid for v in m[1::2]])
        m = 1.0 + self.morph_margin * max(x1 - x0, y1 - y0)
        rect = (x0 - m, y0 - m, x1 + m, y1 + m)
        # Within that quad, the morph draws only near the crops, as far out as the warp can carry
        # a sample: the fragments beyond would all be transparent, and software GL pays for each.
        rect = morph_support(rect, framed, rel_a, rel_b, mid, cache.texel)

        n_lines = len(mid)
        flat = 0 < n_lines <= self._flat_lines  # the lines as flat inputs (else uniforms: see morph.frag)
        key = (n_lines, self.morph_params)  # the weights' exponents are compiled in (see _morph_defines)
        made = self._morph_vaos.get(key)
        if made is None:
            prog = self.programs.get("morph.vert", "morph.frag", self._morph_defines(n_lines, flat))
            prog["u_frames"].value = 0
            made = (prog, self.ctx.vertex_array(prog, [(self._quad, "2f", "in_corner")]))
            self._morph_vaos[key] = made
        prog, vao = made
        # Uniforms that seldom change are set only when they do (per program: two keys may share one).
        last = self._morph_uniforms.setdefault(id(prog), {})
        if last.get("target") != target_size:
            prog["u_target_size"].value = (float(target_size[0]), float(target_size[1]))
            last["target"] = target_size
        if n_lines and last.get("weights") != self.morph_params:  # with no lines, the program has no weights
            prog["u_weights"].value = (self.morph_params.a, self.morph_params.b, self.morph_params.p)
            last["weights"] = self.morph_params
        flip = bool(item.flip) != bool(view.mirrored)
        prog["u_place"].value = (float(item.x), float(item.y), float(item.scale), -1.0 if flip else 1.0)
        prog["u_rect"].value = tuple(float(v) for v in rect)
        if flat:  # their constants
            prog["u_lines"].write(np.array(line_constants(mid, rel_a, rel_b, self.morph_params.p), "f4").tobytes())
        elif n_lines:  # the lines as they are
            prog["u_lines"].write(np.array([v for row in zip(mid, rel_a, rel_b) for v in row], "f4").tobytes())
        prog["u_crops"].value = (crop_a[0], crop_a[1], crop_b[0], crop_b[1])
        prog["u_sizes"].value = cache.size_of(fa) + cache.size_of(fb)
        prog["u_layers"].value = (int(layers[fa]), int(layers[fb]))
        prog["u_blend"].value = (float(view.t), float(cache.texel), -1.0 if view.mirror_b else 1.0)
        cache.use(0)
        vao.render(_gl().TRIANGLE_STRIP, vertices=4)
        return 1

    def _morph_defines(self, n_lines: int, flat: bool) -> dict:
        """The morph program's #defines: its line count and line arrays' size, whether the lines are
        flat inputs, and the weight's exponents where they have a cheaper exact form
        (``line_weight`` in ``morph.frag``)."""
        defines = {"LINE_COUNT": n_lines, "LINE_VEC4S": max(1, (LINE_VEC4 if flat else UNIFORM_LINE_VEC4) * n_lines)}
        if flat:
            defines["LINES_FLAT"] = 1
        if self.morph_params.b == 2.0:
            defines["MORPH_SQUARE"] = 1
        if self.morph_params.p == 0.5 and not flat:
            defines["MORPH_ROOT_LENGTH"] = 1
        return defines

    # ----------------------------------------------------------------- upkeep

    def release(self) -> None:
        """Free every GPU object this renderer made."""
        for _, cache in self._caches.values():
            cache.release()
        self._caches.clear()
        for vao in [v for _, v in self._morph_vaos.values()] + [self._sprite_vao, self._blit_vao]:
            if vao is not None:
                vao.release()
        self._morph_vaos.clear()
        self._morph_uniforms.clear()
        self._sprite_vao = self._blit_vao = None
        for buf in (self._instances, self._quad):
            if buf is not None:
                buf.release()
        self._instances = self._quad = None
        self._release_framebuffer()
        self.programs.release()

    def __enter__(self) -> Renderer:
        return self

    def __exit__(self, *exc) -> None:
        self.release()


# ---------------------------------------------------------------------- helpers

#: vec4 vertex outputs the morph uses besides its lines: the point, the five flat values
#: (``morph.vert``), and the position, which some drivers count among the outputs.
_MORPH_OUTPUTS = 7


#: vec4 a morph's line pair takes as flat inputs (:func:`line_constants`), and as uniforms (its
#: in-between line and its line in each frame).
LINE_VEC4 = 6
UNIFORM_LINE_VEC4 = 3


def flat_line_limit(info) -> int:
    """The most line pairs a morph hands from its vertex to its fragment shader as flat inputs
    (``LINES_FLAT`` in ``morph.frag``: :data:`LINE_VEC4` vec4 a pair), from the context's ``info``:
    what both the vertex outputs and the fragment inputs hold, less the morph's other outputs.
    Morphs with more pairs read them from uniforms."""
    comps = min(int(info.get("GL_MAX_VERTEX_OUTPUT_COMPONENTS") or 64),
                int(info.get("GL_MAX_FRAGMENT_INPUT_COMPONENTS") or 64))
    return max(0, (comps // 4 - _MORPH_OUTPUTS) // LINE_VEC4)


def line_constants(mid, rel_a, rel_b, p: float) -> list[float]:
    """What ``morph.frag`` reads of each usable line pair (:func:`placed_pairs`): the terms of
    :func:`~peopletex.runtime.morph_reference.pair_map` and of the weight that do not depend on the
    point, :data:`LINE_VEC4` vec4 a pair, flattened::

        P, E / |E|^2        (E = Q - P, the in-between line)
        perp(E) / |E|, Q
        P'a, E'a            (the line in frame a)
        perp(E'a) / |E'a|, P'b
        E'b, perp(E'b) / |E'b|
        |E|^p, 0, 0, 0

    so that ``u = (X - P) . E / |E|^2``, ``v = (X - P) . perp(E) / |E|`` and
    ``X' = P' + u E' + v perp(E') / |E'|`` with ``perp(x, y) = (-y, x)``.
    """
    out: list[float] = []
    for (px, py, qx, qy), (ax, ay, aqx, aqy), (bx, by, bqx, bqy) in zip(mid, rel_a, rel_b):
        ex, ey = qx - px, qy - py
        eax, eay = aqx - ax, aqy - ay
        ebx, eby = bqx - bx, bqy - by
        length, la, lb = math.hypot(ex, ey), math.hypot(eax, eay), math.hypot(ebx, eby)
        out += [px, py, ex / (length * length), ey / (length * length),
                -ey / length, ex / length, qx, qy,
                ax, ay, eax, eay,
                -eay / la, eax / la, bx, by,
                ebx, eby, -eby / lb, ebx / lb,
                length ** p, 0.0, 0.0, 0.0]
    return out


def placed_pairs(lines, feet_a, feet_b, t: float) -> tuple[list, list, list]:
    """A morph's usable line pairs relative to each frame's feet, and the lines between them at
    ``t``: ``usable_pairs(*relative_lines(lines, feet_a, feet_b), interpolate_lines(...))`` of
    :mod:`~peopletex.runtime.morph_reference`, in plain floats (lists of ``(x0, y0, x1, y1)``).

    ``lines`` are rows ``(ax0, ay0, ax1, ay1, bx0, by0, bx1, by1)`` (the asset's (L, 8), as a list).
    A morph's set-up is a few dozen numbers, where numpy's cost per call would be most of the
    renderer's time in a crowd of morphing sprites.
    """
    (fax, fay), (fbx, fby) = feet_a, feet_b
    u = 1.0 - t
    rel_a, rel_b, mid = [], [], []
    for ax0, ay0, ax1, ay1, bx0, by0, bx1, by1 in lines:
        a = (ax0 - fax, ay0 - fay, ax1 - fax, ay1 - fay)
        b = (bx0 - fbx, by0 - fby, bx1 - fbx, by1 - fby)
        m = (u * a[0] + t * b[0], u * a[1] + t * b[1], u * a[2] + t * b[2], u * a[3] + t * b[3])
        if (math.hypot(a[2] - a[0], a[3] - a[1]) >= MIN_LINE_LENGTH  # (false for NaN, as in usable_pairs)
                and math.hypot(b[2] - b[0], b[3] - b[1]) >= MIN_LINE_LENGTH
                and math.hypot(m[2] - m[0], m[3] - m[1]) >= MIN_LINE_LENGTH):
            rel_a.append(a)
            rel_b.append(b)
            mid.append(m)
    return rel_a, rel_b, mid


def max_displacement(mid, src, points) -> float:
    """The largest distance any one line pair carries any of ``points`` (a few (x, y)): ``|X' - X|``
    with X' where the pair's line in the in-between image (``mid``) and in the source frame
    (``src``), each a sequence of usable pairs' ``(x0, y0, x1, y1)``, take it
    (:func:`~peopletex.runtime.morph_reference.pair_map`, the shader's formula, here in plain
    floats).

    Each pair's X' - X is an affine function of X, and the shader's warp is a weighted mean of
    them with positive weights, so over a rectangle the warp never moves a point further than
    this is at the rectangle's corners.
    """
    far = 0.0
    for (px, py, qx, qy), (spx, spy, sqx, sqy) in zip(mid, src):
        ex, ey = qx - px, qy - py
        sex, sey = sqx - spx, sqy - spy
        length = math.hypot(ex, ey)
        slength = math.hypot(sex, sey)
        if length < MIN_LINE_LENGTH or slength < MIN_LINE_LENGTH:
            continue
        for x, y in points:
            rx, ry = x - px, y - py
            u = (rx * ex + ry * ey) / (length * length)
            v = (rx * -ey + ry * ex) / length  # perp(E) = (-ey, ex)
            mx = spx + u * sex + v * -sey / slength
            my = spy + u * sey + v * sex / slength
            far = max(far, math.hypot(mx - x, my - y))
    return far


def morph_support(quad, framed, lines_a, lines_b, mid, texel: int = 1) -> tuple:
    """The part of ``quad`` (x0, y0, x1, y1) where a morph can draw anything.

    ``framed`` lists each frame with a crop, ``("a" or "b", its rectangle in the quad's
    coordinates)``; ``lines_a``, ``lines_b``, ``mid`` are the usable pairs (:func:`placed_pairs`).
    A fragment shows frame a where its warped point lands within one texel
    (``texel`` crop pixels at the frames' detail level) of frame a's crop (bilinear sampling
    reaches one texel out), and likewise b; every other fragment is transparent. So the support
    is each crop grown by the most the warp can move a point inside the quad
    (:func:`max_displacement`, at the quad's corners), plus one texel and one pixel.
    """
    qx0, qy0, qx1, qy1 = quad
    corners = ((qx0, qy0), (qx1, qy0), (qx0, qy1), (qx1, qy1))
    box = None
    for which, (x0, y0, x1, y1) in framed:
        reach = 1.0 + texel + max_displacement(mid, lines_a if which == "a" else lines_b, corners)
        # Out to whole pixels: a quad's corners move where its fragments interpolate between them.
        grown = (math.floor(x0 - reach), math.floor(y0 - reach), math.ceil(x1 + reach), math.ceil(y1 + reach))
        box = grown if box is None else (min(box[0], grown[0]), min(box[1], grown[1]),
                                         max(box[2], grown[2]), max(box[3], grown[3]))
    if box is None:
        return quad
    return (max(qx0, box[0]), max(qy0, box[1]), min(qx1, box[2]), min(qy1, box[3]))


def _gl():
    import moderngl

    return moderngl


def _check_size(size) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in size)
    except (TypeError, ValueError):
        raise RenderError(f"size must be (width, height), got {size!r}") from None
    if w < 1 or h < 1:
        raise RenderError(f"size must be at least 1x1 pixels, got {w}x{h}")
    return w, h


def _check_colour(colour) -> tuple[float, float, float, float]:
    try:
        vals = [float(v) for v in colour]
    except (TypeError, ValueError):
        raise RenderError(f"background must be a colour (3 or 4 floats in [0, 1]), an image or None; got {colour!r}") from None
    if len(vals) == 3:
        vals.append(1.0)
    if len(vals) != 4 or not all(0.0 <= v <= 1.0 for v in vals):
        raise RenderError(f"a background colour is 3 or 4 floats in [0, 1] (straight alpha), got {colour!r}")
    return tuple(vals)


def _as_rgba8(image, what: str) -> np.ndarray:
    img = np.asarray(image)
    if img.dtype != np.uint8 or img.ndim != 3 or img.shape[2] not in (3, 4) or 0 in img.shape:
        raise RenderError(f"{what} must be uint8 (h, w, 3) RGB or (h, w, 4) RGBA, got {img.dtype} {img.shape}")
    if img.shape[2] == 3:
        img = np.concatenate([img, np.full(img.shape[:2] + (1,), 255, np.uint8)], axis=2)
    return img


def _as_item(item, index: int) -> DrawItem:
    if not isinstance(item, DrawItem):
        try:
            item = DrawItem(*item)
        except TypeError:
            raise TypeError(
                f"draw item {index} must be (asset, view, x, y[, scale[, flip]]), got {item!r}"
            ) from None
    if not isinstance(item.view, (FrameView, MorphView)):
        raise TypeError(f"draw item {index}: view must be a FrameView or MorphView, got {type(item.view).__name__}")
    for name in ("x", "y", "scale"):
        v = getattr(item, name)
        if not isinstance(v, (int, float, np.integer, np.floating)) or not math.isfinite(v):
            raise RenderError(f"draw item {index}: {name} must be a finite number, got {v!r}")
    if item.scale <= 0:
        raise RenderError(f"draw item {index}: scale must be > 0, got {item.scale!r}")
    if isinstance(item.view, MorphView) and not 0.0 <= item.view.t <= 1.0:
        raise RenderError(f"draw item {index}: morph weight t must be in [0, 1], got {item.view.t!r}")
    n = int(np.asarray(item.asset.placements).shape[0])
    frames = (item.view.frame,) if isinstance(item.view, FrameView) else (item.view.frame_a, item.view.frame_b)
    for f in frames:
        if not 0 <= f < n:
            raise AssetError(f"draw item {index}: frame {f} is not in the asset (it has frames 0..{n - 1})")
    return item._replace(x=float(item.x), y=float(item.y), scale=float(item.scale), flip=bool(item.flip))


def _group_frames(kind: str, group) -> list[int]:
    if kind == "morph":
        return [group[0].view.frame_a, group[0].view.frame_b]
    return [it.view.frame for it in group]


def _frames_by_cache(groups) -> dict[int, tuple[TextureCache, list[int]]]:
    out: dict[int, tuple[TextureCache, list[int]]] = {}
    for kind, cache, group in groups:
        out.setdefault(id(cache), (cache, []))[1].extend(_group_frames(kind, group))
    return out


def _copy_stats(s):
    from dataclasses import replace

    return replace(s)
