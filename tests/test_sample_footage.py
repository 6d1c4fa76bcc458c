"""The sample footage generator: determinism, truth that matches the pixels, and the
bounding-box signatures the motif search relies on (paper section 2.2)."""

from __future__ import annotations

import json
import math

import cv2
import numpy as np
import pytest

from peopletex.sample_footage import (
    ACTION_SECONDS,
    ACTIONS,
    BACKGROUNDS,
    FIGURES,
    IDLE,
    MORE_ACTIONS,
    MIN_REPEATS,
    SampleFootage,
    ScriptItem,
    generate,
    main,
    min_frames,
    write_video,
)
from peopletex.errors import PeopletexError, UnknownActionError

SIZE = (160, 120)


@pytest.fixture(scope="module")
def footage() -> SampleFootage:
    return generate(n_frames=600, size=SIZE, seed=0)


@pytest.fixture(scope="module")
def boxes(footage) -> np.ndarray:
    """Bounding box (x, y, w, h) of every frame, taken from the true mask."""
    return np.array([cv2.boundingRect((footage.mask(i) >= 128).astype(np.uint8)) for i in range(len(footage))])


@pytest.fixture(scope="module")
def aspects(boxes) -> np.ndarray:
    """Aspect ratio (bbox height / width) of every frame, as the paper's motif search uses."""
    return boxes[:, 3] / boxes[:, 2]


def _resample(a: np.ndarray, m: int = 48) -> np.ndarray:
    return np.interp(np.linspace(0, len(a) - 1, m), np.arange(len(a)), a)


# --------------------------------------------------------------------------- basics


def test_shapes_length_and_iteration(footage):
    assert len(footage) == 600 == footage.n_frames
    assert footage.size == SIZE and footage.fps == 30.0
    f = footage.frame(0)
    assert f.shape == (120, 160, 3) and f.dtype == np.uint8
    m = footage.mask(0)
    assert m.shape == (120, 160) and m.dtype == np.uint8
    assert footage.background.shape == (120, 160, 3) and footage.background.dtype == np.uint8
    assert np.array_equal(footage.frames[7], footage.frame(7))
    assert np.array_equal(footage.frames[-1], footage.frame(599))
    assert np.array_equal(footage.masks[7], footage.mask(7))
    assert len(footage.frames) == 600
    short = generate(script=[("idle", 5), ("wave", 20)], size=(64, 48))
    frames = list(short)
    assert len(frames) == 25
    for i, fr in enumerate(frames):
        assert np.array_equal(fr, short.frame(i))
    with pytest.raises(IndexError):
        footage.frame(600)
    with pytest.raises(IndexError):
        footage.mask(-601)


def test_render_gives_frame_and_mask_together(footage):
    for i in (0, 123, 599):
        frame, mask = footage.render(i)
        assert np.array_equal(frame, footage.frame(i))
        assert np.array_equal(mask, footage.mask(i))


def test_same_seed_same_bytes_other_seed_differs():
    a = generate(n_frames=120, size=SIZE, seed=5, background="textured")
    b = generate(n_frames=120, size=SIZE, seed=5, background="textured")
    c = generate(n_frames=120, size=SIZE, seed=6, background="textured")
    for i in (0, 37, 119):
        assert a.frame(i).tobytes() == b.frame(i).tobytes()
        assert a.mask(i).tobytes() == b.mask(i).tobytes()
    assert a.background.tobytes() == b.background.tobytes()
    assert a.segments == b.segments
    assert any(a.frame(i).tobytes() != c.frame(i).tobytes() for i in (0, 37, 119))
    assert a.background.tobytes() != c.background.tobytes()
    long_a, long_c = generate(size=(32, 32), seed=5), generate(size=(32, 32), seed=6)
    assert long_a.segments != long_c.segments


def test_camera_noise_changes_from_frame_to_frame():
    fp = generate(script=[("idle", 4)], size=SIZE, seed=0, noise=2.0)
    d = np.abs(fp.frame(1).astype(int) - fp.frame(2).astype(int))
    assert d.mean() > 0.5  # the figure barely moves: the difference is the noise
    quiet = generate(script=[("idle", 4)], size=SIZE, seed=0, noise=0.0)
    m = quiet.mask(1)
    assert np.array_equal(quiet.frame(1)[m == 0], quiet.background[m == 0])


