"""The batched renderer: one instanced draw per run of an asset's detail level, morphs among the
frames, held to the pictures the one-draw-per-morph renderer made (golden images written by it)
and to the numpy reference."""

from __future__ import annotations

import numpy as np
import pytest
from test_renderer_support import compare_golden, person, write_asset

import reference_morph as mr
from peopletex.runtime.renderer import DrawItem, Renderer, detail_level
from peopletex.runtime.views import FrameView, MorphView

EMPTY = np.zeros((0, 0, 4), np.uint8)
SIZE = (56, 44)


@pytest.fixture
def asset(tmp_path):
    # seven frames of different sizes and places in the source; frame 6 is empty
    frames = []
    for i in range(6):
        h, w = 14 + 3 * i, 8 + 2 * i
        x, y = 2 + 3 * i, 44 - h - (i % 3)
        frames.append((person(h, w, 30 + i), x, y, float(x + w / 2 + 0.25 * (i % 2)), float(y + h)))
    frames.append((EMPTY, 0, 0, 0.0, 0.0))
    a = write_asset(tmp_path, frames)
    yield a
    a.close()


@pytest.fixture
def other(tmp_path):
    frames = [(person(18 + 2 * i, 12 + i, 50 + i, soft=False), 4 * i, 10, float(4 * i + 6), 28.0 + 2 * i)
              for i in range(3)]
    a = write_asset(tmp_path, frames)
    yield a
    a.close()


def box_lines(asset, fa, fb):
    """The four bounding-box edges of each frame, paired (the baker's lines)."""
    rows = []
    for edge in range(4):
        row = []
        for f in (fa, fb):
            x, y, w, h = (float(v) for v in asset.placements[f])
            corners = [(x, y, x + w, y), (x + w, y, x + w, y + h), (x, y + h, x + w, y + h), (x, y, x, y + h)]
            row.extend(corners[edge])
        rows.append(row)
    return np.array(rows, np.float32)


def random_lines(rng, asset, fa, fb, n):
    """``n`` pairs: the box edges, then slanted lines a few pixels off them (more than the flat inputs hold
    once n passes 4)."""
    box = box_lines(asset, fa, fb)
    rows = [box[k % 4] + rng.uniform(-2, 2, 8) * (k >= 4) for k in range(n)]
    return np.array(rows, np.float32).reshape(n, 8)


