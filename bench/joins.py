"""Joins as baked and as played: overlap, fallbacks, ghosting and jumps, per clip.

Each clip is baked once with the default bake (or the ``--bake`` options), the
asset cached under ``--out``, and played by sprites. The clips: the shared real
clips (``../shared/footage``: lateral_raise.mp4, kth_boxing.avi, walk_wall.mp4, group_exercise.avi,
any absent skipped) and the generated TUNE and REPORT sets of varied motion
(``bench/joins_footage.py``: a lifter, a dancer and a mixed take in each).

The overlap of two frames (:func:`join_iou`, the one every figure uses): the
IoU of their alpha masks (alpha > 127), each placed in source coordinates by
its placement and shifted so that both frames' feet points coincide; for a
mirrored join the second frame's mask mirrored left-right about its feet.

Figures, per clip:

- **playable**: frames in the asset's playable segments (of all its frames);
- **baked f/e/m**: the joins baked, forks / exits / mirrored joins, and
  **<.6**: the share of them whose two frames (``src``, the last shown
  before, and ``dst``, the first after) overlap with IoU < 0.6;
- **played**: joins played by sprites: random sprites (``Sprite(asset, seed=s,
  random=True)``, 60 s of footage time, one per seed) and sprites that
  ``perform()`` each action from a random place (a random run of 0 to 30 s
  first). For each morph, its two plain frames (the last ``FrameView`` before
  and the first after, mirrored when their ``mirrored`` differ): **<.6** the
  share with IoU < 0.6; **own<.6** the share of the played joins whose own two
  frames (``src`` and ``dst``) overlap under 0.6; **ftg<.6** the same share as
  **<.6** for the footage itself over
  as many frames (the frame before and the one as many frames after it in the
  asset): what plain playback would show over that span; **fallback** the
  share that are the dead-end wrap or the straight dissolve; **b2b** the share
  launched straight from the end of another morph, no plain frame between;
- **flow**: the share of the drawn morph steps drawn with their pair's baked flow (the rest with
  their lines: no flow was baked for that pair, or ``--lines``);
- **ghost**: for up to 40 played morphs (evenly spread), the semi-transparent
  share (0.1 < alpha < 0.9 over alpha > 0.5) of the middle morph frames
  (0.25 < t < 0.75) drawn with the numpy reference of the renderer's morph
  (``tests/reference_morph.py`` with lines, ``tests/reference_flow_morph.py`` with a flow),
  over the mean share of the two frames each blends drawn alone; the mean
  ratio over the morphs (1: no more soft pixels than the frames themselves);
- **jump**: with the sprite held at one spot (drawn anchored at the feet), the
  alpha-weighted centre of each drawn frame from the last plain frame before a
  morph, through its morph frames, to the first plain frame after: the largest
  move between consecutive drawn frames, as % of the figure's height (median
  bbox_h), the largest over the morphs and the median of each morph's largest,
  beside **plain p99**, the 99th percentile of the moves between consecutive
  plain frames in the same playback; and **beyond**, the largest over the
  morphs of a drawn move less the move the two streams make themselves (each
  drawn frame's streams' frames drawn alone, their centres blended by the
  morph's weight t): how far a morph jumps beyond the actor's own motion;
- **off-line**: the largest distance of a morph frame's centre from the straight
  line between the two end frames' centres, % of height (largest, median), over
  the morphs of one join (joins back to back are left out);
- **actions**: k of n actions whose ``perform()`` started within 20 s from every
  place tried.

``--sheet DIR`` writes per clip a contact sheet of a few played joins: for each,
the plain frame before, each morph frame and the plain frame after, over a
checkerboard, the feet point marked (a cross at the anchor), captioned with the
join's asset frames ``src->dst``, its kind and IoU.

Usage: python bench/joins.py [--set tune|report|shared|all] [--out DIR] [--rebake]
                             [--bake KEY=VALUE ...] [--seeds N] [--sheet DIR] [--lines]
"""

from __future__ import annotations

import argparse
import ast
import math
import re
import sys
import tempfile
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import peopletex  # noqa: E402
from peopletex.bake.pipeline import bake  # noqa: E402
from peopletex.runtime.graph import playback_graph  # noqa: E402
from peopletex.runtime.views import FrameView, MorphView  # noqa: E402

