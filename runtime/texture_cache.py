"""A bounded GPU cache of one asset's frames at one detail level: a texture array of slots, LRU.

The asset's frames are decoded on demand (``asset.frame(i)``, or
``asset.frame(i, level)`` at a detail level above 0: each side 1/2**level)
and uploaded into the layers ("slots") of one fixed-size ``RGBA8`` texture
array, each slot as large as the asset's largest crop at that level (known
up front from ``asset.placements``). A frame's crop sits at the slot's top-left corner;
the rest of the slot is never read, because the shaders fetch texels by hand
and treat everything outside the frame's own ``(w, h)`` as transparent.

Crops are uploaded as the asset decodes them, straight alpha, with no work
on the CPU; the shaders premultiply each texel as they fetch it
(``shaders/bilinear.glsl``; the numpy reference is
``premultiplied`` of ``tests/reference_morph.py``) and blend with
``(ONE, ONE_MINUS_SRC_ALPHA)``.

Uploads are batched: :meth:`TextureCache.prepare` takes every frame one
draw needs, decodes all the missing ones, then writes them, before any
drawing starts. When the cache is full the least recently used frame that
the batch does not need gives up its slot.
"""

from __future__ import annotations

import os
import threading
import time
from collections import OrderedDict
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from ..asset_format.image_codecs import level_size
from ..asset_format.values import MAX_DETAIL_LEVEL, is_detail_level
from ..errors import AssetError, RenderError

PARALLEL_DECODE_MIN = 4  # frames in one batch before decoding is spread over threads
_POOL: ThreadPoolExecutor | None = None
_POOL_LOCK = threading.Lock()


def _decoder_pool() -> ThreadPoolExecutor:
    """One small thread pool for frame decoding, shared by every cache, made on first use."""
    global _POOL
    with _POOL_LOCK:
        if _POOL is None:
            _POOL = ThreadPoolExecutor(max_workers=max(1, min(4, os.cpu_count() or 1)),
                                       thread_name_prefix="peopletex-decode")
        return _POOL

#: Slots used when the caller does not say.
DEFAULT_SLOTS = 64

#: The texture array never takes more than this many bytes (it gets fewer slots).
MAX_CACHE_BYTES = 256 << 20

#: Frames decoded ahead (:meth:`TextureCache.prefetch`) that may wait for a draw, per cache.
PREFETCH_LIMIT = 256


@dataclass
class CacheStats:
    """Counters since the cache was made (or since :meth:`TextureCache.reset_stats`)."""

    hits: int = 0
    misses: int = 0
    uploads: int = 0
    evictions: int = 0
    upload_bytes: int = 0
    decode_s: float = 0.0  # time a draw spent decoding (or waiting for a decode begun ahead)
    upload_s: float = 0.0
    prefetched: int = 0  # decodes begun ahead by prefetch()
    prefetch_hits: int = 0  # frames a draw needed that prefetch() had begun decoding
    prefetch_dropped: int = 0  # begun ahead but dropped unused (more than PREFETCH_LIMIT waited)

    @property
    def hit_rate(self) -> float:
        """Share of the frames draws needed that were on the GPU already (0 before any draw)."""
        total = self.hits + self.misses
        return self.hits / total if total else 0.0


