"""The exported web player in headless Chromium, held to ``peopletex render`` and the Python sprite.

The page is served from 127.0.0.1 by a local http.server thread and driven with Playwright
through the system's chromium (``/usr/bin/chromium``, never a downloaded browser), WebGL2 on
SwiftShader. For a fixed seed and command list the page's frames (read back from its canvas)
are compared with the frames :func:`peopletex.runtime.offline.render` writes (what
``peopletex render`` runs) and its events with the Python sprite's.

Tolerance: both draw premultiplied RGBA8 with the same formulas, in float32 on different GL
implementations (llvmpipe here, SwiftShader there); the render's PNGs hold straight alpha,
premultiplied back here, which rounds once more. Every channel of every pixel must lie within
``MAX_LEVELS`` levels, and the mean difference over the frames below ``MEAN_LEVELS``.
"""

from __future__ import annotations

import base64
import functools
import http.server
import shutil
import threading
from pathlib import Path

import cv2
import numpy as np
import pytest
from export_builders import write_textured_asset

from peopletex import Sprite
from peopletex.asset_format import load
from peopletex.export import export_sprite
from peopletex.runtime.morph_params import premultiply
from peopletex.runtime.offline import render

CHROMIUM = Path("/usr/bin/chromium")
MAX_LEVELS = 3
MEAN_LEVELS = 0.02
SIZE = (96, 72)

pytestmark = [
    pytest.mark.skipif(not CHROMIUM.exists(), reason=f"{CHROMIUM} is absent (Debian's chromium; .ci/run installs it)"),
]


@pytest.fixture(scope="module")
def playwright_api():
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        pytest.skip("the playwright package is absent (pip install -e '.[test]')")
    return sync_playwright


class _Quiet(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """An export of the textured test asset (with morph flows for three step pairs), served from 127.0.0.1."""
    root = tmp_path_factory.mktemp("web")
    asset = load(write_textured_asset(root / "textured.ptex", flows=True))
    out = root / "out"
    export_sprite(asset, out)
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(_Quiet, directory=str(out)))
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield asset, f"http://127.0.0.1:{server.server_port}/"
    server.shutdown()
    server.server_close()
    thread.join()
    asset.close()


@pytest.fixture(scope="module")
def browser(playwright_api):
    with playwright_api() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM), headless=True,
                              args=["--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--no-sandbox"])
        yield b
        b.close()


def open_page(browser, url: str):
    page = browser.new_page()
    problems: list[str] = []
    page.on("pageerror", lambda e: problems.append(f"page error: {e}"))
    page.on("console", lambda m: problems.append(f"console {m.type}: {m.text}") if m.type == "error" else None)
    page.goto(url)
    page.wait_for_selector("body[data-ready]", timeout=30_000)
    assert page.evaluate("document.body.dataset.ready") == "1", page.inner_text("#error")
    return page, problems


def python_events(asset, *, seed, random, perform, commands, frames):
    """The Python sprite's events, driven as the page's test hook drives its sprite."""
    s = Sprite(asset, seed=seed, random=random, max_pending=max(8, len(perform)))
    for i, name in enumerate(perform):
        s.perform(name, queue=i > 0)
    events = []
    for k in range(frames):
        for c in commands:
            if c[0] == k:
                if c[1] == "perform":
                    s.perform(c[2], queue=bool(c[3]))
                elif c[1] == "face":
                    s.face(c[2])
                elif c[1] == "cancel":
                    s.cancel()
        s.update(1.0 / asset.fps)
        events += s.poll_events()
    return [dict(kind=e.kind, action=e.action, frame=e.frame, time=e.time, src=e.src, dst=e.dst, cost=e.cost,
                 via=e.via) for e in events]


def assert_same_events(got, want):
    assert len(got) == len(want), f"{len(got)} events in the page, {len(want)} in Python"
    for g, w in zip(got, want):
        t_g, t_w = g.pop("time"), w.pop("time")
        assert g == w
        assert t_g == pytest.approx(t_w, abs=1e-9)


