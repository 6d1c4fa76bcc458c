"""A second, closer look at the legs and feet for the learned person matte.

The whole-body pass (:class:`~.person_matte.PersonMatter`) gives the model a
square crop around the whole person, so a shoe is a few of its 256 cells and
a shoe the colour of the floor is easily dropped. This pass runs the same
model again on a square crop around the lower part of the person (from the
whole-body matte's own outline: the rows below :data:`LOWER_SHARE` of its
height, as wide as the legs there, not the arms), where the legs and feet
span the model's input, and blends its refined probability into the
whole-body one, the weight ramping from 0 at the crop's top to 1 a quarter of
the way down, so the seam is soft. It adds to the whole-body matte only at
the feet, and takes away where it is sure, never in a frame where it lost
much of what the whole-body pass found (see :func:`blend`). Like the whole-body crop, the lower crop
holds still while the legs stay inside it.

The model is not run on every frame (:class:`LowerBodyPass`): while the crop holds and its pixels
have not changed since the last look, that look is blended in again (the same input would give
the same answer); and after looks that changed the whole-body matte little (a person whose feet
the whole-body pass already sees), the next look waits a few frames, the wait doubling up to
:data:`MAX_WAIT`, and back to none as soon as a look changes much.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from .person_matte import Crop, Model, cut, guided_refine

LOWER_SHARE = 0.65  # the crop covers the person's rows below this share of their height from the top
BELOW = 0.06  # ... and this share of their height below the matte's bottom (a shoe the first pass dropped)
SIDE_MARGIN = 1.15  # the crop's side over the larger of the lower part's height and its width
RAMP = 0.25  # the blend weight ramps from 0 to 1 over this share of the crop's side from its top
SIDE_RAMP = 0.1  # ... and over this share from its left and right edges
FIND_LEVEL = 0.5  # probability above which the whole-body matte's pixels outline the person
MIN_HEIGHT = 24  # people shorter than this (source pixels) get no second look
STEADY_SLACK = 0.04  # the crop holds while the lower part keeps this share of its side from the edges
STEADY_SHRINK = 0.8  # ... and while the side it would want stays above this share of its side
GUIDE_RADIUS = 4.0  # guided-filter radius in the lower crop's model cells, as the whole-body pass
STEP = 2  # the outline is found on every STEP-th pixel (a box, not an edge, is wanted)
AGREE = 0.8  # the close look may take away only where it keeps this share of the whole-body pass's person
FEET = 0.15  # it adds in full in the person's bottom rows, this share of the height (above: only where sure)
STILL_LEVEL = 4.0  # grey levels (of a 5 x 5 mean): a pixel that changed less since the last look is still
STILL_SHARE = 0.99  # the last look is blended in again while this share of the crop's pixels stay still
EFFECT = 0.01  # a look that turns under this share of the crop's person pixels (either way) did little
MAX_WAIT = 4  # after looks that did little, the next waits up to this many frames (doubling from 1)
SHOE_DEPTH = 0.12  # a piece the close look adds spans at most this share of the person's height in rows
SHOE_WIDTH = 0.3  # ... and this share in columns (two shoes side by side and the floor between them)
FLOOR_NEAR = 8.0  # Lab distance under which an added pixel has the colour of the floor around the piece
FLOOR_SHARE = 0.9  # a piece with at least this share of such pixels is floor, not a shoe
FLOOR_RING = 0.05  # the floor around a piece: clear pixels within this share of the height of it
CLEAR = 0.05  # probability under which a pixel is clear background for both looks


def lower_box(prob: np.ndarray, level: float = FIND_LEVEL) -> tuple[int, int, int, int, int] | None:
    """``(x0, top, x1, bottom, height)`` of the lower part of the largest blob of ``prob > level``
    in ``prob``'s own pixels: the rows from :data:`LOWER_SHARE` of its height down, and the columns
    the blob holds there. None when there is no blob or it is shorter than :data:`MIN_HEIGHT`."""
    small = np.ascontiguousarray(prob[::STEP, ::STEP] > level).view(np.uint8)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(small, connectivity=8)
    if n < 2:
        return None
    i = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    y, h = int(stats[i, cv2.CC_STAT_TOP]), int(stats[i, cv2.CC_STAT_HEIGHT])
    if h * STEP < MIN_HEIGHT:
        return None
    top = y + int(LOWER_SHARE * h)
    rows = labels[top : y + h] == i
    cols = np.flatnonzero(rows.any(axis=0))
    return (int(cols[0]) * STEP, top * STEP, (int(cols[-1]) + 1) * STEP, (y + h) * STEP, h * STEP)


def wanted_crop(box: tuple[int, int, int, int, int], origin: tuple[int, int]) -> Crop:
    """The square crop (frame pixels) around a :func:`lower_box` found in a region at ``origin``."""
    x0, top, x1, bottom, height = box
    bottom = bottom + BELOW * height
    side = max(8, int(np.ceil(SIDE_MARGIN * max(bottom - top, x1 - x0))))
    cx = origin[0] + (x0 + x1) / 2
    # the crop's top on the lower part's top: the blend's ramp lies over the thighs, not the feet
    return Crop(int(round(cx - side / 2)), int(round(origin[1] + top - RAMP * side * 0.5)), side)


def _holds(crop: Crop, want: Crop) -> bool:
    """Whether ``crop`` still holds everything ``want`` would, with slack, at a similar size."""
    slack = STEADY_SLACK * crop.side
    inside = (want.x >= crop.x - slack and want.y >= crop.y - slack
              and want.x + want.side <= crop.x + crop.side + slack
              and want.y + want.side <= crop.y + crop.side + slack)
    return inside and STEADY_SHRINK * crop.side <= want.side <= crop.side


def _step(t: np.ndarray) -> np.ndarray:
    t = np.clip(t, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def ramps(side: int) -> tuple[np.ndarray, np.ndarray]:
    """The blend weight's two factors for a crop of ``side``: down its rows (0 at the top, 1 from
    :data:`RAMP` of the side) and across its columns (0 at either edge, 1 within :data:`SIDE_RAMP`)."""
    i = np.arange(side, dtype=np.float32)
    down = _step(i / max(1.0, RAMP * side))
    across = _step(np.minimum(i, side - 1 - i) / max(1.0, SIDE_RAMP * side))
    return down, across


@dataclass
class _Look:
    """The model's refined answer on a crop: over the crop's part inside the frame at ``at``."""

    crop: Crop
    at: tuple[int, int]  # (x, y) of ``near`` and ``grey`` in the frame
    near: np.ndarray  # float32, the guided-filtered probability
    grey: np.ndarray  # uint8, the 5 x 5 mean of the grey image the look was made on


@dataclass
class LowerBodyPass:
    """The model on a crop around the legs and feet, blended into the whole-body probability.

    ``schedule``: reuse a look while its pixels are still, and wait after looks that did little
    (module docstring); off, the model runs on every frame. ``looks`` and ``frames`` count how
    often it ran."""

    model: Model
    steady: bool = True
    refine: str = "guided"
    guide_scale: int = 4
    schedule: bool = True
    looks: int = 0
    frames: int = 0
    _crop: Crop | None = field(default=None, repr=False)
    _look: _Look | None = field(default=None, repr=False)
    _wait: int = field(default=0, repr=False)  # frames the next look waits after one that did little
    _waited: int = field(default=0, repr=False)

    def reset(self) -> None:
        self._crop = self._look = None
        self._wait = self._waited = 0

    def __call__(self, frame: np.ndarray, prob: np.ndarray, origin: tuple[int, int]) -> np.ndarray:
        """``prob`` (the whole-body probability over the region of ``frame`` at ``origin``) with the
        lower body's closer look blended in; a new array, or ``prob`` itself when there is no person
        or no look this frame."""
        box = lower_box(prob)
        if box is None:
            self.reset()
            return prob
        self.frames += 1
        want = wanted_crop(box, origin)
        if not (self.steady and self._crop is not None and _holds(self._crop, want)):
            self._crop = want
        crop = self._crop
        ph, pw = prob.shape
        ox, oy = origin
        # the part of the crop inside both the frame and the region
        x0, y0 = max(ox, crop.x), max(oy, crop.y)
        x1, y1 = min(ox + pw, crop.x + crop.side), min(oy + ph, crop.y + crop.side)
        if x1 <= x0 or y1 <= y0:
            return prob
        look, fresh = self._reuse(frame, crop), False
        if look is None:
            if self.schedule and self._waited < self._wait:
                self._waited += 1
                return prob
            look, fresh = self._run(frame, crop), True
            self._look = look
        near = look.near[y0 - look.at[1] : y1 - look.at[1], x0 - look.at[0] : x1 - look.at[0]]
        down, across = ramps(crop.side)
        w = down[y0 - crop.y : y1 - crop.y, None] * across[None, x0 - crop.x : x1 - crop.x]
        # the feet's rows: from FEET of the height above the matte's bottom, ramping in over half as much
        rows = np.arange(y0, y1, dtype=np.float32) - oy
        start = box[3] - FEET * box[4]
        feet = _step((rows - start) / max(1.0, 0.5 * FEET * box[4]))
        out = blend(prob, near, w, (y0 - oy, x0 - ox), feet.astype(np.float32), ends=True)
        part = (slice(y0 - oy, y1 - oy), slice(x0 - ox, x1 - ox))
        undo = floor_pieces(prob[part], out[part], frame[y0:y1, x0:x1], box[4])
        if undo is not None:
            out[part] = np.where(undo, prob[part], out[part])
        if fresh:  # how much a new look did sets the wait before the next
            self._waited = 0
            did = _turned(prob[y0 - oy : y1 - oy, x0 - ox : x1 - ox], out[y0 - oy : y1 - oy, x0 - ox : x1 - ox])
            self._wait = min(MAX_WAIT, max(1, 2 * self._wait)) if did < EFFECT else 0
        return out

    def _reuse(self, frame: np.ndarray, crop: Crop) -> _Look | None:
        """The last look, where it was made on this crop and its pixels are still; else None."""
        look = self._look
        if not (self.schedule and look is not None and look.crop == crop):
            return None
        gh, gw = look.grey.shape
        x, y = look.at
        grey = cv2.blur(cv2.cvtColor(np.ascontiguousarray(frame[y : y + gh, x : x + gw, :3]),
                                     cv2.COLOR_BGR2GRAY), (5, 5))
        moved = cv2.countNonZero((cv2.absdiff(grey, look.grey) >= STILL_LEVEL).view(np.uint8))
        if moved > (1.0 - STILL_SHARE) * grey.size:
            return None
        return look

    def _run(self, frame: np.ndarray, crop: Crop) -> _Look:
        """The model on ``crop``, refined over its part inside the frame."""
        self.looks += 1
        h, w = frame.shape[:2]
        x0, y0 = max(0, crop.x), max(0, crop.y)
        x1, y1 = min(w, crop.x + crop.side), min(h, crop.y + crop.side)
        near = self.model(cut(frame, crop))
        near = cv2.resize(near, (crop.side, crop.side), interpolation=cv2.INTER_LINEAR)
        near = np.ascontiguousarray(near[y0 - crop.y : y1 - crop.y, x0 - crop.x : x1 - crop.x])
        guide = np.ascontiguousarray(frame[y0:y1, x0:x1, :3])
        if self.refine == "guided":
            cell = crop.side / self.model.side
            near = guided_refine(guide, near, max(2, round(GUIDE_RADIUS * cell)), scale=self.guide_scale)
        grey = cv2.blur(cv2.cvtColor(guide, cv2.COLOR_BGR2GRAY), (5, 5)) if self.schedule else None
        return _Look(crop, (x0, y0), near, grey)


def floor_pieces(before: np.ndarray, after: np.ndarray, image: np.ndarray, height: float) -> np.ndarray | None:
    """Where the close look's additions are undone (bool over ``before``, the whole-body probability,
    and ``after``, it with the close look blended in, over the BGR ``image``), or None where none is:
    each connected piece it turns to the person (across 0.5) that is larger than a shoe
    (:data:`SHOE_DEPTH` of the person's ``height`` in rows, :data:`SHOE_WIDTH` in columns) or that
    has the colour of the floor around it (:data:`FLOOR_SHARE` of its pixels within
    :data:`FLOOR_NEAR` Lab units of the mean of the clear pixels within :data:`FLOOR_RING` of the
    height of it), and the soft rise around such a piece. On a walker the model takes a stretch of
    floor under and between the feet for the person in some frames; a shoe the whole-body pass
    dropped is a small piece with colours of its own."""
    added = ((after > FIND_LEVEL) & (before <= FIND_LEVEL)).view(np.uint8)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(added, connectivity=8)
    if n < 2:
        return None
    ring = max(2, int(round(FLOOR_RING * height)))
    disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * ring + 1, 2 * ring + 1))
    clear = (after < CLEAR) & (before < CLEAR)
    floor = np.zeros(n, bool)
    for k in range(1, n):
        x, y, w, h = (int(v) for v in stats[k, :4])
        if h > SHOE_DEPTH * height or w > SHOE_WIDTH * height:
            floor[k] = True
            continue
        ys = slice(max(0, y - ring), y + h + ring)
        xs = slice(max(0, x - ring), x + w + ring)
        piece = labels[ys, xs] == k
        around = cv2.dilate(piece.view(np.uint8), disc).astype(bool) & clear[ys, xs]
        if not around.any():
            continue  # no floor to compare with: a shoe at the frame's edge stays
        lab = cv2.cvtColor(np.ascontiguousarray(image[ys, xs, :3]).astype(np.float32) * np.float32(1 / 255),
                           cv2.COLOR_BGR2Lab)
        bg = lab[around].mean(axis=0)
        near = np.linalg.norm(lab[piece] - bg, axis=1) < FLOOR_NEAR
        floor[k] = np.count_nonzero(near) >= FLOOR_SHARE * near.size
    if not floor[1:].any():
        return None
    soft = max(2, int(round(0.5 * FLOOR_RING * height)))
    undo = cv2.dilate(floor[labels].view(np.uint8), cv2.getStructuringElement(
        cv2.MORPH_ELLIPSE, (2 * soft + 1, 2 * soft + 1))).astype(bool)
    return undo & (after > before)


def _flanked(mask: np.ndarray) -> np.ndarray:
    """The pixels with a ``mask`` pixel somewhere on their left and somewhere on their right in their
    row, a pixel of ``mask`` counting on both sides of itself."""
    left = np.logical_or.accumulate(mask, axis=1)
    return left & np.logical_or.accumulate(mask[:, ::-1], axis=1)[:, ::-1]


def _turned(before: np.ndarray, after: np.ndarray) -> float:
    """The share of the person's pixels (in either) on the other side of 0.5 after than before."""
    b, a = before > 0.5, after > 0.5
    return np.count_nonzero(a != b) / max(1, np.count_nonzero(a | b))


def blend(prob: np.ndarray, near: np.ndarray, weight: np.ndarray, at: tuple[int, int],
          feet: np.ndarray | None = None, ends: bool = False) -> np.ndarray:
    """``prob`` with ``near`` blended in at row, column ``at``, by ``weight``. Where the close look
    finds more of the person than the whole-body pass, it adds that only on the feet's rows, in full
    by ``feet`` (a weight per row of ``near``, 0 to 1; None: nowhere): a shoe the colour of the
    floor, which the model sees only dimly (higher up, what it adds is mostly the floor between legs
    walking); and with ``ends``, only at the ends of the whole-body matte's rows, not where it has
    the person both on the left and on the right in the row (the floor between two feet). Where
    it finds less, it takes that away times how decided it is (``|2 near - 1|``), with ``ends``
    only on the feet's rows too (higher up, what it takes away is mostly a leg blurred by its
    swing) and only between pixels that stay the person (both looks', or added), on the left and on
    the right in the row: the floor between two feet, not the end of a foot blurred by its swing;
    and not at all in a frame where it kept under :data:`AGREE` of the person the
    whole-body pass found under the weight's full half (the model does not take a drawn figure's
    legs alone for a person). A new array."""
    out = prob.copy()
    r, c = at
    part = out[r : r + near.shape[0], c : c + near.shape[1]]
    person = part > 0.5
    whole = person & (weight > 0.5)
    kept = np.count_nonzero(whole & (near > 0.5)) / max(1, np.count_nonzero(whole))
    decided = np.abs(2.0 * near - 1.0)
    more = np.float32(0.0) if feet is None else feet[:, None]
    if feet is not None and ends:
        more = np.where(person | ~_flanked(person), more, np.float32(0.0))
        # what stays the person once added to: the close look takes away only between such pixels
        stays = (near > 0.5) & (np.where(near > part, part + weight * more * (near - part), part) > 0.5)
        decided = np.where(_flanked(stays), decided * feet[:, None], np.float32(0.0))
    sure = np.where(near > part, more, decided if kept >= AGREE else np.float32(0.0))
    part += weight * sure * (near - part)
    return out
