"""A sprite's settings: one frozen type, its defaults written once, read by the sprite, the
playback graph and the snapshot."""

from __future__ import annotations

import dataclasses
import inspect

import pytest

from peopletex.runtime import defaults
from peopletex.runtime.graph import PlaybackGraph, playback_graph
from peopletex.runtime.sprite import Sprite, SpriteError
from peopletex.runtime.sprite_settings import SETTING_NAMES, SpriteSettings, end_window_frames
from peopletex.runtime.sprite_snapshot import SETTING_KEYS

from asset_builders import tiny_asset


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    return tiny_asset(tmp_path_factory.mktemp("tiny"))


def test_the_defaults_are_those_of_runtime_defaults():
    s = SpriteSettings()
    assert (s.random, s.sigma) == (False, None)
    assert (s.time_scale, s.morph_frames, s.end_window, s.exit_time, s.max_pending, s.max_events) == (
        defaults.TIME_SCALE, defaults.MORPH_FRAMES, defaults.END_WINDOW, defaults.EXIT_TIME,
        defaults.MAX_PENDING, defaults.MAX_EVENTS)
    graph_defaults = inspect.signature(PlaybackGraph).parameters
    assert graph_defaults["morph_frames"].default == defaults.MORPH_FRAMES
    assert inspect.signature(playback_graph).parameters["morph_frames"].default == defaults.MORPH_FRAMES


def test_settings_are_frozen_and_checked_when_made():
    s = SpriteSettings(morph_frames=6)
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.morph_frames = 2
    with pytest.raises(SpriteError, match="morph_frames must be in 1..1024"):
        SpriteSettings(morph_frames=0)
    with pytest.raises(SpriteError, match="exit_time must be in"):
        s.replace(exit_time=0)
    assert s.replace(exit_time=1).exit_time == 1.0 and type(s.replace(exit_time=1).exit_time) is float
    assert s.morph_frames == 6  # replace made a new one


def test_the_first_bad_setting_in_field_order_is_the_one_named():
    with pytest.raises(SpriteError, match="^time_scale"):
        SpriteSettings(time_scale=-1, morph_frames=0, max_events=-1)
    with pytest.raises(SpriteError, match="^morph_frames"):
        SpriteSettings(morph_frames=0, max_events=-1)


def test_the_snapshot_keys_are_the_settings_fields(tiny):
    assert SETTING_NAMES == tuple(f.name for f in dataclasses.fields(SpriteSettings))
    assert SETTING_KEYS == frozenset(SETTING_NAMES)
    sprite = Sprite(tiny, morph_frames=3, exit_time=1.0, random=True)
    st = sprite.get_state()["settings"]
    assert list(st) == list(SETTING_NAMES)
    assert st == sprite.settings.as_dict() == dataclasses.asdict(sprite.settings)
    assert sprite.settings == SpriteSettings(morph_frames=3, exit_time=1.0, random=True)


def test_a_sprite_takes_settings_by_name_over_a_settings_value(tiny):
    base = SpriteSettings(morph_frames=6, max_pending=2)
    s = Sprite(tiny, settings=base, max_pending=3)
    assert s.settings == base.replace(max_pending=3)
    assert s.morph_frames == 6 and s.graph.k == 6
    assert Sprite(tiny, settings=base).settings is base
    with pytest.raises(TypeError, match="morph_frame.*its settings are random, time_scale"):
        Sprite(tiny, morph_frame=3)
    with pytest.raises(SpriteError, match="settings must be a SpriteSettings"):
        Sprite(tiny, settings={"morph_frames": 3})


def test_the_setters_replace_the_settings_and_a_bad_value_changes_nothing(tiny):
    s = Sprite(tiny)
    before = s.settings
    s.random = True
    s.time_scale = 2.5
    assert s.settings == before.replace(random=True, time_scale=2.5)
    assert s.get_state()["settings"]["time_scale"] == 2.5 and s.random
    with pytest.raises(SpriteError, match="time_scale must be at most"):
        s.time_scale = 1e9
    with pytest.raises(SpriteError, match="random must be True or False"):
        s.random = "yes"
    assert s.settings == before.replace(random=True, time_scale=2.5)


def test_the_graphs_default_end_window_is_the_sprites_in_frames(tiny):
    frames = end_window_frames(defaults.END_WINDOW, float(tiny.fps))
    assert frames == max(1, round(defaults.END_WINDOW * float(tiny.fps)))
    g = playback_graph(tiny)
    assert g.end_window == frames and g.k == defaults.MORPH_FRAMES
    assert Sprite(tiny).graph is g  # one shared graph for the default settings
    assert PlaybackGraph(tiny).end_window == frames
    assert Sprite(tiny, end_window=0.0).graph.end_window == 1  # at least one frame
