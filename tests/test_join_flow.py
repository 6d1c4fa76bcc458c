"""Morph flows: the pairs baked, the flow found between two frames, the field in the file, and a
step drawn with it (tests/reference_flow_morph.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import peopletex
from peopletex.asset_format import AssetWriter, MorphFlows, Transition
from peopletex.bake.join_flow import FLOW_GRID, MORPH_FRAMES, PlacedFrame, pair_flow, step_pairs
from peopletex.errors import AssetError
from peopletex.runtime import defaults
from peopletex.runtime.graph import PlaybackGraph

from asset_builders import line_pair
from reference_morph import morph_anchored, premultiplied
from reference_flow_morph import flow_at, flow_morph_anchored


def figure(h: int = 60, w: int = 30, lean: float = 0.0) -> np.ndarray:
    """A person-like RGBA crop: an opaque body (a head and a torso of gradients) on a clear ground,
    ``lean`` pixels of sideways shift at the head, none at the feet."""
    img = np.zeros((h + 8, w + 16, 4), np.uint8)
    yy, xx = np.mgrid[0:h + 8, 0:w + 16].astype(np.float32)
    cx = (w + 16) / 2 + lean * (1 - yy / h)
    body = (np.abs(xx - cx) < w / 4) & (yy > h * 0.25) & (yy < h)
    head = (xx - cx) ** 2 + (yy - h * 0.15) ** 2 < (w / 5) ** 2
    inside = body | head
    stripes = 128 + 90 * np.sin((yy + 0.5 * xx) / 2.5) * np.cos((xx - cx) / 3.0)  # clothes with a pattern
    img[..., 0] = np.where(inside, stripes, 0).clip(0, 255)
    img[..., 1] = np.where(inside, 0.6 * stripes, 0).clip(0, 255)
    img[..., 2] = np.where(head, 230, np.where(inside, 60, 0))
    img[..., 3] = np.where(inside, 255, 0)
    return img


def placed(rgba: np.ndarray, x: int = 10, y: int = 5) -> PlacedFrame:
    """``rgba`` at (x, y) in the source, its feet at the bottom centre of the figure."""
    return PlacedFrame(rgba, x, y, x + rgba.shape[1] / 2, y + rgba.shape[0] - 8)


# -- the pairs -------------------------------------------------------------------------------

def _transition(src, dst, kind="fork"):
    return Transition(src, dst, 0.1, -1, kind, np.array([line_pair(src, dst)], np.float32))


def test_the_pairs_are_those_a_morph_shows_launched_from_any_node_of_its_window(tmp_path):
    # the runtime's own rule (runtime/graph.py): launched from u in [lo, src], step j shows
    # a = min(u + 1 + j, src) and b = max(dst - k + j, start of dst's segment)
    assert MORPH_FRAMES == defaults.MORPH_FRAMES
    ts = [_transition(30, 12), _transition(3, 45), _transition(47, 41, "mirror"), _transition(20, 21),
          _transition(33, 4), _transition(55, 5)]  # 55 lies outside the segments: no pairs
    segs = [(2, 50)]
    pairs = step_pairs(ts, segs)
    want = set()
    for src, dst, m, lo in ((30, 12, 0, 26), (3, 45, 0, 2), (47, 41, 1, 43), (20, 21, 0, 16), (33, 4, 0, 29)):
        for u in range(lo, src + 1):
            for j in range(MORPH_FRAMES):
                a, b = min(u + 1 + j, src), max(dst - MORPH_FRAMES + j, 2)
                if a != b or m:
                    want.add((a, b, m))
    assert pairs == sorted(want)
    assert (30, 9, 0) in pairs and (30, 8, 0) in pairs  # a late launch holds frame a at src
    assert (30, 2, 0) in pairs and (31, 2, 0) in pairs  # b held at its segment's start
    assert (17, 17, 0) not in pairs and (47, 40, 1) in pairs  # no pair of a frame with itself


def test_a_join_into_a_stretchs_first_frames_blends_them_in_its_morph_not_one_held_frame():
    """The bake's joins into a stretch's first frames land MORPH_FRAMES frames in and the pruning
    keeps the frames before: over the pruned segments, the morph's frame b runs through the
    stretch's first frames, as it does inside the footage."""
    from peopletex.bake.pruning import prune

    valid = np.ones(80, bool)
    valid[30] = False  # the second stretch starts at 31
    joins = [_transition(25, 31 + MORPH_FRAMES, "exit"), _transition(75, MORPH_FRAMES, "exit")]
    g = prune(valid, [(t.src, t.dst) for t in joins], {})
    assert g.segments == [(0, 26), (31, 76)]
    pairs = step_pairs(joins, g.segments)
    for t, s in ((joins[0], 31), (joins[1], 0)):
        # launched at src - k, step j blends src - k + 1 + j with the stretch's frame s + j
        assert all((t.src - MORPH_FRAMES + 1 + j, s + j, 0) in pairs for j in range(MORPH_FRAMES))
        mine = [b for a, b, _ in pairs if t.src - MORPH_FRAMES < a <= t.src]
        assert sorted(set(mine)) == list(range(s, t.dst))  # every b frame of the stretch, none held past


