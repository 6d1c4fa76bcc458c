"""The skeleton: BlazePose landmarks baked per frame with --pose, and the ordered worker pool it runs on."""

from __future__ import annotations

import threading
import time
import warnings

import cv2
import numpy as np
import pytest

import peopletex
from peopletex.bake.pipeline import BakeWarning, bake
from peopletex.bake.person_matte import largest_box
from peopletex.bake.pose import L_ANKLE, L_HIP, L_SHOULDER, NOSE, R_ANKLE, R_HIP, R_SHOULDER, PoseModel
from peopletex.bake.stages import run_pool
from peopletex.sample_footage import generate
from peopletex.errors import BakeError


def _bake(*args, **kw):
    """A bake without morph flows, which these tests do not look at (tests/test_join_flow.py does)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BakeWarning)
        return bake(*args, **{"join_flow": False, **kw})


@pytest.fixture(scope="module")
def kth_with_pose(shared_footage, tmp_path_factory):
    """kth_boxing's first 120 frames baked with the skeleton and --signal auto, once for the tests below."""
    return _bake(shared_footage / "kth_boxing.avi", tmp_path_factory.mktemp("kth") / "a.ptex", signal="auto",
                 pose=True, end=120, motif_length=8)


def test_pose_of_a_real_person_is_anatomical(kth_with_pose, capsys):
    r = kth_with_pose
    assert r.path.exists()
    with peopletex.load(r.path) as a:
        pose = a.pose
        assert pose is not None and pose.found.mean() > 0.95
        lm = pose.landmarks[pose.found]
        y = np.median(lm[:, :, 1], axis=0)
        shoulders, hips, ankles = y[[L_SHOULDER, R_SHOULDER]].mean(), y[[L_HIP, R_HIP]].mean(), y[[L_ANKLE, R_ANKLE]].mean()
        assert y[NOSE] < shoulders < hips < ankles  # head to feet, in image rows
        boxes = a.placements[pose.found]
        # The landmarks lie on the person: inside the crop, the ankles near its bottom.
        x_in = (lm[:, :, 0] >= boxes[:, None, 0] - 5) & (lm[:, :, 0] <= boxes[:, None, 0] + boxes[:, None, 2] + 5)
        assert x_in.mean() > 0.95
        bottom = boxes[:, 1] + boxes[:, 3]
        feet = lm[:, [L_ANKLE, R_ANKLE], 1].max(axis=1)
        assert np.median(np.abs(bottom - feet) / boxes[:, 3]) < 0.12
        assert a.bake_settings["pose"] is True
        # Bones seen in both frames of a join are morph lines beside the (at most four) box edges.
        assert a.transitions and max(len(t.lines) for t in a.transitions) > 4
    from peopletex.cli import main

    assert main(["inspect", str(r.path)]) == 0
    assert f"skeleton: 33 landmarks in {int(pose.found.sum())} of 120 frames" in capsys.readouterr().out


def test_the_runtime_makes_every_baked_joins_bone_lines_again_at_its_frames(kth_with_pose):
    # The lines of each morph step are the join's named lines taken in the step's frames
    # (runtime/step_lines.py); at the join's own frames they are the baked ones, bones too.
    from peopletex.asset_format import LINE_BONE
    from peopletex.runtime.step_lines import StepLines

    with peopletex.load(kth_with_pose.path) as a:
        steps = StepLines(a)
        bones = 0
        for t in a.transitions:
            got = steps.lines(t, t.src, t.dst)
            assert got.shape == t.lines.shape and got.tobytes() == t.lines.tobytes(), t
            bones += int((t.line_ids >= LINE_BONE).sum())
        assert bones > len(a.transitions)


def test_frames_without_a_person_have_no_pose(tmp_path):
    fp = generate(n_frames=70, size=(320, 240), seed=8, background="plain")
    d = tmp_path / "clip"
    d.mkdir()
    for i in range(70):
        frame = fp.background if 30 <= i < 40 else fp[i]
        cv2.imwrite(str(d / f"{i:04d}.png"), frame)
    r = _bake(str(d), tmp_path / "a.ptex", segment="plate", background=str(_plate(tmp_path, fp)),
              pose=True, motif_length=8)
    with peopletex.load(r.path) as a:
        found = a.pose.found
        assert not found[30:40].any() and (a.pose.presence[30:40] == 0).all()
        empty = a.placements[:, 2] == 0
        assert not (found & empty).any()


def _plate(tmp_path, fp):
    path = tmp_path / "plate.png"
    cv2.imwrite(str(path), fp.background)
    return path


def test_pose_model_on_no_box_is_no_pose():
    pose = PoseModel()(np.zeros((40, 40, 3), np.uint8), None)
    assert pose.presence == 0 and np.isnan(pose.landmarks).all()


def test_largest_box_of_a_score():
    s = np.zeros((100, 120), np.float32)
    s[20:60, 30:50] = 1.0
    s[0:3, 0:3] = 1.0  # a speck
    assert largest_box(s, 0.5, max_side=320) == (30, 20, 20, 40)
    assert largest_box(s, 0.5, origin=(5, 7)) == (35, 27, 20, 40)
    assert largest_box(np.zeros((10, 10), np.float32), 0.5) is None


def test_pool_keeps_order_uses_threads_and_raises_in_order():
    made = []

    def make():
        made.append(threading.get_ident())

        def fn(x):
            time.sleep(0.01 * (x % 3))
            if x == 7:
                raise BakeError("seven")
            return x * x

        return fn

    assert list(run_pool(range(7), make, workers=3, depth=4)) == [x * x for x in range(7)]
    assert 1 <= len(set(made)) <= 3
    got = []
    with pytest.raises(BakeError, match="seven"):
        for v in run_pool(range(10), make, workers=2, depth=3):
            got.append(v)
    assert got == [x * x for x in range(7)]


def test_pose_signal_bake_and_its_errors(shared_footage, tmp_path):
    from peopletex.bake.features import motif_signal

    r = _bake(shared_footage / "kth_boxing.avi", tmp_path / "k.ptex", signal="pose", end=120, motif_length=8)
    assert r.motifs and r.series.shape[1] == 4  # four principal components of the joints
    with peopletex.load(r.path) as a:
        assert a.pose is not None and a.bake_settings["signal"] == "pose"
    feats = {"aspect": np.ones(10, np.float32)}
    with pytest.raises(BakeError, match="--pose"):
        motif_signal(feats, "pose", None)
    with pytest.raises(BakeError, match="no skeleton"):
        motif_signal(feats, "pose", np.full((10, 4), np.nan))


def test_signal_auto_takes_the_skeleton_only_where_one_was_baked(kth_with_pose, shared_footage, tmp_path):
    r = kth_with_pose
    assert any("--signal auto used the skeleton" in w for w in r.warnings) and r.series.shape[1] == 4
    with peopletex.load(r.path) as a:
        assert a.bake_settings["signal"] == "auto" and a.bake_settings["signal_used"] == "pose"
    r = _bake(shared_footage / "kth_boxing.avi", tmp_path / "b.ptex", signal="auto", end=120, motif_length=8)
    assert r.series.shape[1] == 5  # no --pose: the box features (multi)
    with peopletex.load(r.path) as a:
        assert a.pose is None and a.bake_settings["signal_used"] == "multi"
