"""The renderer and its texture cache: placement, blending, instancing, the LRU cache, golden images."""

from __future__ import annotations

import numpy as np
import pytest
from test_renderer_support import compare_golden, person, solid, write_asset

import peopletex
from peopletex.errors import RenderError
import reference_morph as mr
from peopletex.runtime.renderer import DrawItem, Renderer, detail_level
from peopletex.runtime.texture_cache import TextureCache
from peopletex.runtime.views import FrameView, MorphView

EMPTY = np.zeros((0, 0, 4), np.uint8)


@pytest.fixture
def asset(tmp_path):
    # six frames of different sizes; frame 5 is empty. Feet are whole pixels
    # (bottom centre of each crop) except frame 4's.
    frames = []
    for i in range(5):
        h, w = 10 + 2 * i, 6 + i
        x, y = 3 * i, 40 - h
        fx = x + w // 2 if i != 4 else x + w / 2 + 0.25
        frames.append((person(h, w, 10 + i), x, y, float(fx), 40.0))
    frames.append((EMPTY, 0, 0, 0.0, 0.0))
    a = write_asset(tmp_path, frames)
    yield a
    a.close()


@pytest.fixture
def renderer(gl):
    r = Renderer(gl, (40, 32))
    yield r
    r.release()


def premult(asset, i):
    """Frame i premultiplied and rounded, as an RGBA8 framebuffer holds it drawn at whole pixels."""
    return mr.premultiply(np.asarray(asset.frame(i)))


# ------------------------------------------------------------------ placement

def test_a_frame_lands_with_its_feet_on_the_position(renderer, asset):
    p = asset.placement(2)  # 8x14 crop, feet at its bottom centre (+4, +14)
    renderer.draw([(asset, FrameView(2), 20, 25)])
    got = renderer.read_rgba(premultiplied=True)
    x0, y0 = int(20 + p.x - p.feet_x), int(25 + p.y - p.feet_y)
    assert (x0, y0) == (16, 11)
    np.testing.assert_array_equal(got[y0: y0 + p.h, x0: x0 + p.w], premult(asset, 2))
    outside = got.copy()
    outside[y0: y0 + p.h, x0: x0 + p.w] = 0
    assert not outside.any()


def test_flip_mirrors_about_the_feet(renderer, asset):
    p = asset.placement(3)  # 9 wide, feet 4 px from its left edge
    renderer.draw([(asset, FrameView(3), 20, 25, 1.0, True)])
    got = renderer.read_rgba(premultiplied=True)
    # mirrored, the feet are 4 px from the right edge: columns 20 - 5 .. 20 + 4
    x0, y0 = int(20 - (p.x + p.w - p.feet_x)), int(25 + p.y - p.feet_y)
    assert x0 == 15
    np.testing.assert_array_equal(got[y0: y0 + p.h, x0: x0 + p.w], premult(asset, 3)[:, ::-1])
    assert got[..., 3].sum() == premult(asset, 3)[..., 3].sum()


@pytest.mark.parametrize("scale, flip", [(1.6, False), (1.5, True), (0.5, False), (0.3, True), (0.2, False),
                                         (0.1, False)])
def test_scale_grows_about_the_feet_and_matches_the_reference(renderer, asset, scale, flip):
    renderer.draw([(asset, FrameView(4), 21, 31, scale, flip)])
    got = renderer.read_rgba(premultiplied=True)
    p = asset.placement(4)
    level = detail_level(scale)
    assert level == {1.6: 0, 1.5: 0, 0.5: 0, 0.3: 1, 0.2: 2, 0.1: 3}[scale]
    gx, gy = mr.sprite_grid((40, 32), (21, 31), scale, flip)
    held = mr.premultiplied(np.asarray(asset.frame(4, level)))  # the frame at the sprite's detail level
    ref = mr.to_uint8(mr.frame_anchored(held, (p.x, p.y), (p.feet_x, p.feet_y), gx, gy, texel=2 ** level))
    assert np.abs(got.astype(np.int16) - ref).max() <= 1
    if level:  # drawn from the full-size crop it would differ
        full = mr.frame_anchored(mr.premultiplied(np.asarray(asset.frame(4))), (p.x, p.y), (p.feet_x, p.feet_y), gx, gy)
        assert np.abs(got.astype(np.int16) - mr.to_uint8(full)).max() > 1
    rows = np.flatnonzero(got[..., 3].max(axis=1))
    cols = np.flatnonzero(got[..., 3].max(axis=0))
    # the bottom of the sprite is at the feet line (row 30 ends at y = 31; the
    # bilinear fade of the edge reaches half a source pixel beyond, into row 31)
    assert rows[-1] in (30, 31)
    # its size scales (plus up to half a source pixel of fade on each side)
    assert scale * p.h - 1 <= len(rows) <= scale * (p.h + 1) + 2
    assert scale * p.w - 1 <= len(cols) <= scale * (p.w + 1) + 2
    # the feet, 0.25 px right of the crop's centre, stay on x = 21: mirrored, the crop moves
    centre = (cols[0] + cols[-1] + 1) / 2
    assert centre == pytest.approx(21 + (-0.25 if not flip else 0.25) * scale, abs=0.5 + scale / 2)