# --------------------------------------------------------------------------- the truth matches the pixels


@pytest.mark.parametrize("background", BACKGROUNDS)
def test_mask_matches_frame(background):
    noise = 2.0
    fp = generate(n_frames=600, size=SIZE, seed=3, background=background, noise=noise)
    bound = math.ceil(3 * noise)
    soft = 0
    for i in range(0, 600, 23):
        frame, mask = fp.render(i)
        diff = np.abs(frame.astype(int) - fp.background.astype(int)).max(axis=-1)
        assert diff[mask == 0].max() <= bound, f"frame {i}: background changed outside the mask"
        inside = diff[mask == 255]
        assert inside.size > 500
        assert (inside > 4 * bound).mean() > 0.99, f"frame {i}: the person looks like the background"
        soft += int(((mask > 0) & (mask < 255)).sum())
    assert soft > 0, "the mask has no antialiased edge"


def test_figure_stays_inside_and_has_the_right_size(footage, boxes):
    w, h = SIZE
    # boxes come from alpha >= 128; the faint antialiased fringe must stay inside too
    for i in range(0, len(footage), 3):
        m = footage.mask(i)
        assert not (m[0].any() or m[-1].any() or m[:, 0].any() or m[:, -1].any()), f"frame {i} touches the border"
    assert boxes[:, 0].min() >= 2 and boxes[:, 1].min() >= 2
    assert (boxes[:, 0] + boxes[:, 2]).max() <= w - 2 and (boxes[:, 1] + boxes[:, 3]).max() <= h - 2
    standing = [i for i in range(len(footage)) if footage.action_at(i) == IDLE]
    heights = boxes[standing, 3] / h
    assert 0.6 <= min(heights) and max(heights) <= 0.75


