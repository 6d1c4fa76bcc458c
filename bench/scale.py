"""How the motif search and the transitions grow with the footage: 9k, 18k, 36k, 72k frames.

The 9,000-frame 720x480 clip of ``bench/bake.py`` is baked once (chroma key);
its per-frame results (signal, silhouettes, features) are then tiled 2, 4 and
8 times, as footage of the same person doing the same actions for longer,
and the two stages after the per-frame pass run on each: the motif search
(``discover``, K = 5) and the transitions (``build_transitions``). Each length runs
in a process of its own. Printed per length: seconds, the peak resident memory
each stage added, motifs and occurrences found, forks made, and the growth
per doubling.

Usage: python bench/scale.py [--cache DIR] [--up-to 8]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bake import make_clip  # noqa: E402  (the benchmark's own clip)


def stage(inputs: Path, k: int) -> None:
    """In a process of its own: tile the inputs k times, run both stages, print one line of figures.

    Peak memory is the process's peak resident size after the stage less that
    after loading and tiling the inputs (``ru_maxrss``), so each length is
    measured on a fresh process.
    """
    import resource

    from peopletex.bake.discovery import discover
    from peopletex.bake.transitions import build_transitions

    d = np.load(inputs)
    series, valid = np.tile(d["series"], (k, 1)), np.tile(d["valid"], k)
    sil = np.tile(d["silhouettes"], (k, 1))
    feats = {name[2:]: np.tile(d[name], k) for name in d.files if name.startswith("f_")}
    fps = float(d["fps"])
    ends = [int(i) for i in np.flatnonzero(valid[:-1] & ~valid[1:]) + 1] + [len(valid)]

    def rss() -> float:
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # MB (Linux: kB)

    base = rss()
    t = time.perf_counter()
    disc = discover(series, valid, fps, 5)
    t_m = time.perf_counter() - t
    after_m = rss()
    height = float(np.nanmedian(feats["bbox_h"]))
    t = time.perf_counter()
    forks = build_transitions(sil, valid, feats, disc.motifs, ends, max(2, disc.m // 4), 0.03 * height,
                              None, None, fps, None)
    t_t = time.perf_counter() - t
    occ = sum(mo.count for mo in disc.motifs)
    print(f"{len(valid)} {t_m:.3f} {after_m - base:.0f} {len(disc.motifs)} {occ} {t_t:.3f} "
          f"{rss() - base:.0f} {len(forks)}", flush=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cache", default=os.path.join(tempfile.gettempdir(), "peopletex-bench"))
    ap.add_argument("--up-to", type=int, default=8, help="the largest tiling (default 8: 72k frames)")
    ap.add_argument("--stage", nargs=2, metavar=("INPUTS", "K"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.stage:
        stage(Path(args.stage[0]), int(args.stage[1]))
        return 0
    import subprocess

    cache = Path(args.cache)
    cache.mkdir(parents=True, exist_ok=True)
    inputs = cache / "scale_inputs.npz"
    if not inputs.exists():
        clip = make_clip(cache, 9000, (720, 480))
        import peopletex
        from peopletex.bake.pipeline import BakeWarning, bake

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", BakeWarning)
            r = bake(clip, cache / "scale.ptex", motifs=5, segment="chroma")
        with peopletex.load(r.path) as a:
            feats = {f"f_{k}": np.asarray(v) for k, v in a.features.items()}
        np.savez(inputs, series=r.series, valid=r.valid, silhouettes=r.silhouettes, fps=r.fps, **feats)
    print(f"{'frames':>7s} {'motifs s':>9s} {'peak MB':>8s} {'found':>16s} {'transitions s':>14s} "
          f"{'peak MB':>8s} {'forks':>7s}")
    prev = None
    k = 1
    while k <= args.up_to:
        out = subprocess.run([sys.executable, __file__, "--stage", str(inputs), str(k)], capture_output=True,
                             text=True, check=True).stdout.split()
        n, t_m, m_m, found, occ, t_t, m_t, forks = out
        t_m, t_t = float(t_m), float(t_t)
        row = (f"{n:>7s} {t_m:9.2f} {m_m:>8s} {found:>3s} motifs {occ:>5s} occ {t_t:14.2f} {m_t:>8s} {forks:>7s}")
        if prev is not None:
            row += f"   per doubling: motifs {t_m / prev[0]:.2f}x, transitions {t_t / prev[1]:.2f}x"
        print(row, flush=True)
        prev = (t_m, t_t)
        k *= 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