def test_the_pairs_match_the_playback_graphs_launches(tmp_path):
    from asset_builders import write_asset

    path = write_asset(tmp_path / "a.ptex", 60, transitions=[(30, 12, 1.0, "fork"), (50, 5, 1.0, "exit"), (9, 40, 1.0, "fork")])
    with peopletex.load(path) as asset:
        g = PlaybackGraph(asset, morph_frames=MORPH_FRAMES)
        shown = set()
        for f in g.forks:
            for u in range(f.lo, f.src + 1):
                for j in range(MORPH_FRAMES):
                    shown.add((min(u + 1 + j, f.src), max(f.dst - MORPH_FRAMES + j, f.bstart), 0))
        assert set(step_pairs(asset.transitions, asset.graph_segments)) == shown


# -- the flow between two frames ---------------------------------------------------------------

def _inside(box, grid_shape, rgba_frame: PlacedFrame, mirrored=False):
    """Bool (GH, GW): the cells whose centres lie inside the frame's figure."""
    gh, gw = grid_shape
    x0, y0, x1, y1 = box
    cx = x0 + (np.arange(gw) + 0.5) * (x1 - x0) / gw
    cy = y0 + (np.arange(gh) + 0.5) * (y1 - y0) / gh
    X, Y = np.meshgrid(cx, cy)
    if mirrored:
        X = -X
    i = np.floor(X + rgba_frame.feet_x - rgba_frame.x).astype(int)
    j = np.floor(Y + rgba_frame.feet_y - rgba_frame.y).astype(int)
    h, w = rgba_frame.rgba.shape[:2]
    ok = (i >= 0) & (i < w) & (j >= 0) & (j < h)
    out = np.zeros(X.shape, bool)
    out[ok] = rgba_frame.rgba[j[ok], i[ok], 3] > 0
    return out


def test_the_flow_finds_a_known_shift_both_ways():
    img = figure()
    fa = placed(img)
    fb = placed(np.roll(img, (3, 5), axis=(0, 1)))  # the figure 5 px right, 3 px down of its feet point
    box, grids = pair_flow(fa, fb, False)
    assert grids.shape == (2, FLOW_GRID, FLOW_GRID, 2) and grids.dtype == np.float32
    inside = _inside(box, grids.shape[1:3], fa)
    assert inside.sum() > 20
    ab = grids[0][inside]
    assert np.median(ab[:, 0]) == pytest.approx(5, abs=1.0) and np.median(ab[:, 1]) == pytest.approx(3, abs=1.0)
    ba = grids[1][_inside(box, grids.shape[1:3], fb)]
    assert np.median(ba[:, 0]) == pytest.approx(-5, abs=1.0) and np.median(ba[:, 1]) == pytest.approx(-3, abs=1.0)


def test_a_mirrored_pair_is_taken_in_frame_bs_mirror_image():
    img = figure(lean=6.0)
    fa = placed(img)
    fb = placed(img[:, ::-1].copy())  # filmed facing the other way: its mirror image is frame a
    box, grids = pair_flow(fa, fb, True)
    inside = _inside(box, grids.shape[1:3], fa)
    assert np.abs(np.median(grids[0][inside], axis=0)).max() < 1.0  # nothing to move
    _, plain = pair_flow(fa, fb, False)  # taken unmirrored, the head must move across
    assert np.abs(plain[0][inside][:, 0]).max() > 3.0


def test_the_box_holds_both_crops_and_is_the_canvas():
    fa, fb = placed(figure(), 10, 5), placed(figure(50, 20), 200, 40)
    box, _ = pair_flow(fa, fb, False)
    for f in (fa, fb):
        h, w = f.rgba.shape[:2]
        assert box[0] <= f.x - f.feet_x and box[2] >= f.x + w - f.feet_x
        assert box[1] <= f.y - f.feet_y and box[3] >= f.y + h - f.feet_y


