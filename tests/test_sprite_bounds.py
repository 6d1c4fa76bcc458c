"""Out-of-range and huge integers, and facings that contradict each other, are refused with
SpriteError: in a snapshot, in the settings, in face() and in perform(facing=).

A huge integer is one Python will not write out (more than 4,300 digits): the message
must name the field and its range and describe the number, never format it in full.
"""

from __future__ import annotations

import copy
import random

import pytest

from peopletex.asset_format import load
from peopletex.runtime.sprite import Sprite, SpriteError
from peopletex.runtime.sprite_settings import describe

from asset_builders import TINY, tiny_asset, write_asset
from sprite_helpers import facing_when_started

HUGE = 10 ** 5000  # 5,001 digits
HUGE_VALUES = [HUGE, -HUGE]
SAID = {HUGE: "an integer of 5,001 digits", -HUGE: "a negative integer of 5,001 digits"}

# Two mirrored joins (as in test_sprite_facing.py): a turn at 9 -> 30, and a way back at 31 -> 4.
TWO_MIRRORS = dict(TINY, transitions=TINY["transitions"] + [(9, 30, 0.4, "mirror"), (31, 4, 0.4, "mirror")])


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    return tiny_asset(tmp_path_factory.mktemp("bounds"))


@pytest.fixture(scope="module")
def played(tiny):
    return _play(tiny)


@pytest.fixture(scope="module")
def mirrors(tmp_path_factory):
    a = load(write_asset(tmp_path_factory.mktemp("bounds") / "two.ptex", **TWO_MIRRORS))
    yield a
    a.close()


def _refused(call, *needles):
    """``call()`` raises SpriteError whose message holds every needle and is short."""
    with pytest.raises(SpriteError) as info:
        call()
    msg = str(info.value)
    for needle in needles:
        assert needle in msg, (needle, msg)
    assert len(msg) < 600, msg
    return msg


def test_describe_names_a_huge_integer_by_its_digits():
    assert describe(HUGE) == "an integer of 5,001 digits"
    assert describe(-HUGE) == "a negative integer of 5,001 digits"
    assert describe(HUGE - 1) == "an integer of 5,000 digits"
    assert describe(10 ** 30) == "an integer of 31 digits"
    assert describe(10 ** 30 - 1) == str(10 ** 30 - 1) and describe(2 ** 64) == str(2 ** 64)
    assert describe([1, HUGE, "x"]) == "[1, an integer of 5,001 digits, 'x']"
    assert describe((HUGE,)) == "(an integer of 5,001 digits,)"
    assert describe({HUGE: 2}) == "{an integer of 5,001 digits: 2}"
    assert describe(list(range(20))) == "[0, 1, 2, 3, 4, 5, 6, 7, ...]"
    assert describe(None) == "None" and describe(True) == "True" and describe(0.5) == "0.5"
    assert len(describe("x" * 10_000)) == 80
    assert "digits" in describe(1 << 500_000)  # past the exact count, still no full formatting
    looped = [1, 2]
    looped.append(looped)
    deep = [HUGE]
    for _ in range(10_000):
        deep = [deep]
    assert describe(looped) == "[1, 2, [1, 2, [1, 2, [...]]]]" and describe(deep) == "[[[[...]]]]"


# -- settings ---------------------------------------------------------------------

@pytest.mark.parametrize("value", HUGE_VALUES, ids=["huge", "-huge"])
@pytest.mark.parametrize("name, bounds", [
    ("morph_frames", "in 1..1024"), ("max_pending", "in 1..1048576"), ("max_events", "in 0..1073741824"),
    ("start_frame", "in 0..39"),
])
def test_a_huge_integer_setting_is_refused(tiny, name, bounds, value):
    _refused(lambda: Sprite(tiny, **{name: value}), f"{name} must be {bounds}, got {SAID[value]}")


@pytest.mark.parametrize("name", ["random", "time_scale", "sigma", "end_window", "exit_time", "seed"])
def test_a_huge_integer_in_any_other_setting_is_refused(tiny, name):
    if name == "seed":  # any integer, taken modulo 2**64
        assert Sprite(tiny, seed=HUGE).get_state()["rng"] == HUGE % 2 ** 64
    else:
        _refused(lambda: Sprite(tiny, **{name: HUGE}), name)
    _refused(lambda: Sprite(tiny, **{name: [HUGE]}), name, "[an integer of 5,001 digits]")  # a wrong type holding one


# -- face() and perform(facing=) ------------------------------------------------------

