"""The transition caps against what they cost and what they buy, on 9,000 frames.

The baker joins at most ``MAX_FORK_OCCURRENCES`` occurrences of a motif with
forks and keeps the cheapest ``EXITS_PER_MOTIF`` exits from each place into
each motif (``bake/transitions.py``). The 9,000-frame 720x480 clip of
``bench/bake.py`` is baked once per setting (each cap varied with the other
at its default) and printed per setting: the transitions stage's seconds, the
joins made, the playable frames, the median and 90th-percentile join cost
(the silhouette error of the pair the morph crosses: lower is a cleaner
morph), and ``perform()``'s latency (seconds until a random action's first
frame from a random frame, ``Sprite.time_until``; median and 90th percentile
over the same requests for every setting).

Usage: python bench/caps.py [--cache DIR] [--requests 400]
"""

from __future__ import annotations

import argparse
import os
import random
import sys
import tempfile
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bake import make_clip  # noqa: E402  (the benchmark's own clip)

SETTINGS = [("MAX_FORK_OCCURRENCES", 12), ("MAX_FORK_OCCURRENCES", 24), ("MAX_FORK_OCCURRENCES", 48),
            ("EXITS_PER_MOTIF", 1), ("EXITS_PER_MOTIF", 6)]


def latency(asset, requests: int, seed: int = 0) -> np.ndarray:
    from peopletex.runtime.sprite import Sprite

    rng = random.Random(seed)
    g = Sprite(asset).graph
    nodes = [u for s, e in g.segments for u in range(s, e)]
    acts = [g.actions[i] for i, o in enumerate(g.occurrences) if o]
    out = []
    for _ in range(requests):
        s = Sprite(asset, start_frame=rng.choice(nodes), max_events=0)
        s.perform(rng.choice(acts))
        out.append(s.time_until())
    return np.asarray(out)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cache", default=os.path.join(tempfile.gettempdir(), "peopletex-bench"))
    ap.add_argument("--requests", type=int, default=400)
    args = ap.parse_args()
    cache = Path(args.cache)
    cache.mkdir(parents=True, exist_ok=True)
    clip = make_clip(cache, 9000, (720, 480))

    import peopletex
    from peopletex.bake import transitions
    from peopletex.bake.pipeline import BakeWarning, bake

    defaults = {name: getattr(transitions, name) for name, _ in SETTINGS}
    print(f"{clip.name}, chroma key; defaults {defaults}\n")
    print(f"{'setting':28s} {'trans s':>7s} {'joins':>6s} {'playable':>8s} {'cost p50':>8s} {'cost p90':>8s} "
          f"{'perform p50':>11s} {'p90':>6s}")
    for name, value in SETTINGS:
        setattr(transitions, name, value)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", BakeWarning)
                r = bake(clip, cache / "caps.ptex", motifs=5, segment="chroma")
        finally:
            setattr(transitions, name, defaults[name])
        costs = np.array([f.cost for f in r.transitions])
        playable = sum(e - s for s, e in r.segments)
        with peopletex.load(r.path) as asset:
            lat = latency(asset, args.requests)
        mark = " (default)" if value == defaults[name] else ""
        print(f"{name + ' ' + str(value) + mark:28s} {r.timings['transitions']:7.2f} {len(costs):6d} {playable:8d} "
              f"{np.median(costs):8.4f} {np.percentile(costs, 90):8.4f} {np.median(lat):11.2f} "
              f"{np.percentile(lat, 90):6.2f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
