"""The whole bake: generated footage in, a valid asset out; bad input refused cleanly."""

from __future__ import annotations

import json
import re
import warnings

import cv2
import numpy as np
import pytest

import peopletex
from peopletex.bake.join_flow import PlacedFrame
from peopletex.bake.join_gate import frame_overlap
from peopletex.bake.features import features_table, frame_features, motif_signal
from peopletex.bake.matte import Matte
from peopletex.bake.pipeline import BakeWarning, bake
from peopletex.cli import main
from peopletex.sample_footage import actions_found, generate, write_video
from peopletex.errors import BakeError


@pytest.fixture(scope="module")
def baked(tmp_path_factory):
    """The module's bake, without morph flows, which these tests do not look at (tests/test_join_flow.py does)."""
    root = tmp_path_factory.mktemp("bake")
    fp = generate(n_frames=900, size=(160, 120), seed=0, background="green")
    video = write_video(fp, str(root / "clip.mp4"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BakeWarning)
        result = bake(video, root / "actor.ptex", motifs=5, names={"hello": 1}, join_flow=False)
    return fp, result, root


def test_bake_writes_an_asset_that_loads(baked):
    fp, result, root = baked
    with peopletex.load(root / "actor.ptex") as asset:
        assert asset.frame_count == len(fp) == result.frames
        assert asset.fps == 30
        assert asset.source_size == (160, 120)
        assert asset.actions == result.actions and asset.actions[1] == "hello"
        assert len(asset.transitions) == len(result.transitions) > 0
        i = len(fp) // 2
        crop = asset.frame(i)
        p = asset.placement(i)
        assert crop.shape == (p.h, p.w, 4)
        assert crop[..., 3].max() == 255 and crop[0, 0, 3] == 0  # opaque body, clear padding
        # The crop holds the person: it covers the true mask's bounding box.
        ys, xs = np.nonzero(fp.mask(i) > 127)
        assert p.x <= xs.min() and p.x + p.w >= xs.max() and p.y <= ys.min() and p.y + p.h >= ys.max()
        assert asset.bake_settings["motifs"] == 5 and asset.bake_settings["method"] == "auto"
        for t in asset.transitions:
            assert (t.src + 1 != t.dst or t.kind == "mirror") and t.lines.shape[1] == 8  # a turn may be in place
        seg_frames = sum(e - s for s, e in asset.graph_segments)
        assert seg_frames > 0.9 * asset.frame_count


def test_bake_finds_the_planted_actions(baked):
    fp, result, _ = baked
    assert actions_found(fp.segments, result.motifs) == 4  # every one, with the default options


def test_the_rest_pose_is_its_own_action_after_the_named_ones(baked):
    fp, result, root = baked
    assert result.search == "spans" and result.rest is not None
    with peopletex.load(root / "actor.ptex") as asset:
        assert asset.actions[-1] == "rest" and asset.actions[1] == "hello"
        assert asset.bake_settings["search"] == "spans"
        rest = asset.action("rest")
        idle = np.array([fp.action_at(asset.source_start + i) == "idle" for i in range(asset.frame_count)])
        frames = np.concatenate([np.arange(s, e) for s, e in rest.occurrences])
        assert idle[frames].mean() > 0.95  # the rest pose is the rests between actions
        actions = [asset.action(n) for n in asset.actions[:-1]]
        assert len(actions) == 4  # five asked for: the fifth is not made of junk
        # Each action's occurrences span whole repetitions: from the rest before to the rest after.
        for a in actions:
            for s, e in a.occurrences:
                seg = max(fp.segments, key=lambda g: min(e, g.end) - max(s, g.start))
                assert s - 8 <= seg.start and seg.end <= e + 8, ((s, e), seg)
                assert min(e, seg.end) - max(s, seg.start) >= 0.8 * (seg.end - seg.start), ((s, e), seg)


def test_rest_is_not_a_name_to_give(baked, tmp_path):
    _, _, root = baked
    with pytest.raises(BakeError, match="name of the rest pose"):
        bake(root / "clip.mp4", tmp_path / "n.ptex", motifs=5, names={"rest": 0})
    assert not (tmp_path / "n.ptex").exists()


def test_default_signal_finds_planted_actions_at_least_as_well_as_the_other():
    """The default signal (multi-feature) against the paper's aspect ratio, on true masks, with the
    default search (the rest pose first, then whole spans)."""
    from peopletex.bake.discovery import discover
    from peopletex.bake.options import BakeOptions

    default = BakeOptions().signal
    totals = {"aspect": 0, "multi": 0}
    for seed in range(3):
        fp = generate(n_frames=1200, size=(160, 120), seed=seed, background="plain")
        rows = []
        for i in range(len(fp)):
            mask = fp.mask(i) > 127
            x, y, w, h = cv2.boundingRect(mask.view(np.uint8))
            rows.append(frame_features(Matte(mask.shape, (x, y, w, h), (0, 0), mask, None)))
        feats = features_table(rows)
        for signal in totals:
            series, valid = motif_signal(feats, signal)
            totals[signal] += actions_found(fp.segments, discover(series, valid, 30.0, 5).actions)
    other = "multi" if default == "aspect" else "aspect"
    assert totals[default] >= totals[other], totals
    assert totals[default] >= 11, totals  # of 12 planted actions


def test_inspect_json_lists_actions_in_source_frames(baked, capsys):
    _, result, root = baked
    assert main(["inspect", "--json", str(root / "actor.ptex")]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["frames"] == result.frames and d["fps"] == 30
    assert [a["name"] for a in d["actions"]] == result.actions
    assert d["actions"][0]["occurrences"] == [list(o) for o in result.motifs[0].occurrences]
    assert d["transitions"] == len(result.transitions)


def test_stochastic_bake_reports_how_much_of_the_exact_result_it_found(baked, tmp_path):
    _, _, root = baked
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BakeWarning)
        r = bake(root / "clip.mp4", tmp_path / "s.ptex", motifs=5, method="stochastic", seed=3, motif_length=40,
                 join_flow=False)
    assert r.search == "windows"  # a window length given: the paper's search
    s = r.stochastic
    assert s["exact_total"] >= 3 and s["exact_found"] >= s["exact_total"] - 1
    assert s["iterations"] >= 8


def test_a_bake_range_and_roi(baked, tmp_path):
    _, _, root = baked
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BakeWarning)
        r = bake(root / "clip.mp4", tmp_path / "r.ptex", start=100, end=600, roi="20,0,120,120", motifs=2, join_flow=False)
    with peopletex.load(r.path) as a:
        assert a.frame_count == 500 and a.source_start == 100 and a.source_size == (120, 120)


