"""Learned person matte benchmark: the choices behind ``--segment person`` and the matte check.

Prints these tables (figures for docs/baking.md):

1. **Edge refinement**, on generated footage with the true matte (seeds and
   sizes other than the tests' and the tuning clip's): IoU and the mean alpha
   error in the edge band for the model's output scaled up, guided filters of
   several radii and regularisations, the BlazePose model's own segmentation
   output (``../shared/models``, not shipped) and combinations.
2. **Flicker**: the mean alpha change between consecutive frames on the still
   parts of the body's edge, with the steady crop and still-pixel blend off and on.
3. **Auto's plate test**: on each clip, the median plate's own check and how
   well its matte agrees with the learned one (IoU), beside each one's IoU
   with the truth where it is known: what AUTO_PLATE_IOU is chosen from.
4. **Matte check**: each mode's matte against the learned one on real and
   generated clips (IoU, share on the person, verdict).
5. **Real clips against a second opinion**: with no true matte for real
   footage, the default bake's matte against BlazePose's own segmentation
   (another model, run on a crop around the person) on sampled frames.
6. **The guided filter's scale** on real clips: time and how far the alpha moves.
7. **The feet**, on the shared clips: the share of BlazePose's heel and toe
   landmarks inside the matte, the share of the frames with a gap between
   the legs whose midpoint is kept as person, and the IoU on the legs and
   feet with the hand-drawn masks of tests/data/feet/, for the whole-body
   pass alone, with the pocket cut, and with the closer look at the legs too
   (on every frame, and scheduled: the default); beside each row, the same
   judged by the drawings on the drawn frames (the heel and toe points on the
   drawn foot, the drawn feet's pixels, the inside of the drawn background
   between parts), so the landmark judge's own errors show (7b: the same on
   generated footage against its true matte).
8. **Speed at 640x360** of the matte with and without them.
7c. (``--only feet-misses``) **The heel and toe points outside the default matte**
   on walk_wall and group_exercise, sorted by cause by the rules of docs/baking.md.
9. (``--only segment-stage``) **The segment stage at 640x360, where its time goes**: the
   per-frame pass as a bake runs it (decoding, the two passes' threads, the matte stage's helper,
   the clean-up, the crops encoded) on generated footage and the shared clips scaled to 640x360:
   frames/s, CPU ms a frame, the CPU of each thread, how many looks made ahead were kept, and the
   model alone (two passes a frame on two threads), with the load average beside each figure.
   Run it from two trees to compare code (``PYTHONPATH``); the crops' digest shows whether the
   mattes are the same.

Usage: python bench/person_matte.py [--quick]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import warnings
from pathlib import Path

import cv2
import numpy as np

from peopletex.bake.background_subtraction import MedianScorer, estimate_median_plate, median_plate_problem
from peopletex.bake.footage import open_footage
from peopletex.bake.matte import SegmentSettings, clean_mask
from peopletex.bake.matte_check import Sample, check_matte, iou, sample_indices
from peopletex.bake.person_matte import (GUIDE_EPS, GUIDE_RADIUS, GUIDE_SCALE, Model, PersonFinder,
                                         PersonMatter, crop_around, cut, guided_refine)
from peopletex.bake.person_scorer import PersonScorer
from peopletex.bake.segment import make_scorer
from peopletex.sample_footage import generate, write_video
from peopletex.errors import BakeError

SHARED = Path(__file__).resolve().parents[2] / "shared"
SETTINGS = SegmentSettings()


TUNE = [("textured", (320, 240), 201, 2.0), ("plain", (480, 270), 202, 3.0), ("green", (640, 360), 203, 2.0)]
REPORT = [("green", (320, 240), 101, 2.0), ("plain", (640, 360), 102, 2.0),
          ("textured", (640, 360), 103, 6.0), ("textured", (480, 360), 104, 2.0),
          ("plain", (320, 180), 105, 4.0), ("green", (640, 480), 106, 2.0)]


def generated_clips(quick: bool, tune: bool = False):
    """Report clips (seeds, sizes, backgrounds and noise none of the tests used), or the tuning clips."""
    specs = TUNE if tune else REPORT
    if quick:
        specs = specs[:3]
    for bg, size, seed, noise in specs:
        yield f"{bg} {size[0]}x{size[1]} seed {seed} noise {noise:g}", generate(
            n_frames=90, size=size, seed=seed, background=bg, noise=noise)


class PoseSegmentation:
    """BlazePose GHUM full's segmentation output (logits) on a crop, as a probability."""

    def __init__(self):
        path = SHARED / "models" / "pose_landmark_full.tflite"
        self.net = cv2.dnn.readNetFromTFLite(str(path)) if path.exists() else None

    def __call__(self, crop: np.ndarray) -> np.ndarray:
        self.net.setInput(cv2.dnn.blobFromImage(cv2.resize(crop, (256, 256), interpolation=cv2.INTER_AREA),
                                                1 / 255, swapRB=True))
        out = self.net.forward(self.net.getUnconnectedOutLayersNames())
        seg = [o for o in out if o.ndim == 4 and o.shape[-1] == 256][0].reshape(256, 256)
        return (1 / (1 + np.exp(-seg))).astype(np.float32)


