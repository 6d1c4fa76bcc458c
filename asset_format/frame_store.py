"""The reader's frame store: chunks read with ``os.pread``, decoded into a bounded LRU cache, and
the read-ahead thread that decodes the frames after the last one asked for."""

from __future__ import annotations

import collections
import os
import threading
import zlib
from pathlib import Path

import numpy as np

from ..errors import AssetError
from .image_codecs import _decode

CACHE_BYTES = 128 << 20
"""The most decoded bytes one asset's frame cache holds, whatever ``cache_frames`` says."""


class _FrameStore:
    """The open file, its chunk index and the LRU cache of decoded frames.

    Kept apart from :class:`Asset` so the read-ahead thread and the finaliser
    hold no reference to the Asset itself.
    """

    def __init__(self, fd: int, path: Path, data_start: int, index: np.ndarray, placement: np.ndarray,
                 encoding: str, cache_frames: int):
        self.fd = fd
        self.path = path
        self.data_start = data_start
        self.offsets = index[:, 0].tolist()
        self.lengths = index[:, 1].tolist()
        self.crcs = index[:, 2].tolist()
        self.sizes = placement[:, 2:4].tolist()
        self.encoding = encoding
        self.capacity = cache_frames
        self.budget = CACHE_BYTES
        self.bytes = 0  # decoded bytes held in the cache
        self.cache: collections.OrderedDict[tuple[int, int], np.ndarray] = collections.OrderedDict()  # (frame, level)
        self.inflight: dict[tuple[int, int], threading.Event] = {}
        self.lock = threading.Lock()
        self.io = threading.Condition()
        self.active = 0
        self.mine = threading.local()  # reads in progress on the current thread
        self.closed = False
        self.hits = self.misses = self.prefetched = 0

    def get(self, i: int, level: int = 0) -> np.ndarray:
        """Frame i (at detail ``level``) from the cache, or decoded now (waiting for a decode already under way)."""
        key = (i, level)
        while True:
            with self.lock:
                if self.closed:
                    raise AssetError(f"{self.path}: the asset is closed; load it again to read frames")
                img = self.cache.get(key)
                if img is not None:
                    self.cache.move_to_end(key)
                    self.hits += 1
                    return img
                busy = self.inflight.get(key)
                if busy is None:
                    self.misses += 1
                    break
            busy.wait()  # another thread is decoding this frame: use its result
            with self.lock:
                img = self.cache.get(key)
                if img is not None:
                    self.cache.move_to_end(key)
                    self.hits += 1
                    return img
            # it failed or was evicted already: decode it here (the loop rechecks)
        return self._decode_once(key)

    def prefetch(self, i: int, level: int = 0) -> None:
        """Decode frame i (at detail ``level``) into the cache unless it is cached or being decoded."""
        key = (i, level)
        with self.lock:
            if self.closed or key in self.cache or key in self.inflight:
                return
        self._decode_once(key, prefetch=True)

    def _decode_once(self, key: tuple[int, int], prefetch: bool = False) -> np.ndarray:
        with self.lock:
            busy = self.inflight.get(key)
            if busy is not None and prefetch:
                return None
            done = threading.Event()
            self.inflight[key] = done
        try:
            img = self.decode(*key)
            self.put(key, img, prefetch)
            return img
        finally:
            with self.lock:
                if self.inflight.get(key) is done:
                    del self.inflight[key]
            done.set()

    def put(self, key: tuple[int, int], img: np.ndarray, prefetch: bool = False) -> None:
        if self.capacity <= 0 or img.nbytes > self.budget:
            return  # a frame larger than the whole budget is decoded for its caller only
        with self.lock:
            if prefetch:
                self.prefetched += 1
            old = self.cache.pop(key, None)
            if old is not None:
                self.bytes -= old.nbytes
            self.cache[key] = img
            self.bytes += img.nbytes
            while len(self.cache) > self.capacity or self.bytes > self.budget:
                _, gone = self.cache.popitem(last=False)
                self.bytes -= gone.nbytes

    def read(self, i: int) -> bytes:
        length = self.lengths[i]
        with self.io:
            if self.closed:
                raise AssetError(f"{self.path}: the asset is closed; load it again to read frames")
            self.active += 1
            self.mine.n = getattr(self.mine, "n", 0) + 1
        try:
            data = os.pread(self.fd, length, self.data_start + self.offsets[i]) if length else b""
        except OSError as exc:
            raise AssetError(f"{self.path}: cannot read frame {i}: {exc.strerror or exc}") from exc
        finally:
            with self.io:
                self.active -= 1
                self.mine.n -= 1
                self.io.notify_all()
        if len(data) != length:
            raise AssetError(f"{self.path}: frame {i} is truncated ({len(data)} of {length} bytes); re-bake the asset")
        return data

    def decode(self, i: int, level: int = 0) -> np.ndarray:
        data = self.read(i)
        if zlib.crc32(data) != self.crcs[i]:
            raise AssetError(f"{self.path}: frame {i} chunk checksum mismatch (corrupt file); re-bake the asset")
        w, h = self.sizes[i]
        if w == 0:
            img = np.zeros((0, 0, 4), np.uint8)
        else:
            try:
                img = _decode(self.encoding, data, w, h, level)
            except Exception as exc:  # OpenCV raises cv2.error, parsers ValueError/IndexError
                raise AssetError(f"{self.path}: frame {i} chunk cannot be decoded as {self.encoding}: {exc}") from exc
        img.flags.writeable = False
        return img

    def close(self) -> None:
        with self.io:
            if self.closed:
                return
            with self.lock:
                self.closed = True
                self.cache.clear()
                self.bytes = 0
            # Wait for reads on other threads; one on this thread (a finaliser run by
            # the garbage collector inside a read) cannot finish before we return.
            while self.active - getattr(self.mine, "n", 0) > 0:
                self.io.wait()
        os.close(self.fd)


