"""Root motion: the baker's per-frame feet displacement and the sprite's ``root_motion``."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from asset_builders import TINY, write_asset

import peopletex
from peopletex.asset_format import AssetError, load
from peopletex.bake.pipeline import BakeWarning, bake
from peopletex.bake.root_motion import root_motion, soles_x
from peopletex.sample_footage import generate, write_video
from peopletex.runtime.sprite import Sprite


def test_soles_follow_the_foot_on_the_ground():
    mask = np.zeros((100, 60), bool)
    mask[:90, 20:40] = True  # body and the standing leg
    mask[90:100, 22:30] = True  # the standing foot, on the floor
    mask[60:70, 40:58] = True  # the other leg lifted sideways, off the floor
    assert soles_x(mask, 100.0) == pytest.approx(100.0 + 25.5, abs=2.5)
    assert np.isnan(soles_x(np.zeros((5, 5), bool), 0.0))


def test_standing_is_no_motion_and_walking_is():
    fps, n, height = 30.0, 120, 200.0
    rng = np.random.default_rng(0)
    soles = 300.0 + rng.normal(0, 1.5, n)  # a standing person, the matte's edge jittering
    soles[60:] += np.arange(60) * 3.0  # then walking right at 3 px a frame (0.45 heights a second)
    floor = np.full(n, 400.0)
    anchor = 300.0 + np.where(np.arange(n) >= 60, (np.arange(n) - 60) * 3.0, 0.0)
    anchor[:60] += 4.0 * np.sin(np.arange(60) / 3)  # the arms swinging move the anchor, not the feet
    rm = root_motion(soles, anchor, floor, height, fps)
    assert rm.dtype == np.float32 and rm.shape == (n, 2)
    assert np.all(rm[:50] == 0)  # no drift while standing, though the anchor swayed
    assert np.all(rm[70:115, 0] == pytest.approx(3.0))  # walking: the anchor's own steps
    assert abs(rm[:, 0].sum() - 3.0 * 59) < 12  # the walk's whole length, give or take its start
    assert np.all(rm[:, 1] == 0)


def test_frames_without_a_person_have_no_motion():
    soles = np.array([10.0, 20, 30, np.nan, 50, 60, 70, 80])
    rm = root_motion(soles, soles, np.where(np.isnan(soles), np.nan, 5.0), 10.0, 2.0)
    assert rm[3].tolist() == [0, 0] and rm[4].tolist() == [0, 0] and rm[0].tolist() == [0, 0]


def _sprite(tmp_path, rm, **kw):
    a = load(write_asset(tmp_path / "rm.ptex", **dict(TINY, root_motion=rm)))
    return Sprite(a, **kw)


def test_sprite_root_motion_sums_the_frames_it_crossed(tmp_path):
    n = TINY["n"]
    rm = np.zeros((n, 2), np.float32)
    rm[:, 0] = 2.0
    rm[:, 1] = -0.5
    s = _sprite(tmp_path, rm, start_frame=0)
    s.update(0.0)
    assert s.root_motion == (0.0, 0.0)
    s.update(0.35)  # 10 fps: three frames crossed, 0 -> 3, no fork on the way when idle
    assert s.frame == 3 and s.root_motion == pytest.approx((6.0, -1.5))
    s.pause()
    s.update(0.5)
    assert s.root_motion == (0.0, 0.0)  # paused: nothing moved


def test_root_motion_through_a_morph_weights_each_stream_as_drawn(tmp_path):
    n = TINY["n"]
    rm = np.zeros((n, 2), np.float32)
    rm[:20, 0] = 1.0  # the a stream (the kick's first occurrence) moves 1 a frame
    rm[20:, 0] = 5.0  # the b stream (the second occurrence) moves 5
    s = _sprite(tmp_path, rm, start_frame=13, morph_frames=4)
    s.perform("kick")  # at 13: the fork 14 -> 35 launches at once, a stream 14 (its cap), b from 31
    steps = []
    for _ in range(6):
        s.update(0.1)
        steps.append(s.root_motion[0])
    # the launch: a steps 13 -> 14 at weight 1 - 1/5 and b only jumped; then a is held at the fork's
    # source and b steps at weight t = 2/5 .. 4/5; then plain frames of the b stream
    assert steps == pytest.approx([0.8, 2.0, 3.0, 4.0, 5.0, 5.0])


def test_assets_without_root_motion_never_move(tmp_path):
    s = Sprite(load(write_asset(tmp_path / "none.ptex", **TINY)), start_frame=0)
    assert s.asset.root_motion is None
    s.update(1.0)
    assert s.root_motion == (0.0, 0.0)


@pytest.mark.parametrize("bad, message", [
    (np.full((40, 2), np.nan, np.float32), "non-finite displacement"),
    (np.zeros((39, 2), np.float32), "shape"),
    (np.full((40, 2), 1e9, np.float32), "displacement above"),
])
def test_bad_root_motion_is_refused(tmp_path, bad, message):
    with pytest.raises(AssetError, match=message):
        write_asset(tmp_path / "bad.ptex", **dict(TINY, root_motion=bad))


def test_a_baked_sidestep_moves_the_sprite_as_far_as_the_person_walked(tmp_path):
    # Rest, walk 20 % of the width to the right during the next rest, an action in place, walk back.
    script = [("idle", 30), ("squat", 40), ("idle", 40, 1.0, 0.1), ("kick", 35), ("idle", 40, 1.0, -0.1),
              ("squat", 40), ("idle", 30)]
    fp = generate(script=script, size=(320, 240), seed=1, background="green", drift=0.1)
    video = write_video(fp, str(tmp_path / "walk.mp4"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BakeWarning)
        r = bake(video, tmp_path / "walk.ptex", motifs=1, join_flow=False)
    with peopletex.load(r.path) as a:
        rm = np.asarray(a.root_motion)
    w = fp.size[0]
    walk1 = slice(70, 110)
    assert rm[walk1, 0].sum() == pytest.approx(0.1 * w, abs=0.25 * 0.1 * w)  # 32 px right
    assert rm[110:145, 0].sum() == pytest.approx(0.0, abs=2.0)  # the kick is done in place
    assert rm[145:185, 0].sum() == pytest.approx(-0.2 * w, abs=0.25 * 0.2 * w)  # 64 px back left
    assert abs(rm[:70, 0]).sum() < 2.0  # standing and squatting: no drift
