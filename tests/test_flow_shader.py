"""Morphs drawn with the asset's baked flows (shaders/batch.frag, FLOWS) held to the numpy reference
(tests/reference_flow_morph.py), and the rule: a pair with a flow is drawn with it, others with
their lines."""

from __future__ import annotations

import os

import numpy as np
import pytest
from reference_flow_morph import flow_morph_anchored
from test_renderer_support import person, solid

import peopletex
from peopletex.asset_format import AssetWriter
import reference_morph as mr
from peopletex.runtime.renderer import DrawItem, Renderer, detail_level
from peopletex.runtime.views import FrameView, MorphView

SIZE = (64, 64)
GRID = (6, 7)  # GH, GW


def smooth_grid(rng, shape, amp):
    """A smooth displacement field (GH, GW, 2): an affine part and a slow wave, ``amp`` px or so."""
    gh, gw = shape
    yy, xx = np.mgrid[0:gh, 0:gw] / max(gh, gw)
    out = np.empty((gh, gw, 2))
    for d in range(2):
        a, b, c, ph = rng.uniform(-1, 1, 4)
        out[..., d] = amp * (a + b * xx + c * yy + 0.5 * np.sin(5 * xx + 3 * yy + 6 * ph))
    return out.astype(np.float16)


def write_flow_asset(directory, frames, flows):
    """An asset of ``frames`` ((rgba, x, y, feet_x, feet_y)) with ``flows``: (a, b, mirror_b) -> (box, grids)."""
    path = os.path.join(directory, f"flows_{len(os.listdir(directory))}.ptex")
    n = len(frames)
    placement = np.zeros((n, 4), np.int32)
    anchors = np.zeros((n, 4), np.float32)
    with AssetWriter(path, encoding="png") as w:
        for i, (rgba, x, y, fx, fy) in enumerate(frames):
            w.add_frame(rgba)
            h_, w_ = rgba.shape[:2]
            placement[i] = (x, y, w_, h_)
            anchors[i] = (x + w_ / 2, y + h_ / 2, fx, fy)
        header = {"fps": 30.0, "source_size": [64, 64], "source_start": 0, "placement": placement,
                  "anchors": anchors, "transitions": []}
        if flows:
            header["morph_flows"] = {
                "pairs": np.array([k for k in flows], np.int32),
                "boxes": np.array([v[0] for v in flows.values()], np.float32),
                "grids": np.stack([v[1] for v in flows.values()]).astype(np.float16),
            }
        w.finish(header)
    return peopletex.load(path)


@pytest.fixture
def asset(tmp_path):
    rng = np.random.default_rng(4)
    frames = [
        (person(40, 26, 1), 10, 20, 23.0, 60.0),
        (person(44, 30, 2), 30, 12, 45.5, 56.0),
        (solid(12, 10, (200, 40, 90, 255)), 5, 5, 10.0, 17.0),
    ]
    flows = {
        (0, 1, 0): ((-20.0, -46.0, 18.0, 2.0), np.stack([smooth_grid(rng, GRID, 4.0), smooth_grid(rng, GRID, 4.0)])),
        (0, 1, 1): ((-18.0, -48.0, 20.0, 3.0), np.stack([smooth_grid(rng, GRID, 3.0), smooth_grid(rng, GRID, 5.0)])),
        (2, 0, 0): ((-12.0, -40.0, 14.0, 1.0), np.stack([smooth_grid(rng, GRID, 6.0), smooth_grid(rng, GRID, 2.0)])),
    }
    a = write_flow_asset(tmp_path, frames, flows)
    yield a
    a.close()


def crop(asset, i, level=0):
    return mr.premultiplied(np.asarray(asset.frame(i, level)))


def reference(asset, view, pos, scale=1.0, flip=False):
    """The flow morph of ``view`` drawn at ``scale`` (its pair must have a flow)."""
    level = detail_level(scale)
    flows = asset.morph_flows
    i = flows.find(view.frame_a, view.frame_b, view.mirror_b)
    assert i >= 0
    pa, pb = asset.placement(view.frame_a), asset.placement(view.frame_b)
    gx, gy = mr.sprite_grid(SIZE, pos, scale, flip != view.mirrored)
    out = flow_morph_anchored(crop(asset, view.frame_a, level), (pa.x, pa.y), (pa.feet_x, pa.feet_y),
                              crop(asset, view.frame_b, level), (pb.x, pb.y), (pb.feet_x, pb.feet_y),
                              flows.boxes[i], flows.grids[i], view.t, gx, gy, mirror_b=view.mirror_b,
                              texel=2 ** level)
    return mr.to_uint8(out)