def test_cli_bake_prints_a_summary(baked, tmp_path, capsys):
    _, _, root = baked
    out = tmp_path / "c.ptex"
    code = main(["bake", str(root / "clip.mp4"), "-o", str(out), "--motifs", "3", "--name", "first=0",
                 "--end", "360"])
    assert code == 0 and out.exists()
    text = capsys.readouterr().out
    assert "first:" in text and "transitions:" in text
    assert re.search(r"morph flows: [1-9]\d* pairs of frames", text), text


def _bad(args, capsys, match):
    code = main(["bake", *map(str, args)])
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert match in err, err


def test_bad_inputs_exit_2_with_advice_and_write_nothing(baked, tmp_path, capsys):
    _, _, root = baked
    out = tmp_path / "x.ptex"
    text = tmp_path / "notes.mp4"
    text.write_text("this is not a video")
    empty = tmp_path / "empty"
    empty.mkdir()
    _bad([tmp_path / "missing.mp4", "-o", out], capsys, "does not exist")
    _bad([text, "-o", out], capsys, "cannot open")
    _bad([empty, "-o", out], capsys, "holds no images")
    _bad([root / "clip.mp4", "-o", out, "--motif-length", "500"], capsys, "fewer than two motif lengths")
    _bad([root / "clip.mp4", "-o", out, "--name", "kick=9"], capsys, "--name kick=9")
    _bad([root / "clip.mp4", "-o", out, "--name", "kick"], capsys, "NAME=MOTIF")
    _bad([root / "clip.mp4", "-o", out, "--start", "5000"], capsys, "outside the clip")
    _bad([root / "clip.mp4", "-o", out, "--segment", "plate"], capsys, "--background")
    _bad([root / "clip.mp4", "-o", tmp_path / "nodir" / "x.ptex"], capsys, "does not exist")
    _bad([root / "clip.mp4", "-o", out, "--fps", "nan"], capsys, "--fps nan")
    _bad([root / "clip.mp4", "-o", out, "--fps", "-5"], capsys, "--fps -5")
    _bad([root / "clip.mp4", "-o", out, "--range", "inf"], capsys, "finite")
    _bad([root / "clip.mp4", "-o", out, "--join-floor", "1.5"], capsys, "--join-floor 1.5")
    _bad([root / "clip.mp4", "-o", out, "--method", "stochastic", "--seed", "-1"], capsys, "--seed -1")
    _bad([root / "clip.mp4", "-o", out, "--segment", "color", "--color", "0,0,0:300,255,255"], capsys,
         "H 0..180")
    assert not out.exists()
    assert list(tmp_path.iterdir()) == sorted([text, empty], key=lambda p: p.name) or \
        set(tmp_path.iterdir()) == {text, empty}


