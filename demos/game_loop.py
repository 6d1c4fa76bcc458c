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

With ``--walk`` the game is "walk to where I click": the player clicks a
spot (here a seeded list of clicks, or ``--clicks X,X,...`` in source pixels
from where the character starts) and the character walks there by its own
root motion, steered by :class:`~peopletex.runtime.steering.WalkTo`: it adds
``sprite.root_motion`` to the character's position every tick, picks the
action that carries it the right way (``graph.travel``; facing -1 reverses
it), turns round with ``perform(..., facing=...)`` when the spot is behind
it, and stands at rest once the spot is within half a walk. The asset must hold an action that
travels (without ASSET: the baked walking sample, a figure walking back and
forth across the frame).

Run ``python -m peopletex.demos.game_loop [ASSET] [--rounds 6] [--walk [--clicks X,...]] [-o game.mp4]``
(without ASSET: the baked demo sample).
"""

from __future__ import annotations

import argparse
import sys
from contextlib import contextmanager

import numpy as np

from ..errors import PeopletexError

STEP = 1.0 / 60.0  # the game's fixed tick; the sprite converts it to footage frames itself
TURN_GIVE_UP = 20.0  # seconds the coach waits for a turn
WALK_GIVE_UP = 60.0  # seconds the character may take to reach one click


def play_rounds(asset, rounds: int = 6, seed: int = 0, draw=None, say=print) -> list[tuple[str, float]]:
    """Run the game for ``rounds`` calls; returns (action, seconds from call to start) per round.

    ``draw``, if given, is called with the sprite after every tick.
    """
    from ..runtime.sprite import Sprite
    from .demo import tour

    rng = np.random.default_rng(seed)
    sprite = Sprite(asset, seed=seed)
    performable = sprite.graph.performable
    calls = tour(performable)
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


def walk_to_clicks(asset, clicks, seed: int = 0, draw=None, say=print) -> list[tuple[float, float, float]]:
    """Walk the character to each click in turn; returns (click, where it stopped, seconds) per click.

    Positions are source pixels from where the character starts (+ toward image
    right). The steering is :class:`~peopletex.runtime.steering.WalkTo`'s.
    ``draw``, if given, is called with the sprite, its position and the click
    after every tick.
    """
    from ..runtime.sprite import Sprite
    from ..runtime.steering import WalkTo

    sprite = Sprite(asset, seed=seed)
    walker = WalkTo(sprite, say=say)
    say("actions that travel: " + ", ".join(f"{a} {v:+.0f} px" for a, v in walker.walks.items()) +
        ("; mirrored joins turn the character round" if walker.can_turn else ""))
    clock, results = 0.0, []

    def tick(target):
        nonlocal clock
        walker.update(STEP)                 # the footage moves the character: no foot sliding
        clock += STEP
        if draw is not None:
            draw(sprite, walker.x, target)

    for target in clicks:
        say(f"{clock:6.2f}s  the player clicks at x = {target:+.0f} px (the character is at {walker.x:+.0f})")
        called = clock
        walker.go(target)
        while walker.walking and clock - called < WALK_GIVE_UP:
            tick(target)
        results.append((target, walker.x, clock - called))
        for _ in range(int(0.5 / STEP)):    # a moment at rest before the next click
            tick(target)
    return results


def default_clicks(asset, count: int, seed: int) -> list[float]:
    """``count`` seeded clicks within a source frame's width either side of the start."""
    rng = np.random.default_rng(seed)
    w = float(asset.source_size[0])
    return [float(v) for v in np.round(rng.uniform(-w, w, count))]


