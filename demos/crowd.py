"""A crowd of background extras: many sprites of one asset, each with its own seed and phase.

The asset is loaded once and shared; each extra is a :class:`peopletex.Sprite`
in random mode (idle playback takes forks at random, the video-texture
playback the paper's section 1 names) starting at its own frame of the
playable graph, at its own speed (plus or minus 8 %), now and then performing
a random action, so no two move in step. Extras stand in depth rows between
a horizon and the bottom of the picture, smaller and higher the farther they
are, some mirrored, and are drawn back to front. Each moves across the stage
by its own root motion (``sprite.root_motion``, scaled with the extra), so a
walking extra walks instead of sliding, and one walking off either edge of
the picture asks to turn round (``sprite.face``), which it does at the next
mirrored join its footage offers. The renderer draws runs of
still frames of one asset with one instanced draw call, so the crowd costs a
few draw calls plus one per extra that is morphing.

Run ``python -m peopletex.demos.crowd [ASSET] -o crowd.mp4`` (without ASSET:
the baked demo sample, made on first use as ``peopletex demo`` does).
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import PeopletexError
from ..runtime.renderer import DrawItem

__all__ = ["Crowd", "Extra", "backdrop", "main"]

#: Height of the nearest extras, as a fraction of the picture height.
NEAR_HEIGHT = 0.42
#: The farthest extras are this fraction of the nearest ones' size.
FAR_SCALE = 0.4
#: The horizon (feet of the farthest extras), as a fraction of the picture height.
HORIZON = 0.5
#: Feet of the nearest extras, as a fraction of the picture height.
GROUND = 0.97
#: Mean seconds between an extra's own random actions.
ACTION_EVERY = 6.0
#: Extras closer than this fraction of the width to an edge turn back toward the middle.
EDGE = 0.06
#: The command line's defaults: how many extras, the picture's size and the clip's length in seconds.
COUNT = 40
SIZE = (1280, 720)
SECONDS = 6.0


@dataclass
class Extra:
    """One member of the crowd: its sprite and where it stands."""

    sprite: object
    x: float
    y: float
    scale: float
    flip: bool
    next_action: float


class Crowd:
    """Many extras of one shared asset.

    Parameters
    ----------
    asset : peopletex.Asset
    count : int
        Number of extras.
    size : (int, int)
        The picture's width and height in pixels.
    seed : int
        Seeds the layout and every extra's own generator (``seed * 1000 + k``).
    actions : bool
        Let extras perform random actions of the alphabet now and then.
    """

    def __init__(self, asset, count: int = COUNT, size=SIZE, seed: int = 0, actions: bool = True):
        from ..runtime.graph import playback_graph
        from ..runtime.sprite import Sprite

        if not isinstance(count, int) or count < 1:
            raise PeopletexError(f"count must be a whole number of at least 1, got {count!r}")
        self.asset = asset
        self.size = (int(size[0]), int(size[1]))
        self.rng = np.random.default_rng([int(seed), 7])
        self.actions = list(playback_graph(asset).performable) if actions else []
        w, h = self.size
        placements = np.asarray(asset.placements)
        live = placements[:, 3] > 0
        person = float(np.median(placements[live, 3])) if live.any() else float(asset.source_size[1])
        near = NEAR_HEIGHT * h / person
        starts = [f for s, e in asset.graph_segments for f in range(s, e)] or [None]
        self.extras: list[Extra] = []
        for k in range(count):
            depth = float(self.rng.uniform(0.0, 1.0)) ** 1.6  # more extras far away than near
            scale = near * (FAR_SCALE + (1.0 - FAR_SCALE) * depth)
            y = h * (HORIZON + (GROUND - HORIZON) * depth)
            x = float(self.rng.uniform(0.04, 0.96)) * w
            start = starts[int(self.rng.integers(len(starts)))]
            sprite = Sprite(asset, seed=int(seed) * 1000 + k, random=True, start_frame=start,
                            time_scale=float(self.rng.uniform(0.92, 1.08)))
            nxt = float(self.rng.exponential(ACTION_EVERY))
            self.extras.append(Extra(sprite, x, y, scale, bool(self.rng.integers(2)), nxt))
        self.extras.sort(key=lambda e: e.y)  # back to front
        self.time = 0.0

    def update(self, dt: float) -> None:
        """Advance every extra by ``dt`` seconds (and start any actions that are due)."""
        self.time += dt
        for e in self.extras:
            if self.actions and self.time >= e.next_action:
                e.sprite.perform(self.actions[int(self.rng.integers(len(self.actions)))])
                e.next_action = self.time + float(self.rng.exponential(ACTION_EVERY))
            e.sprite.update(dt)
            e.sprite.poll_events()  # extras report to nobody
            dx = e.sprite.root_motion[0] * e.scale * (-1.0 if e.flip else 1.0)  # as drawn
            w = self.size[0]
            e.x = min(max(e.x + dx, 0.0), float(w))
            if (e.x < EDGE * w and dx < 0) or (e.x > (1.0 - EDGE) * w and dx > 0):
                if not e.sprite.turning:  # walking off the stage: turn round at the next mirrored join
                    e.sprite.face(-e.sprite.facing)

    def items(self) -> list[DrawItem]:
        """What to draw now, back to front."""
        return [DrawItem(self.asset, e.sprite.current, e.x, e.y, e.scale, e.flip) for e in self.extras]

    def upcoming(self, n: int = 2) -> tuple[list[int], list[float]]:
        """The frames the extras will show over their next ``n`` footage frames (``Sprite.upcoming``)
        and the scale each is drawn at, for ``Renderer.prefetch(asset, frames, scales)``: decoded,
        at the detail level each extra's scale needs, while the current frame is written out."""
        wanted: dict[tuple[int, float], None] = {}
        for e in self.extras:
            for f in e.sprite.upcoming(n):
                wanted.setdefault((f, e.scale))
        return [f for f, _ in wanted], [s for _, s in wanted]

    @property
    def cache_slots(self) -> int:
        """GPU frame slots that hold every extra's frames at once (two each while morphing)."""
        return 2 * len(self.extras) + 8