@pytest.mark.parametrize("value", HUGE_VALUES + [[HUGE], (2, HUGE)], ids=["huge", "-huge", "list", "tuple"])
def test_face_refuses_a_huge_integer(tiny, value):
    s = Sprite(tiny)
    _refused(lambda: s.face(value), "face() takes +1 or -1, got", describe(value))
    _refused(lambda: s.perform("kick", facing=value), "face() takes +1 or -1, got", describe(value))
    _refused(lambda: s.perform("kick", queue=True, facing=value), "face() takes +1 or -1")
    assert s.get_state() == Sprite(tiny).get_state()  # nothing was changed


@pytest.mark.parametrize("value", HUGE_VALUES, ids=["huge", "-huge"])
def test_other_calls_refuse_a_huge_integer_without_writing_it_out(tiny, value):
    from peopletex.errors import UnknownActionError

    s = Sprite(tiny)
    for call in (lambda: s.perform(value), lambda: s.time_until(value)):
        with pytest.raises(UnknownActionError) as info:
            call()
        assert describe(value) in str(info.value) and len(str(info.value)) < 600
    _refused(lambda: s.upcoming(value), "upcoming() takes a number of frames", describe(value))
    _refused(lambda: s.update(value), "dt must be", describe(value))
    assert s.get_state() == Sprite(tiny).get_state()


# -- snapshots --------------------------------------------------------------------

def _play(asset):
    """Snapshots of real play: idle, mid-morph, an action playing, a facing held."""
    out = []
    for seed, rand in ((1, False), (2, True)):
        s = Sprite(asset, seed=seed, random=rand)
        s.perform(s.graph.performable[0])
        for _ in range(120):
            s.update(0.05)
            out.append(s.get_state())
    return out


def _snapshot_with(states, path):
    """A snapshot in which every field on ``path`` is checked: mid-morph for the morph numbers,
    an action playing for the occurrence, something pending for the pending names."""
    for st in states:
        if path[0] == "morph" and st["morph"][0] < 0:
            continue
        if path[0] == "occurrence" and st["occurrence"] is None:
            continue
        if path[0] == "pending" and not st["pending"]:
            continue
        return copy.deepcopy(st)
    raise AssertionError(f"no snapshot of real play has {path}")


SNAPSHOT_FIELDS = [
    (("facing",), "1 or -1"), (("turn",), "0 or the other facing"), (("hold",), "0, 1 or -1"),
    (("pos",), "0..39"), (("rng",), "0..2**64-1"), (("clock",), "from 0 to 1e+12"),
    (("acc",), "-4096..4294967295"), (("version",), "version 1"), (("paused",), "True or False"),
    (("locked",), "True or False"), (("action",), "None or an action name"),
    (("asset", 0), "another asset"), (("asset", 1), "another asset"),
    (("morph", 0), "-1..3"), (("morph", 1), "a frames"), (("morph", 2), "a frames"),
    (("morph", 3), "b frames"), (("morph", 4), "b frames"), (("morph", 5), "morph id"),
    (("occurrence", 0), "is not an occurrence"), (("occurrence", 1), "is not an occurrence"),
    (("pending", 0), "a list of action names"),
    (("settings", "morph_frames"), "morph_frames must be in 1..1024"),
    (("settings", "max_pending"), "max_pending must be in 1..1048576"),
    (("settings", "max_events"), "max_events must be in 0..1073741824"),
    (("settings", "random"), "random must be True or False"),
    (("settings", "time_scale"), "time_scale must be a finite number"),
    (("settings", "sigma"), "sigma must be a finite number"),
    (("settings", "end_window"), "end_window must be a finite number"),
    (("settings", "exit_time"), "exit_time must be a finite number"),
]


@pytest.mark.parametrize("value", HUGE_VALUES, ids=["huge", "-huge"])
@pytest.mark.parametrize("path, bounds", SNAPSHOT_FIELDS, ids=[".".join(map(str, p)) for p, _ in SNAPSHOT_FIELDS])
def test_a_huge_integer_in_a_snapshot_field_is_refused(tiny, played, path, bounds, value):
    st = _snapshot_with(played, path)
    holder = st
    for key in path[:-1]:
        holder = holder[key]
    holder[path[-1]] = value
    s = Sprite(tiny, seed=5)
    before = s.get_state()
    msg = _refused(lambda: s.set_state(st), f"sprite snapshot field {path[0]!r}", bounds)
    if path[-1] in ("time_scale", "sigma", "end_window", "exit_time"):  # beyond any float: named by its bits
        assert "an integer of 16610 bits" in msg, msg
    else:
        assert SAID[value] in msg, msg
    assert s.get_state() == before