def overlapping_scene(asset, n, seed, scales=(0.8, 1.0, 1.3), morph_share=0.4, lines=(0, 2, 4, 6),
                      extra_asset=None):
    """``n`` sprites crowded on a small target (they overlap), some in morphs (t strictly inside,
    and at 0 and 1), some mirrored, a morph with an empty frame among them."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        a = asset if extra_asset is None or k % 3 else extra_asset
        frames = len(a.placements)
        x, y = float(rng.uniform(6, SIZE[0] - 6)), float(rng.uniform(18, SIZE[1]))
        scale, flip = float(rng.choice(scales)), bool(rng.integers(0, 2))
        if a is asset and rng.uniform() < morph_share:
            fa, fb = (int(v) for v in rng.integers(0, 6, 2))
            if k % 11 == 5:
                fb = 6  # empty
            t = float(rng.choice([0.0, 1.0, *rng.uniform(0.05, 0.95, 6)]))
            nl = int(rng.choice(lines))
            ln = random_lines(rng, asset, fa, min(fb, 5), nl)
            view = MorphView(fa, fb, t, ln, mirrored=bool(rng.integers(0, 2)), mirror_b=bool(k % 4 == 1))
        else:
            view = FrameView(int(rng.integers(0, frames)), mirrored=bool(rng.integers(0, 2)))
        out.append(DrawItem(a, view, x, y, scale, flip))
    return out


SCENES = {
    # name: (n, seed, scales, morph share, line counts, two assets, cache slots)
    "batch_dense": (40, 1, (0.8, 1.0, 1.3), 0.4, (0, 2, 4), False, None),
    "batch_levels": (36, 2, (0.3, 0.45, 1.0, 1.6), 0.35, (1, 4), False, None),
    "batch_many_lines": (24, 3, (1.0, 1.2), 0.6, (5, 6, 8), False, None),
    "batch_two_assets": (36, 4, (0.7, 1.0), 0.4, (0, 4), True, None),
    "batch_small_cache": (30, 5, (1.0,), 0.3, (2, 4), False, 3),
}


def draw_scene(gl, asset, other, name):
    n, seed, scales, share, lines, two, slots = SCENES[name]
    items = overlapping_scene(asset, n, seed, scales, share, lines, other if two else None)
    with Renderer(gl, SIZE, cache_slots=slots) as r:
        stats = r.draw(items, background=(0.15, 0.2, 0.25, 0.9))
        return r.read_rgba(premultiplied=True), stats, items


@pytest.mark.parametrize("name", list(SCENES))
def test_the_picture_is_the_one_morph_a_draw_renderers(gl, asset, other, name):
    img, stats, items = draw_scene(gl, asset, other, name)
    assert (img[..., 3] > 0).mean() > 0.2  # the scene covers the target
    compare_golden(name, img, atol=0)


def test_a_crowd_is_one_or_two_draw_calls_and_the_picture_of_drawing_its_items_one_by_one(gl, asset):
    items = overlapping_scene(asset, 160, 7, scales=(0.8, 1.0), morph_share=0.15, lines=(0, 2, 4, 6))
    morphs = sum(isinstance(it.view, MorphView) and 0 < it.view.t < 1 for it in items)
    assert morphs >= 15
    with Renderer(gl, SIZE) as r:
        stats = r.draw(items, background=(0.1, 0.1, 0.1, 1.0))
        # one run; the still frames before the first morph may go first, in the still-frame program
        assert stats.draw_calls <= 2 and stats.sprites == sum(
            not (isinstance(it.view, FrameView) and it.view.frame == 6) for it in items) - sum(
            isinstance(it.view, MorphView) and it.view.frame_a == 6 and (it.view.frame_b == 6 or it.view.t <= 0)
            for it in items)
        together = r.read_rgba(premultiplied=True)
        r.draw([], background=(0.1, 0.1, 0.1, 1.0))
        for it in items:
            r.draw([it], background=None)
        np.testing.assert_array_equal(together, r.read_rgba(premultiplied=True))


def test_runs_change_draw_call_where_the_detail_level_changes(gl, asset, monkeypatch):
    import peopletex.runtime.renderer as renderer_module

    items = sorted(overlapping_scene(asset, 60, 8, scales=(0.2, 0.3, 1.0), morph_share=0.2), key=lambda it: it.scale)
    levels = [detail_level(it.scale) for it in items]
    with Renderer(gl, SIZE) as r:
        assert len(set(levels)) == 3 <= r.draw(items).draw_calls <= 6  # a run may draw its early stills first
        monkeypatch.setattr(renderer_module, "SPLIT_CHECK_PAIRS", 0)  # runs kept whole
        assert r.draw(items).draw_calls == 3
        shuffled = items[::2] + items[1::2]
        changes = 1 + sum(detail_level(a.scale) != detail_level(b.scale) for a, b in zip(shuffled, shuffled[1:]))
        assert r.draw(shuffled).draw_calls == changes


def test_a_bad_item_is_refused_before_anything_is_drawn(gl, asset):
    from peopletex.errors import AssetError, RenderError

    items = overlapping_scene(asset, 12, 9)
    with Renderer(gl, SIZE) as r:
        r.draw(items, background=(0.2, 0.2, 0.2, 1.0))
        before = r.read_rgba(premultiplied=True)
        nan_lines = box_lines(asset, 0, 1)
        nan_lines[2, 3] = np.nan
        bad = [
            (DrawItem(asset, MorphView(0, 1, 0.5, nan_lines), 20, 30), AssetError, "non-finite"),
            (DrawItem(asset, MorphView(0, 1, 0.5, np.zeros((65, 8), np.float32)), 20, 30), AssetError, "at most 64"),
            (DrawItem(asset, MorphView(0, 1, 1.5, nan_lines), 20, 30), RenderError, r"draw item 12: morph weight t"),
            (DrawItem(asset, FrameView(9), 20, 30), AssetError, r"draw item 12: frame 9 is not in the asset"),
            (DrawItem(asset, MorphView(0, 9, 0.0, nan_lines[:0]), 20, 30), AssetError, "frame 9 is not in the asset"),
            (DrawItem(asset, FrameView(0), float("inf"), 30), RenderError, r"draw item 12: x must be a finite number"),
            (DrawItem(asset, FrameView(0), "3", 30), RenderError, r"draw item 12: x must be a finite number"),
            (DrawItem(asset, FrameView(0), 3, 30, -1.0), RenderError, r"draw item 12: scale must be > 0"),
            (DrawItem(asset, MorphView(0, 1, 0.5, np.zeros((3, 7), np.float32)), 20, 30), AssetError, r"shape \(L, 8\)"),
        ]
        for item, error, message in bad:
            with pytest.raises(error, match=message):
                r.draw(items + [item], background=None)
            np.testing.assert_array_equal(r.read_rgba(premultiplied=True), before)
        # lines as nested lists and empty lines of any shape are taken
        r.draw([(asset, MorphView(0, 1, 0.5, box_lines(asset, 0, 1).tolist()), 20, 30),
                (asset, MorphView(0, 1, 0.5, np.zeros(0, np.float32)), 30, 30)])


def test_the_morphs_set_up_together_is_the_one_morph_set_up(gl):
    # morph_setup (all morphs of a draw in numpy) against the renderer's plain-float helpers,
    # one morph at a time as the renderer drew them one draw each: usable pairs, constants, quads.
    from peopletex.runtime.morph_geometry import morph_setup, stack_lines
    from peopletex.runtime.renderer import line_constants, morph_support, placed_pairs

    rng = np.random.default_rng(11)
    m = 60
    lines = []
    for k in range(m):
        n = int(rng.integers(0, 7))
        ln = rng.uniform(-20, 80, (n, 8))
        if n and k % 3 == 0:
            ln[0, 2:4] = ln[0, 0:2]  # a point in frame a
        if n and k % 5 == 0:
            ln[-1, 4:8] = ln[-1, [2, 3, 0, 1]] + (2.0, 1.0, 2.0, 1.0)  # the blend at t = 0.5 is a point
        lines.append(ln.astype(np.float32))
    feet_a, feet_b = rng.uniform(10, 60, (m, 2)), rng.uniform(10, 60, (m, 2))
    t = np.where(np.arange(m) % 5 == 0, 0.5, rng.uniform(0.05, 0.95, m))
    box_a = np.concatenate([rng.uniform(-30, -5, (m, 2)), rng.uniform(3, 30, (m, 2))], axis=1)
    box_b = np.concatenate([rng.uniform(-30, -5, (m, 2)), rng.uniform(3, 30, (m, 2))], axis=1)
    box_a[7] = np.nan  # frame a without a crop
    box_b[8] = np.nan
    texel = rng.choice([1.0, 2.0, 4.0], m)
    rows, owner = stack_lines(lines, np.zeros(m, int), np.ones(m, int))
    got = morph_setup(rows, owner, feet_a, feet_b, t, box_a, box_b, texel, 0.25, 0.5)
    for k in range(m):
        rel_a, rel_b, mid = placed_pairs(lines[k].astype(np.float64).tolist(), tuple(feet_a[k]), tuple(feet_b[k]),
                                         float(t[k]))
        assert got.count[k] == len(mid)
        framed = [(w, tuple(b)) for w, b in (("a", box_a[k]), ("b", box_b[k])) if np.isfinite(b).all()]
        x0 = min([b[0] for _, b in framed] + [v for q in mid for v in q[0::2]])
        y0 = min([b[1] for _, b in framed] + [v for q in mid for v in q[1::2]])
        x1 = max([b[2] for _, b in framed] + [v for q in mid for v in q[0::2]])
        y1 = max([b[3] for _, b in framed] + [v for q in mid for v in q[1::2]])
        g = 1.0 + 0.25 * max(x1 - x0, y1 - y0)
        want = morph_support((x0 - g, y0 - g, x1 + g, y1 + g), framed, rel_a, rel_b, mid, float(texel[k]))
        np.testing.assert_allclose(got.rect[k], want, rtol=0, atol=1e-9)
        c = got.constants[got.first[k]: got.first[k] + got.count[k]].ravel()
        np.testing.assert_allclose(c, line_constants(mid, rel_a, rel_b, 0.5), rtol=1e-12, atol=1e-12)


def test_the_caches_lru_arrays_keep_the_order_a_plain_lru_keeps(gl, tmp_path):
    # TextureCache holds its LRU in arrays; a plain OrderedDict LRU (hits moved to the young end in
    # the order asked, then the misses taking free slots lowest first, then the oldest frames' slots)
    # is the reference, over random batches.
    from collections import OrderedDict

    from peopletex.errors import RenderError
    from peopletex.runtime.texture_cache import TextureCache

    frames = [(person(6, 4, i), 0, 0, 2.0, 6.0) for i in range(12)] + [(EMPTY, 0, 0, 0.0, 0.0)]
    a = write_asset(tmp_path, frames)
    cache = TextureCache(gl, a, slots=5)
    rng = np.random.default_rng(2)
    lru: OrderedDict[int, int] = OrderedDict()
    free = list(range(4, -1, -1))
    evictions = 0
    try:
        for _ in range(60):
            batch = [int(f) for f in rng.integers(0, 13, int(rng.integers(1, 9)))]
            wanted = list(dict.fromkeys(batch))
            assert cache.distinct_frames(np.array(batch)).tolist() == wanted  # each once, first asked first
            live = [f for f in wanted if f != 12]
            if len(live) > 5:
                with pytest.raises(RenderError, match="distinct frames"):
                    cache.prepare(batch)
                continue
            got = cache.prepare(batch)
            missing = []
            for f in live:
                if f in lru:
                    lru.move_to_end(f)
                else:
                    missing.append(f)
            for f in missing:
                if free:
                    lru[f] = free.pop()
                else:
                    _, slot = lru.popitem(last=False)
                    lru[f] = slot
                    evictions += 1
            assert tuple(cache.resident) == tuple(lru)
            assert {f: cache.slot_of(f) for f in lru} == dict(lru)
            assert got == {f: (0 if f == 12 else lru[f]) for f in wanted}
        assert cache.stats.evictions == evictions
        sw, sh = cache.slot_size
        data = np.frombuffer(cache.texture.read(alignment=1), np.uint8).reshape(cache.capacity, sh, sw, 4)
        for f, slot in lru.items():
            np.testing.assert_array_equal(data[slot, :6, :4], np.asarray(a.frame(f)))
    finally:
        cache.release()
        a.close()


def test_the_plans_unique_is_numpys():
    from peopletex.runtime.renderer import _unique

    rng = np.random.default_rng(5)
    for size in (1, 2, 7, 40, 300):
        for top in (1, 3, 50, 10_000):
            values = rng.integers(0, top, size)
            for got, want in zip(_unique(values), np.unique(values, return_index=True, return_inverse=True)):
                np.testing.assert_array_equal(got, want)


def reference_split(kinds, boxes):
    """The items that must follow the morphs (the morphs, and whatever overlaps one of those earlier
    in the list), one item at a time in list order."""
    rest = []
    for j in range(len(kinds)):
        b = boxes[j]
        if kinds[j] or any(boxes[i][0] < b[2] and b[0] < boxes[i][2] and boxes[i][1] < b[3] and b[1] < boxes[i][3]
                           for i in rest):
            rest.append(j)
    return [j for j in range(len(kinds)) if j not in rest], rest


def test_still_frames_no_morph_reaches_are_drawn_first_and_the_picture_stays(gl, asset, monkeypatch):
    # A row of sprites, each overlapping the next: 0 still, 1 morph, 2 still over 1, 3 still over 2
    # only, then apart from them 4 and 5. 2 and 3 must follow the morph (3 through 2); 0, 4 and 5
    # may go first.
    import peopletex.runtime.renderer as renderer_module
    from peopletex.runtime.draw_batch import item_columns

    lines = box_lines(asset, 1, 2)
    views = [FrameView(0), MorphView(1, 2, 0.5, lines), FrameView(3), FrameView(4), FrameView(2), FrameView(1)]
    xs = [4.0, 11.0, 18.0, 26.0, 42.0, 50.0]
    items = [DrawItem(asset, v, x, 40.0, 0.5) for v, x in zip(views, xs)]
    with Renderer(gl, SIZE) as r:
        plan = r._plan(item_columns(items))
        from peopletex.runtime.renderer import _target_boxes

        b = _target_boxes(plan.floats, plan.ints, plan.texel)
        early, rest = reference_split([isinstance(v, MorphView) for v in views], b.tolist())
        assert early == [0, 4, 5] and rest == [1, 2, 3]
        assert b[3, 0] > b[1, 2] and b[3, 0] < b[2, 2]  # 3 overlaps 2, not the morph
        parts = r._split_run(plan, 0, len(items))
        assert [p.tolist() for p in parts] == [early, rest]
        stats = r.draw(items, background=(0.3, 0.3, 0.3, 1.0))
        assert stats.draw_calls == 2
        split = r.read_rgba(premultiplied=True)
        monkeypatch.setattr(renderer_module, "SPLIT_CHECK_PAIRS", 0)
        assert r.draw(items, background=(0.3, 0.3, 0.3, 1.0)).draw_calls == 1
        np.testing.assert_array_equal(split, r.read_rgba(premultiplied=True))
        r.draw([], background=(0.3, 0.3, 0.3, 1.0))
        for it in items:
            r.draw([it], background=None)
        np.testing.assert_array_equal(split, r.read_rgba(premultiplied=True))
        # a morph's reach that does not settle in the steps allowed keeps the run whole
        monkeypatch.setattr(renderer_module, "SPLIT_CHECK_PAIRS", 10**6)
        monkeypatch.setattr(renderer_module, "SPLIT_CHECK_STEPS", 1)
        assert [p.tolist() for p in r._split_run(plan, 0, len(items))] == [list(range(6))]


def test_the_split_of_random_crowds_is_the_one_item_at_a_time_closure(gl, asset):
    from peopletex.runtime.draw_batch import item_columns

    with Renderer(gl, SIZE) as r:
        for seed in range(6):
            items = overlapping_scene(asset, 30, 20 + seed, scales=(0.3, 0.4), morph_share=0.2)
            items = [it for it in items if detail_level(it.scale) == 1]
            plan = r._plan(item_columns(items))
            if plan is None or len(plan.runs) != 1:
                continue
            from peopletex.runtime.renderer import _target_boxes

            kinds = (plan.ints[:, 6] >= 0).tolist()
            early, rest = reference_split(kinds, _target_boxes(plan.floats, plan.ints, plan.texel).tolist())
            parts = [p.tolist() for p in r._split_run(plan, 0, len(kinds))]
            if parts != [list(range(len(kinds)))]:  # split: exactly the closure
                assert parts == [early, rest]
            else:  # kept whole: nothing to split, or the reach took more steps than allowed
                assert not early or not rest or len(rest) - sum(kinds) > 0


def read_only(items):
    """The items with their morphs' lines read-only arrays, as a sprite's are: the renderer keeps such
    morphs' quads and pairs from frame to frame."""
    out = []
    for it in items:
        v = it.view
        if isinstance(v, MorphView):
            ln = np.array(v.lines, np.float32)
            ln.flags.writeable = False
            v = MorphView(v.frame_a, v.frame_b, v.t, ln, v.mirrored, v.mirror_b)
        out.append(it._replace(view=v))
    return out