def test_premultiplied_over_a_background_colour(renderer, asset, tmp_path):
    half = write_asset(tmp_path, [(solid(4, 4, (255, 0, 0, 128)), 0, 0, 2.0, 4.0)])
    renderer.draw([(half, FrameView(0), 10, 10)], background=(0.0, 0.0, 1.0))
    got = renderer.read_rgba()
    # 128/255 red over opaque blue: red 128, blue 255 - 128 = 127
    np.testing.assert_array_equal(got[8, 9], [128, 0, 127, 255])
    np.testing.assert_array_equal(got[0, 0], [0, 0, 255, 255])
    # over transparent: straight alpha readback gives the colour back
    renderer.draw([(half, FrameView(0), 10, 10)])
    np.testing.assert_array_equal(renderer.read_rgba()[8, 9], [255, 0, 0, 128])
    np.testing.assert_array_equal(renderer.read_rgba(premultiplied=True)[8, 9], [128, 0, 0, 128])
    half.close()


def test_two_sprites_blend_in_list_order(renderer, tmp_path):
    a = write_asset(tmp_path, [(solid(4, 4, (255, 0, 0, 255)), 0, 0, 2.0, 4.0), (solid(4, 4, (0, 255, 0, 102)), 0, 0, 2.0, 4.0)])
    renderer.draw([(a, FrameView(0), 10, 10), (a, FrameView(1), 10, 10)])
    np.testing.assert_array_equal(renderer.read_rgba()[8, 9], [153, 102, 0, 255])
    renderer.draw([(a, FrameView(1), 10, 10), (a, FrameView(0), 10, 10)])
    np.testing.assert_array_equal(renderer.read_rgba()[8, 9], [255, 0, 0, 255])
    a.close()


def test_a_background_image_fills_the_target(renderer, asset):
    rng = np.random.default_rng(3)
    img = rng.integers(0, 256, (32, 40, 3), dtype=np.uint8)
    renderer.draw([], background=img)
    np.testing.assert_array_equal(renderer.read_rgba()[..., :3], img)
    bg = renderer.background_image(img)
    renderer.draw([(asset, FrameView(0), 5, 20)], background=bg)
    got = renderer.read_rgba()
    np.testing.assert_array_equal(got[0], np.concatenate([img[0], np.full((40, 1), 255, np.uint8)], axis=1))
    bg.release()


def test_empty_frames_draw_nothing(renderer, asset):
    stats = renderer.draw([(asset, FrameView(5), 20, 20), (asset, MorphView(5, 5, 0.5, np.zeros((0, 8), np.float32)), 20, 20)])
    assert not renderer.read_rgba().any()
    assert stats.sprites == 0 and stats.draw_calls == 0


# ----------------------------------------------------------------- instancing

def scene(asset, n=24, seed=0, scales=(0.75, 1.0, 1.25, 2.0)):
    """``n`` random sprites; the default scales all draw from full-size frames (detail level 0)."""
    rng = np.random.default_rng(seed)
    return [
        DrawItem(asset, FrameView(int(rng.integers(0, 5))), float(rng.uniform(0, 40)), float(rng.uniform(8, 36)),
                 float(rng.choice(scales)), bool(rng.integers(0, 2)))
        for _ in range(n)
    ]


