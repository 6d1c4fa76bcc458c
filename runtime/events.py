"""What a sprite reports: action and transition events, and planned steps.

Events are queued as playback crosses frame boundaries and drained by
:meth:`peopletex.Sprite.poll_events` (or handed to ``sprite.on_event`` right
after the boundary that made them), so game code never runs inside the
sprite's own step and may call any sprite method while handling one.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

from ..asset_format.values import TransitionKind

__all__ = ["Event", "PathStep", "EVENT_KINDS", "FALLBACKS", "TransitionKind", "VIA_DISSOLVE", "VIA_WRAP"]

EVENT_KINDS = ("started", "finished", "interrupted", "transition")

VIA_WRAP = "wrap"
"""``via`` of the dead-end dissolve: a segment with no way on, dissolved into the wrap target."""
VIA_DISSOLVE = "dissolve"
"""``via`` of the straight dissolve into an action that no transition reaches."""
FALLBACKS = (VIA_WRAP, VIA_DISSOLVE)
"""The ``via`` values of the runtime's fallback dissolves. They are not transition kinds: no
asset stores them, and a fallback has no transition (its ``cost`` is None). Every other ``via``
is the :class:`~peopletex.asset_format.values.TransitionKind` of the asset's transition that
was crossed, the very value the asset holds."""


@dataclass(frozen=True, slots=True)
class Event:
    """One thing that happened at a frame boundary.

    Attributes
    ----------
    kind
        ``"started"``: the first frame of a performed action's occurrence came
        on screen. ``"finished"``: the frame after its last one did.
        ``"interrupted"``: the sprite left the occurrence (or started the next
        action) before its last frame had been shown. ``"transition"``: a
        morph across a join began.
    action
        The action's name for the first three kinds; None for ``transition``.
    frame
        The source frame (``asset.source_start + index``) that came on screen
        at that boundary; during a morph, its b frame.
    time
        The sprite clock, in seconds, at that boundary.
    src, dst, cost, via
        For ``transition`` only: the transition's source frames (``src``, the
        last frame of the footage left, and ``dst``, the first frame shown
        after the morph), its cost from the asset (None for the fallback
        dissolves) and how it was crossed: the transition's own
        :class:`~peopletex.asset_format.values.TransitionKind` (``FORK``,
        ``EXIT`` or ``MIRROR``, equal to the strings ``"fork"``, ``"exit"`` and
        ``"mirror"`` the asset stores; after a mirrored join the sprite faces
        the other way), or one of :data:`FALLBACKS`, which are no transition:
        :data:`VIA_WRAP` (``"wrap"``) for the dead-end dissolve,
        :data:`VIA_DISSOLVE` (``"dissolve"``) for the straight dissolve into an
        action no transition reaches.
    """

    kind: str
    action: str | None
    frame: int
    time: float
    src: int | None = None
    dst: int | None = None
    cost: float | None = None
    via: TransitionKind | str | None = None

    def __repr__(self) -> str:
        if self.kind == "transition":
            cost = "None" if self.cost is None else f"{self.cost:g}"
            return (f"Event(transition, {self.via}, {self.src}->{self.dst}, cost={cost}, "
                    f"frame={self.frame}, time={self.time:.6f})")
        return f"Event({self.kind}, {self.action!r}, frame={self.frame}, time={self.time:.6f})"


class PathStep(NamedTuple):
    """One transition on a sprite's planned path, in asset frame indices.

    ``launch`` is the frame after which the morph begins; ``src``/``dst`` the
    transition (``dst`` is the first plain frame after the morph); ``cost``
    its baked cost (None for a dissolve); ``via`` as in :class:`Event`: the transition's
    :class:`~peopletex.asset_format.values.TransitionKind`, or :data:`VIA_DISSOLVE`.
    """

    launch: int
    src: int
    dst: int
    cost: float | None
    via: TransitionKind | str
