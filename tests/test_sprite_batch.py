"""Sprite.update_all against one update() a sprite, and the shared views of Sprite.current."""

from __future__ import annotations

import numpy as np
import pytest

from peopletex.runtime.phase import CROSS, ONE
from peopletex.runtime.sprite import Sprite, SpriteError
from peopletex.runtime.views import FrameView, MorphView

from asset_builders import tiny_asset


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    return tiny_asset(tmp_path_factory.mktemp("tiny"))


def crowd(asset, n=24):
    """Sprites in every mode the step has: random, idle, with actions queued, faster, paused."""
    out = []
    for k in range(n):
        s = Sprite(asset, seed=k, random=k % 3 != 0, time_scale=(1.0, 1.5, 0.75)[k % 3], morph_frames=1 + k % 3)
        if k % 4 == 1:
            s.perform("wave")
            s.perform("kick", queue=True)
        if k % 5 == 2:
            s.face(-1)
        if k % 7 == 3:
            s.pause()
        out.append(s)
    return out


def state(s):
    return (s.get_state(), s.current, s.time, s.root_motion, s.poll_events(), s.events_dropped)


@pytest.mark.parametrize("dt", [1 / 60, 1 / 30, 0.1, 0.37, 0.0, 3])
def test_update_all_is_one_update_a_sprite(tiny, dt):
    one, many = crowd(tiny), crowd(tiny)
    for frame in range(40):
        if frame == 17:  # commands and pauses mid-play, the same on both
            for group in (one, many):
                group[5].perform("kick")
                group[7].resume()
                group[8].pause()
        for s in one:
            s.update(dt)
        Sprite.update_all(many, dt)
        assert [state(s) for s in one] == [state(s) for s in many], frame


def reference_update(s, dt):
    """``Sprite.update`` as it reads without its fast paths: every boundary crossed by ``_tick``."""
    dt = float(dt)
    s._motion_dx = s._motion_dy = 0.0
    if s._paused:
        return
    rate = s._phase_rate
    s._clock += dt
    phase = s._phase + round(dt * rate)
    if phase < CROSS:
        s._phase = phase
        return
    s._update_rate = rate
    while phase >= CROSS:
        phase -= ONE
        s._phase = phase
        s._tick()
        if s.on_event is not None and s._events:
            s._deliver()
            if s._paused:
                s._stop_at_boundary()
                return
    s._phase = phase


@pytest.fixture(scope="module")
def walking(tmp_path_factory):
    # the test asset with root motion: each frame its own step
    n = 40
    rm = np.stack([0.5 + np.arange(n) % 7, -0.25 * (np.arange(n) % 3)], axis=1).astype(np.float32)
    return tiny_asset(tmp_path_factory.mktemp("walking"), root_motion=rm)


@pytest.mark.parametrize("dt", [1 / 60, 1 / 30, 0.1, 0.37])
@pytest.mark.parametrize("motion", [False, True])
def test_update_and_update_all_are_every_boundary_by_the_step(tiny, walking, dt, motion, monkeypatch):
    # update()'s and update_all()'s one-boundary paths (a morph's next step, the next frame of plain
    # playback) against the step they stand in for, with and without root motion.
    asset = walking if motion else tiny
    # (sprites of one speed side by side, as update_all works out a speed's step once)
    ref, one, many = (sorted(crowd(asset, 30), key=lambda s: s.time_scale) for _ in range(3))
    steps = [0]
    step = Sprite._tick

    def counted(self):
        steps[0] += 1
        step(self)

    monkeypatch.setattr(Sprite, "_tick", counted)
    calls = {"ref": 0, "one": 0, "many": 0}
    seen, moved = set(), False
    for group in (ref, one, many):
        for k, s in enumerate(group):
            if k % 6 == 4:
                s.on_event = lambda ev: None  # handled, not queued
    for frame in range(120):
        if frame in (31, 77):
            for group in (ref, one, many):
                group[3].perform("wave", queue=True)
                group[10].face(-group[10].facing)
                group[13].random = not group[13].random
        for name, group in (("ref", ref), ("one", one), ("many", many)):
            steps[0] = 0
            if name == "ref":
                for s in group:
                    reference_update(s, dt)
            elif name == "one":
                for s in group:
                    s.update(dt)
            else:
                Sprite.update_all(group, dt)
            calls[name] += steps[0]
        want = [state(s) for s in ref]
        assert [state(s) for s in one] == want, frame
        assert [state(s) for s in many] == want, frame
        seen |= {type(s.current) for s in ref}
        moved = moved or any(s.root_motion != (0.0, 0.0) for s in ref)
    assert seen == {FrameView, MorphView} and moved == motion
    if dt <= 0.1:  # many updates cross one boundary of plain playback, without the step
        assert calls["one"] < 0.7 * calls["ref"] and calls["many"] < 0.7 * calls["ref"], calls
    else:  # several boundaries an update: all by the step
        assert calls["one"] == calls["many"] == calls["ref"], calls