class TextureCache:
    """The frames of one asset on the GPU, at most ``slots`` of them at once.

    Parameters
    ----------
    ctx : moderngl.Context
    asset : peopletex.Asset
        Anything with ``placements`` ((N, 4) x, y, w, h) and ``frame(i)``
        (uint8 RGBA (h, w, 4), straight alpha); above level 0, ``frame(i, level)``
        (the crop at :func:`~peopletex.asset_format.image_codecs.level_size`).
    slots : int, optional
        Number of frames held at once, >= 2 (a morph needs two). Fewer are
        made where the texture array would pass ``max_bytes`` or the
        driver's layer limit. Default ``DEFAULT_SLOTS`` (or the frame count
        when that is smaller).
    max_bytes : int, optional
        The most GPU memory the texture array may take (default
        ``MAX_CACHE_BYTES``, 256 MiB); never fewer than 2 slots.
    level : int, optional
        The detail level its frames are held at (default 0, full size).

    Attributes
    ----------
    texture : moderngl.TextureArray or None
        The slots; None when every frame of the asset is empty.
    level : int
    texel : int
        Crop pixels per texel along each side, 2**level.
    slot_size : (int, int)
        Width and height of a slot (the largest crop, at the cache's level).
    capacity : int
        Number of slots.
    nbytes : int
        GPU memory the texture array takes.
    stats : CacheStats
    """

    def __init__(self, ctx, asset, slots: int | None = None, max_bytes: int | None = None, level: int = 0):
        if slots is not None and (not isinstance(slots, (int, np.integer)) or slots < 2):
            raise RenderError(f"a texture cache needs at least 2 slots (a morph shows two frames), got {slots!r}")
        if max_bytes is not None and (isinstance(max_bytes, bool) or not isinstance(max_bytes, (int, np.integer))
                                      or max_bytes <= 0):
            raise RenderError(f"max_bytes must be a whole number of bytes above 0, got {max_bytes!r}")
        if not is_detail_level(level):
            raise RenderError(f"detail level must be a whole number 0..{MAX_DETAIL_LEVEL}, got {level!r}")
        self.ctx = ctx
        self.asset = asset
        self.level = int(level)
        self.texel = 1 << self.level
        placements = np.asarray(asset.placements)
        sizes = placements[:, 2:4].astype(np.int64) if len(placements) else np.zeros((0, 2), np.int64)
        self._sizes = np.stack(level_size(sizes[:, 0], sizes[:, 1], self.level), axis=1)  # at the level
        self.frame_count = len(placements)
        sw = int(self._sizes[:, 0].max()) if self.frame_count else 0
        sh = int(self._sizes[:, 1].max()) if self.frame_count else 0
        self.slot_size = (sw, sh)
        max_side = int(ctx.info.get("GL_MAX_TEXTURE_SIZE", 2048))
        if sw > max_side or sh > max_side:
            raise AssetError(
                f"the asset's largest frame crop is {sw}x{sh} pixels; this GPU's textures "
                f"stop at {max_side}x{max_side}: bake with a smaller source size"
            )
        want = DEFAULT_SLOTS if slots is None else int(slots)
        if slots is None:
            want = max(2, min(want, self.frame_count))
        max_layers = int(ctx.info.get("GL_MAX_ARRAY_TEXTURE_LAYERS", 256))
        budget = MAX_CACHE_BYTES if max_bytes is None else int(max_bytes)
        by_memory = max(2, budget // max(1, sw * sh * 4))
        self.capacity = int(max(2, min(want, max_layers, by_memory)))
        self.nbytes = self.capacity * sw * sh * 4 if sw and sh else 0
        self.texture = None
        if sw > 0 and sh > 0:
            self.texture = ctx.texture_array((sw, sh, self.capacity), 4, dtype="f1")
            self.texture.filter = (_nearest(), _nearest())
            self.texture.repeat_x = False
            self.texture.repeat_y = False
        # The LRU as arrays, so that a draw of many frames is a few numpy calls: each frame's slot
        # (-1: not resident), each slot's frame (-1: free), and when each resident frame was last needed.
        self._empty = (self._sizes == 0).any(axis=1) if self.frame_count else np.zeros(0, bool)
        self._slot = np.full(self.frame_count, -1, np.int64)
        self._owner = np.full(self.capacity, -1, np.int64)
        self._stamp = np.zeros(self.frame_count, np.int64)
        self._clock = 0
        self._count = 0  # resident frames
        self._ahead: OrderedDict[int, object] = OrderedDict()  # frame -> Future of its decode, oldest first
        self.stats = CacheStats()

    # ------------------------------------------------------------------ queries

    def size_of(self, frame: int) -> tuple[int, int]:
        """Asset frame ``frame``'s (w, h) in texels, at the cache's level."""
        w, h = self._sizes[self._check(frame)]
        return int(w), int(h)

    def is_empty(self, frame: int) -> bool:
        """Whether asset frame ``frame`` has no pixels (no person)."""
        w, h = self._sizes[self._check(frame)]
        return w == 0 or h == 0

    @property
    def resident(self) -> tuple[int, ...]:
        """Frames on the GPU now, least recently used first."""
        frames = self._owner[self._owner >= 0]
        return tuple(frames[np.argsort(self._stamp[frames], kind="stable")].tolist())

    @property
    def fill(self) -> float:
        """How full the cache is: resident frames over slots (0 to 1)."""
        return self._count / self.capacity

    def slot_of(self, frame: int) -> int | None:
        """The slot holding ``frame``, or None when it is not resident (no upload)."""
        slot = int(self._slot[self._check(frame)])
        return None if slot < 0 else slot

    def _check(self, frame) -> int:
        if not isinstance(frame, (int, np.integer)) or not 0 <= frame < self.frame_count:
            raise AssetError(f"frame {frame!r} is not in this asset (it has frames 0..{self.frame_count - 1})")
        return int(frame)

    # ------------------------------------------------------------------ loading

    def prepare(self, frames) -> dict[int, int]:
        """Make every frame in ``frames`` resident, uploading the missing ones in one batch.

        Parameters
        ----------
        frames : iterable of int
            Asset frame indices one draw needs (repeats are fine).

        Returns
        -------
        dict
            Frame -> slot (texture array layer). Empty frames map to 0 and
            take no slot; the shaders draw nothing for them.

        Raises
        ------
        ValueError
            More distinct non-empty frames than the cache has slots; split
            the draw (the renderer does).
        AssetError
            A frame index outside the asset, or a frame that does not decode
            to its placement's size.
        """
        wanted = self.distinct_frames(frames)
        slots = self.prepare_slots(wanted)
        return dict(zip(wanted.tolist(), np.where(self._empty[wanted], 0, slots[wanted]).tolist()))

    def distinct_frames(self, frames) -> np.ndarray:
        """``frames`` checked (each in the asset, else :class:`AssetError`), each once, in the order
        first asked, as an int64 array."""
        if isinstance(frames, np.ndarray) and frames.dtype.kind in "iu":
            arr = frames.astype(np.int64, copy=False).ravel()
        else:
            frames = list(frames)
            if not all(isinstance(f, (int, np.integer)) and not isinstance(f, bool) for f in frames):
                for f in frames:
                    self._check(f)
            arr = np.array(frames, dtype=np.int64).reshape(-1)
        bad = (arr < 0) | (arr >= self.frame_count)
        if bad.any():
            self._check(int(arr[np.argmax(bad)]))
        if len(arr) < 2:
            return arr
        # each frame's first place in ``arr`` (the frame table is small: no sort of the frames)
        first = np.full(self.frame_count, len(arr), np.int64)
        np.minimum.at(first, arr, np.arange(len(arr)))
        first = first[first < len(arr)]
        if len(first) == len(arr):
            return arr
        first.sort()
        return arr[first]

    def prepare_slots(self, frames, distinct: bool = False) -> np.ndarray:
        """:meth:`prepare` without the dict: returns the cache's frame -> slot table over all the
        asset's frames, right for every non-empty frame asked for (read it before the next
        prepare). ``frames`` as for :meth:`prepare` (an integer array is fastest); ``distinct``:
        they are an int64 array that :meth:`distinct_frames` returned (checked, each once)."""
        wanted = frames if distinct else self.distinct_frames(frames)
        live = wanted[~self._empty[wanted]]
        if len(live) > self.capacity:
            raise RenderError(
                f"one draw needs {len(live)} distinct frames but the texture cache holds "
                f"{self.capacity}; draw fewer sprites at once or make the cache larger"
            )
        hit = self._slot[live] >= 0
        hits, missing = live[hit], live[~hit]
        self.stats.hits += len(hits)
        self.stats.misses += len(missing)
        images = self._decode(missing.tolist())  # before any slot changes hands, so a bad frame leaves the cache intact
        # The needed resident frames become the youngest, in the order asked, then the new ones.
        self._stamp[hits] = self._clock + np.arange(len(hits))
        self._clock += len(hits)
        if len(missing):
            free = np.flatnonzero(self._owner < 0)[: len(missing)]  # free slots, lowest first
            evict = len(missing) - len(free)
            if evict:
                frames_in = self._owner[self._owner >= 0]
                oldest = frames_in[np.argsort(self._stamp[frames_in], kind="stable")[:evict]]
                taken = self._slot[oldest]
                self._slot[oldest] = -1
                self.stats.evictions += evict
                free = np.concatenate([free, taken])
            self._slot[missing] = free
            self._owner[free] = missing
            self._stamp[missing] = self._clock + np.arange(len(missing))
            self._clock += len(missing)
            self._count += len(missing) - evict
        self._upload(missing.tolist(), images)
        return self._slot

    def prefetch(self, frames) -> int:
        """Begin decoding frames a later draw will need, on the shared decode pool.

        ``frames`` are asset frame indices, soonest first (``Sprite.upcoming``
        says which). Frames on the GPU, already begun or empty are skipped;
        past :data:`PREFETCH_LIMIT` waiting decodes the oldest is dropped. A
        draw that needs a frame begun here takes its decode (waiting for it if
        it is still running) instead of decoding it again; a decode that
        failed raises then, as a draw's own would. Returns how many began.
        """
        started = 0
        for f in frames:
            f = self._check(f)
            if self._slot[f] >= 0 or f in self._ahead or self._empty[f]:
                continue
            if len(self._ahead) >= PREFETCH_LIMIT:
                _, old = self._ahead.popitem(last=False)
                old.cancel()
                self.stats.prefetch_dropped += 1
            self._ahead[f] = _decoder_pool().submit(self._decode_one, f)
            started += 1
        self.stats.prefetched += started
        return started

    def _decode_one(self, f: int) -> np.ndarray:
        img = np.asarray(self.asset.frame(f, self.level) if self.level else self.asset.frame(f))
        w, h = (int(v) for v in self._sizes[f])
        if img.shape != (h, w, 4) or img.dtype != np.uint8:
            raise AssetError(
                f"frame {f} decoded to {img.dtype} {img.shape}, but its placement says ({h}, {w}, 4) uint8"
                + (f" at detail level {self.level}" if self.level else "")
            )
        return img

    def _decode(self, frames) -> list[np.ndarray]:
        """Decode frames, in order; a batch is spread over the CPU cores
        (the image decoders release the GIL), an error is raised in order."""
        t0 = time.perf_counter()
        ahead = {f: self._ahead.pop(f) for f in frames if f in self._ahead}
        self.stats.prefetch_hits += len(ahead)
        rest = [f for f in frames if f not in ahead]
        if len(rest) >= PARALLEL_DECODE_MIN:
            fresh = dict(zip(rest, _decoder_pool().map(self._decode_one, rest)))
        else:
            fresh = {f: self._decode_one(f) for f in rest}
        images = [ahead[f].result() if f in ahead else fresh[f] for f in frames]
        self.stats.decode_s += time.perf_counter() - t0
        return images

    def _upload(self, frames, images) -> None:
        if not frames:
            return
        t0 = time.perf_counter()
        for f, img in zip(frames, images):
            h, w = img.shape[:2]
            self.texture.write(np.ascontiguousarray(img), viewport=(0, 0, int(self._slot[f]), w, h, 1))
            self.stats.upload_bytes += img.nbytes
        self.stats.uploads += len(frames)
        self.stats.upload_s += time.perf_counter() - t0

    # ------------------------------------------------------------------ upkeep

    def use(self, location: int = 0) -> None:
        """Bind the texture array to texture unit ``location``."""
        if self.texture is not None:
            self.texture.use(location)

    def reset_stats(self) -> None:
        self.stats = CacheStats()

    def clear(self) -> None:
        """Forget every resident frame and every decode begun ahead (the texture stays allocated)."""
        for fut in self._ahead.values():
            fut.cancel()
        self._ahead.clear()
        self._slot[:] = -1
        self._owner[:] = -1
        self._count = 0

    def release(self) -> None:
        """Free the GPU texture; the cache is unusable afterwards."""
        if self.texture is not None:
            self.texture.release()
            self.texture = None
        self.clear()

    def __repr__(self) -> str:
        return (
            f"TextureCache(level={self.level}, slots={self.capacity}, slot_size={self.slot_size[0]}x{self.slot_size[1]}, "
            f"resident={self._count} ({self.fill:.0%} of {self.nbytes / 2**20:.1f} MiB), "
            f"hit rate {self.stats.hit_rate:.0%})"
        )


def _nearest():
    import moderngl

    return moderngl.NEAREST
