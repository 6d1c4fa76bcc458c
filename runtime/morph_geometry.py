"""The set-up of many morphs at once, in numpy: their usable line pairs, the pairs' constants and
each morph's quad, for one batched draw.

The same arithmetic as the one-morph helpers of :mod:`peopletex.runtime.renderer`
(``placed_pairs``, ``line_constants``, ``max_displacement``, ``morph_support``), which stay the
plain-float statement of it; the tests hold these arrays to them. A draw's morphs are worked out
together, so a crowd pays numpy's cost per call once a frame, not once a morph.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..errors import AssetError
from .morph_params import MIN_LINE_LENGTH

#: Most line pairs one morph may use.
MAX_MORPH_LINES = 64

#: vec4 the constants of one line pair take (``line_constants``).
PAIR_VEC4 = 6


class MorphSetup(NamedTuple):
    """What a batch of morphs draws with (M morphs, G usable pairs in all)."""

    rect: np.ndarray       #: (M, 4) each morph's quad x0, y0, x1, y1 relative to the feet
    count: np.ndarray      #: (M,) its usable pairs
    first: np.ndarray      #: (M,) its first pair's row in ``constants``
    constants: np.ndarray  #: (G, 24) the pairs' constants, ``line_constants`` order


def stack_lines(lines_list, frames_a, frames_b) -> tuple[np.ndarray, np.ndarray]:
    """The morphs' lines, each (L, 8), checked and stacked: (R, 8) float64 and each row's morph."""
    rows = None
    if lines_list:
        try:  # every morph's lines an (L, 8) array: one call
            rows = np.concatenate(lines_list, axis=0, dtype=np.float64)
        except (ValueError, TypeError):
            rows = None
        if rows is not None and (rows.ndim != 2 or rows.shape[1] != 8):
            rows = None
    if rows is None:  # one by one, to say which is wrong or to take empty lines of any shape
        arrays = []
        for lines in lines_list:
            arr = np.asarray(lines, dtype=np.float64)
            if arr.ndim != 2 or arr.shape[1] != 8:
                if arr.size != 0:
                    raise AssetError(f"morph lines must have shape (L, 8), got {arr.shape}")
                arr = arr.reshape(0, 8)
            arrays.append(arr)
        lines_list = arrays
        rows = np.concatenate(arrays, axis=0) if arrays else np.zeros((0, 8))
    counts = np.fromiter(map(len, lines_list), dtype=np.int64, count=len(lines_list))
    if len(counts) and counts.max() > MAX_MORPH_LINES:
        k = int(np.argmax(counts > MAX_MORPH_LINES))
        raise AssetError(
            f"a morph from frame {int(frames_a[k])} to {int(frames_b[k])} has {int(counts[k])} line pairs; "
            f"the renderer takes at most {MAX_MORPH_LINES}: bake with fewer morph lines"
        )
    owner = np.repeat(np.arange(len(counts)), counts)
    bad = ~np.isfinite(rows).all(axis=1)
    if bad.any():
        k = int(owner[np.argmax(bad)])
        raise AssetError(
            f"a morph from frame {int(frames_a[k])} to {int(frames_b[k])} has a line with a non-finite coordinate"
        )
    return rows, owner


def _length(seg: np.ndarray) -> np.ndarray:
    return np.hypot(seg[:, 2] - seg[:, 0], seg[:, 3] - seg[:, 1])


def morph_setup(rows, owner, feet_a, feet_b, t, box_a, box_b, texel, margin: float, p: float) -> MorphSetup:
    """Every morph's usable pairs, their constants and its quad.

    Parameters
    ----------
    rows, owner : the stacked lines and each row's morph (:func:`stack_lines`)
    feet_a, feet_b : (M, 2) each morph's frames' feet (source coordinates)
    t : (M,) the morphs' weights
    box_a, box_b : (M, 4) each frame's crop relative to its feet (x0, y0, x1, y1; frame b's
        mirrored about its feet in a mirrored join), NaN for a frame without a crop
    texel : (M,) crop pixels per texel of each morph's detail level
    margin : the quad's margin, a fraction of the crops' and lines' size
    p : the weight's length exponent

    The quad is ``renderer.morph_support`` of the crops and blended lines grown by the margin:
    the part of it within reach of a crop.
    """
    m = len(t)
    fa = np.tile(feet_a, 2)[owner]
    fb = np.tile(feet_b, 2)[owner]
    rel_a = rows[:, 0:4] - fa
    rel_b = rows[:, 4:8] - fb
    tt = t[owner][:, None]
    mid = (1.0 - tt) * rel_a + tt * rel_b
    keep = (_length(rel_a) >= MIN_LINE_LENGTH) & (_length(rel_b) >= MIN_LINE_LENGTH) & (_length(mid) >= MIN_LINE_LENGTH)
    rel_a, rel_b, mid, owner = rel_a[keep], rel_b[keep], mid[keep], owner[keep]
    count = np.bincount(owner, minlength=m).astype(np.int64)
    first = np.cumsum(count) - count

    # The quad: both crops and the blended lines, plus the margin.
    lo = np.fmin(box_a[:, :2], box_b[:, :2])
    hi = np.fmax(box_a[:, 2:], box_b[:, 2:])
    np.minimum.at(lo[:, 0], owner, np.minimum(mid[:, 0], mid[:, 2]))
    np.minimum.at(lo[:, 1], owner, np.minimum(mid[:, 1], mid[:, 3]))
    np.maximum.at(hi[:, 0], owner, np.maximum(mid[:, 0], mid[:, 2]))
    np.maximum.at(hi[:, 1], owner, np.maximum(mid[:, 1], mid[:, 3]))
    grow = 1.0 + margin * np.maximum(hi[:, 0] - lo[:, 0], hi[:, 1] - lo[:, 1])
    quad = np.concatenate([lo - grow[:, None], hi + grow[:, None]], axis=1)

    # Within it, as far from each crop as the warp carries any point of the quad (at its corners).
    ex, ey = mid[:, 2] - mid[:, 0], mid[:, 3] - mid[:, 1]
    length = np.hypot(ex, ey)
    reach = []
    for src in (rel_a, rel_b):
        sex, sey = src[:, 2] - src[:, 0], src[:, 3] - src[:, 1]
        slength = np.hypot(sex, sey)
        far = np.zeros(m)
        q = quad[owner]
        for cx, cy in ((0, 1), (2, 1), (0, 3), (2, 3)):
            rx, ry = q[:, cx] - mid[:, 0], q[:, cy] - mid[:, 1]
            u = (rx * ex + ry * ey) / (length * length)
            v = (rx * -ey + ry * ex) / length
            mx = src[:, 0] + u * sex + v * -sey / slength
            my = src[:, 1] + u * sey + v * sex / slength
            np.maximum.at(far, owner, np.hypot(mx - q[:, cx], my - q[:, cy]))
        reach.append(1.0 + texel + far)
    boxes = []
    for box, r in ((box_a, reach[0]), (box_b, reach[1])):
        r = r[:, None]
        boxes.append(np.concatenate([np.floor(box[:, :2] - r), np.ceil(box[:, 2:] + r)], axis=1))
    support = np.concatenate([np.fmin(boxes[0][:, :2], boxes[1][:, :2]), np.fmax(boxes[0][:, 2:], boxes[1][:, 2:])],
                             axis=1)
    rect = np.concatenate([np.maximum(quad[:, :2], support[:, :2]), np.minimum(quad[:, 2:], support[:, 2:])], axis=1)

    constants = line_constants_array(mid, rel_a, rel_b, p)
    return MorphSetup(rect, count, first, constants)


def line_constants_array(mid, rel_a, rel_b, p: float) -> np.ndarray:
    """``renderer.line_constants`` for (G, 4) arrays of pairs: (G, 24)."""
    px, py, qx, qy = mid.T
    ex, ey = qx - px, qy - py
    eax, eay = rel_a[:, 2] - rel_a[:, 0], rel_a[:, 3] - rel_a[:, 1]
    ebx, eby = rel_b[:, 2] - rel_b[:, 0], rel_b[:, 3] - rel_b[:, 1]
    length, la, lb = np.hypot(ex, ey), np.hypot(eax, eay), np.hypot(ebx, eby)
    zero = np.zeros_like(px)
    return np.stack([px, py, ex / (length * length), ey / (length * length),
                     -ey / length, ex / length, qx, qy,
                     rel_a[:, 0], rel_a[:, 1], eax, eay,
                     -eay / la, eax / la, rel_b[:, 0], rel_b[:, 1],
                     ebx, eby, -eby / lb, ebx / lb,
                     length ** p, zero, zero, zero], axis=1)