def test_joints_follow_the_actions(footage):
    wave = next(s for s in footage.segments if s.action == "wave")
    j = footage.joints((wave.start + wave.end) // 2)
    assert j["hand_r"][1] < j["head"][1], "the waving hand is above the head"
    kick = next(s for s in footage.segments if s.action == "kick")
    rest = footage.joints(kick.start)
    out = footage.joints(kick.start + int(0.52 * (kick.end - kick.start)))
    assert out["ankle_r"][0] - out["pelvis"][0] > 2 * (rest["ankle_r"][0] - rest["pelvis"][0])


# --------------------------------------------------------------------------- the script


def test_segments_in_range_ordered_and_apart(footage):
    segs = footage.segments
    assert segs, "the default script has actions"
    prev_end = 0
    for action, start, end in segs:
        assert action in ACTIONS
        assert 0 <= start < end <= len(footage)
        assert start > prev_end or (prev_end == 0 and start >= 0), "segments overlap or touch"
        prev_end = end
        nominal = ACTION_SECONDS[action] * footage.fps
        assert 0.9 * nominal - 1 <= end - start <= 1.1 * nominal + 1
    for item in footage.script:
        assert (item.action == IDLE) == ((item.action, item.start, item.end) not in segs)
    covered = sum(it.frames for it in footage.script)
    assert covered == len(footage)


def test_each_action_at_least_three_times_with_variation(footage):
    for action in ACTIONS:
        reps = [it for it in footage.script if it.action == action]
        assert len(reps) >= MIN_REPEATS, f"{action} occurs {len(reps)} times"
        assert len({(it.frames, round(it.amplitude, 6), round(it.x, 6)) for it in reps}) == len(reps)
    rests = [it.frames for it in footage.script if it.action == IDLE]
    assert len(set(rests)) > 1, "rests all have the same length"


@pytest.mark.parametrize("fps", [10, 15, 24, 30, 60])
def test_min_frames_is_enough_for_every_seed(fps):
    n = min_frames(fps)
    for seed in range(8):
        fp = generate(n_frames=n, fps=fps, size=(32, 32), seed=seed, noise=0)
        counts = {a: sum(s.action == a for s in fp.segments) for a in ACTIONS}
        assert min(counts.values()) >= MIN_REPEATS, (seed, counts)


def test_long_footage_has_more_rounds_and_longer_rests():
    fp = generate(n_frames=9000, size=(32, 32), seed=1)
    counts = {a: sum(s.action == a for s in fp.segments) for a in ACTIONS}
    assert min(counts.values()) >= 30
    rests = [it.frames for it in fp.script if it.action == IDLE]
    assert 0.4 * 30 <= min(rests) and max(rests) <= 2.0 * 30


def test_short_footage_holds_what_fits():
    fp = generate(n_frames=20, size=SIZE)
    assert fp.segments == [] and len(fp) == 20
    fp = generate(n_frames=120, size=SIZE)
    names = [s.action for s in fp.segments]
    assert 2 <= len(names) < len(ACTIONS) and len(set(names)) == len(names)
    assert fp.segments[-1].end < 120


def test_user_script():
    script = [("idle", 10), ("squat", 40, 1.1), {"action": "idle", "frames": 15, "x": 0.05},
              ScriptItem("kick", 0, 30, 0.9, 0.05)]
    fp = generate(script=script, size=SIZE)
    assert len(fp) == 95
    assert fp.segments == [("squat", 10, 50), ("kick", 65, 95)]
    padded = generate(script=script, n_frames=120, size=SIZE)
    assert padded.segments == fp.segments and padded.script[-1].action == IDLE and len(padded) == 120
    cut = generate(script=script, n_frames=30, size=SIZE)
    assert cut.segments == [("squat", 10, 30)]
    assert generate(seconds=2.0, fps=15, size=SIZE).n_frames == 30


# --------------------------------------------------------------------------- the bounding-box signatures


def _nearest_is_same_action(label, names, x, starts):
    d = np.sqrt(((x[:, None] - x[None]) ** 2).mean(-1))
    for i in range(len(names)):
        same = max(d[i, j] for j in range(len(names)) if j != i and names[j] == names[i])
        other = min(d[i, j] for j in range(len(names)) if names[j] != names[i])
        assert same < other, f"{label}: {names[i]} at {starts[i]} is closer to another action"


def test_repeats_of_an_action_are_closer_than_other_actions(footage, aspects):
    """What the baker relies on: every repetition is nearer to each repetition of its own
    action than to any repetition of another, by the aspect trajectory from the true mask."""
    segs = footage.segments
    names, starts = [s.action for s in segs], [s.start for s in segs]
    raw = np.array([_resample(aspects[s:e]) for _, s, e in segs])  # tempo taken out
    z = (raw - raw.mean(1, keepdims=True)) / raw.std(1, keepdims=True)
    shortest = min(e - s for _, s, e in segs)
    fixed = np.array([aspects[s:s + shortest] for _, s, e in segs])  # what a fixed-length window sees
    for label, x in (("resampled", raw), ("z-normalized", z), ("fixed window", fixed)):
        _nearest_is_same_action(label, names, x, starts)


@pytest.mark.parametrize("seed", [1, 2])
def test_repeats_are_closer_for_other_seeds(seed):
    fp = generate(n_frames=600, size=SIZE, seed=seed)
    asp = fp.bboxes()
    asp = asp[:, 3] / asp[:, 2]
    raw = np.array([_resample(asp[s:e]) for _, s, e in fp.segments])
    names, starts = [s.action for s in fp.segments], [s.start for s in fp.segments]
    _nearest_is_same_action("resampled", names, raw, starts)
    z = (raw - raw.mean(1, keepdims=True)) / raw.std(1, keepdims=True)
    _nearest_is_same_action("z-normalized", names, z, starts)


def test_action_signatures(footage, boxes, aspects):
    assert np.array_equal(boxes, footage.bboxes())
    idle = np.median([aspects[i] for i in range(len(footage)) if footage.action_at(i) == IDLE])
    heights = boxes[:, 3]
    idle_h = np.median([heights[i] for i in range(len(footage)) if footage.action_at(i) == IDLE])
    for action, s, e in footage.segments:
        mid = aspects[s + (e - s) // 3: e - (e - s) // 3]
        if action == "wave":
            assert heights[s:e].max() > 1.08 * idle_h  # the hand goes above the head
            assert np.median(mid) > idle
        elif action == "squat":
            assert heights[s:e].min() < 0.88 * idle_h
            assert mid.max() < 0.8 * idle
        elif action == "kick":
            assert aspects[s:e].min() < 0.55 * idle
        elif action == "jump":
            assert boxes[s:e, 1].min() < boxes[s, 1] - 0.05 * SIZE[1]  # the whole box rises
            low = aspects[s:e] < 0.6 * idle
            assert np.count_nonzero(np.diff(low.astype(int)) == 1) == 2, "two jumps"


# --------------------------------------------------------------------------- writing


@pytest.mark.parametrize("action", MORE_ACTIONS)
def test_more_actions_start_and_end_at_rest_and_move_in_between(action):
    fp = generate(script=[(IDLE, 10), (action, 60), (IDLE, 10)], size=SIZE, noise=0)
    rest = fp.mask(9).astype(np.int32)
    # The first and last frames of the action are within a pixel's edge of the rest pose...
    for i in (10, 69):
        assert np.abs(fp.mask(i).astype(np.int32) - rest).sum() < 0.12 * rest.sum(), (action, i)
    # ...and the middle is a different silhouette.
    moved = max(np.abs(fp.mask(i).astype(np.int32) - rest).sum() for i in range(20, 60, 5))
    assert moved > 0.15 * rest.sum(), action


def test_figures_and_height_change_the_person():
    a = generate(script=[("raise", 40)], size=SIZE, noise=0, figure="ada")
    b = generate(script=[("raise", 40)], size=SIZE, noise=0, figure="ben")
    small = generate(script=[("raise", 40)], size=SIZE, noise=0, height=0.34)
    box = {k: cv2.boundingRect((f.mask(20) >= 128).astype(np.uint8)) for k, f in
           (("a", a), ("b", b), ("small", small))}
    assert set(FIGURES) == {"ada", "ben"}
    assert box["b"][2] > box["a"][2]  # longer arms: a wider raise
    assert abs(box["small"][3] / box["a"][3] - 0.5) < 0.06  # half the height, half the box
    area = {k: int((f.mask(0) >= 128).sum()) for k, f in (("a", a), ("b", b))}
    assert area["b"] > 1.1 * area["a"]  # stockier
    assert not np.array_equal(a.frame(0), b.frame(0))
    with pytest.raises(PeopletexError, match="unknown figure"):
        generate(figure="eve")
    with pytest.raises(PeopletexError, match="height"):
        generate(height=0.9)


def test_write_video_round_trip(tmp_path):
    fp = generate(script=[("idle", 5), ("jump", 20)], size=SIZE, seed=2)
    for name, codec in (("clip.mp4", "mp4v"), ("clip.avi", "MJPG")):
        out = write_video(fp, tmp_path / name, codec)
        assert out == tmp_path / name
        cap = cv2.VideoCapture(str(out))
        assert cap.isOpened()
        assert int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)) == SIZE[0]
        assert int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT)) == SIZE[1]
        frames = []
        while True:
            ok, f = cap.read()
            if not ok:
                break
            frames.append(f)
        cap.release()
        assert len(frames) == len(fp)
        assert np.abs(frames[10].astype(int) - fp.frame(10).astype(int)).mean() < 8


