"""Frames until an action starts, as a sprite would play there: the walk behind
:meth:`peopletex.Sprite.time_until` and :attr:`peopletex.Sprite.planned_path`.

:func:`frames_until` follows exactly the rules of the sprite's step
(``docs/runtime.md``) from where a sprite stands, without playing anything.
"""

from __future__ import annotations

import math

from .events import VIA_DISSOLVE, PathStep
from .graph import CONTINUE, PlaybackGraph

__all__ = ["frames_until"]


def frames_until(graph: PlaybackGraph, a: int, frame: int, morph_step: int, morph_b_base: int, lock_end: int,
                 steps: list | None) -> int:
    """Frame boundaries until action ``a``'s first frame comes on screen, if it were the target now.

    The sprite is at ``frame`` (the b frame of morph step ``morph_step`` of a morph whose b
    frames start from ``morph_b_base``; ``morph_step`` -1 with no morph), and a performed
    action keeps it until node ``lock_end`` (-1: none does). With ``steps`` a list, walks
    the whole plan frame by frame and appends its :class:`PathStep` s; without, uses the
    distance table once the sprite is free.
    """
    g, k = graph, graph.k
    end_at = g.end_at[a]
    ticks = 0
    p = frame
    if 0 <= morph_step < k - 1:
        for step in range(morph_step + 1, k):
            ticks += 1
            q = morph_b_base + step
            if q <= p:
                continue
            if p >= lock_end and end_at[q]:
                return ticks
            p = q
    if lock_end >= 0 and p < lock_end:
        ticks += lock_end - p
        p = lock_end
    plan = g.plan[a]
    if steps is None:
        d = g.dist[a][p]
        if d < math.inf:
            return ticks + int(d)
    for _ in range(4 * g.n * (k + 1) + 8):
        c = plan[p]
        if c == CONTINUE:
            ticks += 1
            p += 1
            if end_at[p]:
                return ticks
            continue
        if c >= 0:
            f = g.forks[c]
            dst, bstart = f.dst, f.bstart
            steps is None or steps.append(PathStep(p, f.src, f.dst, f.cost, f.kind))
        else:  # UNREACHABLE: the straight dissolve
            dst = g.first_start[a]
            bstart = g.seg_start[dst]
            steps is None or steps.append(PathStep(p, g.seg_end[p] - 1, dst, None, VIA_DISSOLVE))
        prev = -1
        for j in range(k):
            ticks += 1
            q = max(dst - k + j, bstart)
            if (j == 0 or q != prev) and end_at[q]:
                return ticks
            prev = q
        p = prev
    raise RuntimeError("the plan did not reach its action; the playback graph is inconsistent")
