"""Game code driving one sprite: a fixed-step loop, commands out, events back.

A tiny "coach says" game. Every round the coach calls out one action of the
asset's alphabet (never its rest pose); the game tells the sprite to
``perform`` it, asks how long until it starts (``time_until``), and scores the
round when the sprite reports the action ``started`` and ``finished``. Where
the footage has mirrored joins, every third call is "turn round" instead: the
game calls ``face`` and waits for the ``mirror`` transition. Game code never looks at frames: it
sends commands and reads events, and the sprite finds its way through the
footage's forks and morphs on its own (sections 3 to 3.2 of the paper). The
frames are only drawn if an output is given.

Run ``python -m peopletex.demos.game_loop [ASSET] [--rounds 6] [-o game.mp4]``
(without ASSET: the baked demo sample).
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from ..errors import PeopletexError

STEP = 1.0 / 60.0  # the game's fixed tick; the sprite converts it to footage frames itself
TURN_GIVE_UP = 20.0  # seconds the coach waits for a turn


def play_rounds(asset, rounds: int = 6, seed: int = 0, draw=None, say=print) -> list[tuple[str, float]]:
    """Run the game for ``rounds`` calls; returns (action, seconds from call to start) per round.

    ``draw``, if given, is called with the sprite after every tick.
    """
    from ..runtime.sprite import Sprite

    rng = np.random.default_rng(seed)
    sprite = Sprite(asset, seed=seed)
    performable = sprite.graph.performable
    calls = [a for a in performable if a not in ("idle", "rest")] or list(performable)
    can_turn = bool(sprite.graph.mirror_at)
    clock, results = 0.0, []
    for r in range(rounds):
        if can_turn and r % 3 == 2:
            sprite.face(-sprite.facing)             # turn round at the nearest mirrored join
            say(f"{clock:6.2f}s  round {r + 1}: coach says 'turn round'")
            called = clock
            while sprite.turning and clock - called < TURN_GIVE_UP:
                sprite.update(STEP)
                clock += STEP
                if draw is not None:
                    draw(sprite)
                for ev in sprite.poll_events():
                    if ev.kind == "transition":
                        say(f"{ev.time:6.2f}s    morph across the {ev.via} join {ev.src} -> {ev.dst}")
            if sprite.turning:
                sprite.face(sprite.facing)          # no mirrored join within reach: stop waiting
                say(f"{clock:6.2f}s    no mirrored join within {TURN_GIVE_UP:g}s; the coach gives up")
            else:
                way = "as filmed" if sprite.facing > 0 else "mirrored"
                say(f"{clock:6.2f}s    turned round, now {way} ({clock - called:.2f}s after the call)")
            continue
        action = calls[int(rng.integers(len(calls)))]
        sprite.perform(action)                      # the command: replaces anything pending
        eta = sprite.time_until()                   # exact while nothing else is commanded
        say(f"{clock:6.2f}s  round {r + 1}: coach says {action!r}; the sprite starts it in {eta:.2f}s")
        called, done = clock, False
        while not done:
            sprite.update(STEP)
            clock += STEP
            if draw is not None:
                draw(sprite)
            for ev in sprite.poll_events():             # drained after the step: safe to command here
                if ev.kind == "transition":
                    say(f"{ev.time:6.2f}s    morph across the {ev.via} join {ev.src} -> {ev.dst}")
                elif ev.kind == "started" and ev.action == action:
                    results.append((action, ev.time - called))
                    say(f"{ev.time:6.2f}s    {action} started ({ev.time - called:.2f}s after the call)")
                elif ev.kind in ("finished", "interrupted") and ev.action == action:
                    say(f"{ev.time:6.2f}s    {action} {ev.kind}")
                    done = True
    return results


def main(argv=None) -> int:
    from ..asset_format import load

    ap = argparse.ArgumentParser(prog="python -m peopletex.demos.game_loop", description=__doc__.split("\n")[0])
    ap.add_argument("asset", nargs="?", help="a .ptex asset (default: the baked demo sample)")
    ap.add_argument("--rounds", type=int, default=6)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("-o", "--output", help="also draw the game: a video (.mp4) or DIR/%%05d.png")
    args = ap.parse_args(argv)
    try:
        if args.asset is None:
            from .demo import demo_asset

            path = demo_asset().path
        else:
            path = args.asset
        with load(path) as asset:
            if args.output is None:
                results = play_rounds(asset, args.rounds, args.seed)
            else:
                results = _play_and_draw(asset, args)
    except PeopletexError as exc:
        print(f"game_loop: error: {exc}", file=sys.stderr)
        return 2
    waits = [w for _, w in results]
    print(f"{len(results)} rounds, mean wait from call to start {sum(waits) / max(1, len(waits)):.2f}s")
    return 0


def _play_and_draw(asset, args):
    """The same game, drawn at the asset's frame rate with the offline renderer's pieces."""
    from ..runtime.offline import DEFAULT_BACKGROUND, _FrameSink, headless_context, stage_for
    from ..runtime.renderer import Renderer

    size = tuple(int(v) for v in asset.source_size)
    place = stage_for(asset, size)
    sink = _FrameSink(args.output, size, 60.0)
    try:
        with headless_context() as ctx, Renderer(ctx, size=size) as r:
            def draw(sprite):
                r.draw([(asset, sprite.current, place.x, place.y, place.scale)], background=DEFAULT_BACKGROUND)
                sink.write(r.read_rgba(premultiplied=True))

            results = play_rounds(asset, args.rounds, args.seed, draw=draw)
    finally:
        sink.close()
    print(f"wrote {args.output}: {sink.count} frames at 60 fps")
    return results


if __name__ == "__main__":
    sys.exit(main())