def backdrop(size, horizon: float = HORIZON) -> np.ndarray:
    """A plain stage: a wall with a soft vertical gradient over a darker floor (uint8 RGB)."""
    w, h = int(size[0]), int(size[1])
    y = np.linspace(0.0, 1.0, h)[:, None]
    wall = np.array([0.30, 0.33, 0.38]) * (0.75 + 0.25 * y / max(horizon, 1e-6))
    floor = np.array([0.20, 0.19, 0.18]) * (0.8 + 0.4 * (y - horizon) / max(1 - horizon, 1e-6))
    rows = np.where(y < horizon - 0.06, wall, floor)  # (h, 3): the floor starts just behind the back row
    return np.ascontiguousarray(np.repeat((np.clip(rows, 0, 1) * 255).astype(np.uint8)[:, None, :], w, axis=1))


def main(argv=None) -> int:
    """``python -m peopletex.demos.crowd [ASSET] -o crowd.mp4``."""
    from ..asset_format import load
    from ..runtime.frame_sink import FrameSink
    from ..runtime.gl_context import headless_context
    from ..runtime.renderer import Renderer
    from ..runtime.stage import parse_size

    ap = argparse.ArgumentParser(prog="python -m peopletex.demos.crowd", description=__doc__.split("\n")[0])
    ap.add_argument("asset", nargs="?", help="a .ptex asset (default: the baked demo sample)")
    ap.add_argument("-o", "--output", default=None,
                    help="a video (.mp4, .avi) or DIR/%%05d.png (default: crowd.mp4 in the cache folder)")
    ap.add_argument("--count", type=int, default=COUNT, help="number of extras (default %(default)s)")
    ap.add_argument("--seconds", type=float, default=SECONDS, help="length (default %(default)g)")
    ap.add_argument("--size", default=f"{SIZE[0]}x{SIZE[1]}", help="WxH (default %(default)s)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the extras' choices (default %(default)s)")
    args = ap.parse_args(argv)
    try:
        size = parse_size(args.size)
        from .demo import cache_dir, demo_asset

        path = demo_asset().path if args.asset is None else Path(args.asset)
        out = args.output or str(cache_dir() / "crowd.mp4")
        with load(path) as asset:
            crowd = Crowd(asset, args.count, size, args.seed)
            fps = float(asset.fps)
            frames = max(1, round(args.seconds * fps))
            sink = FrameSink(out, size, fps)
            try:
                with headless_context() as ctx, Renderer(ctx, size=size, cache_slots=crowd.cache_slots) as r:
                    bg = r.background_image(backdrop(size))
                    for _ in range(frames):
                        r.draw(crowd.items(), background=bg)
                        r.prefetch(asset, *crowd.upcoming())  # decode the next frames while this one is written
                        sink.write(r.read_rgba(premultiplied=True))
                        crowd.update(1.0 / fps)
                    bg.release()
            finally:
                sink.close()
    except PeopletexError as exc:
        print(f"crowd: error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {out}: {frames} frames of {args.count} extras at {size[0]}x{size[1]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
