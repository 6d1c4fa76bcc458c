"""The reader: :func:`load` checks a file's preamble and header; :class:`Asset` serves its fields
and its frames."""

from __future__ import annotations

import operator
import os
import stat
import weakref
import zlib
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType
from typing import Any

import msgpack
import numpy as np

from ..errors import AssetError, UnknownActionError
from .frame_store import _FrameStore, _ReadAhead, _shutdown
from .schema import _REQUIRED_FIELDS, _STORED_FIELDS, _fail, _int, _is_int, _map, _unblob, _validate
from .values import (
    _PREAMBLE,
    ENCODINGS,
    FORMAT_VERSION,
    HEADER_BYTES_PER_CONTAINER,
    HEADER_CONTAINERS_FREE,
    MAGIC,
    MAX_DETAIL_LEVEL,
    MAX_HEADER_BYTES,
    PREAMBLE_SIZE,
    Action,
    FrameIndexError,
    Motif,
    MorphFlows,
    Placement,
    PoseTrack,
    Transition,
    _ArgumentError,
    is_detail_level,
)


class Asset:
    """One loaded asset: its header in memory, its frames decoded on demand.

    Made by :func:`load`. Immutable and safe to share between threads and
    between many sprites: arrays it returns are read-only, frames come from a
    thread-safe bounded LRU cache, and the file is read with ``os.pread`` so
    no file position is shared. Usable as a context manager; :meth:`close`
    stops the read-ahead thread and closes the file.
    """

    def __init__(self, path: Path, fd: int, version: int, data_start: int, raw: dict, canon: dict,
                 index: np.ndarray, cache_frames: int, readahead: int):
        self._path = path
        self._version = version
        self._raw = raw
        self._h = canon
        self._n = int(raw["frame_count"])
        self._encoding = raw["encoding"]
        self._index = index
        self._readahead_depth = readahead
        self._store = _FrameStore(fd, path, data_start, index, canon["placement"], self._encoding, cache_frames)
        self._readahead = _ReadAhead(self._store, readahead) if readahead > 0 else None
        self._finalizer = weakref.finalize(self, _shutdown, self._readahead, self._store)
        self._motifs = tuple(
            Motif(m["id"], m["length"], tuple((s, e) for s, e in m["occurrences"])) for m in canon["motifs"]
        )
        by_id = {m.id: m for m in self._motifs}
        self._actions = {a["name"]: Action(a["name"], a["motif"], by_id[a["motif"]].occurrences) for a in canon["actions"]}
        self._transitions = tuple(
            Transition(t["from"], t["to"], t["cost"], t["motif"], t["kind"], t["lines"], t.get("line_ids"))
            for t in canon["transitions"]
        )
        self._features = MappingProxyType(dict(canon["features"]))
        pose = canon.get("pose")
        self._pose = PoseTrack(pose["landmarks"], pose["presence"]) if pose else None
        self._root_motion = canon.get("root_motion")
        flows = canon.get("morph_flows")
        self._morph_flows = (None if not flows else
                             MorphFlows(flows["pairs"], flows["boxes"], flows.get("grids"), flows.get("codes"),
                                        flows.get("scales")))

    # -- header fields -------------------------------------------------------

    @property
    def path(self) -> Path:
        """The file this asset was loaded from."""
        return self._path

    @property
    def format_version(self) -> int:
        """The layout version of the file."""
        return self._version

    @property
    def fps(self) -> float:
        """Frames per second of the source footage."""
        return self._h["fps"]

    @property
    def frame_count(self) -> int:
        """Number of asset frames N."""
        return self._n

    def __len__(self) -> int:
        return self._n

    @property
    def source_size(self) -> tuple[int, int]:
        """(width, height) of the source footage in pixels."""
        return tuple(self._h["source_size"])

    @property
    def source_start(self) -> int:
        """Source frame number of asset frame 0 (asset frame i is source frame source_start + i)."""
        return self._h["source_start"]

    @property
    def encoding(self) -> str:
        """The frame encoding, one of :data:`ENCODINGS`."""
        return self._encoding

    @property
    def quality(self) -> int | None:
        """Quality setting of a lossy encoding, None for a lossless one."""
        return self._raw.get("quality")

    @property
    def actions(self) -> list[str]:
        """The action alphabet's names, most significant first."""
        return list(self._actions)

    def action(self, name: str) -> Action:
        """The action called ``name``.

        Raises
        ------
        UnknownActionError
            No such action; the message lists the known ones.
        """
        try:
            return self._actions[name]
        except (KeyError, TypeError):
            known = ", ".join(repr(a) for a in self._actions) or "none (this asset has no actions)"
            raise UnknownActionError(f"unknown action {name!r}; this asset knows {known}") from None

    @property
    def motifs(self) -> tuple[Motif, ...]:
        return self._motifs

    @property
    def transitions(self) -> tuple[Transition, ...]:
        return self._transitions

    @property
    def graph_segments(self) -> tuple[tuple[int, int], ...]:
        """Frame ranges ``(start, end)`` (end exclusive) inside the playable graph."""
        return tuple((s, e) for s, e in self._h["graph"]["segments"])

    @property
    def placements(self) -> np.ndarray:
        """Read-only int32 (N, 4): x, y, w, h of each crop in source pixels."""
        return self._h["placement"]

    @property
    def anchors(self) -> np.ndarray:
        """Read-only float32 (N, 4): centroid_x, centroid_y, feet_x, feet_y in source pixels."""
        return self._h["anchors"]

    @property
    def features(self) -> Mapping[str, np.ndarray]:
        """Read-only mapping of feature name to read-only float32 (N,)."""
        return self._features

    @property
    def pose(self) -> PoseTrack | None:
        """The person's skeleton per frame, or None when the asset was baked without one."""
        return self._pose

    @property
    def root_motion(self) -> np.ndarray | None:
        """Read-only float32 (N, 2): the feet's displacement (dx, dy) since the frame before, in
        source pixels; None for an asset baked before root motion was stored."""
        return self._root_motion

    @property
    def morph_flows(self) -> MorphFlows | None:
        """The baked optical flows of morph steps, by frame pair, or None for an asset baked
        without them (its morphs are drawn with their lines)."""
        return self._morph_flows

    @property
    def bake_settings(self) -> dict:
        """The bake settings recorded in the file (a copy)."""
        return _copy_plain(self._h["bake"])

    @property
    def header(self) -> dict:
        """The decoded header: stored blobs as read-only arrays, everything else plain (a copy)."""
        out = _copy_plain(self._raw)
        out.update(_copy_plain({k: v for k, v in self._h.items()}))
        out["index"] = self._index
        return out

    @property
    def chunk_sizes(self) -> np.ndarray:
        """Read-only uint64 (N,): encoded bytes of each frame."""
        return self._index[:, 1]

    def _frame_index(self, i: Any) -> int:
        try:
            j = operator.index(i)
        except TypeError:
            raise FrameIndexError(f"frame number must be an integer, got {type(i).__name__}") from None
        if not 0 <= j < self._n:
            raise FrameIndexError(f"frame {j} is out of range: this asset has frames 0..{self._n - 1}")
        return j

    def placement(self, i: int) -> Placement:
        """Where frame ``i``'s crop sits and its anchors, in source pixels."""
        i = self._frame_index(i)
        x, y, w, h = (int(v) for v in self._h["placement"][i])
        cx, cy, fx, fy = (float(v) for v in self._h["anchors"][i])
        return Placement(x, y, w, h, cx, cy, fx, fy)

    # -- frames --------------------------------------------------------------

    def frame(self, i: int, level: int = 0) -> np.ndarray:
        """Frame ``i``'s crop as a read-only uint8 (h, w, 4) RGBA array, straight alpha.

        Decoded on demand through the LRU cache; with read-ahead on, the next
        frames are then decoded on the background thread.

        Parameters
        ----------
        i : int
            The frame number.
        level : int, optional
            Detail level 0 (default, the crop itself) to
            :data:`~peopletex.asset_format.values.MAX_DETAIL_LEVEL`: the crop
            at 1/2**level of each side, rounded up, each texel one square
            block of the crop (the renderer draws small sprites from these;
            a JPEG chunk decodes that much faster). Each level is cached apart.

        Raises
        ------
        FrameIndexError
            ``i`` is not a frame number of this asset (an AssetError and an IndexError).
        AssetError
            ``level`` is not a detail level, the chunk is corrupt (checksum,
            size or decoding), or the asset is closed.
        """
        i = self._frame_index(i)
        if not is_detail_level(level):
            raise AssetError(f"detail level must be a whole number 0..{MAX_DETAIL_LEVEL}, got {level!r}")
        img = self._store.get(i, int(level))
        if self._readahead is not None:
            self._readahead.request(range(i + 1, min(i + 1 + self._readahead_depth, self._n)), int(level))
        return img

    def cache_info(self) -> dict:
        """Cache counters: ``hits``, ``misses``, ``prefetched``, ``size``, ``capacity``, ``bytes``, ``budget``."""
        s = self._store
        with s.lock:
            return {"hits": s.hits, "misses": s.misses, "prefetched": s.prefetched,
                    "size": len(s.cache), "capacity": s.capacity, "bytes": s.bytes, "budget": s.budget}

    @property
    def closed(self) -> bool:
        return self._store.closed

    def close(self) -> None:
        """Stop the read-ahead thread and close the file (header fields stay readable)."""
        self._finalizer()

    def __enter__(self) -> Asset:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __repr__(self) -> str:
        return (f"<Asset {str(self._path)!r}: {self._n} frames at {self.fps:g} fps, "
                f"{len(self._actions)} actions, {len(self._transitions)} transitions, {self._encoding}>")


