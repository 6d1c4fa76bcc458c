"""``peopletex demo``: bakes the sample once into the cache, reuses it, renders without a display.

Every test uses a tiny sample (300 frames of 96x72 at 15 fps, the demo's hidden
``--sample`` option) and a cache folder of its own (``XDG_CACHE_HOME``).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from collections import namedtuple

import cv2
import numpy as np
import pytest
from test_window import xvfb  # noqa: F401  (the Xvfb fixture)

import peopletex
from peopletex import cli
from peopletex.demos import demo

TINY = "300,96x72,15"
TINY_SPEC = demo.SampleSpec.parse(TINY)


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    return tmp_path / "cache" / "peopletex"


@pytest.fixture(scope="module")
def baked(tmp_path_factory):
    """The tiny demo asset, baked once for the tests that only need it to be there."""
    folder = tmp_path_factory.mktemp("baked")
    demo.demo_asset(TINY_SPEC, cache=folder, log=lambda line: None)
    return folder


@pytest.fixture
def warm(cache, baked):
    """A cache folder that already holds the tiny demo asset."""
    shutil.copytree(baked, cache)
    return cache


def test_first_run_bakes_then_the_cache_is_reused(cache, monkeypatch):
    from peopletex.bake import pipeline

    logs, bakes, real_bake = [], [], pipeline.bake
    monkeypatch.setattr(pipeline, "bake", lambda *a, **k: bakes.append(k) or real_bake(*a, **k))
    first = demo.demo_asset(TINY_SPEC, log=logs.append)
    assert not first.cached
    assert len(bakes) == 1  # the actions are named after the footage's truth in place, not by a second bake
    with peopletex.load(first.path) as asset:
        assert first.names and set(first.names) <= set(asset.actions)
        for name, motif in first.names.items():
            assert asset.action(name).motif == motif
    assert first.path.parent == cache and first.path.is_file()
    assert first.path.name == f"demo-{demo.cache_key(TINY_SPEC)}.ptex"
    assert logs and "baking" in logs[0]
    # nothing but the asset is left in the cache folder (the work folder is removed)
    assert sorted(p.name for p in cache.iterdir()) == [first.path.name]
    with peopletex.load(first.path) as asset:
        assert asset.frame_count == 300
        assert asset.actions
    stamp = first.path.stat().st_mtime_ns

    def no_bake(*a, **k):
        raise AssertionError("the cached asset should have been used")

    monkeypatch.setattr("peopletex.bake.pipeline.bake", no_bake)
    second = demo.demo_asset(TINY_SPEC, log=logs.append)
    assert second.cached and second.path == first.path
    assert first.path.stat().st_mtime_ns == stamp


def test_an_unreadable_cached_asset_is_baked_again(cache):
    cache.mkdir(parents=True)
    target = cache / f"demo-{demo.cache_key(TINY_SPEC)}.ptex"
    target.write_bytes(b"not an asset")
    logs = []
    got = demo.demo_asset(TINY_SPEC, log=logs.append)
    assert not got.cached
    assert any("unreadable" in line for line in logs)
    with peopletex.load(target) as asset:
        assert asset.frame_count == 300


def test_cache_key_follows_the_recipe(monkeypatch):
    base = demo.cache_key(demo.SampleSpec())
    assert demo.cache_key(demo.SampleSpec()) == base
    assert demo.cache_key(demo.SampleSpec(seed=1)) != base
    assert demo.cache_key(demo.SampleSpec(frames=901)) != base
    monkeypatch.setattr(demo, "BAKE_OPTIONS", {"motifs": 6})
    assert demo.cache_key(demo.SampleSpec()) != base
    monkeypatch.setattr(demo, "BAKE_OPTIONS", {"motifs": 5})
    monkeypatch.setattr(demo, "DEMO_VERSION", demo.DEMO_VERSION + 1)
    assert demo.cache_key(demo.SampleSpec()) != base


def test_cache_dir_follows_xdg(monkeypatch, tmp_path):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert demo.cache_dir() == tmp_path / "peopletex"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert demo.cache_dir() == tmp_path / "home" / ".cache" / "peopletex"
    monkeypatch.setenv("XDG_CACHE_HOME", "relative/path")  # the spec says ignore relative values
    assert demo.cache_dir() == tmp_path / "home" / ".cache" / "peopletex"


Motif = namedtuple("Motif", "id length occurrences")
Action = namedtuple("Action", "name motif occurrences")


class FakeAsset:
    source_start = 10

    def __init__(self, motifs, rest=None):
        self.motifs = motifs
        self.actions = ["rest"] if rest is not None else []
        self._rest = rest

    def action(self, name):
        assert name == "rest"
        return Action("rest", self._rest, ())


class FakeFootage:
    def __init__(self, labels):
        self.labels = labels

    def action_at(self, i):
        return self.labels[i]


def test_action_names_follow_the_truth():
    # source frames 10..: 20 idle, 20 kick, 20 idle, 20 wave, 20 idle
    labels = ["idle"] * 10 + ["idle"] * 20 + ["kick"] * 20 + ["idle"] * 20 + ["wave"] * 20 + ["idle"] * 20
    motifs = [
        Motif(0, 10, ((0, 10), (45, 55))),   # rest frames only
        Motif(1, 10, ((17, 27),)),           # 3 idle + 7 kick
        Motif(2, 10, ((15, 25),)),           # 5 idle + 5 kick: kick too, but a worse match than motif 1
        Motif(3, 10, ((55, 65),)),           # 5 idle + 5 wave: 50 % wave
        Motif(4, 10, ((36, 46),)),           # 4 kick + 6 idle: kick (at least a third), loses to motif 1
        Motif(5, 10, ((38, 48),)),           # 2 kick, 8 idle: idle, but motif 0 matches it better
    ]
    names = demo.action_names(FakeAsset(motifs), FakeFootage(labels))
    assert names == {"idle": 0, "kick": 1, "wave": 3}
    # A rest pose the baker found and named itself is left alone: motif 5 is then the best idle.
    names = demo.action_names(FakeAsset(motifs, rest=0), FakeFootage(labels))
    assert names == {"idle": 5, "kick": 1, "wave": 3}


def test_tour_skips_the_rest_pose():
    assert demo.tour(["idle", "kick", "wave"]) == ["kick", "wave"]
    assert demo.tour(["kick", "wave", "rest"]) == ["kick", "wave"]
    assert demo.tour(["idle"]) == ["idle"]


def test_demo_without_a_display_renders_a_clip_and_prints_its_path(cache, tmp_path, capsys):
    out = tmp_path / "clip.mp4"
    rc = cli.main(["demo", "--sample", TINY, "--seconds", "2", "-o", str(out)])
    text = capsys.readouterr().out
    assert rc == 0
    assert "baked" in text and "no display" in text
    assert text.strip().splitlines()[-1] == str(out)
    cap = cv2.VideoCapture(str(out))
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == 30  # 2 s at the sample's 15 fps
    assert (int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)), int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT))) == (96, 72)
    cap.release()
    # the second run uses the cache and writes the default clip into the cache folder
    rc = cli.main(["demo", "--sample", TINY, "--seconds", "1"])
    text = capsys.readouterr().out
    assert rc == 0
    assert "using the baked demo" in text and "baked " not in text.replace("the baked demo", "")
    assert text.strip().splitlines()[-1] == str(cache / "demo.mp4")
    assert (cache / "demo.mp4").is_file()


def test_no_window_flag_renders_even_with_a_display(warm, tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("DISPLAY", ":12345")  # would fail if a window were tried
    rc = cli.main(["demo", "--sample", TINY, "--no-window", "--seconds", "1", "-o", str(tmp_path / "c.avi")])
    assert rc == 0
    assert (tmp_path / "c.avi").is_file()
    assert "no display" not in capsys.readouterr().out


def test_a_display_that_cannot_open_falls_back_to_a_clip(warm, tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("DISPLAY", ":12345")  # no such X server
    rc = cli.main(["demo", "--sample", TINY, "--seconds", "1", "-o", str(tmp_path / "c.mp4")])
    text = capsys.readouterr().out
    assert rc == 0
    assert "cannot open a window" in text and "rendering a clip instead" in text
    assert (tmp_path / "c.mp4").is_file()


def test_bad_options_exit_2(cache, capsys):
    assert cli.main(["demo", "--sample", "lots"]) == 2
    assert "--sample" in capsys.readouterr().err
    assert cli.main(["demo", "--sample", TINY, "--seconds", "0"]) == 2
    assert "--seconds" in capsys.readouterr().err


def test_bad_size_or_background_is_refused_before_the_bake(cache, capsys, monkeypatch):
    def no_bake(*args, **kw):
        raise AssertionError("the demo baked before checking its arguments")

    monkeypatch.setattr(demo, "demo_asset", no_bake)
    assert cli.main(["demo", "--sample", TINY, "--size", "0x0"]) == 2
    assert "--size" in capsys.readouterr().err
    assert cli.main(["demo", "--sample", TINY, "--background", "not-a-colour-or-file"]) == 2
    assert "background" in capsys.readouterr().err


def test_demo_opens_the_window_under_xvfb(xvfb, warm, tmp_path):  # noqa: F811
    env = dict(os.environ, DISPLAY=xvfb, XDG_CACHE_HOME=str(warm.parent))
    env.pop("WAYLAND_DISPLAY", None)
    shot = tmp_path / "shot.png"
    proc = subprocess.run(
        [sys.executable, "-m", "peopletex", "demo", "--sample", TINY, "--frames", "20", "--keys", "1@3",
         "--screenshot", str(shot)],
        env=env, capture_output=True, text=True, timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    assert "using the baked demo" in proc.stdout and "keys 1 " in proc.stdout
    img = cv2.imread(str(shot), cv2.IMREAD_UNCHANGED)
    assert img is not None and img.shape == (480, 640, 4)  # 96x72 scaled up to 480 tall
    person = (abs(img[..., :3].astype(int) - img[0, 0, :3].astype(int)).max(axis=2) > 40).sum()
    assert person > 2000


# -- the other demos: the crowd and the game loop -------------------------------------


@pytest.fixture(scope="module")
def figure(tmp_path_factory):
    from test_render_cli import write_figure_asset

    path = write_figure_asset(tmp_path_factory.mktemp("figure") / "figure.ptex")
    with peopletex.load(path) as asset:
        yield asset


def test_crowd_extras_differ_and_stand_back_to_front(figure):
    from peopletex.demos.crowd import Crowd

    crowd = Crowd(figure, count=12, size=(320, 180), seed=3)
    ys = [e.y for e in crowd.extras]
    assert ys == sorted(ys)
    scales = [e.scale for e in crowd.extras]
    assert all(b >= a for a, b in zip(scales, scales[1:]))  # nearer is bigger
    frames = {it.view.frame for it in crowd.items() if hasattr(it.view, "frame")}
    assert len(frames) >= 4  # different phases
    for _ in range(30):
        crowd.update(1 / 15)
    assert len({e.sprite.time for e in crowd.extras}) == 1  # one shared clock ...
    assert len({e.sprite.frame for e in crowd.extras}) >= 4  # ... and still out of step
    again = Crowd(figure, count=12, size=(320, 180), seed=3)
    assert [(e.x, e.y, e.flip) for e in again.extras] == [(e.x, e.y, e.flip) for e in crowd.extras]


def test_crowd_script_writes_frames(figure, tmp_path, capsys):
    from peopletex.demos import crowd

    rc = crowd.main([str(figure.path), "-o", str(tmp_path / "c" / "%03d.png"), "--count", "6",
                     "--seconds", "0.2", "--size", "160x90"])
    assert rc == 0
    files = sorted((tmp_path / "c").glob("*.png"))
    assert len(files) == 3
    img = cv2.imread(str(files[0]), cv2.IMREAD_UNCHANGED)
    assert img.shape == (90, 160, 4) and (img[..., 3] == 255).all()
    back = crowd.backdrop((160, 90))[..., ::-1]
    assert (abs(img[..., :3].astype(int) - back).max(axis=2) > 40).sum() > 100  # extras over the backdrop


def test_game_loop_gets_every_called_action_started(figure):
    from peopletex.demos.game_loop import play_rounds

    said = []
    results = play_rounds(figure, rounds=4, seed=2, say=said.append)
    assert len(results) == 4
    assert {a for a, _ in results} <= {"kick", "wave"}
    assert all(w >= 0 for _, w in results)
    assert sum("coach says" in s for s in said) == 4
    assert sum(" started " in s for s in said) == 4


def test_cache_key_follows_the_baker_source(monkeypatch):
    base = demo.cache_key(demo.SampleSpec())
    monkeypatch.setattr(demo, "code_fingerprint", lambda: "0" * 16)
    assert demo.cache_key(demo.SampleSpec()) != base


def test_crowd_extras_walk_by_root_motion_and_turn_at_the_edges(tmp_path):
    from asset_builders import TINY, write_asset

    from peopletex.demos.crowd import EDGE, Crowd

    n = TINY["n"]
    rm = np.zeros((n, 2), np.float32)
    rm[:, 0] = 2.0  # the footage walks right, 2 px a frame
    spec = dict(TINY, transitions=TINY["transitions"] + [(9, 30, 0.4, "mirror"), (29, 10, 0.4, "mirror")],
                root_motion=rm)
    with peopletex.load(write_asset(tmp_path / "walker.ptex", **spec)) as asset:
        crowd = Crowd(asset, count=1, size=(200, 100), seed=1, actions=False)
        e = crowd.extras[0]
        e.x, e.flip = 0.95 * 200, False  # near the right edge, walking right
        xs, facings, joining = [], [], []
        for _ in range(200):
            crowd.update(0.1)
            xs.append(e.x)
            facings.append(e.sprite.facing)
            joining.append(e.sprite.in_transition)
        assert -1 in facings and max(xs) <= 200 and min(xs) >= 0  # it turned round and stayed on stage
        steps, f, plain = np.diff(xs), np.array(facings[1:]), ~np.array(joining[1:])
        # outside joins it moved by its root motion: right facing as filmed, left turned round
        assert (steps[plain & (f == 1)] >= 0).all() and (steps[plain & (f == -1)] <= 0).all()
        assert (steps != 0).any() and EDGE < 0.5


def test_game_loop_turns_round_where_the_footage_has_mirrored_joins(tmp_path):
    from asset_builders import TINY, write_asset

    from peopletex.demos.game_loop import play_rounds

    spec = dict(TINY, transitions=TINY["transitions"] + [(9, 30, 0.4, "mirror"), (29, 10, 0.4, "mirror")])
    said = []
    with peopletex.load(write_asset(tmp_path / "turns.ptex", **spec)) as asset:
        results = play_rounds(asset, rounds=3, seed=2, say=said.append)
    assert len(results) == 2 and all(a in ("wave", "kick") for a, _ in results)  # rounds 1, 2: actions
    assert any("coach says 'turn round'" in line for line in said)
    assert any("morph across the mirror join" in line for line in said)
    assert any("turned round, now mirrored" in line for line in said)


def _travelling_asset(tmp_path):
    from asset_builders import TINY, write_asset

    rm = np.zeros((TINY["n"], 2), np.float32)
    rm[6:10, 0] = rm[26:30, 0] = 10.0   # a wave carries the feet 40 px right; nothing else travels
    spec = dict(TINY, transitions=TINY["transitions"] + [(9, 30, 0.4, "mirror"), (29, 10, 0.4, "mirror")],
                root_motion=rm)
    return peopletex.load(write_asset(tmp_path / "travel.ptex", **spec))


def test_the_graph_says_how_far_each_action_travels(tmp_path):
    from peopletex.runtime.sprite import Sprite

    with _travelling_asset(tmp_path) as asset:
        g = Sprite(asset).graph
        assert g.travel("wave") == (40.0, 0.0) and g.travel("kick") == (0.0, 0.0)
        with pytest.raises(peopletex.UnknownActionError):
            g.travel("fly")


def test_walk_to_clicks_reaches_each_click_by_root_motion(tmp_path):
    from peopletex.demos.game_loop import walk_to_clicks
    from peopletex.runtime.steering import walks_of

    said, seen = [], []
    with _travelling_asset(tmp_path) as asset:
        from peopletex.runtime.sprite import Sprite

        assert walks_of(Sprite(asset).graph) == {"wave": 40.0}
        clicks = [150.0, -40.0, 10.0]  # the second is behind it: it must turn round to walk left
        results = walk_to_clicks(asset, clicks, seed=1, say=said.append,
                                 draw=lambda s, x, t: seen.append((x, t, s.root_motion[0])))
    assert [t for t, _, _ in results] == clicks
    for target, x, _ in results:
        assert abs(target - x) <= 0.5 * 40.0 + 2.0, (target, x)  # stopped within half a walk
    # the position is the sum of the root motion the game read off the sprite every tick
    assert np.isclose(seen[-1][0], sum(m for _, _, m in seen))
    assert sum("the player clicks" in line for line in said) == 3
    assert any("after turning round" in line for line in said)


def test_walk_to_clicks_refuses_an_asset_that_never_travels(figure):
    from peopletex.demos.game_loop import walk_to_clicks
    from peopletex.runtime.steering import NoWalkError

    with pytest.raises(NoWalkError, match="no action of this asset travels"):
        walk_to_clicks(figure, [100.0], say=lambda line: None)


def test_the_walking_sample_bakes_its_walks_apart_and_the_character_walks_to_clicks(tmp_path):
    from peopletex.demos.game_loop import walk_to_clicks
    from peopletex.runtime.steering import walks_of
    from peopletex.runtime.sprite import Sprite

    made = demo.demo_asset(demo.WALKING_SAMPLE, cache=tmp_path, log=lambda line: None)
    with peopletex.load(made.path) as asset:
        # the travel channel tells the two walks apart and from standing
        assert asset.bake_settings["signal_used"] == "multi+travel"
        assert {"walk_left", "walk_right", "squat", "kick", "rest"} <= set(asset.actions)
        walks = walks_of(Sprite(asset).graph)
        assert set(walks) == {"walk_left", "walk_right"}
        assert walks["walk_right"] > 100 and walks["walk_left"] < -100  # about 0.4 of the 320 px width
        results = walk_to_clicks(asset, [200.0, -150.0], seed=0, say=lambda line: None)
    for target, x, _ in results:
        assert abs(target - x) <= 0.5 * max(abs(v) for v in walks.values()) + 4


def test_the_crowd_says_what_its_extras_show_next(figure):
    from peopletex.demos.crowd import Crowd

    crowd = Crowd(figure, count=5, size=(320, 180), seed=2)
    frames, scales = crowd.upcoming(3)
    union = []
    for e in crowd.extras:  # each extra's own forecast (held to what it then shows in test_sprite)
        union += [(f, e.scale) for f in e.sprite.upcoming(3) if (f, e.scale) not in union]
    assert list(zip(frames, scales)) == union and len(frames) >= 3
