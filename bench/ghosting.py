"""Ghosting of morphed joins: box-edge lines (the paper) against bone lines (the skeleton).

Each clip is baked with ``--pose``. For its forks and exits (up to 30, evenly
chosen; mirrored joins are left out, as they take box edges only),
the four morph frames the runtime draws by default (frame a = src + 1 + j,
frame b = dst + j, t = (j + 1) / 5) are computed with the numpy reference of
the morph shader (``tests/reference_morph.py``), once with the box edges
alone and once with the asset's lines (edges and bones). Two figures:

- **semi-transparent share**: pixels with 0.1 < alpha < 0.9 over the pixels
  with alpha > 0.5, in the morph frames: a limb cross-dissolved against
  another that does not lie on it shows as a double, half-transparent limb;
- **beyond the frames' own**: that share less the mean share of the two source
  frames it blends (their soft edges are not ghosts), floored at 0;
- **distance to the nearer source**: the mean absolute difference
  (premultiplied RGBA, 0..1) between the middle morph frames and the nearer of
  their two source frames, over the pixels either covers: a clean morph looks
  like one of the frames it joins, a ghost like neither.

Before: the bake without ``--pose`` (forks chosen by the silhouettes alone,
box-edge lines). After: the bake with it (forks chosen with the pose, bone
lines). A third line gives the after-forks with box edges only, to separate
what the lines do from what the choice of forks does.
``--picture PATH`` writes one join, before and after.

Usage: python bench/ghosting.py [--out DIR] [--picture PATH]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import warnings
from pathlib import Path

import cv2
import numpy as np

import peopletex
from peopletex.bake.pipeline import bake
from peopletex.bake.transitions import edge_positions, fixed_edge_table
from peopletex.asset_format import LINE_BONE
from peopletex.runtime.step_lines import StepLines

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from reference_morph import frame_anchored, morph_anchored, premultiplied  # noqa: E402  (the morph shader's reference)
from reference_transitions import morph_lines  # noqa: E402  (the box edges alone, one join at a time)

SHARED = Path(__file__).resolve().parents[2] / "shared" / "footage"
CLIPS = ("lateral_raise.mp4", "kth_boxing.avi", "walk_wall.mp4")
MORPH_FRAMES = 4  # the runtime's default
SIDE = 160  # the grid the morphs are sampled on: at most this many points a side


def _grid(asset, frames):
    """Anchor-relative sample points covering the crops of ``frames``, at most SIDE a side."""
    boxes = []
    for f in frames:
        p = asset.placement(f)
        boxes.append((p.x - p.feet_x, p.y - p.feet_y, p.x + p.w - p.feet_x, p.y + p.h - p.feet_y))
    b = np.array(boxes)
    x0, y0, x1, y1 = b[:, 0].min(), b[:, 1].min(), b[:, 2].max(), b[:, 3].max()
    step = max(1.0, max(x1 - x0, y1 - y0) / SIDE)
    gy, gx = np.mgrid[y0 : y1 : step, x0 : x1 : step]
    return gx + step / 2, gy + step / 2


def _crop(asset, f):
    p = asset.placement(f)
    return premultiplied(np.asarray(asset.frame(f))), (p.x, p.y), (p.feet_x, p.feet_y)


def measure(asset, fork, lines) -> tuple[float, float, float, np.ndarray]:
    """Semi-transparent share over the morph frames, distance to the nearer source, the share
    beyond the two source frames' own, and the middle frame.

    ``lines`` are the join's; each step draws them as they lie in its own two frames, as the
    runtime does (``runtime/step_lines.py``), where the transition names them."""
    semis, excess, dists, middle = [], [], [], None
    n = asset.frame_count
    steps = StepLines(asset)
    for j in range(MORPH_FRAMES):
        fa, fb = min(fork.src + 1 + j, n - 1), min(fork.dst + j, n - 1)
        t = (j + 1) / (MORPH_FRAMES + 1)
        step = lines if fork.line_ids is None else steps.lines(_named(fork, lines), fa, fb)
        gx, gy = _grid(asset, (fa, fb))
        ca, oa, pa = _crop(asset, fa)
        cb, ob, pb = _crop(asset, fb)
        out = morph_anchored(ca, oa, pa, cb, ob, pb, step, t, gx, gy)
        alpha = out[..., 3]
        body = (alpha > 0.5).sum()
        semi = ((alpha > 0.1) & (alpha < 0.9)).sum() / max(1, body)
        # The frames' own soft edges are not ghosts: count only what the morph adds to them.
        own = []
        for crop, origin, feet in ((ca, oa, pa), (cb, ob, pb)):
            al = frame_anchored(crop, origin, feet, gx, gy)[..., 3]
            own.append(((al > 0.1) & (al < 0.9)).sum() / max(1, (al > 0.5).sum()))
        semis.append(semi)
        excess.append(max(0.0, semi - float(np.mean(own))))
        if j in (1, 2):
            a_img = frame_anchored(ca, oa, pa, gx, gy)
            b_img = frame_anchored(cb, ob, pb, gx, gy)
            d = []
            for src in (a_img, b_img):
                cover = (out[..., 3] > 0.05) | (src[..., 3] > 0.05)
                d.append(np.abs(out - src)[cover].mean() if cover.any() else 0.0)
            dists.append(min(d))
            if j == 1:
                middle = out
    return float(np.mean(semis)), float(np.mean(dists)), float(np.mean(excess)), middle


def _named(fork, lines):
    """``fork`` with ``lines`` (its own, or the box edges among them) and their line ids."""
    ids = np.asarray(fork.line_ids)
    if len(lines) != len(ids):  # the box edges alone: the first ids, those below the bones'
        ids = ids[ids < LINE_BONE]
        assert len(ids) == len(lines)
    return fork._replace(lines=lines, line_ids=ids)


def _rgb(img):
    """A premultiplied float image over a light checkerboard, as uint8 BGR."""
    h, w = img.shape[:2]
    yy, xx = np.mgrid[0:h, 0:w]
    chk = np.where(((yy // 6) + (xx // 6)) % 2, 0.85, 0.7)[..., None]
    rgb = img[..., :3] + (1 - img[..., 3:4]) * chk
    return (np.clip(rgb, 0, 1) * 255).astype(np.uint8)[..., ::-1]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=tempfile.mkdtemp(prefix="peopletex-ghost-"))
    ap.add_argument("--picture", help="write one join, box edges against bones, to this image")
    args = ap.parse_args()
    out = Path(args.out)
    warnings.simplefilter("ignore")
    print(f"{'clip':20s} {'forks':>12s} {'lines':>9s} {'semi-transparent':>17s} {'distance':>9s} "
          f"{'semi after/before':>18s} {'distance after/before':>22s}")
    picture = None
    for name in CLIPS:
        path = SHARED / name
        if not path.exists():
            continue
        plain = bake(path, out / f"{path.stem}_plain.ptex")
        r = bake(path, out / f"{path.stem}.ptex", pose=True)
        with peopletex.load(r.path) as a:
            feats = {k: np.asarray(v) for k, v in a.features.items()}
            height = float(np.nanmedian(feats["bbox_h"]))
            threshold = float(a.bake_settings.get("line_threshold", 0.03)) * height
            fixed = fixed_edge_table(edge_positions(feats), threshold)
            forks = [t for t in a.transitions if t.kind != "mirror"]  # mirrored joins carry no bones
            pick = [forks[i] for i in np.linspace(0, len(forks) - 1, min(30, len(forks))).round().astype(int)]
            lines_only, after, nlines = [], [], []
            best = None
            for fk in pick:
                box_only = morph_lines(feats, fk.src, fk.dst, threshold, fixed)
                sb, db, eb, mb = measure(a, fk, box_only)
                sa, da, ea, ma = measure(a, fk, fk.lines)
                lines_only.append((sb, db, eb))
                after.append((sa, da, ea))
                nlines.append(len(fk.lines) - len(box_only))
                if best is None or sb - sa > best[0]:
                    best = (sb - sa, mb, ma, fk)
        with peopletex.load(plain.path) as p:
            old = [t for t in p.transitions if t.kind != "mirror"]
            pick = [old[i] for i in np.linspace(0, len(old) - 1, min(30, len(old))).round().astype(int)]
            before = [measure(p, fk, fk.lines)[:3] for fk in pick]
        b, lo, af = np.mean(before, axis=0), np.mean(lines_only, axis=0), np.mean(after, axis=0)
        print(f"{name:20s} {len(old):5d} -> {len(forks):<5d} {np.mean(nlines):5.1f} bones "
              f"{b[0]:7.3f} -> {af[0]:6.3f} {b[1]:5.3f} -> {af[1]:5.3f} {af[0] / b[0]:18.2f} {af[1] / b[1]:22.2f}")
        print(f"{'':20s} beyond the frames' own soft edges: {b[2]:.3f} -> {af[2]:.3f} ({af[2] / max(b[2], 1e-9):.2f}x)")
        print(f"{'':20s} same forks as after, box edges only: semi {lo[0]:.3f}, distance {lo[1]:.3f}, "
              f"beyond {lo[2]:.3f}")
        if args.picture and name == CLIPS[0] and best is not None:
            _, mb, ma, fk = best
            picture = (np.concatenate([_rgb(mb), np.full((mb.shape[0], 6, 3), 255, np.uint8), _rgb(ma)], 1), fk)
    print("(forks: made without the skeleton -> with it; lines: bone lines per fork beside the box edges)")
    if picture is not None:
        img, fk = picture
        img = cv2.resize(img, None, fx=2, fy=2, interpolation=cv2.INTER_NEAREST)
        cv2.imwrite(args.picture, img)
        print(f"wrote {args.picture}: the join {fk.src} -> {fk.dst}, box edges (left) and bones (right)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