def kept_morphs(r):
    return sum(len(t.count) for t in r._templates.values())


@pytest.mark.parametrize("name", list(SCENES))
def test_kept_morphs_draw_the_golden_pictures_frame_after_frame(gl, asset, other, name):
    n, seed, scales, share, lines, two, slots = SCENES[name]
    items = read_only(overlapping_scene(asset, n, seed, scales, share, lines, other if two else None))
    with Renderer(gl, SIZE, cache_slots=slots) as r:
        for frame in range(3):
            r.draw(items, background=(0.15, 0.2, 0.25, 0.9))
            compare_golden(name, r.read_rgba(premultiplied=True), atol=0)
            if frame == 0:
                assert kept_morphs(r) == 0  # views drawn once are not kept
            if frame == 1:
                kept = kept_morphs(r)
                assert kept > 0  # drawn again: kept
        assert kept_morphs(r) == kept  # nothing new after that


def test_kept_new_and_changing_morphs_draw_as_a_fresh_renderer_draws_them(gl, asset, monkeypatch):
    # Frames of a crowd whose views recur (kept morphs), with new views, a morph whose lines are a
    # writable array changed in place between frames (never kept), the line store and the view table
    # running full, and a changed margin: every frame the picture of a renderer drawing it first.
    rng = np.random.default_rng(5)
    base = read_only(overlapping_scene(asset, 50, 12, morph_share=0.5, lines=(2, 4, 6)))
    live = box_lines(asset, 1, 2)
    changing = MorphView(1, 2, 0.4, live)  # one view, its lines changed in place frame by frame
    forgot = []
    with Renderer(gl, SIZE) as r:
        forget = r._forget_morphs
        monkeypatch.setattr(r, "_forget_morphs", lambda: (forgot.append(r._store.kept), forget()))
        for frame in range(9):
            items = [base[i] for i in sorted(rng.permutation(len(base))[:35].tolist())]
            items += read_only(overlapping_scene(asset, 4, 100 + frame, morph_share=1.0))
            live[:, 1] += 0.75  # in place: the same array, other lines
            items.append(DrawItem(asset, changing, 28.0, 40.0, 1.0, frame % 2 == 1))
            if frame == 3:
                r._store.limit = r._store.kept + 8  # full in the next frames: begun again
            if frame == 5:
                r._store.limit = 2  # not even one frame's: none kept
            if frame == 6:
                r._store.limit = 1 << 16
                r._views.limit = 60  # the views table begins again
            if frame == 8:
                r.morph_margin = 0.5
            r.draw(items, background=(0.2, 0.2, 0.2, 1.0))
            got = r.read_rgba(premultiplied=True)
            with Renderer(gl, SIZE, morph_margin=r.morph_margin) as fresh:
                fresh.draw(items, background=(0.2, 0.2, 0.2, 1.0))
                np.testing.assert_array_equal(got, fresh.read_rgba(premultiplied=True), err_msg=f"frame {frame}")
            if frame in (2, 7):
                assert kept_morphs(r) > 0
        assert r._views.generation >= 1 and len(forgot) >= 3 and any(forgot)


