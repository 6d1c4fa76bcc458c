"""Slow, obvious versions of the playback graph's vectorized tables, to hold the fast ones to.

Each builds the per-frame moves one by one from the definitions in
docs/runtime.md and solves them with a plain loop; only small assets are fed
to it.
"""

from __future__ import annotations

import heapq
import math

import numpy as np

from peopletex.runtime.graph import PlaybackGraph


def reference_distances(graph: PlaybackGraph, action: int) -> list[float]:
    """Plain Dijkstra over every per-frame move: the reference for ``graph.dist``.

    Builds the moves one by one (continue; launch each fork from each node of
    its launch range) and runs Dijkstra backwards from a virtual "action
    started" node. Slow and obvious on purpose.
    """
    n, k = graph.n, graph.k
    starts = {s for s, _ in graph.occurrences[action]}
    SINK = n
    rev: list[list[tuple[int, int]]] = [[] for _ in range(n + 1)]  # rev[v] = [(u, cost u->v)]
    for s, e in graph.segments:
        for u in range(s, e - 1):
            rev[SINK if u + 1 in starts else u + 1].append((u, 1))
    for f in graph.forks:
        bs = [max(f.dst - k + j, f.bstart) for j in range(k)]
        hit = next((j for j, b in enumerate(bs) if b in starts and (j == 0 or b != bs[j - 1])), None)
        for u in range(f.lo, f.src + 1):
            if hit is not None:
                rev[SINK].append((u, hit + 1))
            else:
                rev[f.land].append((u, k))
    dist = [math.inf] * (n + 1)
    dist[SINK] = 0
    heap = [(0, SINK)]
    while heap:
        d, v = heapq.heappop(heap)
        if d > dist[v]:
            continue
        for u, c in rev[v]:
            if d + c < dist[u]:
                dist[u] = d + c
                heapq.heappush(heap, (d + c, u))
    return dist[:n]


def reference_alive(graph: PlaybackGraph) -> list[bool]:
    """Plain fixpoint: drop nodes with no live successor until none drops; reference for ``graph.alive``."""
    n = graph.n
    succ: list[set[int]] = [set() for _ in range(n)]
    for s, e in graph.segments:
        for u in range(s, e - 1):
            succ[u].add(u + 1)
    for f in graph.forks:
        for u in range(f.lo, f.src + 1):
            succ[u].add(f.land)
    alive = list(graph.in_graph)
    changed = True
    while changed:
        changed = False
        for u in range(n):
            if alive[u] and not any(alive[v] for v in succ[u]):
                alive[u] = False
                changed = True
    return alive


def reference_alive_passes(graph: PlaybackGraph) -> np.ndarray:
    """The pass-by-pass liveness fixpoint the playback graph once used: the reference for ``graph.alive``
    bit for bit (a bool array).

    Each pass marks the nodes launching a fork that lands alive, spreads the marks back to the
    start of each segment (a reversed cumulative or), and keeps the alive nodes so marked, until a
    pass changes nothing. A chain of ``m`` segments that ends nowhere takes ``m + 1`` passes over
    every segment; only small assets are fed to it.
    """
    n = graph.n
    forks = graph.forks
    cover_fid = [fid for fid, f in enumerate(forks) for _ in range(f.lo, f.src + 1)]
    cover_node = [u for f in forks for u in range(f.lo, f.src + 1)]
    cover_fid = np.array(cover_fid, np.int64)
    cover_node = np.array(cover_node, np.int64)
    land = np.array([f.land for f in forks], np.int64)
    alive = np.asarray(graph.in_graph, bool).copy()
    while True:
        launch_ok = np.zeros(n, bool)
        if len(forks):
            fa = alive[land]
            launch_ok[cover_node[fa[cover_fid]]] = True
        new = np.empty_like(launch_ok)
        for s, e in graph.segments:
            new[s:e] = np.logical_or.accumulate(launch_ok[s:e][::-1])[::-1]
        new &= alive
        if np.array_equal(new, alive):
            return alive
        alive = new
