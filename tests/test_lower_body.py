"""The learned matte's closer look at the legs and feet, and its cut of background pockets."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from peopletex.bake import lower_body, pockets
from peopletex.bake.lower_body import LowerBodyPass, blend, floor_pieces, lower_box, ramps, wanted_crop
from peopletex.bake.person_matte import Crop, Model, PersonFinder, PersonMatter
from peopletex.bake.person_scorer import PersonScorer
from peopletex.sample_footage import generate

from reference_lower_body import blend_reference, floor_pieces_reference, pocket_grid_reference

FLOOR, WALL = (205, 210, 212), (235, 235, 235)
SKIN, SHOE = (90, 120, 190), (200, 200, 200)
DARK = (50, 45, 40)


def _legs_scene(trousers=None, floor=FLOOR, wall=WALL, gap_filled=True):
    """A 120 x 90 BGR picture of a person's lower half: a torso block over two legs standing apart,
    the wall above row 70 and the floor below, and the matte's probability a model would give with
    the gap between the legs filled (the pocket) or not."""
    img = np.zeros((120, 90, 3), np.uint8)
    img[:70], img[70:] = wall, floor
    prob = np.zeros((120, 90), np.float32)
    colour = SKIN if trousers is None else trousers
    img[10:40, 25:65] = (40, 40, 170)  # shorts / shirt
    prob[10:40, 25:65] = 1.0
    for x0 in (27, 51):
        img[40:100, x0 : x0 + 12] = colour
        prob[40:100, x0 : x0 + 12] = 1.0
    if gap_filled:
        prob[40:100, 39:51] = 1.0  # the floor and wall between the legs, taken for person
    return img, prob


def test_the_pocket_between_the_legs_is_cut():
    img, prob = _legs_scene()
    out = pockets.cut_pockets(img, prob)
    gap = out[50:95, 42:48]
    legs = np.concatenate([out[50:95, 29:37].ravel(), out[50:95, 53:61].ravel()])
    assert gap.max() < 0.5, "the background between the legs is still person"
    assert legs.min() > 0.9, "the legs were cut"
    assert out[12:38, 27:63].min() > 0.9, "the shorts were cut"


def test_dark_trousers_on_a_dark_floor_are_kept():
    # Black trousers whose lower legs cross a floor as dark as they are: close to the floor's colour,
    # but as close to the trousers above, so not a pocket; the pocket between them still goes.
    dark = (30, 30, 32)
    img, prob = _legs_scene(trousers=dark, floor=(40, 42, 44))
    out = pockets.cut_pockets(img, prob)
    legs = np.concatenate([out[45:98, 29:37].ravel(), out[45:98, 53:61].ravel()])
    assert legs.min() > 0.9, f"dark trousers on a dark floor were cut ({(legs < 0.5).mean():.0%} of them)"


def test_a_shoe_the_colour_of_the_floor_at_the_end_of_a_leg_is_kept():
    img, prob = _legs_scene(gap_filled=False)
    img[95:106, 24:40] = SHOE  # a pale shoe on a pale floor, below the leg
    img[95:106, 50:66] = SHOE
    prob[95:106, 24:40] = prob[95:106, 50:66] = 1.0
    out = pockets.cut_pockets(img, prob)
    assert out[97:104, 27:37].min() > 0.9 and out[97:104, 53:63].min() > 0.9


def test_nothing_is_cut_without_a_pocket_or_a_person():
    img, prob = _legs_scene(gap_filled=False)
    out = pockets.cut_pockets(img, prob)
    assert np.array_equal(out, prob)
    empty = np.zeros_like(prob)
    assert pockets.cut_pockets(img, empty) is empty


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_the_pocket_grid_is_its_reference(seed):
    rng = np.random.default_rng(seed)
    img, prob = _legs_scene()
    img = np.clip(img.astype(int) + rng.integers(-6, 7, img.shape), 0, 255).astype(np.uint8)
    small = cv2.resize(img, (45, 60), interpolation=cv2.INTER_AREA)
    p = cv2.resize(prob, (45, 60), interpolation=cv2.INTER_AREA)
    lab = cv2.cvtColor(small.astype(np.float32) * np.float32(1 / 255), cv2.COLOR_BGR2Lab)
    got = pockets.pocket_grid(lab, p, 45.0)
    want = pocket_grid_reference(lab.astype(np.float64), p, 45.0, pockets.LEVEL, pockets.CLEAR, pockets.RING,
                                 pockets.WINDOW, pockets.NEAR, pockets.RATIO, pockets.GAP, pockets.SUPPORT)
    assert want.any() and np.array_equal(got, want)


@pytest.mark.parametrize("crop,region", [((5, 8, 20), (0, 0)), ((-4, 30, 24), (2, 3)), ((30, -6, 16), (10, 0))])
@pytest.mark.parametrize("agreeing", [True, False])
@pytest.mark.parametrize("ends", [False, True])
def test_the_blend_is_its_reference(crop, region, agreeing, ends):
    rng = np.random.default_rng(7)
    prob = rng.random((40, 44)).astype(np.float32)
    cx, cy, side = crop
    near = rng.random((side, side)).astype(np.float32)
    if agreeing:  # the close look keeps what the whole-body pass found, so it may take away too
        near = np.clip(near + 0.6, 0, 1)
        near[-side // 4 :, -side // 4 :] = 0.0  # and finds nothing at the right end of its bottom rows
    rx, ry = region
    ph, pw = prob.shape
    x0, y0 = max(rx, cx), max(ry, cy)
    x1, y1 = min(rx + pw, cx + side), min(ry + ph, cy + side)
    down, across = ramps(side)
    w = down[y0 - cy : y1 - cy, None] * across[None, x0 - cx : x1 - cx]
    feet = rng.random(side).astype(np.float32)
    got = blend(prob, near[y0 - cy : y1 - cy, x0 - cx : x1 - cx], w, (y0 - ry, x0 - rx), feet[y0 - cy : y1 - cy],
                ends=ends)
    want = blend_reference(prob, near, side, (cx, cy), region, lower_body.RAMP, lower_body.SIDE_RAMP,
                           lower_body.AGREE, feet, ends)
    np.testing.assert_allclose(got, want, atol=1e-5)


def test_the_lower_crop_is_around_the_legs_not_the_arms():
    prob = np.zeros((200, 200), np.float32)
    prob[20:60, 20:180] = 1.0  # arms out at the shoulders
    prob[20:120, 80:120] = 1.0  # body
    prob[120:190, 84:96] = prob[120:190, 104:116] = 1.0  # legs
    x0, top, x1, bottom, height = lower_box(prob)
    assert height == 170 and bottom == 190 and top == 20 + round(lower_body.LOWER_SHARE * 170)
    assert 80 <= x0 <= 84 and 116 <= x1 <= 120  # the legs (and the body above them), not the arms
    crop = wanted_crop((x0, top, x1, bottom, height), (10, 5))
    assert crop.side < 0.6 * 170 and crop.y + crop.side >= 5 + 190 and crop.x <= 10 + 84


def test_the_closer_look_leaves_the_head_and_keeps_a_drawn_figures_legs():
    fp = generate(n_frames=8, size=(320, 240), seed=61, background="textured")
    finder = PersonFinder(Model())
    plain = PersonMatter(Model(), lower=False, pockets=False)
    closer = PersonMatter(Model(), lower=True, lower_schedule=False, pockets=False)
    for i in range(len(fp)):
        found = finder(fp[i])
        a, b = plain(found), closer(found)
    assert a.origin == b.origin
    rows = np.flatnonzero((a.prob > 0.5).any(axis=1))
    top, height = rows[0], rows[-1] - rows[0] + 1
    head = slice(0, top + int(0.25 * height))
    assert np.array_equal(a.prob[head], b.prob[head])
    crop = closer._lower._crop
    assert isinstance(crop, Crop) and crop.side < 0.6 * height
    assert crop.y + crop.side >= b.origin[1] + rows[-1]  # the feet are in the crop
    # the model does not take a drawn figure's legs alone for a person: the close look takes nothing away
    x0, y0 = b.origin
    truth = fp.mask(len(fp) - 1)[y0 : y0 + a.prob.shape[0], x0 : x0 + a.prob.shape[1]] > 127
    legs = slice(top + int(0.6 * height), None)
    assert ((b.prob[legs] > 0.5) & truth[legs]).sum() >= ((a.prob[legs] > 0.5) & truth[legs]).sum()


def test_a_close_look_that_keeps_the_person_takes_away_what_it_is_sure_of():
    prob = np.ones((30, 30), np.float32)
    near = np.ones((30, 30), np.float32)
    near[20:, 12:18] = 0.0  # a pocket between the feet, seen closer
    out = blend(prob, near, np.ones((30, 30), np.float32), (0, 0))
    assert out[20:, 12:18].max() == 0.0 and out[:, :12].min() == 1.0
    lost = np.zeros((30, 30), np.float32)  # the close look found nothing: nothing is taken away
    assert np.array_equal(blend(prob, lost, np.ones((30, 30), np.float32), (0, 0)), prob)
    # a shoe the close look sees dimly (0.6) is added in full at the feet, not at all above them
    dim = np.full((30, 30), 0.6, np.float32)
    feet = np.zeros(30, np.float32)
    feet[24:] = 1.0
    out = blend(np.zeros((30, 30), np.float32), dim, np.ones((30, 30), np.float32), (0, 0), feet)
    np.testing.assert_allclose(out[25:], 0.6, atol=1e-6)
    assert not out[:20].any()


def test_the_close_look_adds_at_the_ends_of_the_feet_not_the_floor_between_them():
    # two feet the whole-body pass found; the close look takes the floor between them, and a toe
    # beyond the right foot, for person: only the toe is added
    prob = np.zeros((30, 40), np.float32)
    prob[20:, 8:14] = prob[20:, 24:30] = 1.0
    near = np.zeros((30, 40), np.float32)
    near[20:, 8:36] = 0.9
    feet = np.zeros(30, np.float32)
    feet[18:] = 1.0
    ones = np.ones((30, 40), np.float32)
    out = blend(prob, near, ones, (0, 0), feet, ends=True)
    assert out[20:, 15:23].max() == 0.0, "the floor between the feet was added"
    np.testing.assert_allclose(out[20:, 31:36], 0.9, atol=1e-6)
    assert blend(prob, near, ones, (0, 0), feet)[20:, 15:23].min() > 0.8  # without the rule it was
    # and it takes away only on the feet's rows, between what stays the person: a swinging leg above
    # them, and the blurred end of a foot, that it does not see stay; the floor between two feet goes
    legs = np.zeros((30, 40), np.float32)
    legs[:, 8:14] = legs[:, 24:30] = 1.0
    legs[27:, 14:24] = 1.0  # the floor between the feet, taken for the person
    legs[27:, 30:36] = 1.0  # the end of the right foot, blurred
    seen = legs.copy()
    seen[5:8, 8:14] = 0.0
    seen[27:, 14:24] = seen[27:, 30:36] = 0.0  # it keeps 80 % of the legs: it may take away
    out = blend(legs, seen, ones, (0, 0), feet, ends=True)
    assert out[5:8, 8:14].min() == 1.0 and out[27:, 30:36].min() == 1.0
    assert out[27:, 14:24].max() == 0.0
    assert blend(legs, seen, ones, (0, 0), feet)[27:, 30:36].max() == 0.0  # without ends it went


def test_the_learned_matte_cuts_pockets_and_looks_closer_by_default():
    scorer = PersonScorer()
    scorer.prepare()
    assert scorer.matter.pockets and isinstance(scorer.matter._lower, LowerBodyPass)
    assert scorer.matter._lower.schedule
    whole = PersonScorer(lower=False)
    whole.prepare()
    assert whole.matter.pockets and whole.matter._lower is None


def test_the_bake_option_closer_legs_reaches_the_learned_matte():
    from peopletex.bake.options import BakeOptions
    from peopletex.bake.segment import make_scorer
    from peopletex.cli import build_parser
    from peopletex.cli.bake import bake_options
    from peopletex.errors import BakeError

    footage = generate(n_frames=2, size=(160, 120), seed=5, background="textured")
    assert BakeOptions().closer_legs is True
    args = build_parser().parse_args(["bake", "clip.mp4", "-o", "a.ptex"])
    assert bake_options(args)["closer_legs"] is True
    for want in (False, True):
        assert make_scorer("person", footage, closer_legs=want).lower is want
    with pytest.raises(BakeError, match="closer_legs must be True or False"):
        BakeOptions(closer_legs="yes").check()


class _Constant:
    """A stand-in for the model: the same probability everywhere, and a count of its calls."""

    side = 64

    def __init__(self, value):
        self.value, self.calls = value, 0

    def __call__(self, bgr):
        self.calls += 1
        return np.full((self.side, self.side), self.value, np.float32)


class _Unlike(_Constant):
    """A stand-in for the model that takes for the person what is far from the floor's and the wall's
    colours."""

    def __init__(self):
        super().__init__(0.0)

    def __call__(self, bgr):
        self.calls += 1
        small = cv2.resize(bgr, (self.side, self.side), interpolation=cv2.INTER_AREA).astype(np.float32)
        far = [np.abs(small - np.float32(c)).max(axis=2) for c in (FLOOR, WALL)]
        return (np.minimum(*far) > 60).astype(np.float32)


def _standing(n, moving=True, seed=0, shoes=False):
    """``n`` frames (120 x 90) of the legs scene, with fresh noise in each where ``moving``, and the
    whole-body probability (legs apart, the gap between them not filled); with ``shoes``, dark
    shoes under the legs that the whole-body probability dropped."""
    img, prob = _legs_scene(gap_filled=False)
    if shoes:
        for x0 in (25, 49):
            img[100:106, x0 : x0 + 16] = DARK
    rng = np.random.default_rng(seed)
    frames = [np.clip(img + rng.normal(0, 12, img.shape), 0, 255).astype(np.uint8) if moving else img.copy()
              for _ in range(n)]
    return frames, prob


def test_a_still_crop_reuses_the_last_look_and_gives_what_a_new_one_would():
    fp = generate(n_frames=1, size=(320, 240), seed=62, background="textured")
    finder = PersonFinder(Model())
    found = finder(fp[0])
    every = PersonMatter(Model(), lower_schedule=False, pockets=False, steady=False)
    scheduled = PersonMatter(Model(), pockets=False, steady=False)
    for _ in range(5):  # the same frame five times: the crop and its pixels are still
        a, b = every(found), scheduled(found)
        np.testing.assert_array_equal(a.prob, b.prob)
    assert every._lower.looks == 5 and scheduled._lower.looks == 1


def test_looks_that_change_nothing_wait_longer_and_looks_that_change_much_run_every_frame():
    frames, prob = _standing(21)
    idle = LowerBodyPass(_Constant(0.0), refine="none")  # finds nothing: takes nothing away, adds nothing
    for f in frames:
        np.testing.assert_array_equal(idle(f, prob, (0, 0)), prob)
    # looks at frames 0, 2 (after a wait of 1), 5 (2), 10 (4), 15 and 20 (the wait at most MAX_WAIT)
    assert lower_body.MAX_WAIT == 4 and idle.looks == 6 and idle.frames == 21
    frames, prob = _standing(21, shoes=True)
    busy = LowerBodyPass(_Unlike(), refine="none")  # adds the two shoes every time
    outs = [busy(f, prob, (0, 0)) for f in frames]
    assert busy.looks == 21 and all(((o > 0.5) & (prob <= 0.5)).any() for o in outs)
    every = LowerBodyPass(_Constant(0.0), refine="none", schedule=False)
    for f in frames:
        every(f, prob, (0, 0))
    assert every.looks == 21


def test_a_look_is_redone_when_the_crop_moves_or_its_pixels_change():
    frames, prob = _standing(3, moving=False, shoes=True)
    model = _Unlike()
    lp = LowerBodyPass(model, refine="none")
    lp(frames[0], prob, (0, 0))
    lp(frames[1], prob, (0, 0))
    assert model.calls == 1  # still: reused
    changed = frames[2].copy()
    changed[90:110, 20:70] += 20  # the feet's rows change
    lp(changed, prob, (0, 0))
    assert model.calls == 2
    moved = np.zeros_like(prob)
    moved[:, 20:] = prob[:, :-20]  # the person steps aside: another crop
    lp(changed, moved, (0, 0))
    assert model.calls == 3


@pytest.mark.parametrize("clip,shape", [("lateral_raise.mp4", (720, 1280)), ("walk_wall.mp4", (720, 1280)),
                                        ("kth_boxing.avi", (120, 160))])
def test_the_hand_drawn_feet_cover_legs_below_their_top_row(clip, shape):
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location(
        "feet_masks", Path(__file__).resolve().parent / "data" / "feet" / "masks.py")
    feet = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(feet)
    drawn = feet.masks(clip, shape)
    assert len(drawn) >= 12
    for i, (top, mask) in drawn.items():
        rows = np.flatnonzero(mask.any(axis=1))
        assert 0 < top < shape[0] and mask.any(), i
        assert rows[0] <= top + 2 and rows[-1] > top + 0.3 * (shape[0] - top), i  # from the top row down
        for poly in feet.load(clip)[i]["polygons"]:
            p = np.asarray(poly)
            assert (p >= 0).all() and (p[:, 0] <= shape[1]).all() and (p[:, 1] <= shape[0]).all(), i


def test_the_bridging_closing_does_not_stretch_feet_to_the_frame_edge():
    from peopletex.bake.matte import SegmentSettings, clean_mask

    score = np.zeros((100, 80), np.float32)
    score[5:55, 25:55] = 1.0  # the body
    score[59:97, 28:36] = score[59:97, 44:52] = 1.0  # legs split from it by a band the colour of the wall
    mask = clean_mask(score, SegmentSettings(open_px=0, close_px=0)).full("mask")
    assert mask[55:59, 30:34].all()  # the band is bridged
    assert mask[95, 30:34].all() and not mask[98:, :].any()  # the feet end where they end


def test_the_close_look_adds_the_shoes_and_not_a_stretch_of_floor_under_them(monkeypatch):
    frames, prob = _standing(1, shoes=True)
    found = LowerBodyPass(_Unlike(), refine="none")(frames[0], prob, (0, 0))
    added = (found > 0.5) & (prob <= 0.5)
    assert added[100:106, 27:39].all() and added[100:106, 51:63].all()  # the shoes
    assert not added[:100].any() and not added[106:].any() and not added[100:106, 41:47].any()
    # a model that takes the whole crop for the person: the floor under and between the feet
    # (a piece wider and deeper than a shoe) is not added
    floor = LowerBodyPass(_Constant(1.0), refine="none")
    out = floor(frames[0], prob, (0, 0))
    assert not ((out > 0.5) & (prob <= 0.5)).any()
    assert floor._wait == 1  # the look did nothing: the next waits
    monkeypatch.setattr(lower_body, "floor_pieces", lambda *a: None)
    without = LowerBodyPass(_Constant(1.0), refine="none")(frames[0], prob, (0, 0))
    assert ((without > 0.5) & (prob <= 0.5))[100:106, 40:48].all()  # without the rule it was


def test_floor_pieces_undo_floor_coloured_and_oversized_pieces_and_keep_a_shoe():
    img = np.full((60, 80, 3), FLOOR, np.uint8)
    before = np.zeros((60, 80), np.float32)
    before[0:40, 10:16] = before[0:40, 40:46] = before[0:40, 64:70] = 1.0  # three legs, 40 high
    after = before.copy()
    after[40:44, 8:20] = 0.9  # a dark shoe under the first leg
    img[40:44, 8:20] = DARK
    after[40:44, 38:50] = 0.9  # a piece of the floor's colour under the second
    after[40:52, 62:72] = 0.9  # a dark piece deeper than a shoe (SHOE_DEPTH of the height)
    img[40:52, 62:72] = DARK
    after[44:46, 38:50] = 0.3  # the soft rise below the floor piece
    undo = floor_pieces(before, after, img, 40.0)
    assert not undo[:, :30].any()  # the shoe stays
    assert undo[40:46, 38:50].all() and undo[40:52, 62:72].all()
    assert not (undo & (after <= before)).any()
    assert floor_pieces(before, before, img, 40.0) is None  # nothing added: nothing undone


@pytest.mark.parametrize("seed", [0, 4, 5, 8])  # each has pieces kept and pieces undone
def test_floor_pieces_is_its_reference(seed):
    rng = np.random.default_rng(seed)
    h, w, height = 36, 48, 30.0
    img = np.clip(np.array(FLOOR, np.float32) + rng.normal(0, 3, (h, w, 3)), 0, 255)
    before = np.zeros((h, w), np.float32)
    before[:24, 6:12] = before[:24, 30:36] = 1.0
    after = before.copy()
    for _ in range(4):  # pieces of random sizes, some the floor's colour, some of their own
        y, x = int(rng.integers(22, h - 3)), int(rng.integers(0, w - 3))
        ph, pw = int(rng.integers(2, 6)), int(rng.integers(2, 10))
        after[y : y + ph, x : x + pw] = np.maximum(after[y : y + ph, x : x + pw], rng.uniform(0.55, 1.0))
        if rng.random() < 0.5:
            img[y : y + ph, x : x + pw] = rng.uniform(0, 255, 3)
    after = np.maximum(after, cv2.GaussianBlur(after, (3, 3), 0) * np.float32(0.9))
    img = img.astype(np.uint8)
    got = floor_pieces(before, after, img, height)
    added = (after > 0.5) & (before <= 0.5)
    assert got is not None and 0 < np.count_nonzero(got & added) < np.count_nonzero(added)
    want = floor_pieces_reference(before, after, img, height, lower_body.SHOE_DEPTH, lower_body.SHOE_WIDTH,
                                  lower_body.FLOOR_NEAR, lower_body.FLOOR_SHARE, lower_body.FLOOR_RING,
                                  lower_body.CLEAR)
    assert (got is None) == (want is None)
    if got is not None:
        np.testing.assert_array_equal(got, want)
