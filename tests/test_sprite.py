"""The sprite state machine: playback rules, morphs, commands, queries and errors.

Every expected sequence here is worked out by hand from the rules in
docs/runtime.md on the assets of tests/asset_builders.py.
"""

from __future__ import annotations

import math
import random as pyrandom

import numpy as np
import pytest

import peopletex
from peopletex.errors import PeopletexError, UnknownActionError
from peopletex.runtime.graph import EMPTY_LINES, UnreachableActionError, playback_graph
from peopletex.runtime.sprite import Sprite, SpriteError
from peopletex.runtime.views import FrameView, MorphView

from asset_builders import line_pair, tiny_asset, write_asset
from reference_playback import reference_alive, reference_distances
from peopletex.asset_format import load


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    return tiny_asset(tmp_path_factory.mktemp("tiny"))


def step_frames(sprite, n):
    """Advance exactly ``n`` frame boundaries; return the views shown after each."""
    out = []
    for _ in range(n):
        sprite.update(1 / (sprite.asset.fps * sprite.time_scale))
        out.append(sprite.current)
    return out


def test_public_name_is_this_sprite(tiny):
    assert peopletex.Sprite is Sprite
    s = Sprite(tiny)
    assert s.current == FrameView(0)
    assert not s.in_transition and s.action is None and s.pending == () and s.planned_path == ()


def test_idle_follows_footage_and_leaves_by_the_cheapest_exit_near_the_end(tiny):
    # end_window 0.3 s = 3 frames: only 39 -> 3 has its src there; launched at 39 - k = 37.
    s = Sprite(tiny, morph_frames=2, end_window=0.3)
    views = step_frames(s, 80)
    want = [FrameView(i) for i in range(1, 38)]
    want += [MorphView(38, 1, 1 / 3, EMPTY_LINES), MorphView(39, 2, 2 / 3, EMPTY_LINES)]
    want += [FrameView(i) for i in range(3, 38)]
    want += [MorphView(38, 1, 1 / 3, EMPTY_LINES), MorphView(39, 2, 2 / 3, EMPTY_LINES)]
    want += [FrameView(i) for i in range(3, 7)]
    got = [(type(v).__name__, getattr(v, "frame", None), getattr(v, "frame_a", None),
            getattr(v, "frame_b", None), getattr(v, "t", None)) for v in views]
    exp = [(type(v).__name__, getattr(v, "frame", None), getattr(v, "frame_a", None),
            getattr(v, "frame_b", None), getattr(v, "t", None)) for v in want]
    assert got == exp


def test_default_end_window_takes_the_cheapest_transition_in_the_last_second(tiny):
    # 1 s = 10 frames: 34 -> 15 (0.5) beats 39 -> 3 (3.0); launched at 34 - 4 = 30.
    s = Sprite(tiny)
    views = step_frames(s, 31)
    assert views[29] == FrameView(30)
    f = tiny.transitions[3]
    assert (f.src, f.dst) == (34, 15)
    assert views[30] == MorphView(31, 11, 0.2, f.lines)


@pytest.fixture(scope="module")
def one_fork(tmp_path_factory):
    """60 frames; action x at [50, 55); the only shortcut is the fork 7 -> 48."""
    path = tmp_path_factory.mktemp("one_fork") / "f.ptex"
    return load(write_asset(path, 60, motifs=[(0, [(50, 55)])], actions=[("x", 0)],
                            transitions=[(7, 48, 1.0, "fork"), (59, 0, 2.0, "exit")]))


def test_morph_timeline_k4_exactly_as_documented(one_fork):
    # Launched at 7 - 4 = 3: a 4..7, b 44..47 at t = 1/5 .. 4/5, then 48, 49, and x starts at 50.
    s = Sprite(one_fork)
    s.perform("x")
    assert s.planned_path == (peopletex.runtime.events.PathStep(3, 7, 48, 1.0, "fork"),)
    assert s.time_until() == pytest.approx(1.0)
    seq = step_frames(s, 10)
    lines = one_fork.transitions[0].lines
    assert seq == [FrameView(1), FrameView(2), FrameView(3),
                   MorphView(4, 44, 0.2, lines), MorphView(5, 45, 0.4, lines), MorphView(6, 46, 0.6, lines),
                   MorphView(7, 47, 0.8, lines), FrameView(48), FrameView(49), FrameView(50)]
    assert np.array_equal(lines, np.array([line_pair(7, 48)], np.float32))
    assert seq[3].lines is lines  # passed on as baked, not copied
    ev = s.poll_events()
    assert [(e.kind, e.frame, e.time) for e in ev] == [("transition", 44, pytest.approx(0.4)),
                                                       ("started", 50, pytest.approx(1.0))]
    assert (ev[0].src, ev[0].dst, ev[0].cost, ev[0].via) == (7, 48, 1.0, "fork")


