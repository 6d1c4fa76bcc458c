"""A draw's items as columns: the checked arrays that :class:`~peopletex.runtime.renderer.Renderer`
plans one frame's batched draw from, made with a few passes over the list instead of a Python call
per item.

:func:`item_columns` takes what ``Renderer.draw`` is given (``DrawItem`` or plain tuples) and says
what is wrong with a bad item as the renderer always has (its index, the field, the fix).
"""

from __future__ import annotations

import math
from itertools import repeat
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
    view: np.ndarray | None = None   #: (N,) each item's view's code in ``views``
    views: ViewTable | None = None   #: the table the codes are of

    def __len__(self) -> int:
        return len(self.x)

    def take(self, keep: np.ndarray) -> Columns:
        """The items at ``keep`` (increasing indices)."""
        kept = np.zeros(len(self), bool)
        kept[keep] = True
        lines = [ln for ln, k in zip(self.lines, kept[self.morph].tolist()) if k]
        arrays = {k: getattr(self, k)[keep] for k in ("asset", "x", "y", "scale", "flip", "morph", "frame_a",
                                                        "frame_b", "t", "mirrored", "mirror_b")}
        view = None if self.view is None else self.view[keep]
        return Columns(self.assets, lines=lines, view=view, views=self.views, **arrays)


#: Views a :class:`ViewTable` holds before it begins again.
MAX_VIEWS = 1 << 15

#: Of the calls whose views are mostly new, one in this many adds them to the table; the others
#: read them without it.
FRESH_ADDED = 4


class ViewTable:
    """The views drawn so far, each by its identity, with its columns' values worked out once.

    Views are immutable, and a sprite hands out one shared view for what it shows
    (``Sprite.current``), so a frame's views are mostly ones drawn before: looking each up by
    ``id`` costs less than reading its fields. New views are read a column at a time, as before.
    The table keeps every view it holds alive (so no id is reused while it is there), at most
    :data:`MAX_VIEWS`; past that it begins again and :attr:`generation` counts up (codes of an
    earlier generation mean nothing). :attr:`seen` tells the views of the last call that recur
    (codes below it) from those that may not: views drawn before, and views new in a call whose
    views are mostly ones drawn before (a sprite's next step), against views new in a call of
    mostly new views (made afresh for it).

    By code, :attr:`arrays` holds ``frame_a``, ``frame_b``, ``t``, ``mirrored``, ``mirror_b`` and
    ``morph`` (an in-between morph; end weights are their end frames), ``raw_a`` and ``raw_b``
    (the frames the view names), ``low`` and ``high`` (the least and the greatest of them, for the
    check that they are in the asset) and ``frozen`` (a morph whose lines cannot change: a
    read-only array); :attr:`lines` each morph's lines. A few new views are read in plain Python
    (:func:`read_few_views`), more a column at a time (:func:`read_views`).
    """

    _TYPES = {"frame_a": np.int64, "frame_b": np.int64, "t": np.float64, "mirrored": bool, "mirror_b": bool,
              "morph": bool, "raw_a": np.int64, "raw_b": np.int64, "frozen": bool, "low": np.int64, "high": np.int64}

    def __init__(self, limit: int = MAX_VIEWS):
        self.limit = int(limit)
        self.generation = 0
        #: Codes below this were in the table before the last :meth:`codes` call: views drawn again.
        self.seen = 0
        self._fresh = 0
        self._clear()

    def _clear(self) -> None:
        self._code: dict[int, int] = {}
        self._views: list = []
        self.lines: list = []
        self._store = {k: np.zeros(64, d) for k, d in self._TYPES.items()}
        self.arrays = {k: a[:0] for k, a in self._store.items()}

    def __len__(self) -> int:
        return len(self._views)

    def codes(self, views) -> np.ndarray | None:
        """Each view's code, adding the views not seen yet (checked; a bad one is named by the
        index of its first item); None where most of them are new (views made afresh each
        frame, which adding would cost more than reading them), but in one such call of
        :data:`FRESH_ADDED`, which adds them."""
        n = len(views)
        got = np.fromiter(map(self._code.get, map(id, views), repeat(-1)), np.int64, count=n)
        missing = np.flatnonzero(got < 0)
        self.seen = len(self._views)
        if len(missing):
            fresh = 4 * len(missing) > 3 * n
            if fresh:  # mostly views made afresh for this call
                self._fresh += 1
                if (self._fresh - 1) % FRESH_ADDED:
                    return None  # read without the table (one such call in FRESH_ADDED adds them)
            where = missing.tolist()
            new = {id(views[i]): views[i] for i in where}  # (a view twice in the list: once)
            if len(self._views) + len(new) > self.limit:
                self._clear()
                self.generation += 1
                self.seen = 0
                new = dict(zip(map(id, views), views))
                where = None
            self._add(list(new.values()), views)
            if not fresh:  # new among views drawn before: a sprite's next step, which recurs
                self.seen = len(self._views)
            code = self._code
            if where is None:  # a new generation: every view's code is new
                return np.fromiter(map(code.__getitem__, map(id, views)), np.int64, count=n)
            got[missing] = [code[id(views[i])] for i in where]
        return got

    def _add(self, new: list, views) -> None:
        read = read_few_views(new) if len(new) <= FEW_VIEWS else None
        col, lines = read if read is not None else read_views(new, views)
        k = len(new)
        start = len(self._views)
        self._code.update(zip(map(id, new), range(start, start + k)))
        self._views.extend(new)
        self.lines.extend(lines)
        end = start + k
        if end > len(self._store["t"]):
            cap = len(self._store["t"])
            while cap < end:
                cap *= 2
            for name, arr in self._store.items():
                grown = np.zeros(cap, arr.dtype)
                grown[:start] = arr[:start]
                self._store[name] = grown
        store = self._store
        for name in _COLUMNS:
            store[name][start:end] = col[name]
        raw_a, raw_b = store["raw_a"][start:end], store["raw_b"][start:end]
        np.minimum(raw_a, raw_b, out=store["low"][start:end])  # (the frames the view names, for the check)
        np.maximum(raw_a, raw_b, out=store["high"][start:end])
        self.arrays = {name: arr[:end] for name, arr in store.items()}


