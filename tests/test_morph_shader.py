"""The GLSL morph (shaders/batch.frag through the Renderer) held to the numpy reference."""

from __future__ import annotations

import numpy as np
import pytest
from test_renderer_support import person, solid, write_asset

import reference_morph as mr
from peopletex.runtime.renderer import Renderer, detail_level
from peopletex.runtime.views import FrameView, MorphView

SIZE = (64, 64)


@pytest.fixture
def asset(tmp_path):
    # frame 0: a 14x22 blob; frame 1: a 16x25 blob placed elsewhere in its source;
    # frame 2: opaque to its border (hard edges); frame 3: empty
    frames = [
        (person(40, 26, 1), 10, 20, 23.0, 60.0),
        (person(44, 30, 2), 30, 12, 45.5, 56.0),
        (solid(12, 10, (200, 40, 90, 255)), 5, 5, 10.0, 17.0),
        (np.zeros((0, 0, 4), np.uint8), 0, 0, 0.0, 0.0),
    ]
    a = write_asset(tmp_path, frames)
    yield a
    a.close()


@pytest.fixture
def renderer(gl):
    r = Renderer(gl, SIZE)
    yield r
    r.release()


def crop(asset, i, level=0):
    return mr.premultiplied(np.asarray(asset.frame(i, level)))  # as the shaders fetch it


def reference(asset, view, pos, scale=1.0, flip=False, params=mr.DEFAULT_PARAMS):
    """The numpy morph of the view drawn at ``scale``, from the frames at the detail level it draws from."""
    level = detail_level(scale)
    pa, pb = asset.placement(view.frame_a), asset.placement(view.frame_b)
    gx, gy = mr.sprite_grid(SIZE, pos, scale, flip != view.mirrored)
    out = mr.morph_anchored(
        crop(asset, view.frame_a, level), (pa.x, pa.y), (pa.feet_x, pa.feet_y),
        crop(asset, view.frame_b, level), (pb.x, pb.y), (pb.feet_x, pb.feet_y),
        view.lines, view.t, gx, gy, params, mirror_b=view.mirror_b, texel=2 ** level,
    )
    return mr.to_uint8(out)


def edge_mask(ref_u8, radius=2):
    """Pixels within ~1.5 px of an alpha edge (alpha changing by more than 96/255 there) or the image border."""
    a = ref_u8[..., 3].astype(np.int16)
    h, w = a.shape
    pad = np.pad(a, radius, mode="edge")
    lo = np.full_like(a, 255)
    hi = np.zeros_like(a)
    for dy in range(-radius, radius + 1):
        for dx in range(-radius, radius + 1):
            if dx * dx + dy * dy > 1.5 * 1.5 + 1e-9:
                continue
            win = pad[radius + dy: radius + dy + h, radius + dx: radius + dx + w]
            lo = np.minimum(lo, win)
            hi = np.maximum(hi, win)
    mask = (hi - lo) > 96
    mask[:2, :] = mask[-2:, :] = True
    mask[:, :2] = mask[:, -2:] = True
    return mask


def box_lines(asset, fa, fb):
    """The four bounding-box edges of each frame, paired (the baker's section 3.2 lines)."""
    rows = []
    for edge in range(4):
        row = []
        for f in (fa, fb):
            x, y, w, h = (float(v) for v in asset.placements[f])
            corners = [(x, y, x + w, y), (x + w, y, x + w, y + h), (x, y + h, x + w, y + h), (x, y, x, y + h)]
            row.extend(corners[edge])
        rows.append(row)
    return np.array(rows, np.float32)


CASES = [
    # (lines: "box" | "two" | "none", t, position, scale, flip, params)
    ("box", 0.5, (32, 60), 1.0, False, mr.DEFAULT_PARAMS),
    ("box", 0.2, (32.3, 59.6), 1.0, True, mr.DEFAULT_PARAMS),
    ("box", 0.8, (32, 62), 1.4, False, mr.MorphParams(a=0.5, b=1.25, p=0.0)),
    ("two", 0.35, (30, 62), 1.2, True, mr.MorphParams(a=2.0, b=1.0, p=1.0)),
    ("two", 0.65, (30, 55), 0.8, False, mr.DEFAULT_PARAMS),
    ("none", 0.5, (32, 60), 1.0, False, mr.DEFAULT_PARAMS),
    ("degenerate", 0.4, (32, 60), 1.0, False, mr.DEFAULT_PARAMS),
    ("mirror", 0.5, (32, 60), 1.0, False, mr.DEFAULT_PARAMS),  # a mirrored join
    ("mirror", 0.3, (31.4, 60.2), 1.2, True, mr.DEFAULT_PARAMS),  # ... drawn by a sprite facing left
    ("box", 0.5, (32, 60), 0.4, False, mr.DEFAULT_PARAMS),  # frames at detail level 1
    ("two", 0.35, (30.3, 61), 0.38, True, mr.DEFAULT_PARAMS),
    ("mirror", 0.5, (32, 60), 0.4, False, mr.DEFAULT_PARAMS),
]