def test_late_launch_holds_the_a_frame_at_src(one_fork):
    # Free at 5, inside the launch range [3, 7]: launch now; a is held at src = 7.
    s = Sprite(one_fork, start_frame=5)
    s.perform("x")
    seq = step_frames(s, 5)
    assert [(v.frame_a, v.frame_b) for v in seq[:4]] == [(6, 44), (7, 45), (7, 46), (7, 47)]
    assert seq[4] == FrameView(48)


def test_perform_plays_the_nearest_occurrence_through_the_planned_forks(tiny):
    s = Sprite(tiny, morph_frames=2, end_window=0.3)
    step_frames(s, 19)  # at frame 19, past both first occurrences
    assert s.current == FrameView(19)
    s.perform("wave")
    # From 19, wave [25, 30) by continuity is 6 frames away; no fork is shorter.
    assert s.time_until() == pytest.approx(0.6)
    assert s.planned_path == ()
    s.perform("kick")
    # kick: continuity to 32 is 13 frames; nothing shorter from 19.
    assert s.time_until() == pytest.approx(1.3)
    s.perform("kick")
    views = step_frames(s, 13)
    assert views[-1] == FrameView(32)
    ev = s.poll_events()
    assert [(e.kind, e.action, e.frame) for e in ev] == [("started", "kick", 132)]
    assert s.action == "kick"


def test_travel_through_a_fork_and_exact_events(tiny):
    # At frame 13 (inside kick [12, 18), not performed), ask for wave: the exit 16 -> 26
    # reached by launching at 14 (= 16 - 2) gives b 24, 25: wave starts on the 2nd morph frame.
    s = Sprite(tiny, morph_frames=2, start_frame=13)
    s.perform("wave")
    assert s.planned_path == (peopletex.runtime.events.PathStep(14, 16, 26, 0.7, "exit"),)
    assert s.time_until() == pytest.approx(0.3)
    views = step_frames(s, 4)
    lines = tiny.transitions[4].lines
    assert views == [FrameView(14), MorphView(15, 24, 1 / 3, lines), MorphView(16, 25, 2 / 3, lines),
                     FrameView(26)]
    ev = s.poll_events()
    assert [(e.kind, e.action, e.frame, e.src, e.dst, e.cost, e.via) for e in ev] == [
        ("transition", None, 124, 116, 126, 0.7, "exit"),
        ("started", "wave", 125, None, None, None, None),
    ]
    assert [e.time for e in ev] == pytest.approx([0.2, 0.3])


def test_perform_replacing_interrupts_a_playing_action_before_its_exit_time(tiny):
    # kick [12, 18) starts at 12; exit time 0.75 releases it from frame 16.
    s = Sprite(tiny, morph_frames=2, end_window=0.3)
    s.perform("kick")
    step_frames(s, 13)  # frame 13
    assert s.action == "kick"
    s.perform("wave")  # queue=False: kick is no longer protected; leave at 14 by 16 -> 26
    step_frames(s, 3)
    ev = s.poll_events()
    assert [(e.kind, e.action, e.frame) for e in ev] == [
        ("started", "kick", 112),
        ("interrupted", "kick", 124),
        ("transition", None, 124),
        ("started", "wave", 125),
    ]


def test_queued_action_waits_for_the_exit_time_and_finishes(tiny):
    s = Sprite(tiny, morph_frames=2, end_window=0.3)
    s.perform("kick")
    step_frames(s, 13)
    s.perform("wave", queue=True)
    views = step_frames(s, 5)
    assert views[:3] == [FrameView(14), FrameView(15), FrameView(16)]
    assert isinstance(views[3], MorphView) and (views[3].frame_a, views[3].frame_b) == (16, 24)
    kinds = [(e.kind, e.action) for e in s.poll_events()]
    assert kinds == [("started", "kick"), ("finished", "kick"), ("transition", None), ("started", "wave")]