# -- drawn with the flow -----------------------------------------------------------------------

def _semi(img) -> float:
    a = img[..., 3]
    return float(((a > 0.1) & (a < 0.9)).sum())


def test_a_step_drawn_with_the_flow_moves_the_figure_instead_of_doubling_it():
    fa, fb = placed(figure(lean=5.0)), placed(figure(lean=-5.0))  # the head swings 10 px across
    box, grids = pair_flow(fa, fb, False)
    ca, cb = premultiplied(fa.rgba), premultiplied(fb.rgba)
    gy, gx = np.mgrid[-70:6, -30:31].astype(np.float64) + 0.5
    args = (ca, (fa.x, fa.y), (fa.feet_x, fa.feet_y), cb, (fb.x, fb.y), (fb.feet_x, fb.feet_y))
    flowed = flow_morph_anchored(*args, box, grids, 0.5, gx, gy)
    dissolve = morph_anchored(*args, np.zeros((0, 8), np.float32), 0.5, gx, gy)
    alone = flow_morph_anchored(*args, box, grids, 1e-6, gx, gy)  # frame a as it is
    assert _semi(flowed) < 0.5 * _semi(dissolve)
    assert _semi(alone) <= 0.1 * _semi(dissolve)
    # the head is drawn half way: its row's alpha-weighted centre near x = 0
    head_row = int(np.argmin(np.abs(gy[:, 0] - (-60 + 0.15 * 60))))
    a = flowed[head_row, :, 3]
    assert abs(float((a * gx[head_row]).sum() / a.sum())) < 2.5


def test_flow_at_reads_cell_centres_and_clamps():
    box = (-8.0, -16.0, 8.0, 0.0)
    grid = np.zeros((4, 4, 2))
    grid[..., 0] = np.arange(4)[None, :]  # dx = column
    grid[..., 1] = np.arange(4)[:, None] * 10  # dy = 10 x row
    x = np.array([-6.0, -4.0, 0.0, 6.0, 100.0, -100.0])  # cell centres at -6, -2, 2, 6
    y = np.array([-14.0, -12.0, -8.0, -2.0, 50.0, -50.0])  # at -14, -10, -6, -2
    dx, dy = flow_at(box, grid, x, y)
    np.testing.assert_allclose(dx, [0, 0.5, 1.5, 3, 3, 0])
    np.testing.assert_allclose(dy, [0, 5, 15, 30, 30, 0])


# -- in the file ----------------------------------------------------------------------------

def _write(path, flows, n=4, empty=()):
    with AssetWriter(path, encoding="png") as w:
        for i in range(n):
            w.add_frame(np.zeros((0, 0, 4), np.uint8) if i in empty else np.full((8, 6, 4), 200, np.uint8))
        w.finish({"fps": 25, "source_size": [64, 64],
                  "placement": [[0, 0, 0, 0] if i in empty else [1, 1, 6, 8] for i in range(n)],
                  "morph_flows": flows})
    return path


def _flows(m=2, gh=4, gw=3):
    rng = np.random.default_rng(1)
    return {"pairs": [[0, 1, 0], [1, 2, 1], [2, 3, 0]][:m], "boxes": [[-5, -9, 5, 1]] * m,
            "grids": (rng.random((m, 2, gh, gw, 2)) * 20 - 10).astype(np.float32)}


def test_flows_round_trip_through_the_file(tmp_path):
    given = _flows()
    with peopletex.load(_write(tmp_path / "a.ptex", given)) as asset:
        f = asset.morph_flows
        assert isinstance(f, MorphFlows) and len(f) == 2 and f.grid_shape == (4, 3)
        assert f.find(1, 2, True) == 1 and f.find(1, 2) == -1 and f.find(0, 1) == 0 and f.find(3, 2) == -1
        assert f.grids.dtype == np.float16 and not f.grids.flags.writeable
        np.testing.assert_allclose(f.grids.astype(np.float32), given["grids"], atol=0.01)
        np.testing.assert_array_equal(f.boxes, np.float32(given["boxes"]))