def test_views_made_afresh_every_frame_draw_as_a_fresh_renderer_draws_them(gl, asset):
    # Views made anew for each draw (as a caller without sprites may): mostly read without the view
    # table, one such draw in FRESH_ADDED adding them; every frame the picture of a first draw.
    from peopletex.runtime.draw_batch import FRESH_ADDED

    with Renderer(gl, SIZE) as r:
        for frame in range(FRESH_ADDED + 2):
            items = read_only(overlapping_scene(asset, 30, 40 + frame % 2, morph_share=0.4))
            r.draw(items, background=(0.2, 0.2, 0.2, 1.0))
            got = r.read_rgba(premultiplied=True)
            with Renderer(gl, SIZE) as fresh:
                fresh.draw(items, background=(0.2, 0.2, 0.2, 1.0))
                np.testing.assert_array_equal(got, fresh.read_rgba(premultiplied=True), err_msg=f"frame {frame}")
        assert len(r._views) == 2 * 30  # added in the first and the (FRESH_ADDED + 1)-th draw only


def test_the_batched_morph_setup_is_the_plain_one_to_the_bit():
    # morph_batch.morph_setup (every corner and frame at once) against morph_geometry.morph_setup
    # (a call per corner and frame): the same operations, so the same bits, on morphs with points
    # among their lines, no lines, frames without a crop and margins of their own.
    from peopletex.runtime import morph_batch, morph_geometry
    from peopletex.runtime.morph_geometry import stack_lines

    rng = np.random.default_rng(23)
    for m, margin, p in ((1, 0.25, 0.5), (9, 0.0, 1.0), (70, 0.5, 0.0), (4, 0.25, 0.5)):
        lines = []
        for k in range(m):
            n = int(rng.integers(0, 9))
            ln = rng.uniform(-40, 90, (n, 8))
            if n and k % 3 == 1:
                ln[0, 2:4] = ln[0, 0:2]  # a point in frame a: left out
            if n > 1 and k % 4 == 2:
                ln[1, 4:8] = ln[1, [2, 3, 0, 1]] + (1.5, -1.0, 1.5, -1.0)  # its blend at t = 0.5 is a point
            lines.append(ln.astype(np.float32))
        feet_a, feet_b = rng.uniform(-5, 60, (m, 2)), rng.uniform(-5, 60, (m, 2))
        t = np.where(np.arange(m) % 4 == 2, 0.5, rng.uniform(0.02, 0.98, m))
        box_a = np.concatenate([rng.uniform(-30, -3, (m, 2)), rng.uniform(2, 40, (m, 2))], axis=1)
        box_b = np.concatenate([rng.uniform(-30, -3, (m, 2)), rng.uniform(2, 40, (m, 2))], axis=1)
        if m > 2:
            box_a[1] = np.nan  # frame a without a crop
            box_b[2] = np.nan
        texel = rng.choice([1.0, 2.0, 8.0], m)
        rows, owner = stack_lines(lines, np.zeros(m, int), np.ones(m, int))
        want = morph_geometry.morph_setup(rows, owner, feet_a, feet_b, t, box_a, box_b, texel, margin, p)
        got = morph_batch.morph_setup(rows, owner, feet_a, feet_b, t, box_a, box_b, texel, margin, p)
        assert got.count.sum() < len(rows) or m == 1  # some pairs left out
        for name, g, w in zip(want._fields, got, want):
            assert g.dtype == w.dtype and g.shape == w.shape and g.tobytes() == w.tobytes(), name


