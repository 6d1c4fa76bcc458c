"""Facing and mirrored joins: Sprite.face, the views' mirror flags, root motion and snapshots."""

from __future__ import annotations

import numpy as np
import pytest
from asset_builders import TINY, write_asset
from sprite_helpers import facing_when_started

from peopletex import SpriteError
from peopletex.asset_format import load
from peopletex.runtime.sprite import Sprite
from peopletex.runtime.views import FrameView, MorphView

# TINY plus one mirrored join: playing frame 9, the next frame may be frame 30 mirrored.
MIRROR = dict(TINY, transitions=TINY["transitions"] + [(9, 30, 0.4, "mirror")])


@pytest.fixture
def asset(tmp_path):
    n = TINY["n"]
    rm = np.zeros((n, 2), np.float32)
    rm[:, 0] = 1.0  # the person walks right 1 px a frame throughout
    a = load(write_asset(tmp_path / "mirror.ptex", **dict(MIRROR, root_motion=rm)))
    yield a
    a.close()


def test_face_takes_the_first_mirrored_join_and_the_views_say_so(asset):
    s = Sprite(asset, start_frame=2, morph_frames=4)
    assert s.facing == 1 and s.graph.mirror_at[9] and not s.turning
    s.face(-1)
    assert s.turning and s.facing == 1
    views, motion = [], []
    for _ in range(14):
        s.update(0.1)
        views.append(s.current)
        motion.append(s.root_motion[0])
    first = next(i for i, v in enumerate(views) if isinstance(v, MorphView))
    end = next(i for i in range(first, len(views)) if isinstance(views[i], FrameView))
    morph = views[first:end]
    # launched from the join's window (frames 5..9): a as filmed, b mirrored, b's stream running up to 30
    assert len(morph) == 4 and all(v.mirror_b and not v.mirrored for v in morph)
    assert [v.frame_b for v in morph] == [26, 27, 28, 29] and views[end] == FrameView(30, mirrored=True)
    assert s.facing == -1 and not s.turning
    assert motion[:first] == [1.0] * first  # walking right as filmed
    assert motion[end] == -1.0  # and left once mirrored
    s.face(-1)
    assert not s.turning  # already facing that way


def test_a_turn_from_far_away_follows_the_plan_to_the_nearest_mirrored_join(asset):
    g = Sprite(asset).graph
    start = 20  # past the join's window (5..9): the way there runs through a fork or the footage's end
    steps = g.turn_dist[start]
    assert 0 < steps < float("inf")
    s = Sprite(asset, start_frame=start)
    s.face(-1)
    for k in range(60):
        s.update(0.1)
        if s.facing == -1:
            break
    assert s.facing == -1
    # on the planned way (through the fork 27 -> 8: frame 5 of the join's window shows after `steps`
    # frames, mid-morph), launched at the first free node in the window, when that morph is over
    assert k + 1 <= int(steps) + s.morph_frames + 1
    idle = Sprite(asset, start_frame=start)
    for j in range(60):
        idle.update(0.1)
        if idle.current == FrameView(idle.frame) and 5 <= idle.frame <= 9:
            break
    assert j > k  # left to itself it would have come by later


def test_perform_with_a_facing_turns_first(asset):
    s = Sprite(asset, start_frame=2)
    s.perform("kick", facing=-1)
    assert s.turning and list(s.pending) == ["kick"]
    kinds = []
    for _ in range(40):
        s.update(0.1)
        kinds += [(e.kind, e.via) for e in s.poll_events()]
    assert kinds.index(("transition", "mirror")) < kinds.index(("started", None))
    with pytest.raises(SpriteError, match=r"face\(\) takes"):
        s.perform("kick", facing=0)


def test_a_turn_is_reported_as_a_mirror_transition(asset):
    s = Sprite(asset, start_frame=2)
    s.face(-1)
    s.update(0.5)
    turns = [e for e in s.poll_events() if e.kind == "transition"]
    assert [(e.via, e.src, e.dst) for e in turns] == [("mirror", asset.source_start + 9, asset.source_start + 30)]


def test_idle_playback_without_a_request_keeps_facing_past_the_join(asset):
    s = Sprite(asset, start_frame=2)
    for _ in range(10):
        s.update(0.1)
    assert s.facing == 1 and s.frame == 12


def test_facing_is_part_of_a_snapshot(asset):
    s = Sprite(asset, start_frame=2)
    s.face(-1)
    for _ in range(12):
        s.update(0.1)
    state = s.get_state()
    assert state["facing"] == -1 and state["turn"] == 0
    t = Sprite(asset)
    t.set_state(state)
    assert t.facing == -1 and t.current == s.current
    s.update(0.3)
    t.update(0.3)
    assert t.current == s.current and t.root_motion == s.root_motion
    # a snapshot made before sprites could turn faces as filmed
    old = {k: v for k, v in state.items() if k not in ("facing", "turn", "hold")}
    t.set_state(old)
    assert t.facing == 1


