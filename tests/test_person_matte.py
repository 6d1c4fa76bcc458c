"""The learned person matte: accuracy on footage with known truth, its model file, auto's choice, the checks."""

from __future__ import annotations

import subprocess
import sys
import warnings
from pathlib import Path

import cv2
import numpy as np
import pytest

import peopletex
from peopletex.bake import models
from peopletex.bake.footage import open_footage
from peopletex.bake.matte import SegmentSettings, clean_mask
from peopletex.bake.matte_check import Sample, check_matte
from peopletex.bake.person_matte import parse_person
from peopletex.bake.person_scorer import PersonScorer
from peopletex.bake.pipeline import BakeWarning, bake
from peopletex.bake.segment import make_scorer
from peopletex.cli import main
from peopletex.sample_footage import generate, write_video
from peopletex.errors import BakeError

ROOT = Path(__file__).resolve().parents[1]


def iou(a, b) -> float:
    return float((a & b).sum() / max(1, (a | b).sum()))


def _bake(*args, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BakeWarning)
        return bake(*args, **kw)


@pytest.mark.parametrize("background,size,seed", [
    ("green", (320, 240), 11), ("plain", (320, 240), 12), ("textured", (320, 240), 13),
    ("textured", (480, 270), 14),
])
def test_learned_matte_matches_the_true_mask(background, size, seed):
    fp = generate(n_frames=120, size=size, seed=seed, background=background)
    scorer = PersonScorer()
    scores = []
    for i, (frame, score) in enumerate(scorer.stream(iter(fp))):
        if i % 10 == 5:
            matte = clean_mask(score, SegmentSettings())
            scores.append(iou(matte.full("mask"), fp.mask(i) > 127))
    assert min(scores) >= 0.8 and np.mean(scores) >= 0.9, scores


def test_threaded_stream_equals_one_frame_at_a_time_without_smoothing():
    fp = generate(n_frames=12, size=(160, 120), seed=4, background="plain")
    a, b = PersonScorer(), PersonScorer()
    a.prepare(), b.prepare()
    streamed = [s for _, s in a.stream(iter(fp))]
    # The stream smooths pass 1's boxes over a few frames; on a figure that
    # barely moves the crop is the same, so every score must agree closely.
    one_by_one = [b.score(f) for f in fp]
    assert len(streamed) == len(fp)
    for s, t in zip(streamed, one_by_one):
        assert np.abs(s - t).mean() < 0.01


