"""The join gate (bake/join_gate.py): no join between frames a viewer sees as unlike poses."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from peopletex.bake.join_flow import PlacedFrame
from peopletex.bake.join_gate import frame_overlap, mirror_stances, overlap_matrix, stance_masks, stance_shape
from peopletex.bake.motifs import FoundMotif
from peopletex.bake.silhouette import GRID
from peopletex.bake.transitions import find_forks
from reference_join_gate import frame_overlap_reference, overlap_reference, stance_mask_reference
from reference_transitions import find_forks_reference

HEIGHT = 200.0


def _person(kind: str, size=(400, 300)) -> np.ndarray:
    """A binary person standing on y = 280: upright, bent double, or leaning to image right."""
    w, h = size
    img = np.zeros((h, w), np.uint8)
    if kind == "upright":
        cv2.rectangle(img, (185, 80), (215, 280), 255, -1)  # body
        cv2.circle(img, (200, 65), 15, 255, -1)  # head
    elif kind == "bent":
        cv2.rectangle(img, (185, 200), (215, 280), 255, -1)  # legs
        cv2.rectangle(img, (215, 190), (320, 215), 255, -1)  # torso folded forward
        cv2.circle(img, (330, 215), 15, 255, -1)
    elif kind == "lean":
        cv2.rectangle(img, (185, 180), (215, 280), 255, -1)
        cv2.line(img, (200, 190), (250, 80), 255, 30)
    return img


def _features_and_sil(masks):
    """Box, centroid and the normalized silhouette (the alpha half only) of each mask."""
    feats = {k: [] for k in ("bbox_x", "bbox_y", "bbox_w", "bbox_h", "centroid_x", "centroid_y")}
    sil = []
    for m in masks:
        x, y, w, h = cv2.boundingRect(m)
        ys, xs = np.nonzero(m)
        cx, cy = xs.mean(), ys.mean()
        for k, v in zip(feats, (x, y, w, h, cx, cy)):
            feats[k].append(float(v))
        icx, icy = int(round(cx)), int(round(cy))
        pad = cv2.copyMakeBorder(m, 2 * h, 2 * h, 2 * w, 2 * w, cv2.BORDER_CONSTANT, value=0)
        span = pad[icy - h + 2 * h : icy + h + 2 * h, icx - w + 2 * w : icx + w + 2 * w].astype(np.float32) / 255
        sil.append(cv2.resize(span, GRID, interpolation=cv2.INTER_AREA).reshape(-1))
    feats = {k: np.array(v) for k, v in feats.items()}
    return feats, np.array(sil, np.float32)


def _masks_of(kinds):
    imgs = [_person(k) for k in kinds]
    feats, sil = _features_and_sil(imgs)
    feet_x = feats["bbox_x"] * 0 + 200.0
    feet_y = feats["bbox_y"] * 0 + 280.0
    valid = np.ones(len(imgs), bool)
    return imgs, feats, sil, stance_masks(sil, valid, feats, feet_x, feet_y, HEIGHT), feet_x, feet_y


def test_stance_masks_equal_the_per_cell_reference():
    imgs, feats, sil, masks, fx, fy = _masks_of(["upright", "bent", "lean"])
    mw, mh = stance_shape()
    for i in range(len(imgs)):
        ref = stance_mask_reference(sil[i], feats["bbox_w"][i], feats["bbox_h"][i],
                                    (feats["centroid_x"][i], feats["centroid_y"][i]), (fx[i], fy[i]), HEIGHT)
        got = masks[i].reshape(mh, mw) > 0
        # cv2's bilinear weights are fixed point (1/32): a cell right at the level may fall either way
        assert (got != ref).mean() < 0.01
        assert got.sum() > 20


def test_stance_masks_sit_on_the_feet_at_the_clips_scale():
    imgs, feats, sil, masks, fx, fy = _masks_of(["upright"])
    mw, mh = stance_shape()
    m = masks[0].reshape(mh, mw) > 0
    rows, cols = np.nonzero(m)
    cell = 0.05 * HEIGHT
    # the body spans x 185..215 about the feet at 200 and y 50..280 above the feet at 280 (y 0 at -1.6 heights)
    assert abs((cols.mean() + 0.5) * cell - 1.0 * HEIGHT) < cell
    assert abs((rows.max() + 1) * cell - 1.6 * HEIGHT) <= cell
    assert abs((rows.min()) * cell - (1.6 * HEIGHT - 230)) <= 1.5 * cell


def test_overlaps_tell_alike_from_unlike_poses_and_equal_the_reference():
    imgs, feats, sil, masks, fx, fy = _masks_of(["upright", "upright", "bent", "lean"])
    iou = overlap_matrix(masks, masks)
    mw, mh = stance_shape()
    for i in range(4):
        for j in range(4):
            assert iou[i, j] == pytest.approx(
                overlap_reference(masks[i].reshape(mh, mw) > 0, masks[j].reshape(mh, mw) > 0), abs=1e-6)
    assert iou[0, 1] == pytest.approx(1.0)
    assert iou[0, 2] < 0.4  # upright against bent double
    # the lean to image right against its mirror image: unlike; mirrored back, alike
    m = mirror_stances(masks[3:4])
    assert overlap_matrix(masks[3:4], m)[0, 0] < 0.6
    assert overlap_matrix(masks[3:4], mirror_stances(m))[0, 0] == pytest.approx(1.0)
    assert overlap_matrix(np.zeros((1, mw * mh), np.float32), np.zeros((1, mw * mh), np.float32))[0, 0] == 0.0


def _sequence():
    """Frames 0..59 upright, 60..79 bent double, 80..139 upright; two motifs whose best
    exits would otherwise join upright to bent."""
    kinds = ["upright"] * 60 + ["bent"] * 20 + ["upright"] * 60
    rng = np.random.default_rng(3)
    imgs, feats, sil, masks, fx, fy = _masks_of(kinds)
    sil = np.clip(sil + rng.normal(0, 0.02, sil.shape).astype(np.float32), 0, 1)
    return sil, feats, masks


def test_the_gate_refuses_joins_between_unlike_poses_and_equals_the_reference():
    sil, feats, masks = _sequence()
    valid = np.ones(len(sil), bool)
    motifs = [FoundMotif(0, 20, 10, [(10, 30), (62, 78), (100, 120)]),
              FoundMotif(1, 15, 40, [(40, 55), (85, 100)])]
    kw = dict(ends=[len(sil)], exit_window=5, mirror=True)
    open_ = find_forks(sil, valid, motifs, **kw)
    gated = find_forks(sil, valid, motifs, gate=(masks, 0.6), **kw)
    ref = find_forks_reference(sil, valid, motifs, gate=(masks, 0.6), **kw)
    bent = lambda f: 60 <= f < 80  # noqa: E731
    assert any(bent(f[0]) != bent(f[1]) for f in open_)  # without the gate, upright joins bent
    assert gated and not any(bent(f[0]) != bent(f[1]) for f in gated)
    assert [f[:2] + f[3:] for f in gated] == [f[:2] + f[3:] for f in ref]
    np.testing.assert_allclose([f[2] for f in gated], [f[2] for f in ref], rtol=1e-5, atol=1e-6)


def test_a_join_into_the_footages_first_frames_lands_past_them_and_is_gated_on_its_own_pair():
    """A join into a stretch's first frames lands ``MORPH_FRAMES`` frames in (its morph's frame b
    runs through the first frames); the gate holds its own pair, so the clip's last frames, bent
    double, are not joined into the upright opening, and upright ones are."""
    from peopletex.bake.join_flow import MORPH_FRAMES

    rng = np.random.default_rng(4)
    for tail in ("upright", "bent"):
        kinds = ["upright"] * 40 + ["bent"] * 20 + ["upright"] * 30 + [tail] * 10
        imgs, feats, sil, masks, fx, fy = _masks_of(kinds)
        sil = np.clip(sil + rng.normal(0, 0.02, sil.shape).astype(np.float32), 0, 1)
        valid = np.ones(len(sil), bool)
        motifs = [FoundMotif(0, 20, 10, [(43, 63), (75, 95)])]
        kw = dict(ends=[len(sil)], exit_window=5, mirror=True)
        gated = find_forks(sil, valid, motifs, gate=(masks, 0.6), **kw)
        into_first = [f for f in gated if f.dst < 10]
        assert all(f.dst == MORPH_FRAMES for f in into_first)
        from_tail = [f for f in into_first if f.src >= 90]
        assert bool(from_tail) == (tail == "upright"), (tail, into_first)
        ref = find_forks_reference(sil, valid, motifs, gate=(masks, 0.6), **kw)
        assert [f[:2] + f[3:] for f in gated] == [f[:2] + f[3:] for f in ref]


def test_a_join_into_the_footages_first_frames_holds_every_step_of_its_morph_to_the_gate():
    """A join into a stretch's first frames has no choice of frame b, and its morph blends
    ``(src - d, dst - 1 - d)`` down to the stretch's first frame: its source is refused where a
    frame of the morph's earlier steps is unlike (here: bent double just before the occurrence's
    end), and taken where all are alike."""
    from peopletex.bake.join_flow import MORPH_FRAMES
    from peopletex.bake.transitions import MORPH_LEAD

    kinds = ["upright"] * 40 + ["bent"] * 20 + ["upright"] * 40
    rng = np.random.default_rng(4)
    imgs, feats, sil, masks, fx, fy = _masks_of(kinds)
    sil = np.clip(sil + rng.normal(0, 0.02, sil.shape).astype(np.float32), 0, 1)
    valid = np.ones(len(sil), bool)
    motifs = [FoundMotif(0, 20, 10, [(43, 63), (75, 95)])]
    kw = dict(ends=[len(sil)], exit_window=5, mirror=True)
    gated = find_forks(sil, valid, motifs, gate=(masks, 0.6), **kw)
    into_first = [f for f in gated if f.dst == MORPH_FRAMES]
    assert into_first  # from the clip's last frames, all upright
    bent = lambda f: 40 <= f < 60  # noqa: E731
    assert not any(bent(f.src - d) for f in into_first for d in range(MORPH_LEAD + 1))
    # the occurrence's end (63) has upright pairs at 60 and 61 whose earlier steps are bent
    assert not any(59 <= f.src <= 62 for f in into_first)
    ref = find_forks_reference(sil, valid, motifs, gate=(masks, 0.6), **kw)
    assert [f[:2] + f[3:] for f in gated] == [f[:2] + f[3:] for f in ref]


def _placed(rng, h, w) -> PlacedFrame:
    rgba = np.zeros((h, w, 4), np.uint8)
    rgba[..., 3] = rng.integers(0, 256, (h, w))
    return PlacedFrame(rgba, int(rng.integers(-20, 20)), int(rng.integers(-20, 20)),
                       float(rng.uniform(-10, 30)), float(rng.uniform(-10, 30)))


def test_the_full_resolution_overlap_equals_the_per_pixel_reference():
    rng = np.random.default_rng(3)
    for trial in range(60):
        fa = _placed(rng, int(rng.integers(1, 14)), int(rng.integers(1, 14)))
        fb = _placed(rng, int(rng.integers(1, 14)), int(rng.integers(1, 14)))
        if trial % 7 == 0:  # feet that sit on a half pixel
            fa = fa._replace(feet_x=fa.x + 3.5, feet_y=fa.y + 0.5)
        for mirror in (False, True):
            assert frame_overlap(fa, fb, mirror) == pytest.approx(frame_overlap_reference(fa, fb, mirror), abs=1e-12)
    empty = PlacedFrame(np.zeros((4, 4, 4), np.uint8), 0, 0, 2.0, 4.0)
    assert frame_overlap(empty, empty, False) == 0.0
    fa = _placed(rng, 6, 6)
    assert frame_overlap(fa, fa._replace(feet_x=float("nan")), False) == 0.0


def test_the_full_resolution_overlap_places_each_person_at_its_feet_and_mirrors_about_them():
    img = _person("lean")
    rgba = np.zeros(img.shape + (4,), np.uint8)
    rgba[..., 3] = img
    here = PlacedFrame(rgba, 0, 0, 200.0, 280.0)
    moved = PlacedFrame(rgba, 37, -12, 237.0, 268.0)  # the same person elsewhere in the frame
    assert frame_overlap(here, moved, False) == 1.0
    # the lean mirrored about the feet leans the other way; the mirror of the mirror is the lean
    flipped = rgba[:, ::-1].copy()
    mirrored = PlacedFrame(flipped, 0, 0, img.shape[1] - 200.0, 280.0)
    assert frame_overlap(here, mirrored, True) == 1.0
    assert frame_overlap(here, here, True) < 0.7
    upright = np.zeros_like(rgba)
    upright[..., 3] = _person("upright")
    bent = np.zeros_like(rgba)
    bent[..., 3] = _person("bent")
    assert frame_overlap(PlacedFrame(upright, 0, 0, 200.0, 280.0), PlacedFrame(bent, 0, 0, 200.0, 280.0), False) < 0.3