def test_write_png_folder_and_pattern(tmp_path):
    fp = generate(script=[("idle", 3), ("wave", 6)], size=SIZE, seed=4)
    out = write_video(fp, tmp_path / "pngs")
    names = sorted(p.name for p in out.iterdir())
    assert names == [f"{i:05d}.png" for i in range(9)]
    for i in (0, 8):
        assert np.array_equal(cv2.imread(str(out / f"{i:05d}.png")), fp.frame(i))
    write_video(fp, tmp_path / "keyed" / "f%03d.png", alpha=True, start=2, end=5)
    names = sorted(p.name for p in (tmp_path / "keyed").iterdir())
    assert names == ["f002.png", "f003.png", "f004.png"]
    rgba = cv2.imread(str(tmp_path / "keyed" / "f003.png"), cv2.IMREAD_UNCHANGED)
    assert rgba.shape == (120, 160, 4)
    assert np.array_equal(rgba[..., 3], fp.mask(3))
    assert np.array_equal(rgba[..., :3], fp.frame(3))


def test_cli_writes_footage_plate_and_truth(tmp_path, capsys):
    rc = main([str(tmp_path / "c.avi"), "--frames", "12", "--size", "64x48",
               "--plate", str(tmp_path / "plate.png"), "--truth", str(tmp_path / "t.json")])
    assert rc == 0
    assert (tmp_path / "c.avi").stat().st_size > 0
    assert cv2.imread(str(tmp_path / "plate.png")).shape == (48, 64, 3)
    truth = json.loads((tmp_path / "t.json").read_text())
    assert truth["frames"] == 12 and truth["size"] == [64, 48] and truth["segments"] == []
    assert main([str(tmp_path / "d.mp4"), "--size", "64by48"]) == 2
    assert "WIDTHxHEIGHT" in capsys.readouterr().err


