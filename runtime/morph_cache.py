"""What the renderer keeps of its morphs from frame to frame: each morph view's quad and line
pairs, worked out once per asset and detail level, and the line texture's rows on the CPU.

A morph's quad and its pairs' constants (:func:`~peopletex.runtime.morph_geometry.morph_setup`,
or a flow morph's quad and entry) depend only on its view, its asset and its detail level, not on
where or how large it is drawn. A sprite hands out one shared view for each morph step
(``Sprite.current``), and a crowd shows the same steps frame after frame, so the renderer keeps
them: :class:`MorphTemplates` by view code (:class:`~peopletex.runtime.draw_batch.ViewTable`),
their constants in :class:`LineStore`, which the line texture mirrors (only rows that changed are
written). Morphs whose lines could change (a writable array, or lists) are worked out again each
frame, into the store's rows after the kept ones.
"""

from __future__ import annotations

import numpy as np

#: Line pairs (and flow entries) the store keeps from frame to frame before it begins again.
MAX_KEPT_PAIRS = 1 << 16

#: float32 values of one line pair's constants (six vec4) or one flow morph's entry.
PAIR_FLOATS = 24


class StoreFull(Exception):
    """The kept rows would pass :data:`MAX_KEPT_PAIRS`: begin again."""


class LineStore:
    """The rows of the line texture: ``kept`` rows kept from frame to frame, then this frame's
    others. :meth:`dirty` says which rows changed since the last :meth:`uploaded`."""

    def __init__(self, limit: int = MAX_KEPT_PAIRS):
        self.limit = int(limit)
        self.data = np.zeros((64, PAIR_FLOATS), np.float32)
        self.kept = 0
        self.used = 0
        self._dirty_from = 0

    def clear(self) -> None:
        self.kept = self.used = self._dirty_from = 0

    def begin_frame(self) -> None:
        """Forget the last frame's rows after the kept ones."""
        self.used = self.kept
        self._dirty_from = min(self._dirty_from, self.kept)

    def keep(self, rows: np.ndarray) -> int:
        """Keep ``rows`` (G, 24) for later frames; their first row's index. Only before any
        :meth:`add` of the frame."""
        if self.used != self.kept:
            raise RuntimeError("LineStore.keep() after add() in one frame")
        if self.kept + len(rows) > self.limit:
            raise StoreFull
        first = self._put(rows)
        self.kept = self.used
        return first

    def add(self, rows: np.ndarray) -> int:
        """This frame's ``rows``; their first row's index."""
        return self._put(rows)

    def _put(self, rows: np.ndarray) -> int:
        first = self.used
        end = first + len(rows)
        if end > len(self.data):
            cap = len(self.data)
            while cap < end:
                cap *= 2
            grown = np.zeros((cap, PAIR_FLOATS), np.float32)
            grown[:first] = self.data[:first]
            self.data = grown
        self.data[first:end] = rows
        self.used = end
        return first

    def dirty(self) -> tuple[int, int]:
        """The rows ``[start, end)`` written since the last upload."""
        return min(self._dirty_from, self.used), self.used

    def uploaded(self) -> None:
        self._dirty_from = self.used


class MorphTemplates:
    """One asset's morphs at one detail level, by view code: each one's quad (``rect``, relative
    to the feet), its line pairs' count (-2: drawn with its flow) and where its rows start in the
    :class:`LineStore`; and every view's instance values but for its place (:meth:`base`): what
    depends on the view, the asset and the level alone."""

    def __init__(self, asset, floats: int = 14, ints: int = 8):
        self.asset = asset
        self.row = np.full(64, -1, np.int64)  # view code -> row here, -1 where not kept
        self._rect = np.zeros((64, 4))
        self._count = np.zeros(64, np.int64)
        self._first = np.zeros(64, np.int64)
        self.kept = 0
        self._based = np.zeros(64, bool)  # view code -> its instance values are in _floats, _ints
        self._floats = np.zeros((64, floats))
        self._ints = np.zeros((64, ints), np.int32)

    def unbased(self, codes: np.ndarray) -> np.ndarray:
        """The codes among ``codes`` without instance values yet, each once (increasing)."""
        top = int(codes.max()) + 1
        if top > len(self._based):
            cap = _grown(len(self._based), top)
            self._based = np.concatenate([self._based, np.zeros(cap - len(self._based), bool)])
            self._floats = np.concatenate([self._floats, np.zeros((cap - len(self._floats), self._floats.shape[1]))])
            self._ints = np.concatenate([self._ints, np.zeros((cap - len(self._ints), self._ints.shape[1]), np.int32)])
        missing = ~self._based.take(codes)
        if not missing.any():
            return codes[:0]
        mark = np.zeros(len(self._based), bool)
        mark[codes[missing]] = True
        return np.flatnonzero(mark)

    def set_base(self, codes: np.ndarray, floats: np.ndarray, ints: np.ndarray) -> None:
        """The instance values of views ``codes`` (all below the size :meth:`unbased` made room for),
        with the quad, pair count and first row of those kept as morphs here (else a count of -1)."""
        self._floats[codes] = floats
        self._ints[codes] = ints
        self._based[codes] = True
        row = np.full(len(codes), -1, np.int64)
        inside = codes < len(self.row)
        row[inside] = self.row[codes[inside]]
        if (row >= 0).any():
            self._put_base(codes[row >= 0], row[row >= 0])

    def _put_base(self, codes: np.ndarray, rows: np.ndarray) -> None:
        self._floats[codes, 4:8] = self._rect[rows]
        self._ints[codes, 6] = self._count[rows]
        self._ints[codes, 7] = self._first[rows]

    def base(self, codes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The instance values of views ``codes`` (each based): fresh (K, floats) and (K, ints) arrays."""
        return self._floats.take(codes, axis=0), self._ints.take(codes, axis=0)

    @property
    def rect(self) -> np.ndarray:
        return self._rect[:self.kept]

    @property
    def count(self) -> np.ndarray:
        return self._count[:self.kept]

    @property
    def first(self) -> np.ndarray:
        return self._first[:self.kept]

    def rows(self, codes: np.ndarray) -> np.ndarray:
        """Each code's row, -1 where not kept."""
        out = np.full(len(codes), -1, np.int64)
        inside = codes < len(self.row)
        out[inside] = self.row[codes[inside]]
        return out

    def add(self, codes: np.ndarray, rect: np.ndarray, count: np.ndarray, first: np.ndarray) -> None:
        top = int(codes.max()) + 1 if len(codes) else 0
        if top > len(self.row):
            self.row = np.concatenate([self.row, np.full(_grown(len(self.row), top) - len(self.row), -1, np.int64)])
        start, end = self.kept, self.kept + len(codes)
        if end > len(self._count):
            cap = _grown(len(self._count), end)
            self._rect = np.concatenate([self._rect, np.zeros((cap - len(self._rect), 4))])
            self._count = np.concatenate([self._count, np.zeros(cap - len(self._count), np.int64)])
            self._first = np.concatenate([self._first, np.zeros(cap - len(self._first), np.int64)])
        self.row[codes] = np.arange(start, end)
        self._rect[start:end] = rect
        self._count[start:end] = count
        self._first[start:end] = first
        self.kept = end
        based = np.zeros(len(codes), bool)
        inside = codes < len(self._based)
        based[inside] = self._based[codes[inside]]
        if based.any():  # their instance values hold the morph's from now on
            self._put_base(codes[based], np.arange(start, end)[based])


def _grown(cap: int, need: int) -> int:
    while cap < need:
        cap *= 2
    return cap