def main(argv=None) -> int:
    from ..asset_format import load

    ap = argparse.ArgumentParser(prog="python -m peopletex.demos.game_loop", description=__doc__.split("\n")[0])
    ap.add_argument("asset", nargs="?", help="a .ptex asset (default: the baked demo sample)")
    ap.add_argument("--rounds", type=int, default=6)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--walk", action="store_true",
                    help="walk to where the player clicks (--rounds clicks) instead of the coach's calls")
    ap.add_argument("--clicks", help="with --walk: the clicks, source pixels from the start, e.g. 300,-150")
    ap.add_argument("-o", "--output", help="also draw the game: a video (.mp4) or DIR/%%05d.png")
    args = ap.parse_args(argv)
    try:
        clicks = None
        if args.clicks is not None:
            if not args.walk:
                raise PeopletexError("--clicks is for --walk")
            try:
                clicks = [float(v) for v in args.clicks.split(",")]
            except ValueError:
                raise PeopletexError(f"--clicks {args.clicks!r} is not a list of numbers like 300,-150") from None
        if args.asset is None:
            from .demo import WALKING_SAMPLE, demo_asset

            path = (demo_asset(WALKING_SAMPLE) if args.walk else demo_asset()).path
        else:
            path = args.asset
        with load(path) as asset:
            if args.walk:
                clicks = clicks if clicks is not None else default_clicks(asset, args.rounds, args.seed)
                walked = _walk_and_draw(asset, clicks, args) if args.output else walk_to_clicks(asset, clicks, args.seed)
            elif args.output is None:
                results = play_rounds(asset, args.rounds, args.seed)
            else:
                results = _play_and_draw(asset, args)
    except PeopletexError as exc:
        print(f"game_loop: error: {exc}", file=sys.stderr)
        return 2
    if args.walk:
        off = [abs(t - x) for t, x, _ in walked]
        print(f"{len(walked)} clicks, mean distance from the click when stopped {sum(off) / max(1, len(off)):.0f} px")
        return 0
    waits = [w for _, w in results]
    print(f"{len(results)} rounds, mean wait from call to start {sum(waits) / max(1, len(waits)):.2f}s")
    return 0


@contextmanager
def _drawing(asset, output, size):
    """A headless renderer of ``size``, the sprite's place on it, and ``frame(items, mark=None)``,
    which draws the items and writes the picture (with an optional floor mark at x) to ``output``."""
    from ..runtime.defaults import DEFAULT_BACKGROUND
    from ..runtime.frame_sink import FrameSink
    from ..runtime.gl_context import headless_context
    from ..runtime.stage import stage_for
    from ..runtime.renderer import Renderer

    place = stage_for(asset, size)
    sink = FrameSink(output, size, 60.0)
    try:
        with headless_context() as ctx, Renderer(ctx, size=size) as r:
            def frame(items, mark=None):
                r.draw(items, background=DEFAULT_BACKGROUND)
                img = r.read_rgba(premultiplied=True)
                if mark is not None:
                    cx, y = int(round(mark)), int(round(place.y))
                    if 0 <= cx < size[0]:            # the click: a mark on the floor
                        img[max(0, y - 3):y + 3, max(0, cx - 6):cx + 6] = (255, 60, 40, 255)
                sink.write(img)

            yield place, frame
    finally:
        sink.close()
    print(f"wrote {output}: {sink.count} frames at 60 fps")


def _play_and_draw(asset, args):
    """The same game, drawn at the asset's frame rate with the offline renderer's pieces."""
    with _drawing(asset, args.output, tuple(int(v) for v in asset.source_size)) as (place, frame):
        return play_rounds(asset, args.rounds, args.seed,
                           draw=lambda sprite: frame([(asset, sprite.current, place.x, place.y, place.scale)]))


def _walk_and_draw(asset, clicks, args):
    """The walk, drawn on a stage three source frames wide, the click marked on the floor."""
    sw, sh = (int(v) for v in asset.source_size)
    with _drawing(asset, args.output, (3 * sw, sh)) as (place, frame):
        def draw(sprite, x, target):
            frame([(asset, sprite.current, place.x + x * place.scale, place.y, place.scale)],
                  mark=place.x + target * place.scale)

        return walk_to_clicks(asset, clicks, args.seed, draw=draw)


if __name__ == "__main__":
    sys.exit(main())