@pytest.mark.parametrize("tamper", [
    lambda st: st.update(morph=[HUGE] * 7),
    lambda st: st.update(pending=[HUGE]),
    lambda st: st.update(asset=[HUGE, HUGE, HUGE]),
    lambda st: st.update(occurrence=[HUGE]),
    lambda st: st.update({HUGE: 1}),
    lambda st: st["settings"].update(morph_frames=[HUGE]),
])
def test_a_huge_integer_inside_a_wrong_value_is_refused(tiny, tamper):
    st = Sprite(tiny).get_state()
    tamper(st)
    _refused(lambda: Sprite(tiny).set_state(st), "sprite snapshot", "5,001 digits")


# -- facing, turn and hold ---------------------------------------------------------

def _held(mirrors):
    """A real snapshot with a held facing: perform(facing=-1) from facing 1, the turn waiting."""
    s = Sprite(mirrors, start_frame=2)
    s.perform("wave", facing=-1)
    s.update(0.2)
    st = s.get_state()
    assert (st["facing"], st["turn"], st["hold"]) == (1, -1, -1) and st["pending"] == ["wave"]
    return st


@pytest.mark.parametrize("facing, turn, hold, message", [
    (1, -1, 1, "a turn to -1 waits, so that action would start facing -1"),
    (-1, 1, -1, "a turn to 1 waits, so that action would start facing 1"),
    (1, 0, -1, "it faces 1 with no turn waiting, so that action would start facing 1"),
    (-1, 0, 1, "it faces -1 with no turn waiting, so that action would start facing -1"),
    (1, 1, 1, "a turn toward the facing it already has"),
    (-1, -1, -1, "a turn toward the facing it already has"),
    (1, 1, 0, "a turn toward the facing it already has"),
])
def test_contradictory_facing_turn_and_hold_are_refused(mirrors, facing, turn, hold, message):
    st = dict(_held(mirrors), facing=facing, turn=turn, hold=hold)
    s = Sprite(mirrors)
    before = s.get_state()
    _refused(lambda: s.set_state(st), message)
    assert s.get_state() == before


@pytest.mark.parametrize("facing, turn, hold", [
    (1, -1, -1), (-1, 1, 1), (1, 0, 1), (-1, 0, -1), (1, 0, 0), (-1, 0, 0), (1, -1, 0), (-1, 1, 0),
])
def test_agreeing_facing_turn_and_hold_load(mirrors, facing, turn, hold):
    st = dict(_held(mirrors), facing=facing, turn=turn, hold=hold)
    s = Sprite(mirrors)
    s.set_state(st)
    assert (s.facing, s.turning, s.get_state()["hold"]) == (facing, turn != 0, hold)


@pytest.mark.parametrize("first, then", [(-1, 1), (1, -1), (-1, -1)])
def test_face_after_perform_with_a_facing_moves_the_hold(mirrors, first, then):
    s = Sprite(mirrors, start_frame=2)
    s.perform("wave", facing=first)
    s.face(then)
    st = s.get_state()
    assert st["hold"] == (st["turn"] or st["facing"]) == then
    t = Sprite(mirrors)
    t.set_state(st)  # the snapshot real play made loads
    assert facing_when_started(t) == facing_when_started(s)


def test_face_without_a_hold_holds_nothing(mirrors):
    s = Sprite(mirrors, start_frame=2)
    s.perform("wave")
    s.face(-1)
    assert s.get_state()["hold"] == 0


@pytest.mark.parametrize("seed", range(6))
def test_every_snapshot_of_play_with_facings_loads(mirrors, seed):
    """Random perform(facing=), face, cancel and update: each snapshot loads into a twin that
    then plays exactly as the sprite does."""
    rng = random.Random(seed)
    names = list(mirrors.actions)
    s = Sprite(mirrors, seed=seed, random=bool(seed % 2), max_pending=3)
    twin = Sprite(mirrors)
    for _ in range(250):
        op = rng.random()
        if op < 0.2:
            try:
                s.perform(rng.choice(names), queue=rng.random() < 0.4, facing=rng.choice([None, 1, -1]))
            except SpriteError:
                pass  # a full queue, or queue=True with facing= behind a pending action
        elif op < 0.35:
            s.face(rng.choice([1, -1]))
        elif op < 0.4:
            s.cancel()
        else:
            s.update(rng.choice([0.0, 1 / 30, 0.1, 0.35, 1.0]))
        st = s.get_state()
        h = st["hold"]
        assert h == 0 or h == (st["turn"] or st["facing"]), st
        twin.set_state(st)
        assert twin.get_state() == st
    for _ in range(20):
        s.update(0.1)
        twin.update(0.1)
        assert twin.get_state() == s.get_state() and twin.current == s.current
