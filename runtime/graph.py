"""The playback graph: per-asset tables that every sprite of one asset shares.

A :class:`PlaybackGraph` is built once per (asset, morph length, exit window)
and cached outside the sprites (Spine's ``AnimationStateData`` to the sprite's
``AnimationState``). It turns the asset's footage continuity, its transitions
(paper section 3.1) and its action occurrences (section 2.2) into flat Python
lists that the sprite's per-frame step indexes with plain integers:

* which transitions can be *launched* from each frame and where they land,
* for every action, the fewest frames from each frame until that action's
  first frame comes on screen, and the next move along that shortest path
  (continue, or launch transition ``f``), as Godot's ``travel()`` plans
  through its state machine,
* which frames can play forever without the dead-end fallback (``alive``),
* what an idle sprite does at each frame, and
* the weighted random choices of video-texture playback, per ``sigma``.

The exact rules are in ``docs/runtime.md``; the terms used below:

node
    An asset frame inside ``asset.graph_segments``. The sprite is *free* at
    node ``u`` when the frame on screen is ``u`` (or the last morph frame,
    whose b frame is ``u``) and it may choose what comes next.
launch
    Transition ``src -> dst`` can be launched from any free node ``u`` in
    ``[max(src - k, segment start), src]``. The next ``k`` frames are the
    morph: frame ``j`` (0-based) blends ``a_j = min(u + 1 + j, src)`` into
    ``b_j = max(dst - k + j, start of dst's segment)`` at weight
    ``t = (j + 1) / (k + 1)``. After it the sprite is free at the landing node
    ``max(dst - 1, start of dst's segment)``, and the next frame is ``dst``.
    Launched at ``src - k``, the last morph frame blends exactly the pair the
    baker matched (``src`` with ``dst - 1``) and every earlier one the pair as
    many frames before it.
entry
    The action ``A`` starts when a step brings the b stream (the plain frame
    when no morph is running) onto the first frame of an occurrence of ``A``
    that lies wholly inside one segment.
"""

from __future__ import annotations

import math
import threading
import weakref
import zlib
from typing import NamedTuple

import numpy as np

from ..asset_format import Transition
from ..asset_format.values import TransitionKind
from ..errors import AssetError, UnknownActionError
from .defaults import END_WINDOW, MORPH_FRAMES
from .sprite_settings import describe, end_window_frames
from .step_lines import StepLines

__all__ = [
    "CONTINUE",
    "UNREACHABLE",
    "WRAP",
    "DISSOLVE",
    "PlayableFork",
    "PlaybackGraph",
    "UnreachableActionError",
    "playback_graph",
]

CONTINUE = -1
"""Plan value: show the next frame of the footage."""
UNREACHABLE = -2
"""Plan value: no path reaches the action; the sprite dissolves straight into it."""
WRAP = -3
"""Idle value: a dead end with no transition; dissolve to the wrap target."""
DISSOLVE = -2
"""Morph id of the straight dissolve into an unreachable action (no lines)."""

WEIGHT_ONE = 1 << 24
"""Integer weight of 'continue' in random playback; a fork of cost c weighs
``round(WEIGHT_ONE * exp(-c / sigma))``, so random choices are integer-exact."""
_WEIGHT_MAX = 1 << 40

EMPTY_LINES = np.zeros((0, 8), np.float32)

_KIND_OF = {k.value: k for k in TransitionKind}  # a kind as a string (or the member itself) -> the member

MAX_STEP_LINES = 1 << 15
"""The most morph steps' lines a playback graph keeps (:meth:`PlaybackGraph.step_lines`); past it
the kept ones are let go and made again as playback needs them."""

MAX_ACTION_FRAMES = 10_000_000
"""The most actions x frames a playback graph plans for (each action keeps per-frame tables:
about 24 bytes an entry, so some 240 MB at the limit)."""
EMPTY_LINES.flags.writeable = False


class UnreachableActionError(UnknownActionError):
    """An action of the alphabet that has no occurrence inside the playable graph."""