def _overlap(asset, t) -> float:
    def placed(i):
        p, a = asset.placement(i), asset.anchors[i]
        return PlacedFrame(np.asarray(asset.frame(i)), p.x, p.y, float(a[2]), float(a[3]))
    return frame_overlap(placed(t.src), placed(t.dst), t.kind == "mirror")


def test_the_kept_joins_are_checked_at_full_resolution_and_the_graph_pruned_again(baked, tmp_path, capsys):
    _, _, root = baked
    floor = 0.9  # above most of this clip's joins, so that the check has joins to drop
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BakeWarning)
        free = bake(root / "clip.mp4", tmp_path / "free.ptex", motifs=3, end=450, join_floor=0.0, join_flow=False)
        held = bake(root / "clip.mp4", tmp_path / "held.ptex", motifs=3, end=450, join_floor=floor,
                    join_flow=False)
    assert free.below_floor == [] and held.join_floor == floor
    with peopletex.load(free.path) as asset:
        low = [t for t in asset.transitions if _overlap(asset, t) < floor]
    assert low, "the unchecked bake keeps joins under the floor"
    key = lambda t: (t.src, t.dst, str(t.kind))  # noqa: E731
    assert {key(t) for t in held.below_floor} <= {key(t) for t in free.transitions}
    assert {key(t) for t in low} <= {key(t) for t in held.below_floor}
    with peopletex.load(held.path) as asset:
        assert len(asset.transitions) == len(free.transitions) - len(held.below_floor) > 0
        assert all(_overlap(asset, t) >= floor for t in asset.transitions)
        assert asset.bake_settings["join_floor"] == floor
        # the graph was pruned again: every join kept lies inside it
        inside = lambda f: any(s <= f < e for s, e in asset.graph_segments)  # noqa: E731
        assert all(inside(t.src) and inside(t.dst) for t in asset.transitions)
    code = main(["bake", str(root / "clip.mp4"), "-o", str(tmp_path / "c.ptex"), "--motifs", "3", "--end", "450",
                 "--join-floor", str(floor), "--no-join-flow"])
    text = capsys.readouterr().out
    assert code == 0 and f"{len(held.below_floor)} more dropped, their frames overlapping under 0.90" in text, text


def test_images_mixing_rgba_and_rgb_are_refused(tmp_path, capsys):
    img = np.zeros((60, 80, 4), np.uint8)
    img[10:50, 30:50] = 255
    for i in range(80):
        cv2.imwrite(str(tmp_path / f"{i:03d}.png"), img if i < 40 else img[..., :3])
    _bad([tmp_path, "-o", tmp_path / "x.ptex", "--motif-length", "8"], capsys, "lacks an alpha channel")


