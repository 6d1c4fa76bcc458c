"""Exact event logs of scripted sessions, the same whatever the time step.

As Spine tests its AnimationState, each session runs at dt = 1/60, 1/30, 0.1,
1 and 30 seconds and must give the same events, in the same order, at the
same frames and (to float rounding) the same times, and end on the same view.
The logs were worked out by hand from docs/runtime.md on the asset
``TINY`` of tests/asset_builders.py (10 fps, source frames 100..139).
"""

from __future__ import annotations

import pytest

from peopletex.runtime.sprite import Sprite

from asset_builders import chained_asset, tiny_asset

STEPS = [1 / 60, 1 / 30, 0.1, 1.0, 30.0]
TOTAL = 30.0


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    return tiny_asset(tmp_path_factory.mktemp("tiny"))


def run(sprite, dt):
    for _ in range(round(TOTAL / dt)):
        sprite.update(dt)
    return sprite.poll_events()


def as_rows(events):
    return [(e.kind, e.action, e.frame, e.src, e.dst, e.cost, e.via) for e in events]


# Session 1 (morph_frames=2, end_window=0.3 s): perform kick, then queue wave and kick.
#  t=1.2  frame 12: kick starts (continuity from 0). Exit time 0.75 of [12, 18) -> free at 16.
#  t=1.7  from 16, exit 16 -> 26 (launch range 14..16): b 24, 25; kick finished.
#  t=1.8  b = 25: wave starts. [25, 30) is free from 28; kick [32, 38) comes by continuity.
#  t=2.3  frame 30: wave finished.   t=2.5 frame 32: kick starts, free from 36.
#  t=3.1  idle at 37 = 39 - 2 launches the footage's exit 39 -> 3 (b 1, 2): kick finished.
#  then every 3.7 s (frames 3..37 and the 2 morph frames) the same exit again.
SESSION_1 = [
    ("started", "kick", 112, None, None, None, None, 1.2),
    ("finished", "kick", 124, None, None, None, None, 1.7),
    ("transition", None, 124, 116, 126, 0.7, "exit", 1.7),
    ("started", "wave", 125, None, None, None, None, 1.8),
    ("finished", "wave", 130, None, None, None, None, 2.3),
    ("started", "kick", 132, None, None, None, None, 2.5),
    ("finished", "kick", 101, None, None, None, None, 3.1),
] + [("transition", None, 101, 139, 103, 3.0, "exit", 3.1 + 3.7 * m) for m in range(8)]


@pytest.mark.parametrize("dt", STEPS, ids=["1/60", "1/30", "0.1", "1", "30"])
def test_session_1_queued_actions(tiny, dt):
    s = Sprite(tiny, morph_frames=2, end_window=0.3)
    s.perform("kick")
    s.perform("wave", queue=True)
    s.perform("kick", queue=True)
    ev = run(s, dt)
    assert as_rows(ev) == [r[:7] for r in SESSION_1]
    assert [e.time for e in ev] == pytest.approx([r[7] for r in SESSION_1], abs=1e-6)
    # 30 s = 29.0 + 1.0: the 8th launch's morph (b 1 at 29.0, b 2 at 29.1) then frames 3..11
    assert repr(s.current) == "FrameView(frame=11)"


# Session 2 (defaults: morph_frames=4, end window 1 s, so the idle exit is 34 -> 15):
# game code reacts to events from a handler.
#  t=0.5  frame 5: wave starts; the handler performs kick (queue=False): wave loses its
#         protection, but continuing through it is still the shortest way to kick.
#  t=1.0  frame 10: wave finished.   t=1.2 frame 12: kick starts; the handler queues wave.
#  t=1.7  free at 16 (exit time): exit 16 -> 26 launched there, b 22..25; kick finished.
#  t=2.0  b = 25: wave starts (nothing more pending); free from 28.
#  t=2.5  frame 30: wave finished.  t=2.6 idle launches 34 -> 15 at 30 (b 11..14).
#  then every 2.0 s (frames 15..30 and 4 morph frames) the same fork again.
SESSION_2 = [
    ("started", "wave", 105, None, None, None, None, 0.5),
    ("finished", "wave", 110, None, None, None, None, 1.0),
    ("started", "kick", 112, None, None, None, None, 1.2),
    ("finished", "kick", 122, None, None, None, None, 1.7),
    ("transition", None, 122, 116, 126, 0.7, "exit", 1.7),
    ("started", "wave", 125, None, None, None, None, 2.0),
    ("finished", "wave", 130, None, None, None, None, 2.5),
] + [("transition", None, 111, 134, 115, 0.5, "fork", 2.6 + 2.0 * m) for m in range(14)]