class PlayableFork(NamedTuple):
    """One of the asset's transitions where playback can take it (asset frame indices).

    ``transition`` is the asset's own :class:`~peopletex.asset_format.Transition`,
    at ``index`` in ``asset.transitions``; the rest is what the graph works out
    for launching it: ``lo`` the first node it can be launched from, ``bstart``
    the start of ``dst``'s segment (the b stream never goes before it) and
    ``land`` the node the sprite is free at after the morph. The transition's
    fields read through (``fork.src`` is ``fork.transition.src``).
    """

    index: int
    transition: Transition
    lo: int
    bstart: int
    land: int

    @property
    def src(self) -> int:
        return self.transition.src

    @property
    def dst(self) -> int:
        return self.transition.dst

    @property
    def cost(self) -> float:
        return self.transition.cost

    @property
    def kind(self) -> TransitionKind:
        return self.transition.kind

    @property
    def lines(self) -> np.ndarray:
        return self.transition.lines


def _merge_segments(segments, n: int) -> list[tuple[int, int]]:
    segs = sorted((int(s), int(e)) for s, e in segments if int(e) > int(s))
    out: list[list[int]] = []
    for s, e in segs:
        if s < 0 or e > n:
            raise AssetError(f"graph segment [{s}, {e}) lies outside frames 0..{n - 1}")
        if out and s <= out[-1][1]:
            out[-1][1] = max(out[-1][1], e)
        else:
            out.append([s, e])
    return [(s, e) for s, e in out]