def lines_reference(asset, view, pos, scale=1.0, flip=False):
    level = detail_level(scale)
    pa, pb = asset.placement(view.frame_a), asset.placement(view.frame_b)
    gx, gy = mr.sprite_grid(SIZE, pos, scale, flip != view.mirrored)
    return mr.to_uint8(mr.morph_anchored(crop(asset, view.frame_a, level), (pa.x, pa.y), (pa.feet_x, pa.feet_y),
                                         crop(asset, view.frame_b, level), (pb.x, pb.y), (pb.feet_x, pb.feet_y),
                                         view.lines, view.t, gx, gy, mirror_b=view.mirror_b, texel=2 ** level))


def edge_mask(ref_u8, radius=2):
    """Pixels within ~1.5 px of an alpha edge (alpha changing by more than 96/255) or the border."""
    a = ref_u8[..., 3].astype(np.int16)
    h, w = a.shape
    pad = np.pad(a, radius, mode="edge")
    lo, hi = np.full_like(a, 255), np.zeros_like(a)
    for dy in range(-radius, radius + 1):
        for dx in range(-radius, radius + 1):
            if dx * dx + dy * dy <= 1.5 * 1.5 + 1e-9:
                win = pad[radius + dy: radius + dy + h, radius + dx: radius + dx + w]
                lo, hi = np.minimum(lo, win), np.maximum(hi, win)
    mask = (hi - lo) > 96
    mask[:2, :] = mask[-2:, :] = True
    mask[:, :2] = mask[:, -2:] = True
    return mask


LINES = np.array([[10, 60, 36, 60, 30, 56, 60, 56], [14, 24, 30, 54, 34, 16, 54, 50]], np.float32)

CASES = [
    # (frame a, frame b, t, mirror_b, mirrored, position, scale, flip)
    (0, 1, 0.5, False, False, (32, 60), 1.0, False),
    (0, 1, 0.2, False, False, (31.3, 59.6), 1.0, True),
    (0, 1, 0.8, False, True, (32, 61), 1.3, False),
    (0, 1, 0.35, True, False, (32, 60), 1.0, False),  # a mirrored join's own flow
    (0, 1, 0.6, True, True, (31.6, 60.3), 1.1, False),
    (2, 0, 0.45, False, False, (30, 62), 1.2, False),
    (0, 1, 0.5, False, False, (32, 60), 0.4, False),  # frames at detail level 1
    (0, 1, 0.3, True, False, (30.4, 61), 0.38, True),
]


@pytest.mark.parametrize("case", CASES, ids=[f"{c[0]}{c[1]}-t{c[2]}-m{int(c[3])}{int(c[4])}-s{c[6]}" for c in CASES])
def test_a_flow_morph_matches_the_numpy_reference(gl, asset, case):
    fa, fb, t, mirror_b, mirrored, pos, scale, flip = case
    view = MorphView(fa, fb, t, LINES, mirrored=mirrored, mirror_b=mirror_b)
    with Renderer(gl, SIZE) as r:
        stats = r.draw([(asset, view, pos[0], pos[1], scale, flip)])
        got = r.read_rgba(premultiplied=True)
    assert stats.draw_calls == 1 and stats.sprites == 1
    ref = reference(asset, view, pos, scale, flip)
    keep = ~edge_mask(ref)
    visible = ref[..., 3] > 0
    share = 0.5 if scale >= 0.8 else 0.35
    assert (keep & visible).sum() > share * visible.sum() > 50, "the comparison must cover most of the sprite"
    err = np.abs(got.astype(np.int16) - ref.astype(np.int16))
    assert err[keep].max() <= 2, f"max abs error {err[keep].max()}/255 away from edges"
    assert err.max() <= 16  # everywhere, so the quad left nothing out
    # and it is not what the lines draw
    assert np.abs(got.astype(np.int16) - lines_reference(asset, view, pos, scale, flip)).max() > 16