def test_few_new_views_read_in_plain_python_as_numpy_reads_them():
    from peopletex.runtime.draw_batch import read_few_views, read_views

    ro = np.arange(16, dtype=np.float32).reshape(2, 8)
    ro.flags.writeable = False
    rw = np.zeros((3, 8), np.float32)
    views = [FrameView(3), FrameView(0, True), MorphView(1, 2, 0.25, ro), MorphView(1, 2, 0.0, ro, True, True),
             MorphView(4, 5, 1.0, rw, True, True), MorphView(4, 5, 1.0, ro, False, True),
             MorphView(0, 3, 0.75, rw, False, True), MorphView(2, 2, 0.5, [[0.0] * 8], True, False)]
    got, got_lines = read_few_views(views)
    want, want_lines = read_views(views, views)
    assert set(got) == set(want)
    for name in want:
        np.testing.assert_array_equal(np.array(got[name], want[name].dtype), want[name], err_msg=name)
    assert all(a is b for a, b in zip(got_lines, want_lines)) and len(got_lines) == len(views)
    # other types of values: left to numpy (which reads or refuses them)
    for odd in (FrameView(np.int64(2)), FrameView(2, np.bool_(True)), MorphView(1, 2, np.float64(0.5), ro),
                MorphView(1, 2, 1.5, ro), MorphView(1, 2, float("nan"), ro), "a view"):
        assert read_few_views(views[:2] + [odd]) is None


