"""Benchmark of the renderer: sprites per frame at 1280x720, a tenth of them morphing.

Prints, for 1, 10, 100 and 1,000 sprites of one asset drawn into a 1280x720
target over a background image, with none, a tenth or all of them in a
Beier-Neely morph (section 3.2 of the paper):

* frames per second and milliseconds per frame, and the split of a frame's
  time into decoding frames from the asset (``DrawStats.decode_s``),
  uploading them into the texture array (``upload_s``) and drawing
  (the rest, up to ``ctx.finish()``);
* the same scene with every morphing sprite drawn as a plain textured blit of
  its frame a (the morph's cost: morph frame time / blit frame time);
* what a user without an asset would do: seek the source video with OpenCV
  (``CAP_PROP_POS_FRAMES``) and decode the frame each sprite shows, every
  frame. Its cost is measured per seek and multiplied by the number of
  sprites, plus the blit scene's draw time; it leaves out uploading whole
  video frames (and there is no matte), so it is a lower bound. ``x faster``
  is that over the renderer's frame; ``decode x`` the seeking alone over the
  renderer's decode and upload.

First, the renderer's cost on the CPU that drives it (``--cpu`` prints only
this): main-thread CPU per sprite of ``Renderer.draw`` (``time.thread_time()``,
which leaves out llvmpipe's raster threads but counts its vertex work and
triangle set-up, done on the calling thread) and draw calls per frame, for
100, 1,000 and 10,000 sprites with 0 %, 10 % and 100 % of them morphing, and
the wall time of a frame (draw to ``ctx.finish()``) against the same views drawn
again with every texture resident; then a crowd of 1,000 random-mode
``Sprite`` objects, 80 px tall at random places on the target, drawn back to
front: ``Sprite.update`` plus ``Renderer.draw`` given a list of ``DrawItem``,
as game code calls them, per sprite per frame, once the cache holds the frames
they show (``uploads``: frames still uploaded a frame, on average), with
today's game code and with ``Sprite.update_all`` and ``Sprite.draw_items``, in
turn frame by frame (``--crowd`` prints only this; ``--against DIR`` runs
another copy of the package, a folder with its ``__init__.py``, in the same
frames and gives the ratio to it).

Every sprite is at its own phase and advances one footage frame per drawn
frame, as sprites playing at the footage's rate do, so each frame needs one
new frame per sprite. Morphing sprites step through the asset's forks, four
frames per join. Sprites drawn small read their frames at a detail level
(``detail_level``; the 100-sprite grid draws at about 1/4 scale, level 1),
and the cache's memory, ``2 n + 8`` full-size frames, then holds 4**level
times as many: the whole 600-frame asset, once drawn. Rows marked ``~`` hold
only ``2 n + 8`` frames at the level drawn, so every frame streams (decode and
upload each time): the worst case, as with footage too long for the cache.

On a machine without a GPU the numbers are Mesa's llvmpipe (software GL on
the CPU cores): read them as ratios. The asset is the sample footage
(:mod:`peopletex.sample_footage`) at 720x480, baked once into the demo
cache. Run: ``python bench/render.py`` (about a minute after the first bake;
``--frames N`` per measurement, default 60).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace

import cv2
import numpy as np

from peopletex.asset_format import MAX_DETAIL_LEVEL, load
from peopletex.asset_format.image_codecs import level_size
from peopletex.demos.crowd import backdrop
from peopletex.demos.demo import SampleSpec, demo_asset
from peopletex.sample_footage import generate, write_video
from peopletex.runtime.gl_context import standalone_context
from peopletex.runtime.renderer import DrawItem, Renderer, detail_level
from peopletex.runtime.views import FrameView, MorphView

TARGET = (1280, 720)
SPEC = SampleSpec(frames=600, size=(720, 480), fps=30.0, seed=0, background="green")
MORPH_FRAMES = 4


class Scene:
    """``n`` sprites in a grid, each at its own phase; the first ``morphing`` of them in morphs."""

    def __init__(self, asset, n: int, morphing: int, seed: int = 0):
        rng = np.random.default_rng(seed)
        self.asset = asset
        self.n = n
        self.morphing = morphing
        w, h = TARGET
        cols = int(np.ceil(np.sqrt(n * w / h)))
        rows = int(np.ceil(n / cols))
        person = float(np.median(np.asarray(asset.placements)[:, 3]))
        self.scale = min(1.0, 0.9 * (h / rows) / person)
        self.spots = [((c + 0.5) * w / cols, (r + 1) * h / rows - 4) for r in range(rows) for c in range(cols)][:n]
        self.frames = [f for s, e in asset.graph_segments for f in range(s, e)]
        self.phase = rng.integers(0, len(self.frames), size=n)
        forks = [t for t in asset.transitions if len(t.lines)]
        self.forks = forks
        self.fork_phase = rng.integers(0, max(1, len(forks)), size=n)
        self.tick = 0

    def items(self, morph: bool) -> list[DrawItem]:
        out = []
        nf = len(self.frames)
        for k, (x, y) in enumerate(self.spots):
            if k < self.morphing and self.forks:
                j = self.tick % MORPH_FRAMES
                t = self.forks[(self.fork_phase[k] + self.tick // MORPH_FRAMES) % len(self.forks)]
                a = min(t.src + j, self.asset.frame_count - 1)
                b = max(t.dst - MORPH_FRAMES + j + 1, 0)
                view = MorphView(a, b, (j + 1) / (MORPH_FRAMES + 1), t.lines) if morph else FrameView(a)
            else:
                view = FrameView(self.frames[(self.phase[k] + self.tick) % nf])
            out.append(DrawItem(self.asset, view, x, y, self.scale, bool(k % 2)))
        return out

    def upcoming(self, ticks: int, morph: bool) -> list[int]:
        """The frames the next ``ticks`` frames will draw, soonest first (``Sprite.upcoming``'s part)."""
        now = self.tick
        frames: dict[int, None] = {}
        for t in range(1, ticks + 1):
            self.tick = now + t
            for it in self.items(morph):
                v = it.view
                for f in ((v.frame_a, v.frame_b) if isinstance(v, MorphView) else (v.frame,)):
                    frames.setdefault(int(f))
        self.tick = now
        return list(frames)


def measure(ctx, path: Path, n: int, morphing: int, frames: int, resident: bool = False,
            prefetch: bool = False, max_level: int = MAX_DETAIL_LEVEL, stream: bool = False) -> tuple[dict, dict]:
    """Median frame times (ms) of the scene drawn with morphs and drawn as plain blits.

    The two are drawn from two loads of the asset with two renderers (so
    neither finds frames the other decoded), tick by tick, alternating which
    goes first. ``resident``: the scene does not advance, so after the first
    frame nothing is decoded or uploaded (the draw cost alone). ``prefetch``:
    after each draw the frames of the next two are handed to
    ``Renderer.prefetch``, as a game passes ``Sprite.upcoming``, and decode on
    the shared pool while the game does other work (here: nothing; the next
    frame's timer starts at once). ``max_level``: the renderer's coarsest detail
    level (0: every sprite from its full-size crop). The cache has ``2 n + 8``
    full-size slots' memory, which at a detail level holds 4**level times as
    many frames (here: the whole asset, once drawn); ``stream``: it holds
    ``2 n + 8`` frames at the level drawn, so the scene streams as at full size.
    """
    runs = {}
    level = 0
    for key in ("morph", "blit"):
        asset = load(path, cache_frames=0)
        scene = Scene(asset, n, morphing)
        level = detail_level(scene.scale, max_level)  # the renderer's default bias
        slot = level_size(*np.asarray(asset.placements)[:, 2:].max(axis=0), level)
        budget = (2 * n + 8) * slot[0] * slot[1] * 4 if stream else None
        r = Renderer(ctx, size=TARGET, cache_slots=2 * n + 8, cache_bytes=budget, max_level=max_level)
        runs[key] = (asset, r, scene, r.background_image(backdrop(TARGET)), [])
    try:
        for tick in range(frames + 3):
            order = ("morph", "blit") if tick % 2 else ("blit", "morph")
            for key in order:
                asset, r, scene, bg, samples = runs[key]
                items = scene.items(key == "morph")
                ctx.finish()
                t0 = time.perf_counter()
                st = r.draw(items, background=bg)
                ctx.finish()
                dt = time.perf_counter() - t0
                if prefetch and not resident:
                    r.prefetch(asset, scene.upcoming(2, key == "morph"), scene.scale)
                if tick >= 3:  # the first frames compile programs and fill the caches
                    samples.append((dt, st.decode_s, st.upload_s, st.draw_calls))
                if not resident:
                    scene.tick += 1
    finally:
        caught = {}
        for key, (asset, r, scene, bg, samples) in runs.items():
            st = r.cache_stats(asset)  # GPU hits, and the misses whose decode had begun ahead
            caught[key] = (st.hit_rate, st.prefetch_hits / st.misses if st.misses else 0.0)
            bg.release()
            r.release()
            asset.close()
    out = []
    for key in ("morph", "blit"):
        a = np.asarray(runs[key][4]) * (1000.0, 1000.0, 1000.0, 1.0)
        ms, dec, upl = np.median(a[:, 0]), np.median(a[:, 1]), np.median(a[:, 2])
        out.append({"ms": ms, "decode": dec, "upload": upl, "draw": ms - dec - upl, "calls": np.median(a[:, 3]),
                    "hit": caught[key][0], "ahead": caught[key][1], "level": level})
    return out[0], out[1]


def cpu_row(ctx, asset, n: int, morphing: int, frames: int) -> dict:
    """Main-thread CPU of ``Renderer.draw`` per sprite (median over ``frames`` frames, the scene
    advancing a footage frame each), draw calls, and the wall time of a frame advancing and of the
    same views drawn again with every texture resident (median ms)."""
    scene = Scene(asset, n, morphing)
    r = Renderer(ctx, size=TARGET, cache_slots=2 * n + 8)
    cpu, wall, still, calls = [], [], [], []
    try:
        for tick in range(frames + 2):
            items = scene.items(True)
            ctx.finish()
            w0, c0 = time.perf_counter(), time.thread_time()
            st = r.draw(items)
            c1 = time.thread_time()
            ctx.finish()
            w1 = time.perf_counter()
            r.draw(items)  # the same views again: every texture resident
            ctx.finish()
            w2 = time.perf_counter()
            r.draw(items)
            ctx.finish()
            w3 = time.perf_counter()
            if tick >= 2:  # the first frames compile programs and fill the caches
                cpu.append(c1 - c0)
                wall.append(w1 - w0)
                still.append(w3 - w2)
                calls.append(st.draw_calls)
            scene.tick += 1
    finally:
        r.release()
    return {"cpu_us": 1e6 * float(np.median(cpu)) / n, "calls": float(np.median(calls)),
            "wall_ms": 1e3 * float(np.median(wall)), "resident_ms": 1e3 * float(np.median(still))}


class Crowd:
    """``n`` random-mode sprites, ``height`` px tall at random places, drawn back to front by their
    own renderer, with the game code of ``way``: ``"today"``, ``sprite.update(dt)`` for each and
    ``DrawItem(asset, sprite.current, x, y, scale, flip)``; ``"batch"``, ``Sprite.update_all`` and
    ``Sprite.draw_items(sprites, xs, ys, scale, flips)`` (``sprite.draw_item(x, y, scale, flip)``
    each in a copy without it); ``"crowd"``, ``runtime.crowd.Crowd(sprites)``'s ``update(dt)`` and
    ``draw_items(xs, ys, scale, flips)``. ``package``: the package to run (this tree's ``peopletex``,
    or another copy's name)."""

    def __init__(self, ctx, path: Path, n: int, way: str, package: str = "peopletex", height: float = 80.0,
                 seed: int = 0):
        import importlib

        self.sprite_type = importlib.import_module(f"{package}.runtime.sprite").Sprite
        renderer = importlib.import_module(f"{package}.runtime.renderer")
        self.asset = asset = importlib.import_module(f"{package}.asset_format").load(path)
        self.item_type, self.views = renderer.DrawItem, importlib.import_module(f"{package}.runtime.views")
        rng = np.random.default_rng(seed)
        person = float(np.median(np.asarray(asset.placements)[:, 3]))
        self.scale = height / person
        w, h = TARGET
        self.spots = sorted(zip(rng.uniform(0, w, n), rng.uniform(height, h, n)), key=lambda p: p[1])
        self.sprites = [self.sprite_type(asset, seed=seed + k, random=True) for k in range(n)]
        for s in self.sprites:
            s.update(float(rng.uniform(0, 4)))  # each at its own place in the footage
        self.flips = [bool(v) for v in rng.integers(0, 2, n)]
        self.xs, self.ys = [x for x, _ in self.spots], [y for _, y in self.spots]
        self.renderer = renderer.Renderer(ctx, size=TARGET, cache_slots=2 * n + 8)
        self.way = way
        self.crowd = importlib.import_module(f"{package}.runtime.crowd").Crowd(self.sprites) if way == "crowd" else None
        self._small = None

    def play(self, ctx, seconds: float, dt: float) -> None:
        """Play ``seconds`` of the game at ``dt`` a frame, drawing every other frame into a small
        target (the same items and the renderer's same work but the raster's): what the crowd's
        sprites and renderer have seen after that long, without its time on software GL."""
        if self._small is None:
            self._small = ctx.simple_framebuffer((64, 36))
        size = (64, 36)
        for k in range(int(round(seconds / dt))):
            self.update(dt)
            if k % 2:
                self.renderer.draw(self.items(), target=self._small, size=size)
            else:
                for s in self.sprites:
                    s.current
        ctx.finish()

    def update(self, dt: float) -> None:
        if self.way == "crowd":
            self.crowd.update(dt)
        elif self.way == "batch":
            self.sprite_type.update_all(self.sprites, dt)
        else:
            for s in self.sprites:
                s.update(dt)

    def items(self):
        sprites, scale, asset, item = self.sprites, self.scale, self.asset, self.item_type
        if self.way == "crowd":
            return self.crowd.draw_items(self.xs, self.ys, scale, self.flips)
        if self.way == "batch" and hasattr(self.sprite_type, "draw_items"):
            return self.sprite_type.draw_items(sprites, self.xs, self.ys, scale, self.flips)
        if self.way == "batch":
            return [s.draw_item(x, y, scale, f) for s, (x, y), f in zip(sprites, self.spots, self.flips)]
        return [item(asset, s.current, x, y, scale, f) for s, (x, y), f in zip(sprites, self.spots, self.flips)]

    def frame(self, ctx, dt: float) -> tuple[float, float, object, float]:
        """One frame: main-thread CPU of the update and of the draw (items made and drawn), the
        draw's stats, and the share of sprites in an in-between morph."""
        ctx.finish()
        c0 = time.thread_time()
        self.update(dt)
        c1 = time.thread_time()
        items = self.items()
        st = self.renderer.draw(items)
        c2 = time.thread_time()
        ctx.finish()
        morph = self.views.MorphView
        share = float(np.mean([isinstance(it.view, morph) and 0 < it.view.t < 1 for it in items]))
        return c1 - c0, c2 - c1, st, share

    def release(self) -> None:
        self.renderer.release()
        self.asset.close()


class RenderCalls:
    """Main-thread CPU (``time.thread_time``) inside moderngl's ``VertexArray.render`` while on: on
    software GL the driver's vertex work and triangle set-up, which a GPU does itself. The same
    for any copy of the package, since it wraps moderngl's method."""

    def __init__(self):
        import moderngl

        self.seconds = 0.0
        self._cls = moderngl.VertexArray
        self._render = render = moderngl.VertexArray.render
        clock = time.thread_time

        def timed(vao, *args, **kwargs):
            t0 = clock()
            try:
                return render(vao, *args, **kwargs)
            finally:
                self.seconds += clock() - t0

        self._timed = timed

    def __enter__(self) -> RenderCalls:
        self._cls.render = self._timed
        return self

    def __exit__(self, *exc) -> None:
        self._cls.render = self._render


def crowd_table(ctx, path: Path, against: str | None = None, n: int = 1000, frames: int = 12, warm: int = 60,
                steady: float = 0.0) -> None:
    """The crowd (:class:`Crowd`) with today's game code, the batch calls and the ``Crowd`` class
    (where the package has it), and with ``against`` (another copy of the package, today's game
    code and its batch calls) where given, frame by frame in turn: main-thread CPU per sprite,
    median and best of ``frames`` frames after ``warm``, with and without the render calls' own
    time (:class:`RenderCalls`). ``steady``: seconds of the game played first (:meth:`Crowd.play`),
    so that the frames measured are those of a crowd that has played that long."""
    import importlib.util

    print(f"{n:,} random-mode Sprites, 80 px tall at random places, drawn back to front: main-thread CPU per")
    print(f"sprite per frame (update, then Renderer.draw of a list of DrawItem), median and best of {frames} frames")
    print(f"after {steady:g} s played and {warm} frames drawn (every way in turn each frame)")
    head = (f"{'dt':>6} {'game code':>16} {'update us':>9} {'best':>5} {'draw us':>7} {'best':>5} {'total us':>8} "
            f"{'best':>5} {'render':>6} {'w/o render':>10} {'best':>5} {'calls':>5} {'morphing':>8} {'uploads':>7} "
            f"{'/ against':>9} {'w/o render':>10}")
    print(head)
    print("-" * len(head))
    ways = [("today", "peopletex"), ("batch", "peopletex")]
    if importlib.util.find_spec("peopletex.runtime.crowd") is not None:
        ways.append(("crowd", "peopletex"))
    if against:
        ways += [("today", "peopletex_against"), ("batch", "peopletex_against")]
    for dt in (1 / 60, 1 / 30):
        crowds = [Crowd(ctx, path, n, way, package) for way, package in ways]
        got: list[list] = [[] for _ in crowds]
        try:
            if steady > 0:
                for c in crowds:
                    c.play(ctx, steady, dt)
            with RenderCalls() as calls:
                for tick in range(warm + frames):
                    order = list(range(len(crowds)))
                    order = order[tick % len(order):] + order[:tick % len(order)]
                    for k in order:
                        calls.seconds = 0.0
                        u, d, st, share = crowds[k].frame(ctx, dt)
                        if tick >= warm:
                            got[k].append((u, d, st.draw_calls, st.uploads, share, calls.seconds))
        finally:
            for c in crowds:
                c.release()
        rows_of = {w: np.array(rows) for w, rows in zip(ways, got)}
        for (way, package), rows in zip(ways, got):
            a = np.array(rows)
            total = a[:, 0] + a[:, 1]
            bare = total - a[:, 5]
            base = rows_of.get(("batch" if way == "crowd" else way, "peopletex_against"))
            if base is not None:
                ratio = f"{np.median(total / (base[:, 0] + base[:, 1])):>9.2f}"
                ratio += f" {np.median(bare / (base[:, 0] + base[:, 1] - base[:, 5])):>10.2f}"
            else:
                ratio = f"{'-':>9} {'-':>10}"
            label = way if package == "peopletex" else f"{way}, against"
            print(f"{dt:>6.4f} {label:>16} {1e6 * np.median(a[:, 0]) / n:>9.2f} {1e6 * a[:, 0].min() / n:>5.2f} "
                  f"{1e6 * np.median(a[:, 1]) / n:>7.2f} {1e6 * a[:, 1].min() / n:>5.2f} "
                  f"{1e6 * np.median(total) / n:>8.2f} {1e6 * total.min() / n:>5.2f} "
                  f"{1e6 * np.median(a[:, 5]) / n:>6.2f} {1e6 * np.median(bare) / n:>10.2f} {1e6 * bare.min() / n:>5.2f} "
                  f"{np.median(a[:, 2]):>5.0f} {a[:, 4].mean():>8.1%} {a[:, 3].mean():>7.1f} {ratio}")
    print("today: sprite.update(dt) each, DrawItem(asset, sprite.current, ...); batch: Sprite.update_all(sprites, dt),")
    print("Sprite.draw_items(sprites, xs, ys, scale, flips); crowd: Crowd(sprites).update(dt), .draw_items(xs, ys,")
    print("scale, flips). total: update and draw, everything on the main thread; render: of it, the time inside the")
    print("GL render calls (software GL's vertex work and triangle set-up, a GPU's work), median; w/o render: total")
    print("less it. / against: over the other copy's row of the same game code (crowd: its batch) in the same")
    print("frames (median of the ratios).")
    print()


def load_against(directory: str) -> None:
    """Import another copy of the package (a folder holding its ``__init__.py``) as ``peopletex_against``."""
    import importlib.util
    import sys

    root = Path(directory).resolve()
    spec = importlib.util.spec_from_file_location("peopletex_against", root / "__init__.py",
                                                  submodule_search_locations=[str(root)])
    module = importlib.util.module_from_spec(spec)
    sys.modules["peopletex_against"] = module
    spec.loader.exec_module(module)


def cpu_tables(ctx, path: Path) -> None:
    print("Main-thread CPU of Renderer.draw per sprite (time.thread_time), draw calls per frame, and the wall")
    print("time of a frame (to ctx.finish()) against the same views drawn again with every texture resident")
    head = f"{'sprites':>7} {'morph':>6} {'CPU us/sprite':>13} {'calls':>5} {'wall ms':>8} {'resident ms':>11} {'ratio':>5}"
    print(head)
    print("-" * len(head))
    with load(path) as asset:
        for n in (100, 1000, 10000):
            for share in (0.0, 0.1, 1.0):
                frames = {100: 20, 1000: 10, 10000: 4}[n]
                row = cpu_row(ctx, asset, n, int(round(share * n)), frames)
                print(f"{n:>7} {share:>6.0%} {row['cpu_us']:>13.2f} {row['calls']:>5.0f} {row['wall_ms']:>8.1f} "
                      f"{row['resident_ms']:>11.1f} {row['wall_ms'] / row['resident_ms']:>5.2f}")
    print()
    crowd_table(ctx, path)


def flat_table(ctx, path: Path, frames: int = 8) -> None:
    """The choice of ``renderer.FLAT_MORPH_SHARE``: each scene drawn with the morphs' first line pairs
    as flat inputs in every run (share 0) and in none (share above 1), main-thread CPU per sprite
    and the frame's wall time, alternating the two frame by frame."""
    from peopletex.runtime import renderer as renderer_module

    print("Morph line pairs as flat inputs (every run) or read from the line texture (no run):")
    head = f"{'sprites':>7} {'morph':>6} {'flat CPU us':>11} {'flat ms':>8} {'texture CPU us':>14} {'texture ms':>10}"
    print(head)
    print("-" * len(head))
    keep = renderer_module.FLAT_MORPH_SHARE
    try:
        with load(path) as asset:
            for n, share in ((100, 0.1), (100, 0.5), (100, 1.0), (1000, 0.1), (1000, 0.5), (1000, 1.0)):
                scene = Scene(asset, n, int(round(share * n)))
                runs = {k: (Renderer(ctx, size=TARGET, cache_slots=2 * n + 8), [], []) for k in ("flat", "texture")}
                try:
                    for tick in range(frames + 2):
                        items = scene.items(True)
                        for k in (("flat", "texture") if tick % 2 else ("texture", "flat")):
                            r, cpu, wall = runs[k]
                            renderer_module.FLAT_MORPH_SHARE = 0.0 if k == "flat" else 2.0
                            ctx.finish()
                            w0, c0 = time.perf_counter(), time.thread_time()
                            r.draw(items)
                            c1 = time.thread_time()
                            ctx.finish()
                            if tick >= 2:
                                cpu.append(c1 - c0)
                                wall.append(time.perf_counter() - w0)
                        scene.tick += 1
                finally:
                    for r, _, _ in runs.values():
                        r.release()
                f, t = runs["flat"], runs["texture"]
                print(f"{n:>7} {share:>6.0%} {1e6 * np.median(f[1]) / n:>11.2f} {1e3 * np.median(f[2]):>8.1f} "
                      f"{1e6 * np.median(t[1]) / n:>14.2f} {1e3 * np.median(t[2]):>10.1f}")
    finally:
        renderer_module.FLAT_MORPH_SHARE = keep
    print()


def flow_table(ctx, path: Path, frames: int = 8) -> None:
    """The cost of drawing morphs with the asset's baked flows (``asset.morph_flows``) against their
    lines: each scene's morphs take pairs that have a flow, drawn by a renderer with
    ``use_flows=True`` and one with ``use_flows=False``, frame by frame in turn; main-thread CPU
    per sprite of ``Renderer.draw`` and the frame's time with every texture resident."""
    with load(path) as asset:
        flows = asset.morph_flows
        if flows is None or not len(flows):
            print("the asset has no morph flows: no flow table")
            return
        pairs = np.asarray(flows.pairs)
        forks = [t for t in asset.transitions if len(t.lines)]
        lines = forks[0].lines if forks else np.zeros((0, 8), np.float32)
        print(f"Morphs drawn with the asset's flows ({len(flows)} pairs, grids {flows.grid_shape[0]}x"
              f"{flows.grid_shape[1]}) against their lines ({len(lines)} pairs a morph):")
        head = (f"{'sprites':>7} {'morph':>6} {'lines CPU us':>12} {'lines ms':>8} {'flow CPU us':>11} {'flow ms':>8} "
                f"{'flow/lines':>10}")
        print(head)
        print("-" * len(head))
        for n, share in ((10, 1.0), (100, 0.1), (100, 1.0), (1000, 0.1), (1000, 1.0)):
            scene = Scene(asset, n, int(round(share * n)))
            runs = {k: (Renderer(ctx, size=TARGET, cache_slots=2 * n + 8, use_flows=(k == "flow")), [], [])
                    for k in ("lines", "flow")}
            try:
                for tick in range(frames + 2):
                    items = scene.items(False)
                    for k, it in enumerate(items[: scene.morphing]):
                        a, b, m = (int(v) for v in pairs[(k * 7 + tick) % len(pairs)])
                        items[k] = it._replace(view=MorphView(a, b, 0.2 + 0.6 * ((k + tick) % 4) / 3, lines,
                                                              mirror_b=bool(m)))
                    for key in (("lines", "flow") if tick % 2 else ("flow", "lines")):
                        r, cpu, wall = runs[key]
                        ctx.finish()
                        c0 = time.thread_time()
                        r.draw(items)
                        cpu.append(time.thread_time() - c0)
                        ctx.finish()
                        w0 = time.perf_counter()
                        r.draw(items)  # again, every texture resident
                        ctx.finish()
                        wall.append(time.perf_counter() - w0)
                    scene.tick += 1
            finally:
                for r, _, _ in runs.values():
                    r.release()
            (_, lc, lw), (_, fc, fw) = runs["lines"], runs["flow"]
            lc, lw, fc, fw = (float(np.median(v[2:])) for v in (lc, lw, fc, fw))
            print(f"{n:>7} {share:>6.0%} {1e6 * lc / n:>12.2f} {1e3 * lw:>8.1f} {1e6 * fc / n:>11.2f} {1e3 * fw:>8.1f} "
                  f"{fw / lw:>10.2f}")
    print()


def opencv_seek_ms(video: Path, n_frames: int, seeks: int = 60) -> tuple[float, float]:
    """Milliseconds per frame: seek + decode at random frames, and plain sequential decode."""
    rng = np.random.default_rng(1)
    cap = cv2.VideoCapture(str(video))
    picks = rng.integers(0, n_frames, size=seeks)
    t0 = time.perf_counter()
    for f in picks:
        cap.set(cv2.CAP_PROP_POS_FRAMES, int(f))
        ok, _ = cap.read()
        if not ok:
            raise RuntimeError(f"OpenCV could not read frame {f} of {video}")
    seek = (time.perf_counter() - t0) * 1000.0 / seeks
    cap.set(cv2.CAP_PROP_POS_FRAMES, 0)
    t0 = time.perf_counter()
    for _ in range(seeks):
        cap.read()
    seq = (time.perf_counter() - t0) * 1000.0 / seeks
    cap.release()
    return seek, seq


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=60, help="frames per measurement (default 60)")
    ap.add_argument("--cpu", action="store_true", help="only the CPU tables")
    ap.add_argument("--floor", action="store_true",
                    help="the fps table's rows 100 and 100* alone (the scene against its resident floor)")
    ap.add_argument("--flow", action="store_true",
                    help="only the table of morphs drawn with the asset's flows against their lines")
    ap.add_argument("--flat", action="store_true",
                    help="only the table of morph line pairs as flat inputs or from the line texture")
    ap.add_argument("--crowd", action="store_true", help="only the crowd's table (main-thread CPU of game code)")
    ap.add_argument("--against", metavar="DIR",
                    help="with --crowd: another copy of the package (a folder with its __init__.py) drawing the "
                         "same crowd in the same frames")
    ap.add_argument("--crowd-frames", type=int, default=12, metavar="N",
                    help="with --crowd: frames measured after the warm-up (default 12)")
    ap.add_argument("--warm", type=int, default=60, metavar="N",
                    help="with --crowd: frames drawn before the measured ones (default 60)")
    ap.add_argument("--steady", type=float, default=0.0, metavar="SECONDS",
                    help="with --crowd: seconds of the game each crowd plays first, drawing every other frame "
                         "into a small target (default 0)")
    ap.add_argument("--asset", metavar="PATH", type=Path,
                    help="draw this asset file instead of the sample footage's bake (the demo cache's)")
    args = ap.parse_args(argv)

    t0 = time.perf_counter()
    if args.asset is not None:
        if not args.asset.is_file():
            ap.error(f"--asset {args.asset}: no such file")
        made = SimpleNamespace(path=args.asset)
        print(f"asset: {made.path} (given)")
    else:
        made = demo_asset(SPEC)
        print(f"asset: {made.path} ({'cached' if made.cached else f'baked in {made.seconds:.0f} s'})")
    ctx = standalone_context()
    print(f"GL: {ctx.info['GL_RENDERER']}; target {TARGET[0]}x{TARGET[1]}")
    print()
    if args.flat or args.flow:
        (flat_table if args.flat else flow_table)(ctx, made.path)
        ctx.release()
        return 0
    if args.crowd:
        if args.against:
            load_against(args.against)
        crowd_table(ctx, made.path, args.against, frames=args.crowd_frames, warm=args.warm, steady=args.steady)
        ctx.release()
        print(f"total {time.perf_counter() - t0:.0f} s")
        return 0
    if not args.floor:
        cpu_tables(ctx, made.path)
        flow_table(ctx, made.path)
    if args.cpu:
        ctx.release()
        print(f"total {time.perf_counter() - t0:.0f} s")
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        video = write_video(generate(n_frames=SPEC.frames, size=SPEC.size, fps=SPEC.fps, seed=SPEC.seed,
                                     background=SPEC.background), Path(tmp) / "source.mp4")
        seek_ms, seq_ms = opencv_seek_ms(video, SPEC.frames)
    print(f"{args.frames} frames per row")
    with load(made.path) as asset:
        crop = np.asarray(asset.placements)[:, 2:].max(axis=0)
        print(f"footage {SPEC.size[0]}x{SPEC.size[1]}, {asset.frame_count} frames, {asset.encoding} crops "
              f"up to {crop[0]}x{crop[1]}; OpenCV mp4v: seek+decode {seek_ms:.2f} ms/frame, "
              f"sequential decode {seq_ms:.2f} ms/frame")
        print()
        head = (f"{'sprites':>7} {'morph':>5} {'lvl':>3} {'fps':>7} {'ms':>7} {'decode':>7} {'upload':>7} {'draw':>7} "
                f"{'calls':>5} {'GPU hit':>7} {'ahead':>5} | {'blit fps':>8} {'morph/blit':>10} | {'OpenCV ms':>9} "
                f"{'x faster':>8} {'decode x':>8}")
        print(head)
        print("-" * len(head))
        # (sprites, morphing, resident, prefetch, coarsest detail level, streamed at the level)
        top = MAX_DETAIL_LEVEL
        rows = [(1, 0, False, False, top, False), (1, 1, False, False, top, False), (10, 0, False, False, top, False),
                (10, 1, False, False, top, False),
                (10, 10, False, False, top, False), (100, 0, False, False, top, False),
                (100, 10, False, False, top, False), (100, 10, False, False, top, True),
                (100, 10, False, True, top, True), (100, 100, False, False, top, False),
                (100, 10, True, False, top, False), (100, 10, False, False, 0, False),
                (100, 10, False, True, 0, False), (100, 10, True, False, 0, False),
                (1000, 0, False, False, top, False), (1000, 100, False, False, top, False),
                (1000, 1000, False, False, top, False)]
        if args.floor:  # the 100-sprite scene against its resident floor alone
            rows = [(100, 10, False, False, top, False), (100, 10, True, False, top, False)]
        for n, k, resident, ahead, max_level, stream in rows:
            # a thousand sprites take a second or more a frame in software GL: fewer frames there
            m, b = measure(ctx, made.path, n, k, args.frames if n < 1000 else min(args.frames, 6), resident, ahead,
                           max_level, stream)
            cv_ms = n * seek_ms + b["draw"]  # seek and decode per sprite, then at least the same drawing
            ratio = f"{m['ms'] / b['ms']:>10.2f}" if k else f"{'-':>10}"
            streamed = m["decode"] + m["upload"]
            decode_x = f"{n * seek_ms / streamed:>8.1f}" if streamed > 0.01 else f"{'-':>8}"
            label = f"{n:>7}" if not resident else f"{str(n) + '*':>7}"
            label = label if not ahead else f"{str(n) + '+':>7}"
            label = label if max_level else f"{label.strip() + '^':>7}"
            label = label if not stream else f"{label.strip() + '~':>7}"
            print(f"{label} {k:>5} {m['level']:>3} {1000 / m['ms']:>7.1f} {m['ms']:>7.2f} {m['decode']:>7.2f} "
                  f"{m['upload']:>7.2f} {m['draw']:>7.2f} {m['calls']:>5.0f} {m['hit']:>7.0%} {m['ahead']:>5.0%} | "
                  f"{1000 / b['ms']:>8.1f} "
                  f"{ratio} | {cv_ms:>9.1f} {cv_ms / m['ms']:>8.1f} {decode_x}")
    ctx.release()
    print()
    print("100*: the same frame drawn again and again, its frames already on the GPU (the draw cost alone).")
    print("100+: after each draw, the next two frames' crops handed to Renderer.prefetch (decoded ahead on "
          "the shared pool).")
    print("100~: the cache holds 2n+8 frames at the level drawn (at level 0 that is its memory anyway): "
          "every frame streams, the worst case; elsewhere 2n+8 full-size frames' memory, which at a detail "
          "level holds the whole 600-frame asset once it has been drawn.")
    print("100^: every sprite drawn from its full-size crop (max_level=0); elsewhere sprites drawn small read "
          "their frames at the detail level in column 'lvl' (Renderer.max_level, the default).")
    print("GPU hit: share of the frames draws needed that were on the GPU already; ahead: share of the "
          "others whose decode prefetch had begun.")
    print("ms: one frame's median time, split into decode (asset frames to RGBA), upload (into the texture "
          "array) and draw (to ctx.finish()).")
    print("morph/blit: the frame time with the morphing tenth drawn as morphs, over the same frames "
          "drawn as plain blits.")
    print("OpenCV ms: seeking and decoding the source video once per sprite, plus the blit scene's draw "
          "time (no upload, no matte: a lower bound); x faster: that over the renderer's frame;")
    print("decode x: the seeking alone over the renderer's decode + upload (- where nothing was streamed).")
    print(f"total {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