def test_footage_without_a_person_is_refused(tmp_path, capsys):
    fp = generate(n_frames=120, size=(160, 120), seed=0, background="green")
    for i in range(120):
        cv2.imwrite(str(tmp_path / f"{i:03d}.png"), fp.background)
    _bad([tmp_path, "-o", tmp_path / "x.ptex", "--segment", "chroma"], capsys, "no person was found")


def test_a_failed_bake_leaves_the_previous_asset_untouched(baked, tmp_path):
    _, _, root = baked
    target = tmp_path / "keep.ptex"
    target.write_bytes((root / "actor.ptex").read_bytes())
    before = target.read_bytes()
    with pytest.raises(BakeError):
        bake(root / "clip.mp4", target, motif_length=40, names={"x": 40})
    assert target.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.ptex"]


def test_fewer_motifs_than_asked_is_a_warning(baked, tmp_path):
    _, _, root = baked
    with pytest.warns(BakeWarning, match="actions of the 40 asked for"):
        r = bake(root / "clip.mp4", tmp_path / "w.ptex", motifs=40, join_flow=False)
    assert 1 <= len(r.motifs) < 40


def test_bad_options_are_refused():
    with pytest.raises(BakeError, match="unknown bake option"):
        bake("x.mp4", "y.ptex", colour="red")
    with pytest.raises(BakeError, match="--method"):
        bake("x.mp4", "y.ptex", method="fast")


def test_feet_stay_on_the_floor_through_a_jump():
    from peopletex.bake.pipeline import ground_anchors

    n = 90
    anchors = np.zeros((n, 4))
    anchors[:, 3] = 200.0
    anchors[40:52, 3] = 200.0 - 30 * np.sin(np.linspace(0, np.pi, 12))  # a 12-frame jump
    anchors[80:, 3] = np.nan  # no person
    feet = ground_anchors(anchors, fps=30)[:, 3]
    assert np.allclose(feet[:80], 200.0)
    assert np.isnan(feet[80:]).all()


def _true_mask_signal(fp):
    rows = []
    for i in range(len(fp)):
        mask = fp.mask(i) > 127
        x, y, w, h = cv2.boundingRect(mask.view(np.uint8))
        rows.append(frame_features(Matte(mask.shape, (x, y, w, h), (0, 0), mask, None)))
    return motif_signal(features_table(rows), "aspect")


def test_auto_motif_length_follows_the_length_of_the_actions():
    from peopletex.bake.discovery import choose_motif_length

    short = generate(n_frames=1200, size=(160, 120), seed=0, background="plain")  # 30-48 frame actions
    rng = np.random.default_rng(0)
    script = []
    for _ in range(4):
        for a in rng.permutation(["wave", "squat", "kick", "jump"]):
            script += [("idle", int(rng.integers(20, 40))), (str(a), int(80 * rng.uniform(0.9, 1.1)))]
    long = generate(script=script, size=(160, 120), seed=0, background="plain")  # ~80 frame actions
    m_short, tried = choose_motif_length(*_true_mask_signal(short), fps=30, K=5, R=None, rest=None)
    m_long, _ = choose_motif_length(*_true_mask_signal(long), fps=30, K=6, R=None, rest=None)
    assert [m for m, _ in tried] == [20, 40, 80, 160]
    assert (m_short, m_long) == (40, 80)


def test_cli_takes_auto_motif_length(baked, tmp_path, capsys):
    _, _, root = baked
    code = main(["bake", str(root / "clip.mp4"), "-o", str(tmp_path / "a.ptex"), "--motif-length", "auto",
                 "--motifs", "4", "--no-join-flow"])
    assert code == 0
    text = capsys.readouterr().out
    assert "motif length chosen from: 20 frames" in text
    assert "morph flows: none (every morph is drawn along its lines)" in text
    with pytest.raises(SystemExit) as exc:  # argparse: usage and exit status 2
        main(["bake", str(root / "clip.mp4"), "-o", str(tmp_path / "b.ptex"), "--motif-length", "long"])
    assert exc.value.code == 2
    assert "is not a number of frames or 'auto'" in capsys.readouterr().err