def test_a_refused_restore_leaves_the_plain_steps_of_the_sprites_own_settings(tiny):
    # set_state takes the snapshot's settings before its last checks; refused there, the sprite's own
    # settings are put back, with the table of plain steps its fast path reads.
    s, twin = Sprite(tiny, seed=4, random=True), Sprite(tiny, seed=4, random=True)
    state = Sprite(tiny, random=False).get_state()
    n, fingerprint = state["asset"]
    state["asset"] = [n, fingerprint + 1 if isinstance(fingerprint, int) else fingerprint + "0"]
    with pytest.raises(SpriteError, match="another asset"):
        s.set_state(state)
    for _ in range(300):
        s.update(0.1)
        twin.update(0.1)
    assert s.get_state() == twin.get_state()
    launched = Sprite(tiny, seed=4, random=True)
    launched._plain = Sprite(tiny, random=False)._plain  # the idle table: forks not taken
    for _ in range(300):
        launched.update(0.1)
    assert launched.get_state() != twin.get_state()  # (what the check would see if it were left)


def test_update_all_calls_handlers_and_stops_where_update_does(tiny):
    logs = ([], [])
    groups = (crowd(tiny, 6), crowd(tiny, 6))
    for group, log in zip(groups, logs):
        for k, s in enumerate(group):
            def handler(ev, k=k, s=s, log=log):
                log.append((k, ev))
                if ev.kind == "transition" and k == 2:
                    s.pause()  # stops this update at the boundary
            s.on_event = handler
            s.random = True
    for _ in range(30):
        for s in groups[0]:
            s.update(0.35)
        Sprite.update_all(groups[1], 0.35)
    assert logs[0] == logs[1] and len(logs[0]) > 0
    assert [state(s) for s in groups[0]] == [state(s) for s in groups[1]]


def test_update_all_checks_dt_once_before_any_sprite(tiny):
    group = crowd(tiny, 3)
    before = [s.get_state() for s in group]
    for bad in (-0.1, float("nan"), float("inf"), "0.1", True, 10 ** 400):
        with pytest.raises(SpriteError, match="dt must be"):
            Sprite.update_all(group, bad)
    assert [s.get_state() for s in group] == before
    Sprite.update_all([], 0.1)  # nothing to update
    Sprite.update_all(group, np.float32(0.1))  # any real number, as update() takes


def test_update_all_refuses_a_sprite_in_its_handler_after_updating_those_before(tiny):
    group = crowd(tiny, 3)
    seen = []

    def handler(ev):
        seen.append(ev)
        Sprite.update_all(group, 0.1)

    group[1].on_event = handler
    group[1].random = True
    with pytest.raises(SpriteError, match="inside an on_event handler"):
        for _ in range(50):
            Sprite.update_all(group, 0.5)
    assert seen


