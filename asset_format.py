"""The asset file: one baked person, written by the baker and streamed by the runtime.

An asset holds the person's tight RGBA crop for every footage frame, where each
crop sits in the source frame, the per-frame features the motif search used
(section 2.1 of the paper), the motifs and the action alphabet built from them
(section 2.2), and the transition table with its Beier-Neely morph lines
(sections 3.1 and 3.2).

Byte layout (all integers little-endian)::

    offset  size  field
    0       8     MAGIC            b"\\x89PTEX\\r\\n\\x1a"
    8       4     format version   uint32, FORMAT_VERSION
    12      4     header length    uint32, bytes of the msgpack header
    16      4     header CRC-32    uint32, zlib.crc32 of the header bytes
    20      H     header           msgpack map (see docs/asset-format.md)
    20+H    D     frame data       the frame chunks; the header's ``index``
                                   gives each chunk's (offset, length, crc32),
                                   offsets counted from the start of this section

Every field is documented in ``docs/asset-format.md``. The writer
(:class:`AssetWriter`) and the reader (:func:`load`, :class:`Asset`) share one
validator, so a file the writer accepts is a file the reader accepts.
"""

from __future__ import annotations

import collections
import math
import operator
import os
import stat
import struct
import tempfile
import threading
import weakref
import zlib
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType
from typing import Any, NamedTuple

import msgpack
import numpy as np

from .errors import AssetError, UnknownActionError

__all__ = [
    "MAGIC",
    "FORMAT_VERSION",
    "ENCODINGS",
    "DEFAULT_ENCODING",
    "FEATURE_NAMES",
    "AssetWriter",
    "Asset",
    "Motif",
    "Action",
    "Transition",
    "Placement",
    "PoseTrack",
    "POSE_LANDMARKS",
    "MIN_FPS",
    "MAX_FPS",
    "FrameIndexError",
    "load",
]

MAGIC = b"\x89PTEX\r\n\x1a"
"""First 8 bytes of every asset (a high byte and CR LF catch text-mode copies)."""

FORMAT_VERSION = 1
"""The layout version this module writes; it reads every version up to this one."""

_PREAMBLE = struct.Struct("<8sIII")  # magic, version, header length, header crc32
PREAMBLE_SIZE = _PREAMBLE.size  # 20

MAX_HEADER_BYTES = 1 << 28
# A map or list costs 56 to 64 bytes of memory however small it is in the file (an empty one is
# one byte there). Headers the baker writes hold one per 85 bytes or more (the demo's asset; its
# per-frame tables are single blobs, each fork one map with a blob of lines); a header with more
# than one per HEADER_BYTES_PER_CONTAINER bytes is refused as it is read, which keeps a hostile
# header's memory within about 8 times its size (a list of nils: 8 bytes a slot).
HEADER_BYTES_PER_CONTAINER = 16
HEADER_CONTAINERS_FREE = 4096  # maps and lists any header may hold, whatever its size
"""Largest header accepted (256 MiB; a 9,000-frame header is about 1 MB)."""

MAX_DEPTH = 12
"""Deepest nesting of maps and lists accepted in a header (the schema needs 6)."""

MAX_FRAME_SIDE = 8192
"""Largest crop width or height accepted, in pixels (bounds what one decode allocates)."""

ENCODINGS = ("jpeg", "webp", "webp_lossless", "png")
"""Frame encodings. ``jpeg`` is JPEG colour plus a zlib-coded alpha plane."""

DEFAULT_ENCODING = "jpeg"
"""Chosen by measured size against decode time: see docs/asset-format.md."""

_DEFAULT_QUALITY = {"jpeg": 90, "webp": 90, "webp_lossless": None, "png": None}
_LOSSY = ("jpeg", "webp")

FEATURE_NAMES = (
    "bbox_x",
    "bbox_y",
    "bbox_w",
    "bbox_h",
    "aspect",
    "area",
    "centroid_x",
    "centroid_y",
)
"""The per-frame features the baker records (section 2.1); others may be added."""

MIN_FPS, MAX_FPS = 0.001, 1000.0
"""The frame rates an asset may have (and ``bake --fps`` accepts): every time product stays finite."""

CACHE_BYTES = 128 << 20
"""The most decoded bytes one asset's frame cache holds, whatever ``cache_frames`` says."""

POSE_LANDMARKS = 33
"""Landmarks per frame in the optional ``pose`` field: MediaPipe's body landmarks, in its order."""

_TRANSITION_KINDS = ("fork", "exit", "mirror")
_USER_FIELDS = (
    "fps",
    "source_size",
    "source_start",
    "placement",
    "anchors",
    "features",
    "pose",
    "root_motion",
    "motifs",
    "actions",
    "transitions",
    "graph",
    "bake",
)
_REQUIRED_FIELDS = ("fps", "source_size", "placement")
_STORED_FIELDS = _USER_FIELDS + ("frame_count", "encoding", "quality", "data_size", "index", "writer")
_BLOB_DTYPES = ("|u1", "<i4", "<u4", "<u8", "<f4")
_INT32_MAX = (1 << 31) - 1


# ----------------------------------------------------------------------------
# Public value types
# ----------------------------------------------------------------------------


class Motif(NamedTuple):
    """A repeated pattern found in the footage (section 2.2).

    ``occurrences`` are ``(start, end)`` asset frame ranges, end exclusive.
    """

    id: int
    length: int
    occurrences: tuple[tuple[int, int], ...]


class Action(NamedTuple):
    """A letter of the action alphabet: a named motif and where it occurs."""

    name: str
    motif: int
    occurrences: tuple[tuple[int, int], ...]


class Transition(NamedTuple):
    """A jump from asset frame ``src`` to ``dst`` instead of ``src + 1`` (section 3.1).

    ``lines`` is a read-only float32 (L, 8) array of Beier-Neely line pairs
    ``ax0, ay0, ax1, ay1, bx0, by0, bx1, by1``: line a in frame ``src``'s source
    coordinates, line b in frame ``dst``'s (section 3.2).
    """

    src: int
    dst: int
    cost: float
    motif: int
    kind: str
    lines: np.ndarray