def refinement_table(quick: bool, tune: bool = False) -> None:
    which = "tuning clips" if tune else "report clips"
    print(f"\n== 1. edge refinement on generated footage ({which}, truth known), single frames, no steadying")
    selfie, pose = Model(), PoseSegmentation()
    variants = [("model output scaled up (bilinear)", "none", None, None, 1)]
    for r, e in ((1.0, 0.005), (2.0, 0.001), (2.0, 0.005), (2.0, 0.02), (2.0, 0.08), (4.0, 0.005), (8.0, 0.005)):
        variants.append((f"guided filter r={r:g} cells eps={e:g}, exact", "selfie", r, e, 1))
    for sc in (2, GUIDE_SCALE):
        variants.append((f"guided r={GUIDE_RADIUS:g} eps={GUIDE_EPS:g}, coefficients at 1/{sc}", "selfie",
                         GUIDE_RADIUS, GUIDE_EPS, sc))
    if pose.net is not None:
        variants += [("BlazePose segmentation scaled up", "pose", None, None, 1),
                     (f"BlazePose segmentation + guided r={GUIDE_RADIUS:g}", "pose", GUIDE_RADIUS, GUIDE_EPS, 1),
                     (f"mean of both + guided r={GUIDE_RADIUS:g}", "both", GUIDE_RADIUS, GUIDE_EPS, 1)]
    stats = {v[0]: ([], []) for v in variants}
    finder_model = Model()
    for label, fp in generated_clips(quick, tune):
        finder = PersonFinder(finder_model)
        for i in range(5, len(fp), 12):
            frame = fp[i]
            found = finder(frame)
            if found.person is None:
                continue
            crop = crop_around(found.person.box)
            img = cut(frame, crop)
            probs = {"selfie": selfie(img)}
            if pose.net is not None:
                probs["pose"] = pose(img)
                probs["both"] = (probs["selfie"] + probs["pose"]) / 2
            truth = fp.mask(i)
            band = cv2.dilate(((truth > 0) & (truth < 255)).view(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)
            for name, source, r, e, sc in variants:
                p = probs["selfie" if source == "none" else source]
                p = cv2.resize(p, (crop.side, crop.side), interpolation=cv2.INTER_LINEAR)
                full = np.zeros(frame.shape[:2], np.float32)
                h, w = full.shape
                x0, y0 = max(0, crop.x), max(0, crop.y)
                x1, y1 = min(w, crop.x + crop.side), min(h, crop.y + crop.side)
                part = np.ascontiguousarray(p[y0 - crop.y : y1 - crop.y, x0 - crop.x : x1 - crop.x])
                if r is not None:
                    part = guided_refine(frame[y0:y1, x0:x1], part, max(2, round(r * crop.side / 256)), e, sc)
                full[y0:y1, x0:x1] = part
                m = clean_mask(full, SETTINGS)
                alpha = m.full("alpha").astype(np.float32)
                stats[name][0].append(iou(alpha > 127, truth > 127))
                stats[name][1].append(np.abs(alpha - truth)[band].mean() / 255)
    print(f"  {'refinement':58s} {'IoU mean':>9s} {'IoU min':>8s} {'edge alpha error':>17s}")
    for name, (ious, errs) in stats.items():
        print(f"  {name:58s} {np.mean(ious):9.3f} {np.min(ious):8.3f} {np.mean(errs):17.3f}")


def _still_edge_flicker(frames, scores) -> float:
    """Mean |alpha change| on edge pixels whose image did not change between frames."""
    changes = []
    for k in range(1, len(frames)):
        a, b = scores[k - 1], scores[k]
        edge = ((a > 0.05) & (a < 0.95)) | ((b > 0.05) & (b < 0.95))
        edge = cv2.dilate(edge.view(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)
        ga = cv2.blur(cv2.cvtColor(frames[k - 1][..., :3], cv2.COLOR_BGR2GRAY), (5, 5)).astype(np.int16)
        gb = cv2.blur(cv2.cvtColor(frames[k][..., :3], cv2.COLOR_BGR2GRAY), (5, 5)).astype(np.int16)
        still = edge & (np.abs(ga - gb) < 2)
        if still.any():
            changes.append(np.abs(a - b)[still].mean())
    return float(np.mean(changes))


def flicker_table(quick: bool) -> None:
    print("\n== 2. flicker: mean alpha change between frames on still parts of the edge")
    clips = [("generated, standing still, textured 640x360 seed 111",
              list(generate(n_frames=60, size=(640, 360), seed=111, background="textured", noise=3.0,
                            script=[("idle", 60, 1.0, 0.0)])))]
    for name, end in (("lateral_raise.mp4", 120), ("kth_boxing.avi", 120), ("walk_wall.mp4", 160)):
        path = SHARED / "footage" / name
        if path.exists():
            fp = open_footage(str(path), end=end)
            clips.append((f"{name} frames 0-{end}", list(fp)))
    if quick:
        clips = clips[:2]
    print(f"  {'clip':52s} {'off':>7s} {'on':>7s} {'on/off':>7s}")
    for label, frames in clips:
        out = []
        for steady in (False, True):
            scorer = PersonScorer(steady=steady)
            scores = [s for _, s in scorer.stream(iter(frames))]
            out.append(_still_edge_flicker(frames, scores))
        print(f"  {label:52s} {out[0]:7.4f} {out[1]:7.4f} {out[1] / out[0]:7.2f}")


def _sampled_masks(footage, scorer) -> list[Sample]:
    picks = sample_indices(len(footage))
    samples, previous = [], None
    for i, (frame, score) in enumerate(scorer.stream(iter(footage))):
        m = clean_mask(score, SETTINGS, previous)
        if m.bbox is not None:
            previous = (m.bbox[0] + m.bbox[2] / 2, m.bbox[1] + m.bbox[3] / 2)
        if i in picks:
            samples.append(Sample(i, frame, m.full("mask")))
    return samples


def _learned(samples) -> None:
    scorer = PersonScorer(steady=False)
    for s in samples:
        s.learned = clean_mask(scorer.score(s.frame), SETTINGS).full("mask")


def _truth_iou(samples, fp) -> float:
    return float(np.mean([iou(s.mask, fp.mask(s.index) > 127) for s in samples]))


def auto_table(tmp: Path, quick: bool) -> None:
    print("\n== 3. auto's plate test: median plate vs the learned matte")
    crossing = [("idle", 30, 1.0, -0.25), ("wave", 40, 1.0, -0.25), ("idle", 30, 1.0, 0.0),
                ("squat", 40, 1.0, 0.0), ("idle", 30, 1.0, 0.25), ("kick", 40, 1.0, 0.25)]
    clips = []
    for bg, seed in (("textured", 121), ("plain", 122)):
        fp = generate(size=(320, 240), seed=seed, background=bg, script=crossing)
        d = tmp / f"cross_{bg}"
        write_video(fp, str(d) + "/")
        clips.append((f"generated crossing, {bg}, seed {seed}", str(d), fp))
    fp = generate(n_frames=240, size=(320, 240), seed=123, background="textured")
    write_video(fp, str(tmp / "still") + "/")
    clips.append(("generated standing, textured, seed 123", str(tmp / "still"), fp))
    for name in ("walk_wall.mp4", "kth_boxing.avi", "lateral_raise.mp4", "group_exercise.avi"):
        if (SHARED / "footage" / name).exists() and not (quick and name != "walk_wall.mp4"):
            clips.append((name, str(SHARED / "footage" / name), None))
    print(f"  {'clip':44s} {'plate check':>24s} {'IoU median~learned':>19s} {'truth: median':>14s} {'learned':>8s}")
    for label, path, fp in clips:
        footage = open_footage(path)
        plate, stack = estimate_median_plate(footage)
        median = MedianScorer(SETTINGS, plate)
        problem = median_plate_problem(plate, stack, median, SETTINGS)
        samples = _sampled_masks(footage, median)
        _learned(samples)
        agree = check_matte(samples, np.array([40.0]), False).iou
        truth_m = truth_l = "-"
        if fp is not None:
            truth_m = f"{_truth_iou(samples, fp):.3f}"
            truth_l = f"{np.mean([iou(s.learned, fp.mask(s.index) > 127) for s in samples]):.3f}"
        verdict = "passes" if problem is None else "refused"
        print(f"  {label:44s} {verdict:>24s} {agree if agree is not None else float('nan'):19.3f} "
              f"{truth_m:>14s} {truth_l:>8s}")


def check_table(tmp: Path, quick: bool) -> None:
    print("\n== 4. matte check: each mode's matte against the learned one (12 sampled frames)")
    fp = generate(n_frames=150, size=(320, 240), seed=131, background="textured")
    write_video(fp, str(tmp / "check") + "/")
    cases = [("generated textured", str(tmp / "check"), "color", dict(color="0,0,0:180,255,255"), None),
             ("generated textured", str(tmp / "check"), "mog2", {}, None),
             ("generated textured", str(tmp / "check"), "plate", dict(background=fp.background), None)]
    real = [("walk_wall.mp4", "median", {}, None), ("walk_wall.mp4", "mog2", {}, None),
            ("kth_boxing.avi", "color", dict(color="0,0,0:180,255,80"), None),
            ("kth_boxing.avi", "knn", {}, None), ("lateral_raise.mp4", "knn", {}, None),
            ("group_exercise.avi", "color", dict(color="purple"), "135,60,100,228"),
            ("group_exercise.avi", "mog2", {}, None)]
    for name, mode, kw, roi in real:
        if (SHARED / "footage" / name).exists():
            cases.append((name + (f" roi {roi}" if roi else ""), str(SHARED / "footage" / name), mode, kw, roi))
    if quick:
        cases = cases[:4]
    print(f"  {'clip':38s} {'mode':>7s} {'IoU':>6s} {'on person':>10s} {'of person':>10s} {'cover':>6s}  verdict")
    from peopletex.bake.footage import Roi

    for label, path, mode, kw, roi in cases:
        footage = open_footage(path, roi=Roi.parse(roi) if roi else None)
        try:
            scorer = make_scorer(mode, footage, **kw)
            scorer.prepare(footage)
        except BakeError as exc:
            print(f"  {label:38s} {mode:>7s}  refused by the mode itself: {str(exc)[:60]}...")
            continue
        samples = _sampled_masks(footage, scorer)
        _learned(samples)
        heights = np.array([s.mask.any(axis=1).sum() for s in samples if s.mask.any()], float)
        c = check_matte(samples, heights, False)
        verdict = "refuse" if c.refuse else ("warn" if c.problems else "ok")
        print(f"  {label:38s} {mode:>7s} {c.iou:6.2f} {c.inside:10.0%} {c.held:10.0%} {c.cover:6.0%}  {verdict}")


def second_opinion_table(quick: bool) -> None:
    print("\n== 5. real clips: the learned matte against BlazePose's segmentation (a second model)")
    pose = PoseSegmentation()
    if pose.net is None:
        print("  ../shared/models/pose_landmark_full.tflite not found: skipped")
        return
    clips = [("walk_wall.mp4", None), ("kth_boxing.avi", None), ("lateral_raise.mp4", None),
             ("group_exercise.avi", "135,60,100,228")]
    if quick:
        clips = clips[:2]
    from peopletex.bake.footage import Roi

    print(f"  {'clip':40s} {'IoU mean':>9s} {'IoU min':>8s} {'frames':>7s}")
    for name, roi in clips:
        path = SHARED / "footage" / name
        if not path.exists():
            continue
        footage = open_footage(str(path), roi=Roi.parse(roi) if roi else None)
        samples = _sampled_masks(footage, PersonScorer())
        scores = []
        for s in samples:
            if not s.mask.any():
                continue
            x, y, w, h = cv2.boundingRect(s.mask.view(np.uint8))
            crop = crop_around((x, y, w, h))
            p = cv2.resize(pose(cut(s.frame, crop)), (crop.side, crop.side), interpolation=cv2.INTER_LINEAR)
            full = np.zeros(s.mask.shape, np.float32)
            H, W = full.shape
            x0, y0 = max(0, crop.x), max(0, crop.y)
            x1, y1 = min(W, crop.x + crop.side), min(H, crop.y + crop.side)
            full[y0:y1, x0:x1] = p[y0 - crop.y : y1 - crop.y, x0 - crop.x : x1 - crop.x]
            other = clean_mask(full, SETTINGS).full("mask")
            scores.append(iou(s.mask, other))
        label = name + (f" roi {roi}" if roi else "")
        print(f"  {label:40s} {np.mean(scores):9.3f} {np.min(scores):8.3f} {len(scores):7d}")


def scale_table(quick: bool) -> None:
    """The guided filter's coefficients at full size and at 1/GUIDE_SCALE, on real clips: the matte pass's
    time per frame (pass 2 alone, one thread) and how far the alpha moves."""
    import time

    print(f"\n== 6. guided filter at full size and with its coefficients at 1/{GUIDE_SCALE}, real clips")
    print(f"  {'clip':34s} {'ms/frame exact':>15s} {'reduced':>8s} {'alpha moved':>12s} {'IoU':>6s}")
    clips = (("lateral_raise.mp4", 90), ("walk_wall.mp4", 90), ("group_exercise.avi", 90), ("kth_boxing.avi", 90))
    for name, end in clips[:2] if quick else clips:
        path = SHARED / "footage" / name
        if not path.exists():
            continue
        frames = list(open_footage(str(path), end=end))
        finder = PersonFinder(Model())
        found = [finder(f) for f in frames]
        out, times = {}, {}
        for sc in (1, GUIDE_SCALE):
            matter = PersonMatter(Model(), guide_scale=sc)
            t = time.perf_counter()
            out[sc] = [matter(f).full() for f in found]
            times[sc] = (time.perf_counter() - t) / len(found) * 1e3
        moved = np.mean([np.abs(a - b)[(a > 0.02) | (b > 0.02)].mean() for a, b in zip(out[1], out[GUIDE_SCALE])
                         if ((a > 0.02) | (b > 0.02)).any()])
        ious = [iou(a > 0.5, b > 0.5) for a, b in zip(out[1], out[GUIDE_SCALE]) if (a > 0.5).any()]
        print(f"  {name + f' frames 0-{end}':34s} {times[1]:15.1f} {times[GUIDE_SCALE]:8.1f} {moved:12.4f} "
              f"{np.mean(ious):6.4f}")


# ---- 7. the feet: heel and toe landmarks, the gap between the legs, hand-drawn legs and feet ----

FEET_DATA = Path(__file__).resolve().parents[1] / "tests" / "data" / "feet"
FEET_VARIANTS = (("whole-body pass only", dict(lower=False, pockets=False)),
                 ("+ pocket cut (the earlier default)", dict(lower=False, pockets=True)),
                 ("+ pocket cut + closer look, every frame", dict(lower=True, lower_schedule=False)),
                 ("+ pocket cut + closer look, scheduled (default)", dict(lower=True)))
FEET_CLIPS = (("lateral_raise.mp4", None), ("walk_wall.mp4", None), ("kth_boxing.avi", None),
              ("group_exercise.avi", "135,60,100,228"))
POSE_STEP = 4  # the mattes are made on every fourth frame (and the drawn ones), the skeleton on those
NEAR_PX = 3  # a landmark is in the matte where alpha > 127 within this many pixels
APART = 0.12  # ankles or knees further apart than this share of the person's height have a gap between


def hand_masks(clip: str, shape: tuple[int, int]) -> dict[int, tuple[int, np.ndarray]]:
    """The hand-drawn legs-and-feet masks of a clip (tests/data/feet/CLIP.json): frame -> (top row,
    bool mask). Each mask holds the person's pixels on and below its top row."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("feet_masks", FEET_DATA / "masks.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.masks(clip, shape)


def _gap_midpoints(lm, height):
    """The midpoints between the ankles and between the knees where the two lie over APART of the
    person's height apart (both of visibility over 0.5)."""
    mids = []
    for l, r in ((27, 28), (25, 26)):
        if np.all(np.isfinite(lm[[l, r], :2])) and min(lm[l, 2], lm[r, 2]) > 0.5 \
                and np.hypot(*(lm[l, :2] - lm[r, :2])) > APART * height:
            mids.append((lm[l, :2] + lm[r, :2]) / 2)
    return mids


def _feet_figures(alphas, poses, heights, truths):
    """(share of heel/toe points in the matte, of gap midpoints kept, frames with a gap, hand IoU,
    points, drawings, and on the drawn frames: midpoints the drawing has as background, those of
    them kept, and all midpoints there)."""
    disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * NEAR_PX + 1, 2 * NEAR_PX + 1))
    hits, points, kept, gaps = 0, 0, 0, 0
    drawn_bg = drawn_bg_kept = drawn_mids = 0
    for i, lm in poses.items():
        a = alphas.get(i)
        if a is None:
            continue
        h, w = a.shape
        near = cv2.dilate((a > 127).view(np.uint8), disc)
        for k in range(29, 33):
            x, y, v = lm[k]
            if np.isfinite(x) and v > 0.5 and 0 <= x < w and 0 <= y < h:
                points += 1
                hits += bool(near[int(y), int(x)])
        mids = [(int(min(w - 1, max(0, x))), int(min(h - 1, max(0, y)))) for x, y in _gap_midpoints(lm, heights[i])]
        if mids:
            gaps += 1
            kept += any(a[y, x] > 127 for x, y in mids)
        if i in truths:
            top, truth = truths[i]
            for x, y in mids:
                if y >= top:
                    drawn_mids += 1
                    if not truth[y, x]:
                        drawn_bg += 1
                        drawn_bg_kept += a[y, x] > 127
    ious = []
    for i, (top, truth) in truths.items():
        if i in alphas:
            m = alphas[i][top:] > 127
            t = truth[top:]
            ious.append((m & t).sum() / max(1, (m | t).sum()))
    return (hits / max(1, points), kept / max(1, gaps), gaps, float(np.mean(ious)) if ious else float("nan"),
            points, len(ious), drawn_bg, drawn_bg_kept, drawn_mids)