#: New views a :class:`ViewTable` reads in plain Python (:func:`read_few_views`); more are read a
#: column at a time in numpy (:func:`read_views`), whose cost is numpy's per call at a few.
FEW_VIEWS = 32

_COLUMNS = ("frame_a", "frame_b", "t", "mirrored", "mirror_b", "morph", "raw_a", "raw_b", "frozen")


def read_few_views(new: list) -> tuple[dict, list] | None:
    """:func:`read_views` for a few views in plain Python: the same columns (as lists) and lines;
    None where a view's values are not plainly typed (an int frame, a float weight in [0, 1], bool
    flags), which :func:`read_views` then reads, or refuses."""
    rows = []
    lines: list = []
    for v in new:
        c = v.__class__
        if c is FrameView:
            f, m = v.frame, v.mirrored
            if f.__class__ is not int or m.__class__ is not bool:
                return None
            rows.append((f, f, 0.0, m, False, False, f, f, True))
            lines.append(None)
        elif c is MorphView:
            a, b, t, m, mb = v.frame_a, v.frame_b, v.t, v.mirrored, v.mirror_b
            if (a.__class__ is not int or b.__class__ is not int or t.__class__ is not float
                    or m.__class__ is not bool or mb.__class__ is not bool or not 0.0 <= t <= 1.0):
                return None
            frozen = _read_only(v.lines)
            if t <= 0.0:  # (_end_weights: a morph at an end weight is its end frame)
                rows.append((a, a, 0.0, m, False, False, a, b, frozen))
            elif t >= 1.0:
                rows.append((b, b, 0.0, m ^ mb, False, False, a, b, frozen))
            else:
                rows.append((a, b, t, m, mb, True, a, b, frozen))
            lines.append(v.lines)
        else:
            return None
    return dict(zip(_COLUMNS, map(list, zip(*rows)))), lines