def test_instanced_draw_matches_drawing_one_by_one(renderer, asset):
    items = scene(asset)
    stats = renderer.draw(items, background=(0.2, 0.3, 0.4, 1.0))
    assert stats.draw_calls == 1 and stats.sprites == len(items)
    together = renderer.read_rgba(premultiplied=True)
    renderer.draw([], background=(0.2, 0.3, 0.4, 1.0))
    for it in items:
        assert renderer.draw([it], background=None).draw_calls == 1
    one_by_one = renderer.read_rgba(premultiplied=True)
    np.testing.assert_array_equal(together, one_by_one)


def test_sprites_at_several_detail_levels_draw_one_call_per_run_of_a_level(renderer, asset):
    items = sorted(scene(asset, 24, seed=4, scales=(0.2, 0.3, 0.4, 1.0)), key=lambda it: it.scale)
    levels = [detail_level(it.scale) for it in items]
    assert sorted(set(levels)) == [0, 1, 2]
    stats = renderer.draw(items, background=(0.2, 0.3, 0.4, 1.0))
    assert stats.draw_calls == 3 and stats.sprites == len(items)
    assert stats.uploads == len({(it.view.frame, lv) for it, lv in zip(items, levels)})
    together = renderer.read_rgba(premultiplied=True)
    renderer.draw([], background=(0.2, 0.3, 0.4, 1.0))
    for it in items:
        renderer.draw([it], background=None)
    np.testing.assert_array_equal(together, renderer.read_rgba(premultiplied=True))
    assert {renderer.cache(asset, lv).level for lv in (0, 1, 2)} == {0, 1, 2}
    assert renderer.cache_stats(asset).uploads == stats.uploads


def test_a_detail_level_holds_as_many_more_frames_as_fit_the_same_memory(gl, tmp_path):
    many = write_asset(tmp_path, [(person(40, 24, i), 0, 0, 12.0, 40.0) for i in range(40)])
    try:
        with Renderer(gl, (40, 32), cache_slots=2) as r:
            assert [r.cache(many, lv).capacity for lv in (0, 1, 2, 3)] == [2, 8, 32, 40]  # 40 frames in all
        with pytest.raises(RenderError, match="at least 2 slots"):
            Renderer(gl, (8, 8), cache_slots=1)
    finally:
        many.close()


def test_max_level_0_draws_every_sprite_from_the_full_size_crop(gl, asset):
    with Renderer(gl, (40, 32), max_level=0) as r:
        r.draw([(asset, FrameView(4), 21, 31, 0.2)])
        got = r.read_rgba(premultiplied=True)
    p = asset.placement(4)
    gx, gy = mr.sprite_grid((40, 32), (21, 31), 0.2)
    ref = mr.frame_anchored(mr.premultiplied(np.asarray(asset.frame(4))), (p.x, p.y), (p.feet_x, p.feet_y), gx, gy)
    assert np.abs(got.astype(np.int16) - mr.to_uint8(ref)).max() <= 1
    with pytest.raises(RenderError, match="max_level"):
        Renderer(gl, (8, 8), max_level=4)


def test_morphs_between_frame_runs_keep_the_order(renderer, asset):
    lines = np.array([[6, 40, 13, 40, 9, 40, 17, 40]], np.float32)
    items = scene(asset, 6, seed=1)
    items.insert(3, DrawItem(asset, MorphView(2, 3, 0.5, lines), 20, 30))
    stats = renderer.draw(items)
    # the morph among the frames' instances in list order, the frames it does not touch perhaps first
    assert stats.draw_calls <= 2
    together = renderer.read_rgba(premultiplied=True)
    renderer.draw([])
    for it in items:
        renderer.draw([it], background=None)
    np.testing.assert_array_equal(together, renderer.read_rgba(premultiplied=True))


def test_a_small_cache_splits_the_draw_and_gives_the_same_picture(gl, asset):
    items = scene(asset, 30, seed=2)
    with Renderer(gl, (40, 32)) as big, Renderer(gl, (40, 32), cache_slots=2) as small:
        big.draw(items)
        stats = small.draw(items)
        assert stats.draw_calls > 1
        assert small.cache(asset).capacity == 2
        np.testing.assert_array_equal(big.read_rgba(True), small.read_rgba(True))