def _listed(items):
    """A DrawList of ``items``, their columns carried."""
    from peopletex.runtime.draw_batch import DrawList, carry

    columns = list(zip(*items))
    dl = DrawList(items, carry(list(columns[0]), list(columns[1]), columns[2], columns[3], columns[4], columns[5]))
    assert dl.carried() is not None
    return dl


def test_a_draw_lists_carried_columns_are_the_ones_its_items_make(gl, asset):
    from peopletex.runtime.draw_batch import DrawList, ViewTable, carry, item_columns

    items = read_only(overlapping_scene(asset, 40, 13, morph_share=0.4))
    got, want = item_columns(_listed(items), ViewTable()), item_columns(list(items), ViewTable())
    for name in ("x", "y", "scale", "flip", "asset", "morph", "frame_a", "frame_b", "t", "mirrored", "mirror_b",
                 "view"):
        g, w = getattr(got, name), getattr(want, name)
        assert g.dtype == w.dtype and g.tobytes() == w.tobytes(), name
    assert got.assets == want.assets and all(a is b for a, b in zip(got.lines, want.lines))
    # one scale and flip for all, as Sprite.draw_items takes them
    views = [it.view for it in items]
    one = carry([asset] * 40, views, [1.0] * 40, [2.0] * 40, 0.5, True)
    assert one.scale.tolist() == [0.5] * 40 and one.flip.all()
    # values a draw refuses (or reads one by one) are not carried
    for xs, scale, flip in (([float("nan")] + [1.0] * 39, 1.0, False), ([1.0] * 40, 0.0, False),
                            (["1"] * 40, 1.0, False), ([1.0] * 40, 1.0, 1), ([1.0] * 40, [1.0] * 39, False),
                            ([1.0] * 40, 1.0, [True] * 39), (iter([1.0] * 40), 1.0, False)):
        assert carry([asset] * 40, views, xs, [1.0] * 40, scale, flip) is None
    # flags of other types: read as item_columns reads them
    for flip in ([0, 1] * 20, np.array([0, 1] * 20), np.array([0, 3] * 20, np.uint8), [0.0, 2.5] * 20, ["", "x"] * 20):
        flags = carry([asset] * 40, views, [1.0] * 40, [1.0] * 40, 1.0, flip).flip
        assert flags.dtype == bool and flags.tolist() == [False, True] * 20, flip
    assert DrawList(items).carried() is None