FEET_BAND = 0.15  # the drawn feet: the drawing's pixels within this share of the height above its lowest row


def drawn_feet(truth: np.ndarray, top: int, height: float) -> np.ndarray:
    """The feet of a hand drawing (bool over the frame): its pixels on and below ``top`` and within
    FEET_BAND of the person's ``height`` above its lowest row."""
    rows = np.flatnonzero(truth.any(axis=1))
    feet = truth.copy()
    if rows.size:
        feet[: max(top, rows[-1] + 1 - int(round(FEET_BAND * height)))] = False
    return feet


def drawn_gaps(truth: np.ndarray, top: int) -> np.ndarray:
    """The background between parts of a hand drawing (bool over the frame): its background pixels on
    and below ``top`` with the drawn person somewhere on their left and on their right in the row (the
    floor between the legs, the wall between a hand and a thigh)."""
    t = truth.copy()
    t[:top] = False
    left = np.logical_or.accumulate(t, axis=1)
    return left & np.logical_or.accumulate(t[:, ::-1], axis=1)[:, ::-1] & ~t


GAP_KEPT = 0.25  # a drawn gap is kept where the matte holds more than this share of its inside


def _drawn_judge(alphas, poses, heights, truths):
    """Table 7 judged by the drawings (the truth) instead of BlazePose, on the drawn frames: (heel and
    toe points on the drawn foot (within NEAR_PX of the drawing), of them in the matte, points off the
    drawn foot, the share of the drawn feet's pixels in the matte, the share of the inside of the drawn
    background between parts (more than NEAR_PX from the drawing) the matte keeps, the frames with
    such a gap of at least (APART / 4 * height) squared pixels, those of them over GAP_KEPT kept,
    frames judged)."""
    disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * NEAR_PX + 1, 2 * NEAR_PX + 1))
    on = on_in = off = 0
    feet = feet_in = gap = gap_kept = 0
    gap_frames = gaps_kept = frames = 0
    for i, (top, truth) in sorted(truths.items()):
        a = alphas.get(i)
        if a is None or i not in heights:
            continue
        frames += 1
        m = a > 127
        drawn = cv2.dilate(truth.view(np.uint8), disc).astype(bool)
        if i in poses:
            h, w = m.shape
            near = cv2.dilate(m.view(np.uint8), disc).astype(bool)
            for k in range(29, 33):
                x, y, v = poses[i][k]
                if np.isfinite(x) and v > 0.5 and 0 <= x < w and top <= y < h:
                    if drawn[int(y), int(x)]:
                        on += 1
                        on_in += near[int(y), int(x)]
                    else:
                        off += 1
        f = drawn_feet(truth, top, heights[i])
        feet += np.count_nonzero(f)
        feet_in += np.count_nonzero(f & m)
        g = drawn_gaps(truth, top) & ~drawn
        n, k = np.count_nonzero(g), np.count_nonzero(g & m)
        gap, gap_kept = gap + n, gap_kept + k
        if n >= (APART / 4 * heights[i]) ** 2:
            gap_frames += 1
            gaps_kept += k > GAP_KEPT * n
    return on, on_in, off, feet_in / max(1, feet), gap_kept / max(1, gap), gap_frames, gaps_kept, frames