def test_peopletex_bake_is_callable_whatever_was_imported_first(tmp_path):
    import subprocess
    import sys

    code = ("import peopletex.bake.pipeline, peopletex, peopletex.bake.motifs\n"
            "assert callable(peopletex.bake)\n"
            "try:\n    peopletex.bake('missing.mp4', 'x.ptex')\n"
            "except peopletex.BakeError as e:\n    print('ok', e)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("ok ") and "does not exist" in out.stdout


def _writes_beside(pid, out):
    """Whether process ``pid`` has a temporary file of ``out`` open (its spool: unnamed on POSIX, so
    looked for among the process's descriptors where /proc lists them)."""
    import os
    import time
    from pathlib import Path

    fds = Path(f"/proc/{pid}/fd")
    if not fds.is_dir():  # no /proc: the bake is given the time to open its spool
        time.sleep(3)
        return True
    for fd in list(fds.iterdir()):
        try:
            if os.readlink(fd).startswith(str(out.parent / f"{out.name}.tmp-")):
                return True
        except OSError:
            pass
    return False


def test_a_terminated_bake_leaves_no_file_behind(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    fp = generate(n_frames=600, size=(320, 240), seed=5, background="textured")
    video = write_video(fp, str(tmp_path / "clip.mp4"))
    out = tmp_path / "out" / "a.ptex"
    out.parent.mkdir()
    proc = subprocess.Popen([sys.executable, "-m", "peopletex", "bake", str(video), "-o", str(out),
                             "--segment", "person", "-q"], stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 60
    while not _writes_beside(proc.pid, out) and time.time() < deadline and proc.poll() is None:
        time.sleep(0.05)
    assert proc.poll() is None, "the bake ended before it could be terminated"
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143 and "terminated" in err, (proc.returncode, err[-2000:])
    assert list(out.parent.iterdir()) == []


@pytest.mark.parametrize("what", ["text file named .mp4", "missing background image"])
def test_bad_input_prints_one_line_without_opencv_noise(tmp_path, what):
    import subprocess
    import sys

    bad = tmp_path / "clip.mp4"
    bad.write_text("not a video\n")
    args = [str(bad)]
    if what == "missing background image":
        fp = generate(n_frames=20, size=(80, 60), seed=1, background="plain")
        args = [str(write_video(fp, str(tmp_path / "ok.mp4"))), "--segment", "plate",
                "--background", str(tmp_path / "nope.png")]
    proc = subprocess.run([sys.executable, "-m", "peopletex", "bake", *args, "-o", str(tmp_path / "a.ptex")],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and proc.stderr.startswith("peopletex bake: error:"), proc.stderr


def test_footage_where_nothing_repeats_is_refused(tmp_path, capsys):
    script = [("idle", 25), ("wave", 45), ("idle", 25), ("kick", 35), ("idle", 25), ("squat", 45), ("idle", 30)]
    fp = generate(script=script, size=(160, 120), seed=2, background="green")
    video = write_video(fp, str(tmp_path / "once.mp4"))
    code = main(["bake", str(video), "-o", str(tmp_path / "o.ptex")])
    err = capsys.readouterr().err
    assert code == 2 and "no repeated action was found" in err, err
    assert not (tmp_path / "o.ptex").exists()


@pytest.mark.parametrize("block", [4096, 7])
def test_running_median_is_the_nanmedian_of_each_window(monkeypatch, block):
    from peopletex.bake import features

    monkeypatch.setattr(features, "MEDIAN_BLOCK", block)  # 7: windows sorted a few frames at a time
    rng = np.random.default_rng(3)
    for trial in range(60):
        n, half = int(rng.integers(0, 120)), int(rng.integers(1, 20))
        v = rng.normal(size=n) * 50
        if trial % 2:
            v = np.round(v)  # ties
        v[rng.random(n) < rng.random()] = np.nan
        want = v.copy()
        for i in np.flatnonzero(np.isfinite(v)):
            want[i] = np.nanmedian(v[max(0, i - half): i + half + 1])
        assert np.array_equal(features.running_median(v, half), want, equal_nan=True), (trial, n, half)