def test_flows_as_codes_round_trip_exactly_and_older_grids_still_load(tmp_path):
    from peopletex.asset_format import encode_flow_grids

    grids = _flows()["grids"]
    codes, scales = encode_flow_grids(grids)
    assert codes.dtype == np.int8 and np.abs(codes).max() == 127 and scales.shape == (2, 2)
    # each value within half its grid's scale: the largest displacement over 127
    err = np.abs(codes * scales[:, :, None, None, None] - grids).reshape(2, 2, -1).max(axis=2)
    assert (err <= 0.5 * scales + 1e-6).all() and (scales <= np.abs(grids).max() / 127 + 1e-7).all()
    given = {k: v for k, v in _flows().items() if k != "grids"} | {"codes": codes, "scales": scales}
    with peopletex.load(_write(tmp_path / "c.ptex", given)) as asset:
        f = asset.morph_flows
        np.testing.assert_array_equal(f.codes, codes)
        np.testing.assert_array_equal(f.scales, scales)
        assert f.grids.dtype == np.float16 and not f.grids.flags.writeable
        np.testing.assert_array_equal(f.grids, (codes * scales[:, :, None, None, None]).astype(np.float16))
        path = _write(tmp_path / "d.ptex", f)  # written back as read: the same codes, byte for byte
    with peopletex.load(path) as again:
        assert again.morph_flows.codes.tobytes() == codes.tobytes()
    # grids given as float16 (an asset from before the codes) load as they were
    with peopletex.load(_write(tmp_path / "g.ptex", _flows())) as old:
        assert old.morph_flows.codes is None and old.morph_flows.scales is None


def test_an_asset_without_flows_has_none(tmp_path):
    from asset_builders import tiny_asset

    asset = tiny_asset(tmp_path)
    try:
        assert asset.morph_flows is None
    finally:
        asset.close()


@pytest.mark.parametrize("change, message", [
    (lambda f: f.update(pairs=[[0, 1, 0], [0, 1, 0]]), "appears twice"),
    (lambda f: f.update(pairs=[[0, 9, 0], [1, 2, 1]]), "outside 0..3"),
    (lambda f: f.update(pairs=[[0, 1, 2], [1, 2, 1]]), "mirror_b"),
    (lambda f: f.update(pairs=[[0, 3, 0], [1, 2, 1]]), "without a person"),
    (lambda f: f.update(boxes=[[5, -9, 5, 1]] * 2), "no area"),
    (lambda f: f.update(boxes=[[-5, -9, 5, math.nan]] * 2), "not finite"),
    (lambda f: f.update(grids=np.full((2, 2, 4, 3, 2), np.inf, np.float32)), "not finite"),
    (lambda f: f.update(grids=np.full((2, 2, 4, 3, 2), 1e6, np.float32)), "a displacement above 32768"),
    (lambda f: f.update(grids=np.zeros((2, 2, 4, 3), np.float32)), "expected (pairs, 2, rows, columns, 2)"),
    (lambda f: f.update(grids=np.zeros((2, 2, 1, 3, 2), np.float32)), "each side must be 2 to"),
    (lambda f: f.update(grids=np.zeros((3, 2, 4, 3, 2), np.float32)), "shape"),
    (lambda f: f.update(codes=np.zeros((2, 2, 4, 3, 2), np.int8), scales=np.ones((2, 2), np.float32)),
     "either grids, or codes with their scales"),
    (lambda f: (f.pop("grids"), f.update(codes=np.zeros((2, 2, 4, 3, 2), np.int8))),
     "either grids, or codes with their scales"),
    (lambda f: (f.pop("grids"), f.update(codes=np.full((2, 2, 4, 3, 2), -128, np.int8), scales=np.ones((2, 2)))),
     "from -127 to 127"),
    (lambda f: (f.pop("grids"), f.update(codes=np.zeros((2, 2, 4, 3, 2), np.float32), scales=np.ones((2, 2)))),
     "from -127 to 127"),
    (lambda f: (f.pop("grids"), f.update(codes=np.zeros((2, 2, 4, 3, 2), np.int8), scales=np.ones((2, 3)))),
     "one scale a grid"),
    (lambda f: (f.pop("grids"), f.update(codes=np.zeros((2, 2, 4, 3, 2), np.int8), scales=-np.ones((2, 2)))),
     "negative or not finite"),
    (lambda f: (f.pop("grids"), f.update(codes=np.zeros((2, 2, 4, 3, 2), np.int8), scales=np.full((2, 2), 1e4))),
     "a displacement above 32768"),
])
def test_bad_flows_are_refused_with_what_is_wrong(tmp_path, change, message):
    f = _flows()
    change(f)
    with pytest.raises(AssetError, match="morph_flows") as err:
        _write(tmp_path / "a.ptex", f, empty=(3,))
    assert message in str(err.value)
    assert not (tmp_path / "a.ptex").exists()  # nothing half-written


