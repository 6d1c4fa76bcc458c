"""What a sprite shows now: one source frame, or a morph between two.

These are the values of :attr:`peopletex.Sprite.current` and what the
renderer draws. They are plain immutable records; drawing never changes them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True, slots=True)
class FrameView:
    """Draw asset frame ``frame`` as it is, or left-right mirrored about its feet (``mirrored``:
    the sprite faces the other way, after a mirrored join)."""

    frame: int
    mirrored: bool = False

    def __repr__(self) -> str:
        return f"FrameView(frame={self.frame}{', mirrored' if self.mirrored else ''})"


@dataclass(frozen=True, slots=True)
class MorphView:
    """A Beier-Neely morph from ``frame_a`` to ``frame_b`` at weight ``t``.

    ``t`` runs from 0 (all of ``frame_a``) to 1 (all of ``frame_b``).
    ``lines`` is a float32 array of shape (L, 8): each row is a line in
    ``frame_a``'s source coordinates (x0, y0, x1, y1) followed by its partner
    in ``frame_b``'s (a sprite's morph gives the join's lines taken in these
    two frames: ``runtime/step_lines.py``). With no lines the morph is a
    cross-dissolve.

    ``mirrored``: the whole morph is drawn left-right mirrored (the sprite
    faces the other way). ``mirror_b``: a mirrored join, where frame b is the
    mirror image of its footage about its feet; its half of each line is then
    given in that mirror image (x replaced by ``2 feet_x - x``).
    """

    frame_a: int
    frame_b: int
    t: float
    lines: np.ndarray = field(compare=False)
    mirrored: bool = False
    mirror_b: bool = False

    def __repr__(self) -> str:
        flags = (", mirrored" if self.mirrored else "") + (", mirror_b" if self.mirror_b else "")
        return (
            f"MorphView(frame_a={self.frame_a}, frame_b={self.frame_b}, "
            f"t={self.t:.6f}, lines={len(self.lines)}{flags})"
        )

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, MorphView):
            return NotImplemented
        return (
            self.frame_a == other.frame_a
            and self.frame_b == other.frame_b
            and self.t == other.t
            and self.mirrored == other.mirrored
            and self.mirror_b == other.mirror_b
            and np.array_equal(self.lines, other.lines)
        )

    def __hash__(self) -> int:
        return hash((self.frame_a, self.frame_b, self.t, self.mirrored, self.mirror_b, self.lines.tobytes()))