@pytest.mark.parametrize("flat", [True, False], ids=["flat lines", "uniform lines"])
@pytest.mark.parametrize("case", CASES, ids=[f"{c[0]}-t{c[1]}-s{c[3]}-f{int(c[4])}" for c in CASES])
def test_glsl_morph_matches_the_numpy_reference(gl, asset, case, flat, monkeypatch):
    # Both ways the shader gets its lines: as flat inputs from batch.vert (a few pairs, the
    # default where the driver has the inputs) and as uniforms (more pairs than that).
    import peopletex.runtime.renderer as renderer_module

    if not flat:
        monkeypatch.setattr(renderer_module, "flat_line_limit", lambda info: 0)
    kind, t, pos, scale, flip, params = case
    if kind == "box":
        lines = box_lines(asset, 0, 1)
    elif kind == "two":  # the bottom edges and a slanted line that turns
        lines = np.array([[10, 60, 36, 60, 30, 56, 60, 56], [14, 24, 30, 54, 34, 16, 54, 50]], np.float32)
    elif kind == "degenerate":  # the second pair's line in frame b is a point
        lines = np.array([[10, 60, 36, 60, 30, 56, 60, 56], [14, 24, 30, 54, 40, 30, 40, 30]], np.float32)
    elif kind == "mirror":  # frame b's box edges in its mirror image about its feet, paired side to side
        fb = asset.placement(1)
        lines = box_lines(asset, 0, 1)
        b = lines[:, 4:].copy()
        b[:, 0::2] = 2 * fb.feet_x - b[:, 0::2]  # mirrored: left and right swap places
        lines[:, 4:] = b[[0, 3, 2, 1]]  # top, right <- mirrored left, bottom, left <- mirrored right
        lines[[0, 2], 4:] = lines[[0, 2], 4:][:, [2, 3, 0, 1]]  # horizontal edges run left to right again
    else:
        lines = np.zeros((0, 8), np.float32)
    view = MorphView(0, 1, t, lines, mirrored=(kind == "mirror" and flip), mirror_b=(kind == "mirror"))
    if kind == "mirror" and flip:
        flip = False  # the sprite's facing flips it instead of the draw item
    with Renderer(gl, SIZE, morph_params=params) as r:
        r.draw([(asset, view, pos[0], pos[1], scale, flip)])
        got = r.read_rgba(premultiplied=True)
    ref = reference(asset, view, pos, scale, flip, params)
    keep = ~edge_mask(ref)
    visible = ref[..., 3] > 0
    share = 0.5 if scale >= 0.8 else 0.35  # a small sprite is mostly edge
    assert (keep & visible).sum() > share * visible.sum() > 50, "the comparison must cover most of the sprite"
    err = np.abs(got.astype(np.int16) - ref.astype(np.int16))
    assert err[keep].max() <= 2, f"max abs error {err[keep].max()}/255 away from edges"
    # and everywhere (edges included) it is at least close
    assert err.max() <= 16


def test_new_weights_on_a_renderer_take_effect_on_its_next_morph(gl, asset):
    # The renderer sets the weights once per program; a change of Renderer.morph_params must still reach it.
    view = MorphView(0, 1, 0.35, np.array([[10, 60, 36, 60, 30, 56, 60, 56], [14, 24, 30, 54, 34, 16, 54, 50]],
                                          np.float32))
    with Renderer(gl, SIZE) as r:
        r.draw([(asset, view, 30, 62)])
        one, other = mr.MorphParams(a=2.0, b=1.0, p=1.0), mr.MorphParams(a=0.5, b=1.0, p=1.0)  # one program
        for params in (one, other, one):
            r.morph_params = params
            r.draw([(asset, view, 30, 62)])
            got = r.read_rgba(premultiplied=True)
            ref = reference(asset, view, (30, 62), params=params)
            keep = ~edge_mask(ref)
            assert np.abs(got.astype(np.int16) - ref)[keep].max() <= 2


