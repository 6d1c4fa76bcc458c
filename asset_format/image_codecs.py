"""Frame encodings: one RGBA crop to the bytes of its chunk and back.

A chunk's image size is read from its own header before it is decoded (see
:func:`_decode`), so a hostile chunk cannot make the decoder allocate more than
the placement promises.
"""

from __future__ import annotations

import struct
import zlib

import numpy as np

from ..errors import AssetError
from .values import MAX_DETAIL_LEVEL, MAX_FRAME_SIDE, _ArgumentError

ALPHA_ZLIB_LEVEL = 3  # the jpeg encoding's alpha plane (docs/baking.md, "The alpha plane's zlib level")


def _cv2():
    import cv2

    return cv2


def _fill_transparent(rgb: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """Spread visible colours into fully transparent pixels before lossy coding.

    Lossy coders smear colour across edges; filling the transparent area with
    nearby visible colour (the mean visible colour of each 8 x 8 block, scaled
    back up bilinearly) keeps dark fringes out of the soft alpha edge and makes
    the chunk smaller. Pixels with alpha > 0 are left untouched.

    Parameters
    ----------
    rgb
        Contiguous uint8 (h, w, 3), any channel order.
    alpha
        Contiguous uint8 (h, w).
    """
    cv2 = _cv2()
    h, w = alpha.shape
    seen = cv2.threshold(alpha, 0, 255, cv2.THRESH_BINARY)[1]  # 255 where visible
    visible = cv2.countNonZero(seen)
    if visible == h * w:
        return rgb
    if visible == 0:
        return np.zeros_like(rgb)
    weight = block_means(seen, 8).astype(np.float32)[..., None]  # (bh, bw, 1): 8 x 8 blocks
    colour = block_means(cv2.bitwise_and(rgb, rgb, mask=seen), 8).astype(np.float32)
    bh, bw = weight.shape[:2]
    mean = colour.sum(axis=(0, 1)) * 255 / weight.sum()  # for blocks with nothing visible
    avg = np.where(weight > 0.5, colour * 255 / np.maximum(weight, 0.5), mean)
    up = cv2.resize(np.clip(avg + 0.5, 0, 255).astype(np.uint8), (8 * bw, 8 * bh), interpolation=cv2.INTER_LINEAR)
    out = up[:h, :w]  # a view: OpenCV writes into it and reads it as it is
    cv2.copyTo(rgb, seen, out)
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
        return struct.pack("<I", len(jpg)) + jpg + zlib.compress(alpha.tobytes(), ALPHA_ZLIB_LEVEL)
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


def level_size(w: int, h: int, level: int) -> tuple[int, int]:
    """The (w, h) of a ``w`` x ``h`` crop at detail ``level``: each side over 2**level, rounded up."""
    f = 1 << level
    return -(-w // f), -(-h // f)


def block_means(img: np.ndarray, f: int) -> np.ndarray:
    """The mean of each ``f`` x ``f`` block of ``img`` ((h, w) or (h, w, c)), the image padded with
    zeros to whole blocks: OpenCV's area shrink by a whole factor, in ``img``'s dtype (uint8 means
    rounded to a whole level)."""
    cv2 = _cv2()
    h, w = img.shape[:2]
    bw, bh = -(-w // f), -(-h // f)
    if (bw * f, bh * f) != (w, h):
        img = cv2.copyMakeBorder(img, 0, bh * f - h, 0, bw * f - w, cv2.BORDER_CONSTANT, value=0)
    return cv2.resize(img, (bw, bh), interpolation=cv2.INTER_AREA)


def reduce_alpha(alpha: np.ndarray, level: int) -> np.ndarray:
    """``alpha`` (uint8 (h, w)) at detail ``level``: the rounded mean of each 2**level square block,
    the crop padded with transparent pixels to whole blocks (one texel, one block)."""
    return block_means(alpha, 1 << level)


def reduce_rgba(rgba: np.ndarray, level: int) -> np.ndarray:
    """A straight-alpha uint8 (h, w, 4) crop at detail ``level``: each texel is one 2**level square
    block (the crop padded with transparent pixels), its alpha the block's mean alpha and its colour
    the block's colour weighted by alpha (the mean of the premultiplied block, un-premultiplied), so
    what lies under transparent pixels never bleeds in."""
    a = rgba[..., 3:4].astype(np.float32)
    sums = block_means(np.concatenate([rgba[..., :3] * a, a], axis=2), 1 << level)  # colour x alpha, alpha
    mean_a = sums[..., 3:4]
    out = np.empty(sums.shape, np.uint8)
    out[..., :3] = np.clip(sums[..., :3] / np.maximum(mean_a, 1e-6) + 0.5, 0, 255)
    out[..., :3][mean_a[..., 0] <= 0] = 0
    out[..., 3] = np.clip(mean_a[..., 0] + 0.5, 0, 255)
    return out


#: OpenCV's reduced JPEG decodes, by detail level (libjpeg's scaled inverse DCT).
_JPEG_REDUCED = {1: "IMREAD_REDUCED_COLOR_2", 2: "IMREAD_REDUCED_COLOR_4", 3: "IMREAD_REDUCED_COLOR_8"}


def _decode(encoding: str, chunk: bytes, w: int, h: int, level: int = 0) -> np.ndarray:
    """Decode one chunk into a (h, w, 4) uint8 RGBA array, or at detail ``level`` into
    :func:`level_size` (each texel one 2**level square block of the crop).

    The image size is read from the chunk's own header and checked against the
    placement before anything is decoded, so a hostile chunk cannot make the
    decoder allocate more than the placement promises.

    At a level above 0 a JPEG chunk's colour comes from the decoder's own
    scaled inverse DCT, which averages each block without weighting it by
    alpha (close to :func:`reduce_rgba`'s weighted mean, because the baker
    fills transparent pixels with nearby visible colour); its alpha and every
    other encoding are reduced as :func:`reduce_alpha` and :func:`reduce_rgba` say.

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
    if not 0 <= level <= MAX_DETAIL_LEVEL:
        raise ValueError(f"detail level {level} is not in 0..{MAX_DETAIL_LEVEL}")
    rw, rh = level_size(w, h, level)
    if encoding == "jpeg":
        flag = getattr(cv2, _JPEG_REDUCED[level]) if level else cv2.IMREAD_COLOR
        bgr = cv2.imdecode(np.frombuffer(jpg, np.uint8), flag)
        if bgr is None or bgr.shape != (rh, rw, 3) or bgr.dtype != np.uint8:
            raise ValueError("JPEG colour did not decode")
        dec = zlib.decompressobj()
        alpha = dec.decompress(zalpha, w * h + 1)
        if len(alpha) != w * h or not dec.eof or dec.unconsumed_tail or dec.unused_data:
            raise ValueError("alpha plane did not decode to the crop's size")
        out = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGBA)
        alpha = np.frombuffer(alpha, np.uint8).reshape(h, w)
        out[..., 3] = reduce_alpha(alpha, level) if level else alpha
        return out
    img = cv2.imdecode(np.frombuffer(chunk, np.uint8), cv2.IMREAD_UNCHANGED)
    if img is not None and encoding != "png" and img.shape == (h, w, 3) and img.dtype == np.uint8:
        out = cv2.cvtColor(img, cv2.COLOR_BGR2RGBA)  # libwebp leaves out an alpha plane that is all opaque
    elif img is None or img.shape != (h, w, 4) or img.dtype != np.uint8:
        raise ValueError(f"{encoding} chunk did not decode to a {w}x{h} 8-bit RGBA image")
    else:
        out = cv2.cvtColor(img, cv2.COLOR_BGRA2RGBA)
    return reduce_rgba(out, level) if level else out

