"""Benchmark of the sprite runtime: update cost at scale, and perform() latency.

Prints, for each asset:

* the time per ``Sprite.update`` per sprite for 1, 100, 1,000 and 10,000
  sprites sharing the asset (a mix of idle, random-mode and commanded
  sprites), at dt = 1/60 s and 1/30 s, with and without reading
  ``sprite.current`` as a renderer would. Goal: at most 10 microseconds per
  sprite per update at 1,000 sprites.
* the latency from ``perform(action)`` to the action's first frame over many
  random requests (random frame, random action), median and 95th percentile
  in seconds of footage, against two baselines that do not command the
  sprite: plain playback (the idle sprite, which follows the footage) and
  video-texture playback (random mode), each waiting until the footage
  reaches that action on its own. Requests the baseline had not served after
  ``--cap`` loops of the footage are counted as "never" and left out of its
  figures.

Assets: a synthetic one built here (plausible motifs, forks and exits),
sample footage from peopletex.sample_footage baked with peopletex.bake
(``--generated``), a real clip from ../shared/footage baked the same way
(``--real NAME``; walk_wall.mp4 by default when the folder is there), and any
baked file given with ``--asset X.ptex``.

Last, the time ``Sprite()`` takes to build the playback graph of chained
two-frame segments (500 to 4,000 of them, each with a gap frame after it and
one transition into the next): once with the last joined back to the first,
once ending nowhere with the action in the last segment, the worst case of
both the liveness fixpoint and the planning tables. Goal: under 0.5 s at
2,000 segments, growing linearly.

Run: ``python bench/runtime.py`` (about a minute); ``--quick`` for the
synthetic asset only with fewer requests; ``--chain-only`` for the chained
segments alone.
"""

from __future__ import annotations

import argparse
import gc
import math
import random
import statistics
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
SHARED = ROOT.parent / "shared" / "footage"

import peopletex  # noqa: E402
from peopletex.asset_format import AssetWriter, load  # noqa: E402
from peopletex.runtime.sprite import Sprite  # noqa: E402


# -- assets --------------------------------------------------------------------


def synthetic_asset(path: Path, n: int = 3000, fps: float = 30.0, seed: int = 0):
    """Footage of 4 actions repeated in random order with rests, and a baker-like transition table.

    Forks join every pair of occurrences of one motif at a random matched
    offset; exits leave from the last frames of each occurrence (and the
    footage's end) for just before the start of every occurrence of every
    other motif, as peopletex.bake makes them.
    """
    rng = random.Random(seed)
    lengths = {0: 40, 1: 52, 2: 36, 3: 60}
    occ: dict[int, list[tuple[int, int]]] = {m: [] for m in lengths}
    t = rng.randrange(10, 30)
    while True:
        m = rng.randrange(4)
        L = lengths[m]
        if t + L + 5 >= n:
            break
        occ[m].append((t, t + L))
        t += L + rng.randrange(8, 40)
    trans = {}
    for m, lst in occ.items():
        for a0, a1 in lst:
            for b0, b1 in lst:
                if a0 != b0:
                    off = rng.randrange(2, lengths[m] - 2)
                    trans[(a0 + off, b0 + off + 1)] = (round(rng.uniform(0.3, 2.0), 3), m, "fork")
    ends = [e for lst in occ.values() for _, e in lst] + [n]
    starts = [(s, m) for m, lst in occ.items() for s, _ in lst]
    for e in ends:
        for s, m in starts:
            if abs(s - e) <= 12:
                continue
            src = e - rng.randrange(2, 10)
            dst = s - rng.randrange(0, 9)
            trans.setdefault((src, dst), (round(rng.uniform(0.8, 4.0), 3), -1, "exit"))
    with AssetWriter(path, encoding="png") as w:
        px = np.full((1, 1, 4), 255, np.uint8)
        for _ in range(n):
            w.add_frame(px)
        w.finish({
            "fps": fps, "source_size": [320, 240],
            "placement": np.tile(np.array([[100, 50, 1, 1]], np.int32), (n, 1)),
            "motifs": [{"id": m, "length": lengths[m], "occurrences": [list(o) for o in lst]}
                       for m, lst in occ.items()],
            "actions": [{"name": nm, "motif": m} for m, nm in enumerate(["wave", "squat", "kick", "jump"])],
            "transitions": [{"from": s, "to": d, "cost": c, "motif": mo, "kind": k,
                             "lines": [[0, 0, 0, 1, 0, 0, 0, 1]]} for (s, d), (c, mo, k) in sorted(trans.items())],
            "graph": {"segments": [[0, n]]},
        })
    return load(path)