class PlaybackGraph:
    """Shared, immutable playback tables of one asset (see the module docstring).

    Build it with :func:`playback_graph`, which caches one per asset and
    settings. Every attribute is read-only by convention; the lists are indexed
    by asset frame number.

    Parameters
    ----------
    asset
        Anything with the reader API of :class:`peopletex.asset_format.Asset`.
    morph_frames
        ``k``, frames of every morph (paper section 3.2: "a short, fixed length
        transition").
    end_window
        Frames before a segment's end within which an idle sprite looks for the
        cheapest way out (see :meth:`_idle_table`); None: the sprite's default
        :data:`~peopletex.runtime.defaults.END_WINDOW` seconds at the asset's frame rate.
    """

    def __init__(self, asset, morph_frames: int = MORPH_FRAMES, end_window: int | None = None):
        k = int(morph_frames)
        if k < 1:
            raise ValueError(f"morph_frames must be at least 1, got {morph_frames!r}")
        n = int(asset.frame_count)
        if n <= 0:
            raise AssetError("the asset has no frames; there is nothing to play")
        self.n = n
        self.k = k
        self.end_window = max(1, int(end_window_frames(END_WINDOW, float(asset.fps)) if end_window is None else end_window))
        self.fps = float(asset.fps)
        self.source_start = int(asset.source_start)
        self._segment_tables(asset)
        self._fork_tables(self._playable_forks(asset), asset)
        rm = getattr(asset, "root_motion", None)
        # The feet's displacement into each frame (source pixels), or None for an asset without it.
        self.root_dx = [float(v) for v in rm[:, 0]] if rm is not None else None
        self.root_dy = [float(v) for v in rm[:, 1]] if rm is not None else None

        self.alive = self._alive()
        self.alive_list = self.alive.tolist()
        self._wrap_target()
        self.idle = self._idle_table()
        self._action_tables(asset)

        costs = self._f_cost[self._f_cost > 0]
        self.default_sigma = float(np.median(costs)) if costs.size else 1.0
        self._random_tables: dict[float, tuple[list, list]] = {}
        self._steady: dict[int, list[int]] = {}
        self._lock = threading.Lock()
        self.fingerprint = self._fingerprint(asset)

    # -- construction ---------------------------------------------------------

    def _segment_tables(self, asset) -> None:
        """The graph's segments (merged), and per frame its segment, start and end (-1 outside)."""
        n = self.n
        segs = _merge_segments(asset.graph_segments, n) or [(0, n)]
        self.segments: tuple[tuple[int, int], ...] = tuple(segs)
        seg_id = np.full(n, -1, np.int64)
        seg_start = np.full(n, -1, np.int64)
        seg_end = np.full(n, -1, np.int64)
        for i, (s, e) in enumerate(segs):
            seg_id[s:e] = i
            seg_start[s:e] = s
            seg_end[s:e] = e
        self._seg_id = seg_id
        self._seg_start_arr = seg_start
        self.in_graph = (seg_id >= 0).tolist()
        self.seg_start = seg_start.tolist()
        self.seg_end = seg_end.tolist()

    def _playable_forks(self, asset) -> list[PlayableFork]:
        """The transitions the runtime can play (both ends inside the graph, a finite cost), each
        with where it can be launched from and where it lands."""
        n, k, seg_id, seg_start = self.n, self.k, self._seg_id, self._seg_start_arr
        forks: list[PlayableFork] = []
        for i, t in enumerate(asset.transitions):
            src, dst = int(t.src), int(t.dst)
            if not (0 <= src < n and 0 <= dst < n):
                raise AssetError(f"transition {i} ({src} -> {dst}) leaves frames 0..{n - 1}")
            if seg_id[src] < 0 or seg_id[dst] < 0:
                continue
            cost = float(t.cost)
            if not math.isfinite(cost):
                continue
            lo = max(src - k, int(seg_start[src]))
            bstart = int(seg_start[dst])
            kind = _KIND_OF.get(t.kind) if isinstance(t.kind, str) else None
            if kind is None:
                raise AssetError(f"transition {i} ({src} -> {dst}) has kind {t.kind!r}, not one of "
                                 f"{', '.join(k.value for k in TransitionKind)}")
            forks.append(PlayableFork(i, t._replace(src=src, dst=dst, cost=cost, kind=kind), lo, bstart,
                                      max(dst - 1, bstart)))
        return forks

    def _fork_tables(self, forks: list[PlayableFork], asset) -> None:
        """The playable forks, and the per-fork lists and arrays the step and the planners index
        by fork id (all read from the forks' own records), and the mirrored joins per node."""
        k = self.k
        self.forks: tuple[PlayableFork, ...] = tuple(forks)
        self.fork_src = [f.src for f in forks]
        self.fork_dst = [f.dst for f in forks]
        self.fork_bstart = [f.bstart for f in forks]
        self.fork_lines = [f.lines for f in forks]
        # The lines of each morph step (fork id, a frame, b frame) shown so far: the join's lines as
        # they lie in the step's own frames (step_lines.py), made on first use.
        self.step_cache: dict[tuple[int, int, int], np.ndarray] = {}
        self._steps = StepLines(asset)
        # Mirrored joins: after one, the sprite faces the other way. Per free node, the
        # mirrored joins it can launch, cheapest first (for Sprite.face).
        self.fork_mirror = [f.kind is TransitionKind.MIRROR for f in forks]
        mirror_at: dict[int, list[int]] = {}
        for fid in sorted((i for i, f in enumerate(forks) if f.kind is TransitionKind.MIRROR), key=lambda i: (forks[i].cost, i)):
            f = forks[fid]
            for u in range(f.lo, f.src + 1):
                mirror_at.setdefault(u, []).append(fid)
        self.mirror_at = mirror_at
        F = len(forks)
        self._f_lo = np.array([f.lo for f in forks], np.int64)
        self._f_src = np.array([f.src for f in forks], np.int64)
        self._f_dst = np.array([f.dst for f in forks], np.int64)
        self._f_b0 = np.maximum(self._f_dst - k, np.array([f.bstart for f in forks], np.int64)) if F else np.zeros(0, np.int64)
        self._f_land = np.array([f.land for f in forks], np.int64)
        self._f_cost = np.array([f.cost for f in forks], np.float64)
        reps = self._f_src - self._f_lo + 1
        self._cover_fid = np.repeat(np.arange(F), reps)
        self._cover_node = (
            np.concatenate([np.arange(lo, src + 1) for lo, src in zip(self._f_lo, self._f_src)])
            if F else np.zeros(0, np.int64)
        )

    def _action_tables(self, asset) -> None:
        """The actions, their occurrences inside the graph, and per action the way to it from
        every node (``plan``, ``dist``); the way to a mirrored join (``turn_plan``)."""
        n, seg_id = self.n, self._seg_id
        self.actions: tuple[str, ...] = tuple(asset.actions)
        tables = len(self.actions) + bool(self.mirror_at)  # one planning table per action, one for turning
        if tables * n > MAX_ACTION_FRAMES:
            raise AssetError(
                f"the asset has {len(self.actions)} actions over {n} frames ({tables * n:,} "
                f"planning entries), above the runtime's limit of {MAX_ACTION_FRAMES:,}: bake fewer actions "
                "(--motifs) or split the footage into several assets")
        self.action_index = {name: i for i, name in enumerate(self.actions)}
        self.occurrences: list[tuple[tuple[int, int], ...]] = []
        self.end_at: list[list[int]] = []
        self.plan: list[list[int]] = []
        self.dist: list[np.ndarray] = []
        self.first_start: list[int] = []
        for name in self.actions:
            occ = []
            for s, e in asset.action(name).occurrences:
                s, e = int(s), int(e)
                if 0 <= s < e <= n and seg_id[s] >= 0 and seg_id[s] == seg_id[e - 1]:
                    occ.append((s, e))
            occ.sort()
            self.occurrences.append(tuple(occ))
            end_at = [0] * n
            for s, e in occ:
                if not end_at[s]:
                    end_at[s] = e
            self.end_at.append(end_at)
            self.first_start.append(occ[0][0] if occ else -1)
            plan, dist = self._plan_table(np.array([s for s, _ in occ], np.int64))
            self.plan.append(plan)
            self.dist.append(dist)
        #: Per node, the way to the nearest launch of a mirrored join (as ``plan`` is for an
        #: action), or None without mirrored joins: what ``Sprite.face`` follows.
        self.turn_plan: list[int] | None = None
        self.turn_dist: np.ndarray | None = None  # frames from each node to such a launch (inf: none)
        if self.mirror_at:
            self.turn_plan, self.turn_dist = self._plan_table(np.array(sorted(self.mirror_at), np.int64))
        #: The actions with an occurrence inside the playable graph, in alphabet order:
        #: the ones ``perform`` accepts (a user interface offers these).
        self.performable: tuple[str, ...] = tuple(
            name for name, occ in zip(self.actions, self.occurrences) if occ)

    def _fingerprint(self, asset) -> int:
        """A CRC-32 of what playback depends on, to match snapshots to assets."""
        parts = [f"{self.n}:{self.fps!r}:{self.segments}:{self.actions}"]
        parts += [f"{f.index},{f.src},{f.dst},{f.cost!r}" for f in self.forks]
        parts += [repr(o) for o in self.occurrences]
        return zlib.crc32("|".join(parts).encode())

    def _alive(self) -> np.ndarray:
        """Nodes from which playback can go on forever using real transitions only.

        The greatest fixpoint of "has a successor that is alive": a node is alive
        iff some transition launchable at or after it in its segment lands alive.
        A fork's launch nodes end at its ``src``, so node ``u`` is alive iff some
        fork with ``src >= u`` in ``u``'s segment lands on an alive node.

        Solved without passes, in time about linear in nodes plus forks (one sort
        of the forks), on a small graph: the forks in order of ``src`` and, per
        position ``p`` in that order, a suffix node for "some fork at position
        ``p`` or later in the same segment lands alive".
        Suffix ``p`` follows fork ``p`` and suffix ``p + 1`` (same segment); a fork
        follows the suffix of the first fork in its landing's segment with ``src``
        at or after the landing. A node is alive iff the suffix found the same way
        from it is. What has no way on forever is found by counting down each
        graph node's successors not yet known dead, starting from those with none,
        over the reversed edges (the least fixpoint of "dead", whose complement is
        the greatest fixpoint above).
        """
        n, F = self.n, len(self.forks)
        in_graph = np.asarray(self.in_graph, bool)
        if not F:
            return np.zeros(n, bool)
        seg_end = np.asarray(self.seg_end, np.int64)
        order = np.argsort(self._f_src, kind="stable")
        src_sorted = self._f_src[order]

        def first_position(nodes: np.ndarray) -> np.ndarray:
            """Per node: the position of the first fork at or after it in its segment, or -1."""
            p = np.searchsorted(src_sorted, nodes, "left")
            pc = np.minimum(p, F - 1)
            ok = (p < F) & (src_sorted[pc] < seg_end[nodes]) & in_graph[nodes]
            return np.where(ok, p, -1)

        # q[p]: the suffix fork order[p] continues at after landing (-1: nowhere).
        q = first_position(self._f_land[order])
        # Suffix p + 1 lies in p's segment when its fork's src does.
        sid = self._seg_id[src_sorted]
        same_next = np.zeros(F, bool)
        same_next[:-1] = sid[1:] == sid[:-1]
        # Graph nodes: suffixes 0..F-1, forks (by position) F..2F-1. Successors not known dead:
        left = np.empty(2 * F, np.int64)
        left[:F] = 1 + same_next
        left[F:] = q >= 0
        # Reversed edges into a suffix: the forks whose landing continues there (grouped by q).
        has_q = np.flatnonzero(q >= 0)
        by_q = has_q[np.argsort(q[has_q], kind="stable")]
        starts = np.searchsorted(q[by_q], np.arange(F + 1), "left").tolist()
        by_q = by_q.tolist()
        same_prev = [False] + same_next[:-1].tolist()
        left = left.tolist()
        dead = [False] * (2 * F)
        stack = (F + np.flatnonzero(q < 0)).tolist()
        for x in stack:
            dead[x] = True
        while stack:
            x = stack.pop()
            if x >= F:  # a fork: its one predecessor is the suffix at its own position
                preds = (x - F,)
            else:  # a suffix: the one before it in its segment, and the forks landing into it
                preds = [F + y for y in by_q[starts[x]:starts[x + 1]]]
                if same_prev[x]:
                    preds.append(x - 1)
            for y in preds:
                if not dead[y]:
                    left[y] -= 1
                    if not left[y]:
                        dead[y] = True
                        stack.append(y)
        pos_alive = ~np.array(dead[:F], bool)
        p = first_position(np.arange(n))
        return (p >= 0) & pos_alive[np.maximum(p, 0)]

    def _wrap_target(self) -> None:
        """Where a dead end dissolves to: the largest segment that has an alive frame."""
        best = max(
            range(len(self.segments)),
            key=lambda i: (bool(self.alive[self.segments[i][0]]), self.segments[i][1] - self.segments[i][0], -i),
        )
        s, e = self.segments[best]
        self.wrap_start = s
        self.wrap_dst = min(s + self.k, e - 1)  # b stream s, s+1, ... during the dissolve

    def _idle_table(self) -> list[int]:
        """What an idle (not random, nothing pending) sprite does when free at each node.

        It follows the footage and leaves each segment by one exit: the
        cheapest alive-landing transition whose ``src`` lies in the segment's
        last ``end_window`` frames, or if none does, the one with the latest
        ``src`` (cheapest among equals). Only transitions with ``src`` at or
        after the node count, so once chosen an exit stays chosen. It is
        launched as soon as the sprite is at ``src - k`` or later. A segment
        with no such transition ends in the wrap dissolve, launched ``k``
        frames before its end.
        """
        k, W = self.k, self.end_window
        idle = [CONTINUE] * self.n
        by_src: dict[int, list[int]] = {}
        for fid, f in enumerate(self.forks):
            if self.alive[f.land]:
                by_src.setdefault(f.src, []).append(fid)
        for s, e in self.segments:
            best, best_rank = -1, None
            for u in range(e - 1, s - 1, -1):
                for fid in by_src.get(u, ()):
                    f = self.forks[fid]
                    rank = (0, f.cost, -f.src, fid) if f.src >= e - W else (1, -f.src, f.cost, fid)
                    if best_rank is None or rank < best_rank:
                        best, best_rank = fid, rank
                if best < 0:
                    idle[u] = WRAP if u >= e - 1 - k else CONTINUE
                else:
                    idle[u] = best if u >= self.forks[best].lo else CONTINUE
        return idle

    def steady_plan(self, action: int) -> list[int]:
        """As ``plan[action]``, through no mirrored join: the way to the action that keeps the
        sprite's facing (what ``perform(..., facing=...)`` follows once turned). Made on first
        use and kept; UNREACHABLE where only a mirrored join leads to the action."""
        with self._lock:
            table = self._steady.get(action)
            if table is None:
                starts = np.array([s for s, _ in self.occurrences[action]], np.int64)
                table = self._plan_table(starts, np.asarray(self.fork_mirror, bool))[0]
                self._steady[action] = table
            return table

    def _plan_table(self, starts: np.ndarray, blocked: np.ndarray | None = None) -> tuple[list[int], np.ndarray]:
        """Fewest frames from each free node until an action's first frame is shown.

        ``D[u] = min(1 + E[u + 1], min over launchable f of V_f)`` where
        ``E[v] = 0`` if ``v`` is an occurrence start, else ``D[v]``; and
        ``V_f`` is ``j + 1`` if the morph's b stream first reaches a start at
        morph frame ``j``, else ``k + D[land_f]``. Solved by relaxing until
        nothing changes (each pass adds one more transition to the paths), with
        the per-segment chains done as reversed cumulative minima; a pass
        recomputes only the segments that a changed landing reaches.

        ``blocked`` (bool per fork), where given, marks forks the paths may not take.

        Returns
        -------
        plan : list of int
            Per node: ``CONTINUE``, a fork id to launch now, or ``UNREACHABLE``.
            Ties go to continuing, then the cheaper fork, then the lower id.
        dist : ndarray of float
            ``D``, with ``inf`` where unreachable.
        """
        n = self.n
        idx = np.arange(n, dtype=np.float64)
        is_start = np.zeros(n, bool)
        is_start[starts] = True
        within, off = self._within_morph(starts, blocked)
        D = self._relax(np.where(is_start, idx, np.inf), within, off)
        return self._choose(D, within, off, is_start)

    def _within_morph(self, starts: np.ndarray, blocked: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """Per fork: ``j + 1`` where its morph's b stream reaches one of ``starts`` at morph frame
        ``j`` (inf where it reaches none), and what a blocked fork adds to its value (inf; 0 for
        the others), already added to the first."""
        k = self.k
        F = len(self.forks)
        within = np.full(F, np.inf)
        if F and len(starts):
            st = np.sort(starts)
            p = np.searchsorted(st, self._f_b0, "left")
            ok = p < len(st)
            s = st[np.minimum(p, len(st) - 1)]
            ok &= s <= self._f_land
            # b_j = max(dst - k + j, bstart): b_0 is reached at j = 0, later frames at s - (dst - k)
            j = np.where(s == self._f_b0, 0, s - (self._f_dst - k))
            within[ok] = j[ok] + 1
        off = np.zeros(F) if blocked is None else np.where(blocked, np.inf, 0.0)  # added to a blocked V
        within += off
        return within, off

    def _relax(self, arrive: np.ndarray, within: np.ndarray, off: np.ndarray) -> np.ndarray:
        """``D`` of :meth:`_plan_table`, by relaxing until nothing changes (``arrive``: a start's
        own index, inf elsewhere)."""
        n, k = self.n, self.k
        idx = np.arange(n, dtype=np.float64)
        F = len(self.forks)
        has_within = np.isfinite(within)
        D = np.full(n, np.inf)
        # Each pass recomputes only the segments holding a node that launches a fork
        # whose landing changed in the pass before (a fork's launch nodes lie in its
        # source's segment), so a long chain of segments costs one segment a pass.
        n_seg = len(self.segments)
        cover_seg = self._seg_id[self._cover_node]
        order = np.argsort(cover_seg, kind="stable")
        c_node, c_fid = self._cover_node[order], self._cover_fid[order]
        c_rel = c_node - self._seg_start_arr[c_node]  # launch node's offset in its segment
        bounds = np.searchsorted(cover_seg[order], np.arange(n_seg + 1)).tolist()
        # Per node, the first occurrence start after it in its segment (inf: none), which
        # continuing alone reaches: fixed, so made once rather than each pass.
        nxt = np.full(n, np.inf)
        for s, e in self.segments:
            nxt[s : e - 1] = np.minimum.accumulate(arrive[s + 1 : e][::-1])[::-1]
        V = np.where(has_within, within, k + D[self._f_land] + off) if F else within
        # The forks by landing node (those whose V follows D), to find the ones a pass moved
        # without going over every fork where it moved few nodes: a pass costs about what it
        # recomputed, not the asset's size.
        follow = follow_land = None  # made on first use
        todo = range(n_seg)
        segments = self.segments
        for _ in range(F + 2):
            changed = []
            for si in todo:
                s, e = segments[si]
                a, b = bounds[si], bounds[si + 1]
                if b > a:
                    L = np.full(e - s, np.inf)
                    np.minimum.at(L, c_rel[a:b], V[c_fid[a:b]])
                    L += idx[s:e]
                    seg = np.minimum(np.minimum.accumulate(L[::-1])[::-1], nxt[s:e])
                else:
                    seg = nxt[s:e].copy()
                seg -= idx[s:e]
                diff = np.flatnonzero(seg != D[s:e])
                if len(diff):
                    changed.append(s + diff)
                    D[s:e] = seg
            if not changed or not F:
                break
            moved = np.concatenate(changed) if len(changed) > 1 else changed[0]
            if 8 * len(moved) > n + F:  # many moved: one mask over every fork is cheaper
                mask = np.zeros(n, bool)
                mask[moved] = True
                fa = np.flatnonzero(mask[self._f_land] & ~has_within)
            else:  # few: the forks landing on them, follow[lo[i] : lo[i] + cnt[i]] for each
                if follow is None:
                    follow = np.flatnonzero(~has_within)
                    follow = follow[np.argsort(self._f_land[follow], kind="stable")]
                    follow_land = self._f_land[follow]
                lo = np.searchsorted(follow_land, moved, "left")
                cnt = np.searchsorted(follow_land, moved, "right") - lo
                ends = np.cumsum(cnt)
                fa = follow[np.arange(int(ends[-1])) + np.repeat(lo - (ends - cnt), cnt)]
            if not len(fa):
                break
            V[fa] = k + D[self._f_land[fa]] + off[fa]
            hit = self._seg_id[self._f_src[fa]]
            if 8 * len(hit) > n_seg:
                dirty = np.zeros(n_seg, bool)
                dirty[hit] = True
                todo = np.flatnonzero(dirty).tolist()
            else:
                todo = np.unique(hit).tolist()
        return D

    def _choose(self, D: np.ndarray, within: np.ndarray, off: np.ndarray,
                is_start: np.ndarray) -> tuple[list[int], np.ndarray]:
        """Per node, continuing or the fork to launch on the shortest way (ties: continuing, the
        cheaper fork, the lower id), from ``D``; and ``D`` made read-only, inf outside the graph."""
        n, k = self.n, self.k
        F = len(self.forks)
        has_within = np.isfinite(within)
        V = np.where(has_within, within, k + D[self._f_land] + off) if F else within
        cont = np.full(n, np.inf)
        for s, e in self.segments:
            cont[s : e - 1] = 1 + np.where(is_start[s + 1 : e], 0.0, D[s + 1 : e])
        best_v = np.full(n, np.inf)
        best_f = np.full(n, -1, np.int64)
        if F:
            node, fid = self._cover_node, self._cover_fid
            order = np.lexsort((fid, self._f_cost[fid], V[fid], node))
            node_s, fid_s = node[order], fid[order]
            first = np.ones(len(node_s), bool)
            first[1:] = node_s[1:] != node_s[:-1]
            best_v[node_s[first]] = V[fid_s[first]]
            best_f[node_s[first]] = fid_s[first]
        plan = np.where(best_v < cont, best_f, CONTINUE)
        plan[~np.isfinite(np.minimum(best_v, cont))] = UNREACHABLE
        plan[self._seg_id < 0] = UNREACHABLE
        D[self._seg_id < 0] = np.inf
        D.flags.writeable = False
        return plan.tolist(), D

    # -- lookups --------------------------------------------------------------

    def step_lines(self, fork: int, a: int, b: int) -> np.ndarray:
        """The line pairs of the morph step showing frames ``a`` and ``b`` across fork ``fork``
        (:class:`~peopletex.runtime.step_lines.StepLines`: the join's lines taken in those two
        frames; its stored lines where the asset names none), kept in :attr:`step_cache`."""
        lines = self._steps.lines(self.forks[fork].transition, a, b)
        cache = self.step_cache
        if len(cache) >= MAX_STEP_LINES:
            cache.clear()
        cache[(fork, a, b)] = lines
        return lines

    def action_id(self, name) -> int:
        """Index of action ``name``.

        Raises
        ------
        UnknownActionError
            Not in the alphabet; the message lists the known actions.
        UnreachableActionError
            In the alphabet but with no occurrence inside the playable graph.
        """
        try:
            a = self.action_index[name]
        except (KeyError, TypeError):
            known = ", ".join(repr(x) for x in self.actions) or "none (this asset has no actions)"
            raise UnknownActionError(f"unknown action {describe(name)}; this asset knows {known}") from None
        if not self.occurrences[a]:
            ok = ", ".join(repr(x) for x, o in zip(self.actions, self.occurrences) if o) or "none"
            raise UnreachableActionError(
                f"action {name!r} has no occurrence inside the playable part of the footage "
                f"(graph segments {list(self.segments)}), so it cannot be performed; "
                f"the actions this asset can perform are {ok}"
            )
        return a

    def travel(self, name) -> tuple[float, float]:
        """How far the filmed person's feet travel during one occurrence of action ``name``:
        ``(dx, dy)`` in source pixels, the mean over its playable occurrences, as filmed
        (a sprite facing -1 travels ``-dx``). ``(0.0, 0.0)`` for an asset without root motion.

        Game code steering a character picks the action (and the facing) that carries it the
        right way: the walk-to demo (``peopletex.demos.game_loop --walk``) does.

        Raises
        ------
        UnknownActionError, UnreachableActionError
            As :meth:`action_id`.
        """
        a = self.action_id(name)
        if self.root_dx is None:
            return (0.0, 0.0)
        occ = self.occurrences[a]
        dx = sum(sum(self.root_dx[s + 1:e]) for s, e in occ) / len(occ)
        dy = sum(sum(self.root_dy[s + 1:e]) for s, e in occ) / len(occ)
        return (float(dx), float(dy))

    def random_tables(self, sigma: float) -> tuple[list, list]:
        """Video-texture choices for ``sigma`` (cached): ``(options, fallback)`` per node.

        ``options[u]`` is None, or ``(total, ((cumulative weight, choice), ...))``
        over 'continue' (weight :data:`WEIGHT_ONE`, only where the next frame is
        alive) and every alive-landing transition whose natural launch node
        ``lo`` is ``u`` (weight ``round(WEIGHT_ONE * exp(-cost / sigma))``).
        ``fallback[u]`` is what to do where ``options[u]`` is None: continue if
        the next frame is alive, else the idle choice (which never strands).
        """
        key = float(sigma)
        with self._lock:
            got = self._random_tables.get(key)
            if got is not None:
                return got
        n = self.n
        cont_ok = [False] * n
        for s, e in self.segments:
            for u in range(s, e - 1):
                cont_ok[u] = self.alive_list[u + 1]
        offers: dict[int, list[tuple[int, int]]] = {}
        for fid, f in enumerate(self.forks):
            if not self.alive[f.land]:
                continue
            x = -f.cost / key
            w = _WEIGHT_MAX if x > 40 else int(round(WEIGHT_ONE * math.exp(x)))
            w = min(w, _WEIGHT_MAX)
            if w > 0:
                offers.setdefault(f.lo, []).append((fid, w))
        options: list = [None] * n
        for u, lst in offers.items():
            items = ([(CONTINUE, WEIGHT_ONE)] if cont_ok[u] else []) + lst
            cum, out = 0, []
            for choice, w in items:
                cum += w
                out.append((cum, choice))
            options[u] = (cum, tuple(out))
        fallback = [CONTINUE if cont_ok[u] else self.idle[u] for u in range(n)]
        got = (options, fallback)
        with self._lock:
            self._random_tables.setdefault(key, got)
            return self._random_tables[key]


# -- the per-asset cache -------------------------------------------------------

_CACHE: "weakref.WeakKeyDictionary[object, dict]" = weakref.WeakKeyDictionary()
_CACHE_LOCK = threading.Lock()


def playback_graph(asset, morph_frames: int = MORPH_FRAMES, end_window: int | None = None) -> PlaybackGraph:
    """The shared :class:`PlaybackGraph` of ``asset`` for these settings (``end_window`` in
    frames; None: :data:`~peopletex.runtime.defaults.END_WINDOW` seconds of the asset's frames).

    Built on first use and kept as long as the asset lives (a weak-keyed
    cache), so a thousand sprites of one asset share one set of tables.
    """
    if end_window is None:
        end_window = end_window_frames(END_WINDOW, float(asset.fps))
    key = (int(morph_frames), max(1, int(end_window)))
    with _CACHE_LOCK:
        per = _CACHE.get(asset)
        if per is not None and key in per:
            return per[key]
    g = PlaybackGraph(asset, *key)
    with _CACHE_LOCK:
        per = _CACHE.setdefault(asset, {})
        return per.setdefault(key, g)
