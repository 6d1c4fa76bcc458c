"""The Beier-Neely feature-line morph in plain numpy: the reference for the shaders.

This module is the slow, obvious version of what ``shaders/batch.frag`` (and
``shaders/morph.frag`` and ``sprite.frag`` before it) compute. Tests hold the shaders to it on small images.
It is also usable on its own (``morph`` works on two whole images).

Coordinates are continuous pixel coordinates, y down: the centre of pixel
``img[r, c]`` is ``(c + 0.5, r + 0.5)``. Colours are premultiplied RGBA floats
in [0, 1]; ``premultiply`` turns a straight-alpha uint8 crop into the uint8
premultiplied texels the renderer uploads, and ``texels_to_float`` into floats.
The parameters, ``MIN_LINE_LENGTH`` and the uint8 alpha conversions are the ones
the renderer itself uses (:mod:`peopletex.runtime.morph_params`), imported here.

The method is section 3.2 of Celly and Zordan, "Animated People Textures":
the join of a fork is seamed by a feature-based morph (Beier and Neely 1992)
whose lines are the fixed edges of the silhouettes' bounding boxes.
"""

from __future__ import annotations

import math

import numpy as np

from peopletex.runtime.morph_params import (  # noqa: F401  (the names the oracles share with shipping code)
    DEFAULT_PARAMS,
    MIN_LINE_LENGTH,
    MorphParams,
    premultiply,
    unpremultiply,
)


# --------------------------------------------------------------------------- alpha

def premultiplied(rgba: np.ndarray) -> np.ndarray:
    """Straight-alpha uint8 RGBA (h, w, 4) -> premultiplied float64 in [0, 1], as the shaders see
    each texel: the texture holds the straight crop and every fetch multiplies colour by alpha."""
    rgba = np.asarray(rgba)
    if rgba.dtype != np.uint8 or rgba.ndim != 3 or rgba.shape[2] != 4:
        raise ValueError(f"expected a uint8 RGBA image of shape (h, w, 4), got {rgba.dtype} {rgba.shape}")
    f = rgba.astype(np.float64) / 255.0
    f[..., :3] *= f[..., 3:4]
    return f


def texels_to_float(premult: np.ndarray) -> np.ndarray:
    """Premultiplied uint8 texels -> float64 in [0, 1], as a shader's texelFetch sees them."""
    return np.asarray(premult, dtype=np.float64) / 255.0


def to_uint8(img: np.ndarray) -> np.ndarray:
    """Float [0, 1] -> uint8, rounded to nearest, as an RGBA8 framebuffer stores it."""
    return np.clip(np.floor(np.asarray(img, dtype=np.float64) * 255.0 + 0.5), 0, 255).astype(np.uint8)


def over(dst: np.ndarray, src: np.ndarray) -> np.ndarray:
    """Premultiplied "over": ``src + (1 - src.alpha) * dst`` (floats)."""
    return src + (1.0 - src[..., 3:4]) * dst


# ------------------------------------------------------------------------ sampling