def test_a_mirrored_join_ends_on_the_mirror_image_of_frame_b(renderer, asset):
    lines = np.zeros((0, 8), np.float32)
    renderer.draw([(asset, MorphView(0, 1, 1.0, lines, mirror_b=True), 32, 60)])
    end = renderer.read_rgba(premultiplied=True)
    renderer.draw([(asset, FrameView(1, mirrored=True), 32, 60)])
    mirrored = renderer.read_rgba(premultiplied=True)
    renderer.draw([(asset, FrameView(1), 32, 60, 1.0, True)])
    flipped = renderer.read_rgba(premultiplied=True)
    np.testing.assert_array_equal(end, mirrored)
    np.testing.assert_array_equal(mirrored, flipped)  # a mirrored view is the draw item's flip
    renderer.draw([(asset, FrameView(1), 32, 60)])
    assert not np.array_equal(renderer.read_rgba(premultiplied=True), mirrored)


def test_pixels_warped_from_outside_a_frame_are_transparent(renderer, asset):
    # frame 2 is opaque to its border. Morphing it into itself with its bottom
    # edge paired to the same edge 6 px right moves copy a 3 px right and copy
    # b 3 px left; where a copy is pulled from outside its crop it must add
    # exactly nothing (a clamp-to-edge sampler would smear the edge colour).
    x, y, w, h = (float(v) for v in asset.placements[2])
    lines = np.array([[x, y + h, x + w, y + h, x + 6, y + h, x + w + 6, y + h]], np.float32)
    view = MorphView(2, 2, 0.5, lines)
    renderer.draw([(asset, view, 32, 40)])
    got = renderer.read_rgba(premultiplied=True)
    ref = reference(asset, view, (32, 40))
    np.testing.assert_array_equal(got[ref[..., 3] == 0], 0)
    rows = np.flatnonzero(got[..., 3].max(axis=1) > 0)
    cols = np.flatnonzero(got[..., 3].max(axis=0) > 0)
    assert len(rows) == h and rows[0] == 40 + (y - 17.0)  # frame 2's feet are (10, 17)
    left = int(32 + (x - 10.0) - 3)
    np.testing.assert_array_equal(cols, np.arange(left, left + w + 6))
    alpha = got[int(rows[0]) + 2, left: left + int(w) + 6, 3]
    # half alpha where one copy alone covers (127.5 rounds either way with the quad's float noise)
    np.testing.assert_allclose(alpha, [128] * 6 + [255] * (int(w) - 6) + [128] * 6, atol=1)


def test_zero_lines_is_a_cross_dissolve(renderer, asset):
    view = MorphView(0, 1, 0.4, np.zeros((0, 8), np.float32))
    renderer.draw([(asset, view, 32, 60)])
    got = renderer.read_rgba(premultiplied=True)
    gx, gy = mr.sprite_grid(SIZE, (32, 60))
    pa, pb = asset.placement(0), asset.placement(1)
    fa = mr.frame_anchored(crop(asset, 0), (pa.x, pa.y), (pa.feet_x, pa.feet_y), gx, gy)
    fb = mr.frame_anchored(crop(asset, 1), (pb.x, pb.y), (pb.feet_x, pb.feet_y), gx, gy)
    expected = mr.to_uint8(0.6 * fa + 0.4 * fb)
    assert np.abs(got.astype(np.int16) - expected).max() <= 1


@pytest.mark.parametrize("t, frame", [(0.0, 0), (1.0, 1)])
def test_end_weights_draw_the_end_frames_exactly(renderer, asset, t, frame):
    lines = box_lines(asset, 0, 1)
    renderer.draw([(asset, MorphView(0, 1, t, lines), 30, 62)])
    morphed = renderer.read_rgba(premultiplied=True)
    renderer.draw([(asset, FrameView(frame), 30, 62)])
    still = renderer.read_rgba(premultiplied=True)
    np.testing.assert_array_equal(morphed, still)
    # frame 0's feet are whole pixels: the still frame is the crop itself, moved
    if frame == 0:
        p = asset.placement(0)
        x0, y0 = int(30 + p.x - p.feet_x), int(62 + p.y - p.feet_y)
        np.testing.assert_array_equal(
            still[y0: y0 + p.h, x0: x0 + p.w], mr.premultiply(np.asarray(asset.frame(0)))
        )