import joins_footage  # noqa: E402  (the generated sets, beside this script)

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from reference_flow_morph import flow_morph_anchored  # noqa: E402  (a step drawn with its baked flow)
from reference_morph import frame_anchored, morph_anchored, premultiplied  # noqa: E402  (a step drawn with its lines)

SHARED = Path(__file__).resolve().parents[2] / "shared" / "footage"
SHARED_CLIPS = ("lateral_raise.mp4", "kth_boxing.avi", "walk_wall.mp4", "group_exercise.avi")
GATE = 0.6  # an IoU below this is a join between unlike silhouettes
PLAY_SECONDS = 60.0  # footage time of each random sprite
PERFORM_WITHIN = 20.0  # seconds a performed action may take to start
PERFORM_AFTER = 30.0  # a performing sprite first runs at random for up to this long
MAX_DRAWN = 40  # played morphs drawn per clip
SIDE = 112  # the drawing grid: at most this many points a side
FALLBACKS = ("wrap", "dissolve")
USE_FLOWS = True  # draw a morph step with its pair's baked flow where the asset has one (--lines: never)


# --------------------------------------------------------------------------- frames


class Frames:
    """One asset's frames as the figures need them: masks and centres (each frame decoded once),
    and the crops being drawn (a few at a time)."""

    CROPS = 32

    def __init__(self, asset):
        self.asset = asset
        self._masks: dict[int, tuple] = {}
        self._centres: dict[int, tuple[float, float] | None] = {}
        self._crops: dict[int, tuple] = {}
        self.steps = [0, 0]  # morph steps drawn with their lines, with a baked flow

    def _decode(self, i: int) -> None:
        p = self.asset.placement(i)
        rgba = np.asarray(self.asset.frame(i))
        if rgba.size == 0:
            self._masks[i] = (np.zeros((0, 0), bool), p.x - p.feet_x, p.y - p.feet_y)
            self._centres[i] = None
            return
        alpha = rgba[..., 3]
        self._masks[i] = (alpha > 127, p.x - p.feet_x, p.y - p.feet_y)
        a = alpha.astype(np.float32)
        s = float(a.sum())
        if s <= 0:
            self._centres[i] = None
            return
        h, w = a.shape
        cx = float(a.sum(0) @ (np.arange(w) + 0.5)) / s + p.x - p.feet_x
        cy = float(a.sum(1) @ (np.arange(h) + 0.5)) / s + p.y - p.feet_y
        self._centres[i] = (cx, cy)

    def mask(self, i: int):
        """``(mask, x0, y0)``: the alpha > 127 mask and its top-left corner relative to the feet."""
        if i not in self._masks:
            self._decode(i)
        return self._masks[i]

    def centre(self, view: FrameView) -> tuple[float, float] | None:
        """The alpha-weighted centre of a plain frame relative to its feet, as drawn."""
        if view.frame not in self._centres:
            self._decode(view.frame)
        c = self._centres[view.frame]
        if c is None:
            return None
        return (-c[0], c[1]) if view.mirrored else c

    def crop(self, i: int, level: int = 0):
        """``(premultiplied float crop, origin, feet)`` as ``reference_morph`` takes them, the crop
        at detail ``level`` (``2**level`` crop pixels a texel, as the renderer reads a small sprite)."""
        got = self._crops.pop((i, level), None)
        if got is None:
            p = self.asset.placement(i)
            rgba = np.asarray(self.asset.frame(i, level))
            crop = premultiplied(rgba) if rgba.size else np.zeros((0, 0, 4))
            got = (crop, (p.x, p.y), (p.feet_x, p.feet_y))
            while len(self._crops) >= self.CROPS:
                self._crops.pop(next(iter(self._crops)))
        self._crops[(i, level)] = got  # the most recent last
        return got

    def extent(self, i: int, mirrored: bool) -> tuple[float, float, float, float]:
        """The crop's box relative to the feet, as drawn: ``(x0, y0, x1, y1)``."""
        p = self.asset.placement(i)
        x0, x1 = p.x - p.feet_x, p.x + p.w - p.feet_x
        if mirrored:
            x0, x1 = -x1, -x0
        return x0, p.y - p.feet_y, x1, p.y + p.h - p.feet_y


