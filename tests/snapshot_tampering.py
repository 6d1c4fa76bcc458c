"""Tampered sprite snapshots: a hostile value in one field, then set_state and playback.

Shared by ``tests/test_sprite_tamper.py`` (a few hundred cases) and
``bench/tamper.py`` (tens of thousands). A tampered snapshot must either be
refused with :class:`SpriteError` or restore a sprite that then plays: every
``update``, ``current`` and ``poll_events`` after it ends without any error.
"""

from __future__ import annotations

import copy
import math
import random

import numpy as np

from peopletex.runtime.sprite import Sprite, SpriteError

HOSTILE = [
    None, True, False, 0, -1, 1, 2, 3, 7, 2 ** 31, 2 ** 63, 2 ** 64, 2 ** 1100, -(2 ** 63), 10 ** 5000, -(10 ** 5000),
    [10 ** 5000], 0.5, -0.0, 1e-300,
    5e-324, 1e9, 1e300, 1e308, math.inf, -math.inf, math.nan, "", "kick", "wave", "peopletex.sprite", "x" * 50,
    [], [0], [0, 0], [0, 0, 0, 0, 0, 0], [-1, 0, 0, 0, 0, 0], [0, 1, 1, 1, 1, -2], [1, 2], [[1]], {}, {"a": 1},
    np.array([1, 2]), np.int64(3), np.float64(np.nan), b"bytes", (1, 2),
]


def _paths(state) -> list[tuple]:
    out = []
    for k, v in state.items():
        out.append((k,))
        if isinstance(v, dict):
            out += [(k, kk) for kk in v]
        elif isinstance(v, list):
            out += [(k, i) for i in range(len(v))]
    return out


def tamper(state: dict, rng: random.Random) -> dict:
    """A copy of ``state`` with one to three fields replaced by hostile or nearby values."""
    s = copy.deepcopy(state)
    for _ in range(rng.randint(1, 3)):
        path = rng.choice(_paths(s))
        holder = s
        for key in path[:-1]:
            holder = holder[key]
        key = path[-1]
        old = holder[key] if not isinstance(holder, list) or key < len(holder) else None
        if isinstance(old, int) and not isinstance(old, bool) and rng.random() < 0.5:
            new = old + rng.choice([-3, -2, -1, 1, 2, 3, 40, -40])  # a frame or step just out of place
        else:
            new = rng.choice(HOSTILE)
        try:
            holder[key] = new
        except (IndexError, TypeError):
            pass
    return s


def exercise(asset, states: list[dict], cases: int, seed: int = 0) -> dict:
    """Run ``cases`` tampered snapshots; return counts of refused and restored ones.

    Raises whatever other exception a case provokes, with the case attached.
    """
    rng = random.Random(seed)
    counts = {"refused": 0, "restored": 0}
    sprite = Sprite(asset, seed=1)
    for n in range(cases):
        bad = tamper(rng.choice(states), rng)
        try:
            sprite.set_state(bad)
        except SpriteError:
            counts["refused"] += 1
            continue
        except Exception as exc:
            raise AssertionError(f"case {n}: set_state raised {type(exc).__name__}: {exc}; snapshot {bad!r}") from exc
        counts["restored"] += 1
        try:
            for dt in (0.0, 1 / 60, 0.25, 1.0):
                sprite.update(dt)
                sprite.current
                sprite.poll_events()
        except Exception as exc:
            raise AssertionError(f"case {n}: playback after set_state raised {type(exc).__name__}: {exc}; "
                                 f"snapshot {bad!r}") from exc
    return counts


def snapshots(asset) -> list[dict]:
    """Valid snapshots from several moments of play: idle, mid-action, mid-morph, paused, random mode."""
    out = []
    for seed, rand in ((1, False), (2, True), (3, True)):
        s = Sprite(asset, seed=seed, random=rand)
        s.perform(s.graph.performable[0])
        for step in range(120):
            s.update(0.05)
            if step % 15 == 0:
                out.append(s.get_state())
            if step == 60:
                s.pause()
                out.append(s.get_state())
                s.resume()
    return out
