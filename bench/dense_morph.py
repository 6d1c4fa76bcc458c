"""A dense warp across joins, measured before it is built: how much of the ghosting it removes.

The runtime morphs across a join with Beier-Neely line pairs (the bounding box's fixed edges,
the skeleton's bones). This benchmark draws the same played morphs four ways with numpy and
prints the ghost ratio of ``bench/joins.py`` (the semi-transparent share of the middle morph
frames over that of the two frames each blends) for each:

- **lines**: the morph as the sprite plays it (its own lines; what the renderer draws);
- **none**: no lines at all, a premultiplied cross-dissolve of the two frames at their feet;
- **join flow**: a dense warp from the join's one optical flow, ``(src, dst)``, at every step;
- **step flow**: a dense warp from each step's own flow, ``(a_k, b_k)``, the frames drawn.

The flow: OpenCV's DIS (preset medium), both ways, between the two frames placed with their
feet at one point on a canvas of at most ``--side`` pixels a side (grey levels half alpha, half
premultiplied luminance), shrunk to a grid ``--grid`` cells wide (0: kept whole) and read back
bilinearly. At weight t, frame a is sampled at X - t F(a->b)(X) and frame b at
X - (1 - t) F(b->a)(X), blended premultiplied; no occlusion handling. A mirrored join's frame b
is its mirror image about its feet, flows and all.

The assets are ``bench/joins.py``'s (its ``--out`` cache; run it first).

Usage: python bench/dense_morph.py [--out DIR] [--side N] [--grid N] [--morphs N] [CLIP ...]
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
import warnings
from pathlib import Path

import cv2
import numpy as np

import peopletex
from peopletex.runtime.views import MorphView

sys.path.insert(0, str(Path(__file__).resolve().parent))
import joins  # noqa: E402  (bench/joins.py: playback, drawing and the ghost ratio)

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from reference_morph import frame_anchored  # noqa: E402  (a still frame as the renderer draws it)

CLIPS = ("walk_wall", "lateral_raise", "r-dancer", "t-mixed")
EMPTY = np.zeros((0, 8), np.float32)
ITERATIONS = 1  # fixed-point steps of the backward warp (--iterations)
DIS_SETTINGS: dict = {}  # DIS settings over the preset's (--dis NAME=VALUE)
PRESETS = {"ultrafast": cv2.DISOPTICAL_FLOW_PRESET_ULTRAFAST, "fast": cv2.DISOPTICAL_FLOW_PRESET_FAST,
           "medium": cv2.DISOPTICAL_FLOW_PRESET_MEDIUM}


class Flow:
    """Flows both ways between two frames on a feet-relative canvas, read at feet-relative points."""

    def __init__(self, frames: joins.Frames, a: int, b: int, mirror_b: bool, side: int, grid: int, dis):
        ea, eb = frames.extent(a, False), frames.extent(b, mirror_b)
        self.box = (min(ea[0], eb[0]) - 4, min(ea[1], eb[1]) - 4, max(ea[2], eb[2]) + 4, max(ea[3], eb[3]) + 4)
        self.s = min(1.0, side / max(self.box[2] - self.box[0], self.box[3] - self.box[1]))
        ga, gb = self._canvas(frames, a, False), self._canvas(frames, b, mirror_b)
        fab, fba = dis.calc(ga, gb, None) / self.s, dis.calc(gb, ga, None) / self.s
        if grid:
            h, w = fab.shape[:2]
            gh = max(1, int(round(grid * h / w)))
            fab, fba = (cv2.resize(cv2.resize(f, (grid, gh), interpolation=cv2.INTER_AREA), (w, h),
                                   interpolation=cv2.INTER_LINEAR) for f in (fab, fba))
        self.ab, self.ba = fab, fba

    def _canvas(self, frames, f, mirrored):
        """Frame f on the canvas, as 8-bit grey: half its alpha, half its premultiplied luminance."""
        crop, (ox, oy), (fx, fy) = frames.crop(f, 0)
        x0, y0, x1, y1 = self.box
        s = self.s
        w, h = int(math.ceil((x1 - x0) * s)), int(math.ceil((y1 - y0) * s))
        # canvas pixel (u, v) has its centre at feet-relative (x0 + (u + 0.5) / s, y0 + (v + 0.5) / s);
        # crop pixel (i, j) has its centre at source (ox + i + 0.5, oy + j + 0.5)
        cy = y0 + 0.5 / s + fy - oy - 0.5
        if mirrored:  # feet-relative x is the mirror image's: source x = fx - x
            m = np.array([[-1 / s, 0, fx - (x0 + 0.5 / s) - ox - 0.5], [0, 1 / s, cy]])
        else:
            m = np.array([[1 / s, 0, x0 + 0.5 / s + fx - ox - 0.5], [0, 1 / s, cy]])
        img = cv2.warpAffine(crop.astype(np.float32), m, (w, h), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                             borderMode=cv2.BORDER_CONSTANT)
        grey = np.clip(0.5 * img[..., 3] + 0.5 * img[..., :3].mean(-1), 0.0, 1.0)
        return (grey * 255).astype(np.uint8)

    def at(self, field, x, y):
        u = ((x - self.box[0]) * self.s - 0.5).astype(np.float32)
        v = ((y - self.box[1]) * self.s - 0.5).astype(np.float32)
        return cv2.remap(field, u, v, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)


def warped(frames: joins.Frames, view: MorphView, g: joins.Grid, flow: Flow) -> np.ndarray:
    """The morph view drawn with a dense warp from ``flow`` instead of its lines."""
    t = view.t
    sx = -g.x if view.mirrored else g.x  # the whole view mirrored: the renderer's flip
    ax, ay = sx, g.y
    bx, by = sx, g.y
    for _ in range(ITERATIONS):  # the point p with p + t F(p) = X, by fixed-point steps from X
        fa, fb = flow.at(flow.ab, ax, ay), flow.at(flow.ba, bx, by)
        ax, ay = sx - t * fa[..., 0], g.y - t * fa[..., 1]
        bx, by = sx - (1 - t) * fb[..., 0], g.y - (1 - t) * fb[..., 1]
    a = frame_anchored(*frames.crop(view.frame_a, 0), ax, ay)
    b = frame_anchored(*frames.crop(view.frame_b, 0), -bx if view.mirror_b else bx, by)
    return (1 - t) * a + t * b


def ghosts(asset_path: Path, n_morphs: int, side: int, grid: int, seeds: int, preset: str = "medium") -> tuple[list, float]:
    """Ghost ratios of the played single-join morphs of one asset, four ways; and the seconds
    one flow (both ways) took."""
    dis = cv2.DISOpticalFlow_create(PRESETS[preset])
    for key, value in DIS_SETTINGS.items():  # --dis: e.g. FinestScale=0 calls dis.setFinestScale(0)
        getattr(dis, "set" + key)(value)
    with peopletex.load(asset_path) as asset:
        frames = joins.Frames(asset)
        rec = joins.playback(asset, seeds, frames)
        runs = [r for r in joins._spread(rec.runs, n_morphs) if len(r.joins) == 1]
        flows: dict[tuple, Flow] = {}
        spent, made = 0.0, 0

        def flow_of(a, b, m):
            nonlocal spent, made
            if (a, b, m) not in flows:
                t0 = time.perf_counter()
                flows[(a, b, m)] = Flow(frames, a, b, m, side, grid, dis)
                spent += time.perf_counter() - t0
                made += 1
            return flows[(a, b, m)]

        rows = []
        plain_draw = joins.draw
        for r in runs:
            j = r.joins[0]
            mirror = any(v.mirror_b for v in r.views)
            lines = joins.measure_run(frames, r).ghost
            none = joins.measure_run(frames, joins.Run(
                r.before, [MorphView(v.frame_a, v.frame_b, v.t, EMPTY, v.mirrored, v.mirror_b) for v in r.views],
                r.after, r.joins)).ghost
            out = []
            for pick in ((lambda v: flow_of(j.src, j.dst, mirror)), (lambda v: flow_of(v.frame_a, v.frame_b, v.mirror_b))):
                by_view = {id(v): pick(v) for v in r.views}

                def draw(fr, view, g, by_view=by_view):
                    f = by_view.get(id(view))
                    if f is None or not 0.0 < view.t < 1.0:
                        return plain_draw(fr, view, g)
                    return warped(fr, view, g, f)

                joins.draw = draw
                try:
                    out.append(joins.measure_run(frames, r).ghost)
                finally:
                    joins.draw = plain_draw
            if None not in (lines, none, *out):
                rows.append((lines, none, *out))
        return rows, spent / max(made, 1)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("clips", nargs="*", default=list(CLIPS), help="asset names in the cache (default: %(default)s)")
    ap.add_argument("--out", default=str(Path(tempfile.gettempdir()) / "peopletex-joins"),
                    help="bench/joins.py's cache of assets (default: %(default)s)")
    ap.add_argument("--side", type=int, default=128, help="the flow canvas's longer side, pixels (default 128)")
    ap.add_argument("--grid", type=int, default=16, help="flow grid width in cells, 0 for the whole flow (default 16)")
    ap.add_argument("--morphs", type=int, default=30, help="played morphs drawn per clip (default 30)")
    ap.add_argument("--seeds", type=int, default=2, help="random sprites and tries of each action (default 2)")
    ap.add_argument("--preset", choices=sorted(PRESETS), default="medium", help="DIS preset (default medium)")
    ap.add_argument("--iterations", type=int, default=1, help="fixed-point steps of the backward warp: 1 reads "
                    "the flow at the output point, more solve p + t F(p) = X (default 1)")
    ap.add_argument("--dis", action="append", default=[], metavar="NAME=VALUE",
                    help="a DIS setting over the preset's, repeatable: --dis FinestScale=0 --dis PatchSize=12")
    args = ap.parse_args()
    for item in args.dis:
        key, _, value = item.partition("=")
        DIS_SETTINGS[key] = float(value) if "." in value else int(value)
    global ITERATIONS
    ITERATIONS = args.iterations
    warnings.simplefilter("ignore")
    print(f"ghost ratio of played morphs (flow canvas {args.side} px, grid {args.grid or 'whole'}, DIS {args.preset}"
          f"{''.join(f', {k}={v}' for k, v in DIS_SETTINGS.items())})")
    print(f"{'clip':16s} {'morphs':>6s} {'lines':>6s} {'none':>6s} {'join flow':>9s} {'step flow':>9s} {'ms a flow':>9s}")
    for name in args.clips:
        path = Path(args.out) / f"{name}.ptex"
        if not path.exists():
            print(f"{name:16s} (no asset at {path}: run bench/joins.py first)")
            continue
        rows, per_flow = ghosts(path, args.morphs, args.side, args.grid, args.seeds, args.preset)
        if not rows:
            print(f"{name:16s} (no single-join morph played)")
            continue
        m = np.mean(rows, axis=0)
        print(f"{name:16s} {len(rows):6d} {m[0]:6.2f} {m[1]:6.2f} {m[2]:9.2f} {m[3]:9.2f} {per_flow * 1000:9.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
