"""runtime.crowd.Crowd: the same states and pictures as its sprites updated and drawn one by one."""

from __future__ import annotations

import numpy as np
import pytest

from peopletex.runtime.crowd import Crowd
from peopletex.runtime.draw_batch import DrawItem, DrawList, ViewTable, carry, item_columns
from peopletex.runtime.renderer import Renderer
from peopletex.runtime.sprite import Sprite, SpriteError

from asset_builders import tiny_asset


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    return tiny_asset(tmp_path_factory.mktemp("tiny"))


@pytest.fixture(scope="module")
def walking(tmp_path_factory):
    n = 40  # the test asset with root motion
    rm = np.stack([0.5 + np.arange(n) % 7, -0.25 * (np.arange(n) % 3)], axis=1).astype(np.float32)
    return tiny_asset(tmp_path_factory.mktemp("walking"), root_motion=rm)


def sprites_of(assets, n=30):
    """Sprites in every mode the step has (random, idle, actions queued, turning, faster, paused,
    handled), of the assets in turn."""
    out = []
    for k in range(n):
        s = Sprite(assets[k % len(assets)], seed=k, random=k % 3 != 0, time_scale=(1.0, 1.5, 0.75)[k % 3],
                   morph_frames=1 + k % 3)
        if k % 4 == 1:
            s.perform("wave")
            s.perform("kick", queue=True)
        if k % 5 == 2:
            s.face(-1)
        if k % 7 == 3:
            s.pause()
        if k % 6 == 4:
            s.on_event = lambda ev: None
        out.append(s)
    return out


def state(s):
    return (s.get_state(), s.current, s.time, s.root_motion, s.poll_events(), s.events_dropped)


def one_by_one_items(sprites, xs, ys, scale, flips):
    return [DrawItem(s.asset, s.current, x, y, scale, f) for s, x, y, f in zip(sprites, xs, ys, flips)]


@pytest.mark.parametrize("dt", [1 / 60, 1 / 30, 0.37, "mixed"])
def test_a_crowd_plays_as_its_sprites_updated_one_by_one(tiny, walking, dt):
    rng = np.random.default_rng(7)
    one = sprites_of([tiny, walking])
    crowd = Crowd(sprites_of([tiny, walking]))
    mine = crowd.sprites
    xs = [float(v) for v in rng.uniform(0, 90, len(one))]
    ys = [float(v) for v in rng.uniform(0, 60, len(one))]
    flips = [bool(v) for v in rng.integers(0, 2, len(one))]
    seen = set()
    for frame in range(90):
        if frame in (23, 61):  # commands mid-play, the same on both
            for group in (one, mine):
                group[3].perform("wave", queue=True)
                group[10].face(-group[10].facing)
                group[13].random = not group[13].random
                group[7].resume()
                group[8].pause()
        step = float(rng.choice([0.0, 1 / 60, 0.05, 0.4])) if dt == "mixed" else dt
        for s in one:
            s.update(step)
        crowd.update(step)
        assert [state(s) for s in mine] == [state(s) for s in one], frame
        got = crowd.draw_items(xs, ys, 0.5, flips)
        assert type(got) is DrawList and got.carried() is not None
        assert got == one_by_one_items(one, xs, ys, 0.5, flips), frame
        seen |= {type(i.view).__name__ for i in got}
    assert seen == {"FrameView", "MorphView"}


def test_a_crowd_draws_the_picture_of_its_sprites_drawn_one_by_one(gl, tiny, walking):
    rng = np.random.default_rng(3)
    one = sprites_of([tiny, walking], 40)
    crowd = Crowd(sprites_of([tiny, walking], 40))
    xs = [float(v) for v in rng.uniform(10, 110, 40)]
    ys = [float(v) for v in rng.uniform(20, 80, 40)]
    flips = [bool(v) for v in rng.integers(0, 2, 40)]
    a, b = Renderer(gl, size=(120, 90)), Renderer(gl, size=(120, 90))
    try:
        morphs = 0
        for frame in range(12):
            for s in one:
                s.update(0.1)
            crowd.update(0.1)
            items = crowd.draw_items(xs, ys, 0.75, flips)
            morphs += sum(type(i.view).__name__ == "MorphView" for i in items)
            a.draw(items, background=(0.2, 0.3, 0.4, 1.0))
            b.draw(one_by_one_items(one, xs, ys, 0.75, flips), background=(0.2, 0.3, 0.4, 1.0))
            assert a.last_stats.draw_calls == b.last_stats.draw_calls
            assert np.array_equal(a.read_rgba(), b.read_rgba()), frame
        assert morphs > 0
    finally:
        a.release()
        b.release()


def test_a_crowds_items_carry_the_columns_of_a_plain_list(tiny, walking):
    crowd = Crowd(sprites_of([tiny, walking, tiny], 12))
    xs, ys = np.linspace(0.0, 90.0, 12), [float(k) for k in range(12)]
    scales = [0.25 + 0.05 * k for k in range(12)]
    for _ in range(5):
        crowd.update(0.1)
        got = crowd.draw_items(xs, ys, scales, True)
        carried, plain = item_columns(got, ViewTable()), item_columns(list(got), ViewTable())
        assert carried.assets == plain.assets == [tiny, walking]
        for name in ("x", "y", "scale", "flip", "asset", "morph", "frame_a", "frame_b", "t", "mirrored", "view"):
            x, y = getattr(carried, name), getattr(plain, name)
            assert x.dtype == y.dtype and x.tobytes() == y.tobytes(), name
    assert Crowd([]).draw_items([], []) == []
    with pytest.raises(SpriteError, match="ys has 11 values for 12 sprites"):
        crowd.draw_items(xs, ys[:11])


def test_carry_takes_the_asset_codes_it_is_handed(tiny, walking):
    # a crowd hands carry the codes of its assets, worked out once: carry takes them as they are
    views = [Sprite(tiny).current] * 3
    codes = ([walking, tiny], np.array([1, 0, 1]))
    got = carry([tiny, tiny, tiny], views, [1.0, 2.0, 3.0], [0.0, 0.0, 0.0], 1.0, False, codes)
    assert got.assets == [walking, tiny] and got.asset.tolist() == [1, 0, 1]
    plain = carry([tiny, tiny, tiny], views, [1.0, 2.0, 3.0], [0.0, 0.0, 0.0], 1.0, False)
    assert plain.assets == [tiny] and plain.asset.tolist() == [0, 0, 0]


def test_a_crowd_takes_sprites_each_once(tiny):
    s = Sprite(tiny)
    with pytest.raises(SpriteError, match="item 1 is a str, not a Sprite"):
        Crowd([s, "extra"])
    with pytest.raises(SpriteError, match="in the list twice"):
        Crowd([s, Sprite(tiny), s])
    crowd = Crowd(iter([s]))
    assert crowd.sprites == (s,) and len(crowd) == 1
    with pytest.raises(SpriteError, match="dt must be"):
        crowd.update(-1.0)