def test_current_shares_equal_views(tiny):
    a, b = Sprite(tiny, seed=1), Sprite(tiny, seed=1)
    for _ in range(60):
        a.update(0.1)
        b.update(0.1)
        va, vb = a.current, b.current
        assert va == vb and va is vb  # one object for what both show
        assert type(va) in (FrameView, MorphView)
    s = Sprite(tiny)
    s.face(-1)
    for _ in range(30):
        s.update(0.1)
    v = s.current
    if isinstance(v, FrameView):
        assert v == FrameView(s.frame, s.facing < 0)


def test_draw_item_is_the_item_a_game_makes(tiny):
    from peopletex.runtime.renderer import DrawItem

    s = Sprite(tiny, seed=3, random=True, morph_frames=3)
    seen = set()
    for _ in range(80):
        s.update(0.1)
        item = s.draw_item(12.5, 30.0, 0.5, True)
        assert type(item) is DrawItem and item == DrawItem(tiny, s.current, 12.5, 30.0, 0.5, True)
        assert item.asset is tiny and item.view is s.current and item.flip is True
        seen.add(type(item.view))
    assert seen == {FrameView, MorphView}
    assert s.draw_item(1, 2) == DrawItem(tiny, s.current, 1, 2) == (tiny, s.current, 1, 2, 1.0, False)


def test_the_kept_view_is_what_the_sprite_shows(tiny):
    """``current`` keeps its view until the next boundary: after every update, look ahead, restore
    and command it is the view worked out afresh from the sprite's state."""
    sprites = crowd(tiny, 12)
    other = Sprite(tiny, seed=99, random=True, morph_frames=2)
    for step in range(90):
        dt = (1 / 60, 1 / 30, 0.1, 0.0)[step % 4]
        Sprite.update_all(sprites, dt)
        other.update(0.07)
        for k, s in enumerate(sprites):
            before = s.current
            assert before == s._current_view()
            s.upcoming(3)  # a twin plays ahead; the sprite's view stays
            assert s.current is before
            if step % 17 == k % 17:
                s.set_state(other.get_state())  # another place in the footage, another view
                assert s.current == other.current == s._current_view()
            if step % 23 == k:
                s.face(-s.facing)
                s.perform("wave", queue=True)
                assert s.current == s._current_view()
    assert len({type(s.current) for s in sprites} | {FrameView, MorphView}) == 2


def test_draw_items_are_the_items_draw_item_makes(tiny):
    from peopletex.runtime.draw_batch import ViewTable, item_columns
    from peopletex.runtime.renderer import DrawItem

    sprites = crowd(tiny, 10)
    xs = np.linspace(0.0, 90.0, 10)
    ys = [float(k) for k in range(10)]
    flips = [k % 2 == 0 for k in range(10)]
    for step in range(40):
        Sprite.update_all(sprites, 0.1)
        if step % 3:  # views not yet asked for since the boundary, and views asked for
            for s in sprites[::2]:
                s.current
        got = Sprite.draw_items(sprites, xs, ys, 0.5, flips)
        assert got == [s.draw_item(x, y, 0.5, f) for s, x, y, f in zip(sprites, xs, ys, flips)]
        assert all(type(i) is DrawItem and i.view is s.current for i, s in zip(got, sprites))
        # it carries the columns the renderer would take from the items
        assert got.carried() is not None
        carried, plain = item_columns(got, ViewTable()), item_columns(list(got), ViewTable())
        for name in ("x", "y", "scale", "flip", "asset", "morph", "frame_a", "frame_b", "t", "mirrored", "view"):
            a, b = getattr(carried, name), getattr(plain, name)
            assert a.dtype == b.dtype and a.tobytes() == b.tobytes(), name
    scales = [0.25 + 0.1 * k for k in range(10)]
    assert Sprite.draw_items(iter(sprites), xs, ys, scales) == [
        DrawItem(tiny, s.current, x, y, sc, False) for s, x, y, sc in zip(sprites, xs, ys, scales)]
    assert Sprite.draw_items([], [], []) == []
    with pytest.raises(SpriteError, match="ys has 9 values for 10 sprites"):
        Sprite.draw_items(sprites, xs, ys[:9])
    with pytest.raises(SpriteError, match="flip has 2 values for 10 sprites"):
        Sprite.draw_items(sprites, xs, ys, 1.0, [True, False])