def sample_bilinear(img: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Bilinear sample of a float image at continuous points; outside is transparent.

    Parameters
    ----------
    img : ndarray (h, w, 4)
        Premultiplied RGBA floats. May be empty (h or w is 0).
    x, y : ndarray
        Sample points of any (equal) shape; the centre of ``img[r, c]`` is
        ``(c + 0.5, r + 0.5)``.

    Returns
    -------
    ndarray (..., 4)
        The four nearest texel centres blended by distance; texels outside
        the image count as transparent zero, so the image fades out over the
        half pixel beyond its border and is zero beyond that. Nothing is
        clamped or smeared.
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    h, w = img.shape[:2]
    out = np.zeros(x.shape + (4,), dtype=np.float64)
    if h == 0 or w == 0:
        return out
    inside = (x > -1.0) & (x < w + 1.0) & (y > -1.0) & (y < h + 1.0)
    fx = np.where(inside, x, 0.0) - 0.5
    fy = np.where(inside, y, 0.0) - 0.5
    x0 = np.floor(fx)
    y0 = np.floor(fy)
    ax = (fx - x0)[..., None]
    ay = (fy - y0)[..., None]
    x0 = x0.astype(np.int64)
    y0 = y0.astype(np.int64)

    def fetch(ix, iy):
        ok = inside & (ix >= 0) & (ix < w) & (iy >= 0) & (iy < h)
        vals = img[np.clip(iy, 0, h - 1), np.clip(ix, 0, w - 1)]
        return np.where(ok[..., None], vals, 0.0)

    top = fetch(x0, y0) * (1 - ax) + fetch(x0 + 1, y0) * ax
    bottom = fetch(x0, y0 + 1) * (1 - ax) + fetch(x0 + 1, y0 + 1) * ax
    out[...] = top * (1 - ay) + bottom * ay
    return out


# --------------------------------------------------------------------------- lines

def _as_lines(lines, name: str) -> np.ndarray:
    arr = np.asarray(lines, dtype=np.float64)
    if arr.size == 0:
        return np.zeros((0, 4), np.float64)
    if arr.ndim != 2 or arr.shape[1] != 4:
        raise ValueError(f"{name} must have shape (L, 4) rows (x0, y0, x1, y1), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} holds a non-finite coordinate")
    return arr


def interpolate_lines(lines_a, lines_b, t: float) -> np.ndarray:
    """The lines of the in-between image: a linear blend of the end points.

    ``(1 - t) * lines_a + t * lines_b`` for each of the four coordinates.
    Beier and Neely offer this or blending centre, angle and length; for the
    bounding-box edges of section 3.2, which keep their direction, the two
    agree and the end-point blend is the simpler.
    """
    la = _as_lines(lines_a, "lines_a")
    lb = _as_lines(lines_b, "lines_b")
    if la.shape != lb.shape:
        raise ValueError(f"lines_a and lines_b must pair up, got {la.shape} and {lb.shape}")
    return (1.0 - t) * la + t * lb


def usable_pairs(lines_a, lines_b, mid):
    """Drop the line pairs where any of the three lines (a, b, in-between) is too short.

    A degenerate line has no direction to warp along. Dropping the pair for
    both frames at once, as the shader does, keeps the two warps driven by
    the same lines.
    """
    def length(lines):
        return np.hypot(lines[:, 2] - lines[:, 0], lines[:, 3] - lines[:, 1])

    keep = ((length(lines_a) >= MIN_LINE_LENGTH) & (length(lines_b) >= MIN_LINE_LENGTH)
            & (length(mid) >= MIN_LINE_LENGTH))
    return lines_a[keep], lines_b[keep], mid[keep]


def relative_lines(lines, feet_a, feet_b) -> tuple[np.ndarray, np.ndarray]:
    """Split contract-format lines (L, 8) into each frame's lines relative to its feet.

    Row ``(ax0, ay0, ax1, ay1, bx0, by0, bx1, by1)``: line a in frame a's
    source coordinates, line b in frame b's. Returns ``(lines_a - feet_a,
    lines_b - feet_b)``, both (L, 4).
    """
    arr = np.asarray(lines, dtype=np.float64)
    if arr.size == 0:
        return np.zeros((0, 4)), np.zeros((0, 4))
    if arr.ndim != 2 or arr.shape[1] != 8:
        raise ValueError(f"morph lines must have shape (L, 8), got {arr.shape}")
    (fax, fay), (fbx, fby) = feet_a, feet_b
    rel = arr - np.array([fax, fay, fax, fay, fbx, fby, fbx, fby], dtype=np.float64)
    return rel[:, 0:4], rel[:, 4:8]


def _perp(vx, vy):
    # A right angle turn, same length. Any fixed choice works: it is used on both images.
    return -vy, vx


# ---------------------------------------------------------------------------- warp

def pair_map(x, y, dst_line, src_line):
    """Where one line pair alone carries destination points X (arrays ``x``, ``y``)::

        u  = (X - P) . (Q - P) / |Q - P|^2
        v  = (X - P) . perp(Q - P) / |Q - P|
        X' = P' + u (Q' - P') + v perp(Q' - P') / |Q' - P'|

    for ``dst_line`` PQ and ``src_line`` P'Q' (each ``(x0, y0, x1, y1)``). Returns
    ``(X'x, X'y, u, v)``, or None where either line is shorter than ``MIN_LINE_LENGTH``.
    X' - X is an affine function of X.
    """
    px, py, qx, qy = dst_line
    spx, spy, sqx, sqy = src_line
    ex, ey = qx - px, qy - py
    sex, sey = sqx - spx, sqy - spy
    length = math.hypot(ex, ey)
    slength = math.hypot(sex, sey)
    if length < MIN_LINE_LENGTH or slength < MIN_LINE_LENGTH:
        return None
    nx, ny = _perp(ex, ey)
    snx, sny = _perp(sex, sey)
    rx, ry = x - px, y - py
    u = (rx * ex + ry * ey) / (length * length)
    v = (rx * nx + ry * ny) / length
    return spx + u * sex + v * snx / slength, spy + u * sey + v * sny / slength, u, v


def warp_points(x, y, dst_lines, src_lines, params: MorphParams = DEFAULT_PARAMS):
    """Beier-Neely field warp: where each destination point comes from in the source.

    For each destination point X and each line pair (PQ in the destination,
    P'Q' in the source)::

        u  = (X - P) . (Q - P) / |Q - P|^2
        v  = (X - P) . perp(Q - P) / |Q - P|
        X' = P' + u (Q' - P') + v perp(Q' - P') / |Q' - P'|
        dist = |v| if 0 <= u <= 1, else the distance from X to P (u < 0) or Q (u > 1)
        weight = (|Q - P|**p / (a + dist)) ** b

    and the source point is ``X + sum(weight * (X' - X)) / sum(weight)``.
    A pair where either line is shorter than ``MIN_LINE_LENGTH`` is left out;
    with no lines the warp is the identity.

    Parameters
    ----------
    x, y : ndarray
        Destination points, any equal shape.
    dst_lines, src_lines : array (L, 4)
        Rows ``(x0, y0, x1, y1)``, P = (x0, y0), Q = (x1, y1).
    params : MorphParams

    Returns
    -------
    (xs, ys) : ndarrays of the shape of ``x``
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    dst = _as_lines(dst_lines, "dst_lines")
    src = _as_lines(src_lines, "src_lines")
    if dst.shape != src.shape:
        raise ValueError(f"dst_lines and src_lines must pair up, got {dst.shape} and {src.shape}")
    sum_dx = np.zeros_like(x)
    sum_dy = np.zeros_like(y)
    sum_w = np.zeros_like(x)
    for line, sline in zip(dst, src):
        mapped = pair_map(x, y, line, sline)
        if mapped is None:
            continue
        xs, ys, u, v = mapped
        px, py, qx, qy = line
        length = math.hypot(qx - px, qy - py)
        dist = np.where(
            u < 0.0,
            np.hypot(x - px, y - py),
            np.where(u > 1.0, np.hypot(x - qx, y - qy), np.abs(v)),
        )
        weight = (length**params.p / (params.a + dist)) ** params.b
        sum_dx += weight * (xs - x)
        sum_dy += weight * (ys - y)
        sum_w += weight
    has = sum_w > 0
    safe = np.where(has, sum_w, 1.0)
    return x + np.where(has, sum_dx / safe, 0.0), y + np.where(has, sum_dy / safe, 0.0)


def warp_image(img, dst_lines, src_lines, params: MorphParams = DEFAULT_PARAMS, out_shape=None):
    """Warp a premultiplied float image so its ``src_lines`` land on ``dst_lines``.

    Every output pixel centre is pulled back through :func:`warp_points` and
    sampled with :func:`sample_bilinear` (outside the image: transparent).
    """
    h, w = (img.shape[:2] if out_shape is None else out_shape)
    gy, gx = np.mgrid[0:h, 0:w].astype(np.float64) + 0.5
    xs, ys = warp_points(gx, gy, dst_lines, src_lines, params)
    return sample_bilinear(img, xs, ys)


def _check_t(t) -> float:
    t = float(t)
    if not (0.0 <= t <= 1.0):
        raise ValueError(f"morph weight t must be in [0, 1], got {t!r}")
    return t


def morph(img_a, img_b, lines_a, lines_b, t, a=DEFAULT_PARAMS.a, b=DEFAULT_PARAMS.b, p=DEFAULT_PARAMS.p,
          out_shape=None):
    """Beier-Neely morph of two images that share one coordinate frame.

    The lines are blended (:func:`interpolate_lines`), both images are warped
    so their lines land on the blended ones, and the results are
    cross-dissolved ``(1 - t) A' + t B'`` in premultiplied space. With zero
    lines this is a plain cross-dissolve.

    Parameters
    ----------
    img_a, img_b : ndarray (h, w, 4)
        Premultiplied RGBA floats in [0, 1] (see :func:`texels_to_float`).
    lines_a, lines_b : array (L, 4)
        Corresponding feature lines in each image's pixel coordinates.
    t : float in [0, 1]
        0 gives ``img_a``, 1 gives ``img_b``.
    a, b, p : float
        The weight parameters (:class:`MorphParams`).
    out_shape : (h, w), optional
        Output size; ``img_a``'s by default.

    Returns
    -------
    ndarray (h, w, 4) premultiplied float
    """
    t = _check_t(t)
    params = MorphParams(a, b, p)
    shape = img_a.shape[:2] if out_shape is None else tuple(out_shape)
    mid = interpolate_lines(lines_a, lines_b, t)
    lines_a, lines_b, mid = usable_pairs(_as_lines(lines_a, "lines_a"), _as_lines(lines_b, "lines_b"), mid)
    wa = warp_image(img_a, mid, lines_a, params, shape)
    wb = warp_image(img_b, mid, lines_b, params, shape)
    return (1.0 - t) * wa + t * wb


# --------------------------------------------------------------- placed crops

def sprite_grid(size, position, scale: float = 1.0, flip: bool = False):
    """Anchor-relative coordinates of every pixel centre of a target framebuffer.

    A sprite drawn at world ``position`` maps its feet point to it; a source
    offset ``d`` from the feet lands at ``position + scale * (±d.x, d.y)``
    (minus when ``flip``). This inverts that map for each pixel centre of a
    ``size = (width, height)`` target, y down.

    Returns
    -------
    (gx, gy) : ndarrays (height, width)
    """
    width, height = size
    py, px = np.mgrid[0:height, 0:width].astype(np.float64) + 0.5
    gx = (px - position[0]) / scale
    gy = (py - position[1]) / scale
    return (-gx if flip else gx), gy


def morph_anchored(crop_a, origin_a, feet_a, crop_b, origin_b, feet_b, lines, t, gx, gy,
                   params: MorphParams = DEFAULT_PARAMS, mirror_b: bool = False, texel: int = 1):
    """Morph two placed crops, sampled at anchor-relative points; the renderer's reference.

    Each crop sits in its frame's source coordinates with its top-left
    corner at ``origin`` and is anchored at its ``feet`` point. The lines
    (contract format, (L, 8)) are taken relative to each frame's feet
    (:func:`relative_lines`), blended at ``t``, and each crop is warped from
    the blended lines to its own, then sampled and cross-dissolved.

    Parameters
    ----------
    crop_a, crop_b : ndarray (h, w, 4)
        Premultiplied float crops (either may be empty).
    origin_a, origin_b : (x, y)
        Top-left corner of each crop in its source coordinates (placement x, y).
    feet_a, feet_b : (x, y)
        Feet point of each frame in source coordinates.
    lines : array (L, 8)
    t : float in [0, 1]
    gx, gy : ndarray
        Output points relative to the feet (see :func:`sprite_grid`).
    params : MorphParams
    mirror_b : bool
        Frame b is taken as its mirror image about its feet (a mirrored join):
        the lines' b halves are in that image, and b is sampled at ``-x``.
    texel : int
        Crop pixels per texel along a side: the crops are held at a detail
        level (2**level; ``Asset.frame(i, level)``), and a point ``c`` of the
        crop is sampled at ``c / texel``.

    Returns
    -------
    ndarray (..., 4) premultiplied float
    """
    t = _check_t(t)
    rel_a, rel_b = relative_lines(lines, feet_a, feet_b)
    mid = interpolate_lines(rel_a, rel_b, t)
    rel_a, rel_b, mid = usable_pairs(rel_a, rel_b, mid)
    out = 0.0
    for crop, origin, feet, rel, weight, sign in ((crop_a, origin_a, feet_a, rel_a, 1.0 - t, 1.0),
                                                  (crop_b, origin_b, feet_b, rel_b, t, -1.0 if mirror_b else 1.0)):
        xs, ys = warp_points(gx, gy, mid, rel, params)
        sx = (sign * xs + feet[0] - origin[0]) / texel
        sy = (ys + feet[1] - origin[1]) / texel
        out = out + weight * sample_bilinear(crop, sx, sy)
    return out


def frame_anchored(crop, origin, feet, gx, gy, texel: int = 1):
    """One placed crop sampled at anchor-relative points (what ``shaders/batch.frag`` draws for a still frame); ``crop``
    held at a detail level of ``texel`` crop pixels per texel (see :func:`morph_anchored`)."""
    return sample_bilinear(crop, (np.asarray(gx) + feet[0] - origin[0]) / texel,
                           (np.asarray(gy) + feet[1] - origin[1]) / texel)