class Placement(NamedTuple):
    """Where frame i's crop sits in its source frame, in source pixels."""

    x: int
    y: int
    w: int
    h: int
    centroid_x: float
    centroid_y: float
    feet_x: float
    feet_y: float


class PoseTrack(NamedTuple):
    """The person's 2-D skeleton in every frame (the optional ``pose`` field).

    ``landmarks`` is a read-only float32 (N, 33, 3) array: x and y in source
    pixels and a visibility in [0, 1], for MediaPipe's 33 body landmarks in
    its order (0 nose, 11/12 shoulders, 13/14 elbows, 15/16 wrists, 23/24
    hips, 25/26 knees, 27/28 ankles, ...); all NaN on a frame where no pose
    was found. ``presence`` is the model's pose-presence probability per
    frame (0 where it did not run).
    """

    landmarks: np.ndarray
    presence: np.ndarray

    @property
    def found(self) -> np.ndarray:
        """Bool (N,): frames that have a pose."""
        return np.isfinite(self.landmarks[:, 0, 0])


class FrameIndexError(AssetError, IndexError):
    """A frame number outside ``0 .. frame_count - 1``."""


class _ArgumentError(AssetError, ValueError):
    """A bad argument to the writer or the reader (not a bad file)."""


# ----------------------------------------------------------------------------
# Frame encodings
# ----------------------------------------------------------------------------


def _cv2():
    import cv2

    return cv2