@pytest.fixture(scope="module")
def turning_and_wrapping(tmp_path_factory):
    """TINY with a mirrored join (frame 9 onto 30 mirrored), an asset whose one way on is a
    dissolve wrapping onto its start, and one with a stretch (22 to 30) from which its action
    (frames 4 to 8) is reached only by a dissolve onto frame 4: a morph of more than 4 steps
    there holds its b stream at the segment's first frame."""
    from asset_builders import TINY, write_asset
    from peopletex.asset_format import load

    d = tmp_path_factory.mktemp("turning")
    mirror = dict(TINY, transitions=TINY["transitions"] + [(9, 30, 0.4, "mirror")])
    return (load(write_asset(d / "mirror.ptex", **mirror)),
            load(write_asset(d / "w.ptex", 12, motifs=[(0, [(3, 6)])], actions=[("a", 0)])),
            load(write_asset(d / "d.ptex", 30, motifs=[(0, [(4, 8)])], actions=[("a", 0)],
                             transitions=[(19, 2, 1.0, "exit"), (10, 25, 0.01, "fork")],
                             segments=[(0, 20), (22, 30)])))


def test_a_morphs_views_are_each_steps_view_worked_out_alone(tiny, walking, turning_and_wrapping, monkeypatch):
    # current takes a morph's step view from the views of the whole morph, worked out once at its
    # first step and shared by the sprites that launch the same morph (_morph_run): each is the
    # view _current_view works out for that step alone, through held b streams, mirrored joins,
    # dissolves, restores and new settings
    import peopletex.runtime.sprite as sprite_module

    mirror, wrap, stuck = turning_and_wrapping
    ref_calls = [0]
    alone = Sprite._current_view

    def counted(self):
        ref_calls[0] += 1
        return alone(self)

    monkeypatch.setattr(Sprite, "_current_view", counted)
    sprite_module._MORPH_RUNS.clear()
    sprites = crowd(tiny, 20) + crowd(walking, 20) + crowd(mirror, 20)
    sprites += [Sprite(wrap, seed=k, morph_frames=1 + k % 3, random=k % 2 == 0) for k in range(12)]
    sprites += [Sprite(stuck, seed=k, start_frame=22 + k, morph_frames=4 + k % 3) for k in range(6)]
    for s in sprites[-6:]:
        s.perform("a")
    kinds, held, asked = set(), False, 0
    for frame in range(150):
        if frame % 37 == 5:
            for k, s in enumerate(sprites[::5]):
                s.face(-s.facing)
                if s.asset is not wrap and s.asset is not stuck:
                    s.perform("wave" if k % 2 else "kick", queue=k % 3 == 0)
        if frame == 60:  # restored mid-morph, and given other settings mid-morph
            for s in sprites[1::4]:
                s.set_state(s.get_state())
            for s in sprites[2::9]:
                s.set_state(Sprite(s.asset, morph_frames=1 + s.morph_frames % 3).get_state())
        Sprite.update_all(sprites, (1 / 60, 0.1, 0.37)[frame % 3])
        for s in sprites:
            if s._morph_step < 0:
                continue
            ref_calls[0] = 0
            v = s.current
            asked += 1
            assert ref_calls[0] == 0  # from the morph's views, not worked out alone
            assert v == alone(s) and v is s.current
            kinds.add((v.mirror_b, s._morph_join < 0))
            held = held or s._morph_b_base + s._morph_step < s._morph_b_floor
    assert asked > 100 and held and kinds == {(False, False), (True, False), (False, True)}, (asked, held, kinds)
    # a morph launched by several sprites: one set of views
    assert sum(len(r) for _, r in sprite_module._MORPH_RUNS.values()) < asked / 3
