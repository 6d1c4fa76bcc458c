"""Transitions (paper section 3.1), morph lines (3.2) and the motif graph."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from peopletex.bake.pruning import prune
from peopletex.bake.motifs import FoundMotif
from peopletex.bake.matte import SegmentSettings, clean_mask
from peopletex.bake.silhouette import GRID, comparison_matrix, normalized_silhouette
from peopletex.asset_format.values import TransitionKind
from peopletex.bake.transitions import Join, best_consecutive_pair, edge_positions, find_forks, fixed_edge_table
from reference_frame_pass import normalized_silhouette_reference, shade_reference
from reference_transitions import (comparison_matrix_levels_reference, comparison_matrix_reference,
                                  find_forks_reference, fixed_edges_reference, mirror_morph_lines, morph_lines,
                                  prune_reference)


def test_comparison_matrix_equals_the_per_pair_computation():
    rng = np.random.default_rng(0)
    a = rng.random((7, 30)).astype(np.float32)
    b = rng.random((5, 30)).astype(np.float32)
    np.testing.assert_allclose(comparison_matrix(a, b), comparison_matrix_reference(a, b), atol=1e-5)
    # exactly the per-pair sums on the silhouettes' levels, in whole numbers
    assert comparison_matrix(a, b).tobytes() == comparison_matrix_levels_reference(a, b).tobytes()


def test_comparison_matrix_does_not_depend_on_which_rows_are_computed_together():
    # float32 BLAS gives a row of a large product other bits than the same row alone
    rng = np.random.default_rng(1)
    a = rng.random((700, GRID[0] * GRID[1])).astype(np.float32)
    b = rng.random((600, GRID[0] * GRID[1])).astype(np.float32)
    whole = comparison_matrix(a, b)
    assert whole[:512].tobytes() == comparison_matrix(a[:512], b).tobytes()
    assert whole[5:9, 100:300].tobytes() == comparison_matrix(a[5:9], b[100:300]).tobytes()
    assert whole[3:4].tobytes() == comparison_matrix_levels_reference(a[3:4], b).tobytes()


def test_comparison_matrix_does_not_depend_on_the_blas_threads(tmp_path):
    """The same bits on one BLAS thread as on two (a machine's core count must not change an asset)."""
    import os
    import subprocess
    import sys

    script = tmp_path / "xi.py"
    script.write_text(
        "import hashlib, numpy as np\n"
        "from peopletex.bake.silhouette import comparison_matrix\n"
        "rng = np.random.default_rng(2)\n"
        "a = rng.random((900, 960)).astype(np.float32); b = rng.random((800, 960)).astype(np.float32)\n"
        "print(hashlib.sha256(comparison_matrix(a, b).tobytes()).hexdigest())\n")
    digests = set()
    for threads in ("1", "2"):
        env = dict(os.environ, OPENBLAS_NUM_THREADS=threads, OMP_NUM_THREADS=threads)
        run = subprocess.run([sys.executable, str(script)], env=env, capture_output=True, text=True, check=True)
        digests.add(run.stdout.strip())
    assert len(digests) == 1


def test_comparison_matrix_refuses_values_that_are_not_a_silhouette():
    a = np.zeros((2, 4), np.float32)
    b = np.full((3, 4), 1.0 + 1e-7, np.float32)  # an ulp over 1, as area averaging may leave: taken as 1
    assert np.array_equal(comparison_matrix(a, b), np.ones((2, 3), np.float32))
    for bad in (2.0, -0.5, np.nan):
        with pytest.raises(ValueError, match=r"\[0, 1\]"):
            comparison_matrix(a, np.full((3, 4), bad, np.float32))


def _figure(size, x, y, scale):
    """A person-like shape (body, head, one arm) as a frame and its matte."""
    h, w = size
    score = np.zeros((h, w), np.float32)
    cv2.ellipse(score, (x, y), (int(12 * scale), int(40 * scale)), 0, 0, 360, 1.0, -1)
    cv2.circle(score, (x, y - int(50 * scale)), int(10 * scale), 1.0, -1)
    cv2.line(score, (x, y - int(20 * scale)), (x + int(30 * scale), y - int(45 * scale)), 1.0, max(1, int(6 * scale)))
    frame = np.full((h, w, 3), 30, np.uint8)
    frame[score > 0] = (200, 180, 160)
    matte = clean_mask(score, SegmentSettings(open_px=0, close_px=0, feather_px=0))
    return frame, matte


def _sil(frame, matte):
    from peopletex.bake.features import frame_features

    f = frame_features(matte)
    return normalized_silhouette(frame, matte, (f[6], f[7]))


def test_silhouettes_are_aligned_by_centroid_and_scaled_by_bbox():
    a = _sil(*_figure((240, 320), 100, 130, 1.0))
    b = _sil(*_figure((240, 320), 220, 110, 1.0))  # moved
    c = _sil(*_figure((240, 320), 160, 120, 1.5))  # moved and larger
    other_frame, other_matte = _figure((240, 320), 100, 130, 1.0)
    other_frame = cv2.flip(other_frame, 1)  # mirrored pose: a different silhouette
    d = _sil(other_frame, clean_mask((cv2.flip(other_matte.full("alpha"), 1) > 0).astype(np.float32),
                                     SegmentSettings(open_px=0, close_px=0, feather_px=0)))
    xi = comparison_matrix(np.stack([a]), np.stack([b, c, d]))[0]
    assert xi[0] < 1e-3 and xi[1] < 0.01
    assert xi[2] > 5 * max(xi[0], xi[1])


@pytest.mark.parametrize("seed", range(24))
def test_silhouettes_equal_the_whole_span_shrunk_at_once(seed):
    """The two one-way passes over the person's rows give the one resize of the whole span,
    wherever the centroid sits in the box, for small boxes (interpolated up) and BGRA frames."""
    rng = np.random.default_rng(seed)
    axes = (int(rng.integers(2, 40)), int(rng.integers(2, 80)))
    score = np.zeros((240, 320), np.float32)
    cv2.ellipse(score, (int(rng.integers(0, 320)), int(rng.integers(0, 240))), axes, float(rng.uniform(0, 180)),
                0, 360, 1.0, -1)
    matte = clean_mask(cv2.GaussianBlur(score, (0, 0), 2.0), SegmentSettings(min_area=0))
    frame = rng.integers(0, 256, (240, 320, 4 if seed % 3 == 0 else 3), dtype=np.uint8)
    if seed % 3 == 0:
        frame = np.dstack([frame, np.full(frame.shape[:2], 255, np.uint8)])
    x, y, w, h = matte.bbox
    centroid = (x + rng.uniform(0, w), y + rng.uniform(0, h))
    got = normalized_silhouette(frame, matte, centroid)
    np.testing.assert_allclose(got, normalized_silhouette_reference(frame, matte, centroid), atol=1e-6)


def test_best_consecutive_pair_is_the_brute_force_minimum():
    rng = np.random.default_rng(2)
    xi = rng.random((9, 11))
    f, g, cost = best_consecutive_pair(xi)
    ref = min((xi[i, j] + xi[i + 1, j + 1], i, j) for i in range(8) for j in range(10))
    assert (cost, f, g) == pytest.approx(ref)


def test_forks_jump_between_occurrences_where_silhouettes_match():
    # Two occurrences of one motif: the same 20-frame movement; frames 40.. repeat 0.. exactly.
    rng = np.random.default_rng(3)
    base = rng.random((20, 16)).astype(np.float32)
    sil = np.concatenate([base, rng.random((20, 16)).astype(np.float32), base, rng.random((20, 16))]).astype(np.float32)
    valid = np.ones(80, bool)
    motif = FoundMotif(0, 20, 0, [(0, 20), (40, 60)])
    forks = find_forks(sil, valid, [motif], ends=[80], exit_window=3)
    assert all(isinstance(f, Join) and isinstance(f.kind, TransitionKind) for f in forks)
    inside = [f for f in forks if f.kind is TransitionKind.FORK]
    assert len(inside) == 2  # alpha -> beta and beta -> alpha
    for f in inside:
        assert f.cost == pytest.approx(0.0, abs=1e-6) and f.motif == 0
        assert (f.src + 40) % 80 + 1 == f.dst or (f.src - 40) + 1 == f.dst  # beta's next frame after the match
    exits = [f for f in forks if f.kind is TransitionKind.EXIT]
    assert exits and all(f.motif == -1 for f in exits)
    assert all(f.src + 1 != f.dst for f in forks)


def test_the_pair_table_of_all_ranges_at_once_holds_each_blocks_best_consecutive_pair():
    from peopletex.bake.transitions import _Comparisons

    rng = np.random.default_rng(2)
    for trial in range(40):
        n = int(rng.integers(20, 80))
        sil = (np.round(rng.random((n, 6)) * 3) / 3).astype(np.float32)  # coarse values: many ties
        valid = rng.random(n) > 0.15  # frames without a person: infinite errors
        def some_ranges(k):
            out = []
            for _ in range(k):
                a = int(rng.integers(0, n))
                out.append((a, min(n, a + int(rng.integers(0, 12)))))  # some of fewer than two frames
            return out
        rows, cols = some_ranges(int(rng.integers(1, 8))), some_ranges(int(rng.integers(1, 8)))
        c = _Comparisons(sil, valid, rows, cols)
        f, g, cost, ok = c.pair_table(rows, cols)
        assert f.shape == g.shape == cost.shape == ok.shape == (len(rows), len(cols))
        for i, (a0, a1) in enumerate(rows):
            for j, (b0, b1) in enumerate(cols):
                if a1 - a0 < 2 or b1 - b0 < 2:
                    assert not ok[i, j]
                    continue
                r0, c0 = c.row_at[a0], c.col_at[b0]
                want = best_consecutive_pair(c.xi[r0:r0 + a1 - a0, c0:c0 + b1 - b0],
                                             lead=c.lead[r0:r0 + a1 - a0, c0:c0 + b1 - b0])
                assert ok[i, j] and (int(f[i, j]), int(g[i, j]), float(cost[i, j])) == want, (trial, i, j)


def test_the_fixed_edge_table_is_each_frames_window_sliced():
    rng = np.random.default_rng(1)
    for trial in range(200):
        n, window, threshold = int(rng.integers(0, 50)), int(rng.integers(1, 7)), float(rng.uniform(0.5, 5))
        edges = np.round(rng.normal(size=(n, 4)) * 3, int(rng.integers(0, 3))) + 100
        edges[rng.random((n, 4)) < rng.random() * 0.5] = np.nan  # frames without a person
        if trial % 4 == 0:
            edges[rng.random((n, 4)) < 0.05] = np.inf
        want = np.array([fixed_edges_reference(edges, f, threshold, window) for f in range(n)], bool).reshape(n, 4)
        assert np.array_equal(fixed_edge_table(edges, threshold, window), want), trial


def test_fixed_edges_over_plus_minus_five_frames():
    n = 30
    feats = {"bbox_x": np.full(n, 10.0), "bbox_y": np.full(n, 20.0),
             "bbox_w": np.full(n, 40.0), "bbox_h": np.full(n, 100.0)}
    feats["bbox_w"][12:18] = np.linspace(40, 60, 6)  # right edge moves around frame 15
    edges = edge_positions(feats)
    fixed = fixed_edge_table(edges, threshold=2.0)
    assert fixed[15].tolist() == [True, False, True, True]
    assert fixed[3].tolist() == [True, True, True, True]
    lines = morph_lines(feats, 15, 3, threshold=2.0)
    assert lines.shape == (3, 8)
    # left edge: x = 10 from the top to the bottom of the box, in both frames
    assert lines[0].tolist() == [10, 20, 10, 120, 10, 20, 10, 120]


def test_graph_keeps_the_largest_loop_and_drops_dead_ends():
    valid = np.ones(100, bool)
    valid[70] = False  # frames 71.. are cut off from 0..69 except by a fork
    forks = [(60, 10), (90, 20)]  # 60 -> 10 closes a loop; 71..99 can leave but never be entered
    g = prune(valid, forks, {"a": [(12, 30)], "b": [(80, 95)]}, lead=0)
    assert g.segments == [(10, 61)]
    assert g.kept == [0]
    assert g.unreachable == ["b"]
    # the morph into 10 shows frames 6..9 first: kept too
    assert prune(valid, forks, {"a": [(12, 30)], "b": [(80, 95)]}).segments == [(6, 61)]


def test_graph_without_any_loop_is_empty():
    g = prune(np.ones(50, bool), [], {"a": [(0, 10)]})
    assert g.segments == [] and g.unreachable == ["a"]


def test_the_frames_a_kept_joins_morph_shows_before_it_lands_stay_playable():
    """A morph into ``dst`` shows frame b from ``dst - k``: those frames of its stretch are kept,
    even where nothing else reaches them, so that frame b runs on through them instead of being
    held; a gap without a person bounds them, and the actions are judged without them."""
    from peopletex.bake.join_flow import MORPH_FRAMES

    valid = np.ones(100, bool)
    valid[50] = False
    forks = [(45, 53), (95, 10)]  # 10..45 -> 53..95 -> 10: the loop; 53's stretch starts at 51
    actions = {"a": [(6, 20)], "b": [(60, 70)]}
    g = prune(valid, forks, actions)
    assert MORPH_FRAMES == 4
    assert g.segments == [(6, 46), (51, 96)]  # 6..9 before 10; 51, 52 before 53 (49 is past the gap)
    assert g.kept == [0, 1] and g.unreachable == ["a"]
    assert prune(valid, forks, actions, lead=0).segments == [(10, 46), (53, 96)]
    assert (g.segments, g.kept, g.unreachable) == prune_reference(valid, forks, actions, MORPH_FRAMES)
    rng = np.random.default_rng(2)
    for _ in range(40):
        n = int(rng.integers(20, 60))
        valid = rng.random(n) > 0.08
        forks = [(int(a), int(b)) for a, b in rng.integers(0, n, (int(rng.integers(1, 6)), 2))]
        acts = {"x": [(3, 9)], "y": [(n - 8, n - 2)]}
        for lead in (0, 1, 4):
            g = prune(valid, forks, acts, lead)
            assert (g.segments, g.kept, g.unreachable) == prune_reference(valid, forks, acts, lead), (valid, forks)


def test_batched_forks_equal_the_per_pair_reference():
    rng = np.random.default_rng(7)
    sil = rng.random((300, 24)).astype(np.float32)
    valid = np.ones(300, bool)
    valid[[57, 140, 141, 299]] = False
    motifs = [FoundMotif(0, 20, 10, [(10, 30), (100, 120), (200, 220)]),
              FoundMotif(1, 15, 40, [(40, 55), (130, 145), (250, 265)])]
    fast = find_forks(sil, valid, motifs, ends=[57, 140, 299], exit_window=5)
    ref = find_forks_reference(sil, valid, motifs, ends=[57, 140, 299], exit_window=5)
    assert [f._replace(cost=0.0) for f in fast] == [f._replace(cost=0.0) for f in ref]
    np.testing.assert_allclose([f.cost for f in fast], [f.cost for f in ref], rtol=1e-5, atol=1e-6)
    assert not any(valid[[f.src, f.dst]].tolist().count(False) for f in fast)


def test_no_fork_turns_a_walker_round():
    from peopletex.bake.transitions import travel_heading

    n = 120
    cx = np.full(n, 500.0)
    cx[0:40] = 500 - 8 * np.arange(40)  # walks left
    cx[40:80] = 180 + 8 * np.arange(40)  # walks right
    # frames 80..119 stand still
    heading = travel_heading(cx, height=400)
    assert (heading[2:38] == -1).all() and (heading[42:78] == 1).all() and (heading[85:] == 0).all()
    rng = np.random.default_rng(4)
    base = rng.random((20, 16)).astype(np.float32)
    sil = np.concatenate([base, base, base, base, base, base])  # every occurrence looks alike
    motif = FoundMotif(0, 20, 0, [(5, 25), (45, 65), (90, 110)])
    valid = np.ones(n, bool)
    forks = find_forks(sil, valid, [motif], ends=[n], exit_window=3, heading=heading)
    ref = find_forks_reference(sil, valid, [motif], ends=[n], exit_window=3, heading=heading)
    assert [(f.src, f.dst) for f in forks] == [(f.src, f.dst) for f in ref]
    assert forks and all(heading[f.src] * heading[f.dst] >= 0 for f in forks)
    within = {(f.src // 40, f.dst // 40) for f in forks if f.kind is TransitionKind.FORK}
    assert (0, 1) not in within and (1, 0) not in within  # left walk <-> right walk refused
    assert {(0, 2), (2, 0), (1, 2), (2, 1)} <= within  # to and from standing still is fine


def _joints(n, rng, spread=0.05):
    j = rng.normal(0, spread, (n, 9, 2)) + np.linspace(-1, 1, 18).reshape(9, 2)
    v = rng.uniform(0.6, 1.0, (n, 9))
    return j, v


def test_batched_forks_with_the_pose_equal_the_reference():
    rng = np.random.default_rng(8)
    sil = rng.random((300, 24)).astype(np.float32)
    valid = np.ones(300, bool)
    valid[[57, 140]] = False
    j, v = _joints(300, rng, spread=0.08)
    j[60:70] = np.nan  # frames without a pose: the silhouette alone decides there
    v[60:70] = 0
    motifs = [FoundMotif(0, 20, 10, [(10, 30), (100, 120), (200, 220)]),
              FoundMotif(1, 15, 40, [(40, 55), (130, 145), (250, 265)])]
    fast = find_forks(sil, valid, motifs, ends=[57, 140, 299], exit_window=5, joints=(j, v))
    ref = find_forks_reference(sil, valid, motifs, ends=[57, 140, 299], exit_window=5, joints=(j, v))
    # (A fork and an exit between the same two frames at equal cost may swap kinds: float rounding.)
    assert fast and [(f.src, f.dst) for f in fast] == [(f.src, f.dst) for f in ref]
    np.testing.assert_allclose([f.cost for f in fast], [f.cost for f in ref], rtol=1e-5, atol=1e-6)
    plain = find_forks(sil, valid, motifs, ends=[57, 140, 299], exit_window=5)
    assert [(f.src, f.dst) for f in fast] != [(f.src, f.dst) for f in plain]  # the pose changed the choice


def test_no_fork_joins_limbs_that_do_not_match():
    from peopletex.bake.transitions import POSE_JOIN_MAX

    rng = np.random.default_rng(9)
    base = rng.random((20, 16)).astype(np.float32)
    sil = np.concatenate([base] * 6)  # every occurrence has the same silhouettes
    n = len(sil)
    j, v = _joints(n, rng, spread=0.01)
    j[45:65, 3] += 2 * POSE_JOIN_MAX * 9  # the second occurrence raises a wrist: same box, other limbs
    motif = FoundMotif(0, 20, 0, [(5, 25), (45, 65), (90, 110)])
    valid = np.ones(n, bool)
    forks = find_forks(sil, valid, [motif], ends=[n], exit_window=3, joints=(j, v))
    pairs = {(f.src // 40, f.dst // 40) for f in forks if f.kind is TransitionKind.FORK}
    assert (0, 2) in pairs and (2, 0) in pairs
    assert not {(0, 1), (1, 0), (1, 2), (2, 1)} & pairs
    blind = find_forks(sil, valid, [motif], ends=[n], exit_window=3)
    assert {(0, 1), (1, 0)} <= {(f.src // 40, f.dst // 40) for f in blind if f.kind is TransitionKind.FORK}


def test_bone_lines_follow_the_bones_seen_in_both_frames():
    from peopletex.bake.pose import BONES, L_ELBOW, L_WRIST
    from peopletex.bake.transitions import bone_lines

    rng = np.random.default_rng(3)
    lm = rng.uniform(0, 100, (3, 33, 3)).astype(np.float32)
    lm[..., 2] = 0.9
    lm[1, L_WRIST, 2] = 0.2  # the left wrist is hidden in frame 1
    lm[2] = np.nan  # no pose in frame 2
    lines = bone_lines(lm, 0, 1)
    kept = [b for b in BONES if L_WRIST not in b]
    assert lines.shape == (len(kept), 8) and lines.dtype == np.float32
    for row, (i, k) in zip(lines, kept):
        np.testing.assert_array_equal(row, [*lm[0, i, :2], *lm[0, k, :2], *lm[1, i, :2], *lm[1, k, :2]])
    assert (L_ELBOW, L_WRIST) not in kept
    assert bone_lines(lm, 0, 2).shape == (0, 8)


def test_bones_too_short_to_have_a_direction_are_not_lines():
    from peopletex.bake.pose import L_HIP, L_SHOULDER, R_HIP, R_SHOULDER
    from peopletex.bake.transitions import bone_lines

    lm = np.zeros((2, 33, 3), np.float32)
    lm[..., 2] = 1.0
    for f in range(2):
        lm[f, :, 0] = np.arange(33) * 7.0  # every bone long and distinct
        lm[f, :, 1] = np.arange(33) * 3.0
        lm[f, [L_HIP, R_HIP], 1] = 200.0
        lm[f, [L_SHOULDER, R_SHOULDER], 1] = 100.0
        lm[f, [L_SHOULDER, R_SHOULDER], 0] = (50.0, 110.0)
        lm[f, [L_HIP, R_HIP], 0] = (60.0, 100.0)
    lm[1, R_SHOULDER, :2] = lm[1, L_SHOULDER, :2] + 3.0  # seen side on: the shoulders coincide
    lines = bone_lines(lm, 0, 1)
    shoulder = [*lm[0, L_SHOULDER, :2], *lm[0, R_SHOULDER, :2]]
    assert not any(np.allclose(row[:4], shoulder) for row in lines)
    assert len(bone_lines(lm, 0, 0)) > len(lines)


def test_mirrored_joins_find_the_mirror_image_and_equal_the_reference():
    from peopletex.bake.silhouette import GRID
    from peopletex.bake.transitions import mirror_silhouettes

    rng = np.random.default_rng(11)
    d = GRID[0] * GRID[1]
    sil = rng.random((120, d)).astype(np.float32)
    sil[55:85] = mirror_silhouettes(sil[22:52])  # the second walk starts as the mirror image of the first's end
    valid = np.ones(len(sil), bool)
    motifs = [FoundMotif(0, 30, 0, [(0, 30)]), FoundMotif(1, 30, 60, [(60, 90)])]
    plain = find_forks(sil, valid, motifs, ends=[120], exit_window=5)
    fast = find_forks(sil, valid, motifs, ends=[120], exit_window=5, mirror=True)
    ref = find_forks_reference(sil, valid, motifs, ends=[120], exit_window=5, mirror=True)
    assert [f._replace(cost=0.0) for f in fast] == [f._replace(cost=0.0) for f in ref]
    np.testing.assert_allclose([f.cost for f in fast], [f.cost for f in ref], rtol=1e-5, atol=1e-6)
    assert not [f for f in plain if f.kind is TransitionKind.MIRROR]
    mirrors = [f for f in fast if f.kind is TransitionKind.MIRROR]
    # leaving the first walk's end into the start of its mirror image costs nothing
    best = min((f for f in mirrors if 20 <= f.src < 30 and 55 <= f.dst < 62), key=lambda f: f.cost)
    assert best.cost == pytest.approx(0.0, abs=1e-6) and best.dst == best.src + 33 + 1
    np.testing.assert_array_equal(mirror_silhouettes(mirror_silhouettes(sil)), sil)


def test_mirrored_join_lines_pair_each_edge_with_its_mirror_image():
    n = 20
    feats = {"bbox_x": np.full(n, 10.0), "bbox_y": np.full(n, 20.0),
             "bbox_w": np.full(n, 40.0), "bbox_h": np.full(n, 100.0)}
    feats["bbox_x"][10:] = 100.0  # frame b's box: 100..140, feet at 110 (left of its middle)
    lines = mirror_morph_lines(feats, 3, 15, 1.0, feet_x=110.0)
    by_a = {tuple(row[:4]): row[4:] for row in lines.tolist()}
    # mirrored about 110, b's box 100..140 becomes 80..120: a's left (x 10) pairs with x 80, a's right with 120
    assert by_a[(10.0, 20.0, 10.0, 120.0)] == [80.0, 20.0, 80.0, 120.0]
    assert by_a[(50.0, 20.0, 50.0, 120.0)] == [120.0, 20.0, 120.0, 120.0]
    assert by_a[(10.0, 20.0, 50.0, 20.0)] == [80.0, 20.0, 120.0, 20.0]  # the top, still left to right
    assert len(lines) == 4


def test_the_shade_looked_up_is_the_shade_worked_per_pixel():
    """Every (grey, alpha) pair of levels, and a crop with a fourth channel written into a view:
    the same float32 values, bit for bit, as the arithmetic per pixel."""
    from peopletex.bake.silhouette import _shade

    g = np.repeat(np.arange(256, dtype=np.uint8), 256).reshape(256, 256)
    colour, alpha = np.dstack([g, g, g]), np.tile(np.arange(256, dtype=np.uint8), (256, 1))
    out = np.zeros((256, 256), np.float32)
    _shade(colour, alpha, out)
    assert np.array_equal(out, shade_reference(colour, alpha))
    rng = np.random.default_rng(2)
    bgra = rng.integers(0, 256, (40, 30, 4), np.uint8)
    alpha = rng.integers(0, 256, (40, 30), np.uint8)
    band = np.full((40, 40), -1.0, np.float32)
    _shade(bgra[:, :, :], alpha, band[:, 5:35])
    assert np.array_equal(band[:, 5:35], shade_reference(bgra, alpha))
    assert (band[:, :5] == -1).all() and (band[:, 35:] == -1).all()


def test_the_lines_of_all_forks_at_once_are_each_forks_lines():
    from peopletex.bake.transitions import fork_lines

    rng = np.random.default_rng(5)
    n = 120
    feats = {"bbox_x": rng.uniform(0, 300, n).round(), "bbox_y": rng.uniform(0, 200, n).round(),
             "bbox_w": rng.uniform(20, 80, n).round(), "bbox_h": rng.uniform(60, 200, n).round()}
    for k in feats:  # edges that hold still over stretches, odd fractions, frames without a person
        feats[k][30:70] = feats[k][30]
        feats[k][80:110] = feats[k][80] + 0.1 * np.arange(30)
    feats["bbox_x"][50:53] = np.nan
    fixed = fixed_edge_table(edge_positions(feats), 2.0)
    assert fixed.any(axis=0).all() and not fixed.all()
    feet = feats["bbox_x"] + rng.uniform(0, 1, n) * feats["bbox_w"] + 1 / 3
    forks = [Join(int(a), int(b), 0.1, -1, TransitionKind(kind)) for a, b, kind in
             zip(rng.integers(0, n, 400), rng.integers(0, n, 400), rng.choice(["fork", "exit", "mirror"], 400))]
    got = fork_lines(feats, forks, fixed, feet)
    assert len(got) == len(forks)
    for fk, lines in zip(forks, got):
        want = (mirror_morph_lines(feats, fk.src, fk.dst, 2.0, float(feet[fk.dst]), fixed)
                if fk.kind is TransitionKind.MIRROR else morph_lines(feats, fk.src, fk.dst, 2.0, fixed))
        assert lines.dtype == want.dtype and lines.shape == want.shape and lines.tobytes() == want.tobytes()
    assert sum(len(v) for v in got) > 100  # not vacuous: many lines, of mirrored joins too
    assert sum(len(v) for fk, v in zip(forks, got) if fk.kind is TransitionKind.MIRROR) > 30
    assert fork_lines(feats, [], fixed, feet) == []


def test_the_footages_first_and_last_frames_are_joined_so_that_playback_keeps_them():
    """A take that opens and closes standing, away from every occurrence: the last frames join the
    first, so the frames before the first occurrence and after the last exit stay playable. The
    join lands ``MORPH_FRAMES`` frames in, so that its morph's frame b runs through the first
    frames instead of being held at the first it could land on."""
    from peopletex.bake.join_flow import MORPH_FRAMES

    rng = np.random.default_rng(11)
    stand = rng.random(16).astype(np.float32)
    move = rng.random((20, 16)).astype(np.float32)
    n = 120
    sil = rng.random((n, 16)).astype(np.float32)
    sil[:16] = stand + 0.01 * rng.random((16, 16)).astype(np.float32)
    sil[104:] = stand + 0.01 * rng.random((16, 16)).astype(np.float32)
    sil[40:60] = sil[70:90] = move
    valid = np.ones(n, bool)
    motif = FoundMotif(0, 20, 0, [(40, 60), (70, 90)])
    forks = find_forks(sil, valid, [motif], ends=[n], exit_window=3)
    assert (n - 2, MORPH_FRAMES, TransitionKind.EXIT) in {(f.src, f.dst, f.kind) for f in forks}
    assert not any(0 < f.dst < MORPH_FRAMES for f in forks)
    ref = find_forks_reference(sil, valid, [motif], ends=[n], exit_window=3)
    assert [f._replace(cost=0.0) for f in forks] == [f._replace(cost=0.0) for f in ref]
    graph = prune(valid, [(f.src, f.dst) for f in forks], {"move": motif.occurrences})
    assert graph.segments == [(0, n - 1)] and not graph.unreachable


def test_no_join_lands_within_a_morph_of_its_stretchs_first_frame():
    """An occurrence that starts a frame after a gap without a person: the range joined into is
    moved to start ``MORPH_LEAD`` frames into the stretch, so that every join into it lands at
    least ``MORPH_FRAMES`` frames in (its morph's frame b runs from the stretch's first frame)."""
    from peopletex.bake.join_flow import MORPH_FRAMES

    rng = np.random.default_rng(8)
    n = 120
    sil = rng.random((n, 16)).astype(np.float32)
    sil[61:81] = 0.99 * sil[10:30] + 0.01 * rng.random((20, 16)).astype(np.float32)
    valid = np.ones(n, bool)
    valid[60] = False  # the second stretch starts at 61, its occurrence at 62
    motifs = [FoundMotif(0, 18, 0, [(12, 30), (62, 80)])]
    forks = find_forks(sil, valid, motifs, ends=[60, n], exit_window=6)
    into = [f for f in forks if 61 <= f.dst < 70]
    assert into and all(f.dst >= 61 + MORPH_FRAMES for f in into)
    ref = find_forks_reference(sil, valid, motifs, ends=[60, n], exit_window=6)
    assert [f._replace(cost=0.0) for f in forks] == [f._replace(cost=0.0) for f in ref]


def test_a_join_is_chosen_where_the_frames_its_morph_blends_are_alike_too():
    """Two pairs of one block match as well as each other; before one of them the footage's frames
    differ, before the other they repeat: the join is made where the morph's earlier steps
    (``MORPH_LEAD`` frames back on both sides) blend alike frames, and its cost counts them."""
    from peopletex.bake.transitions import MORPH_LEAD

    rng = np.random.default_rng(5)
    n = 100
    sil = rng.random((n, 16)).astype(np.float32)
    sil[60:80] = sil[10:30]  # the second occurrence repeats the first ...
    sil[60:66] = rng.random((6, 16)).astype(np.float32)  # ... but for its first frames
    sil[60:62] = sil[10:12]  # a pair as alike as any, whose earlier frames differ
    valid = np.ones(n, bool)
    motif = FoundMotif(0, 20, 0, [(10, 30), (60, 80)])
    forks = [f for f in find_forks(sil, valid, [motif], ends=[n], exit_window=3) if f.kind is TransitionKind.FORK]
    ahead = next(f for f in forks if f.src < 30)  # first occurrence -> second
    assert ahead.dst == ahead.src + 51 and ahead.src - MORPH_LEAD >= 16  # its morph's steps all repeat
    assert ahead.cost == pytest.approx(0.0, abs=1e-6)
    ref = find_forks_reference(sil, valid, [motif], ends=[n], exit_window=3)
    assert [f._replace(cost=0.0) for f in find_forks(sil, valid, [motif], ends=[n], exit_window=3)] == \
        [f._replace(cost=0.0) for f in ref]