def _baked_alphas(footage, keep, **kw) -> tuple[dict, dict, float]:
    """The default clean-up's alpha (and its box) with a PersonScorer of ``kw`` on the frames
    ``keep``, streamed over every frame up to the last kept one, as a bake does (the closer look's
    schedule sees the frames a bake would); and the share of frames the closer look ran on."""
    alphas, boxes, previous = {}, {}, None
    last = max(keep)
    scorer = PersonScorer(**kw)
    frames = (f for i, f in enumerate(footage) if i <= last)
    for i, (frame, score) in enumerate(scorer.stream(frames)):
        m = clean_mask(score, SETTINGS, previous)
        if m.bbox is not None:
            previous = (m.bbox[0] + m.bbox[2] / 2, m.bbox[1] + m.bbox[3] / 2)
        if i in keep:
            alphas[i], boxes[i] = m.full("alpha"), m.bbox
    lower = scorer.matter._lower
    return alphas, boxes, (lower.looks / max(1, lower.frames) if lower is not None else 0.0)


def _feet_variants(rows: str | None):
    """The rows of FEET_VARIANTS that ``--feet-rows`` names (1-based, comma-separated; None: all).
    Table 7 finds the skeleton on its first row's boxes, so its rows keep the whole-body pass first."""
    if rows is None:
        return FEET_VARIANTS
    picked = sorted({int(v) for v in rows.split(",")})
    if not picked or picked[0] < 1 or picked[-1] > len(FEET_VARIANTS):
        raise SystemExit(f"--feet-rows takes row numbers 1 to {len(FEET_VARIANTS)}, got {rows!r}")
    return tuple(FEET_VARIANTS[i - 1] for i in picked)


