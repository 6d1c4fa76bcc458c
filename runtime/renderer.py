"""Draw sprites, still frames and Beier-Neely morphs, with moderngl.

:class:`Renderer` draws a list of :class:`DrawItem` (asset, view, x, y,
scale, flip) over a background colour or image into a framebuffer, in list
order (later items over earlier ones), with premultiplied alpha. Each run of
consecutive items of one asset at one detail level, still frames and morphs
alike, is one instanced draw call (``shaders/batch.vert``, ``batch.frag``): GL
blends the primitives of one draw in order, so the picture is that of drawing
the items one by one. A frame's plan (levels, caches, instance values, the
morphs' line pairs and quads) is worked out in numpy over all items
(:mod:`~peopletex.runtime.draw_batch`, :mod:`~peopletex.runtime.morph_geometry`).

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
``docs/renderer.md``; the numpy reference the shaders are held to is ``tests/reference_morph.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from ..asset_format.image_codecs import level_size
from ..asset_format.values import MAX_DETAIL_LEVEL, is_detail_level
from ..errors import RenderError
from .morph_params import (
    DEFAULT_PARAMS,
    MIN_LINE_LENGTH,
    MorphParams,
    premultiply,
    unpremultiply,
)
from .shader_loader import ProgramCache
from .texture_cache import DEFAULT_SLOTS, CacheStats, TextureCache
from .draw_batch import Columns, DrawItem, ViewTable, item_columns
from .morph_cache import PAIR_FLOATS, LineStore, MorphTemplates, StoreFull
from .morph_flows_gpu import FlowTextures, flow_support
from .morph_batch import morph_setup
from .morph_geometry import MAX_MORPH_LINES, PAIR_VEC4, stack_lines
from .views import FrameView, MorphView  # noqa: F401  (the views a DrawItem holds)

#: A morph quad covers both frames' crops plus this fraction of their size on each side.
DEFAULT_MORPH_MARGIN = 0.25

# One instance of batch.vert: 14 floats (in_place, in_rect, in_crops, in_blend) and 8 ints (in_sizes, in_info).
_BATCH_FLOATS = 14
_BATCH_INTS = 8
_BATCH_BYTES = 4 * (_BATCH_FLOATS + _BATCH_INTS)
_PAIRS_PER_ROW = 64  # line pairs per row of the line texture

#: A run of instances whose share of morphs is at least this draws with the morphs' first line pairs
#: as flat inputs (``FLAT_PAIRS`` in ``shaders/batch.frag``): a morph's fragments then read them
#: faster than from the line texture, but software GL sets up every flat input of every triangle of
#: the run on the drawing thread, still frames' too. Chosen by ``bench/render.py``'s table in
#: docs/renderer.md ("Batches").
FLAT_MORPH_SHARE = 0.5

#: A run of still frames and morphs is checked for still frames that can be drawn first, in the
#: still-frame program (``Renderer._split_run``), where its morphs times its still frames are at
#: most this many box pairs a step, for at most this many steps; otherwise it is one draw.
SPLIT_CHECK_PAIRS = 20_000
SPLIT_CHECK_STEPS = 4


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
    use_flows : bool, optional
        Draw a morph whose frame pair has a baked flow (``asset.morph_flows``)
        with the flow instead of its lines (default True; False draws every
        morph with its lines).

    Notes
    -----
    :meth:`draw` sets blending to premultiplied "over" (``ONE,
    ONE_MINUS_SRC_ALPHA``) and turns depth testing and face culling off.
    Everything the renderer makes (programs, textures, buffers) is released
    by :meth:`release`.
    """

    def __init__(self, ctx, size=(640, 480), *, cache_slots: int | None = None, cache_bytes: int | None = None,
                 morph_params: MorphParams = DEFAULT_PARAMS, morph_margin: float = DEFAULT_MORPH_MARGIN,
                 max_level: int = MAX_DETAIL_LEVEL, detail_bias: float = DETAIL_BIAS, use_flows: bool = True):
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
        self.use_flows = bool(use_flows)
        self.cache_slots = cache_slots
        self.cache_bytes = cache_bytes
        self.programs = ProgramCache(ctx)
        self._caches: dict[tuple[int, int], tuple[Any, TextureCache]] = {}  # (id(asset), level)
        self._quad = ctx.buffer(np.array([0, 0, 1, 0, 0, 1, 1, 1], dtype="f4").tobytes())
        self._batch_vaos: dict[tuple[int, int], tuple[Any, Any]] = {}  # (program, run) -> instances, vao
        self._lines_tex = None  # the line store's rows: the morphs' line constants (batch.vert)
        self._views = ViewTable()  # every view drawn, by identity (item_columns)
        self._templates: dict[tuple[int, int], MorphTemplates] = {}  # (id(asset), level) -> its morphs kept
        self._store = LineStore()  # the kept morphs' constants, then the frame's others
        self._morph_setting = None  # what the kept morphs were worked out with
        self._tables: dict[int, tuple[Any, np.ndarray, np.ndarray]] = {}  # id(asset) -> asset, placements, anchors
        self._flows: dict[int, tuple[Any, FlowTextures | None]] = {}  # id(asset) -> asset, its flows on the GPU
        self._flat_lines = flat_line_limit(ctx.info)  # a morph's first pairs, read as flat inputs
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
        self._tables.pop(id(asset), None)
        for key in [k for k in self._templates if k[0] == id(asset)]:
            del self._templates[key]
        entry = self._flows.pop(id(asset), None)
        if entry is not None and entry[1] is not None:
            entry[1].release()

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
        cols = item_columns(items, self._views)
        plan = self._plan(cols)  # every check before anything is drawn

        fbo.use()
        fbo.viewport = (0, 0, width, height)
        ctx.disable(gl.DEPTH_TEST | gl.CULL_FACE)
        ctx.enable(gl.BLEND)
        ctx.blend_func = gl.ONE, gl.ONE_MINUS_SRC_ALPHA
        ctx.blend_equation = gl.FUNC_ADD
        self._draw_background(background, fbo)
        stats = self._draw_plan(plan, (width, height))
        self.last_stats = stats
        return stats

    # ---------------------------------------------------------------- planning

    def _frame_tables(self, assets) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The assets' frames stacked, worked out once an asset: each frame's crop's top-left
        relative to its feet, its crop's size and its feet (source pixels; (F, 6) float64: crop x,
        y, w, h, feet x, y), whether it has a crop, its size at each detail level ((levels, F, 2)
        int32, ``level_size``), and each asset's first row."""
        tables = []
        for a in assets:
            entry = self._tables.get(id(a))
            if entry is None or entry[0] is not a:
                placements = np.asarray(a.placements, dtype=np.float64).reshape(-1, 4)
                feet = np.asarray(a.anchors, dtype=np.float64).reshape(-1, 4)[:, 2:4]
                table = np.concatenate([placements[:, :2] - feet, placements[:, 2:4], feet], axis=1)
                w, h = placements[:, 2].astype(np.int64), placements[:, 3].astype(np.int64)
                sizes = np.stack([np.stack(level_size(w, h, lv), axis=1) for lv in range(MAX_DETAIL_LEVEL + 1)])
                entry = (a, table, (placements[:, 2] > 0) & (placements[:, 3] > 0), sizes.astype(np.int32))
                self._tables[id(a)] = entry
            tables.append(entry)
        if len(tables) == 1:
            return tables[0][1], tables[0][2], tables[0][3], np.zeros(1, np.int64)
        offsets = np.cumsum([0] + [len(e[1]) for e in tables[:-1]]).astype(np.int64)
        return (np.concatenate([e[1] for e in tables]), np.concatenate([e[2] for e in tables]),
                np.concatenate([e[3] for e in tables], axis=1), offsets)

    def _flow_textures(self, asset) -> FlowTextures | None:
        """``asset``'s baked morph flows on the GPU (uploaded on first use), or None without any."""
        if not self.use_flows:
            return None
        entry = self._flows.get(id(asset))
        if entry is None or entry[0] is not asset:
            flows = getattr(asset, "morph_flows", None)
            entry = (asset, FlowTextures(self.ctx, flows) if flows is not None and len(flows) else None)
            self._flows[id(asset)] = entry
        return entry[1]

    def _plan(self, cols: Columns) -> _Plan | None:
        """One frame's batched draw, worked out in arrays over all items: each item's detail level
        and cache, its instance values, the morphs' quads and line pairs (kept from frame to frame
        for views of this renderer's :class:`ViewTable`), and the runs of items that share a cache
        (one draw call each, in list order)."""
        if len(cols) == 0:
            return None
        keep = cols.views is self._views
        setting = (self._views.generation, self.morph_margin, self.morph_params, self.use_flows)
        if setting != self._morph_setting:  # codes of another generation, or other morph settings
            self._forget_morphs()
            self._morph_setting = setting
        try:
            return self._plan_items(cols, keep)
        except StoreFull:  # the kept morphs fill the line store: begin again
            self._forget_morphs()
        try:
            return self._plan_items(cols, keep)
        except StoreFull:  # this frame's morphs alone pass the bound: keep none
            self._forget_morphs()
            return self._plan_items(cols, False)

    def _plan_items(self, cols: Columns, keep: bool) -> _Plan | None:
        level = self._levels(cols.scale)
        table, live, sizes, offsets = self._frame_tables(cols.assets)
        if len(cols.assets) == 1:
            ga, gb = cols.frame_a, cols.frame_b
        else:
            first = offsets.take(cols.asset)
            ga, gb = first + cols.frame_a, first + cols.frame_b
        live_a = live.take(ga)
        live_b = live.take(gb) & cols.morph
        drawn = live_a | live_b  # empty frames (no person) draw nothing
        if not drawn.all():
            kept = np.flatnonzero(drawn)
            if len(kept) == 0:
                return None
            cols = cols.take(kept)
            level, ga, gb, live_a, live_b = (v.take(kept) for v in (level, ga, gb, live_a, live_b))
        at = _Placed(level, np.left_shift(1, level).astype(np.float64), table, sizes, ga, gb, live_a, live_b)
        made = self._kept_instances(cols, at, offsets) if keep else None
        floats, ints = made if made is not None else _instances(cols, at)
        self._store.begin_frame()
        flows = self._place_morphs(cols, at, floats, ints, keep, made is not None)
        caches, whole, runs = self._runs(cols, level, live_a, live_b)
        return _Plan(caches, whole, runs, floats, ints, cols.frame_a, cols.frame_b, live_a, live_b, at.texel,
                     {kk: flows.get(kk // (MAX_DETAIL_LEVEL + 1)) for kk in caches})

    def _kept_instances(self, cols: Columns, at: _Placed, offsets) -> tuple[np.ndarray, np.ndarray] | None:
        """:func:`_instances` from each view's values kept by view code (``MorphTemplates.base``),
        those of views new to them worked out (``_view_instances``) and kept; None where the items
        are of more than one asset or level."""
        level = int(at.level[0])
        a = cols.asset[0]
        if not ((at.level == level).all() and (len(cols.assets) == 1 or (cols.asset == a).all())):
            return None
        tpl = self._morph_templates(cols.assets[a], level)
        code = cols.view
        new = tpl.unbased(code)
        if len(new):
            v = cols.views.arrays
            first = offsets[a]
            fa, fb = first + v["frame_a"][new], first + v["frame_b"][new]
            tpl.set_base(new, *_view_instances(v["morph"][new], v["t"][new], v["mirrored"][new], v["mirror_b"][new],
                                               at.table.take(fa, axis=0), at.table.take(fb, axis=0),
                                               at.sizes[level].take(fa, axis=0), at.sizes[level].take(fb, axis=0)))
        floats, ints = tpl.base(code)
        floats[:, 0] = cols.x
        floats[:, 1] = cols.y
        floats[:, 2] = cols.scale
        floats[:, 3] = np.where(cols.flip, -floats[:, 3], floats[:, 3])
        return floats, ints

    def _levels(self, scale: np.ndarray) -> np.ndarray:
        """Each item's detail level (:func:`detail_level`)."""
        s0 = float(scale[0])
        if (scale == s0).all():  # one scale (a crowd drawn alike): one level
            return np.full(len(scale), detail_level(s0, self.max_level, self.detail_bias), np.int64)
        level = np.zeros(len(scale), np.int64)
        limit = 2.0 ** -self.detail_bias
        for lv in range(self.max_level):  # detail_level(): the levels a scale passes, one by one
            level += scale * (2 << lv) <= limit
        return level

    def _forget_morphs(self) -> None:
        self._templates.clear()
        self._store.clear()

    def _morph_templates(self, asset, level: int) -> MorphTemplates:
        key = (id(asset), level)
        tpl = self._templates.get(key)
        if tpl is None or tpl.asset is not asset:
            tpl = self._templates[key] = MorphTemplates(asset, _BATCH_FLOATS, _BATCH_INTS)
        return tpl

    def _place_morphs(self, cols: Columns, at: _Placed, floats, ints, keep: bool, based: bool = False) -> dict:
        """The morphs' quads, pair counts and first rows in the line store, into the instances:
        kept ones looked up by view, new ones worked out together (and kept where their lines
        cannot change), the rest written after the kept rows; ``based``: the instances came from
        the views' kept values (``_kept_instances``), which hold the kept morphs' already. Returns
        each asset's flows (by index in ``cols.assets``) where it has any."""
        mi = np.flatnonzero(cols.morph)
        flow_tex: dict[int, FlowTextures] = {}
        if not len(mi):
            return flow_tex
        group = cols.asset.take(mi) * (MAX_DETAIL_LEVEL + 1) + at.level.take(mi)
        groups = [int(group[0])] if (group == group[0]).all() else np.unique(group).tolist()
        view = cols.view if keep else np.arange(len(cols))  # (without the table: each item its own)
        todo = mi[ints[mi, 6] == -1] if based else mi  # (based: one asset and level, so one group)
        later = []  # (items, quads, counts, first rows among their constants, constants) not kept
        for kk in groups:
            sel = todo if len(groups) == 1 else mi[group == kk]
            a_index, lv = divmod(kk, MAX_DETAIL_LEVEL + 1)
            ft = self._flow_textures(cols.assets[a_index])
            if ft is not None:
                flow_tex[a_index] = ft
            if not len(sel):
                continue
            tpl = self._morph_templates(cols.assets[a_index], lv) if keep else None
            rows = tpl.rows(view[sel]) if tpl is not None else np.full(len(sel), -1, np.int64)
            if (rows < 0).any():
                new = sel[rows < 0]
                codes, one, which = _unique(view[new])
                rect, count, first, constants = self._morph_geometry(cols, at, new[one], mi, ft)
                # kept: views drawn in an earlier frame too (a view drawn once is not worth keeping),
                # whose lines cannot change (a flow morph reads none)
                frozen = np.zeros(len(codes), bool) if tpl is None else (
                    (cols.views.arrays["frozen"][codes] | (count == -2)) & (codes < cols.views.seen))
                if frozen.any():
                    f = np.flatnonzero(frozen)
                    rows_f, first_f = _pair_rows(first[f], count[f])
                    base = self._store.keep(constants[rows_f])
                    tpl.add(codes[f], rect[f], count[f], base + first_f)
                    rows = tpl.rows(view[sel])
                if not frozen.all():
                    rest = np.flatnonzero(~frozen[which])
                    later.append((new[rest], rect[which[rest]], count[which[rest]], first[which[rest]], constants))
            found = rows >= 0
            if found.any():
                r, items = rows[found], sel[found]
                floats[items, 4:8] = tpl.rect.take(r, axis=0)
                ints[items, 6] = tpl.count.take(r)
                ints[items, 7] = tpl.first.take(r)
        for items, rect, count, first, constants in later:
            base = self._store.add(constants)
            floats[items, 4:8] = rect
            ints[items, 6] = count
            ints[items, 7] = base + first
        return flow_tex

    def _morph_geometry(self, cols: Columns, at: _Placed, one: np.ndarray, mi: np.ndarray, ft):
        """The quads, pair counts (-2: drawn with its flow), first rows and constants of the morphs
        ``one`` (item indices; ``mi``: every morph's), line morphs' pairs first, then one entry a
        flow morph: its box and its two grids' tiles."""
        row_a, row_b = at.table.take(at.ga.take(one), axis=0), at.table.take(at.gb.take(one), axis=0)
        ca, wa, cb, wb = row_a[:, 0:2], row_a[:, 2:4], row_b[:, 0:2], row_b[:, 2:4]
        box_a = np.concatenate([ca, ca + wa], axis=1)
        box_a[~at.live_a[one]] = np.nan
        box_b = np.concatenate([cb, cb + wb], axis=1)
        mb = cols.mirror_b[one]
        box_b[mb] = np.stack([-(cb[mb, 0] + wb[mb, 0]), cb[mb, 1], -cb[mb, 0], cb[mb, 1] + wb[mb, 1]], axis=1)
        box_b[~at.live_b[one]] = np.nan
        # A morph whose pair has a baked flow is drawn with it instead of its lines.
        flow_row = (ft.rows_of(cols.frame_a[one], cols.frame_b[one], mb) if ft is not None
                    else np.full(len(one), -1, np.int64))
        lm = np.flatnonzero(flow_row < 0)
        rect = np.zeros((len(one), 4))
        count = np.full(len(one), -2, np.int64)
        first = np.zeros(len(one), np.int64)
        constants = np.zeros((0, PAIR_FLOATS))
        if len(lm):
            li = one[lm]
            lines = [cols.lines[k] for k in np.searchsorted(mi, li).tolist()]
            rows, owner = stack_lines(lines, cols.frame_a[li], cols.frame_b[li])
            setup = morph_setup(rows, owner, row_a[lm, 4:6], row_b[lm, 4:6], cols.t[li],
                                box_a.take(lm, axis=0), box_b.take(lm, axis=0), at.texel[li], self.morph_margin,
                                self.morph_params.p)
            rect[lm], count[lm], first[lm] = setup.rect, setup.count, setup.first
            constants = setup.constants
        fl = np.flatnonzero(flow_row >= 0)
        if not len(fl):
            return rect, count, first, constants
        r, fi = flow_row[fl], one[fl]
        entries = np.zeros((len(fl), PAIR_FLOATS))
        entries[:, 0:4] = ft.boxes[r]
        entries[:, 4:6] = ft.tiles[2 * r]
        entries[:, 6:8] = ft.tiles[2 * r + 1]
        rect[fl] = flow_support(r, cols.t[fi], box_a[fl], box_b[fl], at.texel[fi], ft.reach)
        first[fl] = len(constants) + np.arange(len(fl))
        return rect, count, first, np.concatenate([constants, entries])

    def _runs(self, cols: Columns, level, live_a, live_b) -> tuple[dict, dict, list]:
        """Runs of items of one cache, in list order; a run needing more frames than its cache
        holds is split. Returns the caches by key, each cache's distinct frames where it holds
        all of them, and the runs."""
        k = len(cols)
        frame_a, frame_b = cols.frame_a, cols.frame_b
        key = cols.asset * (MAX_DETAIL_LEVEL + 1) + level
        if (key == key[0]).all():  # one cache: one run
            starts, ends, keys = [0], [k], [int(key[0])]
        else:
            starts = np.flatnonzero(np.concatenate([[True], key[1:] != key[:-1]]))
            ends = np.concatenate([starts[1:], [k]]).tolist()
            starts, keys = starts.tolist(), np.unique(key).tolist()
        caches: dict[int, TextureCache] = {}
        for kk in keys:
            a, lv = divmod(kk, MAX_DETAIL_LEVEL + 1)
            caches[kk] = self.cache(cols.assets[a], lv)
        runs = []
        whole: dict[int, np.ndarray] = {}  # cache key -> the distinct frames of all its items, when they fit
        pairs = np.empty((k, 2), np.int64)  # each item's frames a and b, and which of them it shows
        pairs[:, 0], pairs[:, 1] = frame_a, frame_b
        shown = np.empty((k, 2), bool)
        shown[:, 0], shown[:, 1] = live_a, live_b
        for kk, cache in caches.items():
            asked = pairs[shown & (key == kk)[:, None] if len(caches) > 1 else shown]  # in item order, a before b
            frames = cache.distinct_frames(asked)
            if np.count_nonzero(~cache._empty[frames]) <= cache.capacity:
                whole[kk] = frames
        for s, e in zip(starts, ends):
            kk = int(key[s])
            if kk in whole:
                runs.append((kk, s, e, None))
                continue
            cache = caches[kk]
            live: set[int] = set()
            begin = s
            for i in range(s, e):
                new = {int(f) for f, ok in ((frame_a[i], live_a[i]), (frame_b[i], live_b[i])) if ok} - live
                if live and len(live) + len(new) > cache.capacity:
                    runs.append((kk, begin, i, np.array(sorted(live), np.int64)))
                    begin, live = i, set()
                live |= new
            runs.append((kk, begin, e, np.array(sorted(live), np.int64)))
        return caches, whole, runs

    def _draw_plan(self, plan: _Plan | None, target_size) -> DrawStats:
        stats = DrawStats()
        if plan is None:
            return stats
        before = {kk: _copy_stats(c.stats) for kk, c in plan.caches.items()}
        layers_lut: dict[int, np.ndarray] = {}
        for kk, frames in plan.whole.items():  # every frame of a cache that holds them all, uploaded first
            layers_lut[kk] = plan.caches[kk].prepare_slots(frames, distinct=True).copy()
        lines_tex = self._upload_lines()
        lines_tex.use(1)
        ready: set[int] = set()
        n = 0
        for kk, s, e, frames in plan.runs:
            cache = plan.caches[kk]
            lut = layers_lut[kk] if frames is None else cache.prepare_slots(frames)
            for part in self._split_run(plan, s, e):
                count = len(part)
                part = slice(s, e) if count == e - s else part  # (a whole run: its rows, no gather)
                kind = plan.ints[part, 6]
                morphs = int(np.count_nonzero(kind != -1))
                by_flow = bool((kind == -2).any())
                # A run mostly of line morphs hands their first pairs to the fragments as flat inputs;
                # in the rest every instance would pay for those inputs (FLAT_MORPH_SHARE, docs/renderer.md).
                flat = self._flat_lines if np.count_nonzero(kind >= 0) >= FLAT_MORPH_SHARE * count else 0
                prog = self.programs.get("batch.vert", "batch.frag", self._batch_defines(flat, morphs > 0, by_flow))
                if by_flow:
                    flows = plan.flows[kk]
                    flows.use(2)
                    prog["u_flows"].value = 2
                    prog["u_flow_grid"].value = (flows.grid_shape[1], flows.grid_shape[0])
                if id(prog) not in ready:
                    for name, value in (("u_target_size", (float(target_size[0]), float(target_size[1]))),
                                        ("u_weights", (self.morph_params.a, self.morph_params.b)),
                                        ("u_frames", 0), ("u_lines", 1)):
                        uniform = prog.get(name, None)  # a program for still frames alone reads no lines
                        if uniform is not None:
                            uniform.value = value
                    ready.add(id(prog))
                data = np.empty((count, _BATCH_FLOATS + _BATCH_INTS), np.float32)
                data[:, :_BATCH_FLOATS] = plan.floats[part]
                ints = data[:, _BATCH_FLOATS:].view(np.int32)
                ints[:] = plan.ints[part]
                ints[:, 4] = np.where(plan.live_a[part], lut.take(plan.frame_a[part]), 0)
                ints[:, 5] = np.where(plan.live_b[part], lut.take(plan.frame_b[part]), 0)
                vao = self._batch_vao(prog, n, data.nbytes)
                n += 1
                vao[0].write(data)
                prog["u_texel"].value = float(cache.texel)  # (read by every variant)
                cache.use(0)
                vao[1].render(_gl().TRIANGLE_STRIP, vertices=4, instances=count)
                stats.sprites += count
                stats.draw_calls += 1
        for kk, s0 in before.items():
            s1 = plan.caches[kk].stats
            stats.uploads += s1.uploads - s0.uploads
            stats.decode_s += s1.decode_s - s0.decode_s
            stats.upload_s += s1.upload_s - s0.upload_s
        return stats

    def _split_run(self, plan: _Plan, s: int, e: int) -> list[np.ndarray]:
        """A run's instances as the draws that show it, each in list order: all of them in one, or,
        where it pays, first the still frames that no morph reaches and then the rest.

        A still frame can be drawn before a morph earlier in the list only where nothing drawn
        between them in the list overlaps both: the rest are the morphs and every item that
        overlaps one of the rest earlier in the list, found a step at a time over the items'
        boxes on the target. Drawing those still frames first, in the still-frame program, leaves
        the picture as it is (no pair that overlaps changes order) and spares them the morph
        program's cost on software GL (``STILLS_ONLY``). Where the morphs' reach does not settle
        in a few steps, or the run is too large to check cheaply, the run stays one draw.
        """
        whole = np.arange(s, e)
        kinds = plan.ints[s:e, 6] != -1  # morphs, by lines or by flow
        m = int(np.count_nonzero(kinds))
        if m == 0 or m == e - s or m * (e - s - m) > SPLIT_CHECK_PAIRS:
            return [whole]
        box = _target_boxes(plan.floats[s:e], plan.ints[s:e], plan.texel[s:e])
        rest = kinds.copy()
        frontier = np.flatnonzero(kinds)
        for _ in range(SPLIT_CHECK_STEPS):
            stills = np.flatnonzero(~rest)
            if len(stills) == 0:
                return [whole]
            f, c = box[frontier], box[stills]
            hit = ((f[:, None, 0] < c[None, :, 2]) & (c[None, :, 0] < f[:, None, 2])
                   & (f[:, None, 1] < c[None, :, 3]) & (c[None, :, 1] < f[:, None, 3])
                   & (frontier[:, None] < stills[None, :])).any(axis=0)
            if not hit.any():
                early = np.flatnonzero(~rest)
                return [s + early, s + np.flatnonzero(rest)] if len(early) else [whole]
            frontier = stills[hit]
            rest[frontier] = True
        return [whole]

    def _batch_defines(self, flat: int, morphs: bool = True, flows: bool = False) -> dict:
        """The batch program's #defines: the line pairs read as flat inputs, whether the weight's
        exponent b is 2 (``line_weight`` in ``batch.frag``), and ``STILLS_ONLY`` for a run without
        morphs."""
        defines = {"FLAT_PAIRS": flat}
        if not morphs:
            defines["STILLS_ONLY"] = 1
        if flows:
            defines["FLOWS"] = 1
        if self.morph_params.b == 2.0:
            defines["MORPH_SQUARE"] = 1
        return defines

    def _batch_vao(self, prog, n: int, nbytes: int):
        """The instance buffer and vertex array of a frame's ``n``-th run (one each, so that no run's
        values are written over while an earlier draw of the frame may still read them)."""
        made = self._batch_vaos.get((id(prog), n))
        if made is not None and made[0].size >= nbytes:
            return made
        cap = 64 * _BATCH_BYTES
        while cap < nbytes:
            cap *= 2
        if made is not None:
            made[1].release()
            made[0].release()
        buf = self.ctx.buffer(reserve=cap, dynamic=True)
        vao = self.ctx.vertex_array(prog, [
            (self._quad, "2f", "in_corner"),
            (buf, "4f 4f 4f 2f 4i 4i/i", "in_place", "in_rect", "in_crops", "in_blend", "in_sizes", "in_info"),
        ], skip_errors=True)  # a program for still frames alone reads neither crops nor weights
        self._batch_vaos[(id(prog), n)] = (buf, vao)
        return buf, vao

    def _upload_lines(self):
        """The line store's rows written since the last frame into the line texture: pair g's six
        vec4 at column 6 (g % 64) + k, row g // 64 (``batch.vert``)."""
        store = self._store
        start, end = store.dirty()
        rows = max(1, -(-store.used // _PAIRS_PER_ROW))
        tex = self._lines_tex
        if tex is None or tex.size[1] < rows:
            if tex is not None:
                tex.release()
            cap = 1
            while cap < rows:
                cap *= 2
            tex = self._lines_tex = self.ctx.texture((_PAIRS_PER_ROW * PAIR_VEC4, cap), 4, dtype="f4")
            tex.filter = (_gl().NEAREST, _gl().NEAREST)
            start = 0  # a new texture: every row
        if end > start:
            r0, r1 = start // _PAIRS_PER_ROW, -(-end // _PAIRS_PER_ROW)
            block = store.data[r0 * _PAIRS_PER_ROW:r1 * _PAIRS_PER_ROW]  # (the store holds whole rows)
            tex.write(block.tobytes(), viewport=(0, r0, _PAIRS_PER_ROW * PAIR_VEC4, r1 - r0))
        store.uploaded()
        return tex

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

    # ----------------------------------------------------------------- upkeep

    def release(self) -> None:
        """Free every GPU object this renderer made."""
        for _, cache in self._caches.values():
            cache.release()
        self._caches.clear()
        for buf, vao in self._batch_vaos.values():
            vao.release()
            buf.release()
        self._batch_vaos.clear()
        self._tables.clear()
        self._forget_morphs()
        self._views = ViewTable()
        for _, flows in self._flows.values():
            if flows is not None:
                flows.release()
        self._flows.clear()
        for obj in (self._blit_vao, self._lines_tex, self._quad):
            if obj is not None:
                obj.release()
        self._blit_vao = self._lines_tex = self._quad = None
        self._release_framebuffer()
        self.programs.release()

    def __enter__(self) -> Renderer:
        return self

    def __exit__(self, *exc) -> None:
        self.release()


# ---------------------------------------------------------------------- helpers

#: vec4 vertex outputs a morph uses besides its lines: the point, the five flat values
#: (``batch.vert``), and the position, which some drivers count among the outputs.
_MORPH_OUTPUTS = 7


#: vec4 a morph's line pair takes as flat inputs (:func:`line_constants`).
LINE_VEC4 = PAIR_VEC4


def flat_line_limit(info) -> int:
    """The most line pairs a morph hands from its vertex to its fragment shader as flat inputs
    (``FLAT_PAIRS`` in ``batch.vert``: :data:`LINE_VEC4` vec4 a pair), from the context's ``info``:
    what both the vertex outputs and the fragment inputs hold, less the morph's other outputs.
    A morph's further pairs are read from the line texture."""
    comps = min(int(info.get("GL_MAX_VERTEX_OUTPUT_COMPONENTS") or 64),
                int(info.get("GL_MAX_FRAGMENT_INPUT_COMPONENTS") or 64))
    return max(0, (comps // 4 - _MORPH_OUTPUTS) // LINE_VEC4)


def line_constants(mid, rel_a, rel_b, p: float) -> list[float]:
    """What ``batch.frag`` reads of each usable line pair (:func:`placed_pairs`): the terms of
    ``pair_map`` of ``tests/reference_morph.py`` and of the weight that do not depend on the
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
    ``tests/reference_morph.py``, in plain floats (lists of ``(x0, y0, x1, y1)``).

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
    (``pair_map`` of ``tests/reference_morph.py``, the shader's formula, here in plain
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


class _Plan(NamedTuple):
    """A frame's batched draw (:meth:`Renderer._plan`)."""

    caches: dict        #: cache key -> TextureCache
    whole: dict         #: cache key -> every distinct frame its items show, where the cache holds them all
    runs: list          #: (cache key, first item, end, the run's frames or None when in ``whole``)
    floats: np.ndarray  #: (K, 14) the instances' float values (batch.vert's in_place .. in_blend)
    ints: np.ndarray    #: (K, 8) their integer values (in_sizes, in_info; layers filled in per run)
    frame_a: np.ndarray
    frame_b: np.ndarray
    live_a: np.ndarray  #: (K,) frame a (the still frame) has a crop
    live_b: np.ndarray  #: (K,) a morph whose frame b has a crop
    texel: np.ndarray   #: (K,) crop pixels per texel of each instance's detail level
    flows: dict         #: cache key -> its asset's FlowTextures, or None


class _Placed(NamedTuple):
    """A frame's items' values the instances and the morphs are worked out from."""

    level: np.ndarray   #: (K,) detail level
    texel: np.ndarray   #: (K,) crop pixels per texel at it
    table: np.ndarray   #: (F, 6) the frame table (``Renderer._frame_tables``)
    sizes: np.ndarray   #: (levels, F, 2) its crops' sizes at each detail level
    ga: np.ndarray      #: (K,) frame a's row in the frame table
    gb: np.ndarray      #: (K,) frame b's
    live_a: np.ndarray  #: (K,) frame a has a crop
    live_b: np.ndarray  #: (K,) a morph whose frame b has a crop


def _level_sizes(sizes: np.ndarray, level: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """(K, 2) int32: the crop sizes of frame-table ``rows`` at ``level`` (``level_size``)."""
    if len(level) and (level == level[0]).all():
        return sizes[int(level[0])].take(rows, axis=0)
    return sizes.reshape(-1, 2).take(level * sizes.shape[1] + rows, axis=0)


def _view_instances(morph, t, mirrored, mirror_b, row_a, row_b, size_a, size_b) -> tuple[np.ndarray, np.ndarray]:
    """The instance values (``batch.vert``'s attributes) that depend on the view, its asset and its
    level alone, for K views: (K, 14) floats but for the place (x, y, scale: 0) and with the
    view's own mirror sign, and (K, 8) ints but for the morphs' quads, pair counts and first pairs
    and the layers. ``row_a``, ``row_b``: their frames' rows of the frame table; ``size_a``,
    ``size_b``: their crops' sizes at the level."""
    k = len(morph)
    floats = np.zeros((k, _BATCH_FLOATS), np.float64)
    ints = np.zeros((k, _BATCH_INTS), np.int32)
    floats[:, 3] = np.where(mirrored, -1.0, 1.0)
    floats[:, 4:8] = row_a[:, 0:4]  # crop x, y relative to the feet, w, h
    ints[:, 0:2] = size_a
    ints[:, 6] = -1
    mi = np.flatnonzero(morph)
    if len(mi):
        floats[mi, 8:10] = row_a.take(mi, axis=0)[:, 0:2]
        floats[mi, 10:12] = row_b.take(mi, axis=0)[:, 0:2]
        floats[mi, 12] = t[mi]
        floats[mi, 13] = np.where(mirror_b[mi], -1.0, 1.0)
        ints[mi, 2:4] = size_b.take(mi, axis=0)
    return floats, ints


def _instances(cols: Columns, at: _Placed) -> tuple[np.ndarray, np.ndarray]:
    """The instances' values (``batch.vert``'s attributes) but for the morphs' quads, pair counts
    and first pairs (:meth:`Renderer._place_morphs`) and the layers (filled in per run)."""
    floats, ints = _view_instances(cols.morph, cols.t, cols.mirrored, cols.mirror_b,
                                   at.table.take(at.ga, axis=0), at.table.take(at.gb, axis=0),
                                   _level_sizes(at.sizes, at.level, at.ga), _level_sizes(at.sizes, at.level, at.gb))
    floats[:, 0] = cols.x
    floats[:, 1] = cols.y
    floats[:, 2] = cols.scale
    floats[:, 3] = np.where(cols.flip, -floats[:, 3], floats[:, 3])
    return floats, ints


def _unique(values: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``np.unique(values, return_index=True, return_inverse=True)`` for a 1-D integer array, for
    less: the distinct values in order, each one's first place, each value's place among them."""
    order = np.argsort(values, kind="stable")
    ordered = values[order]
    head = np.empty(len(values), bool)
    head[:1] = True
    np.not_equal(ordered[1:], ordered[:-1], out=head[1:])
    which = np.empty(len(values), np.int64)
    which[order] = np.cumsum(head) - 1
    return ordered[head], order[head], which


def _pair_rows(first: np.ndarray, count: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The rows of some morphs' constants (each from ``first``, ``count`` pairs; -2: one flow
    entry), in order, and where each morph's begin among them."""
    size = np.where(count == -2, 1, count)
    start = np.cumsum(size) - size
    rows = np.repeat(first - start, size) + np.arange(int(size.sum()))
    return rows, start


def _target_boxes(floats: np.ndarray, ints: np.ndarray, texel: np.ndarray) -> np.ndarray:
    """Instances' boxes on the target (x0, y0, x1, y1), a pixel wider: a still frame's crop and its
    one-texel margin, a morph's quad, placed as ``batch.vert`` places them."""
    local = floats[:, 4:8].copy()
    still = ints[:, 6] == -1
    local[still, 2:4] += local[still, 0:2]  # crop x, y, w, h -> x0, y0, x1, y1
    local[still, 0:2] -= texel[still, None]
    local[still, 2:4] += texel[still, None]
    x, y, scale = floats[:, 0], floats[:, 1], floats[:, 2]
    sx = scale * floats[:, 3]
    xa, xb = x + sx * local[:, 0], x + sx * local[:, 2]
    return np.stack([np.minimum(xa, xb) - 1.0, y + scale * local[:, 1] - 1.0,
                     np.maximum(xa, xb) + 1.0, y + scale * local[:, 3] + 1.0], axis=1)


def _copy_stats(s):
    from dataclasses import replace

    return replace(s)
