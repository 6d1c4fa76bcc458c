"""Bakes of the real clips in ../shared/footage (skipped where that folder is absent)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import peopletex
from peopletex.bake.pipeline import BakeWarning, bake
from peopletex.errors import BakeError


def _bake(path, out, **kw):
    """A bake of a real clip; without morph flows, which these tests do not look at (tests/test_join_flow.py does)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BakeWarning)
        return bake(path, out, **{"join_flow": False, **kw})


def test_walk_wall_with_a_median_plate_finds_the_walk_cycle(shared_footage, tmp_path):
    r = _bake(shared_footage / "walk_wall.mp4", tmp_path / "w.ptex", segment="median", motif_length=30)
    # The travel channel keeps her two walks apart: steps to the left (frames about 60-150) are one
    # action, steps back to the right (about 190-330) another.
    left, right = sorted(r.motifs[:2], key=lambda mo: mo.occurrences[0][0])
    assert left.count >= 3 and right.count >= 3
    assert all(e <= 170 for _, e in left.occurrences) and all(s >= 170 for s, _ in right.occurrences)
    # Occurrences lie where she is walking in full view, never in the empty end.
    assert all(16 <= s and e <= 345 for mo in (left, right) for s, e in mo.occurrences)
    with peopletex.load(r.path) as a:
        assert a.bake_settings["signal_used"] == "multi+travel"
        from peopletex.runtime.graph import playback_graph
        g = playback_graph(a)
        names = {a.action(n).motif: n for n in a.actions}
        assert g.travel(names[left.id])[0] < -100 < 100 < g.travel(names[right.id])[0]
        empty = [i for i in range(a.frame_count) if a.placement(i).w == 0]
        assert set(range(360, 401)) <= set(empty)
        # In the first frames she is already half in view at the right edge:
        # those frames stay in the asset but out of the playable graph.
        p = a.placement(0)
        assert p.w > 0 and p.x + p.w == 1280
        playable = np.zeros(a.frame_count, bool)
        for s, e in a.graph_segments:
            playable[s:e] = True
        assert not playable[0]
        assert all(playable[t.src] and playable[t.dst] for t in a.transitions)
        h = np.median([a.placement(i).h for i in range(100, 300)])
        assert 380 < h < 480  # she is about 420 px tall at 1280x720
    assert any("cut by the frame's edge" in w for w in r.warnings)


def test_kth_boxing_by_colour_tracking(shared_footage, tmp_path):
    r = _bake(shared_footage / "kth_boxing.avi", tmp_path / "k.ptex", segment="color",
              color="0,0,0:180,255,80", motif_length=8, motifs=3, signal="aspect")
    assert len(r.motifs) == 3 and all(mo.count >= 5 for mo in r.motifs)
    assert sum(e - s for s, e in r.segments) > 300


def test_kth_boxing_median_plate_is_refused(shared_footage, tmp_path):
    with pytest.raises(BakeError, match="temporal median contains them"):
        _bake(shared_footage / "kth_boxing.avi", tmp_path / "k.ptex", segment="median")
    assert not (tmp_path / "k.ptex").exists()


def test_lateral_raise_median_plate_is_refused(shared_footage, tmp_path):
    with pytest.raises(BakeError, match="--segment person"):
        _bake(shared_footage / "lateral_raise.mp4", tmp_path / "l.ptex", segment="median")
    assert list(tmp_path.iterdir()) == []


def test_lateral_raise_bakes_by_default_to_the_whole_man(shared_footage, tmp_path):
    r = _bake(shared_footage / "lateral_raise.mp4", tmp_path / "l.ptex", end=160)
    assert r.segmentation.startswith("learned person matte") and "not clean" in r.segmentation_chosen
    assert not r.matte_check.problems
    with peopletex.load(r.path) as a:
        boxes = np.array([tuple(a.placement(i))[:4] for i in range(a.frame_count)])
    # Head to feet (he stands about 600 px tall in 720), never the wall or the floor.
    assert (boxes[:, 2] > 0).all()
    assert 540 < np.median(boxes[:, 3]) < 700 and np.median(boxes[:, 2]) < 700


def test_kth_boxing_bakes_by_default_to_the_whole_man(shared_footage, tmp_path):
    r = _bake(shared_footage / "kth_boxing.avi", tmp_path / "k.ptex")
    assert r.segmentation.startswith("learned person matte")
    with peopletex.load(r.path) as a:
        h = np.array([a.placement(i).h for i in range(a.frame_count)])
    assert (h > 0).mean() > 0.95 and 75 < np.median(h[h > 0]) < 120  # his whole height, feet included


def test_group_exercise_one_person_by_colour_and_roi(shared_footage, tmp_path):
    r = _bake(shared_footage / "group_exercise.avi", tmp_path / "g.ptex", segment="color",
              color="purple", roi="135,60,100,228")
    assert r.fps == 10 and r.motifs[0].count >= 10
    with peopletex.load(r.path) as a:
        assert a.source_size == (100, 228)



def test_group_exercise_one_whole_person_with_roi_white_top_included(shared_footage, tmp_path):
    r = _bake(shared_footage / "group_exercise.avi", tmp_path / "g.ptex", roi="135,60,100,228")
    assert r.segmentation.startswith("learned person matte")
    with peopletex.load(r.path) as a:
        whites, heights = [], []
        for i in range(0, a.frame_count, 20):
            rgba = a.frame(i)
            if rgba.size == 0:
                continue
            opaque = rgba[..., 3] > 200
            white = (rgba[..., :3].min(axis=2) > 170) & opaque
            whites.append(white.sum() / max(1, opaque.sum()))
            heights.append(a.placement(i).h)
    # The white top is part of the sprite (colour tracking of the purple suit loses it).
    assert np.median(whites) > 0.08
    assert np.median(heights) > 110  # head to feet


def test_group_exercise_warns_of_the_others_in_view(shared_footage, tmp_path):
    r = _bake(shared_footage / "group_exercise.avi", tmp_path / "g.ptex", end=120)
    assert any("in view" in w for w in r.warnings)