def _fill_transparent(rgb: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """Spread visible colours into fully transparent pixels before lossy coding.

    Lossy coders smear colour across edges; filling the transparent area with
    nearby visible colour (a local average taken at 1/8 scale, then scaled
    back up) keeps dark fringes out of the soft alpha edge and makes the chunk
    smaller. Pixels with alpha > 0 are left untouched.

    Parameters
    ----------
    rgb
        Contiguous uint8 (h, w, 3), any channel order.
    alpha
        Contiguous uint8 (h, w).
    """
    cv2 = _cv2()
    h, w = alpha.shape
    seen = (alpha > 0).view(np.uint8) * np.uint8(255)  # 255 where visible (cv2.compare takes a 1x1 array for a scalar)
    visible = cv2.countNonZero(seen)
    if visible == h * w:
        return rgb
    if visible == 0:
        return np.zeros_like(rgb)
    col = cv2.bitwise_and(rgb, rgb, mask=seen)
    small = (max(1, w // 8), max(1, h // 8))
    ws = cv2.resize(seen, small, interpolation=cv2.INTER_AREA).astype(np.float32).reshape(small[1], small[0], 1)
    cs = cv2.resize(col, small, interpolation=cv2.INTER_AREA).astype(np.float32).reshape(small[1], small[0], 3)
    mean = np.array(cv2.mean(rgb, mask=seen)[:3], np.float32)
    avg = np.where(ws > 0.5, cs * 255 / np.maximum(ws, 0.5), mean)
    up = cv2.resize(np.clip(avg + 0.5, 0, 255).astype(np.uint8), (w, h), interpolation=cv2.INTER_LINEAR)
    out = rgb.copy()
    cv2.copyTo(up.reshape(h, w, 3), cv2.bitwise_not(seen), out)
    return out


def _check_side(w: int, h: int, shape) -> None:
    if h > MAX_FRAME_SIDE or w > MAX_FRAME_SIDE:
        raise _ArgumentError(f"frame of shape {shape} is above the {MAX_FRAME_SIDE}-pixel limit")


def encode_frame(encoding: str, quality: int | None, rgba: np.ndarray) -> tuple[bytes, tuple[int, int]]:
    """One RGBA crop as the bytes an :class:`AssetWriter` spools, and its (w, h).

    ``rgba`` is uint8 (h, w, 4), straight alpha; (0, 0, 4) is an empty frame (no bytes).
    """
    if not isinstance(rgba, np.ndarray) or rgba.dtype != np.uint8 or rgba.ndim != 3 or rgba.shape[2] != 4:
        got = f"{rgba.dtype} {rgba.shape}" if isinstance(rgba, np.ndarray) else type(rgba).__name__
        raise _ArgumentError(f"add_frame needs a uint8 (h, w, 4) RGBA array, got {got}")
    h, w = rgba.shape[:2]
    if (h == 0) != (w == 0):
        raise _ArgumentError(f"frame of shape {rgba.shape}: use (0, 0, 4) for an empty frame")
    _check_side(w, h, rgba.shape)
    if h == 0:
        return b"", (0, 0)
    return _encode(encoding, quality, rgba[..., 2::-1], rgba[..., 3]), (w, h)


def encode_crop(encoding: str, quality: int | None, bgr: np.ndarray, alpha: np.ndarray) -> tuple[bytes, tuple[int, int]]:
    """As :func:`encode_frame` for the crop whose colour is ``bgr`` (uint8 (h, w, 3), OpenCV's
    channel order) and whose alpha is ``alpha`` (uint8 (h, w)): the same bytes, without
    assembling an RGBA array the coder would take apart again (what the baker holds)."""
    h, w = alpha.shape[:2]
    if bgr.shape[:2] != (h, w) or bgr.ndim != 3 or bgr.shape[2] != 3 or bgr.dtype != np.uint8 or alpha.dtype != np.uint8:
        raise _ArgumentError(f"encode_crop needs uint8 (h, w, 3) colour and (h, w) alpha, got {bgr.dtype} "
                             f"{bgr.shape} and {alpha.dtype} {alpha.shape}")
    _check_side(w, h, bgr.shape)
    if h == 0 or w == 0:
        return b"", (0, 0)
    return _encode(encoding, quality, bgr, alpha), (w, h)


def _encode(encoding: str, quality: int | None, bgr: np.ndarray, alpha: np.ndarray) -> bytes:
    """Encode one non-empty crop, its colour in OpenCV's channel order, as one chunk."""
    cv2 = _cv2()
    alpha = np.ascontiguousarray(alpha)
    bgr = np.ascontiguousarray(bgr)
    if encoding == "jpeg":
        ok, jpg = cv2.imencode(".jpg", _fill_transparent(bgr, alpha), [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
        if not ok:
            raise AssetError(f"OpenCV could not encode a {bgr.shape[1]}x{bgr.shape[0]} frame as JPEG")
        jpg = jpg.tobytes()
        return struct.pack("<I", len(jpg)) + jpg + zlib.compress(alpha.tobytes(), 6)
    if encoding == "webp":  # lossy colour; libwebp keeps the alpha plane lossless
        bgr = _fill_transparent(bgr, alpha)
    if encoding == "png":
        ext, params = ".png", [cv2.IMWRITE_PNG_COMPRESSION, 3]
    elif encoding == "webp_lossless":
        ext, params = ".webp", [cv2.IMWRITE_WEBP_QUALITY, 101]
    else:
        ext, params = ".webp", [cv2.IMWRITE_WEBP_QUALITY, int(quality)]
    ok, buf = cv2.imencode(ext, np.dstack([bgr, alpha]), params)
    if not ok:
        raise AssetError(f"OpenCV could not encode a {bgr.shape[1]}x{bgr.shape[0]} frame as {encoding}")
    return buf.tobytes()


def _be16(b: bytes, i: int) -> int:
    return (b[i] << 8) | b[i + 1]


def _peek_jpeg(b: bytes) -> tuple[int, int]:
    """Return (w, h) from a JPEG's SOF marker without decoding it."""
    if b[:2] != b"\xff\xd8":
        raise ValueError("no JPEG start marker")
    i, n = 2, len(b)
    while i + 4 <= n:
        if b[i] != 0xFF:
            raise ValueError("bad JPEG marker")
        marker = b[i + 1]
        if marker == 0xFF:
            i += 1
            continue
        if marker in (0x01,) or 0xD0 <= marker <= 0xD7:
            i += 2
            continue
        seg = _be16(b, i + 2)
        if seg < 2:
            raise ValueError("bad JPEG segment length")
        if 0xC0 <= marker <= 0xCF and marker not in (0xC4, 0xC8, 0xCC):
            if i + 9 > n:
                break
            return _be16(b, i + 7), _be16(b, i + 5)
        if marker == 0xDA:
            raise ValueError("JPEG scan before frame header")
        i += 2 + seg
    raise ValueError("no JPEG frame header")


def _peek_png(b: bytes) -> tuple[int, int]:
    if len(b) < 24 or b[:8] != b"\x89PNG\r\n\x1a\n" or b[12:16] != b"IHDR":
        raise ValueError("no PNG header")
    w, h = struct.unpack(">II", b[16:24])
    return w, h


def _peek_webp(b: bytes) -> tuple[int, int]:
    if len(b) < 30 or b[:4] != b"RIFF" or b[8:12] != b"WEBP":
        raise ValueError("no WebP header")
    kind, p = b[12:16], b[20:]
    if kind == b"VP8X":
        return 1 + int.from_bytes(p[4:7], "little"), 1 + int.from_bytes(p[7:10], "little")
    if kind == b"VP8L":
        if p[0] != 0x2F:
            raise ValueError("bad WebP lossless signature")
        bits = int.from_bytes(p[1:5], "little")
        return (bits & 0x3FFF) + 1, ((bits >> 14) & 0x3FFF) + 1
    if kind == b"VP8 ":
        if p[3:6] != b"\x9d\x01\x2a":
            raise ValueError("bad WebP lossy start code")
        return int.from_bytes(p[6:8], "little") & 0x3FFF, int.from_bytes(p[8:10], "little") & 0x3FFF
    raise ValueError("unknown WebP chunk")


def _decode(encoding: str, chunk: bytes, w: int, h: int) -> np.ndarray:
    """Decode one chunk into a (h, w, 4) uint8 RGBA array.

    The image size is read from the chunk's own header and checked against the
    placement before anything is decoded, so a hostile chunk cannot make the
    decoder allocate more than the placement promises.

    Raises
    ------
    ValueError
        The chunk is not a valid image of that size (the caller names the frame).
    """
    cv2 = _cv2()
    if encoding == "jpeg":
        if len(chunk) < 4:
            raise ValueError("chunk too short for its JPEG length field")
        (jlen,) = struct.unpack_from("<I", chunk)
        if jlen > len(chunk) - 4:
            raise ValueError("JPEG length field runs past the chunk")
        jpg, zalpha = chunk[4 : 4 + jlen], chunk[4 + jlen :]
        size = _peek_jpeg(jpg)
    elif encoding == "png":
        size = _peek_png(chunk)
    else:
        size = _peek_webp(chunk)
    if size != (w, h):
        raise ValueError(f"chunk holds a {size[0]}x{size[1]} image but the placement says {w}x{h}")
    if encoding == "jpeg":
        bgr = cv2.imdecode(np.frombuffer(jpg, np.uint8), cv2.IMREAD_COLOR)
        if bgr is None or bgr.shape != (h, w, 3) or bgr.dtype != np.uint8:
            raise ValueError("JPEG colour did not decode")
        dec = zlib.decompressobj()
        alpha = dec.decompress(zalpha, w * h + 1)
        if len(alpha) != w * h or not dec.eof or dec.unconsumed_tail or dec.unused_data:
            raise ValueError("alpha plane did not decode to the crop's size")
        out = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGBA)
        out[..., 3] = np.frombuffer(alpha, np.uint8).reshape(h, w)
        return out
    img = cv2.imdecode(np.frombuffer(chunk, np.uint8), cv2.IMREAD_UNCHANGED)
    if img is None or img.shape != (h, w, 4) or img.dtype != np.uint8:
        raise ValueError(f"{encoding} chunk did not decode to a {w}x{h} 8-bit RGBA image")
    return cv2.cvtColor(img, cv2.COLOR_BGRA2RGBA)


# ----------------------------------------------------------------------------
# Header validation (shared by the writer and the reader)
# ----------------------------------------------------------------------------


def _fail(where: str, what: str) -> AssetError:
    return AssetError(f"header field {where}: {what}")


def _is_int(v: Any) -> bool:
    return isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_))


def _int(v: Any, where: str, lo: int | None = None, hi: int | None = None) -> int:
    if not _is_int(v):
        raise _fail(where, f"expected an integer, got {type(v).__name__}")
    v = int(v)
    if lo is not None and v < lo:
        raise _fail(where, f"{v} is below the minimum {lo}")
    if hi is not None and v > hi:
        raise _fail(where, f"{v} is above the maximum {hi}")
    return v


def _float(v: Any, where: str, positive: bool = False) -> float:
    if not (_is_int(v) or isinstance(v, (float, np.floating))):
        raise _fail(where, f"expected a number, got {type(v).__name__}")
    v = float(v)
    if not math.isfinite(v):
        raise _fail(where, f"{v} is not finite")
    if positive and v <= 0:
        raise _fail(where, f"{v} must be > 0")
    return v


def _str(v: Any, where: str) -> str:
    if not isinstance(v, str) or not v:
        raise _fail(where, f"expected a non-empty string, got {type(v).__name__}")
    return v


def _list(v: Any, where: str) -> list:
    if isinstance(v, np.ndarray):
        return v.tolist()
    if not isinstance(v, (list, tuple)):
        raise _fail(where, f"expected a list, got {type(v).__name__}")
    return list(v)


def _map(v: Any, where: str, allowed: tuple[str, ...], required: tuple[str, ...] = ()) -> Mapping:
    if not isinstance(v, Mapping):
        raise _fail(where, f"expected a map, got {type(v).__name__}")
    for k in v:
        if not isinstance(k, str):
            raise _fail(where, f"key {k!r} is not a string")
        if k not in allowed:
            raise _fail(where, f"unknown key {k!r} (known: {', '.join(allowed)})")
    for k in required:
        if k not in v:
            raise _fail(where, f"missing key {k!r}")
    return v


def _check_depth(obj: Any, where: str, string_keys: bool = False) -> None:
    """Reject maps and lists nested deeper than MAX_DEPTH (iteratively, no recursion).

    With ``string_keys``, also maps at any depth whose keys are not all strings.
    """
    stack = [(obj, 0)]
    while stack:
        o, d = stack.pop()
        if isinstance(o, Mapping):
            if string_keys and not all(isinstance(k, str) for k in o):
                raise _fail(where, "a nested map has a key that is not a string")
            items = list(o.values())
        elif isinstance(o, (list, tuple)):
            items = o
        else:
            continue
        if d >= MAX_DEPTH:
            raise _fail(where, f"nested deeper than {MAX_DEPTH} levels")
        stack.extend((x, d + 1) for x in items)


def _blob(arr: np.ndarray) -> dict:
    """A typed binary blob: how numeric arrays are stored in the header."""
    arr = np.ascontiguousarray(arr)
    return {"dtype": arr.dtype.str, "shape": list(arr.shape), "bytes": arr.tobytes()}


def _unblob(v: Any, where: str, dtype: str) -> np.ndarray:
    """Turn a stored blob back into a read-only array, checking dtype and size."""
    b = _map(v, where, ("dtype", "shape", "bytes"), ("dtype", "shape", "bytes"))
    dt = b["dtype"]
    if dt not in _BLOB_DTYPES:
        raise _fail(where, f"dtype {dt!r} is not one of {', '.join(_BLOB_DTYPES)}")
    if dt != dtype:
        raise _fail(where, f"dtype {dt!r}, expected {dtype!r}")
    shape = [_int(s, f"{where}.shape", 0, 1 << 40) for s in _list(b["shape"], f"{where}.shape")]
    if not 1 <= len(shape) <= 4:
        raise _fail(where, f"shape {shape} has {len(shape)} dimensions")
    data = b["bytes"]
    if not isinstance(data, (bytes, bytearray)):
        raise _fail(where, f"bytes is {type(data).__name__}, not binary")
    n = math.prod(shape) * np.dtype(dt).itemsize
    if n != len(data):
        raise _fail(where, f"shape {shape} of {dt} needs {n} bytes, blob holds {len(data)}")
    return np.frombuffer(bytes(data), dtype=dt).reshape(shape)


def _array(v: Any, where: str, dtype: str, shape: tuple[int, ...], stored: bool) -> np.ndarray:
    """Check an array field's dtype and shape; return it read-only in ``dtype``.

    ``stored`` is true when reading a file (the value must be a blob of exactly
    ``dtype``); when writing, any array-like of a compatible kind is converted.
    """
    if stored:
        arr = _unblob(v, where, dtype)
    else:
        try:
            arr = np.asarray(v)
        except Exception as exc:  # ragged lists and the like
            raise _fail(where, f"not an array ({exc})") from exc
        want = np.dtype(dtype)
        if arr.size == 0 and arr.dtype.kind == "f" and want.kind == "i":
            arr = arr.astype(want)  # [] comes out as float64
        if want.kind == "i" and arr.dtype.kind not in "iu":
            raise _fail(where, f"expected integers, got dtype {arr.dtype}")
        if want.kind == "f" and arr.dtype.kind not in "iuf":
            raise _fail(where, f"expected numbers, got dtype {arr.dtype}")
        if arr.size == 0 and len(shape) == 2 and arr.ndim == 1:
            arr = arr.reshape(0, shape[1])
        if want.kind == "i" and arr.size and (arr.min() < -(1 << 31) or arr.max() > _INT32_MAX):
            raise _fail(where, "values do not fit in int32")
        arr = np.array(arr, dtype=want, order="C", copy=True)  # never freeze the caller's array
    if arr.shape != shape:
        raise _fail(where, f"shape {arr.shape}, expected {shape}")
    arr.flags.writeable = False
    return arr


def _ranges(v: Any, where: str, n: int) -> list[list[int]]:
    out = []
    for j, r in enumerate(_list(v, where)):
        r = _list(r, f"{where}[{j}]")
        if len(r) != 2:
            raise _fail(f"{where}[{j}]", f"expected [start, end], got {len(r)} values")
        s = _int(r[0], f"{where}[{j}][0]", 0, n)
        e = _int(r[1], f"{where}[{j}][1]", 0, n)
        if not s < e:
            raise _fail(f"{where}[{j}]", f"start {s} must be < end {e} (end exclusive, frames 0..{n})")
        out.append([s, e])
    return out


def _pose(v: Any, n: int, stored: bool, empty: np.ndarray) -> dict:
    """The optional ``pose`` field: landmarks (n, 33, 3) and presence (n,)."""
    p = _map(v, "pose", ("landmarks", "presence"), ("landmarks", "presence"))
    lm = _array(p["landmarks"], "pose.landmarks", "<f4", (n, POSE_LANDMARKS, 3), stored)
    pr = _array(p["presence"], "pose.presence", "<f4", (n,), stored)
    if not (np.isfinite(pr) & (pr >= 0) & (pr <= 1)).all():
        raise _fail("pose.presence", "holds a value that is not a probability in 0..1")
    flat = lm.reshape(n, -1)
    finite = np.isfinite(flat)
    mixed = finite.any(axis=1) & ~finite.all(axis=1)
    if mixed.any():
        raise _fail("pose.landmarks", f"frame {int(np.flatnonzero(mixed)[0])} is partly NaN: a frame has "
                                      "all its landmarks or none")
    found = finite.all(axis=1)
    if (found & empty).any():
        raise _fail("pose.landmarks", f"frame {int(np.flatnonzero(found & empty)[0])} has a pose but no person")
    vis = lm[found, :, 2]
    if vis.size and ((vis < 0) | (vis > 1)).any():
        raise _fail("pose.landmarks", "a visibility lies outside 0..1")
    return {"landmarks": lm, "presence": pr}


def _validate(h: Any, n: int, stored: bool) -> dict:
    """Check a header against the schema and return it in canonical form.

    Parameters
    ----------
    h
        The header: the dict given to :meth:`AssetWriter.finish` (``stored``
        false) or the decoded msgpack map of a file (``stored`` true).
    n
        The number of frames.
    stored
        Whether numeric arrays arrive as stored blobs.

    Returns
    -------
    dict
        The user fields with arrays as read-only numpy arrays and every frame
        number checked to lie in ``0 .. n - 1``.
    """
    allowed = _STORED_FIELDS if stored else _USER_FIELDS
    h = _map(h, "(top level)", allowed, _REQUIRED_FIELDS)
    _check_depth(h, "(top level)")
    out: dict[str, Any] = {}
    out["fps"] = _float(h["fps"], "fps", positive=True)
    if not MIN_FPS <= out["fps"] <= MAX_FPS:
        raise _fail("fps", f"{out['fps']:g} is outside {MIN_FPS:g} to {MAX_FPS:g} frames a second")
    ss = _list(h["source_size"], "source_size")
    if len(ss) != 2:
        raise _fail("source_size", f"expected [width, height], got {len(ss)} values")
    out["source_size"] = [_int(ss[0], "source_size[0]", 1, _INT32_MAX), _int(ss[1], "source_size[1]", 1, _INT32_MAX)]
    out["source_start"] = _int(h.get("source_start", 0), "source_start", 0, _INT32_MAX)

    pl = _array(h["placement"], "placement", "<i4", (n, 4), stored)
    w, hh = pl[:, 2], pl[:, 3]
    if (w < 0).any() or (hh < 0).any():
        raise _fail("placement", f"negative crop size at frame {int(np.flatnonzero((w < 0) | (hh < 0))[0])}")
    if ((w > MAX_FRAME_SIDE) | (hh > MAX_FRAME_SIDE)).any():
        raise _fail("placement", f"crop side above {MAX_FRAME_SIDE} pixels")
    bad = (w == 0) != (hh == 0)
    if bad.any():
        raise _fail("placement", f"frame {int(np.flatnonzero(bad)[0])} has one side 0 and the other not")
    out["placement"] = pl
    empty = w == 0

    if "anchors" in h:
        an = _array(h["anchors"], "anchors", "<f4", (n, 4), stored)
    else:  # centroid at the crop centre, feet at its bottom centre
        an = np.empty((n, 4), np.float32)
        an[:, 0] = pl[:, 0] + pl[:, 2] / 2
        an[:, 1] = pl[:, 1] + pl[:, 3] / 2
        an[:, 2] = an[:, 0]
        an[:, 3] = pl[:, 1] + pl[:, 3]
        an.flags.writeable = False
    nonfinite = ~np.isfinite(an).all(axis=1) & ~empty
    if nonfinite.any():
        raise _fail("anchors", f"frame {int(np.flatnonzero(nonfinite)[0])} has a non-finite anchor")
    out["anchors"] = an

    feats = h.get("features", {})
    if not isinstance(feats, Mapping):
        raise _fail("features", f"expected a map of name to array, got {type(feats).__name__}")
    out["features"] = {
        _str(k, "features key"): _array(v, f"features[{k!r}]", "<f4", (n,), stored) for k, v in feats.items()
    }

    if "pose" in h:
        out["pose"] = _pose(h["pose"], n, stored, empty)

    if "root_motion" in h:
        rm = _array(h["root_motion"], "root_motion", "<f4", (n, 2), stored)
        if not np.isfinite(rm).all():
            raise _fail("root_motion", f"frame {int(np.flatnonzero(~np.isfinite(rm).all(axis=1))[0])} "
                        "has a non-finite displacement")
        if (np.abs(rm) > MAX_FRAME_SIDE * 4).any():
            raise _fail("root_motion", f"a displacement above {MAX_FRAME_SIDE * 4} pixels in one frame")
        out["root_motion"] = rm

    motifs, ids = [], set()
    for j, m in enumerate(_list(h.get("motifs", []), "motifs")):
        where = f"motifs[{j}]"
        m = _map(m, where, ("id", "length", "occurrences"), ("id", "length", "occurrences"))
        mid = _int(m["id"], f"{where}.id", 0, _INT32_MAX)
        if mid in ids:
            raise _fail(f"{where}.id", f"motif id {mid} appears twice")
        ids.add(mid)
        motifs.append(
            {
                "id": mid,
                "length": _int(m["length"], f"{where}.length", 1, max(n, 1)),
                "occurrences": _ranges(m["occurrences"], f"{where}.occurrences", n),
            }
        )
    out["motifs"] = motifs

    actions, names = [], set()
    for j, a in enumerate(_list(h.get("actions", []), "actions")):
        where = f"actions[{j}]"
        a = _map(a, where, ("name", "motif"), ("name", "motif"))
        name = _str(a["name"], f"{where}.name")
        if name in names:
            raise _fail(f"{where}.name", f"action {name!r} appears twice")
        names.add(name)
        mid = _int(a["motif"], f"{where}.motif", 0, _INT32_MAX)
        if mid not in ids:
            raise _fail(f"{where}.motif", f"motif {mid} is not in motifs")
        actions.append({"name": name, "motif": mid})
    out["actions"] = actions

    trans = []
    fields = ("from", "to", "cost", "motif", "kind", "lines")
    for j, t in enumerate(_list(h.get("transitions", []), "transitions")):
        where = f"transitions[{j}]"
        t = _map(t, where, fields, fields)
        mid = _int(t["motif"], f"{where}.motif", -1, _INT32_MAX)
        if mid != -1 and mid not in ids:
            raise _fail(f"{where}.motif", f"motif {mid} is not in motifs (use -1 for none)")
        kind = t["kind"]
        if kind not in _TRANSITION_KINDS:
            raise _fail(f"{where}.kind", f"{kind!r} is not one of {_TRANSITION_KINDS}")
        lines = t["lines"]
        if stored:
            lines = _unblob(lines, f"{where}.lines", "<f4")
            lshape = (lines.shape[0], 8) if lines.ndim == 2 else (-1, 8)
        else:
            try:
                lines = np.asarray(lines, dtype=np.float32)
            except Exception as exc:
                raise _fail(f"{where}.lines", f"not an (L, 8) array of numbers ({exc})") from exc
            if lines.size == 0:
                lines = lines.reshape(0, 8)
            lshape = (lines.shape[0], 8) if lines.ndim == 2 else (-1, 8)
        lines = _array(lines, f"{where}.lines", "<f4", lshape, False)
        if not np.isfinite(lines).all():
            raise _fail(f"{where}.lines", "holds a non-finite value")
        trans.append(
            {
                "from": _int(t["from"], f"{where}.from", 0, n - 1),
                "to": _int(t["to"], f"{where}.to", 0, n - 1),
                "cost": _float(t["cost"], f"{where}.cost"),
                "motif": mid,
                "kind": kind,
                "lines": lines,
            }
        )
    out["transitions"] = trans

    if "graph" in h:
        g = _map(h["graph"], "graph", ("segments",), ("segments",))
        segs = _ranges(g["segments"], "graph.segments", n)
    else:
        segs = [[0, n]] if n else []
    out["graph"] = {"segments": segs}

    bake = h.get("bake", {})
    if not isinstance(bake, Mapping) or not all(isinstance(k, str) for k in bake):
        raise _fail("bake", "expected a map with string keys")
    _check_depth(bake, "bake", string_keys=True)
    out["bake"] = bake
    return out


def _pack_default(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (Path, os.PathLike)):
        return os.fspath(o)
    raise TypeError(f"cannot store a {type(o).__name__} in an asset header")


def _pack_header(canon: dict, extra: dict) -> bytes:
    """Serialise a canonical header (arrays become typed blobs)."""
    h = dict(extra)
    for k, v in canon.items():
        if k in ("placement", "anchors", "root_motion"):
            v = _blob(v)
        elif k in ("features", "pose"):  # maps of name to array
            v = {name: _blob(a) for name, a in v.items()}
        elif k == "transitions":
            v = [dict(t, lines=_blob(t["lines"])) for t in v]
        h[k] = v
    try:
        return msgpack.packb(h, use_bin_type=True, default=_pack_default, strict_types=False)
    except (TypeError, ValueError, OverflowError) as exc:
        raise AssetError(f"header cannot be stored: {exc}; bake settings must be plain numbers, strings, lists and maps") from exc


# ----------------------------------------------------------------------------
# Writer
# ----------------------------------------------------------------------------


def _remove_quietly(paths: list[str], files: list) -> None:
    for f in files:
        try:
            f.close()
        except OSError:
            pass
    for p in paths:
        try:
            os.unlink(p)
        except FileNotFoundError:
            pass


def _temp_prefix(path: Path) -> str:
    """Temporary files of a write to ``path`` are named ``NAME.tmp-PID-...``: the writer's process id."""
    return f"{path.name}.tmp-{os.getpid()}-"


def _remove_stale_temps(path: Path) -> None:
    """Remove temporary files a killed writer left beside ``path`` (their process is gone).

    A write killed by SIGKILL cannot clean up after itself; the next write to
    the same path does. Files of a writer whose process still runs are kept.
    """
    prefix = f"{path.name}.tmp-"
    try:
        names = os.listdir(path.parent)
    except OSError:
        return
    for name in names:
        if not name.startswith(prefix):
            continue
        pid_text = name[len(prefix):].split("-", 1)[0]
        if not pid_text.isdigit() or _process_alive(int(pid_text)):
            continue
        try:
            os.unlink(path.parent / name)
        except OSError:
            pass  # gone already, or not ours to remove


def _process_alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError):
        return True  # another user's process, or not a pid: leave its files alone
    return True


def _new_file_mode(path: Path) -> int:
    """The permissions the written file takes: the old file's, or the umask's for a new one."""
    try:
        return stat.S_IMODE(os.stat(path).st_mode)
    except OSError:
        return 0o666 & ~_umask()


def _umask() -> int:
    """The process's umask, read without changing it where the system says (Linux), else set back at once."""
    try:
        with open("/proc/self/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


class AssetWriter:
    """Write an asset atomically, frame by frame.

    Frames are encoded as they are added and spooled to a temporary file beside
    the target, so memory stays bounded however long the footage is.
    :meth:`finish` validates the header, writes the final file under a
    temporary name, fsyncs it, renames it over the target and fsyncs the
    directory. An exception inside the ``with`` block, or leaving it without
    calling :meth:`finish`, removes the temporary files and leaves any previous
    file at ``path`` untouched. Temporary files are named ``NAME.tmp-PID-...``;
    those a killed writer left are removed by the next writer of the same path.
    The file takes the permissions of the one it replaces (the umask's for a
    new file).

    Parameters
    ----------
    path
        The asset file to write (conventionally ``*.ptex``).
    encoding
        One of :data:`ENCODINGS`; None picks :data:`DEFAULT_ENCODING`.
    quality
        1-100 for the lossy encodings (``jpeg``, ``webp``); None picks 90.
        Must be None for the lossless ones.

    Examples
    --------
    >>> with AssetWriter("out.ptex") as w:       # doctest: +SKIP
    ...     for crop in crops:
    ...         w.add_frame(crop)
    ...     w.finish(header)
    """

    def __init__(self, path: str | os.PathLike, encoding: str | None = None, *, quality: int | None = None):
        self.path = Path(path)
        self.encoding = DEFAULT_ENCODING if encoding is None else encoding
        if self.encoding not in ENCODINGS:
            raise _ArgumentError(f"unknown frame encoding {encoding!r}; use one of {', '.join(ENCODINGS)}")
        if quality is None:
            quality = _DEFAULT_QUALITY[self.encoding]
        elif self.encoding not in _LOSSY:
            raise _ArgumentError(f"encoding {self.encoding!r} is lossless and takes no quality; pass quality=None")
        elif not _is_int(quality) or not 1 <= quality <= 100:
            raise _ArgumentError(f"quality must be an integer 1..100, got {quality!r}")
        self.quality = None if quality is None else int(quality)
        parent = self.path.parent
        if not parent.is_dir():
            raise AssetError(f"cannot write {self.path}: directory {parent} does not exist; create it first")
        if self.path.is_dir():
            raise AssetError(f"cannot write {self.path}: it is a directory; give a file name")
        _remove_stale_temps(self.path)
        try:
            fd, self._spool_path = tempfile.mkstemp(prefix=_temp_prefix(self.path), suffix=".frames", dir=parent)
        except OSError as exc:
            raise AssetError(f"cannot write {self.path}: {exc.strerror or exc}") from exc
        self._spool = os.fdopen(fd, "wb")
        self._paths = [self._spool_path]
        self._files = [self._spool]
        self._cleanup = weakref.finalize(self, _remove_quietly, self._paths, self._files)
        self._index: list[tuple[int, int, int]] = []
        self._sizes: list[tuple[int, int]] = []
        self._offset = 0
        self._done = False

    @property
    def frame_count(self) -> int:
        """Frames added so far."""
        return len(self._index)

    def __enter__(self) -> AssetWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if not self._done:
            self.abort()

    def _check_open(self) -> None:
        if self._done:
            raise AssetError(f"the writer for {self.path} is already finished or aborted; make a new AssetWriter")

    def add_frame(self, rgba: np.ndarray) -> int:
        """Encode one RGBA crop and spool it; return its asset frame index.

        Parameters
        ----------
        rgba
            uint8 array of shape (h, w, 4), RGBA, straight (not premultiplied)
            alpha. A (0, 0, 4) array is an empty frame (no person in view).
        """
        self._check_open()
        chunk, size = encode_frame(self.encoding, self.quality, rgba)
        return self.add_encoded(chunk, size)

    def add_encoded(self, chunk: bytes, size: tuple[int, int]) -> int:
        """Spool one frame already encoded by :func:`encode_frame` with this writer's
        ``encoding`` and ``quality`` (on another process, say); return its index."""
        self._check_open()
        w, h = size
        if not isinstance(chunk, bytes) or (len(chunk) == 0) != (w == 0 or h == 0):
            raise _ArgumentError(f"add_encoded needs the bytes and (w, h) of encode_frame, got "
                                 f"{type(chunk).__name__} of {len(chunk) if isinstance(chunk, bytes) else '?'} "
                                 f"bytes for {size}")
        try:
            self._spool.write(chunk)
        except OSError as exc:
            self.abort()
            raise AssetError(f"cannot write {self.path}: {exc.strerror or exc}") from exc
        self._index.append((self._offset, len(chunk), zlib.crc32(chunk)))
        self._sizes.append((w, h))
        self._offset += len(chunk)
        return len(self._index) - 1

    def abort(self) -> None:
        """Drop everything written so far; the target file is left as it was."""
        self._done = True
        self._cleanup()

    def finish(self, header: Mapping) -> Path:
        """Validate ``header``, write the asset and rename it over the target.

        Parameters
        ----------
        header
            The fields listed in docs/asset-format.md (``fps``, ``source_size``,
            ``placement`` required). ``placement`` w, h must equal each added
            frame's crop size.

        Returns
        -------
        Path
            The written file.

        Raises
        ------
        AssetError
            The header is malformed (nothing is written and the writer stays
            open, so a corrected header can be passed), or the file cannot be
            written (the writer is aborted).
        """
        self._check_open()
        n = len(self._index)
        canon = _validate(header, n, stored=False)
        sizes = np.array(self._sizes, dtype=np.int64).reshape(n, 2)
        mismatch = np.flatnonzero((canon["placement"][:, 2:4] != sizes).any(axis=1))
        if mismatch.size:
            i = int(mismatch[0])
            raise _fail(
                "placement",
                f"frame {i} is {sizes[i, 0]}x{sizes[i, 1]} but placement w, h is "
                f"{canon['placement'][i, 2]}x{canon['placement'][i, 3]}",
            )
        from . import __version__

        index = np.array(self._index, dtype="<u8").reshape(n, 3)
        extra = {
            "frame_count": n,
            "encoding": self.encoding,
            "quality": self.quality,
            "data_size": self._offset,
            "index": _blob(index),
            "writer": f"peopletex {__version__}",
        }
        blob = _pack_header(canon, extra)
        if len(blob) > MAX_HEADER_BYTES:
            raise AssetError(f"header of {len(blob)} bytes is above the {MAX_HEADER_BYTES}-byte limit")
        try:
            self._spool.flush()
            fd, tmp = tempfile.mkstemp(prefix=_temp_prefix(self.path), dir=self.path.parent)
            self._paths.append(tmp)
            os.fchmod(fd, _new_file_mode(self.path))
            out = os.fdopen(fd, "wb")
            self._files.append(out)
            out.write(_PREAMBLE.pack(MAGIC, FORMAT_VERSION, len(blob), zlib.crc32(blob)))
            out.write(blob)
            with open(self._spool_path, "rb") as src:
                while buf := src.read(1 << 20):
                    out.write(buf)
            out.flush()
            os.fsync(out.fileno())
            out.close()
            os.replace(tmp, self.path)
            self._paths.remove(tmp)
            _fsync_dir(self.path.parent)
        except OSError as exc:
            self.abort()
            raise AssetError(f"cannot write {self.path}: {exc.strerror or exc}") from exc
        except BaseException:
            self.abort()
            raise
        self.abort()  # removes the spool; the target is now in place
        return self.path


def _fsync_dir(d: Path) -> None:
    fd = os.open(d, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


# ----------------------------------------------------------------------------
# Reader
# ----------------------------------------------------------------------------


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
        self.cache: collections.OrderedDict[int, np.ndarray] = collections.OrderedDict()
        self.inflight: dict[int, threading.Event] = {}
        self.lock = threading.Lock()
        self.io = threading.Condition()
        self.active = 0
        self.mine = threading.local()  # reads in progress on the current thread
        self.closed = False
        self.hits = self.misses = self.prefetched = 0

    def get(self, i: int) -> np.ndarray:
        """Frame i from the cache, or decoded now (waiting for a decode already under way)."""
        while True:
            with self.lock:
                if self.closed:
                    raise AssetError(f"{self.path}: the asset is closed; load it again to read frames")
                img = self.cache.get(i)
                if img is not None:
                    self.cache.move_to_end(i)
                    self.hits += 1
                    return img
                busy = self.inflight.get(i)
                if busy is None:
                    self.misses += 1
                    break
            busy.wait()  # another thread is decoding frame i: use its result
            with self.lock:
                img = self.cache.get(i)
                if img is not None:
                    self.cache.move_to_end(i)
                    self.hits += 1
                    return img
            # it failed or was evicted already: decode it here (the loop rechecks)
        return self._decode_once(i)

    def prefetch(self, i: int) -> None:
        """Decode frame i into the cache unless it is cached or being decoded."""
        with self.lock:
            if self.closed or i in self.cache or i in self.inflight:
                return
        self._decode_once(i, prefetch=True)

    def _decode_once(self, i: int, prefetch: bool = False) -> np.ndarray:
        with self.lock:
            busy = self.inflight.get(i)
            if busy is not None and prefetch:
                return None
            done = threading.Event()
            self.inflight[i] = done
        try:
            img = self.decode(i)
            self.put(i, img, prefetch)
            return img
        finally:
            with self.lock:
                if self.inflight.get(i) is done:
                    del self.inflight[i]
            done.set()

    def put(self, i: int, img: np.ndarray, prefetch: bool = False) -> None:
        if self.capacity <= 0 or img.nbytes > self.budget:
            return  # a frame larger than the whole budget is decoded for its caller only
        with self.lock:
            if prefetch:
                self.prefetched += 1
            old = self.cache.pop(i, None)
            if old is not None:
                self.bytes -= old.nbytes
            self.cache[i] = img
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

    def decode(self, i: int) -> np.ndarray:
        data = self.read(i)
        if zlib.crc32(data) != self.crcs[i]:
            raise AssetError(f"{self.path}: frame {i} chunk checksum mismatch (corrupt file); re-bake the asset")
        w, h = self.sizes[i]
        if w == 0:
            img = np.zeros((0, 0, 4), np.uint8)
        else:
            try:
                img = _decode(self.encoding, data, w, h)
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
        self.wanted: collections.deque[int] = collections.deque()
        self.stopping = False
        self.busy = False
        self.thread = threading.Thread(target=self._run, name="peopletex-readahead", daemon=True)
        self.thread.start()

    def request(self, indices: range) -> None:
        with self.cond:
            for i in indices:
                if i not in self.wanted:
                    self.wanted.append(i)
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
                i = self.wanted.popleft()
                self.busy = True
            try:
                self.store.prefetch(i)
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
            Transition(t["from"], t["to"], t["cost"], t["motif"], t["kind"], t["lines"]) for t in canon["transitions"]
        )
        self._features = MappingProxyType(dict(canon["features"]))
        pose = canon.get("pose")
        self._pose = PoseTrack(pose["landmarks"], pose["presence"]) if pose else None
        self._root_motion = canon.get("root_motion")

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

    def frame(self, i: int) -> np.ndarray:
        """Frame ``i``'s crop as a read-only uint8 (h, w, 4) RGBA array.

        Decoded on demand through the LRU cache; with read-ahead on, the next
        frames are then decoded on the background thread.

        Raises
        ------
        FrameIndexError
            ``i`` is not a frame number of this asset (an AssetError and an IndexError).
        AssetError
            The chunk is corrupt (checksum, size or decoding), or the asset is closed.
        """
        i = self._frame_index(i)
        img = self._store.get(i)
        if self._readahead is not None:
            self._readahead.request(range(i + 1, min(i + 1 + self._readahead_depth, self._n)))
        return img

    def cache_info(self) -> dict:
        """Cache counters: ``hits``, ``misses``, ``prefetched``, ``size``, ``capacity``, ``bytes``, ``budget``."""
        s = self._store
        with s.lock:
            return {"hits": s.hits, "misses": s.misses, "prefetched": s.prefetched,
                    "size": len(s.cache), "capacity": s.capacity, "bytes": s.bytes, "budget": s.budget}

    def wait_readahead(self, timeout: float | None = None) -> bool:
        """Block until the read-ahead thread has nothing left to do; False on timeout."""
        return True if self._readahead is None else self._readahead.wait_idle(timeout)

    @property
    def readahead_running(self) -> bool:
        """Whether the read-ahead thread is alive."""
        return self._readahead is not None and self._readahead.alive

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
        cache also holds at most :data:`CACHE_BYTES` of decoded pixels.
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
