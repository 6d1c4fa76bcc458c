"""A draw's items as columns: the checked arrays that :class:`~peopletex.runtime.renderer.Renderer`
plans one frame's batched draw from, made with a few passes over the list instead of a Python call
per item.

:func:`item_columns` takes what ``Renderer.draw`` is given (``DrawItem`` or plain tuples) and says
what is wrong with a bad item as the renderer always has (its index, the field, the fix).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from ..errors import AssetError, RenderError
from .views import FrameView, MorphView


class DrawItem(NamedTuple):
    """One sprite to draw: ``view`` of ``asset`` with its feet at world ``(x, y)``."""

    asset: Any
    view: FrameView | MorphView
    x: float
    y: float
    scale: float = 1.0
    flip: bool = False


_NUMBER_TYPES = frozenset({int, float, bool, np.float64, np.float32, np.int64, np.int32, np.int16, np.int8,
                           np.uint8, np.uint16, np.uint32, np.uint64, np.float16})


@dataclass
class Columns:
    """N items as arrays. Morph weights at 0 or 1 are already still frames (``morph`` False)."""

    assets: list             #: the distinct assets, first seen first
    asset: np.ndarray        #: (N,) index into ``assets``
    x: np.ndarray            #: (N,) float64
    y: np.ndarray
    scale: np.ndarray
    flip: np.ndarray         #: (N,) bool: the item's flip
    morph: np.ndarray        #: (N,) bool: an in-between morph (0 < t < 1)
    frame_a: np.ndarray      #: (N,) int64: the still frame, or the morph's frame a
    frame_b: np.ndarray      #: (N,) int64: the morph's frame b (the still frame for a still)
    t: np.ndarray            #: (N,) float64, 0 for a still frame
    mirrored: np.ndarray     #: (N,) bool: the view drawn mirrored
    mirror_b: np.ndarray     #: (N,) bool
    lines: list              #: the lines of each item with ``morph``, in item order

    def __len__(self) -> int:
        return len(self.x)


def _slow_item(item, index: int) -> DrawItem:
    """One item checked field by field (the messages for a bad one)."""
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
    return item


def _numbers(values, name: str, items) -> np.ndarray:
    try:
        arr = np.array(values)
    except (TypeError, ValueError, OverflowError):
        arr = None
    if arr is None or arr.dtype.kind not in "fiub" or arr.shape != (len(values),):
        # not all plain numbers (a string numpy would parse, an object, a huge integer): one by one
        if not set(map(type, values)) <= _NUMBER_TYPES:
            for i, it in enumerate(items):
                _slow_item(it, i)  # raises for the first bad one
        arr = np.array(values, dtype=np.float64)
    arr = arr.astype(np.float64, copy=False)
    bad = ~np.isfinite(arr)
    if bad.any():
        i = int(np.argmax(bad))
        raise RenderError(f"draw item {i}: {name} must be a finite number, got {values[i]!r}")
    return arr


def item_columns(items) -> Columns:
    """Check ``items`` and make their columns (see :class:`Columns`)."""
    items = items if isinstance(items, list) else list(items)
    if set(map(type, items)) - {DrawItem}:
        items = [_slow_item(it, i) for i, it in enumerate(items)]
    n = len(items)
    if n == 0:
        empty_i, empty_f, empty_b = np.zeros(0, np.int64), np.zeros(0), np.zeros(0, bool)
        return Columns([], empty_i, empty_f, empty_f, empty_f, empty_b, empty_b, empty_i, empty_i, empty_f,
                       empty_b, empty_b, [])
    assets_col, views, xs, ys, scales, flips = zip(*items)
    view_types = list(map(type, views))
    kinds = set(view_types)
    if not kinds <= {FrameView, MorphView}:
        for i, v in enumerate(views):
            if not isinstance(v, (FrameView, MorphView)):
                raise TypeError(f"draw item {i}: view must be a FrameView or MorphView, got {type(v).__name__}")
        view_types = [MorphView if isinstance(v, MorphView) else FrameView for v in views]
    x = _numbers(xs, "x", items)
    y = _numbers(ys, "y", items)
    scale = _numbers(scales, "scale", items)
    if (scale <= 0).any():
        i = int(np.argmax(scale <= 0))
        raise RenderError(f"draw item {i}: scale must be > 0, got {scales[i]!r}")
    try:
        flip = np.array(flips, dtype=bool)
    except (TypeError, ValueError):
        flip = np.array([bool(f) for f in flips], dtype=bool)
    if flip.shape != (n,):
        flip = np.array([bool(f) for f in flips], dtype=bool)

    # The distinct assets.
    first = assets_col[0]
    if assets_col.count(first) == n:
        assets, asset = [first], np.zeros(n, np.int64)
    else:
        index: dict[int, int] = {}
        assets = []
        codes = []
        for a in assets_col:
            k = index.get(id(a))
            if k is None:
                k = index[id(a)] = len(assets)
                assets.append(a)
            codes.append(k)
        asset = np.array(codes, np.int64)

    is_morph = np.array([vt is MorphView for vt in view_types], dtype=bool)
    frame_a = np.empty(n, np.int64)
    frame_b = np.empty(n, np.int64)
    t = np.zeros(n)
    mirrored = np.array([v.mirrored for v in views], dtype=bool)
    mirror_b = np.zeros(n, bool)
    lines: list = []
    mi = np.flatnonzero(is_morph)
    if len(mi) == 0:
        frame_a[:] = [v.frame for v in views]
        morph_views = []
    else:
        frame_a[:] = [v.frame if vt is FrameView else v.frame_a for v, vt in zip(views, view_types)]
        morph_views = [views[i] for i in mi.tolist()]
    frame_b[:] = frame_a
    if morph_views:
        frame_b[mi] = [v.frame_b for v in morph_views]
        tm = np.array([v.t for v in morph_views], dtype=np.float64)
        bad = ~((tm >= 0.0) & (tm <= 1.0))
        if bad.any():
            i = int(mi[np.argmax(bad)])
            raise RenderError(f"draw item {i}: morph weight t must be in [0, 1], got {views[i].t!r}")
        t[mi] = tm
        mirror_b[mi] = [v.mirror_b for v in morph_views]
    _check_frames(assets, asset, frame_a, frame_b, views)
    if morph_views:
        # The end weights are the end frames: drawn as still frames (exactly the same pixels).
        inside = (tm > 0.0) & (tm < 1.0)
        lines = [v.lines for v, keep in zip(morph_views, inside.tolist()) if keep]
        end_a, end_b = mi[tm <= 0.0], mi[tm >= 1.0]
        frame_b[end_a] = frame_a[end_a]
        frame_a[end_b] = frame_b[end_b]
        mirrored[end_b] ^= mirror_b[end_b]
        is_morph[mi[~inside]] = False
        t[mi[~inside]] = 0.0
        mirror_b[mi[~inside]] = False

    return Columns(assets, asset, x, y, scale, flip, is_morph, frame_a, frame_b, t, mirrored, mirror_b, lines)

def _check_frames(assets, asset, frame_a, frame_b, views) -> None:
    """Every frame in its asset."""
    for k, a in enumerate(assets):
        count = int(np.asarray(a.placements).shape[0])
        mine = asset == k if len(assets) > 1 else slice(None)
        for col in (frame_a, frame_b):
            bad = (col[mine] < 0) | (col[mine] >= count)
            if bad.any():
                i = int(np.flatnonzero(mine)[np.argmax(bad)]) if len(assets) > 1 else int(np.argmax(bad))
                v = views[i]
                frames = (v.frame,) if isinstance(v, FrameView) else (v.frame_a, v.frame_b)
                f = next((f for f in frames if not 0 <= f < count), int(col[i]))
                raise AssetError(f"draw item {i}: frame {f} is not in the asset (it has frames 0..{count - 1})")