def feet_table(quick: bool, rows: str | None = None) -> None:
    from peopletex.bake.footage import Roi
    from peopletex.bake.pose import PoseModel

    print("\n== 7. the feet: heel/toe landmarks in the matte, the gap between the legs kept, hand-drawn truth")
    print(f"   (BlazePose on the before-matte's box every {POSE_STEP} frames; heel and toe points 29-32 of "
          f"visibility over 0.5 in the matte when alpha > 127 within {NEAR_PX} px; a gap where ankles or "
          f"knees lie over {APART:.0%} of the height apart, kept when its midpoint has alpha > 127; IoU of "
          "alpha > 127 with the hand-drawn legs and feet, on and below each drawing's top row)")
    print("   (on the drawn frames: of the midpoints, those the drawing has as background, and of them those kept)")
    print(f"  {'clip':30s} {'matte':48s} {'heel/toe in':>11s} {'gap kept':>9s} {'gaps':>5s} "
          f"{'hand IoU':>9s} {'points':>7s} {'drawn':>6s} {'looked':>7s} {'drawn gaps kept':>16s}")
    pose_model = PoseModel()
    for name, roi in FEET_CLIPS[:2] if quick else FEET_CLIPS:
        path = SHARED / "footage" / name
        if not path.exists():
            continue
        footage = open_footage(str(path), roi=Roi.parse(roi) if roi else None)
        n = len(footage)
        first = next(iter(footage))
        truths = hand_masks(name, first.shape[:2])
        keep = set(range(0, n, POSE_STEP)) | set(truths)
        poses, heights = None, {}
        for label, kw in ((FEET_VARIANTS[0],) + tuple(v for v in _feet_variants(rows) if v != FEET_VARIANTS[0])):
            alphas, boxes, looked = _baked_alphas(footage, keep, **kw)
            if poses is None:  # the skeleton on the before-matte's boxes, the same points for every row
                poses = {}
                for i, frame in enumerate(footage):
                    if i in keep and boxes.get(i) is not None:
                        p = pose_model(frame, boxes[i])
                        if p.presence >= 0.5:
                            poses[i], heights[i] = p.landmarks, boxes[i][3]
            hit, kept, gaps, hand, points, drawn, bg, bg_kept, mids = _feet_figures(alphas, poses, heights, truths)
            print(f"  {name + (' roi' if roi else ''):30s} {label:48s} {hit:11.1%} {kept:9.1%} {gaps:5d} "
                  f"{hand:9.3f} {points:7d} {drawn:6d} {looked:7.0%} {f'{bg_kept}/{bg} of {mids}':>16s}",
                  flush=True)
            on, on_in, off, feet_in, gap_kept, gap_frames, gaps_kept, judged = _drawn_judge(alphas, poses, heights,
                                                                                       truths)
            if judged:
                print(f"  {'':30s}   judged by the drawings ({judged} frames): heel/toe on the drawn foot in the "
                      f"matte {on_in / max(1, on):.1%} ({on_in}/{on}; {off} points off it), drawn feet in the "
                      f"matte {feet_in:.1%}, inside of the drawn gaps kept {gap_kept:.1%}, gaps kept "
                      f"{gaps_kept}/{gap_frames} frames", flush=True)


class _LookLog:
    """Stands in for a PersonMatter's closer look (``matter._lower``) and notes, for each frame it is
    called on (by the frame's id: the stream hands the same frame object on), the whole-body
    probability it was given, its origin, the crop it looked at and whether the model ran."""

    def __init__(self, inner):
        self.inner, self.log = inner, {}

    def __getattr__(self, name):
        return getattr(self.inner, name)

    def __call__(self, frame, prob, origin):
        looks = self.inner.looks
        out = self.inner(frame, prob, origin)
        self.log[id(frame)] = (prob.copy(), origin, self.inner._crop, self.inner.looks > looks)
        return out