def still_flicker(fp, steady: bool, frames: int) -> float:
    """Mean alpha change between frames on true-body pixels that did not move."""
    scorer = PersonScorer(steady=steady)
    prev_a = prev_m = None
    changes = []
    for i, (frame, score) in enumerate(scorer.stream(iter(fp[i] for i in range(frames)))):
        m = fp.mask(i) >= 250
        if prev_m is not None:
            inner = cv2.erode(m.view(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
            still = inner & prev_m  # body in both frames
            edge = still & ~cv2.erode(inner.view(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)
            changes.append(np.abs(score - prev_a)[edge].mean())
        prev_a, prev_m = score, m
    return float(np.mean(changes))


def test_steady_crop_and_blend_reduce_edge_flicker():
    fp = generate(n_frames=40, size=(320, 240), seed=21, background="textured",
                  script=[("idle", 40, 1.0, 0.0)])
    assert still_flicker(fp, True, 40) < 0.8 * still_flicker(fp, False, 40)


def test_model_ships_inside_the_package_with_its_licence(tmp_path):
    here = models.resources.files("peopletex.bake.models")
    for name in ("selfie_segmentation.tflite", "pose_landmark_full.tflite", "LICENSE", "NOTICE"):
        assert (here / name).is_file()
    assert "Apache License" in (here / "LICENSE").read_text()
    assert "MediaPipe" in (here / "NOTICE").read_text() and "pose_landmark_full" in (here / "NOTICE").read_text()
    # And an installed package (what a wheel holds: setuptools' build_py) carries them as package data.
    build = tmp_path / "lib"
    subprocess.run([sys.executable, "-c", "from setuptools import setup; setup()", "-q", "build_py",
                    "--build-lib", str(build)], cwd=ROOT, check=True, capture_output=True)
    for name in ("selfie_segmentation.tflite", "pose_landmark_full.tflite", "LICENSE", "NOTICE"):
        assert (build / "peopletex" / "bake" / "models" / name).is_file()
    data = (build / "peopletex" / "bake" / "models" / "selfie_segmentation.tflite").read_bytes()
    assert data == models.read_model("selfie_segmentation")


def test_corrupt_or_missing_model_is_a_clear_error(tmp_path, monkeypatch):
    good = models.read_model("selfie_segmentation")
    (tmp_path / "selfie_segmentation.tflite").write_bytes(good[:1000])
    with pytest.raises(BakeError, match="corrupt"):
        models.load_net("selfie_segmentation", tmp_path)
    flipped = bytearray(good)
    flipped[5000] ^= 0xFF
    (tmp_path / "selfie_segmentation.tflite").write_bytes(bytes(flipped))
    with pytest.raises(BakeError, match="corrupt"):
        models.load_net("selfie_segmentation", tmp_path)
    (tmp_path / "selfie_segmentation.tflite").unlink()
    with pytest.raises(BakeError, match="missing"):
        models.load_net("selfie_segmentation", tmp_path)
    with pytest.raises(BakeError, match="unknown model"):
        models.read_model("nope")
    # Through the command line: exit 2, one line, no asset.
    monkeypatch.setattr(models.resources, "files", lambda _: tmp_path)
    fp = generate(n_frames=80, size=(160, 120), seed=1, background="plain")
    video = str(write_video(fp, str(tmp_path / "clip.mp4")))
    assert main(["bake", video, "-o", str(tmp_path / "a.ptex"), "--segment", "person"]) == 2
    assert not (tmp_path / "a.ptex").exists()


def test_person_option_is_checked():
    assert parse_person(None) == "largest" and parse_person("center") == "centre"
    assert parse_person("12,30.5") == (12.0, 30.5)
    for bad in ("tallest", "1,2,3", "-1,4", "x,y"):
        with pytest.raises(BakeError, match="--person"):
            parse_person(bad)


def two_people(root: Path, n: int = 90) -> Path:
    """Two generated figures side by side (the right one a little smaller) on one textured plate."""
    left = generate(n_frames=n, size=(200, 240), seed=31, background="plain")
    right = generate(n_frames=n, size=(180, 216), seed=32, background="plain")
    plate = generate(n_frames=1, size=(400, 240), seed=33, background="textured").background
    root.mkdir()
    for i in range(n):
        frame = plate.copy().astype(np.float32)
        for fp, x, y in ((left, 0, 0), (right, 215, 24)):
            a = fp.mask(i).astype(np.float32)[..., None] / 255
            h, w = a.shape[:2]
            frame[y : y + h, x : x + w] = a * fp.frame(i) + (1 - a) * frame[y : y + h, x : x + w]
        cv2.imwrite(str(root / f"{i:04d}.png"), frame.astype(np.uint8))
    return root


def test_several_people_bake_the_largest_or_the_one_chosen_and_warn(tmp_path):
    clip = two_people(tmp_path / "two")
    r = _bake(str(clip), tmp_path / "a.ptex", segment="person", motif_length=20, motifs=2)
    assert any("in view" in w and "--person" in w for w in r.warnings)
    with peopletex.load(r.path) as a:
        assert np.median([a.placement(i).x + a.placement(i).w / 2 for i in range(a.frame_count)]) < 200
    r = _bake(str(clip), tmp_path / "b.ptex", segment="person", person="right", motif_length=20, motifs=2)
    with peopletex.load(r.path) as a:
        xs = [a.placement(i).x + a.placement(i).w / 2 for i in range(a.frame_count) if a.placement(i).w]
        assert np.median(xs) > 240


def test_default_bake_of_a_still_actor_uses_the_learned_matte(tmp_path):
    fp = generate(n_frames=240, size=(320, 240), seed=41, background="textured")  # never leaves the middle
    video = str(write_video(fp, str(tmp_path / "clip.mp4")))
    r = _bake(video, tmp_path / "a.ptex", motifs=3)
    assert r.segmentation.startswith("learned person matte")
    assert r.segmentation_chosen.startswith("auto chose the learned person matte: the median plate")
    assert r.matte_check.cover < 0.3 and not r.matte_check.problems
    with peopletex.load(r.path) as a:
        scores = []
        for i in range(10, 240, 23):
            p = a.placement(i)
            alpha = np.zeros((240, 320), np.uint8)
            alpha[p.y : p.y + p.h, p.x : p.x + p.w] = a.frame(i)[..., 3]
            scores.append(iou(alpha > 127, fp.mask(i) > 127))
    assert np.mean(scores) >= 0.9, scores


def test_auto_takes_a_median_plate_only_where_it_agrees_with_the_learned_matte(tmp_path):
    script = [("idle", 30, 1.0, -0.25), ("wave", 40, 1.0, -0.25), ("idle", 30, 1.0, 0.0),
              ("squat", 40, 1.0, 0.0), ("idle", 30, 1.0, 0.25), ("kick", 40, 1.0, 0.25)]
    fp = generate(size=(320, 240), seed=42, background="textured", script=script)
    write_video(fp, str(tmp_path / "cross") + "/")
    scorer = make_scorer("auto", open_footage(str(tmp_path / "cross")))
    assert scorer.name == "median" and "IoU" in scorer.chosen
    with pytest.raises(BakeError, match="--segment person"):  # an explicit median keeps refusing
        still = generate(n_frames=120, size=(320, 240), seed=43, background="plain")
        write_video(still, str(tmp_path / "still") + "/")
        footage = open_footage(str(tmp_path / "still"))
        make_scorer("median", footage).prepare(footage)


def test_a_matte_that_is_the_background_is_refused(tmp_path):
    fp = generate(n_frames=120, size=(320, 240), seed=44, background="textured")
    video = str(write_video(fp, str(tmp_path / "clip.mp4")))
    # A colour range that takes in the whole scene: the "person" is the background.
    with pytest.raises(BakeError, match="not a person"):
        _bake(video, tmp_path / "a.ptex", segment="color", color="0,0,0:180,255,255")
    assert not (tmp_path / "a.ptex").exists()
    assert main(["bake", video, "-o", str(tmp_path / "a.ptex"), "--segment", "color",
                 "--color", "0,0,0:180,255,255"]) == 2


def test_matte_check_verdicts():
    h, w = 60, 80
    person = np.zeros((h, w), bool)
    person[10:50, 30:45] = True
    half = person.copy()
    half[30:, :] = False
    scene = np.ones((h, w), bool)
    frame = np.zeros((h, w, 3), np.uint8)
    heights = np.full(12, 40.0)
    ok = check_matte([Sample(i, frame, person, person) for i in range(12)], heights, False)
    assert ok.iou == 1.0 and not ok.problems and not ok.refuse
    partial = check_matte([Sample(i, frame, half, person) for i in range(12)], heights, False)
    # Half the person, nothing else: a warning (parts missing), not a refusal.
    assert 0.3 < partial.iou < 0.7 and partial.inside == 1.0 and partial.problems and not partial.refuse
    bad = check_matte([Sample(i, frame, scene, person) for i in range(12)], heights, False)
    assert bad.refuse and bad.inside < 0.2 and any("background is cut" in p for p in bad.problems)
    unsteady = check_matte([Sample(i, frame, person, person) for i in range(12)],
                           np.r_[np.full(6, 10.0), np.full(6, 40.0)], False)
    assert any("height" in p for p in unsteady.problems)
    fist = np.zeros((h, w), bool)
    fist[10:14, 30:34] = True
    lost = check_matte([Sample(i, frame, fist, person) for i in range(12)], heights, False)
    assert lost.refuse and lost.inside == 1.0 and any("person is lost" in p for p in lost.problems)
    lonely = check_matte([Sample(i, frame, person if i < 3 else np.zeros_like(person)) for i in range(12)],
                         heights, True)
    assert lonely.iou is None and any("only 25%" in p for p in lonely.problems)


def test_guided_refinement_brings_the_edge_closer_to_the_truth():
    fp = generate(n_frames=60, size=(480, 360), seed=51, background="textured")
    errors = {}
    for refine in ("none", "guided"):
        scorer = PersonScorer(refine=refine, steady=False)
        err = []
        for i, (frame, score) in enumerate(scorer.stream(iter(fp))):
            if i % 6 == 3:
                alpha = clean_mask(score, SegmentSettings()).full("alpha").astype(np.float32)
                truth = fp.mask(i).astype(np.float32)
                band = cv2.dilate(((truth > 0) & (truth < 255)).view(np.uint8), np.ones((5, 5), np.uint8)) > 0
                err.append(np.abs(alpha - truth)[band].mean())
        errors[refine] = np.mean(err)
    assert errors["guided"] < 0.97 * errors["none"], errors


def test_edge_colour_is_decontaminated_without_a_plate():
    h, w = 40, 40
    person, wall = np.array([40, 60, 200], np.float32), np.array([230, 230, 230], np.float32)
    a = np.zeros((h, w), np.float32)
    a[10:30, 10:30] = 1.0
    a[10:30, 30] = 0.5  # a soft right edge, half wall
    colour = (a[..., None] * person + (1 - a[..., None]) * wall).round().astype(np.uint8)
    alpha = (a * 255).round().astype(np.uint8)
    out, kept = PersonScorer().finish_frame(colour, alpha, (0, 0))
    assert (kept == alpha).all()
    edge = out[20, 30].astype(np.float32)
    assert np.abs(edge - person).max() < 12  # the wall's half taken out
    assert np.abs(colour[20, 30].astype(np.float32) - person).max() > 60
    assert (out[20, 15] == colour[20, 15]).all()  # opaque pixels unchanged


def _soft_crop(rng, h, w):
    """A crop with a person-like blob, a soft edge of every alpha and transparent surroundings."""
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    r = np.hypot((xx - w * rng.uniform(0.3, 0.7)) / (w * 0.35), (yy - h * 0.5) / (h * 0.45))
    alpha = (np.clip((1.0 - r) * rng.uniform(3, 12), 0, 1) * 255).round().astype(np.uint8)
    alpha[rng.random((h, w)) < 0.02] = rng.integers(0, 256)  # stray values anywhere, the border too
    colour = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
    return colour, alpha


@pytest.mark.parametrize("h,w", [(1, 1), (3, 40), (9, 5), (40, 31), (120, 64)])
def test_edge_decontamination_matches_the_whole_crop_reference(h, w):
    from reference_matting import decontaminate_reference, local_background_reference

    from peopletex.bake.background_subtraction import decontaminate

    rng = np.random.default_rng(h * 1000 + w)
    for _ in range(4):
        colour, alpha = _soft_crop(rng, h, w)
        plate = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
        # With a plate the edge pixels go through the same float32 arithmetic: the same bytes.
        assert (decontaminate(colour, alpha, plate) == decontaminate_reference(colour, alpha, plate)).all()
        # Without one, the window means come from whole-number box sums instead of normalised
        # float box filters: the same to float rounding, so at most one level apart after the unmixing.
        out, _ = PersonScorer().finish_frame(colour, alpha, (0, 0))
        ref = decontaminate_reference(colour, alpha, local_background_reference(colour, alpha))
        diff = np.abs(out.astype(int) - ref)
        assert diff.max() <= 1 and (diff > 0).mean() < 0.01
        edge = (alpha >= 13) & (alpha <= 254)
        assert (out[~edge] == colour[~edge]).all()  # only the soft edge changes


@pytest.mark.parametrize("h,w", [(1, 1), (3, 40), (9, 5), (40, 31), (120, 64), (13, 13)])
def test_the_edge_and_its_window_means_are_the_integral_images(h, w):
    """The edge's pixels in np.nonzero's order, and the window means from box sums the same floats
    as from integral images of the mirrored crop, for crops smaller than the window too."""
    from reference_matting import edge_pixels_reference, window_means_reference

    from peopletex.bake.background_subtraction import edge_pixels, local_background

    rng = np.random.default_rng(h * 7 + w)
    for _ in range(6):
        colour, alpha = _soft_crop(rng, h, w)
        rows, cols = edge_pixels(alpha)
        want_rows, want_cols = edge_pixels_reference(alpha)
        assert np.array_equal(rows, want_rows) and np.array_equal(cols, want_cols)
        every = np.indices((h, w)).reshape(2, -1)
        for r, c in ((rows, cols), (every[0], every[1])):
            assert np.array_equal(local_background(colour, alpha, r, c), window_means_reference(colour, alpha, r, c))
    rows, cols = edge_pixels(np.zeros((4, 5), np.uint8))
    assert rows.size == cols.size == 0


@pytest.mark.parametrize("h,w,r", [(7, 9, 2), (40, 33, 3), (64, 80, 6)])
def test_the_guided_filter_at_full_scale_is_opencvs(h, w, r):
    from peopletex.bake.guided_filter import guided_filter

    rng = np.random.default_rng(h + w + r)
    guide = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
    src = rng.random((h, w), dtype=np.float32)
    eps = 0.005 * 255 * 255
    ref = cv2.ximgproc.guidedFilter(guide, src, r, eps)
    np.testing.assert_allclose(guided_filter(guide, src, r, eps, 1), ref, atol=1e-5)


def test_the_reduced_guided_filter_keeps_the_edge_of_the_exact_one():
    from peopletex.bake.guided_filter import reduction
    from peopletex.bake.person_matte import guided_refine

    # A soft-edged figure on a textured wall, its probability a blurred, shifted copy of the truth.
    rng = np.random.default_rng(5)
    h, w = 240, 200
    yy, xx = np.mgrid[0:h, 0:w]
    truth = ((np.abs(xx - 100) < 40 + 10 * np.sin(yy / 17)) & (yy > 30)).astype(np.float32)
    guide = (truth[..., None] * [60, 90, 200] + (1 - truth[..., None]) * rng.integers(120, 230, (h, w, 3)))
    guide = cv2.GaussianBlur(guide.astype(np.uint8), (0, 0), 1.0)
    prob = cv2.GaussianBlur(np.roll(truth, 3, axis=1), (0, 0), 4.0)
    exact = guided_refine(guide, prob, 12, scale=1)
    fast = guided_refine(guide, prob, 12, scale=4)
    assert reduction(12, 4) == 4 and reduction(5, 4) == 2 and reduction(3, 4) == 1
    assert np.abs(fast - exact).mean() < 0.01
    iou = ((fast > 0.5) & (exact > 0.5)).sum() / ((fast > 0.5) | (exact > 0.5)).sum()
    assert iou > 0.98
    # As far from the truth as the exact filter, give or take 5 %.
    err_exact, err_fast = (np.abs(x - truth).mean() for x in (exact, fast))
    assert err_fast < 1.05 * err_exact


@pytest.mark.parametrize("w,h", [(1280, 720), (720, 1280), (3840, 2160), (1280, 1280), (640, 360), (1285, 720),
                                 (1290, 725), (200, 150), (256, 100), (360, 640), (960, 540), (480, 270),
                                 (1920, 1080), (320, 240), (854, 480), (640, 480), (300, 300)])
def test_the_finders_square_is_the_padded_frame_shrunk(w, h):
    """Shrinking the frame alone onto black, where the bands are whole cells, gives the pixels
    that padding the frame to a square and shrinking that gives (and so does the fallback)."""
    from peopletex.bake.person_matte import model_square

    rng = np.random.default_rng(w * 3 + h)
    frame = rng.integers(0, 256, (h, w, 4), np.uint8)  # a fourth channel is left out
    s, side = max(h, w), 256
    x0, y0 = (s - w) // 2, (s - h) // 2
    square = cv2.copyMakeBorder(np.ascontiguousarray(frame[..., :3]), y0, s - h - y0, x0, s - w - x0,
                                cv2.BORDER_CONSTANT, value=(0, 0, 0))
    want = cv2.resize(square, (side, side), interpolation=cv2.INTER_AREA if s > side else cv2.INTER_LINEAR)
    got = model_square(frame, side)
    assert got.shape == (side, side, 3) and np.array_equal(got, want)


def test_a_find_pass_that_sees_only_the_torso_keeps_the_whole_person():
    # Under raised arms the find pass at times sees only the upper body; its box lies inside the
    # last matte's, which then keeps the legs in the crop (a box overlap alone lost them).
    from peopletex.bake.person_matte import Found, Model, Person, PersonFinder, PersonMatter

    fp = generate(n_frames=6, size=(320, 240), seed=63, background="plain")
    finder, matter = PersonFinder(Model()), PersonMatter(Model())
    for i in range(5):
        whole = matter(finder(fp[i]))
    rows = np.flatnonzero((whole.prob > 0.5).any(axis=1))
    found = finder(fp[5])
    x, y, w, h = found.person.box
    torso = Person((x + int(0.2 * w), y, int(0.6 * w), int(0.25 * h)), found.person.area, found.person.centre)
    assert matter._box is not None
    out = matter(Found(fp[5], torso))
    kept = np.flatnonzero((out.full() > 0.5).any(axis=1))
    assert kept[-1] - kept[0] >= 0.9 * (rows[-1] - rows[0]), "the legs were lost with the find pass's box"