class _ReadAhead:
    """A daemon thread that decodes the frames after the last one asked for."""

    def __init__(self, store: _FrameStore, depth: int):
        self.store = store
        self.depth = depth
        self.cond = threading.Condition()
        self.wanted: collections.deque[tuple[int, int]] = collections.deque()  # (frame, level)
        self.stopping = False
        self.busy = False
        self.thread = threading.Thread(target=self._run, name="peopletex-readahead", daemon=True)
        self.thread.start()

    def request(self, indices: range, level: int = 0) -> None:
        with self.cond:
            for i in indices:
                if (i, level) not in self.wanted:
                    self.wanted.append((i, level))
            while len(self.wanted) > 2 * self.depth:
                self.wanted.popleft()
            self.cond.notify_all()

    def _run(self) -> None:
        while True:
            with self.cond:
                self.busy = False
                self.cond.notify_all()
                while not self.wanted and not self.stopping:
                    self.cond.wait()
                if self.stopping:
                    return
                i, level = self.wanted.popleft()
                self.busy = True
            try:
                self.store.prefetch(i, level)
            except AssetError:
                # Not cached: the same error is raised when frame(i) is asked for.
                continue

    def wait_idle(self, timeout: float | None = None) -> bool:
        """Block until no read-ahead work is queued or running; False on timeout."""
        with self.cond:
            return self.cond.wait_for(lambda: self.stopping or (not self.wanted and not self.busy), timeout)

    def stop(self) -> None:
        with self.cond:
            self.stopping = True
            self.wanted.clear()
            self.cond.notify_all()
        if threading.current_thread() is not self.thread:
            self.thread.join()

    @property
    def alive(self) -> bool:
        return self.thread.is_alive()


def _shutdown(readahead: _ReadAhead | None, store: _FrameStore) -> None:
    if readahead is not None:
        readahead.stop()
    store.close()