MISS_CAUSES = ("the landmark off the foot, by the hand drawing", "the foot at the frame's edge",
               "the leg dropped by both passes, the foot outside the closer look's crop",
               "motion blur", "the shoe cut by the matte, 3 to 6 px out", "the shoe cut by the matte, further")
EDGE = 0.02  # a point within this share of the height of the frame's edge is at the edge
DROPPED = 0.05  # whole-body probability under which (within 5 px of a point) the leg is dropped
MOVING = 0.03  # a point moving over this share of the height a frame, before and after, is blurred


def _miss_cause(i, k, x, y, h, shape, truths, poses, whole, crop, alpha):
    """The cause a missed heel or toe point is sorted under (MISS_CAUSES, in that order of rules)."""
    H, W = shape
    if i in truths and y >= truths[i][0]:
        drawn = cv2.dilate(truths[i][1].view(np.uint8), cv2.getStructuringElement(
            cv2.MORPH_ELLIPSE, (2 * NEAR_PX + 1, 2 * NEAR_PX + 1)))
        if not drawn[y, x]:
            return MISS_CAUSES[0]
    if min(x, W - 1 - x, H - 1 - y) < EDGE * h:
        return MISS_CAUSES[1]
    outside = crop is None or not (crop.x <= x < crop.x + crop.side and crop.y <= y < crop.y + crop.side)
    if outside and (whole is None or whole[max(0, y - 5) : y + 6, max(0, x - 5) : x + 6].max(initial=0) < DROPPED):
        return MISS_CAUSES[2]
    moves = [np.hypot(*(poses[j][k, :2] - (x, y))) / POSE_STEP / h for j in (i - POSE_STEP, i + POSE_STEP)
             if j in poses and np.isfinite(poses[j][k, 0])]
    if len(moves) == 2 and min(moves) > MOVING:
        return MISS_CAUSES[3]
    far = cv2.distanceTransform((alpha <= 127).view(np.uint8), cv2.DIST_L2, 5)[y, x]
    return MISS_CAUSES[4] if far <= 2 * NEAR_PX else MISS_CAUSES[5]


def feet_misses_table(quick: bool) -> None:
    """The heel and toe points outside the default matte, sorted by cause (docs/baking.md: "Where the
    heel and toe points fall outside"), on table 7's frames and skeleton; beside them, the stage each
    was lost at."""
    from peopletex.bake.footage import Roi
    from peopletex.bake.pose import PoseModel

    print("\n== 7c. the heel and toe points outside the default matte, sorted by cause (rules in this order)")
    pose_model = PoseModel()
    clips = [c for c in FEET_CLIPS if c[0] in ("walk_wall.mp4", "group_exercise.avi")]
    for name, roi in clips[:1] if quick else clips:
        path = SHARED / "footage" / name
        if not path.exists():
            continue
        footage = open_footage(str(path), roi=Roi.parse(roi) if roi else None)
        first = next(iter(footage))
        truths = hand_masks(name, first.shape[:2])
        keep = set(range(0, len(footage), POSE_STEP)) | set(truths)
        base, boxes, _ = _baked_alphas(footage, keep, **FEET_VARIANTS[0][1])
        poses, heights = {}, {}
        for i, frame in enumerate(footage):
            if i in keep and boxes.get(i) is not None:
                p = pose_model(frame, boxes[i])
                if p.presence >= 0.5:
                    poses[i], heights[i] = p.landmarks, boxes[i][3]
        scorer = PersonScorer()
        scorer.prepare()
        log = scorer.matter._lower = _LookLog(scorer.matter._lower)
        counts = dict.fromkeys(MISS_CAUSES, 0)
        points = misses = in_whole = ran = in_score = 0
        previous = None
        frames = (f for i, f in enumerate(footage) if i <= max(keep))
        disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * NEAR_PX + 1, 2 * NEAR_PX + 1))
        for i, (frame, score) in enumerate(scorer.stream(frames)):
            m = clean_mask(score, SETTINGS, previous)
            if m.bbox is not None:
                previous = (m.bbox[0] + m.bbox[2] / 2, m.bbox[1] + m.bbox[3] / 2)
            seen = log.log.pop(id(frame), None)
            if i not in poses:
                continue
            alpha = m.full("alpha")
            near = cv2.dilate((alpha > 127).view(np.uint8), disc)
            h, w = alpha.shape
            whole, crop, looked = None, None, False
            if seen is not None:
                prob, (ox, oy), crop, looked = seen
                whole = np.zeros((h, w), np.float32)
                whole[oy : oy + prob.shape[0], ox : ox + prob.shape[1]] = prob
            for k in range(29, 33):
                x, y, v = poses[i][k]
                if not (np.isfinite(x) and v > 0.5 and 0 <= x < w and 0 <= y < h):
                    continue
                points += 1
                x, y = int(x), int(y)
                if near[y, x]:
                    continue
                misses += 1
                counts[_miss_cause(i, k, x, y, heights[i], (h, w), truths, poses, whole, crop, alpha)] += 1
                in_whole += bool(cv2.dilate((base[i] > 127).view(np.uint8), disc)[y, x])
                ran += looked
                in_score += bool(cv2.dilate((score > 0.5).view(np.uint8), disc)[y, x])
        label = name + (" roi" if roi else "")
        print(f"  {label}: {misses} of {points} points outside the matte", flush=True)
        for cause, n in counts.items():
            print(f"    {n:5d}  {cause}")
        print(f"    of them: in the whole-body pass's matte alone {in_whole}, the closer look ran on the "
              f"frame for {ran} (waited or reused its last look for {misses - ran}), the score over 0.5 "
              f"within {NEAR_PX} px for {in_score} (the clean-up dropped them)", flush=True)