def test_exit_time_one_shows_every_frame_of_the_occurrence(tiny):
    s = Sprite(tiny, morph_frames=2, end_window=0.3, exit_time=1.0)
    s.perform("kick")
    s.perform("wave", queue=True)
    views = step_frames(s, 30)
    frames = [v.frame if isinstance(v, FrameView) else None for v in views]
    assert frames[11:17] == [12, 13, 14, 15, 16, 17]
    ev = [(e.kind, e.action, e.frame) for e in s.poll_events()]
    assert ev[:2] == [("started", "kick", 112), ("finished", "kick", 118)]
    # From 17 the exit 16 -> 26 is behind; wave [25, 30) is reached by continuity.
    assert ev[2] == ("started", "wave", 125)


def test_performing_the_playing_action_restarts_it_at_its_next_occurrence(tiny):
    s = Sprite(tiny, morph_frames=2, end_window=0.3)
    s.perform("wave")
    step_frames(s, 6)  # wave [5, 10) playing, frame 6
    s.perform("wave")
    # Next wave start: via fork 7 -> 28? It lands inside [25, 30), past the start: no.
    # Exit 16 -> 26 from 14: b 24, 25 -> start at 25; 8 + 2 = 10 frames from 6.
    assert s.time_until() == pytest.approx(1.0)
    step_frames(s, 10)
    ev = [(e.kind, e.action, e.frame) for e in s.poll_events()]
    assert ev == [("started", "wave", 105), ("finished", "wave", 110), ("transition", None, 124),
                  ("started", "wave", 125)]


def test_time_until_matches_what_happens_from_every_frame(tiny):
    for k in (1, 2, 4):
        g = playback_graph(tiny, k, 10)
        for name in ("wave", "kick"):
            for u in range(40):
                s = Sprite(tiny, morph_frames=k, start_frame=u)
                s.perform(name)
                want = s.time_until()
                assert want == pytest.approx(s.time_until(name))
                frames = 0
                while not any(e.kind == "started" for e in s.poll_events()):
                    step_frames(s, 1)
                    frames += 1
                    assert frames < 200
                assert want == pytest.approx(frames / 10), (k, name, u)
                assert g.dist[g.action_index[name]][u] == frames


def test_planned_path_is_the_path_taken(tiny):
    rng = pyrandom.Random(5)
    for _ in range(30):
        s = Sprite(tiny, morph_frames=rng.choice([1, 2, 3, 4]), start_frame=rng.randrange(40))
        name = rng.choice(["wave", "kick"])
        s.perform(name)
        path = s.planned_path
        taken = []
        for _ in range(200):
            step_frames(s, 1)
            ev = s.poll_events()
            taken += [(e.src - 100, e.dst - 100) for e in ev if e.kind == "transition"]
            if any(e.kind == "started" for e in ev):
                break
        assert taken == [(p.src, p.dst) for p in path]


def test_vectorized_tables_match_the_plain_references(tmp_path):
    rng = pyrandom.Random(11)
    for case in range(12):
        n = rng.randrange(12, 60)
        segs = [(0, n)]
        if rng.random() < 0.5:
            cut = rng.randrange(4, n - 4)
            segs = [(0, cut), (cut + rng.randrange(0, 3), n)]
        occ0 = sorted({(s, s + 3) for s in rng.sample(range(n - 3), 3)})
        occ1 = sorted({(s, s + 4) for s in rng.sample(range(n - 4), 2)})
        trans = [(rng.randrange(n), rng.randrange(n), round(rng.uniform(0, 3), 2), rng.choice(["fork", "exit"]))
                 for _ in range(rng.randrange(0, 8))]
        trans = [t for t in trans if t[0] + 1 != t[1]]
        a = load(write_asset(tmp_path / f"r{case}.ptex", n, motifs=[(0, occ0), (1, occ1)],
                             actions=[("a", 0), ("b", 1)], transitions=trans, segments=segs))
        for k in (1, 2, 4):
            g = playback_graph(a, k, 5)
            assert g.alive.tolist() == reference_alive(g)
            for ai in range(2):
                ref = reference_distances(g, ai)
                assert g.dist[ai].tolist() == ref, (case, k, ai)
                # the plan's next move realises the distance, preferring to continue on ties
                starts = {s for s, _ in g.occurrences[ai]}
                for u in range(n):
                    c = g.plan[ai][u]
                    if not g.in_graph[u] or math.isinf(ref[u]):
                        assert c == -2
                        continue
                    cont = math.inf
                    if u + 1 < g.seg_end[u]:
                        cont = 1 + (0 if u + 1 in starts else ref[u + 1])
                    if c == -1:
                        assert cont == ref[u]
                        continue
                    f = g.forks[c]
                    assert f.lo <= u <= f.src and cont > ref[u]
                    bs = [max(f.dst - k + j, f.bstart) for j in range(k)]
                    hit = next((j for j, b in enumerate(bs) if b in starts and (j == 0 or b != bs[j - 1])), None)
                    assert (hit + 1 if hit is not None else k + ref[f.land]) == ref[u]