@pytest.mark.parametrize("field, value, message", [
    ("facing", 0, "expected 1 or -1"),
    ("facing", True, "expected 1 or -1"),
    ("turn", -1, "other facing"),
    ("turn", 7, "other facing"),
])
def test_bad_facing_in_a_snapshot_is_refused(asset, field, value, message):
    s = Sprite(asset, start_frame=2)
    state = s.get_state()
    state[field] = value
    if field == "turn" and value == -1:
        state["facing"] = -1  # turning to where it already faces
    with pytest.raises(SpriteError, match=message):
        s.set_state(state)
    half = {k: v for k, v in s.get_state().items() if k != "turn"}
    with pytest.raises(SpriteError, match="come together"):
        s.set_state(half)


@pytest.mark.parametrize("bad", [0, 2, True, 1.0, "left", None])
def test_face_takes_plus_or_minus_one(asset, bad):
    with pytest.raises(SpriteError, match=r"face\(\) takes"):
        Sprite(asset).face(bad)


def test_an_asset_without_mirrored_joins_never_turns(tmp_path):
    s = Sprite(load(write_asset(tmp_path / "plain.ptex", **TINY)), start_frame=2)
    s.face(-1)
    for _ in range(100):
        s.update(0.1)
    assert s.facing == 1 and s.turning and not s.graph.mirror_at


# Two mirrored joins: after turning at 9 -> 30, the quickest way back to "wave" (5..9) is the second
# join 31 -> 4, which would turn the sprite round again.
TWO_MIRRORS = dict(TINY, transitions=TINY["transitions"] + [(9, 30, 0.4, "mirror"), (31, 4, 0.4, "mirror")])


@pytest.fixture
def two_mirrors(tmp_path):
    a = load(write_asset(tmp_path / "two.ptex", **TWO_MIRRORS))
    yield a
    a.close()


def test_perform_with_a_facing_keeps_it_on_the_way_to_the_action(two_mirrors):
    held = Sprite(two_mirrors, start_frame=2)
    held.perform("wave", facing=-1)
    assert facing_when_started(held, "wave") == -1
    # The same request without facing=, made once turned, takes the second join and starts mirrored back.
    free = Sprite(two_mirrors, start_frame=2)
    free.face(-1)
    while free.turning:
        free.update(0.1)
    free.perform("wave")
    assert facing_when_started(free, "wave") == 1


def test_the_steady_plan_is_the_plan_of_the_footage_without_its_mirrored_joins(two_mirrors, tmp_path):
    from peopletex.runtime.graph import playback_graph
    from reference_playback import reference_distances

    g = playback_graph(two_mirrors)
    plain = dict(TWO_MIRRORS, transitions=[t for t in TWO_MIRRORS["transitions"] if t[-1] != "mirror"])
    with load(write_asset(tmp_path / "plain.ptex", **plain)) as a:
        ref = playback_graph(a)
        for k, name in enumerate(g.actions):
            starts = np.array([s for s, _ in g.occurrences[k]], np.int64)
            dist = g._plan_table(starts, np.asarray(g.fork_mirror, bool))[1]
            assert list(dist) == reference_distances(ref, k), name
            steady = g.steady_plan(k)
            # the same choices where they launch a fork: the fork of the same ends
            for u, c in enumerate(steady):
                r = ref.plan[k][u]
                assert (c < 0) == (r < 0) and (c < 0 and c == r or (g.fork_src[c], g.fork_dst[c]) ==
                                                (ref.fork_src[r], ref.fork_dst[r])), u
            assert g.steady_plan(k) is steady  # made once


def test_a_held_facing_is_part_of_a_snapshot(two_mirrors):
    s = Sprite(two_mirrors, start_frame=2)
    s.perform("wave", facing=-1)
    s.update(0.2)
    state = s.get_state()
    assert state["hold"] == -1
    t = Sprite(two_mirrors)
    t.set_state(state)
    assert facing_when_started(t, "wave") == facing_when_started(s, "wave") == -1
    for bad, message in ((2, "expected 0, 1 or -1"), (True, "expected 0, 1 or -1")):
        with pytest.raises(SpriteError, match=message):
            t.set_state(dict(state, hold=bad))
    with pytest.raises(SpriteError, match="none is pending"):
        t.set_state(dict(state, pending=[]))
    with pytest.raises(SpriteError, match="only with them"):
        t.set_state({k: v for k, v in state.items() if k not in ("facing", "turn")})


def test_facing_with_a_queue_applies_to_the_next_action_only(two_mirrors):
    s = Sprite(two_mirrors, start_frame=2)
    s.perform("wave", queue=True, facing=-1)  # nothing pending: it is the next action
    with pytest.raises(SpriteError, match="applies to the next action"):
        s.perform("kick", queue=True, facing=1)
    assert list(s.pending) == ["wave"] and s.get_state()["hold"] == -1