def _copy_plain(o: Any) -> Any:
    """Copy maps and lists (depth already bounded by MAX_DEPTH); arrays are shared (read-only)."""
    if isinstance(o, Mapping):
        return {k: _copy_plain(v) for k, v in o.items()}
    if isinstance(o, list):
        return [_copy_plain(v) for v in o]
    return o


class _TooManyContainers(Exception):
    """Raised inside the header's unpacking when it holds more maps and lists than its budget."""


def _read_header(fd: int, path: Path, size: int) -> tuple[int, int, dict]:
    pre = os.pread(fd, PREAMBLE_SIZE, 0)
    head = pre[: len(MAGIC)]
    if head != MAGIC[: len(head)]:
        raise AssetError(f"{path}: not a peopletex asset (wrong magic bytes); give a .ptex file made by 'peopletex bake'")
    if len(pre) < PREAMBLE_SIZE:
        raise AssetError(f"{path}: truncated: {len(pre)} bytes is shorter than the {PREAMBLE_SIZE}-byte preamble")
    _, version, hlen, hcrc = _PREAMBLE.unpack(pre)
    if version > FORMAT_VERSION:
        raise AssetError(
            f"{path}: format version {version} is newer than this peopletex reads ({FORMAT_VERSION}); "
            "upgrade peopletex or re-bake the asset"
        )
    if version < 1:
        raise AssetError(f"{path}: format version {version} is not a valid version")
    if hlen > MAX_HEADER_BYTES:
        raise AssetError(f"{path}: header length {hlen} is above the {MAX_HEADER_BYTES}-byte limit (corrupt file)")
    if PREAMBLE_SIZE + hlen > size:
        raise AssetError(f"{path}: truncated: the header needs {PREAMBLE_SIZE + hlen} bytes, the file has {size}")
    blob = os.pread(fd, hlen, PREAMBLE_SIZE)
    if len(blob) != hlen:
        raise AssetError(f"{path}: truncated while reading the header")
    if zlib.crc32(blob) != hcrc:
        raise AssetError(f"{path}: header checksum mismatch (corrupt file); re-bake the asset")
    budget = HEADER_CONTAINERS_FREE + hlen // HEADER_BYTES_PER_CONTAINER
    count = 0

    def counted(obj):
        nonlocal count
        count += 1
        if count > budget:
            raise _TooManyContainers
        return obj

    try:
        raw = msgpack.unpackb(
            blob,
            raw=False,
            use_list=True,
            strict_map_key=True,
            max_str_len=hlen,
            max_bin_len=hlen,
            max_array_len=hlen,
            max_map_len=hlen // 2,
            max_ext_len=0,
            object_hook=counted,
            list_hook=counted,
        )
    except _TooManyContainers:
        raise AssetError(
            f"{path}: header holds more than {budget} maps and lists for its {hlen} bytes, far more than a "
            "baked asset has (corrupt or hostile file); re-bake the asset") from None
    except Exception as exc:  # msgpack raises several unrelated types on bad input
        raise AssetError(f"{path}: header is not valid msgpack ({type(exc).__name__}: {exc})") from exc
    return version, PREAMBLE_SIZE + hlen, raw