def test_uploads_happen_once_per_frame_while_resident(renderer, asset):
    items = scene(asset, 20, seed=3)
    first = renderer.draw(items)
    assert first.uploads == len({it.view.frame for it in items})
    assert renderer.draw(items).uploads == 0


# ---------------------------------------------------------------------- cache

def test_cache_is_bounded_and_evicts_the_least_recently_used(gl, asset):
    cache = TextureCache(gl, asset, slots=3)
    try:
        assert cache.slot_size == (10, 18) and cache.capacity == 3
        cache.prepare([0, 1, 2])
        assert cache.resident == (0, 1, 2) and cache.stats.uploads == 3
        cache.prepare([3])                    # evicts 0
        assert cache.resident == (1, 2, 3) and cache.stats.evictions == 1
        cache.prepare([1])                    # a hit: 1 becomes the youngest
        assert cache.resident == (2, 3, 1) and cache.stats.hits == 1
        layers = cache.prepare([0, 4])        # evicts 2 and 3, not 1
        assert cache.resident == (1, 0, 4) and cache.stats.evictions == 3
        assert len(set(layers.values())) == 2 and set(layers.values()) <= {0, 1, 2}
        assert cache.stats.uploads == 6
        assert cache.prepare([5]) == {5: 0} and len(cache.resident) == 3  # empty: no slot
        with pytest.raises(RenderError, match="needs 4 distinct frames but the texture cache holds 3"):
            cache.prepare([0, 1, 2, 3])
        with pytest.raises(peopletex.AssetError, match="frame 9 is not in this asset"):
            cache.prepare([9])
    finally:
        cache.release()


def test_cache_slots_hold_the_premultiplied_frames(gl, asset):
    cache = TextureCache(gl, asset, slots=2)
    try:
        layers = cache.prepare([3, 4])
        sw, sh = cache.slot_size
        data = np.frombuffer(cache.texture.read(alignment=1), np.uint8).reshape(cache.capacity, sh, sw, 4)
        for f in (3, 4):
            h, w = asset.placement(f).h, asset.placement(f).w
            np.testing.assert_array_equal(data[layers[f], :h, :w], np.asarray(asset.frame(f)))  # straight
    finally:
        cache.release()


def test_cache_needs_room_for_a_morph(gl, asset):
    with pytest.raises(RenderError, match="at least 2 slots"):
        TextureCache(gl, asset, slots=1)


# --------------------------------------------------------------------- errors

def test_bad_draw_items_say_what_is_wrong(renderer, asset):
    with pytest.raises(TypeError, match="view must be a FrameView or MorphView"):
        renderer.draw([(asset, 3, 0, 0)])
    with pytest.raises(TypeError, match=r"must be \(asset, view, x, y"):
        renderer.draw([(asset, FrameView(0))])
    with pytest.raises(RenderError, match="scale must be > 0"):
        renderer.draw([(asset, FrameView(0), 0, 0, 0.0)])
    with pytest.raises(peopletex.AssetError, match="frame 7 is not in the asset"):
        renderer.draw([(asset, FrameView(7), 0, 0)])
    with pytest.raises(peopletex.AssetError, match="at most 64"):
        renderer.draw([(asset, MorphView(0, 1, 0.5, np.zeros((65, 8), np.float32)), 0, 0)])
    with pytest.raises(RenderError, match="background colour"):
        renderer.draw([], background=(2.0, 0.0, 0.0))


# --------------------------------------------------------------------- golden

def test_golden_scene(renderer, asset):
    lines = np.array([[6, 40, 13, 40, 9, 40, 17, 40], [6, 28, 6, 40, 9, 26, 9, 40]], np.float32)
    items = [
        DrawItem(asset, FrameView(0), 6, 30),
        DrawItem(asset, FrameView(3), 14, 31, 1.0, True),
        DrawItem(asset, MorphView(2, 3, 0.5, lines), 24, 30, 1.25),
        DrawItem(asset, FrameView(4), 33.5, 29.5, 1.5),
    ]
    renderer.draw(items, background=(0.1, 0.15, 0.2, 1.0))
    compare_golden("scene", renderer.read_rgba())


