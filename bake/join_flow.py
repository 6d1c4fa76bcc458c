"""Dense correspondences for the morph steps: an optical flow between the two frames of each step.

A morph across the join ``src -> dst`` shows ``k`` steps, each blending a frame ``a`` into a
frame ``b`` (docs/runtime.md, "Frames, nodes and morphs"): launched from node ``u`` (any free
node from ``max(src - k, start of src's segment)`` to ``src``), step ``j`` shows
``a = min(u + 1 + j, src)`` and ``b = max(dst - k + j, start of dst's segment)``. Line pairs
(the box's edges, the skeleton's bones) tell the morph where a few edges go; everything between
them is cross-faded, and where the two frames differ that shows as a double image. This module
bakes, for every pair a step can show, where every point goes: OpenCV's DIS optical flow both
ways between the two frames placed with their feet at one point, kept as a coarse grid.

The flow is found on a canvas: the two crops' union box (relative to the feet, frame b mirrored
about its feet in a mirrored join) grown by :data:`FLOW_MARGIN` pixels, shrunk so that its
longer side is at most :data:`FLOW_SIDE` pixels, each frame drawn there as grey levels (half its
alpha, half its premultiplied luminance: the silhouette and the detail inside it). The flow is
averaged into :data:`FLOW_GRID` x :data:`FLOW_GRID` cells over that box and stored in source
pixels (:class:`peopletex.asset_format.MorphFlows`). docs/joins.md gives the table these
settings were chosen by; ``tests/reference_flow_morph.py`` draws a step with the flow.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Iterable
from concurrent.futures import ThreadPoolExecutor
from typing import NamedTuple

import cv2
import numpy as np

from ..asset_format import MorphFlows, Transition, encode_flow_grids

MORPH_FRAMES = 4
"""Steps of a morph the flows are baked for: the runtime's default ``morph_frames``
(``runtime/defaults.py``; a test holds them equal). A sprite with another morph length draws
the steps whose pairs have no flow with their lines."""
FLOW_GRID = 16
"""Rows and columns of every flow grid."""
FLOW_SIDE = 128
"""The flow canvas's longer side, pixels (a frame larger than that is shrunk onto it)."""
FLOW_MARGIN = 4
"""Source pixels of canvas around the two crops."""
FLOW_PRESET = cv2.DISOPTICAL_FLOW_PRESET_MEDIUM
"""The DIS optical flow's preset."""


class PlacedFrame(NamedTuple):
    """One asset frame as the flow needs it: its crop and where it sits."""

    rgba: np.ndarray  # uint8 (h, w, 4), straight alpha; or, from :func:`grey_frame`, float32 (h, w) grey
    x: int  # the crop's top-left corner in source pixels
    y: int
    feet_x: float  # the feet point in source pixels
    feet_y: float


def step_pairs(transitions: Iterable[Transition], segments: Iterable[tuple[int, int]],
               k: int = MORPH_FRAMES) -> list[tuple[int, int, int]]:
    """Every ``(a, b, mirror_b)`` the ``k`` steps of a morph can show across the transitions that
    lie in the playable segments, each once, sorted: launched from any node ``u`` from the first
    it can be launched from, ``lo = max(src - k, start of src's segment)``, to ``src`` (the
    runtime's plans launch at ``lo`` where they can; a sprite that reaches the join's window
    later launches there and holds frame a at ``src``), step ``j`` shows ``a = min(u + 1 + j,
    src)`` and ``b = max(dst - k + j, start of dst's segment)``. A pair of a frame with itself
    (not mirrored) has nothing to warp and is left out."""
    starts = {}
    for s, e in segments:
        for f in range(s, e):
            starts[f] = s
    pairs = set()
    for t in transitions:
        if t.src not in starts or t.dst not in starts:
            continue
        mirror = int(t.kind == "mirror")
        lo, b_floor = max(t.src - k, starts[t.src]), starts[t.dst]
        for u in range(lo, t.src + 1):
            for j in range(k):
                a, b = min(u + 1 + j, t.src), max(t.dst - k + j, b_floor)
                if a != b or mirror:
                    pairs.add((a, b, mirror))
    return sorted(pairs)


def _extent(f: PlacedFrame, mirrored: bool) -> tuple[float, float, float, float]:
    """The crop's box relative to the feet (of its mirror image about the feet where ``mirrored``)."""
    h, w = f.rgba.shape[:2]
    x0, x1 = f.x - f.feet_x, f.x + w - f.feet_x
    if mirrored:
        x0, x1 = -x1, -x0
    return x0, f.y - f.feet_y, x1, f.y + h - f.feet_y


def grey_frame(f: PlacedFrame) -> PlacedFrame:
    """``f`` with its crop as the flow sees it: float32 grey levels in 0..1, half its alpha, half
    its premultiplied luminance (done once a frame, however many pairs it is in)."""
    if f.rgba.ndim == 2:
        return f
    rgba = f.rgba
    # a/2 + a (r + g + b) / 6, with a and the colours in 0..1: a (765 + r + g + b) / 390150 in
    # 8-bit values, worked out in integers and divided once
    s = rgba[..., 0].astype(np.int32) + rgba[..., 1] + rgba[..., 2] + 765
    grey = (s * rgba[..., 3]).astype(np.float32) * np.float32(1.0 / 390150.0)
    return f._replace(rgba=grey)