def test_a_draw_list_draws_from_its_columns_until_it_changes(gl, asset):
    # An unchanged DrawList draws from its carried columns (here made for other places, to show it);
    # once changed, by any of its methods or by list's own, it draws its items as a plain list does.
    from peopletex.runtime.draw_batch import DrawList, carry

    items = read_only(overlapping_scene(asset, 40, 14, morph_share=0.4))
    extra = items[7]._replace(x=items[7].x + 3.0)
    moved = [it._replace(x=it.x + 5.0) for it in items]
    bg = (0.2, 0.2, 0.2, 1.0)
    with Renderer(gl, SIZE) as r, Renderer(gl, SIZE) as plain:
        c = _listed(moved).carried()
        r.draw(DrawList(items, c), background=bg)  # the items' columns say: moved
        plain.draw(moved, background=bg)
        np.testing.assert_array_equal(r.read_rgba(premultiplied=True), plain.read_rgba(premultiplied=True))
        changes = {
            "append": lambda dl: dl.append(extra), "setitem": lambda dl: dl.__setitem__(3, extra),
            "slice": lambda dl: dl.__setitem__(slice(0, 2), [extra]), "delitem": lambda dl: dl.__delitem__(5),
            "iadd": lambda dl: dl.__iadd__([extra]), "imul": lambda dl: dl.__imul__(2),
            "extend": lambda dl: dl.extend([extra, extra]), "insert": lambda dl: dl.insert(0, extra),
            "pop": lambda dl: dl.pop(), "remove": lambda dl: dl.remove(dl[9]), "clear": lambda dl: dl.clear(),
            "sort": lambda dl: dl.sort(key=lambda it: it.y), "reverse": lambda dl: dl.reverse(),
            "list.__setitem__": lambda dl: list.__setitem__(dl, 3, extra),
            "list.append": lambda dl: list.append(dl, extra), "list.reverse": lambda dl: list.reverse(dl),
        }
        for name, change in changes.items():
            dl = DrawList(items, c)
            change(dl)
            assert dl.carried() is None, name
            r.draw(dl, background=bg)
            plain.draw(list(dl), background=bg)
            np.testing.assert_array_equal(r.read_rgba(premultiplied=True), plain.read_rgba(premultiplied=True),
                                          err_msg=name)