def load(path: str | os.PathLike, cache_frames: int = 64, readahead: int = 0) -> Asset:
    """Open an asset: read and validate its header; frames are decoded later, on demand.

    Parameters
    ----------
    path
        The ``.ptex`` file.
    cache_frames
        Most decoded frames kept in the LRU cache (0 disables the cache); the
        cache also holds at most :data:`.frame_store.CACHE_BYTES` of decoded pixels.
    readahead
        After ``frame(i)``, decode frames ``i+1 .. i+readahead`` on a
        background thread (0: no thread). Needs ``cache_frames > readahead``.

    Raises
    ------
    AssetError
        The file is missing or unreadable, is not an asset, has a newer format
        version, is truncated, or its header is corrupt or inconsistent. The
        message names the problem.
    """
    for name, v in (("cache_frames", cache_frames), ("readahead", readahead)):
        if not _is_int(v) or v < 0:
            raise _ArgumentError(f"{name} must be an integer >= 0, got {v!r}")
    if readahead and cache_frames <= readahead:
        raise _ArgumentError(
            f"readahead={readahead} needs cache_frames > readahead (got {cache_frames}): "
            "read-ahead frames are kept in the cache"
        )
    path = Path(path)
    try:
        # O_NONBLOCK: opening a FIFO for reading would otherwise wait for a writer forever;
        # it changes nothing for a regular file, and anything else is refused below.
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_NONBLOCK", 0))
    except FileNotFoundError:
        raise AssetError(f"{path}: no such asset file; bake one with 'peopletex bake'") from None
    except OSError as exc:
        raise AssetError(f"{path}: cannot open the asset: {exc.strerror or exc}") from exc
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise AssetError(f"{path}: not a regular file (a folder, a pipe or a device): give an asset file")
        version, data_start, raw = _read_header(fd, path, st.st_size)
        canon, index = _check_stored(raw, path)
        data_size = raw["data_size"]
        if data_start + data_size != st.st_size:
            what = "truncated" if data_start + data_size > st.st_size else "has trailing bytes"
            raise AssetError(
                f"{path}: {what}: header says {data_start + data_size} bytes, the file has {st.st_size}"
            )
        return Asset(path, fd, version, data_start, raw, canon, index, cache_frames, readahead)
    except AssetError:
        os.close(fd)
        raise
    except OSError as exc:
        os.close(fd)
        raise AssetError(f"{path}: cannot read the asset: {exc.strerror or exc}") from exc
    except BaseException:
        os.close(fd)
        raise


