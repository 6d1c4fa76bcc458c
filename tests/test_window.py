"""``peopletex play``: the glfw window under Xvfb: keys, frames read back, resizing, closing.

The fixture starts its own ``Xvfb`` server, which takes a free display number itself; the
tests skip (saying so) only where the Xvfb binary is not installed.
"""

from __future__ import annotations

import os
import select
import shutil
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import pytest
from test_render_cli import SIZE, write_figure_asset

from peopletex import cli
from peopletex.asset_format import load


def _die_with_parent() -> None:
    """In the Xvfb child: get SIGTERM if the test process dies without tearing down (Linux)."""
    try:
        import ctypes
        import signal

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


@pytest.fixture(scope="module")
def xvfb():
    """An Xvfb server for this module; yields its DISPLAY value."""
    exe = shutil.which("Xvfb")
    if exe is None:
        pytest.skip("the Xvfb binary is not installed (apt-get install xvfb) so no window can be tested")
    # -displayfd: the server takes a free display number itself (no race with another server
    # starting at the same time) and writes it to the pipe once it accepts connections
    read_end, write_end = os.pipe()
    proc = subprocess.Popen([exe, "-displayfd", str(write_end), "-screen", "0", "800x600x24", "-nolisten", "tcp"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, pass_fds=(write_end,),
                            preexec_fn=_die_with_parent)
    os.close(write_end)
    number = b""
    deadline = time.monotonic() + 10  # up to 10 s for the server to come up
    with os.fdopen(read_end, "rb", buffering=0) as pipe:
        while not number.endswith(b"\n") and time.monotonic() < deadline:
            if not select.select([pipe], [], [], 0.1)[0]:
                continue
            chunk = pipe.read(16)
            if not chunk:  # the server closed the pipe: it exited
                break
            number += chunk
    if not number.strip().isdigit():
        exited = proc.poll() is not None
        proc.kill()
        proc.wait(timeout=10)
        err = proc.stderr.read().decode(errors="replace") if exited else "no display number in 10 s"
        raise RuntimeError(f"Xvfb did not start: {err}")
    n = int(number)
    yield f":{n}"
    proc.terminate()
    try:
        proc.wait(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()


@pytest.fixture(scope="module")
def figure(tmp_path_factory) -> Path:
    return write_figure_asset(tmp_path_factory.mktemp("figure") / "figure.ptex")


@pytest.fixture
def player(xvfb, figure, monkeypatch):
    monkeypatch.setenv("DISPLAY", xvfb)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    from peopletex.runtime.window import Player

    with load(figure) as asset:
        p = Player(asset, size=(192, 144), vsync=False, title="test")
        try:
            yield p
        finally:
            p.close()


def frame(p, dt=1 / 15):
    p.step(dt)
    img = p.read_rgba()
    p.present()
    return img


def test_window_shows_the_sprite_and_keys_drive_it(player):
    glfw = player._glfw
    assert player.fb_size == (192, 144)
    assert player.actions == ["kick", "wave"]
    assert "idle" in player.title and "1 kick" in player.title and "2 wave" in player.title
    img = frame(player)
    assert img.shape == (144, 192, 4)
    bg = img[0, 0, :3].astype(int)
    person = np.abs(img[..., :3].astype(int) - bg).max(axis=2) > 40
    assert person.sum() > 500
    ys, xs = np.nonzero(person)
    assert abs(xs.mean() - 96) < 15  # standing in the middle

    # 2 performs wave: the title says so, and the picture changes as the sprite plays
    player.on_key(player.window, glfw.KEY_2, 0, glfw.PRESS, 0)
    assert player.sprite.pending == ("wave",) or player.sprite.action == "wave"
    assert "wave" in player.title
    seen, titles = [], []
    for _ in range(40):
        seen.append(frame(player))
        titles.append(player.title)
    assert any(not np.array_equal(a, b) for a, b in zip(seen, seen[1:]))
    assert any("performing wave" in t for t in titles)

    # key repeats and releases do nothing; an unbound number does nothing
    player.on_key(player.window, glfw.KEY_1, 0, glfw.RELEASE, 0)
    player.on_key(player.window, glfw.KEY_9, 0, glfw.PRESS, 0)

    # R toggles random mode (and the title)
    player.press("r")
    assert player.sprite.random and "random" in player.title
    player.press("r")
    assert not player.sprite.random and "footage" in player.title

    # T asks to turn round, and again takes the request back
    assert "as filmed" in player.title and not player.sprite.turning
    player.press("t")
    assert player.sprite.turning or player.sprite.facing == -1
    if player.sprite.turning:
        player.press("t")
        assert not player.sprite.turning

    # space pauses: frames stop changing; space again resumes
    player.press("space")
    assert player.sprite.paused and "paused" in player.title
    a, b = frame(player), frame(player)
    assert np.array_equal(a, b)
    player.press("space")
    assert not player.sprite.paused

    # Esc asks the loop to stop
    assert not player.should_close
    player.press("esc")
    assert player.should_close


def test_key_1_performs_the_first_action_and_its_start_is_on_screen(player):
    glfw = player._glfw
    widths = []
    player.on_key(player.window, glfw.KEY_1, 0, glfw.PRESS, 0)  # kick
    seen_performing = False
    for _ in range(60):
        img = frame(player)
        bg = img[0, 0, :3].astype(int)
        person = np.abs(img[..., :3].astype(int) - bg).max(axis=2) > 40
        xs = np.nonzero(person.any(axis=0))[0]
        widths.append(xs.max() - xs.min())
        seen_performing |= player.sprite.action == "kick"
    assert seen_performing
    assert max(widths) > 1.4 * min(widths)  # the kick widens the silhouette


def test_resize_goes_through_the_framebuffer_callback(player):
    glfw = player._glfw
    frame(player)
    glfw.set_window_size(player.window, 320, 100)
    for _ in range(100):
        player.present()
        if player.fb_size == (320, 100):
            break
        time.sleep(0.01)
    assert player.fb_size == (320, 100)
    assert player.resizes >= 1
    assert player.renderer.size == (320, 100)
    img = frame(player)
    assert img.shape == (100, 320, 4)
    # the sprite is re-placed: centred in the new width and scaled to the new height
    bg = img[0, 0, :3].astype(int)
    person = np.abs(img[..., :3].astype(int) - bg).max(axis=2) > 40
    ys, xs = np.nonzero(person)
    assert abs(xs.mean() - 160) < 15
    assert ys.max() - ys.min() < 100 * 0.8
    # a minimized (0 x 0) framebuffer draws nothing and raises nothing
    player.on_framebuffer_size(player.window, 0, 0)
    player.step(1 / 15)


def test_close_is_clean_and_idempotent(xvfb, figure, monkeypatch):
    monkeypatch.setenv("DISPLAY", xvfb)
    from peopletex.runtime.window import Player

    with load(figure) as asset:
        p = Player(asset, vsync=False, visible=False)
        assert p.fb_size == (SIZE[0] * 480 // SIZE[1], 480)  # small footage is scaled up to 480 tall
        frame(p)
        p.close()
        assert p.window is None and p.renderer is None and p.should_close
        p.close()


def test_play_command_under_xvfb(xvfb, figure, tmp_path):
    shot = tmp_path / "shot.png"
    env = dict(os.environ, DISPLAY=xvfb)
    env.pop("WAYLAND_DISPLAY", None)
    proc = subprocess.run(
        [sys.executable, "-m", "peopletex", "play", str(figure), "--size", "192x144", "--frames", "30",
         "--keys", "1@2,r@10", "--screenshot", str(shot)],
        env=env, capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    img = cv2.imread(str(shot), cv2.IMREAD_UNCHANGED)
    assert img is not None and img.shape == (144, 192, 4)
    bg = img[0, 0, :3].astype(int)
    person = np.abs(img[..., :3].astype(int) - bg).max(axis=2) > 40
    assert person.sum() > 500


def test_play_without_a_display_exits_2(figure, monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    rc = cli.main(["play", str(figure)])
    err = capsys.readouterr().err
    assert rc == 2
    assert "no display" in err and "peopletex render" in err


def test_bad_key_hook_exits_2(figure, capsys):
    rc = cli.main(["play", str(figure), "--keys", "1-3"])
    assert rc == 2
    assert "KEY@FRAME" in capsys.readouterr().err



def test_a_window_opens_beside_a_headless_context_and_gives_it_back(gl, xvfb, figure, monkeypatch):
    # The EGL context is current on this thread; GLX cannot be made current beside it
    # (libglvnd), so the player parks it and makes it current again on close.
    monkeypatch.setenv("DISPLAY", xvfb)
    from peopletex.runtime.window import Player

    before = gl.simple_framebuffer((4, 4))
    before.use()
    before.clear(1.0, 0.0, 0.0, 1.0)
    with load(figure) as asset:
        with Player(asset, size=(96, 72), vsync=False, visible=False) as p:
            img = frame(p)
            assert img.shape == (72, 96, 4)
    fbo = gl.simple_framebuffer((4, 4))
    fbo.use()
    fbo.clear(0.0, 1.0, 0.0, 1.0)
    assert fbo.read(components=4)[:4] == bytes((0, 255, 0, 255))
    assert before.read(components=4)[:4] == bytes((255, 0, 0, 255))
    gl.detect_framebuffer(0).use()  # never leave a released framebuffer bound
    fbo.release()
    before.release()


def test_a_click_walks_the_character_there_by_its_root_motion(xvfb, tmp_path, monkeypatch, figure):
    from asset_builders import TINY, write_asset

    from peopletex.runtime.steering import NoWalkError
    from peopletex.runtime.window import Player, WindowError

    monkeypatch.setenv("DISPLAY", xvfb)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    rm = np.zeros((TINY["n"], 2), np.float32)
    rm[6:10, 0] = rm[26:30, 0] = 3.0  # a wave carries the feet 12 source px right
    spec = dict(TINY, transitions=TINY["transitions"] + [(9, 30, 0.4, "mirror"), (29, 10, 0.4, "mirror")],
                root_motion=rm)
    with load(write_asset(tmp_path / "walker.ptex", **spec)) as asset:
        p = Player(asset, size=(192, 144), vsync=False, title="test", walk=True)
        try:
            st = p.stage
            goal = st.x + 30 * st.scale  # 30 source px to the right of where it starts
            p.click(goal)
            assert "walking to x=+30" in p.title and "click: walk there" in p.title
            for _ in range(200):
                frame(p, 1 / asset.fps)
                if not p.walker.walking:
                    break
            assert abs(p.walker.x - 30) <= 0.5 * 12 + 1  # stopped within half a walk
            p.click(st.x - 20 * st.scale)  # behind it: it turns round to walk left
            for _ in range(300):
                frame(p, 1 / asset.fps)
                if not p.walker.walking:
                    break
            assert abs(p.walker.x + 20) <= 0.5 * 12 + 1 and p.sprite.facing == -1
        finally:
            p.close()
    with load(figure) as asset:
        with pytest.raises(NoWalkError):
            Player(asset, size=(64, 64), vsync=False, walk=True)
        p = Player(asset, size=(64, 64), vsync=False)
        try:
            with pytest.raises(WindowError, match="walk=True"):
                p.click(10)
        finally:
            p.close()
