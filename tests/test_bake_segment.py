"""People extraction (paper section 2.1): every segmentation mode against known masks."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from peopletex.bake.footage import Roi, open_footage
from peopletex.bake.matte import SegmentSettings, clean_mask
from peopletex.bake.segment import make_scorer
from peopletex.sample_footage import generate, write_video
from peopletex.errors import BakeError

SIZE = (320, 240)
# The figure crosses the frame: no pixel is covered for most of the clip, so a
# temporal median or an adaptive model can learn the empty scene.
CROSSING = [("idle", 30, 1.0, -0.25), ("wave", 40, 1.0, -0.25), ("idle", 30, 1.0, 0.0),
            ("squat", 40, 1.0, 0.0), ("idle", 30, 1.0, 0.25), ("kick", 40, 1.0, 0.25)]


def iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / max(1, (a | b).sum()))


def mean_iou(footage_dir, truth, mode, frames=range(5, 200, 15), **kw):
    fp = open_footage(str(footage_dir))
    scorer = make_scorer(mode, fp, **kw)
    scorer.prepare(fp)
    settings = SegmentSettings()
    all_frames = list(fp)
    scores, previous = [], None
    for i in frames:
        matte = clean_mask(scorer.score(all_frames[i]), settings, previous)
        assert matte.bbox is not None, f"no person found in frame {i} by {mode}"
        scores.append(iou(matte.full("mask"), truth.mask(i) > 127))
    return float(np.mean(scores)), scorer


def walking_clip(root, n=50, speed=3):
    """The figure pasted onto a textured plate, crossing it at ``speed`` px a frame, with its mask."""
    fp = generate(n_frames=n, size=(160, 240), seed=2, background="green")
    plate = generate(n_frames=1, size=SIZE, seed=5, background="textured").background
    root.mkdir()
    masks = []
    for i in range(n):
        frame = plate.copy()
        a = fp.mask(i).astype(np.float32)[..., None] / 255.0
        x = 10 + speed * i
        region = frame[:, x : x + 160].astype(np.float32)
        frame[:, x : x + 160] = (a * fp.frame(i) + (1 - a) * region).astype(np.uint8)
        m = np.zeros(SIZE[::-1], bool)
        m[:, x : x + 160] = fp.mask(i) > 127
        masks.append(m)
        cv2.imwrite(str(root / f"{i:04d}.png"), frame)
    return masks


@pytest.fixture(scope="module")
def clips(tmp_path_factory):
    root = tmp_path_factory.mktemp("clips")
    out = {}
    for bg in ("green", "plain", "textured"):
        fp = generate(size=SIZE, seed=3, background=bg, script=CROSSING)
        write_video(fp, str(root / bg) + "/")
        out[bg] = (root / bg, fp)
    fp = generate(size=SIZE, seed=3, background="textured", script=CROSSING)
    write_video(fp, str(root / "rgba") + "/", alpha=True)
    out["rgba"] = (root / "rgba", fp)
    return out


def test_chroma_key_on_green_screen(clips):
    d, fp = clips["green"]
    score, scorer = mean_iou(d, fp, "chroma")
    assert score > 0.9
    assert "green" in scorer.description


def test_chroma_removes_green_spill():
    frame = np.full((20, 20, 3), (40, 200, 40), np.uint8)
    frame[5:15, 5:15] = (90, 160, 120)  # a person pixel tinted by the screen
    fp_scorer = make_scorer("chroma", _one_frame(frame))
    fp_scorer.prepare(_one_frame(frame))
    out, _ = fp_scorer.finish_frame(frame, np.full((20, 20), 255, np.uint8), (0, 0))
    b, g, r = out[10, 10]
    assert g <= max(b, r)


def test_plate_subtraction(clips):
    d, fp = clips["plain"]
    score, _ = mean_iou(d, fp, "plate", background=fp.background)
    assert score > 0.9


def test_plate_of_the_wrong_size_is_refused(clips):
    d, fp = clips["plain"]
    footage = open_footage(str(d))
    scorer = make_scorer("plate", footage, background=np.zeros((10, 10, 3), np.uint8))
    with pytest.raises(BakeError, match="same size"):
        scorer.score(next(iter(footage)))


def test_median_plate_of_a_crossing_actor(clips):
    d, fp = clips["textured"]
    score, _ = mean_iou(d, fp, "median")
    assert score > 0.85


def test_median_plate_is_refused_when_the_actor_never_leaves(tmp_path):
    fp = generate(n_frames=200, size=SIZE, seed=1, background="plain")  # stands in the middle
    write_video(fp, str(tmp_path) + "/")
    footage = open_footage(str(tmp_path))
    scorer = make_scorer("median", footage)
    with pytest.raises(BakeError, match="--background"):
        scorer.prepare(footage)


@pytest.mark.parametrize("mode", ["mog2", "knn"])
def test_adaptive_background_models_on_a_walking_actor(tmp_path, mode):
    masks = walking_clip(tmp_path / "walk")
    footage = open_footage(str(tmp_path / "walk"))
    scorer = make_scorer(mode, footage)
    scorer.prepare(footage)
    scores = []
    for i, frame in enumerate(footage):
        m = clean_mask(scorer.score(frame), SegmentSettings())
        if i >= 20 and i % 5 == 0:
            scores.append(iou(m.full("mask"), masks[i]) if m.bbox else 0.0)
    assert np.mean(scores) > 0.7


def test_colour_tracking_of_a_purple_suit(tmp_path):
    rng = np.random.default_rng(0)
    truth = []
    for i in range(12):
        img = np.zeros((120, 160, 3), np.uint8)
        img[:] = (40, 140, 60)
        img = np.clip(img + rng.normal(0, 6, img.shape), 0, 255).astype(np.uint8)
        mask = np.zeros((120, 160), np.uint8)
        cv2.ellipse(mask, (50 + 5 * i, 60), (14, 40), 0, 0, 360, 255, -1)
        img[mask > 0] = (150, 40, 120)  # purple in BGR
        cv2.imwrite(str(tmp_path / f"{i:03d}.png"), img)
        truth.append(mask > 0)
    footage = open_footage(str(tmp_path))
    scorer = make_scorer("color", footage, color="purple")
    for frame, t in zip(footage, truth):
        m = clean_mask(scorer.score(frame), SegmentSettings())
        assert iou(m.full("mask"), t) > 0.9


def test_colour_range_parsing():
    scorer = make_scorer("color", None, color="100,50,50:140,255,255")
    assert (scorer.lo, scorer.hi) == ((100, 50, 50), (140, 255, 255))
    with pytest.raises(BakeError, match="preset"):
        make_scorer("color", None, color="mauve")


def test_alpha_matte_from_rgba_images(clips):
    d, fp = clips["rgba"]
    score, scorer = mean_iou(d, fp, "alpha")
    assert score > 0.95


def test_alpha_mode_without_a_matte_is_refused(clips):
    d, _ = clips["plain"]
    footage = open_footage(str(d))
    with pytest.raises(BakeError, match="matte"):
        make_scorer("alpha", footage).prepare(footage)


@pytest.mark.parametrize("clip,kw,expected", [
    ("green", {}, "chroma"),
    ("rgba", {}, "alpha"),
    ("plain", {"background": True}, "plate"),
    ("textured", {}, "median"),
])
def test_auto_picks_a_mode_from_the_input(clips, clip, kw, expected):
    d, fp = clips[clip]
    footage = open_footage(str(d))
    if kw.get("background"):
        kw = {"background": fp.background}
    assert make_scorer("auto", footage, **kw).name == expected


def test_soft_alpha_edge_and_largest_component():
    score = np.zeros((60, 60), np.float32)
    score[10:50, 20:40] = 1.0  # the person
    score[2:6, 2:6] = 1.0  # a speck, far away
    m = clean_mask(score, SegmentSettings())
    assert m.bbox == (20, 10, 20, 40)
    alpha = m.full("alpha")
    assert alpha[30, 30] == 255 and alpha[4, 4] == 0
    edge = alpha[30, 18:22]
    assert 0 < edge[1] < 255  # soft, not binary, at the boundary


def test_tracking_keeps_the_person_near_the_previous_one():
    score = np.zeros((60, 120), np.float32)
    score[10:50, 10:30] = 1.0  # left person, slightly larger
    score[12:50, 90:108] = 1.0  # right person
    assert clean_mask(score, SegmentSettings()).bbox[0] == 10
    assert clean_mask(score, SegmentSettings(), previous=(99.0, 30.0)).bbox[0] == 90


def test_large_frames_are_segmented_like_small_ones():
    """Components found at reduced scale on a large frame give the full-resolution outline."""
    score = np.zeros((720, 1280), np.float32)
    cv2.ellipse(score, (640, 360), (60, 200), 0, 0, 360, 1.0, -1)
    m = clean_mask(score, SegmentSettings())
    truth = score > 0.5
    assert iou(m.full("mask"), truth) > 0.99
    assert m.bbox == cv2.boundingRect(truth.astype(np.uint8))


def test_roi_must_fit_the_frame(clips):
    d, _ = clips["plain"]
    with pytest.raises(BakeError, match="does not fit"):
        open_footage(str(d), roi=Roi(300, 0, 100, 50))
    with pytest.raises(BakeError, match="x,y,w,h"):
        Roi.parse("1,2,3")


class _one_frame:
    """A one-frame stand-in for Footage."""

    def __init__(self, frame):
        self.frame = frame
        self.has_alpha = False
        self.source = "test"

    def sample(self, count):
        return [self.frame]

    def __iter__(self):
        return iter([self.frame])

    def __len__(self):
        return 1


def test_prefetched_frames_equal_plain_reading_and_errors_surface(clips, tmp_path):
    d, _ = clips["plain"]
    footage = open_footage(str(d))
    plain = list(footage)
    fetched = list(footage.prefetch(depth=3))
    assert len(fetched) == len(plain) and all(np.array_equal(a, b) for a, b in zip(plain, fetched))
    # Stopping early does not hang.
    it = footage.prefetch(depth=2)
    next(it)
    it.close()
    # A frame that cannot be decoded mid-sequence raises in the consumer.
    broken = tmp_path / "broken"
    broken.mkdir()
    for i, frame in enumerate(plain[:5]):
        cv2.imwrite(str(broken / f"{i:03d}.png"), frame)
    (broken / "002.png").write_bytes(b"not a png")
    footage = open_footage(str(broken))
    with pytest.raises(BakeError, match="cannot read image"):
        list(footage.prefetch())


def test_plate_edges_are_refined_and_decontaminated():
    """A blurred dark figure on a white plate: the light rim becomes soft and loses the plate's colour."""
    from peopletex.bake.background_subtraction import PlateScorer

    plate = np.full((80, 80, 3), 230, np.uint8)
    sharp = np.zeros((80, 80), np.float32)
    sharp[10:70, 25:55] = 1.0
    cover = cv2.GaussianBlur(sharp, (0, 0), 1.2)  # the true coverage, smeared like video
    person = np.array([30, 40, 50], np.float32)
    frame = (cover[..., None] * person + (1 - cover[..., None]) * 230).astype(np.uint8)
    scorer = PlateScorer(plate)
    m = clean_mask(scorer.score(frame), SegmentSettings())
    x0, y0 = m.origin
    h, w = m.alpha.shape
    colour, alpha = scorer.finish_frame(frame[y0 : y0 + h, x0 : x0 + w], m.alpha, (x0, y0))
    edge = (alpha > 25) & (alpha < 230)
    assert edge.sum() > 50  # a soft edge, not a hard one
    # Composited over black, the light rim of the raw matte is gone.
    def rim(c, a):
        return np.percentile((c.astype(np.float32) * (a[..., None] / 255.0)).max(axis=2), 99)

    raw = frame[y0 : y0 + h, x0 : x0 + w]
    assert rim(raw, m.alpha) > 150
    assert rim(colour, alpha) <= person.max() + 20
    # Alpha follows the true coverage at the edge.
    cov = cover[y0 : y0 + h, x0 : x0 + w]
    assert np.abs(alpha[edge] / 255.0 - cov[edge]).mean() < 0.15