def read_views(new: list, views) -> tuple[dict, list]:
    """The values of the views ``new`` (:attr:`ViewTable.arrays`' columns), read a column at a
    time and checked, and each one's lines (None for a still frame); a bad one is named by the
    index of its first item in ``views``."""
    if not set(map(type, new)) <= {FrameView, MorphView}:
        for v in new:
            if not isinstance(v, (FrameView, MorphView)):
                i = next(i for i, w in enumerate(views) if w is v)
                raise TypeError(f"draw item {i}: view must be a FrameView or MorphView, got {type(v).__name__}")
    k = len(new)
    morph = np.array([isinstance(v, MorphView) for v in new], dtype=bool)
    raw_a = np.array([v.frame_a if m else v.frame for v, m in zip(new, morph.tolist())], np.int64)
    col = {"raw_a": raw_a, "raw_b": raw_a.copy(), "t": np.zeros(k), "mirror_b": np.zeros(k, bool),
           "mirrored": np.array([v.mirrored for v in new], dtype=bool), "frozen": np.ones(k, bool)}
    lines: list = [None] * k
    mi = np.flatnonzero(morph)
    if len(mi):
        mv = [new[i] for i in mi.tolist()]
        tm = np.array([v.t for v in mv], dtype=np.float64)
        bad = ~((tm >= 0.0) & (tm <= 1.0))
        if bad.any():
            v = mv[int(np.argmax(bad))]
            i = next(i for i, w in enumerate(views) if w is v)
            raise RenderError(f"draw item {i}: morph weight t must be in [0, 1], got {v.t!r}")
        col["raw_b"][mi] = [v.frame_b for v in mv]
        col["t"][mi] = tm
        col["mirror_b"][mi] = [v.mirror_b for v in mv]
        col["frozen"][mi] = [_read_only(v.lines) for v in mv]
        for i, v in zip(mi.tolist(), mv):
            lines[i] = v.lines
    _end_weights(col, morph)
    return col, lines


def _end_weights(col: dict, morph: np.ndarray) -> None:
    """The views' drawn values from what they name: a morph at ``t = 0`` or ``1`` is its end
    frame, drawn as a still frame (exactly the same pixels)."""
    t = col["t"]
    inside = morph & (t > 0.0) & (t < 1.0)
    col["morph"] = inside
    col["frame_a"] = col["raw_a"].copy()
    col["frame_b"] = np.where(inside, col["raw_b"], col["raw_a"])
    end_b = morph & (t >= 1.0)
    col["frame_a"][end_b] = col["raw_b"][end_b]
    col["frame_b"][end_b] = col["raw_b"][end_b]
    col["mirrored"] = col["mirrored"] ^ (end_b & col["mirror_b"])
    col["t"] = np.where(inside, t, 0.0)
    col["mirror_b"] = col["mirror_b"] & inside


def _read_only(lines) -> bool:
    """``lines`` is an array no one can write, nor any array it is a view of."""
    arr = lines
    while isinstance(arr, np.ndarray):
        if arr.flags.writeable:
            return False
        arr = arr.base
    return isinstance(lines, np.ndarray) and (arr is None or isinstance(arr, bytes))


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


class Carried(NamedTuple):
    """What :func:`item_columns` takes from a list of N items before it looks their views up: made
    once by whoever made the items (``Sprite.draw_items``) and carried by a :class:`DrawList`."""

    views: list          #: each item's view
    x: np.ndarray        #: (N,) float64, checked finite
    y: np.ndarray
    scale: np.ndarray    #: (N,) float64, checked finite and > 0
    flip: np.ndarray     #: (N,) bool
    assets: list         #: the distinct assets, first seen first
    asset: np.ndarray    #: (N,) index into ``assets``


