"""Transitions (paper section 3.1) and their morph feature lines (section 3.2).

Forks inside a motif: for each ordered pair of occurrences (alpha, beta) of
one motif, the silhouette-to-silhouette comparison matrix xi of their frames
is built, and the consecutive pair with the smallest summed error,
``xi[f, g] + xi[f + 1, g + 1]``, is the fork: playing alpha's frame f, the
next frame shown is beta's g + 1 (so that beta's motion from g to g + 1
continues alpha's from f to f + 1, as in video textures). Beyond the paper,
the sum also holds the pairs the join's morph blends before it,
``xi[f - d, g - d]`` for ``d`` up to :data:`MORPH_LEAD` (:func:`morph_lead`),
as video textures' filter over a few frames preserves dynamics: a pair alike
at the join whose morph would blend unlike frames on the way costs more.

Exit forks: so that playback can move on after an action, the frames around
the end of each occurrence (and the end of each stretch of footage) are
compared the same way with the frames around the start of every occurrence
of every motif; the best consecutive pair is a fork of kind ``exit``, and
from each place the cheapest :data:`EXITS_PER_MOTIF` into each motif are
kept. A motif with many occurrences (the rest pose) has forks between at
most :data:`MAX_FORK_OCCURRENCES` of them.

Morph lines: for a fork f -> g, each bounding-box edge (left, right, top,
bottom) that moves less than the threshold over f - 5 .. f + 5 and over
g - 5 .. g + 5 is fixed; its line in frame f and its line in frame g make a
Beier-Neely line pair. Beyond the paper, where the skeleton was baked, each
bone (upper and lower arms and legs, shoulders, hips, the sides of the
torso) seen in both frames adds its pair: limbs that correspond are then
moved onto each other instead of being cross-dissolved apart (ghosting).

The skeleton also joins the cost (beyond the paper): a pair of frames whose
limbs are far apart costs more, and a fork whose best pair still has limbs
more than :data:`POSE_JOIN_MAX` torso lengths apart (one joint is enough:
a raised arm against a lowered one) is not made.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..asset_format import Transition
from ..asset_format.values import TransitionKind
from .pose import BONES, normalised_joints, pose_distance, torso_length
from .join_flow import MORPH_FRAMES
from .join_gate import mirror_stances, overlap_matrix, stance_masks
from .silhouette import GRID, comparison_matrix

LINE_WINDOW = 5  # frames either side over which an edge must stay fixed
EDGES = ("left", "right", "top", "bottom")
BONE_VISIBLE = 0.5  # a bone is a morph line where both its ends are at least this visible in both frames
BONE_MIN_LENGTH = 0.25  # ... and where it is at least this many torso lengths long in both (a short line's
                        # direction is noise: the shoulders or hips of a person seen side on)
POSE_SCALE = 0.25  # a pair of frames whose joints lie this many torso lengths apart costs twice as much
POSE_JOIN_MAX = 0.5  # no fork joins frames where a joint lies more than this many torso lengths apart
# Forks inside a motif join every ordered pair of its occurrences: a rest pose held 130 times in a
# 5-minute clip would make 17,000 of them. The occurrences nearest the motif's centre (for the rest
# pose, which has no centre, the longest) are joined, at most this many; exits and mirrored joins
# go into their starts only, so no stage compares every place with every start of a long clip.
MAX_FORK_OCCURRENCES = 24
# Exit forks from one place to the starts of one motif: the cheapest this many are kept.
EXITS_PER_MOTIF = 3
# Mirrored joins from one place into one motif's mirrored starts: the cheapest this many.
MIRRORS_PER_MOTIF = 1

FORK, EXIT, MIRROR = TransitionKind.FORK, TransitionKind.EXIT, TransitionKind.MIRROR


class Join(NamedTuple):
    """A join found between two frames, before its morph lines: the fields of the
    :class:`~peopletex.asset_format.Transition` it becomes (:func:`build_transitions` adds the lines)."""

    src: int
    dst: int
    cost: float
    motif: int
    kind: TransitionKind


class Candidate(NamedTuple):
    """An exit or mirrored join before pruning, with the occurrence start it goes into
    (``into``), which says which motifs it reaches (:func:`prune_exits`)."""

    join: Join
    into: int


def best_consecutive_pair(xi: np.ndarray, ok: np.ndarray | None = None,
                          lead: np.ndarray | None = None) -> tuple[int, int, float]:
    """(f, g, cost) minimizing xi[f, g] + xi[f + 1, g + 1] (plus ``lead[f, g]``, the morph's
    earlier steps of :func:`morph_lead`, where given) where ``ok[f, g]`` allows it."""
    e = xi[:-1, :-1] + xi[1:, 1:]
    if lead is not None:
        e = e + lead[:-1, :-1]
    if ok is not None:
        e = np.where(ok, e, np.inf)
    k = int(np.argmin(e))
    f, g = divmod(k, e.shape[1])
    return f, g, float(e[f, g])


MORPH_LEAD = MORPH_FRAMES - 1
"""The morph's steps before the join's own pair: a morph of ``k`` steps (the runtime's default
``morph_frames``) across ``f -> g + 1`` blends ``(f - d, g - d)`` for ``d`` from ``k - 1`` down to 0."""


def morph_lead(xi: np.ndarray, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """Per pair of frames ``(f, g)``, the summed error of the pairs the morph's earlier steps
    blend, ``xi[f - d, g - d]`` for ``d`` from 1 to :data:`MORPH_LEAD`, where both frames are
    among the compared ones and have a person; elsewhere the step counts as ``xi[f, g]`` (the
    pair a morph holds where a stream cannot go back), and 0 where that is not finite either."""
    out = np.zeros(xi.shape, np.float64)
    own = np.where(np.isfinite(xi), xi, 0.0)
    rows, cols = np.asarray(rows), np.asarray(cols)
    for d in range(1, MORPH_LEAD + 1):
        tap = np.array(own)
        if d < len(rows) and d < len(cols):
            r_ok = rows[d:] - rows[:-d] == d
            c_ok = cols[d:] - cols[:-d] == d
            back = xi[:-d, :-d]
            use = r_ok[:, None] & c_ok[None, :] & np.isfinite(back)
            tap[d:, d:] = np.where(use, back, own[d:, d:])
        out += tap
    return out.astype(xi.dtype)


def travel_heading(centroid_x: np.ndarray, height: float, window: int = 5,
                   min_speed: float = 0.005) -> np.ndarray:
    """Per frame: -1 travelling left, +1 right, 0 about in place.

    The centroid's movement over ``window`` frames either side, against
    ``min_speed`` person heights a frame. A walk to the left and one to the
    right have much the same bounding box and can be one motif, yet a fork
    between them would turn the person round in one frame.
    """
    cx = np.asarray(centroid_x, np.float64)
    n = len(cx)
    idx = np.arange(n)
    ok = np.isfinite(cx)
    if not ok.any():
        return np.zeros(n, np.int8)
    cx = np.interp(idx, idx[ok], cx[ok])
    ahead = cx[np.minimum(idx + window, n - 1)]
    behind = cx[np.maximum(idx - window, 0)]
    span = np.minimum(idx + window, n - 1) - np.maximum(idx - window, 0)
    speed = (ahead - behind) / np.maximum(span, 1)
    out = np.where(np.abs(speed) > min_speed * height, np.sign(speed), 0).astype(np.int8)
    out[~ok] = 0
    return out


def turns_round(heading, src: int, dst: int, mirror: bool = False) -> bool:
    """True when a fork from ``src`` to ``dst`` (into its mirror image with ``mirror``) would
    reverse the direction of travel."""
    return heading is not None and int(heading[src]) * int(heading[dst]) * (-1 if mirror else 1) < 0


class _Comparisons:
    """One comparison matrix between two sets of frame ranges, sliced per pair.

    Every fork compares a small range of frames with another; computing the
    union of all ranges on each side once (one matrix product) and slicing it
    per pair keeps the work in BLAS instead of thousands of tiny products.
    Frames without a person get an infinite error, so no pair that involves
    one can be chosen. With ``mirror_cols`` the column frames are compared as
    their mirror images (the mirrored joins), mirrored here and only they.
    """

    def __init__(self, sil, valid, rows: list[tuple[int, int]], cols: list[tuple[int, int]], joints=None,
                 mirror_cols: bool = False, gate: tuple[np.ndarray, float] | None = None,
                 stepped: tuple[tuple[int, int], ...] = ()):
        self.rows = self._union([(max(0, a - MORPH_LEAD), b) for a, b in rows], len(valid))
        self.cols = self._union([(max(0, a - MORPH_LEAD), b) for a, b in cols], len(valid))
        self.row_at = {f: k for k, f in enumerate(self.rows)}
        self.col_at = {f: k for k, f in enumerate(self.cols)}
        self.pd = None
        if len(self.rows) and len(self.cols):
            b = sil[self.cols]
            self.xi = comparison_matrix(sil[self.rows], mirror_silhouettes(b) if mirror_cols else b)
            self.xi[~valid[self.rows], :] = np.inf
            self.xi[:, ~valid[self.cols]] = np.inf
            self.lead = morph_lead(self.xi, self.rows, self.cols)
            if gate is not None:  # pairs a viewer would see as unlike poses are never joined
                masks, least = gate
                mb = masks[self.cols]
                iou = overlap_matrix(masks[self.rows], mirror_stances(mb) if mirror_cols else mb)
                self.xi[iou < least] = np.inf
                self._gate_steps(iou, least, stepped)
            if joints is not None:
                self.xi, self.pd = with_pose(self.xi, joints, self.rows, self.cols)
        else:
            self.xi = np.zeros((0, 0), np.float32)
            self.lead = self.xi
        self.size = self.xi.size

    def _gate_steps(self, iou: np.ndarray, least: float, stepped) -> None:
        """Joins into the ranges of ``stepped`` (those at a stretch's first frames,
        :func:`join_places`) hold every step of their morph to the gate: the pair ``(f, g)`` is
        refused where any ``(f - d, g - d)``, ``d`` from 0 to :data:`MORPH_LEAD`, overlaps less
        than ``least`` (a frame without a person overlaps nothing)."""
        for b0, b1 in stepped:
            for g in range(b0, b1):
                if g not in self.col_at:
                    continue
                refuse = iou[:, self.col_at[g]] < least
                for d in range(1, MORPH_LEAD + 1):
                    if d < len(self.rows) and g - d in self.col_at:
                        back = iou[:-d, self.col_at[g - d]] < least
                        refuse[d:] |= back & (self.rows[d:] - self.rows[:-d] == d)
                self.xi[refuse, self.col_at[g]] = np.inf

    @staticmethod
    def _union(ranges, n):
        marks = np.zeros(n + 1, np.int32)
        for a, b in ranges:
            if b > a:
                marks[a] += 1
                marks[b] -= 1
        return np.flatnonzero(np.cumsum(marks)[:n] > 0)

    def pair_table(self, a_ranges, b_ranges) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """:func:`best_consecutive_pair` of the block of every range of ``a_ranges`` against every
        range of ``b_ranges``, as arrays ``(f, g, cost, ok)`` of shape (A, B) (``ok`` false where a
        range has fewer than two frames; ``f``, ``g`` and ``cost`` mean nothing there): the same
        pairs, ties broken alike, found for one range of rows against all the column ranges at
        once instead of one small block at a time.

        The consecutive pairs' sums ``xi[f, g] + xi[f + 1, g + 1]`` are formed for the rows of one
        range against every column; each column range's block of them (padded on the right with
        infinity to the longest) is then one row of a matrix whose argmin, row-major as
        ``np.argmin`` of the block, gives its pair.
        """
        starts = [self.col_at[b0] if b1 - b0 >= 2 else -1 for b0, b1 in b_ranges]
        widths = [b1 - b0 - 1 for b0, b1 in b_ranges]
        width = max([w for w, c in zip(widths, starts) if c >= 0], default=0)
        cols = self.xi.shape[1]
        # Each column range's pair columns, or the padding column (index cols - 1 of the sums plus one).
        idx = np.full((len(b_ranges), max(width, 1)), cols - 1, np.int64)
        for j, (c0, wj) in enumerate(zip(starts, widths)):
            if c0 >= 0:
                idx[j, :wj] = np.arange(c0, c0 + wj)
        usable = np.array([c >= 0 for c in starts], bool)
        shape = (len(a_ranges), len(b_ranges))
        f, g = np.zeros(shape, np.int64), np.zeros(shape, np.int64)
        cost = np.full(shape, np.inf, self.xi.dtype)
        ok = np.zeros(shape, bool)
        for i, (a0, a1) in enumerate(a_ranges):
            if a1 - a0 < 2 or not usable.any():
                continue
            r0 = self.row_at[a0]
            rows = self.xi[r0 : r0 + (a1 - a0)]
            sums = np.empty((len(rows) - 1, cols), self.xi.dtype)
            sums[:, :-1] = rows[:-1, :-1] + rows[1:, 1:] + self.lead[r0 : r0 + (a1 - a0) - 1, :-1]
            sums[:, -1] = np.inf  # the padding column
            blocks = sums[:, idx].transpose(1, 0, 2).reshape(len(b_ranges), -1)  # (B, rows - 1, width)
            k = np.argmin(blocks, axis=1)
            cost[i] = blocks[np.arange(len(b_ranges)), k]
            f[i], g[i] = np.divmod(k, idx.shape[1])
            ok[i] = usable
        return f, g, cost, ok

    def fork(self, a_range, b_range, motif: int, kind: TransitionKind, heading=None) -> Join | None:
        """The best consecutive pair between two ranges as a :class:`Join`, or None.

        With ``heading`` (per frame: -1, 0 or +1, see :func:`travel_heading`),
        a pair whose frames travel in opposite directions is refused. (The exits and mirrored
        joins apply the same rules to a whole :meth:`pair_table` at once.)
        """
        (a0, a1), (b0, b1) = a_range, b_range
        if a1 - a0 < 2 or b1 - b0 < 2:
            return None
        r0, c0 = self.row_at[a0], self.col_at[b0]
        f, g, cost = best_consecutive_pair(self.xi[r0 : r0 + (a1 - a0), c0 : c0 + (b1 - b0)],
                                           lead=self.lead[r0 : r0 + (a1 - a0), c0 : c0 + (b1 - b0)])
        if not np.isfinite(cost) or turns_round(heading, a0 + f, b0 + g + 1, kind is MIRROR):
            return None
        if self.pd is not None and limbs_apart(self.pd[r0 : r0 + (a1 - a0), c0 : c0 + (b1 - b0)], f, g):
            return None
        return Join(a0 + f, b0 + g + 1, cost, motif, kind)


def with_pose(xi: np.ndarray, joints, rows, cols) -> tuple[np.ndarray, np.ndarray]:
    """The comparison matrix with the pose distance folded in, and that distance.

    ``joints`` is :func:`~.pose.normalised_joints`'s (positions, visibilities)
    for every frame. Where both frames have a pose, ``xi`` is scaled by
    ``1 + d / POSE_SCALE`` (d: the mean joint distance in torso lengths);
    elsewhere it is left as it is. The second array is the largest gap of a
    joint seen in both frames (NaN without a pose), for :func:`limbs_apart`.
    """
    j, v = joints
    mean, gap = pose_distance(j[rows], v[rows], j[cols], v[cols])
    scaled = xi * (1.0 + np.nan_to_num(mean, nan=0.0) / POSE_SCALE)
    return scaled.astype(xi.dtype), gap


def limbs_apart(pd: np.ndarray, f: int, g: int) -> bool:
    """Whether the consecutive pair (f, g), (f + 1, g + 1) has a joint more than POSE_JOIN_MAX apart."""
    d = np.array([pd[f, g], pd[f + 1, g + 1]])
    d = d[np.isfinite(d)]
    return bool(len(d)) and float(d.mean()) > POSE_JOIN_MAX


def mirror_silhouettes(sil: np.ndarray, grid: tuple[int, int] = GRID) -> np.ndarray:
    """Each normalized silhouette mirrored left to right about its centroid (the grid's centre)."""
    w, h = grid
    return np.ascontiguousarray(sil.reshape(len(sil), h, w)[:, :, ::-1].reshape(len(sil), -1))


def fork_occurrences(mo) -> list[tuple[int, int]]:
    """The occurrences of motif ``mo`` that forks join (at most :data:`MAX_FORK_OCCURRENCES`), in order."""
    occ = list(mo.occurrences)
    if len(occ) <= MAX_FORK_OCCURRENCES:
        return occ
    dist = mo.distances if len(mo.distances) == len(occ) else [0.0] * len(occ)
    order = sorted(range(len(occ)), key=lambda i: (dist[i], -(occ[i][1] - occ[i][0]), occ[i][0]))
    return sorted(occ[i] for i in order[:MAX_FORK_OCCURRENCES])


def join_starts(motifs) -> list[int]:
    """The starts exits and mirrored joins go into: those of the occurrences forks join
    (:func:`fork_occurrences`), so the joins from one place are bounded by the number of
    motifs, not by the length of the footage."""
    return sorted({s for mo in motifs for s, _ in fork_occurrences(mo)})


def prune_exits(exits: list[Candidate], start_motifs: dict[int, list[int]],
                keep_n: int = EXITS_PER_MOTIF) -> list[Join]:
    """The cheapest ``keep_n`` exits from each source frame into each motif's starts."""
    groups: dict[tuple[int, int], list[Join]] = {}
    for c in exits:
        for m in start_motifs[c.into]:
            groups.setdefault((c.join.src, m), []).append(c.join)
    keep = set()
    for lst in groups.values():
        keep.update(sorted(lst, key=lambda j: (j.cost, j.dst))[:keep_n])
    return sorted(keep, key=lambda j: (j.src, j.dst))


def motifs_by_start(motifs) -> dict[int, list[int]]:
    """The ids of the motifs with an occurrence starting at each frame where one starts."""
    out: dict[int, list[int]] = {}
    for mo in motifs:
        for s, _ in mo.occurrences:
            out.setdefault(s, []).append(mo.id)
    return out


def find_forks(sil: np.ndarray, valid: np.ndarray, motifs, ends: list[int],
               exit_window: int, tally: list[int] | None = None,
               heading: np.ndarray | None = None, joints=None, mirror: bool = False,
               gate: tuple[np.ndarray, float] | None = None) -> list[Join]:
    """Every join of the footage (without lines yet): forks, exits and mirrored joins.

    Parameters
    ----------
    sil : ndarray (N, D)
        Normalized silhouettes (zeros where no person).
    valid : ndarray (N,) bool
        Frames with a person.
    motifs : list of FoundMotif
    ends : list of int
        Frames where a stretch of footage ends (exclusive): the clip's end
        and the start of each gap without a person.
    exit_window : int
        Frames either side of an occurrence's end and start searched for exit forks.
    tally : list of one int, optional
        Incremented by the number of frame-to-frame comparisons made.
    heading : ndarray (N,) of -1, 0, +1, optional
        Direction of travel per frame; no fork reverses it.
    joints : (ndarray (N, J, 2), ndarray (N, J)), optional
        :func:`~.pose.normalised_joints`: the pose distance joins the cost
        (:func:`with_pose`) and a fork whose limbs lie apart is not made.
    mirror : bool
        Also make mirrored joins (kind ``mirror``): from the same places as
        the exits into the mirror image of every occurrence's start.
    gate : (ndarray (N, M), float), optional
        :func:`~.join_gate.stance_masks` and the least overlap a pair of frames must have to be
        joined (:mod:`.join_gate`); no pair of a fork, exit or mirrored join overlaps less.
    """
    n = len(valid)
    forks = []
    computed = 0
    for mo in motifs:
        occ = [(max(0, a), min(n, b)) for a, b in fork_occurrences(mo)]
        cmp = _Comparisons(sil, valid, occ, occ, joints, gate=gate)
        computed += cmp.size
        for p, a in enumerate(occ):
            for q, b in enumerate(occ):
                if p != q:
                    fk = cmp.fork(a, b, mo.id, FORK, heading)
                    if fk:
                        forks.append(fk)
    places = join_places(valid, motifs, ends, exit_window)
    cmp = _Comparisons(sil, valid, places.a_ranges, places.b_ranges, joints, gate=gate, stepped=places.stepped)
    computed += cmp.size
    forks += _place_joins(cmp, EXIT, places, heading)
    if mirror:
        mcmp = _Comparisons(sil, valid, places.a_ranges, places.b_ranges, mirror_cols=True, gate=gate,
                            stepped=places.stepped)
        computed += mcmp.size
        forks += _place_joins(mcmp, MIRROR, places, heading)
    if tally is not None:
        tally[0] += computed
    return _cheapest_per_pair(forks)


def _cheapest_per_pair(forks: list[Join]) -> list[Join]:
    """One join per (src, dst, mirrored or not), the cheapest; none that only continues the footage."""
    best: dict[tuple[int, int, bool], Join] = {}
    for fk in forks:
        mirrored = fk.kind is MIRROR
        key = (fk.src, fk.dst, mirrored)
        if fk.src + 1 == fk.dst and not mirrored:
            continue
        if key not in best or fk.cost < best[key].cost:
            best[key] = fk
    return sorted(best.values(), key=lambda j: (j.src, j.dst, j.kind))


FIRST_FRAMES = -1
"""The group (in place of a motif id) of the joins into a stretch's first frames (:func:`join_places`)."""


class Places(NamedTuple):
    """Where exits and mirrored joins leave from and go into (:func:`join_places`)."""

    leave: list[int]  # per place left, its frame: an occurrence's end or a stretch's end
    a_ranges: list[tuple[int, int]]  # per place left, the frames searched before it
    starts: list[int]  # per place joined into, its frame: an occurrence's start or a stretch's first frame
    b_ranges: list[tuple[int, int]]  # per place joined into, the frames searched around it
    window: int  # the exit window
    start_motifs: dict[int, list[int]]  # per place joined into, the motifs it leads into (FIRST_FRAMES: none)
    stepped: tuple[tuple[int, int], ...] = ()  # the ranges at a stretch's first frames: every morph step gated


def stretch_starts(valid: np.ndarray) -> list[int]:
    """The first frame of every stretch of footage with a person."""
    v = np.asarray(valid, bool)
    return [int(i) for i in np.flatnonzero(v & ~np.concatenate([[False], v[:-1]]))]


def join_places(valid: np.ndarray, motifs, ends: list[int], exit_window: int) -> Places:
    """The places exits and mirrored joins leave from and go into.

    Left: every occurrence's end and every stretch's end (``ends``), searched over the
    ``2 w`` frames before it (``w`` the exit window); and each stretch's end once more over its
    last two frames alone. Playback that reaches a stretch's end can only take a join, so
    every frame after the source of the last join from there is a dead end and lost to the
    playable graph: the window's best pair may lie anywhere in it, the last frames' pair loses
    none.

    Joined into: every start of the occurrences forks join (:func:`join_starts`), searched
    over the ``w`` frames before it and its first frame; and the first frame ``s`` of every
    stretch (:func:`stretch_starts`) that is none of those: the frames before a stretch's first
    join destination are otherwise reached by nothing.

    No join lands within :data:`MORPH_FRAMES` frames of its stretch's first frame ``s``: a
    range joined into starts at ``s + MORPH_LEAD`` at the earliest (two frames from there where
    that leaves it fewer), and the first frames' own place is ``s + MORPH_LEAD`` and the frame
    after. A morph into ``dst`` shows frame b from ``dst - MORPH_FRAMES``, so its b stream runs
    through the stretch's own first frames (the pruning keeps them playable:
    :func:`~.pruning.prune`'s ``lead``) instead of being held at the first frame it could land
    on while frame a runs on. Those ranges (``stepped``) are where playback enters a stretch, with
    no choice of frame b, so every step of their joins' morphs is held to the gate
    (:meth:`_Comparisons._gate_steps`), not only the join's own pair.
    """
    n = len(valid)
    w = exit_window
    leave = sorted({e for mo in motifs for _, e in mo.occurrences} | set(ends))
    a_ranges = [(max(0, e - 2 * w), min(n, e)) for e in leave]
    for e in sorted(set(ends)):
        leave.append(e)
        a_ranges.append((max(0, e - 2), min(n, e)))
    v = np.asarray(valid, bool)
    firsts = stretch_starts(v)
    first_of = np.maximum.accumulate(np.where(v & ~np.concatenate([[False], v[:-1]]), np.arange(n), 0)) \
        if n else np.zeros(0, np.int64)  # per valid frame, its stretch's first frame
    starts = join_starts(motifs)
    joined = set(starts)
    b_ranges, stepped = [], []
    for s in starts:
        lo, hi = max(0, s - w), min(n, s + 2)
        if 0 <= s < n and v[s] and lo < first_of[s] + MORPH_LEAD:
            lo = min(n, int(first_of[s]) + MORPH_LEAD)
            hi = min(n, max(hi, lo + 2))
            stepped.append((lo, hi))
        b_ranges.append((lo, hi))
    start_motifs = motifs_by_start(motifs)
    for s in firsts:
        if s not in joined:
            starts.append(s)
            b_ranges.append((min(n, s + MORPH_LEAD), min(n, s + MORPH_LEAD + 2)))
            start_motifs.setdefault(s, [FIRST_FRAMES])
            stepped.append(b_ranges[-1])
    return Places(leave, a_ranges, starts, b_ranges, w, start_motifs, tuple(stepped))


def _place_joins(c: _Comparisons, kind: TransitionKind, places: Places, heading) -> list[Join]:
    """From every place playback leaves into every start, pruned: exits, or mirrored joins.

    Every pair's :meth:`_Comparisons.fork` at once, as arrays (the tests'
    ``find_forks_reference`` makes them one pair at a time)."""
    leave, starts, rows, cols, w = places.leave, places.starts, places.a_ranges, places.b_ranges, places.window
    f, g, cost, ok = c.pair_table(rows, cols)
    keep = ok & np.isfinite(cost)
    into = np.array(starts, np.int64)
    if kind is EXIT:  # already continuous (a mirrored join may still turn round there)
        e = np.array(leave, np.int64)[:, None]
        keep &= ~((into - w <= e) & (e <= into + w))
    i, j = np.nonzero(keep)  # in row-major order, as the pairs were once visited
    src = np.array([r[0] for r in rows], np.int64)[i] + f[i, j]
    dst = np.array([q[0] for q in cols], np.int64)[j] + g[i, j] + 1
    if kind is EXIT:
        stay = src + 1 != dst
    else:
        stay = np.ones(len(i), bool)
    if heading is not None:
        h = heading.astype(np.int64)
        stay &= ~(h[src] * h[dst] * (-1 if kind is MIRROR else 1) < 0)  # turns_round
    if c.pd is not None:
        for k in np.flatnonzero(stay):
            r0, c0 = c.row_at[rows[i[k]][0]], c.col_at[cols[j[k]][0]]
            if limbs_apart(c.pd[r0:, c0:], int(f[i[k], j[k]]), int(g[i[k], j[k]])):
                stay[k] = False
    i, j, src, dst = i[stay], j[stay], src[stay], dst[stay]
    found = [Candidate(Join(a, b, co, -1, kind), s) for a, b, co, s in
             zip(src.tolist(), dst.tolist(), cost[i, j].tolist(), into[j].tolist())]
    return prune_exits(found, places.start_motifs, MIRRORS_PER_MOTIF if kind is MIRROR else EXITS_PER_MOTIF)


def edge_positions(features: dict[str, np.ndarray]) -> np.ndarray:
    """(N, 4) positions of the left, right, top and bottom bbox edges, source pixels."""
    x, y = features["bbox_x"], features["bbox_y"]
    w, h = features["bbox_w"], features["bbox_h"]
    return np.stack([x, x + w, y, y + h], axis=1).astype(np.float64)


def fixed_edge_table(edges: np.ndarray, threshold: float, window: int = LINE_WINDOW) -> np.ndarray:
    """Which of each frame's four edges (:func:`edge_positions`) move less than ``threshold``
    pixels over frame +- window, (N, 4) bool: each edge's highest and lowest place over the
    window (frames with a non-finite edge left out, none where all are) from sliding windows."""
    n = len(edges)
    if n == 0:
        return np.zeros((0, 4), bool)
    ok = np.isfinite(edges).all(axis=1)[:, None]
    pad = np.full((window, 4), np.nan)

    def windows(fill):
        v = np.concatenate([pad, np.where(ok, edges, fill), pad])
        v[np.isnan(v)] = fill
        return np.lib.stride_tricks.sliding_window_view(v, 2 * window + 1, axis=0)  # (N, 4, 2w + 1)

    top, bottom = windows(-np.inf).max(axis=2), windows(np.inf).min(axis=2)
    seen = np.isfinite(top).all(axis=1)  # some frame of the window has all four edges
    return seen[:, None] & ((top - bottom) < threshold)


_MIRROR_EDGE = {"left": "right", "right": "left", "top": "top", "bottom": "bottom"}


_PARTNER = [EDGES.index(_MIRROR_EDGE[name]) for name in EDGES]  # each edge's partner in the mirror image


def fork_lines(features: dict[str, np.ndarray], forks: list[Join], fixed: np.ndarray,
               feet: np.ndarray, with_ids: bool = False) -> list:
    """The box-edge line pairs of every join of ``forks`` (:class:`Join` records, or tuples of
    their fields in order), worked out for all of them at once: for a fork or an exit, the
    edges fixed around both frames (section 3.2); for a mirrored join, frame a's fixed edges
    against the partner edges of frame b's mirror image about ``feet[dst]``, as
    ``MorphView.mirror_b`` draws it (the feet taken as the asset stores them, float32). The
    plain one-join-at-a-time versions are ``tests/reference_transitions.py``'s
    ``morph_lines`` and ``mirror_morph_lines``, which these equal bit for bit (the same
    float64 sums, then float32).

    With ``with_ids``, each fork's ``(lines, line_ids)``: the line ids (int32, one a line) are
    the edges' places in :data:`EDGES`, as the asset names them (``LINE_EDGES``; for a mirrored
    join, frame a's edge, whose partner in b's mirror image is line b)."""
    if not forks:
        return []
    forks = [Join._make(fk) for fk in forks]
    src = np.array([fk.src for fk in forks], np.int64)
    dst = np.array([fk.dst for fk in forks], np.int64)
    mirrored = np.array([fk.kind == MIRROR for fk in forks])
    x, y = (np.asarray(features[k], np.float64) for k in ("bbox_x", "bbox_y"))
    right, bottom = x + np.asarray(features["bbox_w"], np.float64), y + np.asarray(features["bbox_h"], np.float64)
    # (N, 4 edges, x0 y0 x1 y1), as the reference's edge_line gives them
    table = np.stack([np.stack([x, y, x, bottom], 1), np.stack([right, y, right, bottom], 1),
                      np.stack([x, y, right, y], 1), np.stack([x, bottom, right, bottom], 1)], 1)
    a, b = table[src], table[dst]
    keep = fixed[src] & fixed[dst]
    if mirrored.any():
        m = np.flatnonzero(mirrored)
        part = table[dst[m]][:, _PARTNER]  # b's partner edges, mirrored about its feet
        twice = 2 * np.asarray(feet, np.float32).astype(np.float64)[dst[m]][:, None]  # as the asset stores them
        flipped = np.stack([twice - part[..., 0], part[..., 1], twice - part[..., 2], part[..., 3]], -1)
        flipped[:, 2:] = flipped[:, 2:][..., [2, 3, 0, 1]]  # top and bottom run the other way
        b[m] = flipped
        keep[m] = fixed[src[m]] & fixed[dst[m]][:, _PARTNER]
    rows = np.concatenate([a, b], axis=2).astype(np.float32)  # (F, 4, 8)
    if with_ids:
        return [(rows[i][keep[i]], np.flatnonzero(keep[i]).astype(np.int32)) for i in range(len(forks))]
    return [rows[i][keep[i]] for i in range(len(forks))]


def bone_lines(landmarks: np.ndarray, src: int, dst: int, with_ids: bool = False):
    """Beier-Neely line pairs along the bones seen in both frames of a fork, (L, 8) float32.

    ``landmarks`` is the asset's (N, 33, 3) pose (x, y, visibility; NaN where
    none). A bone counts where both its landmarks are at least
    :data:`BONE_VISIBLE` visible in frame ``src`` and in frame ``dst``, and it
    is at least :data:`BONE_MIN_LENGTH` torso lengths long in both.

    With ``with_ids``, ``(lines, line_ids)``: each line's id ``LINE_BONE + i`` for bone
    ``BONES[i]`` (int32), as the asset names it.
    """
    from ..asset_format import LINE_BONE

    a, b = landmarks[src], landmarks[dst]
    if not (np.isfinite(a).all() and np.isfinite(b).all()):
        none = np.zeros((0, 8), np.float32)
        return (none, np.zeros(0, np.int32)) if with_ids else none

    def long_enough(p, i, j, t):
        return float(np.linalg.norm(p[i, :2] - p[j, :2])) >= BONE_MIN_LENGTH * t

    ta, tb = float(torso_length(a[:, :2])), float(torso_length(b[:, :2]))
    seen = [k for k, (i, j) in enumerate(BONES)
            if min(a[i, 2], a[j, 2], b[i, 2], b[j, 2]) >= BONE_VISIBLE
            and long_enough(a, i, j, ta) and long_enough(b, i, j, tb)]
    rows = [(*a[i, :2], *a[j, :2], *b[i, :2], *b[j, :2]) for i, j in (BONES[k] for k in seen)]
    lines = np.asarray(rows, np.float32).reshape(-1, 8)
    return (lines, np.array([LINE_BONE + k for k in seen], np.int32)) if with_ids else lines


def build_transitions(sil, valid, features, motifs, ends, exit_window, line_threshold,
                      tally: list[int] | None = None, landmarks: np.ndarray | None = None,
                      fps: float = 30.0, feet_x: np.ndarray | None = None,
                      feet_y: np.ndarray | None = None, join_overlap: float = 0.0) -> list[Transition]:
    """All forks with their morph lines, as the asset's transitions.

    Each is a :class:`~peopletex.asset_format.Transition`: ``src`` the last
    frame shown before the join, ``dst`` the first after it, ``cost`` the
    summed error of the consecutive pair and of the pairs its morph blends before it
    (mean squared grey differences, :func:`best_consecutive_pair` with :func:`morph_lead`;
    the pose distance folded into the pair's where a skeleton was baked), ``motif`` -1 for a
    join between different motifs, ``kind`` its :class:`~peopletex.asset_format.values.TransitionKind`,
    ``lines`` the (L, 8) float32 morph line pairs.

    With ``landmarks`` (the (N, 33, 3) skeleton), the pose distance joins the
    cost, forks whose limbs lie apart are not made, and the bones seen in both
    frames of a fork join the box edges as morph lines.

    With ``join_overlap`` above 0, no join is made between frames whose people, placed at their
    feet points (``feet_x``, ``feet_y``; the box's bottom centre where not given), overlap less
    than that (:mod:`.join_gate`).
    """
    out = []
    height = float(np.nanmedian(features["bbox_h"]))
    heading = travel_heading(features["centroid_x"], height)
    fixed = fixed_edge_table(edge_positions(features), line_threshold)
    joints = normalised_joints(landmarks, fps) if landmarks is not None else None
    feet = features["centroid_x"] if feet_x is None else feet_x
    gate = None
    if join_overlap > 0:
        fx = np.asarray(features["bbox_x"], np.float64) + 0.5 * np.asarray(features["bbox_w"], np.float64) \
            if feet_x is None else np.asarray(feet_x, np.float64)
        fy = np.asarray(features["bbox_y"], np.float64) + np.asarray(features["bbox_h"], np.float64) \
            if feet_y is None else np.asarray(feet_y, np.float64)
        gate = (stance_masks(sil, valid, features, fx, fy, height), float(join_overlap))
    forks = find_forks(sil, valid, motifs, ends, exit_window, tally, heading, joints, mirror=True, gate=gate)
    for j, (lines, ids) in zip(forks, fork_lines(features, forks, fixed, feet, True)):
        # a mirrored join's lines are box edges only: the skeleton's sides would need swapping too
        if j.kind is not MIRROR and landmarks is not None:
            bones, bone_ids = bone_lines(landmarks, j.src, j.dst, with_ids=True)
            lines, ids = np.concatenate([lines, bones]), np.concatenate([ids, bone_ids])
        # the ids name each line, so that the runtime can take it in the other frames of the morph
        out.append(Transition(j.src, j.dst, j.cost, j.motif, j.kind, lines, ids))
    return out
