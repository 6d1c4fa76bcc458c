"""Benchmark of detail levels: which level draws a small sprite closest to the picture it stands for.

A sprite drawn at a fraction of its footage size covers many crop pixels per
target pixel. The truth for such a pixel is the mean of the crop over it; it is
approximated here by drawing the same sprite 8x larger from its full-size crop
(level 0) and averaging each 8x8 block of that picture (premultiplied). For
frames of an asset at scales from about 1/2 to 1/9 this prints the mean
absolute error (levels of 255, RGBA premultiplied, over the pixels either
picture covers) of the sprite drawn from each detail level up to
``floor(log2(1 / scale))``, and the level the renderer picks
(:func:`~peopletex.runtime.renderer.detail_level`). This table chose
``DETAIL_BIAS``; docs/renderer.md has it for the demo asset and a real clip.

Run: ``python bench/detail_levels.py [--asset PATH] [--frames N]`` (default:
the demo asset, 20 frames a scale).
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from peopletex.asset_format import load
from peopletex.demos.demo import SampleSpec, demo_asset
from peopletex.runtime.gl_context import standalone_context
from peopletex.runtime.renderer import Renderer, detail_level
from peopletex.runtime.views import FrameView

SPEC = SampleSpec(frames=600, size=(720, 480), fps=30.0, seed=0, background="green")
SUPER = 8
SCALES = (0.48, 0.42, 0.36, 0.30, 0.24, 0.21, 0.17, 0.14, 0.11)


def picture(r: Renderer, asset, frame: int, scale: float, side: int, feet) -> np.ndarray:
    """The sprite drawn with its feet at ``feet`` into a ``side`` x ``side`` target, premultiplied."""
    r.resize((side, side))
    r.draw([(asset, FrameView(frame), feet[0], feet[1], scale)])
    return r.read_rgba(premultiplied=True).astype(np.float64)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--asset", help="a .ptex file (default: the demo asset)")
    ap.add_argument("--frames", type=int, default=20)
    args = ap.parse_args(argv)
    path = args.asset or demo_asset(SPEC).path
    ctx = standalone_context()
    print(f"GL: {ctx.info['GL_RENDERER']}; asset {path}; {args.frames} frames a scale")
    print(f"{'scale':>6} {'picked':>6} | mean error drawn from level 0, 1, ... (the best *)")
    # detail_bias=0 with max_level=k draws from level k wherever floor(log2(1 / scale)) >= k
    renderers = [Renderer(ctx, (8, 8), max_level=k, detail_bias=0.0) for k in range(4)]
    with load(path) as asset:
        heights = np.asarray(asset.placements)[:, 3]
        frames = [int(f) for f in np.flatnonzero(heights > 0)]
        picks = [frames[i] for i in np.linspace(0, len(frames) - 1, args.frames).round().astype(int)]
        top = int(heights.max())
        for scale in SCALES:
            side = int(np.ceil(top * scale)) + 8
            feet = (side / 2, side - 4.0)
            levels = min(3, int(math.floor(math.log2(1 / scale))))
            err = np.zeros(levels + 1)
            for f in picks:
                big = picture(renderers[0], asset, f, scale * SUPER, side * SUPER, (feet[0] * SUPER, feet[1] * SUPER))
                truth = big.reshape(side, SUPER, side, SUPER, 4).mean(axis=(1, 3))
                for k in range(levels + 1):
                    got = picture(renderers[k], asset, f, scale, side, feet)
                    seen = (got[..., 3] > 0) | (truth[..., 3] > 0)
                    err[k] += np.abs(got - truth)[seen].mean() / len(picks)
            best = int(np.argmin(err))
            cells = "  ".join(f"{e:5.2f}{'*' if k == best else ' '}" for k, e in enumerate(err))
            print(f"{scale:>6.2f} {detail_level(scale):>6} | {cells}")
    for r in renderers:
        r.release()
    ctx.release()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