def test_use_flows_false_draws_every_morph_with_its_lines(gl, asset):
    view = MorphView(0, 1, 0.5, LINES)
    with Renderer(gl, SIZE, use_flows=False) as r:
        r.draw([(asset, view, 32, 60)])
        got = r.read_rgba(premultiplied=True)
    ref = lines_reference(asset, view, (32, 60))
    assert np.abs(got.astype(np.int16) - ref)[~edge_mask(ref)].max() <= 2


def test_a_pair_without_a_flow_is_drawn_with_its_lines(gl, asset):
    view = MorphView(1, 0, 0.4, LINES[:, [4, 5, 6, 7, 0, 1, 2, 3]])  # (1, 0) has no flow; (0, 1) has
    with Renderer(gl, SIZE) as r:
        r.draw([(asset, view, 32, 60)])
        got = r.read_rgba(premultiplied=True)
    ref = lines_reference(asset, view, (32, 60))
    keep = ~edge_mask(ref)
    assert np.abs(got.astype(np.int16) - ref)[keep].max() <= 2


def test_flow_morphs_among_frames_and_line_morphs_keep_the_order(gl, asset):
    rng = np.random.default_rng(9)
    items = []
    for k in range(24):
        x, y = float(rng.uniform(10, 54)), float(rng.uniform(40, 64))
        scale, flip = float(rng.choice([0.7, 1.0])), bool(rng.integers(0, 2))
        kind = k % 4
        if kind == 0:
            view = MorphView(0, 1, float(rng.uniform(0.1, 0.9)), LINES, mirror_b=bool(rng.integers(0, 2)))
        elif kind == 1:
            view = MorphView(1, 2, float(rng.uniform(0.1, 0.9)), LINES)  # no flow: lines
        else:
            view = FrameView(int(rng.integers(0, 3)), mirrored=bool(rng.integers(0, 2)))
        items.append(DrawItem(asset, view, x, y, scale, flip))
    with Renderer(gl, SIZE) as r:
        stats = r.draw(items, background=(0.2, 0.25, 0.3, 1.0))
        assert stats.draw_calls <= 2
        together = r.read_rgba(premultiplied=True)
        r.draw([], background=(0.2, 0.25, 0.3, 1.0))
        for it in items:
            r.draw([it], background=None)
        np.testing.assert_array_equal(together, r.read_rgba(premultiplied=True))


def test_the_flow_quad_holds_every_point_the_warp_can_land_on():
    # flow_support against the warp itself: no point outside the quad samples inside either crop.
    from reference_flow_morph import flow_at

    from peopletex.runtime.morph_flows_gpu import flow_support

    rng = np.random.default_rng(3)
    for _ in range(20):
        box = (-30.0, -60.0, 30.0, 5.0)
        grids = np.stack([smooth_grid(rng, GRID, 8.0), smooth_grid(rng, GRID, 8.0)]).astype(np.float64)
        reach = np.hypot(grids[..., 0], grids[..., 1]).max(axis=(1, 2))[None]
        t = float(rng.uniform(0.05, 0.95))
        ca = np.array([[-12.0, -40.0, 10.0, 0.0]])
        cb = np.array([[-8.0, -44.0, 14.0, 1.0]])
        quad = flow_support(np.array([0]), np.array([t]), ca, cb, np.array([1.0]), reach)[0]
        x, y = rng.uniform(-80, 80, 20000), rng.uniform(-110, 50, 20000)
        outside = (x < quad[0]) | (x > quad[2]) | (y < quad[1]) | (y > quad[3])
        dax, day = flow_at(box, grids[0], x, y)
        dbx, dby = flow_at(box, grids[1], x, y)
        for (cx0, cy0, cx1, cy1), sx, sy in ((ca[0], x - t * dax, y - t * day),
                                             (cb[0], x - (1 - t) * dbx, y - (1 - t) * dby)):
            inside = (sx > cx0 - 1) & (sx < cx1 + 1) & (sy > cy0 - 1) & (sy < cy1 + 1)  # within a texel
            assert not (inside & outside).any()