def _check_stored(raw: Any, path: Path) -> tuple[dict, np.ndarray]:
    """Validate a decoded stored header; return the canonical fields and the chunk index."""
    try:
        h = _map(raw, "(top level)", _STORED_FIELDS, _REQUIRED_FIELDS + ("frame_count", "encoding", "data_size", "index"))
        n = _int(h["frame_count"], "frame_count", 0, 1 << 31)
        enc = h["encoding"]
        if enc not in ENCODINGS:
            raise _fail("encoding", f"{enc!r} is not an encoding this peopletex reads ({', '.join(ENCODINGS)})")
        q = h.get("quality")
        if q is not None:
            _int(q, "quality", 1, 100)
        if "writer" in h and not isinstance(h["writer"], str):
            raise _fail("writer", "expected a string")
        data_size = _int(h["data_size"], "data_size", 0, 1 << 62)
        index = _unblob(h["index"], "index", "<u8")
        if index.shape != (n, 3):
            raise _fail("index", f"shape {index.shape}, expected ({n}, 3) for {n} frames")
        canon = _validate(h, n, stored=True)
        off, length, crc = index[:, 0], index[:, 1], index[:, 2]
        outside = (off > data_size) | (length > data_size - np.minimum(off, data_size))
        if outside.any():
            i = int(np.flatnonzero(outside)[0])
            raise _fail("index", f"frame {i} chunk ({int(off[i])}+{int(length[i])}) points outside the "
                        f"{data_size}-byte frame data")
        if (crc > 0xFFFFFFFF).any():
            raise _fail("index", "a chunk checksum does not fit in 32 bits")
        empty = canon["placement"][:, 2] == 0
        wrong = empty != (length == 0)
        if wrong.any():
            i = int(np.flatnonzero(wrong)[0])
            raise _fail("index", f"frame {i}: chunk length {int(length[i])} does not match its "
                        f"{canon['placement'][i, 2]}x{canon['placement'][i, 3]} placement")
    except AssetError as exc:
        raise AssetError(f"{path}: {exc}") from None
    return canon, index