def test_golden_morph_sequence(gl, asset):
    lines = np.array([[0, 40, 6, 40, 12, 40, 21, 40], [0, 30, 0, 40, 12, 22, 12, 40]], np.float32)
    with Renderer(gl, (48, 24)) as r:
        items = [DrawItem(asset, MorphView(0, 4, t, lines), 4 + 10 * k, 22) for k, t in enumerate((0.0, 0.25, 0.5, 0.75, 1.0))]
        r.draw(items)
        compare_golden("morph_sequence", r.read_rgba())


def test_a_golden_mismatch_fails_and_writes_a_diff_image(renderer, asset, monkeypatch):
    monkeypatch.delenv("PEOPLETEX_REGEN_GOLDEN", raising=False)
    renderer.draw([(asset, FrameView(0), 6, 30)], background=(0.1, 0.15, 0.2, 1.0))
    img = renderer.read_rgba()
    img[0, 0, 0] += 5  # the scene's background, off by 5
    with pytest.raises(AssertionError, match=r"written to (\S+-diff\.png)") as info:
        compare_golden("scene", img)
    import re
    from pathlib import Path

    path = Path(re.search(r"written to (\S+-diff\.png)", str(info.value)).group(1))
    assert path.is_file()


def test_batched_decode_on_threads_matches_one_by_one_and_keeps_errors(gl, asset, tmp_path):
    from peopletex.runtime import texture_cache as tc

    cache = TextureCache(gl, asset, slots=8)
    try:
        frames = [4, 0, 3, 1, 2]  # a batch large enough for the thread pool, out of order
        assert len(frames) >= tc.PARALLEL_DECODE_MIN
        fast = cache._decode(frames)
        for f, img in zip(frames, fast):
            np.testing.assert_array_equal(img, np.asarray(asset.frame(f)))  # as decoded: no CPU work
    finally:
        cache.release()
    # A chunk that fails its checksum raises AssetError from the threaded path too.
    data = bytearray(asset.path.read_bytes())
    data[-3] ^= 0xFF  # inside the last frame's chunk
    bad = tmp_path / "bad.ptex"
    bad.write_bytes(bytes(data))
    with peopletex.load(bad, cache_frames=0) as broken:
        cache = TextureCache(gl, broken, slots=8)
        try:
            with pytest.raises(peopletex.AssetError):
                cache.prepare([0, 1, 2, 3, 4])
            assert cache.resident == ()  # nothing half-uploaded
        finally:
            cache.release()


def test_empty_frames_take_no_slot_when_draws_are_grouped(gl, asset):
    with Renderer(gl, (64, 64), cache_slots=2) as r:
        items = [DrawItem(asset, FrameView(f), 20 + 5 * k, 50) for k, f in enumerate([0, 5, 1, 5, 0])]
        stats = r.draw(items)
        assert stats.draw_calls == 1  # frames 0 and 1 fit two slots; the empty frame 5 needs none
        items.append(DrawItem(asset, FrameView(2), 40, 50))
        assert r.draw(items).draw_calls == 2


def test_frames_decoded_ahead_are_taken_by_the_draw_that_needs_them(gl, asset, tmp_path):
    from peopletex.runtime import texture_cache as tc

    cache = TextureCache(gl, asset, slots=4)
    try:
        assert cache.prefetch([1, 2, 5, 2]) == 2  # 5 is empty, 2 asked twice
        assert cache.stats.prefetched == 2
        layers = cache.prepare([1, 2, 3])
        assert cache.stats.prefetch_hits == 2 and cache.stats.misses == 3
        sw, sh = cache.slot_size
        data = np.frombuffer(cache.texture.read(alignment=1), np.uint8).reshape(cache.capacity, sh, sw, 4)
        for f in (1, 2, 3):  # the same pixels as decoded in the draw
            p = asset.placement(f)
            np.testing.assert_array_equal(data[layers[f], :p.h, :p.w], np.asarray(asset.frame(f)))
        assert cache.prefetch([1, 2]) == 0  # resident: nothing to do
        cache.prepare([1])
        assert cache.stats.hit_rate == 1 / 4
    finally:
        cache.release()
    # Past the limit the oldest waiting decode is dropped.
    cache = TextureCache(gl, asset, slots=4)
    try:
        old = tc.PREFETCH_LIMIT
        tc.PREFETCH_LIMIT = 2
        try:
            cache.prefetch([0, 1, 2])
        finally:
            tc.PREFETCH_LIMIT = old
        assert cache.stats.prefetch_dropped == 1
        cache.prepare([0, 1, 2])
        assert cache.stats.prefetch_hits == 2  # 1 and 2 waited; 0 was dropped and decoded in the draw
    finally:
        cache.release()
    # A frame that fails to decode ahead raises in the draw that needs it.
    data = bytearray(asset.path.read_bytes())
    data[-3] ^= 0xFF
    bad = tmp_path / "bad.ptex"
    bad.write_bytes(bytes(data))
    with peopletex.load(bad, cache_frames=0) as broken:
        cache = TextureCache(gl, broken, slots=8)
        try:
            last = broken.frame_count - 1
            while cache.is_empty(last):
                last -= 1
            cache.prefetch([last])
            with pytest.raises(peopletex.AssetError):
                cache.prepare([last])
            assert cache.resident == ()
        finally:
            cache.release()


