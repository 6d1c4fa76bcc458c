"""Tiny hand-designed assets for the runtime tests, written with the real AssetWriter.

Frames are 1x1 (or ``size`` x ``size``) RGBA crops whose colour encodes the
frame number; the runtime never decodes them. Motifs, actions, transitions and
segments are given by hand, so every expected event log can be worked out on
paper.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from peopletex.asset_format import AssetWriter, load


def line_pair(src: int, dst: int) -> list[float]:
    """A line pair that names its transition, to check lines are passed on exactly."""
    return [float(src), 0.5, float(src), 1.5, float(dst), 0.25, float(dst), 2.25]


def write_asset(path, n: int, *, fps: float = 10.0, source_start: int = 0, motifs=(), actions=(),
                transitions=(), segments=None, size: int = 1, encoding: str = "png", root_motion=None) -> Path:
    """Write an ``n``-frame asset and return its path.

    Parameters
    ----------
    motifs
        ``[(id, [(start, end), ...]), ...]``; the motif length is taken from the first occurrence.
    actions
        ``[(name, motif id), ...]``.
    transitions
        ``[(src, dst, cost, kind), ...]`` or with a fifth item, the motif id
        (default -1). Each gets one :func:`line_pair` line.
    segments
        Graph segments ``[(start, end), ...]``; None: all frames.
    root_motion
        (n, 2) displacements per frame, or None for none stored.
    """
    path = Path(path)
    placement = np.zeros((n, 4), np.int32)
    with AssetWriter(path, encoding=encoding) as w:
        for i in range(n):
            rgba = np.zeros((size, size, 4), np.uint8)
            rgba[..., 0] = i % 256
            rgba[..., 1] = (i // 256) % 256
            rgba[..., 3] = 255
            w.add_frame(rgba)
            placement[i] = (10 + i % 7, 20, size, size)
        header = {
            "fps": fps,
            "source_size": [64, 48],
            "source_start": source_start,
            "placement": placement,
            "motifs": [{"id": mid, "length": occ[0][1] - occ[0][0] if occ else 1,
                        "occurrences": [list(o) for o in occ]} for mid, occ in motifs],
            "actions": [{"name": name, "motif": mid} for name, mid in actions],
            "transitions": [
                {"from": t[0], "to": t[1], "cost": float(t[2]), "kind": t[3],
                 "motif": t[4] if len(t) > 4 else -1, "lines": [line_pair(t[0], t[1])]}
                for t in transitions
            ],
            "graph": {"segments": [list(s) for s in (segments if segments is not None else [(0, n)])]},
            "bake": {"made_by": "tests/asset_builders.py"},
        }
        if root_motion is not None:
            header["root_motion"] = root_motion
        w.finish(header)
    return path


# The main test asset: 40 frames at 10 fps, source frames 100..139.
#
#   frames   0....5====10..12######18.......25====30..32######38.39
#   wave     [5, 10) and [25, 30)         (motif 0)
#   kick     [12, 18) and [32, 38)        (motif 1)
#   forks    7 -> 28 (1.0) and 27 -> 8 (1.5) inside wave
#            14 -> 35 (2.0) and 34 -> 15 (0.5) inside kick
#   exits    16 -> 26 (0.7): near the end of kick [12, 18) to just before the second wave
#            39 -> 3 (3.0): the footage's end back to before the first wave
TINY = dict(
    n=40,
    fps=10.0,
    source_start=100,
    motifs=[(0, [(5, 10), (25, 30)]), (1, [(12, 18), (32, 38)])],
    actions=[("wave", 0), ("kick", 1)],
    transitions=[
        (7, 28, 1.0, "fork", 0),
        (27, 8, 1.5, "fork", 0),
        (14, 35, 2.0, "fork", 1),
        (34, 15, 0.5, "fork", 1),
        (16, 26, 0.7, "exit"),
        (39, 3, 3.0, "exit"),
    ],
)


def tiny_asset(directory, **overrides):
    """Load the main test asset (see ``TINY``), written under ``directory``."""
    spec = dict(TINY, **overrides)
    name = "tiny" + "".join(f"_{k}" for k in sorted(overrides)) + ".ptex"
    return load(write_asset(Path(directory) / name, **spec))


def chained_asset(directory, segments: int, *, wrap: bool = False):
    """Load an asset of ``segments`` two-frame graph segments, each with a gap frame after it.

    Segment ``i`` is frames ``[3i, 3i + 2)``; the one way on from it is the exit
    ``3i + 1 -> 3(i + 1)`` into the next segment (and with ``wrap``, from the last
    segment back to the first). The one action, ``"a"``, is the last segment's two
    frames. Without ``wrap`` the chain ends nowhere, so no frame can play forever,
    and reaching the action from segment 0 takes every exit in turn.
    """
    n = 3 * segments
    last = 3 * (segments - 1)
    trans = [(3 * i + 1, 3 * (i + 1), 1.0, "exit") for i in range(segments - 1)]
    if wrap:
        trans.append((last + 1, 0, 1.0, "exit"))
    name = f"chain{segments}{'_wrap' if wrap else ''}.ptex"
    return load(write_asset(Path(directory) / name, n, fps=30.0, motifs=[(0, [(last, last + 2)])],
                            actions=[("a", 0)], transitions=trans,
                            segments=[(3 * i, 3 * i + 2) for i in range(segments)]))