def test_page_frames_and_events_match_peopletex_render(site, browser, gl, tmp_path):
    asset, url = site
    seed, frames, perform = 7, 50, ["kick", "wave"]
    page, problems = open_page(browser, url + f"index.html?test=1&size={SIZE[0]}x{SIZE[1]}")
    got = page.evaluate("(a) => window.peopletex.play(a)",
                        {"seed": seed, "random": True, "perform": perform, "frames": frames})
    page.close()
    assert problems == []
    assert (got["width"], got["height"]) == SIZE

    out = tmp_path / "py"
    result = render(asset, str(out / "%05d.png"), perform=perform, seconds=frames / asset.fps, size=SIZE,
                    seed=seed, random=True, ctx=gl, progress=False)
    assert result.frames == frames
    want_events = [dict(kind=e.kind, action=e.action, frame=e.frame, time=e.time, src=e.src, dst=e.dst,
                        cost=e.cost, via=e.via) for e in result.events]
    kinds = {(e["kind"], e["via"]) for e in want_events}
    assert {("started", None), ("finished", None), ("transition", "fork")} <= kinds, kinds
    assert result.morph_frames >= 8, "the run shows morphs"
    assert_same_events(got["events"], want_events)

    worst, total, drawn = 0, 0.0, 0
    for k in range(frames):
        png = cv2.imread(str(out / f"{k:05d}.png"), cv2.IMREAD_UNCHANGED)[..., [2, 1, 0, 3]]
        want = premultiply(np.ascontiguousarray(png)).astype(int)
        page_px = np.frombuffer(base64.b64decode(got["frames"][k]), np.uint8).reshape(SIZE[1], SIZE[0], 4).astype(int)
        diff = np.abs(page_px - want)
        worst = max(worst, int(diff.max()))
        total += float(diff.mean())
        drawn += int((want[..., 3] > 0).sum() > 100)
        assert diff.max() <= MAX_LEVELS, f"frame {k}: a pixel {diff.max()} levels apart (at most {MAX_LEVELS})"
    print(f"web player vs render: worst {worst} levels, mean {total / frames:.4f}")
    assert drawn == frames, "every frame shows the person"
    assert total / frames < MEAN_LEVELS, f"mean difference {total / frames:.3f} levels"


def test_commands_during_play_give_the_python_sprites_events(site, browser):
    """Random mode, commands mid-run, a queue, a turn by the mirrored join, a cancel: the event
    log equals the Python sprite's, event for event."""
    asset, url = site
    page, problems = open_page(browser, url + "index.html?test=1")
    runs = [
        dict(seed=1, random=True, perform=[], commands=[[30, "perform", "wave", False], [33, "perform", "kick", True],
                                                       [90, "face", -1], [140, "perform", "kick", False],
                                                       [141, "cancel"], [200, "perform", "wave", False]], frames=400),
        dict(seed=12345678901234567, random=True, perform=["wave"], commands=[[60, "face", -1]], frames=300),
        dict(seed=0, random=False, perform=["kick", "wave", "kick"], commands=[], frames=250),
    ]
    for run in runs:
        # the seed as a decimal string: a JSON number would lose the digits of one above 2**53
        got = page.evaluate("(a) => window.peopletex.play(a)", dict(run, seed=str(run["seed"]), read=False))
        want = python_events(asset, **run)
        assert len(want) > 10
        assert_same_events(got["events"], want)
    assert any(e["via"] == "mirror" for e in python_events(asset, **runs[0]))
    page.close()
    assert problems == []


def test_page_plays_on_load_with_no_click(site, browser):
    asset, url = site
    page, problems = open_page(browser, url)
    first = page.inner_text("#status")
    page.wait_for_function("(s) => document.getElementById('status').textContent !== s && "
                           "document.getElementById('status').textContent.startsWith('1.')", arg=first,
                           timeout=20_000)
    buttons = page.locator("#actions button").all_inner_texts()
    assert buttons == ["wave", "kick"]
    page.locator("#actions button", has_text="kick").click()
    page.wait_for_function("document.getElementById('log').textContent.includes('started kick')", timeout=30_000)
    page.close()
    assert problems == []


def test_export_copies_the_player_unchanged(site, tmp_path):
    from importlib import resources

    asset, _ = site
    out = tmp_path / "e"
    export_sprite(asset, out)
    web = resources.files("peopletex.export").joinpath("web")
    for name in ("index.html", "peopletex.js", "sprite.schema.json"):
        assert (out / name).read_bytes() == web.joinpath(name).read_bytes()
    text = (out / "index.html").read_text() + (out / "peopletex.js").read_text()
    assert "http://" not in text and "https://" not in text and "//cdn" not in text, \
        "the player loads nothing from the network"
    shutil.rmtree(out)