def test_the_renderer_prefetches_each_frame_at_the_level_its_scale_draws_at(gl, asset):
    with Renderer(gl, (40, 32)) as r:
        assert r.prefetch(asset, [1, 2, 3], [1.0, 0.2, 0.2]) == 3
        assert r.prefetch(asset, [4], 0.3) == 1
        assert r.cache(asset, 0).stats.prefetched == 1 and r.cache(asset, 2).stats.prefetched == 2
        assert r.cache(asset, 1).stats.prefetched == 1
        r.draw([(asset, FrameView(2), 20, 30, 0.2), (asset, FrameView(3), 20, 30, 0.2)])
        assert r.cache(asset, 2).stats.prefetch_hits == 2
        with pytest.raises(RenderError, match="one per frame"):
            r.prefetch(asset, [1, 2], [1.0])


def test_the_cache_is_sized_in_bytes_and_says_how_full_it_is(gl, asset):
    sw, sh = 10, 18  # the asset's largest crop (test_cache_is_bounded...)
    cache = TextureCache(gl, asset, slots=8, max_bytes=3 * sw * sh * 4)
    try:
        assert cache.capacity == 3 and cache.nbytes == 3 * sw * sh * 4 and cache.fill == 0.0
        cache.prepare([0, 1])
        assert cache.fill == 2 / 3 and "67% of" in repr(cache)
    finally:
        cache.release()
    tiny = TextureCache(gl, asset, max_bytes=1)
    try:
        assert tiny.capacity == 2  # never fewer than a morph needs
    finally:
        tiny.release()
    with pytest.raises(RenderError, match="max_bytes"):
        TextureCache(gl, asset, max_bytes=0)
    with Renderer(gl, (32, 32), cache_bytes=4 * sw * sh * 4) as r:
        assert r.cache(asset).capacity == 4


def test_the_detail_level_switches_a_quarter_octave_past_each_halving():
    from peopletex.runtime.renderer import DETAIL_BIAS

    assert DETAIL_BIAS == 0.25
    for level in range(4):
        edge = 2.0 ** -(level + DETAIL_BIAS)  # the largest scale that reads this level
        assert detail_level(edge) == level and detail_level(edge * 1.001) == max(0, level - 1)
    assert detail_level(0.01) == 3 and detail_level(0.01, max_level=1) == 1


def test_a_detail_bias_moves_where_levels_switch(gl, asset):
    # at scale 0.45 (log2(1 / 0.45) = 1.15) the default bias reads level 0, a bias of 0 level 1
    with Renderer(gl, (40, 32), detail_bias=0.0) as coarse, Renderer(gl, (40, 32), detail_bias=1.0) as fine:
        coarse.draw([(asset, FrameView(2), 20, 30, 0.45)])
        fine.draw([(asset, FrameView(2), 20, 30, 0.45)])
        assert coarse.cache(asset, 1).stats.uploads == 1 and coarse.cache(asset, 0).stats.uploads == 0
        assert fine.cache(asset, 0).stats.uploads == 1 and fine.cache(asset, 1).stats.uploads == 0
    assert detail_level(0.45) == 0 and detail_level(0.45, bias=0.0) == 1 and detail_level(0.45, bias=-1.0) == 2
    with pytest.raises(RenderError, match="detail_bias"):
        Renderer(gl, (8, 8), detail_bias=float("nan"))