def join_iou(asset, a: int, b: int, mirrored: bool, frames: Frames | None = None) -> float:
    """IoU of asset frames ``a`` and ``b``: their alpha (> 127) masks placed in source coordinates
    and shifted so that both feet points coincide; ``mirrored``: ``b``'s mask mirrored left-right
    about its feet. NaN when both masks are empty."""
    frames = frames or Frames(asset)
    ma, xa, ya = frames.mask(a)
    mb, xb, yb = frames.mask(b)
    if mirrored:
        mb = mb[:, ::-1]
        xb = -(xb + mb.shape[1])
    if not all(math.isfinite(v) for v in (xa, ya, xb, yb)):  # a frame without a person has no feet
        return float("nan")
    xa, ya, xb, yb = (int(math.floor(v + 0.5)) for v in (xa, ya, xb, yb))
    x0, y0 = min(xa, xb), min(ya, yb)
    x1 = max(xa + ma.shape[1], xb + mb.shape[1])
    y1 = max(ya + ma.shape[0], yb + mb.shape[0])
    if x1 <= x0 or y1 <= y0:
        return float("nan")
    ca = np.zeros((y1 - y0, x1 - x0), bool)
    cb = np.zeros_like(ca)
    ca[ya - y0:ya - y0 + ma.shape[0], xa - x0:xa - x0 + ma.shape[1]] = ma
    cb[yb - y0:yb - y0 + mb.shape[0], xb - x0:xb - x0 + mb.shape[1]] = mb
    union = int(np.count_nonzero(ca | cb))
    return float(np.count_nonzero(ca & cb) / union) if union else float("nan")


# --------------------------------------------------------------------------- playing


@dataclass(eq=False)
class Join:
    """One join as played: its kind, its two plain frames and the morph frames between."""

    via: str
    src: int  # asset frames of the transition (the event's source frames less source_start)
    dst: int
    before: FrameView | None
    after: FrameView | None = None
    morphs: list = field(default_factory=list)
    iou: float = float("nan")
    before_step: int = 0
    footage_iou: float = float("nan")  # the footage's own over as many frames from ``before``


@dataclass(eq=False)
class Run:
    """A stretch of morph frames between two plain frames (one join, or joins back to back)."""

    before: FrameView
    views: list
    after: FrameView
    joins: list


@dataclass
class Playback:
    joins: list = field(default_factory=list)
    runs: list = field(default_factory=list)
    plain_moves: list = field(default_factory=list)
    tries: dict = field(default_factory=dict)  # action -> [started within the limit, ...]


def play(sprite, steps: int, record: Playback, frames: Frames, stop=None) -> bool:
    """Step ``sprite`` one footage frame at a time, ``steps`` times (or until ``stop(events)``),
    adding its joins, runs and plain moves to ``record``. Returns whether ``stop`` fired."""
    dt = 1.0 / sprite.asset.fps
    ss = sprite.asset.source_start
    last_plain: FrameView | None = None
    last_step = 0
    prev = sprite.current
    if isinstance(prev, FrameView):
        last_plain = prev
    open_joins: list[Join] = []
    run_views: list = []
    n = sprite.asset.frame_count
    for step in range(1, steps + 1):
        sprite.update(dt)
        events = sprite.poll_events()
        view = sprite.current
        for e in events:
            if e.kind == "transition":
                j = Join(e.via, e.src - ss, e.dst - ss, last_plain, before_step=last_step)
                record.joins.append(j)
                open_joins.append(j)
        if isinstance(view, MorphView):
            run_views.append(view)
            if open_joins:
                open_joins[-1].morphs.append(view)
        else:
            if run_views and last_plain is not None:
                for j in open_joins:
                    j.after = view
                    if j.before is not None:
                        j.iou = join_iou(sprite.asset, j.before.frame, view.frame,
                                         j.before.mirrored != view.mirrored, frames)
                        ahead = j.before.frame + step - j.before_step
                        if ahead < n:
                            j.footage_iou = join_iou(sprite.asset, j.before.frame, ahead, False, frames)
                record.runs.append(Run(last_plain, run_views, view, list(open_joins)))
            elif isinstance(prev, FrameView):
                a, b = frames.centre(prev), frames.centre(view)
                if a is not None and b is not None:
                    record.plain_moves.append(math.dist(a, b))
            open_joins, run_views = [], []
            last_plain, last_step = view, step
        prev = view
        if stop is not None and stop(events):
            return True
    return False