def test_a_morph_with_an_empty_frame_fades_the_other(renderer, asset):
    view = MorphView(0, 3, 0.25, np.zeros((0, 8), np.float32))
    renderer.draw([(asset, view, 32, 60)])
    got = renderer.read_rgba(premultiplied=True)
    renderer.draw([(asset, FrameView(0), 32, 60)])
    still = renderer.read_rgba(premultiplied=True).astype(np.float64)
    assert np.abs(got - np.floor(still * 0.75 + 0.5)).max() <= 1


def test_more_lines_than_the_flat_inputs_hold(renderer, asset):
    from peopletex.runtime.renderer import flat_line_limit

    limit = flat_line_limit(renderer.ctx.info)  # 4 on llvmpipe
    lines = np.concatenate([box_lines(asset, 0, 1)] * (limit // 4 + 1))[: limit + 2]  # read from uniforms
    view = MorphView(0, 1, 0.5, lines)
    renderer.draw([(asset, view, 32, 60)])
    got = renderer.read_rgba(premultiplied=True)
    ref = reference(asset, view, (32, 60))
    keep = ~edge_mask(ref)
    assert np.abs(got.astype(np.int16) - ref)[keep].max() <= 2


def test_the_line_constants_give_the_references_pair_map():
    # What batch.frag works out from line_constants, per pair and point, is pair_map's u, v and X'
    # toward both frames, and the weight's |E|^p.
    from peopletex.runtime.renderer import LINE_VEC4, line_constants

    rng = np.random.default_rng(6)
    n = 5
    mid, rel_a, rel_b = (rng.uniform(-60, 60, (n, 4)) for _ in range(3))
    c = np.array(line_constants(mid.tolist(), rel_a.tolist(), rel_b.tolist(), 0.7)).reshape(n, LINE_VEC4, 4)
    for i in range(n):
        for x, y in rng.uniform(-80, 80, (6, 2)):
            r = np.array([x, y]) - c[i, 0, :2]
            u, v = r @ c[i, 0, 2:], r @ c[i, 1, :2]
            xa = c[i, 2, :2] + u * c[i, 2, 2:] + v * c[i, 3, :2]
            xb = c[i, 3, 2:] + u * c[i, 4, :2] + v * c[i, 4, 2:]
            for got, src in ((xa, rel_a[i]), (xb, rel_b[i])):
                want = mr.pair_map(x, y, mid[i], src)
                np.testing.assert_allclose([*got, u, v], want, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(c[i, 1, 2:], mid[i, 2:])  # Q, for the distance past the line's end
        assert c[i, 5, 0] == pytest.approx(np.hypot(*(mid[i, 2:] - mid[i, :2])) ** 0.7)


def test_the_flat_line_limit_leaves_room_for_the_morphs_other_outputs():
    from peopletex.runtime.renderer import flat_line_limit

    llvmpipe = {"GL_MAX_VERTEX_OUTPUT_COMPONENTS": 128, "GL_MAX_FRAGMENT_INPUT_COMPONENTS": 128}
    assert flat_line_limit(llvmpipe) == 4  # 32 vec4, less 7 for the rest, six a pair
    assert flat_line_limit({**llvmpipe, "GL_MAX_VERTEX_OUTPUT_COMPONENTS": 64}) == 1  # the smaller side
    assert flat_line_limit({}) == 1  # unsaid: GL 3.3's least vertex outputs
    assert flat_line_limit({"GL_MAX_VERTEX_OUTPUT_COMPONENTS": 40, "GL_MAX_FRAGMENT_INPUT_COMPONENTS": 128}) == 0


def test_a_degenerate_line_is_dropped_for_both_frames_as_in_the_shader():
    """One frame's line shrunk to a point: the reference and the shader both ignore the whole pair."""
    from reference_morph import usable_pairs

    a = np.array([[0.0, 0.0, 0.0, 10.0], [5.0, 0.0, 5.0, 10.0]])
    b = np.array([[0.0, 0.0, 0.0, 10.0], [5.0, 5.0, 5.0, 5.0]])  # second line is a point in b
    mid = 0.5 * (a + b)
    ka, kb, km = usable_pairs(a, b, mid)
    assert ka.tolist() == [a[0].tolist()] and kb.tolist() == [b[0].tolist()] and len(km) == 1


def test_the_renderers_plain_float_line_set_up_is_the_references():
    # placed_pairs (the renderer's, in plain floats) against relative_lines, interpolate_lines and
    # usable_pairs (the reference's, numpy), on lines with degenerate pairs among them.
    from peopletex.runtime.renderer import placed_pairs

    rng = np.random.default_rng(5)
    for trial in range(200):
        n = int(rng.integers(0, 7))
        lines = rng.uniform(-50, 150, (n, 8))
        if n and trial % 3 == 0:
            k = int(rng.integers(0, n))
            lines[k, 2:4] = lines[k, 0:2]  # a point in frame a
        if n and trial % 7 == 0:
            k = int(rng.integers(0, n))
            lines[k, 4:8] = lines[k, [2, 3, 0, 1]] + (3.0, -2.0, 3.0, -2.0)  # runs the other way: the blend
                                                                           # at t = 0.5 is a point
        feet_a, feet_b = tuple(rng.uniform(0, 100, 2)), tuple(rng.uniform(0, 100, 2))
        t = 0.5 if trial % 7 == 0 else float(rng.uniform(0, 1))
        ra, rb = mr.relative_lines(lines, feet_a, feet_b)
        want = mr.usable_pairs(ra, rb, mr.interpolate_lines(ra, rb, t))
        got = placed_pairs(lines.tolist(), feet_a, feet_b, t)
        for g, w in zip(got, want):
            np.testing.assert_allclose(np.array(g, np.float64).reshape(-1, 4), w, rtol=0, atol=1e-9)


def test_a_morph_line_that_is_not_finite_is_refused(renderer, asset):
    from peopletex.errors import AssetError

    lines = box_lines(asset, 0, 1)
    lines[1, 5] = np.nan
    with pytest.raises(AssetError, match="non-finite"):
        renderer.draw([(asset, MorphView(0, 1, 0.5, lines), 32, 60)])


def random_pairs(rng, n):
    """``n`` random source-frame lines and in-between lines a few pixels from them, (n, 4) each."""
    src = rng.uniform(-40, 40, (n, 4))
    return src, src + rng.uniform(-8, 8, (n, 4))


def test_max_displacement_is_the_largest_pair_map_move():
    from peopletex.runtime.renderer import max_displacement

    rng = np.random.default_rng(4)
    for _ in range(50):
        n = int(rng.integers(0, 5))
        src, mid = random_pairs(rng, n)
        if n:
            src[0, 2:] = src[0, :2]  # a degenerate line moves nothing
        points = [tuple(p) for p in rng.uniform(-60, 60, (4, 2))]
        want = 0.0
        for line, sline in zip(mid.tolist(), src.tolist()):
            for x, y in points:
                mapped = mr.pair_map(x, y, line, sline)
                if mapped is not None:
                    want = max(want, float(np.hypot(mapped[0] - x, mapped[1] - y)))
        assert max_displacement(mid.tolist(), src.tolist(), points) == pytest.approx(want, rel=1e-12, abs=1e-12)


def test_the_morph_quad_bound_holds_every_warped_point():
    # No point of the quad is carried further than the bound worked out at its corners, so the
    # fragments the renderer leaves out would all have sampled outside both crops.
    from peopletex.runtime.renderer import max_displacement

    rng = np.random.default_rng(3)
    for _ in range(20):
        src, mid = random_pairs(rng, int(rng.integers(1, 6)))
        quad = (-60.0, -70.0, 50.0, 30.0)
        corners = np.array([[quad[0], quad[1]], [quad[2], quad[1]], [quad[0], quad[3]], [quad[2], quad[3]]])
        bound = max_displacement(mid, src, corners)
        x, y = rng.uniform(quad[0], quad[2], 2000), rng.uniform(quad[1], quad[3], 2000)
        sx, sy = mr.warp_points(x, y, mid, src)
        assert np.hypot(sx - x, sy - y).max() <= bound + 1e-6


def test_the_morph_draws_no_further_out_than_its_support(renderer, asset):
    # Frames 0 and 1 joined with their box edges: drawn, the morph matches the reference over
    # the whole target, so the quad left nothing out, and it is smaller than the margin quad.
    from peopletex.runtime.renderer import morph_support

    lines = box_lines(asset, 0, 1)
    view = MorphView(0, 1, 0.5, lines)
    renderer.draw([(asset, view, 32, 60)])
    got = renderer.read_rgba(premultiplied=True).astype(np.int16)
    ref = reference(asset, view, (32, 60)).astype(np.int16)
    assert np.abs(got - ref).max() <= 1 and ((got[..., 3] > 0) == (ref[..., 3] > 0)).all()
    quad = (-100.0, -100.0, 100.0, 100.0)
    support = morph_support(quad, [("a", (-10.0, -30.0, 10.0, 0.0))], np.zeros((0, 4)), np.zeros((0, 4)),
                            np.zeros((0, 4)))
    assert support == (-12, -32, 12, 2)  # no lines: no warp, the crop and 2 pixels