def test_page_draws_as_the_numpy_reference(site, browser):
    """Single views drawn by the page against tests/reference_morph.py (what the renderer's
    shaders are held to): still frames as filmed and mirrored, morphs with lines, across the
    mirrored join (frame b its mirror image) and as the mirrored sprite, and a cross-dissolve."""
    from peopletex.runtime.graph import playback_graph
    from reference_morph import frame_anchored, morph_anchored, premultiplied, sprite_grid, to_uint8
    from peopletex.runtime.stage import stage_for

    asset, url = site
    page, problems = open_page(browser, url + f"index.html?test=1&size={SIZE[0]}x{SIZE[1]}&flows=0")  # lines
    g = playback_graph(asset, 4, 10)
    mirror = g.fork_mirror.index(True)
    fork = next(i for i, f in enumerate(g.forks) if f.kind == "fork")
    views = [dict(frame=3, mirrored=False), dict(frame=17, mirrored=True)]
    for fid, t, mirrored in ((fork, 0.4, False), (mirror, 0.6, False), (mirror, 0.2, True)):
        f = g.forks[fid]
        a, b = f.src - 1, max(f.dst - 2, f.bstart)
        views.append(dict(frameA=a, frameB=b, t=t, lines=g.step_lines(fid, a, b).tolist(), mirrored=mirrored,
                          mirrorB=f.kind == "mirror"))
    views.append(dict(frameA=10, frameB=30, t=0.5, lines=[], mirrored=False, mirrorB=False))
    st = stage_for(asset, SIZE)

    def placed(i):
        p = asset.placement(i)
        return premultiplied(np.asarray(asset.frame(i))), (p.x, p.y), (p.feet_x, p.feet_y)

    for v in views:
        got = page.evaluate("(v) => window.peopletex.drawView(v)", v)
        got = np.frombuffer(base64.b64decode(got), np.uint8).reshape(SIZE[1], SIZE[0], 4).astype(int)
        gx, gy = sprite_grid(SIZE, (st.x, st.y), st.scale, v["mirrored"])
        if "frame" in v:
            want = frame_anchored(*placed(v["frame"]), gx, gy)
        else:
            ca, oa, fa = placed(v["frameA"])
            cb, ob, fb = placed(v["frameB"])
            want = morph_anchored(ca, oa, fa, cb, ob, fb, np.array(v["lines"]).reshape(-1, 8), v["t"], gx, gy,
                                  mirror_b=v["mirrorB"])
        want = to_uint8(want).astype(int)
        assert (want[..., 3] > 0).sum() > 200, f"{v}: the reference draws the person"
        diff = np.abs(got - want)
        assert diff.max() <= 2, f"{ {k: v[k] for k in v if k != 'lines'} }: {diff.max()} levels from the reference"
    page.close()
    assert problems == []


def test_flow_steps_drawn_as_the_flow_reference(site, browser):
    """With ?flows=1 (the default, as peopletex render) a morph step whose pair has a baked flow
    is drawn with it, as tests/reference_flow_morph.py draws it; with ?flows=0 with its lines."""
    from reference_flow_morph import flow_morph_anchored

    from peopletex.runtime.graph import playback_graph
    from reference_morph import morph_anchored, premultiplied, sprite_grid, to_uint8
    from peopletex.runtime.stage import stage_for

    asset, url = site
    flows = asset.morph_flows
    g = playback_graph(asset, 4, 10)
    st = stage_for(asset, SIZE)

    def placed(i):
        p = asset.placement(i)
        return premultiplied(np.asarray(asset.frame(i))), (p.x, p.y), (p.feet_x, p.feet_y)

    def fork_of(a, b, m):
        for fid, f in enumerate(g.forks):
            if (f.kind == "mirror") == bool(m) and f.lo <= a <= f.src and max(f.dst - 4, f.bstart) <= b < f.dst:
                return fid
        raise AssertionError(f"no fork shows {(a, b, m)}")

    views = []
    for row, (a, b, m) in enumerate(flows.pairs.tolist()):
        for t, mirrored in ((0.4, False), (0.6, True)):
            views.append((row, dict(frameA=a, frameB=b, t=t, lines=g.step_lines(fork_of(a, b, m), a, b).tolist(),
                                    mirrored=mirrored, mirrorB=bool(m))))
    pages = {flag: open_page(browser, url + f"index.html?test=1&size={SIZE[0]}x{SIZE[1]}&flows={flag}")
             for flag in (0, 1)}
    for row, v in views:
        gx, gy = sprite_grid(SIZE, (st.x, st.y), st.scale, v["mirrored"])
        ca, oa, fa = placed(v["frameA"])
        cb, ob, fb = placed(v["frameB"])
        want_flow = to_uint8(flow_morph_anchored(ca, oa, fa, cb, ob, fb, flows.boxes[row], flows.grids[row], v["t"],
                                                 gx, gy, mirror_b=v["mirrorB"])).astype(int)
        want_lines = to_uint8(morph_anchored(ca, oa, fa, cb, ob, fb, np.array(v["lines"]).reshape(-1, 8), v["t"],
                                             gx, gy, mirror_b=v["mirrorB"])).astype(int)
        assert np.abs(want_flow - want_lines).max() > 20, "the flow draws the step otherwise than its lines"
        for flag, want in ((1, want_flow), (0, want_lines)):
            got = pages[flag][0].evaluate("(v) => window.peopletex.drawView(v)", v)
            got = np.frombuffer(base64.b64decode(got), np.uint8).reshape(SIZE[1], SIZE[0], 4).astype(int)
            diff = np.abs(got - want).max()
            assert diff <= 2, f"flows={flag}, pair {row}, t={v['t']}, mirrored={v['mirrored']}: {diff} levels"
    for page, problems in pages.values():
        page.close()
        assert problems == []