def playback(asset, seeds: int, frames: Frames) -> Playback:
    """Random sprites for 60 s each, and every action performed from a random place per seed."""
    rec = Playback()
    fps = asset.fps
    for s in range(seeds):
        play(peopletex.Sprite(asset, seed=s, random=True), int(round(PLAY_SECONDS * fps)), rec, frames)
    rng = np.random.default_rng(12345)
    for s in range(seeds):
        for k, name in enumerate(asset.actions):
            sp = peopletex.Sprite(asset, seed=1000 + 97 * s + k, random=True)
            play(sp, int(rng.integers(0, int(PERFORM_AFTER * fps) + 1)), rec, frames)
            try:
                sp.perform(name)
            except KeyError:  # no occurrence in the playable graph
                rec.tries.setdefault(name, []).append(False)
                continue
            started = play(sp, int(round(PERFORM_WITHIN * fps)), rec, frames,
                           stop=lambda ev, n=name: any(e.kind == "started" and e.action == n for e in ev))
            rec.tries.setdefault(name, []).append(started)
    return rec


# --------------------------------------------------------------------------- drawing


@dataclass
class Grid:
    """Feet-relative sample points, one a ``step`` source pixels, and the detail level the crops
    are read at (``Asset.frame(i, level)``)."""

    x: np.ndarray
    y: np.ndarray
    step: float
    level: int


def grid(frames: Frames, views) -> Grid:
    """Feet-relative sample points covering every frame of ``views`` as drawn (and the lines),
    at most SIDE a side; symmetric about the feet so that mirroring stays inside."""
    xs, ys = [0.0], [0.0]
    for v in views:
        if isinstance(v, FrameView):
            parts = [(v.frame, v.mirrored)]
        else:
            parts = [(v.frame_a, v.mirrored), (v.frame_b, v.mirrored != v.mirror_b)]
            la = np.asarray(v.lines, np.float64).reshape(-1, 8)
            if len(la):
                pa, pb = frames.asset.placement(v.frame_a), frames.asset.placement(v.frame_b)
                xs += list(np.abs(la[:, [0, 2]] - pa.feet_x).ravel()) + list(np.abs(la[:, [4, 6]] - pb.feet_x).ravel())
                ys += list((la[:, [1, 3]] - pa.feet_y).ravel()) + list((la[:, [5, 7]] - pb.feet_y).ravel())
        for f, m in parts:
            x0, y0, x1, y1 = frames.extent(f, m)
            xs += [abs(x0), abs(x1)]
            ys += [y0, y1]
    half = max(xs) + 2.0
    top, bottom = min(ys) - 2.0, max(ys) + 2.0
    step = max(1.0, max(2 * half, bottom - top) / SIDE)
    gy, gx = np.mgrid[top:bottom:step, -half:half:step]
    # The crops are read whole (level 0), as bench/ghosting.py reads them: a frame's own soft edge is
    # then as narrow as in the footage, and a ghost (a half-transparent limb) stands out against it.
    return Grid(gx + step / 2, gy + step / 2, step, 0)


def draw(frames: Frames, view, g: Grid) -> np.ndarray:
    """A view as the renderer draws it at the grid's feet-relative points (premultiplied RGBA)."""
    sx = -g.x if view.mirrored else g.x  # the whole view mirrored: the renderer's flip
    texel = 1 << g.level
    if isinstance(view, MorphView) and view.t <= 0.0:
        view = FrameView(view.frame_a, view.mirrored)
    elif isinstance(view, MorphView) and view.t >= 1.0:
        view = FrameView(view.frame_b, view.mirrored != view.mirror_b)
    if isinstance(view, FrameView):
        return frame_anchored(*frames.crop(view.frame, g.level), sx, g.y, texel=texel)
    ca, oa, pa = frames.crop(view.frame_a, g.level)
    cb, ob, pb = frames.crop(view.frame_b, g.level)
    flows = frames.asset.morph_flows if USE_FLOWS else None
    i = flows.find(view.frame_a, view.frame_b, view.mirror_b) if flows is not None else -1
    frames.steps[i >= 0] += 1
    if i >= 0:
        return flow_morph_anchored(ca, oa, pa, cb, ob, pb, flows.boxes[i], flows.grids[i].astype(np.float32),
                                   view.t, sx, g.y, mirror_b=view.mirror_b, texel=texel)
    return morph_anchored(ca, oa, pa, cb, ob, pb, view.lines, view.t, sx, g.y, mirror_b=view.mirror_b,
                          texel=texel)


