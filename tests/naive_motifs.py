"""Slow, obvious versions of the motif search, to hold the fast ones to.

Everything here follows the definitions of the paper's section 2.2 one pair
at a time with Python loops; only small series are fed to it.
"""

from __future__ import annotations

import numpy as np


def windows(series: np.ndarray, m: int) -> np.ndarray:
    series = series[:, None] if series.ndim == 1 else series
    return np.array([series[i : i + m].T.reshape(-1) for i in range(len(series) - m + 1)], dtype=np.float64)


def distance_matrix(series: np.ndarray, m: int) -> np.ndarray:
    w = windows(series, m)
    L = len(w)
    d = np.zeros((L, L))
    for i in range(L):
        for j in range(L):
            d[i, j] = np.sqrt(((w[i] - w[j]) ** 2).sum())
    return d


def count_matches(d_row: np.ndarray, i: int, m: int, R: float, eligible: np.ndarray) -> int:
    """Itself plus the most non-overlapping matches within R that do not overlap it."""
    count, last = 1, -(10**9)
    for j in range(len(d_row)):
        if abs(j - i) >= m and eligible[j] and d_row[j] < R and j >= last + m:
            count += 1
            last = j
    return count


def counts_and_nearest(series, valid_windows, m, R):
    d = distance_matrix(series, m)
    L = len(d)
    counts = np.zeros(L, int)
    nearest = np.full(L, np.inf)
    for i in range(L):
        if not valid_windows[i]:
            continue
        counts[i] = count_matches(d[i], i, m, R, valid_windows)
        others = [d[i, j] for j in range(L) if abs(j - i) >= m and valid_windows[j]]
        nearest[i] = min(others) if others else np.inf
    return counts, nearest, d


def top_motifs(series, m, R, K, shared_fraction):
    """Motif i: the eligible window with the most matches (ties: nearer neighbour, then earlier),
    more than 2R from every earlier motif; its occurrences (itself and its closest
    non-overlapping matches) and the windows overlapping them leave the running."""
    L = len(series) - m + 1
    valid = np.ones(L, bool)
    counts, nearest, d = counts_and_nearest(series, valid, m, R)
    eligible = valid.copy()
    dropped = np.zeros(L, bool)
    motifs = []
    keep_out = m - int(shared_fraction * m)
    while len(motifs) < K:
        best = None
        for i in range(L):
            if not eligible[i] or dropped[i]:
                continue
            c = count_matches(d[i], i, m, R, eligible)
            if c < 2:
                continue
            key = (-c, nearest[i], i)
            if best is None or key < best[0]:
                best = (key, i)
        if best is None:
            break
        i = best[1]
        if any(d[i, c] <= 2 * R for c, _ in motifs):
            dropped[i] = True
            continue
        cand = sorted((d[i, j], j) for j in range(L)
                      if eligible[j] and abs(j - i) >= m and d[i, j] < R)
        taken = [i]
        for _, j in cand:
            if all(abs(j - t) >= m for t in taken):
                taken.append(j)
        taken.sort()
        motifs.append((i, taken))
        for s in taken:
            for j in range(max(0, s - keep_out + 1), min(L, s + keep_out)):
                eligible[j] = False
    return motifs