# --------------------------------------------------------------------------- bad input


def test_bad_input_is_reported():
    with pytest.raises(PeopletexError, match="background"):
        generate(background="blue")
    with pytest.raises(PeopletexError, match="size"):
        generate(size=(10, 10))
    with pytest.raises(PeopletexError, match="fps"):
        generate(fps=0)
    with pytest.raises(PeopletexError, match="n_frames"):
        generate(n_frames=0)
    with pytest.raises(UnknownActionError, match="wave") as info:
        generate(script=[("moonwalk", 10)])
    assert isinstance(info.value, KeyError)
    with pytest.raises(PeopletexError, match="frames"):
        generate(script=[("wave", -3)])
    with pytest.raises(PeopletexError, match="empty"):
        generate(script=[])


def test_bad_write_targets(tmp_path):
    fp = generate(script=[("idle", 2)], size=(64, 48))
    with pytest.raises(PeopletexError, match="PNG"):
        write_video(fp, tmp_path / "a.mp4", alpha=True)
    with pytest.raises(PeopletexError, match="FOURCC"):
        write_video(fp, tmp_path / "a.mp4", codec="h264x")
    with pytest.raises(PeopletexError, match="range"):
        write_video(fp, tmp_path / "a.mp4", start=1, end=9)
    with pytest.raises(PeopletexError, match="pattern"):
        write_video(fp, tmp_path / "x%q.png")


def test_walks_carry_the_figure_from_the_last_place_to_the_next():
    from peopletex.sample_footage import walking_script

    fp = generate(script=[(IDLE, 10, 1.0, -0.2), ("walk_right", 60, 1.0, 0.2), (IDLE, 10, 1.0, 0.2),
                          ("walk_left", 60, 1.0, 0.0), (IDLE, 10)], size=SIZE, noise=0)
    w = SIZE[0]
    ankles = [0.5 * (fp.joints(i)["ankle_l"][0] + fp.joints(i)["ankle_r"][0]) for i in (10, 69, 80, 139)]
    assert abs(ankles[0] - (0.5 - 0.2) * w) < 0.02 * w and abs(ankles[1] - (0.5 + 0.2) * w) < 0.02 * w
    assert abs(ankles[2] - ankles[1]) < 0.01 * w and abs(ankles[3] - 0.5 * w) < 0.02 * w
    xs = [fp.joints(i)["pelvis"][0] for i in range(10, 70)]
    assert all(b >= a - 0.5 for a, b in zip(xs, xs[1:]))  # never steps back on the way
    # stride by stride: the feet part and close again, more than once
    gap = [abs(fp.joints(i)["ankle_r"][0] - fp.joints(i)["ankle_l"][0]) for i in range(10, 70)]
    assert sum(1 for a, b in zip(gap, gap[1:]) if a <= gap[0] + 1 < b) >= 2
    with pytest.raises(PeopletexError, match="does not walk right"):
        generate(script=[(IDLE, 10, 1.0, 0.1), ("walk_right", 30, 1.0, 0.0)], size=SIZE)
    script = walking_script(rounds=2, seed=3)
    assert [a for a, *_ in script if a.startswith("walk")] == ["walk_right", "walk_left"] * 2
    with pytest.raises(PeopletexError, match="span"):
        walking_script(span=0.4)


