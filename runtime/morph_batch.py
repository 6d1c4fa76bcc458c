"""The set-up of a frame's new morphs in few numpy calls: :func:`morph_setup` is
:func:`peopletex.runtime.morph_geometry.morph_setup` with each step taken over all line pairs, both
frames and the quad's four corners at once.

Numpy's cost per call, not the size of its arrays, is most of the set-up of the few morphs new in a
frame of a crowd (a sprite's next morph step): ``morph_geometry.morph_setup`` takes a call per corner
and per frame; this takes one a step (docs/renderer.md, "Batches"). Every value is made by the same
operations on the same operands, in the same order, so the result is the same to the bit (a test holds
it to ``morph_geometry.morph_setup``, which stays the plain statement of the arithmetic beside the
one-morph helpers of :mod:`peopletex.runtime.renderer`).
"""

from __future__ import annotations

import numpy as np

from .morph_geometry import MorphSetup, line_constants_array
from .morph_params import MIN_LINE_LENGTH

_CORNER_X = [0, 2, 0, 2]  # the quad's corners (x0, y0), (x1, y0), (x0, y1), (x1, y1)
_CORNER_Y = [1, 1, 3, 3]


def morph_setup(rows, owner, feet_a, feet_b, t, box_a, box_b, texel, margin: float, p: float) -> MorphSetup:
    """Every morph's usable pairs, their constants and its quad: the parameters and the result of
    :func:`peopletex.runtime.morph_geometry.morph_setup`, equal to the bit."""
    m = len(t)
    fa = np.tile(feet_a, 2)[owner]
    fb = np.tile(feet_b, 2)[owner]
    tt = t[owner][:, None]
    segs = np.empty((3, len(owner), 4))  # each pair's line in frame a, in frame b, and between them
    np.subtract(rows[:, 0:4], fa, out=segs[0])
    np.subtract(rows[:, 4:8], fb, out=segs[1])
    np.add((1.0 - tt) * segs[0], tt * segs[1], out=segs[2])
    lengths = np.hypot(segs[:, :, 2] - segs[:, :, 0], segs[:, :, 3] - segs[:, :, 1])
    keep = (lengths >= MIN_LINE_LENGTH).all(axis=0)
    segs, owner = segs[:, keep], owner[keep]
    rel_a, rel_b, mid = segs[0], segs[1], segs[2]
    count = np.bincount(owner, minlength=m).astype(np.int64)
    first = np.cumsum(count) - count

    # The quad: both crops and the blended lines, plus the margin.
    lo = np.fmin(box_a[:, :2], box_b[:, :2])
    hi = np.fmax(box_a[:, 2:], box_b[:, 2:])
    np.minimum.at(lo, owner, np.minimum(mid[:, 0:2], mid[:, 2:4]))
    np.maximum.at(hi, owner, np.maximum(mid[:, 0:2], mid[:, 2:4]))
    grow = (1.0 + margin * np.maximum(hi[:, 0] - lo[:, 0], hi[:, 1] - lo[:, 1]))[:, None]
    quad = np.concatenate([lo - grow, hi + grow], axis=1)

    # Within it, as far from each crop as the warp carries any point of the quad (at its corners):
    # (pairs, corners) for the in-between lines, (frames, pairs, corners) for the frames' lines.
    ex, ey = mid[:, 2:3] - mid[:, 0:1], mid[:, 3:4] - mid[:, 1:2]
    length = np.hypot(ex, ey)
    q = quad[owner]
    cx, cy = q[:, _CORNER_X], q[:, _CORNER_Y]
    rx, ry = cx - mid[:, 0:1], cy - mid[:, 1:2]
    u = (rx * ex + ry * ey) / (length * length)
    v = (rx * -ey + ry * ex) / length
    src = segs[0:2, :, :, None]  # (2, G, 4, 1)
    sex, sey = src[:, :, 2] - src[:, :, 0], src[:, :, 3] - src[:, :, 1]
    slength = np.hypot(sex, sey)
    mx = src[:, :, 0] + u * sex + v * -sey / slength
    my = src[:, :, 1] + u * sey + v * sex / slength
    far = np.zeros((2, m))
    np.maximum.at(far, (slice(None), owner), np.hypot(mx - cx, my - cy).max(axis=2))
    reach = (1.0 + texel + far)[:, :, None]
    boxes = np.stack([box_a, box_b])
    support_lo = np.floor(boxes[:, :, :2] - reach)
    support_hi = np.ceil(boxes[:, :, 2:] + reach)
    rect = np.concatenate([np.maximum(quad[:, :2], np.fmin(support_lo[0], support_lo[1])),
                           np.minimum(quad[:, 2:], np.fmax(support_hi[0], support_hi[1]))], axis=1)

    constants = line_constants_array(mid, rel_a, rel_b, p)
    return MorphSetup(rect, count, first, constants)