class DrawList(list):
    """A list of :class:`DrawItem` that carries the columns :func:`item_columns` would take apart
    from it (:class:`Carried`), so ``Renderer.draw`` reads them instead of the items.

    ``Sprite.draw_items`` makes one. It is a list like any other: every method that changes it
    drops the carried columns, and a list that no longer holds the items they were made for (or
    equal ones: changed by ``list``'s own methods called on it) is read item by item as a plain
    list is."""

    __slots__ = ("_carried", "_held")

    def __init__(self, items=(), carried: Carried | None = None):
        super().__init__(items)
        if carried is not None and len(carried.views) != len(self):
            raise ValueError(f"columns of {len(carried.views)} items carried by a list of {len(self)}")
        self._carried = carried
        self._held = self.copy() if carried is not None else None

    def carried(self) -> Carried | None:
        """The carried columns where the list still holds the items they were made for (or equal
        ones), else None."""
        c = self._carried
        if c is None:
            return None
        try:
            same = self._held == self  # (item by item, each the same object at once)
        except (TypeError, ValueError):  # an item whose fields do not compare as numbers do
            same = False
        if not same:
            self._carried = self._held = None
            return None
        return c

    def _drop(self) -> None:
        self._carried = self._held = None

    def __setitem__(self, index, value):
        self._drop()
        super().__setitem__(index, value)

    def __delitem__(self, index):
        self._drop()
        super().__delitem__(index)

    def __iadd__(self, other):
        self._drop()
        return super().__iadd__(other)

    def __imul__(self, n):
        self._drop()
        return super().__imul__(n)

    def append(self, item):
        self._drop()
        super().append(item)

    def extend(self, items):
        self._drop()
        super().extend(items)

    def insert(self, index, item):
        self._drop()
        super().insert(index, item)

    def pop(self, index=-1):
        self._drop()
        return super().pop(index)

    def remove(self, item):
        self._drop()
        super().remove(item)

    def clear(self):
        self._drop()
        super().clear()

    def sort(self, *, key=None, reverse=False):
        self._drop()
        super().sort(key=key, reverse=reverse)

    def reverse(self):
        self._drop()
        super().reverse()


def carry(assets_col: list, views: list, xs, ys, scale, flip, codes=None) -> Carried | None:
    """The :class:`Carried` columns of the N items ``DrawItem(assets_col[i], views[i], xs[i], ys[i],
    scale, flip)`` (``scale``, ``flip``: one value for all, or a sequence of one each), the values
    :func:`item_columns` would make from those items; None where any value is not a plain finite
    number (or a scale not > 0, or a flag not a plain bool): the items are then read one by one,
    and a bad one refused, at the draw. ``codes``: ``asset_codes(assets_col)`` where the caller
    holds it already (a crowd's assets do not change), else None."""
    n = len(views)
    x, y = _plain_numbers(xs, n), _plain_numbers(ys, n)
    if hasattr(scale, "__len__"):
        sc = _plain_numbers(scale, n)
    elif scale.__class__ in _NUMBER_TYPES and scale.__class__ is not bool and math.isfinite(scale):
        sc = np.full(n, float(scale))
    else:
        sc = None
    if x is None or y is None or sc is None or not (sc > 0).all():
        return None
    if hasattr(flip, "__len__"):
        if len(flip) != n:
            return None
        try:  # bools (or 0 and 1) as their bytes, for less than numpy's reading of each
            raw = bytes(flip)
        except (TypeError, ValueError):
            raw = None
        fl = np.frombuffer(raw, np.uint8) if raw is not None and len(raw) == n else None
        if fl is None or (n and fl.max() > 1):  # others: as item_columns reads them
            fl = _flags(flip)
        else:
            fl = fl.view(bool)
    elif flip.__class__ in (bool, np.bool_):
        fl = np.full(n, bool(flip))
    else:
        return None
    if codes is not None:
        assets, asset = codes
    else:
        assets, asset = asset_codes(assets_col) if n else ([], np.zeros(0, np.int64))
    return Carried(views, x, y, sc, fl, assets, asset)


def _plain_numbers(values, n: int) -> np.ndarray | None:
    """``values`` as :func:`_numbers` makes them (float64, a copy), or None where they are not n
    plain finite numbers."""
    if not hasattr(values, "__len__") or len(values) != n:
        return None
    try:
        arr = np.array(values)
    except (TypeError, ValueError, OverflowError):
        return None
    if arr.dtype.kind not in "fiub" or arr.shape != (n,):
        return None
    arr = arr.astype(np.float64, copy=False)
    return arr if np.isfinite(arr).all() else None