def _semi(img) -> float | None:
    a = img[..., 3]
    body = int(np.count_nonzero(a > 0.5))
    return None if body == 0 else float(np.count_nonzero((a > 0.1) & (a < 0.9)) / body)


def _centre(img, g: Grid):
    a = img[..., 3]
    s = float(a.sum())
    return None if s <= 0 else (float((a * g.x).sum() / s), float((a * g.y).sum() / s))


def _off_line(p, a, b) -> float:
    """Distance of point ``p`` from the segment ``a``-``b``."""
    ax, ay = a
    dx, dy = b[0] - ax, b[1] - ay
    n = dx * dx + dy * dy
    u = 0.0 if n == 0 else max(0.0, min(1.0, ((p[0] - ax) * dx + (p[1] - ay) * dy) / n))
    return math.hypot(p[0] - ax - u * dx, p[1] - ay - u * dy)


@dataclass(eq=False)
class Drawn:
    run: Run
    images: list  # before, each morph frame, after
    ghost: float | None
    jump: float | None  # largest centre move between consecutive drawn frames, pixels
    off: float | None  # largest distance of a morph frame's centre from the end frames' line, pixels
    beyond: float | None = None  # largest move between drawn frames beyond the two streams' own, pixels


def measure_run(frames: Frames, run: Run) -> Drawn:
    views = [run.before] + run.views + [run.after]
    g = grid(frames, views)
    images = [draw(frames, v, g) for v in views]
    ratios, own_centres = [], []
    for v in views:  # where the two streams' frames lie, drawn alone and blended by the morph's weight
        if isinstance(v, FrameView):
            own_centres.append(_centre(draw(frames, v, g), g))
            continue
        ca = _centre(draw(frames, FrameView(v.frame_a, v.mirrored), g), g)
        cb = _centre(draw(frames, FrameView(v.frame_b, v.mirrored != v.mirror_b), g), g)
        own_centres.append(None if ca is None or cb is None else
                           ((1 - v.t) * ca[0] + v.t * cb[0], (1 - v.t) * ca[1] + v.t * cb[1]))
    for v, img in zip(run.views, images[1:-1]):
        if not 0.25 < v.t < 0.75:
            continue
        semi = _semi(img)
        own = [_semi(draw(frames, FrameView(v.frame_a, v.mirrored), g)),
               _semi(draw(frames, FrameView(v.frame_b, v.mirrored != v.mirror_b), g))]
        own = [o for o in own if o is not None]
        if semi is not None and own and np.mean(own) > 0:
            ratios.append((semi, float(np.mean(own))))
    ghost = float(np.mean([r[0] for r in ratios]) / np.mean([r[1] for r in ratios])) if ratios else None
    centres = [_centre(img, g) for img in images]
    jump = off = beyond = None
    if all(c is not None for c in centres):
        jump = max(math.dist(p, q) for p, q in zip(centres, centres[1:]))
        if all(c is not None for c in own_centres):
            beyond = max(math.hypot(q[0] - p[0] - (e[0] - d[0]), q[1] - p[1] - (e[1] - d[1]))
                         for p, q, d, e in zip(centres, centres[1:], own_centres, own_centres[1:]))
        if len(run.joins) == 1:  # joins back to back have no plain frames of their own to line up with
            off = max(_off_line(c, centres[0], centres[-1]) for c in centres[1:-1])
    return Drawn(run, images, ghost, jump, off, beyond)


# --------------------------------------------------------------------------- sheets