def feet_generated_table(quick: bool, rows: str | None = None) -> None:
    """The same figures on generated footage, where the truth is known: the ankles drawn (their
    joints) stand for the heel and toe points, and the true matte's legs for the hand-drawn ones."""
    print("\n== 7b. the feet on generated footage (report clips; the ankle joints in the matte, the gap "
          "between ankles or knees kept where the truth there is background, IoU with the true matte "
          "below the hips)")
    print(f"  {'clip':40s} {'matte':48s} {'ankles in':>10s} {'gap kept':>9s} {'gaps':>5s} {'legs IoU':>9s} "
          f"{'looked':>7s}")
    specs = REPORT[:3] if quick else REPORT
    specs = [(bg, size, seed, noise, None) for bg, size, seed, noise in specs] + [
        ("textured", (640, 360), 141, 3.0, [("idle", 10, 1.0, -0.25), ("kick", 40, 1.0, -0.25),
                                            ("idle", 50, 1.0, 0.25), ("march", 40, 1.0, 0.25),
                                            ("idle", 40, 1.0, 0.0), ("jump", 40, 1.0, 0.0)]),
        ("plain", (480, 270), 142, 2.0, [("squat", 40, 1.0, 0.0), ("idle", 50, 1.0, -0.25),
                                         ("kick", 40, 1.0, -0.25), ("idle", 50, 1.0, 0.2)])]
    disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * NEAR_PX + 1, 2 * NEAR_PX + 1))
    for bg, size, seed, noise, script in specs:
        kw = dict(size=size, seed=seed, background=bg, noise=noise)
        fp = generate(script=script, **kw) if script else generate(n_frames=90, **kw)
        label = f"{bg} {size[0]}x{size[1]} seed {seed}" + (" (legs move)" if script else "")
        keep = set(range(2, len(fp), 4))
        for vname, vkw in _feet_variants(rows):
            alphas, _, looked = _baked_alphas(fp, keep, **vkw)
            hits = points = kept = gaps = 0
            ious = []
            for i in sorted(keep):
                a = alphas.get(i)
                truth = fp.mask(i) > 127
                j = fp.joints(i)
                if a is None:
                    a = np.zeros(truth.shape, np.uint8)
                h, w = a.shape
                near = cv2.dilate((a > 127).view(np.uint8), disc)
                for k in ("ankle_l", "ankle_r"):
                    x, y = j[k]
                    if 0 <= x < w and 0 <= y < h:
                        points += 1
                        hits += bool(near[int(y), int(x)])
                rows = np.flatnonzero(truth.any(axis=1))
                height = rows[-1] - rows[0] + 1 if rows.size else 1
                mids = []
                for l, r in (("ankle_l", "ankle_r"), ("knee_l", "knee_r")):
                    pl, pr = np.array(j[l]), np.array(j[r])
                    if np.hypot(*(pl - pr)) > APART * height:
                        x, y = (pl + pr) / 2
                        if 0 <= x < w and 0 <= y < h and not truth[int(y), int(x)]:
                            mids.append((x, y))
                if mids:
                    gaps += 1
                    kept += any(a[int(y), int(x)] > 127 for x, y in mids)
                top = int(min(j["hip_l"][1], j["hip_r"][1]))
                m, t = a[top:] > 127, truth[top:]
                ious.append((m & t).sum() / max(1, (m | t).sum()))
            print(f"  {label:40s} {vname:48s} {hits / max(1, points):10.1%} {kept / max(1, gaps):9.1%} "
                  f"{gaps:5d} {np.mean(ious):9.3f} {looked:7.0%}", flush=True)


def feet_speed_table(quick: bool, rows: str | None = None) -> None:
    """The matte's cost at 640x360 with and without the closer look and the pocket cut: the scorer's
    two threads and the clean-up, as the bake's segment stage runs them (no decoding: the frames are
    in memory), alternated, best of three. Beside the wall-clock rate, the CPU time a frame takes
    over all the process's threads, which a machine shared with other work disturbs less."""
    import time

    print("\n== 8. speed at 640x360: the learned matte's stream and clean-up (best of 3, alternated):"
          " frames/s by the wall clock, and CPU ms a frame over all threads")
    clips = [("generated 640x360, textured, seed 7", list(generate(n_frames=150, size=(640, 360), seed=7,
                                                                     background="textured")))]
    real = SHARED / "footage" / "lateral_raise.mp4"
    if real.exists():
        clips.append(("lateral_raise.mp4 scaled to 640x360",
                      [cv2.resize(f[..., :3], (640, 360), interpolation=cv2.INTER_AREA)
                       for f in open_footage(str(real), end=150)]))
    walk = SHARED / "footage" / "walk_wall.mp4"
    if walk.exists():
        clips.append(("walk_wall.mp4 30-180 scaled to 640x360",
                      [cv2.resize(f[..., :3], (640, 360), interpolation=cv2.INTER_AREA)
                       for f in open_footage(str(walk), start=30, end=180)]))
    print(f"  {'clip':38s} {'matte':48s} {'frames/s':>9s} {'CPU ms/frame':>13s} {'CPU / the first':>16s}")
    variants = _feet_variants(rows)
    for label, frames in clips[:1] if quick else clips:
        rate = {name: 0.0 for name, _ in variants}
        cpu = {name: float("inf") for name, _ in variants}
        for _ in range(3):
            for name, kw in variants:
                scorer = PersonScorer(**kw)
                scorer.prepare()
                t, c = time.perf_counter(), time.process_time()
                previous = None
                for frame, score in scorer.stream(iter(frames)):
                    m = clean_mask(score, SETTINGS, previous)
                    if m.bbox is not None:
                        previous = (m.bbox[0] + m.bbox[2] / 2, m.bbox[1] + m.bbox[3] / 2)
                rate[name] = max(rate[name], len(frames) / (time.perf_counter() - t))
                cpu[name] = min(cpu[name], (time.process_time() - c) / len(frames) * 1e3)
        first = cpu[variants[0][0]]
        for name, _ in variants:
            print(f"  {label:38s} {name:48s} {rate[name]:9.1f} {cpu[name]:13.1f} {cpu[name] / first:16.2f}",
                  flush=True)


def _clip_640(name: str, cache: Path) -> Path | None:
    """A shared clip scaled to 640x360 (kept in ``cache``), or None where the clip is not there."""
    real = SHARED / "footage" / name
    if not real.exists():
        return None
    small = cache / f"{Path(name).stem}_640x360.mp4"
    if not small.exists():
        cap = cv2.VideoCapture(str(real))
        fps = cap.get(cv2.CAP_PROP_FPS) or 30.0
        out = cv2.VideoWriter(str(small), cv2.VideoWriter_fourcc(*"mp4v"), fps, (640, 360))
        while True:
            ok, f = cap.read()
            if not ok:
                break
            out.write(cv2.resize(f, (640, 360), interpolation=cv2.INTER_AREA))
        out.release()
    return small