def chained_asset(path: Path, segments: int, wrap: bool = True):
    """Two-frame graph segments, each with a gap frame after it and joined to the next by one
    transition (frame ``3i + 1`` to ``3(i + 1)``): the longest chain of forks a plan can need.

    ``wrap``: the last segment joins the first too, and the action is the first two segments,
    so every frame plays forever. Otherwise the chain ends nowhere and the one action is the
    last segment: no frame is alive, and liveness drops one segment at a time back from the
    end, while the plan from the first segment takes every transition.
    """
    n = 3 * segments
    last = 3 * (segments - 1)
    links = segments if wrap else segments - 1
    occurrences = [[0, 2], [3, 5]] if wrap else [[last, last + 2]]
    with AssetWriter(path, encoding="png") as w:
        px = np.full((1, 1, 4), 255, np.uint8)
        for _ in range(n):
            w.add_frame(px)
        w.finish({
            "fps": 30.0, "source_size": [64, 48],
            "placement": np.tile(np.array([[10, 10, 1, 1]], np.int32), (n, 1)),
            "motifs": [{"id": 0, "length": 2, "occurrences": occurrences}],
            "actions": [{"name": "a", "motif": 0}],
            "transitions": [{"from": 3 * i + 1, "to": 3 * (i + 1) % n, "cost": 1.0, "motif": -1, "kind": "exit",
                             "lines": [[0, 0, 0, 1, 0, 0, 0, 1]]} for i in range(links)],
            "graph": {"segments": [[3 * i, 3 * i + 2] for i in range(segments)]},
        })
    return load(path)


def bench_chain(tmp: Path, repeat: int = 3) -> None:
    """Sprite() construction (the shared playback graph) on chained two-frame segments, best of
    ``repeat`` fresh loads (the graph is cached per loaded asset): it should grow linearly."""
    for wrap, label in ((True, "the last joined to the first"), (False, "ending nowhere, the action in the last")):
        print(f"\n== playback graph on chained two-frame segments with gap frames, {label}"
              f" (best of {repeat})")
        print(f"{'segments':>9} {'file KB':>8} {'Sprite() s':>11} {'us/segment':>11}")
        for k in (500, 1000, 2000, 4000):
            path = tmp / f"chain{k}{'w' if wrap else 'd'}.ptex"
            chained_asset(path, k, wrap).close()
            best = math.inf
            for _ in range(repeat):
                with load(path) as a:
                    t0 = time.perf_counter()
                    Sprite(a)
                    best = min(best, time.perf_counter() - t0)
            print(f"{k:9d} {path.stat().st_size / 1000:8.0f} {best:11.3f} {best / k * 1e6:11.1f}")


