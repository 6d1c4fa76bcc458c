"""Plain versions of the transition search, to hold the batched ones to.

The silhouette comparison one pair of frames at a time, the forks with one
small comparison matrix per pair of frame ranges instead of one matrix sliced
for every pair, and the morph lines of one join at a time (box edges, and
those of a mirrored join) that the baker's ``fork_lines`` makes for all joins
at once; only small inputs are fed to them.
"""

from __future__ import annotations

import numpy as np

from peopletex.bake.join_gate import stance_shape
from peopletex.bake.silhouette import comparison_matrix
from reference_join_gate import overlap_reference
from peopletex.bake.transitions import (
    _MIRROR_EDGE,
    EDGES,
    EXIT,
    EXITS_PER_MOTIF,
    FIRST_FRAMES,
    FORK,
    LINE_WINDOW,
    MIRROR,
    MORPH_LEAD,
    MIRRORS_PER_MOTIF,
    Candidate,
    Join,
    best_consecutive_pair,
    edge_positions,
    fixed_edge_table,
    fork_occurrences,
    join_starts,
    limbs_apart,
    mirror_silhouettes,
    motifs_by_start,
    prune_exits,
    turns_round,
    with_pose,
)


def comparison_matrix_reference(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """:func:`~peopletex.bake.silhouette.comparison_matrix`, one pair of frames at a time."""
    out = np.empty((len(a), len(b)), np.float64)
    for f in range(len(a)):
        for g in range(len(b)):
            diff = a[f].astype(np.float64) - b[g].astype(np.float64)
            out[f, g] = (diff * diff).sum() / a.shape[1]
    return out


def comparison_matrix_levels_reference(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """:func:`~peopletex.bake.silhouette.comparison_matrix` as it is defined: each value rounded to
    a whole number of LEVELS, the squared differences summed per pair in 64-bit integers."""
    from peopletex.bake.silhouette import LEVELS

    qa = np.rint(np.clip(a.astype(np.float64), 0, 1) * LEVELS).astype(np.int64)
    qb = np.rint(np.clip(b.astype(np.float64), 0, 1) * LEVELS).astype(np.int64)
    out = np.empty((len(a), len(b)), np.float64)
    for f in range(len(a)):
        diff = qa[f][None, :] - qb
        out[f] = (diff * diff).sum(axis=1) * (1.0 / (a.shape[1] * float(LEVELS) * float(LEVELS)))
    return out.astype(np.float32)


def find_forks_reference(sil, valid, motifs, ends, exit_window, heading=None, joints=None,
                         mirror: bool = False, gate=None) -> list[Join]:
    """The forks of :func:`~peopletex.bake.transitions.find_forks`, one small comparison matrix per
    pair of ranges (and with ``gate``, each pair of frames' overlap one pair at a time)."""
    n = len(valid)

    msil = mirror_silhouettes(sil) if mirror else None

    def pair(a_range, b_range, motif, kind, stepped=False):
        ia = np.arange(*a_range)
        ib = np.arange(*b_range)
        if len(ia) < 2 or len(ib) < 2:
            return None
        cols_sil = msil if kind is MIRROR else sil
        # the errors from MORPH_LEAD frames before each range on (none before frame 0), infinite
        # where a frame has no person
        ra, rb = max(0, a_range[0] - MORPH_LEAD), max(0, b_range[0] - MORPH_LEAD)
        wide = comparison_matrix(sil[ra : a_range[1]], cols_sil[rb : b_range[1]])
        wide[~valid[ra : a_range[1]], :] = np.inf
        wide[:, ~valid[rb : b_range[1]]] = np.inf
        xi = wide[a_range[0] - ra :, b_range[0] - rb :].copy()
        # the morph's earlier steps, (fa - d, fb - d), each counted as the pair itself where it
        # has no frames to go back to
        lead = np.zeros(xi.shape)
        for r, fa in enumerate(ia):
            for c, fb in enumerate(ib):
                own = float(xi[r, c]) if np.isfinite(xi[r, c]) else 0.0
                for d in range(1, MORPH_LEAD + 1):
                    back = wide[fa - d - ra, fb - d - rb] if fa - d >= 0 and fb - d >= 0 else np.inf
                    lead[r, c] += back if np.isfinite(back) else own
        if gate is not None:
            masks, least = gate
            mw, mh = stance_shape()
            for r, fa in enumerate(ia):
                for c, fb in enumerate(ib):
                    mb = masks[fb].reshape(mh, mw)
                    if overlap_reference(masks[fa].reshape(mh, mw) > 0,
                                         (mb[:, ::-1] if kind is MIRROR else mb) > 0) < least:
                        xi[r, c] = np.inf
            if stepped:  # at a stretch's first frames: every step of the morph, (fa - d, fb - d)
                for r, fa in enumerate(ia):
                    for c, fb in enumerate(ib):
                        for d in range(MORPH_LEAD + 1):
                            if fa - d < 0 or fb - d < 0:
                                continue
                            mb = masks[fb - d].reshape(mh, mw)
                            if overlap_reference(masks[fa - d].reshape(mh, mw) > 0,
                                                 (mb[:, ::-1] if kind is MIRROR else mb) > 0) < least:
                                xi[r, c] = np.inf
        pd = None
        if joints is not None:
            xi, pd = with_pose(xi, joints, ia, ib)
        f, g, cost = best_consecutive_pair(xi.astype(np.float64), lead=lead)
        if not np.isfinite(cost):
            return None
        if pd is not None and limbs_apart(pd, f, g):
            return None
        if turns_round(heading, int(ia[f]), int(ib[g + 1]), kind is MIRROR):
            return None
        return Join(int(ia[f]), int(ib[g + 1]), cost, motif, kind)

    forks = []
    for mo in motifs:
        occ = fork_occurrences(mo)
        for p, a in enumerate(occ):
            for q, b in enumerate(occ):
                if p != q and (fk := pair(a, b, mo.id, FORK)):
                    forks.append(fk)
    w = exit_window
    # left: each occurrence's and stretch's end over the 2w frames before it, and each stretch's
    # end over its last two frames; joined into: each start over the w frames before it and its
    # first, and each stretch's first frame s (where no start is) over s + MORPH_LEAD and the
    # frame after; no range joined into starts before its stretch's first frame + MORPH_LEAD (two
    # frames from there where that leaves fewer), and those that would are gated at every step
    leave = [(e, (max(0, e - 2 * w), min(n, e)))
             for e in sorted({e for mo in motifs for _, e in mo.occurrences} | set(ends))]
    leave += [(e, (max(0, e - 2), min(n, e))) for e in sorted(set(ends))]
    into = []
    for s in join_starts(motifs):
        first = s
        while first > 0 and valid[first - 1]:
            first -= 1
        lo, hi = max(0, s - w), min(n, s + 2)
        if valid[s] and lo < first + MORPH_LEAD:
            into.append((s, (min(n, first + MORPH_LEAD), min(n, max(hi, first + MORPH_LEAD + 2))), True))
        else:
            into.append((s, (lo, hi), False))
    start_motifs = motifs_by_start(motifs)
    firsts = [i for i in range(n) if valid[i] and (i == 0 or not valid[i - 1])]
    for s in firsts:
        if s not in join_starts(motifs):
            into.append((s, (min(n, s + MORPH_LEAD), min(n, s + MORPH_LEAD + 2)), True))
            start_motifs.setdefault(s, [FIRST_FRAMES])

    def joins(kind) -> list[Join]:
        found = []
        for e, a_range in leave:
            for s, b_range, stepped in into:
                if kind is EXIT and s - w <= e <= s + w:
                    continue
                fk = pair(a_range, b_range, -1, kind, stepped and gate is not None)
                if fk and (kind is MIRROR or fk.src + 1 != fk.dst):
                    found.append(Candidate(fk, s))
        return prune_exits(found, start_motifs, MIRRORS_PER_MOTIF if kind is MIRROR else EXITS_PER_MOTIF)

    forks += joins(EXIT)
    if mirror:
        forks += joins(MIRROR)
    best = {}
    for fk in forks:
        key = (fk.src, fk.dst, fk.kind is MIRROR)
        if (fk.src + 1 != fk.dst or fk.kind is MIRROR) and (key not in best or fk.cost < best[key].cost):
            best[key] = fk
    return sorted(best.values(), key=lambda j: (j.src, j.dst, j.kind))


def prune_reference(valid, forks, actions, lead: int) -> tuple[list[tuple[int, int]], list[int], list[str]]:
    """:func:`~peopletex.bake.pruning.prune` frame by frame: ``(segments, kept, unreachable)``.

    Each valid frame is a node, with an edge to the next valid frame and one per fork. The
    largest set of frames that all reach each other (a single frame only with an edge to
    itself) is kept, with the forks between its frames; then, for every kept fork, the frames of
    its destination's stretch from ``dst - lead`` to ``dst - 1``. ``unreachable``: the actions
    with no occurrence wholly inside the set before those frames."""
    n = len(valid)
    nxt = [[] for _ in range(n)]
    for i in range(n - 1):
        if valid[i] and valid[i + 1]:
            nxt[i].append(i + 1)
    for s, d in forks:
        if valid[s] and valid[d]:
            nxt[s].append(d)

    def reach(i):
        seen, todo = {i}, [i]
        while todo:
            for j in nxt[todo.pop()]:
                if j not in seen:
                    seen.add(j)
                    todo.append(j)
        return seen

    r = {i: reach(i) for i in range(n) if valid[i]}
    best: set[int] = set()
    for i in r:
        part = {j for j in r[i] if i in r[j]}
        if (len(part) > 1 or i in nxt[i]) and len(part) > len(best):
            best = part
    kept = [k for k, (s, d) in enumerate(forks) if s in best and d in best]
    unreachable = sorted(name for name, occ in actions.items()
                         if not any(all(f in best for f in range(s, e)) for s, e in occ))
    frames = set(best)
    for k in kept:
        d = forks[k][1]
        for f in range(d - 1, d - lead - 1, -1):
            if f < 0 or not valid[f]:
                break
            frames.add(f)
    segments = []
    for f in sorted(frames):
        if segments and segments[-1][1] == f:
            segments[-1] = (segments[-1][0], f + 1)
        else:
            segments.append((f, f + 1))
    return segments, kept, unreachable


def fixed_edges_reference(edges: np.ndarray, frame: int, threshold: float, window: int = LINE_WINDOW) -> np.ndarray:
    """Which of the four edges move less than ``threshold`` pixels over frame +- window, one frame:
    the window sliced, frames with a non-finite edge left out (:func:`fixed_edge_table`'s rule)."""
    lo, hi = max(0, frame - window), min(len(edges), frame + window + 1)
    part = edges[lo:hi]
    part = part[np.isfinite(part).all(axis=1)]
    if len(part) == 0:
        return np.zeros(4, bool)
    return (part.max(axis=0) - part.min(axis=0)) < threshold


def edge_line(features: dict[str, np.ndarray], frame: int, edge: str) -> tuple[float, float, float, float]:
    """The line (x0, y0, x1, y1) of one bbox edge of a frame, in source pixels."""
    x = float(features["bbox_x"][frame])
    y = float(features["bbox_y"][frame])
    w = float(features["bbox_w"][frame])
    h = float(features["bbox_h"][frame])
    return {
        "left": (x, y, x, y + h),
        "right": (x + w, y, x + w, y + h),
        "top": (x, y, x + w, y),
        "bottom": (x, y + h, x + w, y + h),
    }[edge]


def morph_lines(features: dict[str, np.ndarray], src: int, dst: int, threshold: float,
                fixed: np.ndarray | None = None) -> np.ndarray:
    """Beier-Neely line pairs of a fork: the bbox edges fixed around both frames (section 3.2).

    ``fixed`` is :func:`fixed_edge_table` of ``features`` at ``threshold``, passed in when many
    forks of one footage are done at once.
    """
    if fixed is None:
        fixed = fixed_edge_table(edge_positions(features), threshold)
    rows = [edge_line(features, src, name) + edge_line(features, dst, name)
            for name, keep in zip(EDGES, fixed[src] & fixed[dst]) if keep]
    return np.asarray(rows, np.float32).reshape(-1, 8)


def mirror_morph_lines(features: dict[str, np.ndarray], src: int, dst: int, threshold: float,
                       feet_x: float, fixed: np.ndarray | None = None) -> np.ndarray:
    """Line pairs of a mirrored join: frame a's fixed box edges against those of frame b's mirror image.

    Mirrored about b's feet (``x -> 2 feet_x - x``), b's right edge becomes its
    left and the horizontal edges run the other way; each b line is given in
    that mirror image, as ``MorphView.mirror_b`` draws it. ``fixed`` as in :func:`morph_lines`.
    The feet are taken as the asset stores them (float32), which is where the runtime mirrors b.
    """
    if fixed is None:
        fixed = fixed_edge_table(edge_positions(features), threshold)
    feet_x = float(np.float32(feet_x))
    fixed_a, fixed_b = fixed[src], fixed[dst]
    rows = []
    for k, name in enumerate(EDGES):
        partner = _MIRROR_EDGE[name]
        if not (fixed_a[k] and fixed_b[EDGES.index(partner)]):
            continue
        x0, y0, x1, y1 = edge_line(features, dst, partner)
        m = (2 * feet_x - x0, y0, 2 * feet_x - x1, y1)
        if name in ("top", "bottom"):
            m = (m[2], m[3], m[0], m[1])
        rows.append(edge_line(features, src, name) + m)
    return np.asarray(rows, np.float32).reshape(-1, 8)