def test_the_writer_reads_back_what_it_spooled(tmp_path):
    rng = np.random.default_rng(2)
    crops = [rng.integers(0, 256, (h, w, 4), dtype=np.uint8) for h, w in ((5, 7), (9, 3))]
    with AssetWriter(tmp_path / "a.ptex", encoding="png") as w:
        for c in crops:
            w.add_frame(c)
        w.add_frame(np.zeros((0, 0, 4), np.uint8))
        for i, c in enumerate(crops):
            np.testing.assert_array_equal(w.read_frame(i)[..., 3], c[..., 3])
        assert w.read_frame(2).shape == (0, 0, 4)
        with pytest.raises(AssetError, match="not one of the 3 frames"):
            w.read_frame(3)
        w.abort()


# -- in a bake ------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def baked_pair(tmp_path_factory):
    import warnings

    from peopletex.bake.pipeline import BakeWarning, bake
    from peopletex.sample_footage import generate, write_video

    root = tmp_path_factory.mktemp("flows")
    video = write_video(generate(n_frames=600, size=(160, 120), seed=3, background="green"), str(root / "clip.mp4"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BakeWarning)
        with_flows = bake(video, root / "flows.ptex", motifs=3)
        without = bake(video, root / "lines.ptex", motifs=3, join_flow=False)
    return with_flows, without


def test_a_bake_stores_a_flow_for_every_pair_its_morphs_show(baked_pair):
    with_flows, without = baked_pair
    with peopletex.load(with_flows.path) as asset:
        flows = asset.morph_flows
        want = step_pairs(asset.transitions, asset.graph_segments)
        assert len(want) > 20
        assert [tuple(p) for p in flows.pairs.tolist()] == want
        assert flows.grid_shape == (FLOW_GRID, FLOW_GRID)
        assert "flows" in with_flows.timings
        # the flow is found on the frames as stored: one pair made again from the asset's own crops
        i = len(want) // 2
        a, b, m = want[i]

        def frame(f):
            p = asset.placement(f)
            return PlacedFrame(np.asarray(asset.frame(f)), p.x, p.y, p.feet_x, p.feet_y)

        box, grids = pair_flow(frame(a), frame(b), bool(m))
        np.testing.assert_allclose(flows.boxes[i], box, rtol=1e-6)
        # stored as 8-bit codes: each value within half its grid's scale (and float16's rounding)
        assert flows.codes is not None and flows.codes.dtype == np.int8 and flows.scales.shape == (len(want), 2)
        for d in range(2):
            np.testing.assert_allclose(flows.grids[i, d].astype(np.float32), grids[d],
                                       atol=0.5 * float(flows.scales[i, d]) + 0.02, rtol=1e-3)
    with peopletex.load(without.path) as asset:
        assert asset.morph_flows is None and asset.bake_settings["join_flow"] is False
        assert len(asset.transitions) == len(with_flows.transitions)


def test_the_flows_are_the_same_found_on_one_thread_or_several(baked_pair):
    from peopletex.bake.join_flow import morph_flows

    with peopletex.load(baked_pair[0].path) as asset:
        want = asset.morph_flows

        def frame(f):
            p = asset.placement(f)
            return PlacedFrame(np.asarray(asset.frame(f)), p.x, p.y, p.feet_x, p.feet_y)

        pairs = [tuple(p) for p in want.pairs.tolist()][:40]
        one, two = morph_flows(pairs, frame, workers=1), morph_flows(pairs, frame, workers=3)
        assert one.grids.tobytes() == two.grids.tobytes() and one.boxes.tobytes() == two.boxes.tobytes()
        assert one.codes.tobytes() == want.codes[:40].tobytes() and one.scales.tobytes() == want.scales[:40].tobytes()
        assert one.grids.tobytes() == want.grids[:40].tobytes()


def test_the_command_line_bakes_flows_unless_told_not_to(baked_pair):
    from peopletex.cli import build_parser
    from peopletex.cli.bake import bake_options, summary

    parse = build_parser().parse_args
    assert bake_options(parse(["bake", "clip.mp4", "-o", "a.ptex"]))["join_flow"] is True
    assert bake_options(parse(["bake", "clip.mp4", "-o", "a.ptex", "--no-join-flow"]))["join_flow"] is False
    with_flows, without = baked_pair
    with peopletex.load(with_flows.path) as asset:
        assert with_flows.morph_flows == len(asset.morph_flows) > 0
    assert f"morph flows: {with_flows.morph_flows} pairs of frames" in summary(with_flows)
    assert "morph flows: none" in summary(without)