def baked_asset(footage: Path, out: Path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        peopletex.bake(footage, out)
    return load(out)


def generated_asset(d: Path, frames: int):
    from peopletex.sample_footage import generate, write_video

    fp = generate(n_frames=frames, size=(320, 240), fps=30, seed=0, background="green")
    write_video(fp, d / "generated.mp4")
    return baked_asset(d / "generated.mp4", d / "generated.ptex")


# -- update cost ------------------------------------------------------------------


def make_sprites(asset, count: int):
    sprites = []
    names = asset.actions
    for i in range(count):
        s = Sprite(asset, seed=i, random=(i % 3 == 1), max_events=64)
        sprites.append(s)
    return sprites, names


def time_updates(asset, count: int, dt: float, read_current: bool, seconds: float) -> float:
    """Microseconds per sprite per update, over about ``seconds`` of wall time."""
    sprites, names = make_sprites(asset, count)
    rng = random.Random(count)
    playable = [n for n in names if sprites[0].graph.occurrences[sprites[0].graph.action_index[n]]]
    # warm up one second of footage, so sprites are spread over the asset
    for s in sprites:
        s.update(rng.uniform(0, 3))
    rounds = 3000
    total = 0.0
    done = 0
    gc.disable()
    try:
        while done < rounds:
            # commands between frames, as game code would give them (not timed)
            if playable and done % 30 == 0:
                for j in range(0, count, 3):
                    sprites[j].perform(rng.choice(playable), queue=False)
            t0 = time.perf_counter()
            if read_current:
                for s in sprites:
                    s.update(dt)
                    s.current
            else:
                for s in sprites:
                    s.update(dt)
            total += time.perf_counter() - t0
            done += 1
            if done % 16 == 0:
                for s in sprites:
                    s.poll_events()
            if total > seconds and done >= 3:
                break
    finally:
        gc.enable()
    return total / (done * count) * 1e6


# -- latency ---------------------------------------------------------------------


def first_start(sprite, a: int, cap_frames: int) -> int | None:
    """Frames until the sprite, left alone, brings an occurrence start of action ``a`` on screen."""
    g = sprite.graph
    end_at = g.end_at[a]
    for i in range(1, cap_frames + 1):
        before = sprite.frame
        sprite.update(1 / g.fps)
        if sprite.frame != before and end_at[sprite.frame]:
            return i
    return None


def latency(asset, requests: int, cap: int, seed: int = 0) -> dict:
    rng = random.Random(seed)
    probe = Sprite(asset)
    g = probe.graph
    nodes = [u for s, e in g.segments for u in range(s, e)]
    acts = [i for i, o in enumerate(g.occurrences) if o]
    fps = g.fps
    cap_frames = cap * g.n
    out = {"perform": [], "idle": [], "random": [], "idle_never": 0, "random_never": 0, "checked": 0}
    for r in range(requests):
        u = rng.choice(nodes)
        a = rng.choice(acts)
        name = g.actions[a]
        s = Sprite(asset, start_frame=u, max_events=0)
        s.perform(name)
        frames = round(s.time_until() * fps)
        if r % 20 == 0:  # check the estimate against what happens
            c = Sprite(asset, start_frame=u)
            c.perform(name)
            n = 0
            while not any(e.kind == "started" for e in c.poll_events()):
                c.update(1 / fps)
                n += 1
            assert n == frames, (u, name, n, frames)
            out["checked"] += 1
        out["perform"].append(frames / fps)
        idle = first_start(Sprite(asset, start_frame=u, max_events=0), a, cap_frames)
        if idle is None:
            out["idle_never"] += 1
        else:
            out["idle"].append(idle / fps)
        rnd = first_start(Sprite(asset, start_frame=u, seed=r, random=True, max_events=0), a, cap_frames)
        if rnd is None:
            out["random_never"] += 1
        else:
            out["random"].append(rnd / fps)
    return out


def pct(xs, q):
    if not xs:
        return math.nan
    xs = sorted(xs)
    return xs[min(len(xs) - 1, max(0, math.ceil(q / 100 * len(xs)) - 1))]


# -- main -------------------------------------------------------------------------


def describe(asset) -> str:
    g = Sprite(asset).graph
    occ = sum(len(o) for o in g.occurrences)
    return (f"{asset.frame_count} frames at {asset.fps:g} fps, {len(asset.actions)} actions "
            f"({occ} playable occurrences), {len(asset.transitions)} transitions "
            f"({len(g.forks)} playable), segments {list(g.segments)}")


def bench_asset(label: str, asset, counts, requests: int, cap: int, seconds: float) -> None:
    t0 = time.perf_counter()
    Sprite(asset)  # builds the shared playback graph
    built = time.perf_counter() - t0
    print(f"\n== {label}: {describe(asset)}")
    print(f"playback graph built in {built:.3f} s (once per asset, shared by its sprites)")
    print("update cost, microseconds per sprite per update (1/3 idle, 1/3 random, 1/3 commanded):")
    print(f"{'sprites':>8} {'dt=1/60':>9} {'+current':>9} {'dt=1/30':>9} {'+current':>9}")
    for count in counts:
        row = [time_updates(asset, count, dt, rc, seconds) for dt in (1 / 60, 1 / 30) for rc in (False, True)]
        print(f"{count:>8} " + " ".join(f"{x:9.2f}" for x in row))
    if requests:
        t0 = time.perf_counter()
        lat = latency(asset, requests, cap)
        el = time.perf_counter() - t0
        print(f"latency to an action's first frame, seconds of footage, {requests} random requests "
              f"({lat['checked']} checked frame by frame against time_until; {el:.1f} s):")
        print(f"{'':>26} {'median':>8} {'p95':>8} {'never':>6}")
        for key, label2 in (("perform", "perform()"), ("idle", "baseline: plain playback"),
                            ("random", "baseline: random playback")):
            xs = lat[key]
            never = lat.get(f"{key}_never", 0)
            print(f"{label2:>26} {statistics.median(xs) if xs else math.nan:8.2f} {pct(xs, 95):8.2f} {never:>6}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--asset", action="append", default=[], help="a baked .ptex to include (repeatable)")
    ap.add_argument("--generated", action=argparse.BooleanOptionalAction, default=True,
                    help="bake 1,800 frames of sample footage and include it (default on)")
    ap.add_argument("--real", action="append", default=None,
                    help="a clip of ../shared/footage to bake and include (default walk_wall.mp4 if present)")
    ap.add_argument("--requests", type=int, default=1000, help="random perform() requests per asset")
    ap.add_argument("--cap", type=int, default=20, help="baseline gives up after this many loops of the footage")
    ap.add_argument("--seconds", type=float, default=0.4, help="wall time per update-cost cell")
    ap.add_argument("--quick", action="store_true", help="synthetic asset only, 200 requests")
    ap.add_argument("--chain-only", action="store_true", help="only the chained-segment graph build timings")
    ap.add_argument("--repeat", type=int, default=3, help="fresh loads per chained-segment timing (best kept)")
    args = ap.parse_args(argv)
    counts = (1, 100, 1000, 10000)
    with tempfile.TemporaryDirectory(prefix="peopletex-bench-") as tmp:
        tmp = Path(tmp)
        if args.chain_only:
            bench_chain(tmp, args.repeat)
            return 0
        assets = [("synthetic", synthetic_asset(tmp / "synthetic.ptex"))]
        if args.quick:
            args.requests = min(args.requests, 200)
        else:
            if args.generated:
                t0 = time.perf_counter()
                assets.append(("generated footage (sample_footage, baked)", generated_asset(tmp, 1800)))
                print(f"baked generated footage in {time.perf_counter() - t0:.1f} s")
            real = args.real if args.real is not None else (["walk_wall.mp4"] if (SHARED / "walk_wall.mp4").exists() else [])
            for name in real:
                t0 = time.perf_counter()
                try:
                    a = baked_asset(SHARED / name, tmp / f"{Path(name).stem}.ptex")
                except peopletex.PeopletexError as exc:
                    print(f"real clip {name}: not baked ({exc})")
                    continue
                print(f"baked {name} in {time.perf_counter() - t0:.1f} s")
                assets.append((f"real clip {name} (baked)", a))
        for p in args.asset:
            assets.append((p, load(p)))
        print(f"python {sys.version.split()[0]}, peopletex {peopletex.__version__}")
        for label, asset in assets:
            bench_asset(label, asset, counts, args.requests, args.cap, args.seconds)
        bench_chain(tmp, args.repeat)
    return 0


if __name__ == "__main__":
    sys.exit(main())