def random_blobs(rng, h, w):
    """A 0/1 grid of a few filled ellipses, some at the border, and speckle."""
    grid = np.zeros((h, w), np.uint8)
    for _ in range(rng.integers(0, 6)):
        centre = (int(rng.integers(-5, w + 5)), int(rng.integers(-5, h + 5)))
        axes = (int(rng.integers(1, w // 3)), int(rng.integers(1, h // 3)))
        cv2.ellipse(grid, centre, axes, float(rng.uniform(0, 180)), 0, 360, 1, -1)
    grid[rng.random((h, w)) < rng.choice([0.0, 0.01, 0.05])] = 1
    return grid


def test_grid_components_match_the_whole_grid_worked():
    """The components found on the set pixels' box are the whole grid's, numbered alike."""
    from reference_frame_pass import grid_components_reference

    from peopletex.bake.matte import grid_components

    rng = np.random.default_rng(0)
    for _ in range(2000):
        h, w = int(rng.integers(8, 70)), int(rng.integers(8, 70))
        grid = random_blobs(rng, h, w)
        open_r, close_r = int(rng.integers(0, 3)), int(rng.integers(0, 4))
        n, labels, stats, centroids = grid_components(grid, open_r, close_r)
        n_ref, labels_ref, stats_ref, centroids_ref = grid_components_reference(grid, open_r, close_r)
        assert n == n_ref
        assert np.array_equal(labels, labels_ref)
        assert np.array_equal(stats[1:], stats_ref[1:])
        assert np.allclose(centroids[1:], centroids_ref[1:])


def test_features_and_soles_from_counts_match_the_pixels_worked():
    """The mask's moments and the soles' x, taken from row and column counts, are the numbers the
    pixels themselves give, exactly (masks of every shape, in a region away from the origin)."""
    from reference_frame_pass import mask_moments_reference, soles_x_reference

    from peopletex.bake.features import frame_features
    from peopletex.bake.matte import Matte
    from peopletex.bake.root_motion import SOLE_BAND, soles_x

    rng = np.random.default_rng(3)
    for k in range(600):
        h, w = int(rng.integers(1, 90)), int(rng.integers(1, 90))
        mask = random_blobs(rng, h, w).astype(bool) if h >= 8 and w >= 8 else rng.random((h, w)) < 0.3
        if k % 7 == 0:  # a view with strided rows, as a region's slice is
            mask = np.zeros((h, w + 5), bool)[:, 2 : 2 + w] | mask
        origin = (int(rng.integers(0, 500)), int(rng.integers(0, 500)))
        want = soles_x_reference(mask, origin[0], SOLE_BAND)
        got = soles_x(mask, origin[0])
        assert (np.isnan(got) and np.isnan(want)) or got == want
        if not mask.any():
            continue
        ys, xs = np.nonzero(mask)
        bbox = (int(xs.min()), int(ys.min()), int(np.ptp(xs)) + 1, int(np.ptp(ys)) + 1)
        feats = frame_features(Matte((h + 600, w + 600), bbox, origin, mask, None))
        m00, m10, m01 = mask_moments_reference(mask)
        assert feats[5] == m00
        assert feats[6] == origin[0] + m10 / m00 and feats[7] == origin[1] + m01 / m00


@pytest.mark.parametrize("screen", ["green", "blue"])
def test_spill_removal_matches_the_pixels_worked(screen):
    from reference_frame_pass import spill_reference

    from peopletex.bake.color_key import ChromaScorer

    rng = np.random.default_rng(5)
    frame = rng.integers(0, 256, (37, 53, 4), np.uint8)
    scorer = ChromaScorer(screen)
    for crop in (frame[..., :3].copy(), frame[3:30, 7:40, :3], frame[3:30, 7:40]):  # whole, a view, BGRA
        alpha = np.full(crop.shape[:2], 200, np.uint8)
        out, kept = scorer.finish_frame(crop, alpha, (7, 3))
        assert out.shape == crop.shape[:2] + (3,) and out.flags.c_contiguous
        assert np.array_equal(out, spill_reference(crop, screen))
        assert kept is alpha


@pytest.mark.parametrize("size", [(720, 480), (721, 483), (1280, 720), (200, 150)])
def test_a_key_worked_out_only_where_the_clean_up_reads_it_gives_the_same_matte(size):
    # The chroma key hands clean_mask a PixelScore: the score of every f-th pixel and of the
    # person's region only. The matte must be the one the whole frame's score gives.
    from peopletex.bake.color_key import ChromaScorer
    from peopletex.bake.matte import ANALYSIS_SIDE, PixelScore

    w, h = size
    fp = generate(n_frames=6, size=size, seed=4, background="green")
    scorer = ChromaScorer("green")
    settings = SegmentSettings()
    f = max(1, max(h, w) // ANALYSIS_SIDE)
    for i in range(6):
        frame = fp.frame(i)
        full = scorer.score(frame)
        (_, lazy), = scorer.scores([frame])  # as the bake gets it: sampled from the colour planes
        plain = PixelScore(frame, scorer.score)  # sampled from a shrunk image
        for k in (f, 2, 3, 4, 5):
            np.testing.assert_array_equal(lazy.sampled(k), full[::k, ::k])
            np.testing.assert_array_equal(plain.sampled(k), full[::k, ::k])
        np.testing.assert_array_equal(lazy.region(7, h - 5, 11, w - 2), full[7 : h - 5, 11 : w - 2])
        a, b = clean_mask(full, settings), clean_mask(lazy, settings)
        assert a.bbox == b.bbox and a.bbox is not None and a.origin == b.origin
        np.testing.assert_array_equal(a.alpha, b.alpha)
        np.testing.assert_array_equal(a.mask, b.mask)
    frames = [fp.frame(i) for i in range(2)]
    assert all(isinstance(s, PixelScore) for _, s in scorer.scores(frames))
    # a frame with a fourth channel, and a blue screen
    rng = np.random.default_rng(1)
    bgra = rng.integers(0, 256, (h, w, 4), np.uint8)
    for screen in ("green", "blue"):
        keyer = ChromaScorer(screen)
        (_, lazy), = keyer.scores([bgra])
        for k in (2, 3, 4, 5):
            np.testing.assert_array_equal(lazy.sampled(k), keyer.score(bgra)[::k, ::k])


def test_the_temporal_median_is_the_partial_sorts(monkeypatch):
    """The radix select gives the value of rank n // 2 along the first axis, as np.partition does:
    every count of samples (odd, even, past the 8-bit counts), ties, extremes, several blocks."""
    from peopletex.bake import background_subtraction as bs

    monkeypatch.setattr(bs, "MEDIAN_BLOCK_PIXELS", 37)
    rng = np.random.default_rng(7)
    for n in (1, 2, 3, 4, 59, 60, 61, 255, 256, 300):
        for shape in ((5, 7, 3), (100,), (3, 41)):
            stack = rng.integers(0, 256, (n,) + shape, np.uint8)
            if n > 3:
                stack[: n // 2 + 1, 0] = 255  # ties at the top
                stack[:, -1] = rng.choice([0, 1, 254, 255], (n,) + shape[1:])  # the extremes only
            want = np.partition(stack, n // 2, axis=0)[n // 2]
            got = bs.upper_median(stack)
            assert got.dtype == np.uint8 and got.shape == shape
            assert np.array_equal(got, want), (n, shape)
    with pytest.raises(ValueError, match="uint8"):
        bs.upper_median(np.zeros((3, 4), np.float32))


def test_auto_reads_a_short_video_once_for_the_screen_test_and_the_plate(tmp_path, monkeypatch):
    """Where sampling decodes every frame between the samples anyway, auto's screen test and the
    median plate take their frames from one read, the same frames as two reads give; where the
    samples are reached by seeking, only the screen test's are read."""
    from peopletex.bake import footage as footage_module
    from peopletex.bake.background_subtraction import PLATE_SAMPLES
    from peopletex.bake.color_key import SCREEN_SAMPLES
    from peopletex.bake.segment import _auto_samples

    fp = generate(n_frames=90, size=(96, 72), seed=5, background="textured")
    clip = open_footage(str(write_video(fp, str(tmp_path / "clip.mp4"))))
    assert clip.reads_through(SCREEN_SAMPLES)
    reads = []
    real = clip._reader_at
    monkeypatch.setattr(clip, "_reader_at", lambda positions: reads.append(list(positions)) or real(positions))
    screen, plate = _auto_samples(clip)
    assert len(reads) == 1
    want_screen, want_plate = clip.sample(SCREEN_SAMPLES), clip.sample(PLATE_SAMPLES)
    assert len(screen) == len(want_screen) == SCREEN_SAMPLES and len(plate) == len(want_plate) == PLATE_SAMPLES
    assert all(np.array_equal(a, b) for a, b in zip(screen, want_screen))
    assert all(np.array_equal(a, b) for a, b in zip(plate, want_plate))

    monkeypatch.setattr(footage_module, "SEEK_GAP", 5)  # now the screen test's samples are sought
    assert not clip.reads_through(SCREEN_SAMPLES)
    reads.clear()
    screen, plate = _auto_samples(clip)
    assert plate is None and len(reads) == 1 and len(reads[0]) == SCREEN_SAMPLES
    assert all(np.array_equal(a, b) for a, b in zip(screen, want_screen))

    folder = tmp_path / "frames"
    write_video(fp, str(folder) + "/")
    assert not open_footage(str(folder)).reads_through(SCREEN_SAMPLES)  # images: one file a sample
    assert open_footage(str(folder)).frames_at([0, 3]).keys() == {0, 3}
