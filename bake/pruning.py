"""Pruning the motif graph (footage continuity plus every fork) to the frames playback can follow forever.

As motion graphs do (Kovar, Gleicher and Pighin 2002), only the largest
strongly connected part is kept: from any frame in it, playback can reach
every other frame in it and never gets stuck. Frames are grouped into
segments cut at every fork's source and destination, so the graph has a
node per segment, not per frame.

Beyond that part, the frames a kept join's morph shows before its
destination are kept too: a morph of ``k`` steps into ``dst`` shows frame b
``dst - k`` to ``dst - 1``, held at the start of ``dst``'s playable segment
(docs/runtime.md), so a frame the morph would show but pruning dropped
holds frame b still while frame a runs on. Such frames play on into
``dst``, so playback from them never gets stuck either.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .join_flow import MORPH_FRAMES


@dataclass
class PrunedGraph:
    """The playable part of the motif graph: its frames, the forks inside it, the actions it misses."""

    segments: list[tuple[int, int]]  # playable frame ranges, end exclusive, merged
    kept: list[int]  # indices of the forks inside the playable part
    unreachable: list[str]  # actions with an occurrence outside the playable part


def _strongly_connected(n: int, edges: list[list[int]]) -> list[int]:
    """Component label of each node (iterative Tarjan)."""
    index = [-1] * n
    low = [0] * n
    on = [False] * n
    comp = [-1] * n
    stack: list[int] = []
    counter = 0
    label = 0
    for root in range(n):
        if index[root] != -1:
            continue
        work = [(root, 0)]
        while work:
            v, k = work[-1]
            if k == 0:
                index[v] = low[v] = counter
                counter += 1
                stack.append(v)
                on[v] = True
            if k < len(edges[v]):
                work[-1] = (v, k + 1)
                w = edges[v][k]
                if index[w] == -1:
                    work.append((w, 0))
                elif on[w]:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                u = work[-1][0]
                low[u] = min(low[u], low[v])
            if low[v] == index[v]:
                while True:
                    w = stack.pop()
                    on[w] = False
                    comp[w] = label
                    if w == v:
                        break
                label += 1
    return comp


def prune(valid: np.ndarray, forks: list[tuple[int, int]], actions: dict[str, list[tuple[int, int]]],
          lead: int = MORPH_FRAMES) -> PrunedGraph:
    """The largest strongly connected part of continuity + forks, and the frames its joins' morphs show.

    Parameters
    ----------
    valid : ndarray (N,) bool
        Frames with a person; continuity runs i -> i + 1 between valid frames.
    forks : list of (src, dst)
    actions : mapping name -> occurrences
        Reported in ``unreachable`` when an occurrence is not wholly inside the strongly
        connected part.
    lead : int
        The morph's steps (the runtime's default ``morph_frames``): for every fork kept, the
        frames ``dst - lead`` to ``dst - 1`` of ``dst``'s stretch of valid frames are kept as well.
    """
    n = len(valid)
    cuts = {0, n}
    for s, d in forks:
        cuts.add(s + 1)
        cuts.add(d)
    for i in np.flatnonzero(~valid):
        cuts.add(int(i))
        cuts.add(int(i) + 1)
    bounds = sorted(c for c in cuts if 0 <= c <= n)
    segs = [(a, b) for a, b in zip(bounds[:-1], bounds[1:]) if b > a and valid[a]]
    start_of = {a: k for k, (a, b) in enumerate(segs)}
    end_of = {b - 1: k for k, (a, b) in enumerate(segs)}
    edges: list[list[int]] = [[] for _ in segs]
    for k, (_, b) in enumerate(segs):
        if b in start_of:
            edges[k].append(start_of[b])
    fork_edges = []
    for idx, (s, d) in enumerate(forks):
        if s in end_of and d in start_of:
            edges[end_of[s]].append(start_of[d])
            fork_edges.append((idx, end_of[s], start_of[d]))
    if not segs:
        return PrunedGraph([], [], sorted(actions))
    comp = _strongly_connected(len(segs), edges)
    size: dict[int, int] = {}
    for k, (a, b) in enumerate(segs):
        size[comp[k]] = size.get(comp[k], 0) + (b - a)
    # A single segment with no edge back to itself is not a cycle.
    cyclic = {c for c in size if sum(1 for k in range(len(segs)) if comp[k] == c) > 1}
    cyclic |= {comp[k] for k in range(len(segs)) if k in edges[k]}
    if not cyclic:
        return PrunedGraph([], [], sorted(actions))
    best = max(cyclic, key=lambda c: (size[c], -c))
    keep = [comp[k] == best for k in range(len(segs))]
    playable = np.zeros(n, bool)
    for k, (a, b) in enumerate(segs):
        if keep[k]:
            playable[a:b] = True
    kept = [idx for idx, u, v in fork_edges if keep[u] and keep[v]]
    unreachable = sorted(name for name, occ in actions.items()
                         if not any(playable[s:e].all() for s, e in occ))
    # the frames the kept joins' morphs show before their destinations, within the stretch
    gap = np.flatnonzero(~np.asarray(valid, bool))
    for idx in kept:
        d = forks[idx][1]
        before = gap[np.searchsorted(gap, d) - 1] + 1 if len(gap) and gap[0] < d else 0
        playable[max(int(before), d - lead):d] = True
    edges_at = np.flatnonzero(np.diff(np.concatenate([[0], playable.astype(np.int8), [0]])))
    merged = [(int(a), int(b)) for a, b in zip(edges_at[::2], edges_at[1::2])]
    return PrunedGraph(merged, kept, unreachable)