def _canvas(f: PlacedFrame, mirrored: bool, box, s: float, size: tuple[int, int]) -> np.ndarray:
    """Frame ``f`` (from :func:`grey_frame`) drawn on the canvas (``size`` = (w, h), scale ``s``
    canvas pixels a source pixel, top-left at ``box``'s corner) as 8-bit grey."""
    grey = f.rgba
    x0, y0 = box[0], box[1]
    # canvas pixel (u, v) has its centre at feet-relative (x0 + (u + 0.5) / s, y0 + (v + 0.5) / s);
    # crop pixel (i, j) has its centre at source (x + i + 0.5, y + j + 0.5); a mirrored frame's
    # feet-relative x is its mirror image's: source x = feet_x - x
    cy = y0 + 0.5 / s + f.feet_y - f.y - 0.5
    if mirrored:
        m = np.array([[-1 / s, 0, f.feet_x - (x0 + 0.5 / s) - f.x - 0.5], [0, 1 / s, cy]])
    else:
        m = np.array([[1 / s, 0, x0 + 0.5 / s + f.feet_x - f.x - 0.5], [0, 1 / s, cy]])
    img = cv2.warpAffine(grey, m, size, flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                         borderMode=cv2.BORDER_CONSTANT)
    return (np.clip(img, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)


def pair_flow(fa: PlacedFrame, fb: PlacedFrame, mirror_b: bool, dis=None,
              grid: int = FLOW_GRID, side: int = FLOW_SIDE) -> tuple[np.ndarray, np.ndarray]:
    """The flow of one pair: its box ``(x0, y0, x1, y1)`` (float32, feet-relative) and its grids,
    float32 (2, grid, grid, 2): a -> b, then b -> a, in source pixels (see
    :class:`peopletex.asset_format.MorphFlows`)."""
    if dis is None:
        dis = cv2.DISOpticalFlow_create(FLOW_PRESET)
    ea, eb = _extent(fa, False), _extent(fb, mirror_b)
    x0, y0 = min(ea[0], eb[0]) - FLOW_MARGIN, min(ea[1], eb[1]) - FLOW_MARGIN
    x1, y1 = max(ea[2], eb[2]) + FLOW_MARGIN, max(ea[3], eb[3]) + FLOW_MARGIN
    s = min(1.0, side / max(x1 - x0, y1 - y0))
    w, h = max(8, int(math.ceil((x1 - x0) * s))), max(8, int(math.ceil((y1 - y0) * s)))
    box = (x0, y0, x0 + w / s, y0 + h / s)  # exactly the canvas, so its cells are the grid's
    ga, gb = _canvas(grey_frame(fa), False, box, s, (w, h)), _canvas(grey_frame(fb), mirror_b, box, s, (w, h))
    grids = np.empty((2, grid, grid, 2), np.float32)
    for d, (i0, i1) in enumerate(((ga, gb), (gb, ga))):
        f = dis.calc(i0, i1, None)
        grids[d] = cv2.resize(f, (grid, grid), interpolation=cv2.INTER_AREA) / s
    return np.asarray(box, np.float32), grids


CHUNK_PAIRS = 256
"""Pairs whose frames are decoded together (bounds the crops held at once)."""


def morph_flows(pairs: list[tuple[int, int, int]], frame: Callable[[int], PlacedFrame],
                progress: Callable[[int], None] | None = None, workers: int = 1) -> MorphFlows | None:
    """The flows of ``pairs`` (from :func:`step_pairs`), the frames read through ``frame``; None
    where there are no pairs. ``workers`` threads find the flows (OpenCV's calls release the
    interpreter's lock); each pair's flow is the same whichever thread finds it. The grids are
    held as the file stores them: 8-bit codes with a scale a grid (``MorphFlows.codes``)."""
    if not pairs:
        return None
    boxes = np.empty((len(pairs), 4), np.float32)
    grids = np.empty((len(pairs), 2, FLOW_GRID, FLOW_GRID, 2), np.float32)
    local = threading.local()

    def one(n: int, placed: dict) -> None:
        dis = getattr(local, "dis", None)
        if dis is None:
            dis = local.dis = cv2.DISOpticalFlow_create(FLOW_PRESET)
        a, b, m = pairs[n]
        boxes[n], g = pair_flow(placed[a], placed[b], bool(m), dis)
        grids[n] = g

    pool = ThreadPoolExecutor(max_workers=workers) if workers > 1 else None
    try:
        for lo in range(0, len(pairs), CHUNK_PAIRS):
            todo = range(lo, min(lo + CHUNK_PAIRS, len(pairs)))
            placed = {f: grey_frame(frame(f)) for f in sorted({f for n in todo for f in pairs[n][:2]})}
            if pool is None:
                for n in todo:
                    one(n, placed)
            else:
                for fut in [pool.submit(one, n, placed) for n in todo]:
                    fut.result()
            if progress is not None:
                progress(len(todo))
    finally:
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)
    arr = np.asarray(pairs, np.int32).reshape(-1, 3)
    codes, scales = encode_flow_grids(grids)  # as the file stores them, so the bake's flows are the file's
    for v in (arr, boxes, codes, scales):
        v.flags.writeable = False
    return MorphFlows(arr, boxes, codes=codes, scales=scales)


__all__ = ["CHUNK_PAIRS", "FLOW_GRID", "FLOW_MARGIN", "FLOW_SIDE", "MORPH_FRAMES", "PlacedFrame", "grey_frame",
           "morph_flows", "pair_flow", "step_pairs"]