def _bgr(img: np.ndarray) -> np.ndarray:
    """Premultiplied float RGBA over a checkerboard, as uint8 BGR."""
    h, w = img.shape[:2]
    yy, xx = np.mgrid[0:h, 0:w]
    chk = np.where(((yy // 6) + (xx // 6)) % 2, 0.85, 0.65)[..., None]
    rgb = img[..., :3] + (1 - img[..., 3:4]) * chk
    return (np.clip(rgb, 0, 1) * 255).astype(np.uint8)[..., ::-1].copy()


def sheet(frames: Frames, drawn: list[Drawn], path: Path, title: str) -> None:
    """Rows of played joins: before, morph frames, after, each tile with the feet marked."""
    tile_h = 180
    rows = []
    for d in drawn:
        views = [d.run.before] + d.run.views + [d.run.after]
        g = grid(frames, views)
        # the feet (0, 0) in grid pixels
        fx, fy = (0.0 - g.x[0, 0]) / g.step + 0.5, (0.0 - g.y[0, 0]) / g.step + 0.5
        k = tile_h / g.x.shape[0]
        tiles = []
        for v, img in zip(views, d.images):
            t = cv2.resize(_bgr(img), (max(1, int(round(img.shape[1] * k))), tile_h), interpolation=cv2.INTER_NEAREST)
            cx, cy = int(round(fx * k)), int(round(fy * k))
            cv2.line(t, (cx - 8, cy), (cx + 8, cy), (0, 160, 0), 1)
            cv2.line(t, (cx, cy - 8), (cx, cy + 8), (0, 160, 0), 1)
            label = (f"{v.frame}{' m' if v.mirrored else ''}" if isinstance(v, FrameView)
                     else f"{v.frame_a}>{v.frame_b}{' mb' if v.mirror_b else ''}{' m' if v.mirrored else ''}"
                          f" t{v.t:.1f}")
            cv2.putText(t, label, (3, tile_h - 5), cv2.FONT_HERSHEY_SIMPLEX, 0.38, (0, 0, 0), 1, cv2.LINE_AA)
            tiles.append(t)
            tiles.append(np.full((tile_h, 3, 3), 255, np.uint8))
        row = np.concatenate(tiles, 1)
        j = d.run.joins[0] if d.run.joins else None
        cap = (f"{j.src}->{j.dst} {j.via}  IoU {j.iou:.2f}" if j is not None else "?")
        if len(d.run.joins) > 1:
            cap += f"  (+{len(d.run.joins) - 1} more join(s) back to back)"
        cap += f"   ghost {d.ghost:.2f}" if d.ghost is not None else ""
        bar = np.full((20, row.shape[1], 3), 255, np.uint8)
        cv2.putText(bar, cap, (3, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
        rows.append(np.concatenate([bar, row], 0))
    if not rows:
        return
    width = max(r.shape[1] for r in rows)
    rows = [np.pad(r, ((0, 6), (0, width - r.shape[1]), (0, 0)), constant_values=255) for r in rows]
    head = np.full((24, width, 3), 255, np.uint8)
    cv2.putText(head, title, (3, 17), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (0, 0, 0), 1, cv2.LINE_AA)
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), np.concatenate([head] + rows, 0))


# --------------------------------------------------------------------------- per clip


def _share(values, below=GATE) -> float | None:
    v = [x for x in values if not math.isnan(x)]
    return None if not v else float(np.mean([x < below for x in v]))


def _key(run: Run) -> tuple:
    return ((run.before.frame, run.before.mirrored, run.after.frame, run.after.mirrored)
            + tuple((v.frame_a, v.frame_b, v.t, v.mirrored, v.mirror_b) for v in run.views))


def _spread(items: list, n: int) -> list:
    if len(items) <= n:
        return list(items)
    return [items[i] for i in np.linspace(0, len(items) - 1, n).round().astype(int)]


def clip_figures(asset_path: Path, seeds: int, sheet_path: Path | None) -> dict:
    with peopletex.load(asset_path) as asset:
        frames = Frames(asset)
        g = playback_graph(asset)
        playable = sum(e - s for s, e in g.segments)
        kinds = {"fork": 0, "exit": 0, "mirror": 0}
        baked_iou = []
        for t in asset.transitions:
            kinds[t.kind] = kinds.get(t.kind, 0) + 1
            baked_iou.append(join_iou(asset, int(t.src), int(t.dst), t.kind == "mirror", frames))
        height = float(np.nanmedian(np.asarray(asset.features["bbox_h"], np.float64)))
        rec = playback(asset, seeds, frames)
        drawn = [measure_run(frames, r) for r in _spread(rec.runs, MAX_DRAWN)]
        ghosts = [d.ghost for d in drawn if d.ghost is not None]
        jumps = [d.jump for d in drawn if d.jump is not None]
        beyonds = [d.beyond for d in drawn if d.beyond is not None]
        offs = [d.off for d in drawn if d.off is not None]
        reach = sum(all(v) for v in rec.tries.values())
        if sheet_path is not None and drawn:
            once = list({_key(d.run): d for d in drawn}.values())  # a join played in several runs, once
            low = sorted((d for d in once if d.run.joins), key=lambda d: np.nan_to_num(d.run.joins[0].iou, nan=1.0))
            pick = low[:3] + [d for d in _spread(once, 4) if d not in low[:3]]
            sheet(frames, pick[:7], sheet_path, f"{asset_path.stem}: played joins (before, morph frames, after)")
        pct = 100.0 / height if height > 0 else float("nan")
        return {
            "frames": asset.frame_count, "playable": playable,
            "kinds": (kinds["fork"], kinds["exit"], kinds["mirror"]),
            "baked<": _share(baked_iou),
            "played": len(rec.joins), "played<": _share([j.iou for j in rec.joins]),
            "join<": _share([join_iou(asset, j.src, j.dst, j.via == "mirror", frames) for j in rec.joins]),
            "footage<": _share([j.footage_iou for j in rec.joins]),
            "fallback": (float(np.mean([j.via in FALLBACKS for j in rec.joins])) if rec.joins else None),
            "back_to_back": (sum(len(r.joins) - 1 for r in rec.runs) / len(rec.joins)) if rec.joins else None,
            "ghost": float(np.mean(ghosts)) if ghosts else None,
            "jump_max": max(jumps) * pct if jumps else None,
            "jump_med": float(np.median(jumps)) * pct if jumps else None,
            "beyond_max": max(beyonds) * pct if beyonds else None,
            "plain_p99": float(np.percentile(rec.plain_moves, 99)) * pct if rec.plain_moves else None,
            "off_max": max(offs) * pct if offs else None,
            "off_med": float(np.median(offs)) * pct if offs else None,
            "reach": reach, "actions": len(rec.tries),
            "drawn": len(drawn),
            "flow": frames.steps[1] / sum(frames.steps) if sum(frames.steps) else None,
        }


# --------------------------------------------------------------------------- table

COLUMNS = [  # key, header, width, format
    ("playable", "playable", 10, None),
    ("kinds", "baked f/e/m", 12, None),
    ("baked<", "<.6", 5, "{:.2f}"),
    ("played", "played", 6, "{:.0f}"),
    ("played<", "<.6", 5, "{:.2f}"),
    ("join<", "own<.6", 6, "{:.2f}"),
    ("footage<", "ftg<.6", 6, "{:.2f}"),
    ("fallback", "fallbk", 6, "{:.2f}"),
    ("back_to_back", "b2b", 5, "{:.2f}"),
    ("flow", "flow", 5, "{:.2f}"),
    ("ghost", "ghost", 6, "{:.2f}"),
    ("jump_max", "jump%max", 8, "{:.1f}"),
    ("jump_med", "med", 5, "{:.1f}"),
    ("beyond_max", "beyond", 6, "{:.1f}"),
    ("plain_p99", "plain p99", 9, "{:.1f}"),
    ("off_max", "off%max", 7, "{:.1f}"),
    ("off_med", "med", 5, "{:.1f}"),
    ("reach", "actions", 7, None),
]


def _num(v, digits: int = 0) -> str:
    return f"{v:.0f}" if float(v).is_integer() else f"{v:.{digits or 1}f}"


def _cell(key, fig, width, fmt) -> str:
    v = fig.get(key)
    if key == "playable":
        text = "-" if v is None else _num(v) + (f"/{fig['frames']}" if fig.get("frames") else "")
    elif key == "kinds":
        text = "/".join(f"{x:.0f}" for x in v)
    elif key == "reach":
        text = "-" if not fig.get("actions") else f"{_num(v)}/{_num(fig['actions'])}"
    elif v is None or (isinstance(v, float) and math.isnan(v)):
        text = "-"
    else:
        text = fmt.format(v)
    return f"{text:>{width}s}"


def header() -> str:
    return f"{'clip':16s} " + " ".join(f"{h:>{w}s}" for _, h, w, _ in COLUMNS) + "   s"


def row(name: str, fig: dict | None, seconds: float | None = None, note: str = "") -> str:
    cells = " ".join(_cell(k, fig, w, f) for k, _, w, f in COLUMNS) if fig is not None else note
    return f"{name:16s} {cells}" + (f" {seconds:4.0f}" if seconds is not None else "")


def mean_figures(figs: list[dict]) -> dict | None:
    if not figs:
        return None
    out: dict = {}
    for key in ("playable", "baked<", "played", "played<", "join<", "footage<", "fallback", "back_to_back", "flow", "ghost",
                "jump_max", "jump_med", "beyond_max", "plain_p99", "off_max", "off_med", "reach", "actions"):
        vals = [f[key] for f in figs if f.get(key) is not None]
        out[key] = float(np.mean(vals)) if vals else None
    out["kinds"] = tuple(float(np.mean([f["kinds"][k] for f in figs])) for k in range(3))
    out["frames"] = None
    return out


# --------------------------------------------------------------------------- main


def _option(text: str) -> tuple[str, object]:
    key, sep, value = text.partition("=")
    if not sep or not key:
        raise argparse.ArgumentTypeError(f"--bake takes KEY=VALUE, not {text!r}")
    try:
        parsed = ast.literal_eval(value)
    except (ValueError, SyntaxError):
        parsed = value  # a bare word: a string
    return key.strip().replace("-", "_"), parsed


def _suffix(options: dict) -> str:
    if not options:
        return ""
    text = "_".join(f"{k}={v}" for k, v in sorted(options.items()))
    return "-" + re.sub(r"[^A-Za-z0-9_.=+-]", "", text)[:80]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--set", choices=("tune", "report", "shared", "all"), default="all")
    ap.add_argument("--out", default=str(Path(tempfile.gettempdir()) / "peopletex-joins"),
                    help="cache of footage and assets (default: %(default)s)")
    ap.add_argument("--rebake", action="store_true", help="bake again even where the asset is cached")
    ap.add_argument("--bake", action="append", type=_option, default=[], metavar="KEY=VALUE",
                    help="a bake option (a Python literal), repeatable: --bake join_overlap=0.5")
    ap.add_argument("--seeds", type=int, default=4, help="random sprites, and tries of each action (default 4)")
    ap.add_argument("--sheet", help="write a contact sheet of played joins per clip into this folder")
    ap.add_argument("--lines", action="store_true", help="draw every morph step with its lines, even where "
                    "the asset holds a flow for it")
    args = ap.parse_args()
    global USE_FLOWS
    USE_FLOWS = not args.lines
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    options = dict(args.bake)
    warnings.simplefilter("ignore")
    sets = ("shared", "tune", "report") if args.set == "all" else (args.set,)
    t_all = time.perf_counter()
    print(f"bake options: {options or 'the defaults'}; {args.seeds} seeds; cache {out}")
    print(header())
    for which in sets:
        if which == "shared":
            clips = [(Path(n).stem, SHARED / n) for n in SHARED_CLIPS if (SHARED / n).exists()]
        else:
            clips = [(c.name, c) for c in joins_footage.clips(which)]
        figs = []
        print(f"-- {which}")
        for name, src in clips:
            t0 = time.perf_counter()
            path = src if isinstance(src, Path) else joins_footage.video(src, out / "footage")
            asset = out / f"{name}{_suffix(options)}.ptex"
            try:
                if args.rebake or not asset.exists():
                    bake(path, asset, **options)
                sheet_path = Path(args.sheet) / f"{name}{_suffix(options)}.png" if args.sheet else None
                fig = clip_figures(asset, args.seeds, sheet_path)
            except peopletex.PeopletexError as exc:
                print(row(name, None, time.perf_counter() - t0, f"failed: {str(exc).splitlines()[0][:100]}"))
                continue
            figs.append(fig)
            print(row(name, fig, time.perf_counter() - t0), flush=True)
        print(row(f"mean {which}", mean_figures(figs)))
    print(f"({time.perf_counter() - t_all:.0f} s in all; baked f/e/m: forks/exits/mirrored joins; <.6: share of "
          "joins with IoU < 0.6; jump, beyond, off-line and plain p99 in % of the figure's height)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