@pytest.mark.parametrize("dt", STEPS, ids=["1/60", "1/30", "0.1", "1", "30"])
def test_session_2_handler_commands(tiny, dt):
    s = Sprite(tiny)
    seen = []
    done = set()

    def handler(e):
        seen.append(e)
        if e.kind == "started" and e.action == "wave" and "kick" not in done:
            done.add("kick")
            s.perform("kick")
        elif e.kind == "started" and e.action == "kick" and "wave" not in done:
            done.add("wave")
            s.perform("wave", queue=True)

    s.on_event = handler
    s.perform("wave")
    assert run(s, dt) == []  # all went to the handler
    assert as_rows(seen) == [r[:7] for r in SESSION_2]
    assert [e.time for e in seen] == pytest.approx([r[7] for r in SESSION_2], abs=1e-6)
    # 30 s = 28.6 + 1.4: the launch's morph (4 frames, the first at 28.6) then frames 15..25
    assert repr(s.current) == "FrameView(frame=25)"


@pytest.mark.parametrize("dt", [1 / 60, 0.1, 30.0])
def test_random_session_is_step_independent(tiny, dt):
    """Random playback draws at frame boundaries only, so the step size cannot change it."""
    ref = Sprite(tiny, seed=42, random=True)
    ref_ev = run(ref, 0.1)
    s = Sprite(tiny, seed=42, random=True)
    ev = run(s, dt)
    assert as_rows(ev) == as_rows(ref_ev) and len(ev) > 5
    assert repr(s.current) == repr(ref.current)
    assert s.get_state()["rng"] == ref.get_state()["rng"]


def test_transition_events_and_planned_steps_carry_the_assets_own_kind(tmp_path):
    """A transition event's ``via`` and a planned step's are the crossed transition's
    TransitionKind, the very value the asset holds; the fallbacks' are the runtime's own
    names, which are no transition kind."""
    from peopletex.asset_format.values import TransitionKind
    from peopletex.runtime.events import FALLBACKS, VIA_DISSOLVE, VIA_WRAP

    assert FALLBACKS == ("wrap", "dissolve") and not set(FALLBACKS) & set(TransitionKind)
    asset = tiny_asset(tmp_path)
    kinds = {(t.src + asset.source_start, t.dst + asset.source_start): t.kind for t in asset.transitions}
    s = Sprite(asset, morph_frames=2, end_window=0.3)
    s.perform("kick")
    s.perform("wave", queue=True)
    steps, ev = [], []
    for _ in range(300):
        steps += s.planned_path
        s.update(0.1)
        ev += [e for e in s.poll_events() if e.kind == "transition"]
    assert ev and {e.via for e in ev} == {TransitionKind.EXIT}
    for e in ev:
        assert type(e.via) is TransitionKind and e.via is kinds[(e.src, e.dst)]
    assert steps and all(type(p.via) is TransitionKind and p.via is kinds[(p.src + asset.source_start,
                                                                           p.dst + asset.source_start)]
                         for p in steps)
    chain = chained_asset(tmp_path, 2)  # ends nowhere: the sprite wraps
    wrapped = [e for e in run(Sprite(chain), 0.1) if e.kind == "transition"]
    assert wrapped and all(e.via == VIA_WRAP and e.cost is None and not isinstance(e.via, TransitionKind)
                           for e in wrapped)
    assert VIA_DISSOLVE == "dissolve"