def item_columns(items, views: ViewTable | None = None) -> Columns:
    """Check ``items`` and make their columns (see :class:`Columns`); ``views``: the table of views
    seen before (a fresh one by default). A :class:`DrawList` that still holds the items its
    columns were made for hands them over instead (:func:`carry`, the same values)."""
    carried = items.carried() if items.__class__ is DrawList else None
    if carried is not None:
        return _columns(carried, views)
    items = items if isinstance(items, list) else list(items)
    if set(map(type, items)) - {DrawItem}:
        items = [_slow_item(it, i) for i, it in enumerate(items)]
    table = ViewTable() if views is None else views
    if not items:
        empty_i, empty_f, empty_b = np.zeros(0, np.int64), np.zeros(0), np.zeros(0, bool)
        return Columns([], empty_i, empty_f, empty_f, empty_f, empty_b, empty_b, empty_i, empty_i, empty_f,
                       empty_b, empty_b, [], empty_i, table)
    assets_col, view_col, xs, ys, scales, flips = zip(*items)
    code = table.codes(view_col)
    if code is None:  # views made afresh: read as they are, not kept
        v, view_lines = read_views(list(view_col), view_col)
        table = None
    x = _numbers(xs, "x", items)
    y = _numbers(ys, "y", items)
    scale = _numbers(scales, "scale", items)
    if (scale <= 0).any():
        i = int(np.argmax(scale <= 0))
        raise RenderError(f"draw item {i}: scale must be > 0, got {scales[i]!r}")
    flip = _flags(flips)
    assets, asset = asset_codes(assets_col)
    return _view_columns(assets, asset, x, y, scale, flip, view_col, table, code,
                         (v, view_lines) if table is None else None)


def _columns(c: Carried, views: ViewTable | None) -> Columns:
    """The columns of carried items: their views looked up (or read), their frames checked."""
    table = ViewTable() if views is None else views
    if not c.views:
        empty_i, empty_f, empty_b = np.zeros(0, np.int64), np.zeros(0), np.zeros(0, bool)
        return Columns([], empty_i, empty_f, empty_f, empty_f, empty_b, empty_b, empty_i, empty_i, empty_f,
                       empty_b, empty_b, [], empty_i, table)
    code = table.codes(c.views)
    read = None
    if code is None:  # views made afresh: read as they are, not kept
        read = read_views(list(c.views), c.views)
        table = None
    return _view_columns(c.assets, c.asset, c.x, c.y, c.scale, c.flip, c.views, table, code, read)


def _view_columns(assets, asset, x, y, scale, flip, view_col, table, code, read) -> Columns:
    """The columns, with each item's view values: by code from ``table``, or from ``read`` (the
    views read without a table: :func:`read_views`)."""
    if table is None:
        v, view_lines = read
        _check_frames(assets, asset, v["raw_a"], v["raw_b"], view_col)
        lines = [view_lines[i] for i in np.flatnonzero(v["morph"]).tolist()]
        return Columns(assets, asset, x, y, scale, flip, v["morph"], v["frame_a"], v["frame_b"], v["t"],
                       v["mirrored"], v["mirror_b"], lines)
    v = table.arrays
    if len(assets) > 1 or v["low"].take(code).min() < 0 or v["high"].take(code).max() >= len(assets[0].placements):
        _check_frames(assets, asset, v["raw_a"][code], v["raw_b"][code], view_col)
    morph = v["morph"][code]
    lines = [table.lines[c] for c in code[morph].tolist()] if morph.any() else []
    return Columns(assets, asset, x, y, scale, flip, morph, v["frame_a"][code], v["frame_b"][code], v["t"][code],
                   v["mirrored"][code], v["mirror_b"][code], lines, code, table)


def _flags(flips) -> np.ndarray:
    try:
        flip = np.array(flips, dtype=bool)
    except (TypeError, ValueError):
        flip = None
    if flip is None or flip.shape != (len(flips),):
        flip = np.array([bool(f) for f in flips], dtype=bool)
    return flip


def asset_codes(assets_col) -> tuple[list, np.ndarray]:
    """The distinct assets, first seen first, and each item's index among them."""
    first = assets_col[0]
    if assets_col.count(first) == len(assets_col):
        return [first], np.zeros(len(assets_col), np.int64)
    index: dict[int, int] = {}
    assets = []
    codes = []
    for a in assets_col:
        k = index.get(id(a))
        if k is None:
            k = index[id(a)] = len(assets)
            assets.append(a)
        codes.append(k)
    return assets, np.array(codes, np.int64)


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
