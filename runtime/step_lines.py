"""The morph lines of each step of a morph: the join's lines, taken in the two frames on screen.

A morph across the join ``src -> dst`` shows ``MorphView(a, b)`` for steps whose frames move
through the footage on both sides (docs/runtime.md, "Frames, nodes and morphs"). The baker
gives the join the line pairs of ``(src, dst)`` and names each line (``Transition.line_ids``):
a box edge or a bone. Each step gets those same lines as they lie in its own frames ``a`` and
``b``, made exactly as the baker made them for ``(src, dst)``:

* a box edge (ids 0 to 3, ``asset_format.LINE_EDGES``) from the frames' ``bbox_x``,
  ``bbox_y``, ``bbox_w``, ``bbox_h`` features: left and right run down the box, top and bottom
  to the right, the sums in float64, then float32. Across a mirrored join, line b is the
  partner edge (right for left) of frame b's mirror image about its feet (``x -> 2 feet_x - x``,
  the anchors' feet_x), the horizontal edges running the other way;
* a bone (``LINE_BONE + i`` for ``asset_format.BONES[i]``) from the ``pose`` landmarks, from
  the bone's first landmark to its second.

So at ``(a, b) = (src, dst)`` the lines are the stored ones, bit for bit. Lines that are not
there in a step's frames are left out of that step: a box edge that is not finite (a frame
without a person has a NaN box), and a bone unless, as the baker asks of the join's frames,
all the landmarks of both frames are known, both its ends are at least :data:`BONE_VISIBLE`
visible in both frames and it is at least :data:`BONE_MIN_LENGTH` torso lengths long in each.
(The renderer also leaves out any line shorter than ``morph_params.MIN_LINE_LENGTH``.)

A join without line ids (an asset baked before them) keeps its stored lines at every step.
``tests/reference_step_lines.py`` is the plain version the tests hold this one to.
"""

from __future__ import annotations

import math

import numpy as np

from ..asset_format import BONES, LINE_BONE
from ..asset_format.values import TransitionKind

BONE_VISIBLE = 0.5
"""A bone is a step's line where both its ends are at least this visible in both frames (the
baker's rule for the join's frames, ``bake.transitions.BONE_VISIBLE``; a test holds them equal)."""
BONE_MIN_LENGTH = 0.25
"""... and where it is at least this many torso lengths long in each (``bake.transitions.BONE_MIN_LENGTH``)."""

_SHOULDERS, _HIPS = (11, 12), (23, 24)  # the torso length: shoulder midpoint to hip midpoint
_EMPTY = np.zeros((0, 8), np.float32)
_EMPTY.flags.writeable = False


class StepLines:
    """The per-frame boxes, feet and skeleton of one asset, and the lines of a step from them.

    Parameters
    ----------
    asset
        Anything with the reader API of :class:`peopletex.asset_format.Asset` (``features``,
        ``anchors``, ``pose``). Nothing is copied: the arrays are the asset's own, read-only.
    """

    def __init__(self, asset):
        f = asset.features
        box = ("bbox_x", "bbox_y", "bbox_w", "bbox_h")
        self._box = tuple(f[k] for k in box) if all(k in f for k in box) else None
        self._feet_x = asset.anchors[:, 2]
        pose = asset.pose
        self._landmarks = pose.landmarks if pose is not None else None
        self._bone_frames: dict[int, tuple | None] = {}  # per frame, what _bones gives (made on first use)

    def _edges(self, frame: int) -> tuple[tuple[float, float, float, float], ...]:
        """The four box edges of a frame as ``(x0, y0, x1, y1)`` floats (NaN where it has no box)."""
        x, y, w, h = (float(v[frame]) for v in self._box)
        right, bottom = x + w, y + h  # float64 sums, as the baker's
        return (x, y, x, bottom), (right, y, right, bottom), (x, y, right, y), (x, bottom, right, bottom)

    def _bones(self, frame: int) -> tuple | None:
        """Per bone of :data:`BONES`, its line in a frame, ``(x0, y0, x1, y1)`` floats, where it
        may be a line there (both ends at least :data:`BONE_VISIBLE` visible, at least
        :data:`BONE_MIN_LENGTH` torso lengths long), else None; None where the frame has no pose.
        Worked out in float32 with the baker's own operations, so that its choice is the baker's."""
        got = self._bone_frames.get(frame, False)
        if got is not False:
            return got
        p = self._landmarks[frame]
        if not np.isfinite(p).all():
            got = None
        else:
            xy = p[:, :2]
            torso = float(np.linalg.norm((xy[_SHOULDERS[0]] + xy[_SHOULDERS[1]]) / 2
                                         - (xy[_HIPS[0]] + xy[_HIPS[1]]) / 2, axis=-1))
            got = tuple((*xy[i].tolist(), *xy[j].tolist())
                        if min(p[i, 2], p[j, 2]) >= BONE_VISIBLE
                        and float(np.linalg.norm(xy[i] - xy[j])) >= BONE_MIN_LENGTH * torso else None
                        for i, j in BONES)
        self._bone_frames[frame] = got
        return got

    def lines(self, transition, a: int, b: int) -> np.ndarray:
        """The line pairs of the step showing frames ``a`` and ``b`` of a morph across
        ``transition``: a read-only float32 (L', 8) array, in the order of its line ids (those
        not there in these frames left out), or the stored lines where it has no ids."""
        ids = transition.line_ids
        if ids is None:
            return transition.lines
        mirror = transition.kind == TransitionKind.MIRROR
        rows = []
        edges_a = edges_b = bones_a = bones_b = None
        for c in ids.tolist():
            if c < LINE_BONE:
                if self._box is None:
                    continue
                if edges_a is None:
                    edges_a, edges_b = self._edges(a), self._edges(b)
                if mirror:  # the partner edge of b's mirror image about its feet
                    twice = 2 * float(self._feet_x[b])
                    x0, y0, x1, y1 = edges_b[(1, 0, 2, 3)[c]]
                    m = (twice - x0, y0, twice - x1, y1)
                    row = edges_a[c] + (m if c < 2 else (m[2], m[3], m[0], m[1]))
                else:
                    row = edges_a[c] + edges_b[c]
                if all(map(math.isfinite, row)):
                    rows.append(row)
            else:
                if self._landmarks is None:
                    continue
                if bones_a is None:
                    bones_a, bones_b = self._bones(a) or (), self._bones(b) or ()
                if not (bones_a and bones_b):
                    continue
                line_a, line_b = bones_a[c - LINE_BONE], bones_b[c - LINE_BONE]
                if line_a is not None and line_b is not None:
                    rows.append(line_a + line_b)
        if not rows:
            return _EMPTY
        out = np.array(rows, np.float32)
        out.flags.writeable = False
        return out