def segment_stage_table(quick: bool) -> None:
    """The per-frame pass of ``--segment person`` at 640x360 as a bake runs it, in this process
    (one chunk of up to 600 frames: the bake runs a clip of that length in one process), with the
    CPU each of its threads takes: pass 1's (the find thread), pass 2's (the matte thread), the
    matte stage's helper (the frame's own work and the look made ahead), the clean-up, features
    and crops (the main thread) and the rest (decoding, OpenCV's own threads)."""
    import hashlib
    import os
    import threading
    import time

    from peopletex import asset_format
    from peopletex.asset_format.writer import _DEFAULT_QUALITY
    from peopletex.bake import frame_pass as fpm
    from peopletex.bake import person_matte as pm

    cache = Path(tempfile.gettempdir()) / "peopletex-bench"
    cache.mkdir(parents=True, exist_ok=True)
    gen = cache / "person_900_640x360.mp4"  # bench/bake.py's clip, the same seed
    if not gen.exists():
        write_video(generate(n_frames=900, size=(640, 360), seed=7, background="textured"), str(gen))
    clips = [("generated, textured plate", gen, 600)]
    for name in ("lateral_raise.mp4", "walk_wall.mp4"):
        path = _clip_640(name, cache)
        if path is not None:
            clips.append((f"{name} scaled to 640x360", path, 600))
    took: dict[str, float] = {}
    lock = threading.Lock()

    def timed(fn, key, thread=None):
        def run(*a, **kw):
            if thread is not None and not threading.current_thread().name.startswith(thread):
                return fn(*a, **kw)  # made on the caller's own thread: counted there
            t = time.thread_time()
            try:
                return fn(*a, **kw)
            finally:
                with lock:
                    took[key] = took.get(key, 0.0) + time.thread_time() - t
        return run

    pm.PersonFinder.__call__ = timed(pm.PersonFinder.__call__, "find")
    pm.PersonMatter.__call__ = timed(pm.PersonMatter.__call__, "matte")
    for name in ("_prepare", "_ahead"):  # the helper thread's work, where the code has one
        if hasattr(pm.PersonMatter, name):
            setattr(pm.PersonMatter, name, timed(getattr(pm.PersonMatter, name), "helper", "peopletex-matte-ahead"))
    print("\n== 9. the segment stage at 640x360 (--segment person, the default matte), in one process: "
          f"{Path(pm.__file__).parents[1]}")
    print(f"  {'clip':32s} {'frames':>6s} {'frames/s':>9s} {'CPU ms':>7s} {'cores':>6s} {'find':>6s} {'matte':>6s} "
          f"{'helper':>7s} {'main':>6s} {'rest':>6s} {'ahead kept':>11s} {'load':>5s}  crops")
    for label, path, most in clips[:1] if quick else clips:
        footage = open_footage(str(path))
        footage = footage.window(0, min(len(footage), most))
        n = len(footage)
        scorer = make_scorer("person", footage, settings=SETTINGS)
        scorer.prepare(footage)
        digest = hashlib.sha1()
        job = fpm.Chunk(footage, 0, 0, scorer, SETTINGS, 4, False, asset_format.DEFAULT_ENCODING,
                        _DEFAULT_QUALITY[asset_format.DEFAULT_ENCODING], frozenset(), max(1, n // 48))
        took.clear()
        load = os.getloadavg()[0]
        t, c, m = time.perf_counter(), time.process_time(), time.thread_time()
        got = fpm.run_chunk(job)
        wall, cpu, main = time.perf_counter() - t, time.process_time() - c, time.thread_time() - m
        for chunk, _ in got.frames:
            digest.update(chunk)
        rest = cpu - main - sum(took.values())
        kept = getattr(scorer.matter, "looked_ahead", None)
        print(f"  {label:32s} {n:6d} {n / wall:9.1f} {cpu / n * 1e3:7.1f} {cpu / wall:6.2f} "
              f"{took.get('find', 0) / n * 1e3:6.1f} {took.get('matte', 0) / n * 1e3:6.1f} "
              f"{took.get('helper', 0) / n * 1e3:7.1f} {main / n * 1e3:6.1f} {rest / n * 1e3:6.1f} "
              f"{'-' if kept is None else f'{kept / n:.0%}':>11s} {load:5.2f}  {digest.hexdigest()[:10]}",
              flush=True)
    nets = [Model(), Model()]
    img = np.zeros((256, 256, 3), np.uint8)
    reps = 100

    def run(net):
        for _ in range(reps):
            net(img)

    load = os.getloadavg()[0]
    t = time.perf_counter()
    threads = [threading.Thread(target=run, args=(net,)) for net in nets]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    print(f"  the model alone, two passes a frame on two threads: {reps / (time.perf_counter() - t):.1f} frames/s "
          f"(load {load:.2f})")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="fewer clips")
    ap.add_argument("--only", choices=("refine", "flicker", "auto", "check", "real", "scale", "feet",
                                                 "feet-generated", "feet-speed", "feet-misses", "segment-stage"))
    ap.add_argument("--tune", action="store_true", help="the refinement table on the tuning clips")
    ap.add_argument("--feet-rows", help="tables 7, 7b and 8: only these rows, by number (e.g. 1,4; table 7 "
                    "always runs its first, whose boxes the skeleton is found on)")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        if args.only in (None, "refine"):
            refinement_table(args.quick, args.tune)
        if args.only in (None, "flicker"):
            flicker_table(args.quick)
        if args.only in (None, "auto"):
            auto_table(tmp, args.quick)
        if args.only in (None, "check"):
            check_table(tmp, args.quick)
        if args.only in (None, "real"):
            second_opinion_table(args.quick)
        if args.only in (None, "scale"):
            scale_table(args.quick)
        if args.only in (None, "feet"):
            feet_table(args.quick, args.feet_rows)
        if args.only in (None, "feet-generated"):
            feet_generated_table(args.quick, args.feet_rows)
        if args.only in (None, "feet-speed"):
            feet_speed_table(args.quick, args.feet_rows)
        if args.only in (None, "feet-misses"):
            feet_misses_table(args.quick)
        if args.only in (None, "segment-stage"):
            segment_stage_table(args.quick)
    return 0


if __name__ == "__main__":
    sys.exit(main())