def test_bend_folds_the_figure_double_then_lifts():
    from peopletex.sample_footage import MORE_ACTION_SECONDS

    assert "bend" in MORE_ACTIONS and MORE_ACTION_SECONDS["bend"] > 2.0
    n = int(round(MORE_ACTION_SECONDS["bend"] * 30))
    fp = generate(script=[(IDLE, 10), ("bend", n), (IDLE, 10)], size=(320, 240), noise=0, seed=1)
    assert fp.segments == [("bend", 10, 10 + n)]
    standing = fp.bbox(5)
    heights = [fp.bbox(i)[3] for i in range(10, 10 + n)]
    bottom = int(np.argmin(heights)) + 10
    assert min(heights) < 0.65 * standing[3], "bent double, the box is much shorter than standing"
    assert (bottom - 10) / n < 0.45, "it bends first, then lifts"
    j, rest = fp.joints(bottom), fp.joints(5)
    assert j["head"][1] > j["pelvis"][1] - 0.05 * standing[3], "the head comes down to the hips"
    def leg(joints):
        return math.dist(joints["hip_l"], joints["ankle_l"])

    assert leg(j) < 0.9 * leg(rest), "the knees bend"
    floor = standing[1] + standing[3]
    assert min(floor - j["hand_l"][1], floor - j["hand_r"][1]) < 0.1 * standing[3], "the hands reach the floor"
    # Later the arms go overhead: taller than standing, the hands above the head.
    top = min(range(bottom, 10 + n), key=lambda i: fp.bbox(i)[1])
    assert fp.bbox(top)[3] > 1.08 * standing[3]
    assert fp.joints(top)["hand_r"][1] < fp.joints(top)["head"][1]
    # Deterministic, with other actions and a figure of another build, in one script.
    other = generate(script=[(IDLE, 10), ("bend", n), (IDLE, 10)], size=(320, 240), noise=0, seed=1)
    assert np.array_equal(other.frame(bottom), fp.frame(bottom))
    ben = generate(script=[("squat", 40), ("bend", n, 1.1, 0.05), ("walk_left", 40, 1.0, -0.1)],
                   size=(320, 240), figure="ben")
    assert [s.action for s in ben.segments] == ["squat", "bend", "walk_left"]
    assert min(ben.bbox(i)[3] for i in range(40, 40 + n)) < 0.65 * ben.bbox(0)[3]


# --------------------------------------------------------------------------- bench/joins.py's footage


def _bench_module(name: str):
    import importlib.util
    import sys
    from pathlib import Path

    bench = Path(__file__).resolve().parents[1] / "bench"
    if str(bench) not in sys.path:
        sys.path.insert(0, str(bench))
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, bench / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # the dataclasses it defines look their module up there
    spec.loader.exec_module(module)
    return module


def test_the_varied_sets_hold_what_they_promise():
    from peopletex.sample_footage import WALKS

    sets = _bench_module("joins_footage")
    tune, report = sets.clips("tune"), sets.clips("report")
    assert tune and report and not {c.seed for c in tune} & {c.seed for c in report}
    assert {c.background for c in tune} == {c.background for c in report} == set(BACKGROUNDS)
    for c in tune + report:
        script = c.script()
        seconds = sum(f for _, f, *_ in script) / sets.FPS
        assert 20 <= seconds <= 40 and c.size in ((640, 360), (480, 360)), c.name
        counts = {a: sum(1 for b, *_ in script if b == a) for a in c.actions}
        assert min(counts.values()) >= 3 and len(counts) >= 4, c.name
        assert any(a == IDLE for a, *_ in script)
        if "dancer" in c.name:
            assert all(any(a == w for a, *_ in script) for w in WALKS), c.name
        if "lifter" in c.name:
            assert "bend" in c.actions
        assert c.script() == script, "deterministic"
    assert {"bend"} <= {a for c in tune for a in c.actions} & {a for c in report for a in c.actions}


def test_join_iou_places_masks_at_the_feet_and_mirrors():
    joins = _bench_module("joins")

    class Asset:
        # Frame 0: an L-shaped figure; frame 1: the same, elsewhere in the source frame; frame 2: its mirror image.
        def __init__(self):
            el = np.zeros((10, 6, 4), np.uint8)
            el[:, :2, 3] = 255
            el[8:, :, 3] = 255
            self.crops = [el, el, el[:, ::-1].copy()]
            self.places = [(20, 30, 23.0, 40.0), (120, 5, 123.0, 15.0), (50, 30, 53.0, 40.0)]

        def frame(self, i, level=0):
            return self.crops[i]

        def placement(self, i):
            from types import SimpleNamespace

            x, y, fx, fy = self.places[i]
            return SimpleNamespace(x=x, y=y, w=6, h=10, feet_x=fx, feet_y=fy)

    a = Asset()
    assert joins.join_iou(a, 0, 1, False) == 1.0  # moved, but the same at the feet
    assert joins.join_iou(a, 0, 2, False) < 0.5
    assert joins.join_iou(a, 0, 2, True) == 1.0  # mirrored about the feet