def test_unknown_action_lists_the_known_ones(tiny):
    s = Sprite(tiny)
    with pytest.raises(UnknownActionError) as info:
        s.perform("high_kick")
    assert isinstance(info.value, KeyError) and isinstance(info.value, PeopletexError)
    msg = str(info.value)
    assert "'high_kick'" in msg and "'wave'" in msg and "'kick'" in msg
    with pytest.raises(UnknownActionError):
        s.time_until("high_kick")
    assert s.pending == ()


def test_tables_of_a_long_chain_of_segments_match_the_reference(tmp_path):
    # Two-frame segments, each left for the next by one transition, the last for the first: a plan
    # may need every transition in turn, so the relaxation runs as many passes as there are segments.
    k_seg = 40
    n = 3 * k_seg
    trans = [(3 * i + 1, 3 * (i + 1) % n, 1.0, "exit") for i in range(k_seg)]
    a = load(write_asset(tmp_path / "chain.ptex", n, motifs=[(0, [(0, 2)]), (1, [(3 * (k_seg // 2), 3 * (k_seg // 2) + 2)])],
                         actions=[("a", 0), ("b", 1)], transitions=trans,
                         segments=[(3 * i, 3 * i + 2) for i in range(k_seg)]))
    for k in (1, 3):
        g = playback_graph(a, k, 5)
        for ai in range(2):
            ref = reference_distances(g, ai)
            assert g.dist[ai].tolist() == ref, (k, ai)
            assert max(x for x in ref if x != math.inf) >= k_seg - 1  # the far end: a transition a segment


def test_action_outside_the_graph_is_refused_clearly(tmp_path):
    a = load(write_asset(tmp_path / "u.ptex", 30, motifs=[(0, [(2, 6)]), (1, [(22, 27)])],
                         actions=[("in", 0), ("out", 1)], transitions=[(15, 1, 1.0, "exit")],
                         segments=[(0, 20)]))
    s = Sprite(a)
    with pytest.raises(UnreachableActionError) as info:
        s.perform("out")
    assert isinstance(info.value, UnknownActionError)
    assert "'out'" in str(info.value) and "'in'" in str(info.value)
    s.perform("in")
    # What a user interface should offer: only the actions perform() accepts.
    assert s.graph.performable == ("in",)


def test_dead_end_without_transitions_wraps_with_a_plain_dissolve(tmp_path):
    a = load(write_asset(tmp_path / "w.ptex", 12, motifs=[(0, [(3, 6)])], actions=[("a", 0)]))
    s = Sprite(a, morph_frames=2)
    views = step_frames(s, 14)
    # launched at 11 - 2 = 9: a 10, 11; b 0, 1 (wrap target 0 + k = 2); then frame 2
    assert views[8] == FrameView(9)
    assert views[9] == MorphView(10, 0, 1 / 3, EMPTY_LINES)
    assert views[10] == MorphView(11, 1, 2 / 3, EMPTY_LINES)
    assert views[11] == FrameView(2)
    ev = s.poll_events()
    assert [(e.kind, e.via, e.src, e.dst, e.cost) for e in ev] == [("transition", "wrap", 11, 2, None)]
    s.perform("a")
    for _ in range(50):
        s.update(1.0)
    kinds = [e.kind for e in s.poll_events() if e.kind != "transition"]
    assert kinds == ["started", "finished"]


def test_stretch_with_no_way_out_wraps_and_random_mode_never_enters_it(tmp_path):
    # Segment [0, 20) loops by 19 -> 2; 10 -> 25 jumps into [22, 30), which has no exit.
    a = load(write_asset(tmp_path / "d.ptex", 30, motifs=[(0, [(4, 8)])], actions=[("a", 0)],
                         transitions=[(19, 2, 1.0, "exit"), (10, 25, 0.01, "fork")],
                         segments=[(0, 20), (22, 30)]))
    g = playback_graph(a, 2, 10)
    assert not g.alive[22:30].any() and g.alive[0:20].all()
    s = Sprite(a, morph_frames=2, start_frame=24)
    step_frames(s, 12)
    ev = s.poll_events()
    assert [(e.via, e.src, e.dst) for e in ev] == [("wrap", 29, 2)]
    r = Sprite(a, morph_frames=2, random=True, seed=3, sigma=0.001)
    for _ in range(3000):
        r.update(0.1)
        assert r.frame < 20
    assert all(e.via == "exit" for e in r.poll_events())


def test_random_mode_weights_cheap_forks_more(tiny):
    # At node 3 (natural launch of 7 -> 28, cost 1.0) and 23 (27 -> 8, cost 1.5), and so on;
    # count how often each fork is taken over a long run with two different sigmas.
    counts = {}
    for sigma in (0.3, 3.0):
        s = Sprite(tiny, random=True, seed=1, sigma=sigma, max_events=100000)
        for _ in range(200):
            s.update(10.0)
        taken = [(e.src, e.dst) for e in s.poll_events() if e.kind == "transition"]
        counts[sigma] = len(taken) / 2000.0
        assert all(e in {(t.src + 100, t.dst + 100) for t in tiny.transitions} for e in taken)
    assert counts[3.0] > counts[0.3] > 0


def test_random_tables_use_exp_minus_cost_over_sigma(tiny):
    g = playback_graph(tiny, 4, 10)
    options, _ = g.random_tables(2.0)
    f = next(i for i, f in enumerate(g.forks) if (f.src, f.dst) == (7, 28))
    total, items = options[g.forks[f].lo]
    weights = {c: w for c, w in zip([c for _, c in items],
                                     np.diff([0] + [cum for cum, _ in items]).tolist())}
    assert weights[-1] == 1 << 24
    assert weights[f] == round((1 << 24) * math.exp(-1.0 / 2.0))
    assert g.default_sigma == pytest.approx(float(np.median([1.0, 1.5, 2.0, 0.5, 0.7, 3.0])))


def test_same_seed_same_commands_same_views(tiny):
    def run(seed):
        s = Sprite(tiny, seed=seed, random=True, sigma=1.0)
        out = []
        for i in range(400):
            if i % 97 == 0:
                s.perform(["wave", "kick"][i % 2], queue=bool(i % 3))
            s.update(1 / 30)
            out.append(repr(s.current))
        return out

    assert run(7) == run(7)
    assert run(7) != run(8)


def test_graph_tables_are_shared_between_sprites(tiny):
    a, b = Sprite(tiny), Sprite(tiny, seed=9)
    assert a.graph is b.graph
    assert Sprite(tiny, morph_frames=3).graph is not a.graph


def test_pause_resume_and_time_scale(tiny):
    s = Sprite(tiny)
    s.pause()
    s.update(5.0)
    assert s.current == FrameView(0) and s.time == 0.0 and s.paused
    s.resume()
    s.time_scale = 2.0
    s.update(0.5)
    assert s.current == FrameView(10) and s.time == 0.5
    s.time_scale = 0.0
    s.update(3.0)
    assert s.current == FrameView(10) and s.time == 3.5
    s.perform("kick")
    assert s.time_until() == math.inf


def test_fractional_steps_land_on_boundaries(tiny):
    s = Sprite(tiny, end_window=0.3)  # 10 fps: 1/30 s is a third of a frame
    for _ in range(3):
        s.update(1 / 30)
    assert s.current == FrameView(1)
    for _ in range(3 * 30):
        s.update(1 / 30)
    assert s.current == FrameView(31)


@pytest.mark.parametrize("dt", [-0.1, math.nan, math.inf, "0.1", None, True])
def test_bad_dt_is_refused(tiny, dt):
    s = Sprite(tiny)
    with pytest.raises(SpriteError) as info:
        s.update(dt)
    assert isinstance(info.value, ValueError) and "dt" in str(info.value)


@pytest.mark.parametrize("kw", [dict(morph_frames=0), dict(time_scale=-1), dict(sigma=0), dict(seed=1.5),
                                dict(exit_time=0), dict(exit_time=1.5), dict(max_pending=0),
                                dict(start_frame=40), dict(random="yes")])
def test_bad_settings_are_refused(tiny, kw):
    with pytest.raises(SpriteError):
        Sprite(tiny, **kw)


def test_full_queue_raises_and_keeps_every_command(tiny):
    s = Sprite(tiny, max_pending=3)
    for name in ("wave", "kick", "wave"):
        s.perform(name, queue=True)
    with pytest.raises(SpriteError) as info:
        s.perform("kick", queue=True)
    assert "3 actions are already pending" in str(info.value)
    assert s.pending == ("wave", "kick", "wave")
    s.perform("kick")
    assert s.pending == ("kick",)


def test_cancel_forgets_pending_and_lets_the_playing_action_finish(tiny):
    s = Sprite(tiny, morph_frames=2, end_window=0.3)
    s.perform("wave")
    step_frames(s, 6)
    s.perform("kick")
    s.cancel()
    assert s.pending == () and s.action == "wave"
    step_frames(s, 10)
    ev = [(e.kind, e.action) for e in s.poll_events()]
    assert ev == [("started", "wave"), ("finished", "wave")]


def test_perform_from_an_event_handler_is_safe(tiny):
    s = Sprite(tiny, morph_frames=2, end_window=0.3)
    seen = []

    def handler(e):
        seen.append((e.kind, e.action, e.frame))
        if e.kind == "finished" and e.action == "kick":
            s.perform("wave")
            s.perform("kick", queue=True)
            with pytest.raises(SpriteError):
                s.update(0.1)

    s.on_event = handler
    s.perform("kick")
    s.update(30.0)  # one huge step: the handler still acts at the boundary where kick finished
    # Nothing was queued, so kick plays to its end (18); wave then comes by continuity at 25.
    assert seen[:5] == [("started", "kick", 112), ("finished", "kick", 118), ("started", "wave", 125),
                        ("finished", "wave", 130), ("started", "kick", 132)]
    assert s.poll_events() == []


def test_pausing_from_a_handler_stops_at_that_boundary(tiny):
    s = Sprite(tiny)
    s.perform("kick")
    s.on_event = lambda e: s.pause()
    s.update(30.0)
    assert s.current == FrameView(12) and s.time == pytest.approx(1.2) and s.paused


def test_poll_loop_perform_is_safe(tiny):
    s = Sprite(tiny, morph_frames=2, end_window=0.3)
    s.perform("kick")
    log = []
    for _ in range(100):
        s.update(0.1)
        for e in s.poll_events():
            log.append((e.kind, e.action))
            if e.kind == "finished":
                s.perform("wave" if e.action == "kick" else "kick")
    started = [a for k, a in log if k == "started"]
    assert started[:4] == ["kick", "wave", "kick", "wave"]


def test_events_are_bounded_and_drops_are_counted(tiny):
    s = Sprite(tiny, max_events=2)
    s.update(60.0)
    assert len(s.poll_events()) == 2 and s.events_dropped > 0
    quiet = Sprite(tiny, max_events=0)
    quiet.perform("kick")
    quiet.update(60.0)
    assert quiet.poll_events() == [] and quiet.events_dropped == 0


def test_drawing_does_not_change_state(tiny):
    s = Sprite(tiny, random=True)
    s.update(3.3)
    before = s.get_state()
    for _ in range(5):
        s.current, s.action, s.planned_path, s.time_until("kick"), repr(s)
    assert s.get_state() == before


def test_an_overlapping_occurrence_interrupts_the_playing_action(tmp_path):
    # a [4, 8) and b [6, 10) overlap: asking for b while a plays starts b at 6 by continuity.
    a = load(write_asset(tmp_path / "o.ptex", 20, motifs=[(0, [(4, 8)]), (1, [(6, 10)])],
                         actions=[("a", 0), ("b", 1)], transitions=[(19, 0, 1.0, "exit")]))
    s = Sprite(a, morph_frames=2)
    s.perform("a")
    step_frames(s, 5)  # frame 5, a playing
    s.perform("b")
    step_frames(s, 1)
    assert [(e.kind, e.action, e.frame) for e in s.poll_events()] == [
        ("started", "a", 4), ("interrupted", "a", 6), ("started", "b", 6)]
    # queued instead, b waits: a is protected until its exit time, then b's next start is far away
    s = Sprite(a, morph_frames=2)
    s.perform("a")
    step_frames(s, 5)
    s.perform("b", queue=True)
    step_frames(s, 3)
    assert [(e.kind, e.action) for e in s.poll_events()] == [("started", "a"), ("finished", "a")]
    assert s.action is None and s.pending == ("b",)


def test_numpy_numbers_are_accepted_and_snapshots_stay_plain(tiny):
    import msgpack

    s = Sprite(tiny, seed=np.int64(3), morph_frames=np.int32(2), time_scale=np.float32(1.0),
               start_frame=np.int64(4), random=np.bool_(True))
    s.update(np.float32(0.5))
    s.update(np.float64(0.25))
    st = s.get_state()
    assert msgpack.unpackb(msgpack.packb(st), raw=False) == st
    assert s.current.__class__ in (FrameView, MorphView)


def test_splitmix64_reference_values():
    from reference_rng import below, seed_state, splitmix64_next

    s = seed_state(0)
    out = []
    for _ in range(3):
        s, z = splitmix64_next(s)
        out.append(z)
    # published first outputs of SplitMix64 from state 0
    assert out == [0xE220A8397B1DCDAF, 0x6E789E6AA1B965F4, 0x06C45D188009454F]
    assert below((1 << 64) - 1, 10) == 9 and below(0, 10) == 0
    assert seed_state(-1) == (1 << 64) - 1


def test_random_draws_follow_the_reference_generator(one_fork):
    from reference_rng import below, splitmix64_next

    g = playback_graph(one_fork, 4, 30)
    options, _ = g.random_tables(1.0)
    total, items = options[3]  # continue, or the fork 7 -> 48 launched at 3
    seen = set()
    for seed in range(40):
        s = Sprite(one_fork, seed=seed, random=True, sigma=1.0, start_frame=3)
        s.update(0.1)
        _, z = splitmix64_next(seed)
        r = below(z, total)
        want = next(c for cum, c in items if r < cum)
        assert s.in_transition == (want != -1), seed
        assert s.get_state()["rng"] == splitmix64_next(seed)[0]
        seen.add(want)
    assert len(seen) == 2  # both outcomes occur over these seeds


def test_an_asset_too_large_to_plan_for_is_a_clear_error(tmp_path, monkeypatch):
    import peopletex.runtime.graph as graph
    from peopletex.asset_format import load as load_asset
    from peopletex.errors import AssetError

    from asset_builders import write_asset

    path = write_asset(tmp_path / "a.ptex", 40, motifs=[(0, [(2, 6)]), (1, [(10, 14)])],
                       actions=[("a", 0), ("b", 1)])
    monkeypatch.setattr(graph, "MAX_ACTION_FRAMES", 79)
    with load_asset(path) as asset, pytest.raises(AssetError, match="2 actions over 40 frames"):
        Sprite(asset)
    monkeypatch.setattr(graph, "MAX_ACTION_FRAMES", 80)
    with load_asset(path) as asset:
        Sprite(asset)


def test_upcoming_frames_are_the_ones_the_sprite_then_shows(tmp_path):
    from asset_builders import tiny_asset

    with tiny_asset(tmp_path) as asset:
        s = Sprite(asset, seed=4, start_frame=2)
        s.perform("kick")
        before = s.get_state()
        ahead = s.upcoming(12)
        assert s.get_state() == before and s.poll_events() == []  # asking changes nothing
        shown: dict[int, None] = {}
        for _ in range(12):
            s.update(1.0 / asset.fps)
            v = s.current
            for f in ((v.frame_a, v.frame_b) if hasattr(v, "frame_a") else (v.frame,)):
                shown.setdefault(f)
        assert ahead == tuple(shown) and len(ahead) >= 12  # a morph shows two frames a tick
        assert s.upcoming(0) == ()
        with pytest.raises(SpriteError, match="upcoming"):
            s.upcoming(-1)
