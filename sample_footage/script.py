"""Scripts: what the figure does when, and the true action segments that come of it.

The default script (shuffled rounds of :data:`ACTIONS` with rests between),
:func:`walking_script`, scripts given as entries, and :func:`actions_found`,
which scores a bake's motifs against the segments.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from ..errors import PeopletexError, UnknownActionError
from .actions import ACTION_SECONDS, ACTIONS, IDLE, MORE_ACTION_SECONDS, MORE_ACTIONS, WALKS

MIN_REPEATS = 3
TEMPO_VARIATION = 0.10
AMPLITUDE_VARIATION = 0.10
REST_SECONDS = (0.5, 1.5)  # range of a rest when the footage is long enough
MIN_REST_SECONDS = 0.15


class Segment(NamedTuple):
    """One true action segment: frames ``start`` to ``end`` (end exclusive)."""

    action: str
    start: int
    end: int


@dataclass(frozen=True)
class ScriptItem:
    """One entry of the footage's script.

    Attributes
    ----------
    action : str
        An action of :data:`ACTIONS`, or :data:`IDLE` for a rest.
    start, end : int
        Frames, end exclusive.
    amplitude : float
        Size of the movement relative to the nominal action (1.0 = nominal).
    x : float
        Horizontal position of the body during the item, as a fraction of the frame
        width from its centre. A rest walks from the previous item's position to this one.
    """

    action: str
    start: int
    end: int
    amplitude: float = 1.0
    x: float = 0.0

    @property
    def frames(self) -> int:
        return self.end - self.start


def actions_found(segments: Sequence[Segment], motifs) -> int:
    """How many planted actions one motif captures: most of their segments, few strays.

    An action counts as found when one motif's occurrences (``(start, end)``
    frame ranges, end exclusive) cover at least two thirds of the action's
    segments (each by half its length) and at least two thirds of the
    occurrences lie on a segment of that action.
    """

    def ov(a, b):
        return max(0, min(a[1], b[1]) - max(a[0], b[0]))

    found = 0
    for action in sorted({s.action for s in segments}):
        segs = [(s.start, s.end) for s in segments if s.action == action]
        for mo in motifs:
            rec = np.mean([any(ov(o, s) >= 0.5 * (s[1] - s[0]) for o in mo.occurrences) for s in segs])
            prec = np.mean([any(ov(o, s) >= 0.5 * min(o[1] - o[0], s[1] - s[0]) for s in segs)
                            for o in mo.occurrences])
            if rec >= 0.66 and prec >= 0.66:
                found += 1
                break
    return found


def min_frames(fps: float = 30.0) -> int:
    """Fewest frames for the default script to hold each action :data:`MIN_REPEATS` times at ``fps``."""
    rest_min = max(1, math.ceil(MIN_REST_SECONDS * fps))
    per_round = sum(ACTION_SECONDS.values()) * fps * (1 + TEMPO_VARIATION) + len(ACTIONS) * (rest_min + 1)
    return int(math.ceil(MIN_REPEATS * per_round)) + rest_min


def default_script(n: int, fps: float, rng: np.random.Generator, drift: float) -> list[ScriptItem]:
    """Shuffled rounds of every action with rests between, fitted to ``n`` frames.

    Each round holds each action once, in a new order (never the same action twice
    in a row). The number of rounds is what fits with rests of about 0.5 to 1.5 s,
    and at least :data:`MIN_REPEATS` where that fits with short rests; footage
    shorter than one round gets as many actions of one round as fit.
    """
    rest_min = max(1, math.ceil(MIN_REST_SECONDS * fps))
    nominal = {a: ACTION_SECONDS[a] * fps for a in ACTIONS}
    round_len = sum(nominal.values())
    rest_nominal = 0.5 * sum(REST_SECONDS) * fps
    rounds = int(n // (round_len + len(ACTIONS) * rest_nominal))
    if rounds < MIN_REPEATS:
        fit = int((n - rest_min) // (round_len * (1 + TEMPO_VARIATION) + len(ACTIONS) * (rest_min + 1)))
        rounds = max(rounds, min(MIN_REPEATS, fit))
    order: list[str] = []
    for _ in range(rounds):
        perm = [ACTIONS[i] for i in rng.permutation(len(ACTIONS))]
        if order and perm[0] == order[-1]:
            perm[0], perm[-1] = perm[-1], perm[0]
        order += perm
    if rounds == 0:  # shorter than a round: as many actions of one shuffled round as fit
        budget = n - rest_min
        for i in rng.permutation(len(ACTIONS)):
            need = nominal[ACTIONS[i]] * (1 + TEMPO_VARIATION) + 1 + rest_min
            if need > budget:
                break
            order.append(ACTIONS[i])
            budget -= need
    lengths = [max(2, int(round(nominal[a] * rng.uniform(1 - TEMPO_VARIATION, 1 + TEMPO_VARIATION))))
               for a in order]
    amps = rng.uniform(1 - AMPLITUDE_VARIATION, 1 + AMPLITUDE_VARIATION, len(order))
    xs = rng.uniform(-drift, drift, len(order))
    gaps = len(order) + 1
    spare = n - sum(lengths) - gaps * rest_min
    if not order or spare < 0:  # shorter than one round: nothing but rest
        return [ScriptItem(IDLE, 0, n)]
    weights = rng.uniform(0.5, 1.5, gaps)
    edges = np.round(spare * np.cumsum(weights) / weights.sum()).astype(int)
    rests = [rest_min + int(r) for r in np.diff(edges, prepend=0)]
    items, t = [], 0
    for k, action in enumerate(order):
        items.append(ScriptItem(IDLE, t, t + rests[k], 1.0, float(xs[k])))
        t += rests[k]
        items.append(ScriptItem(action, t, t + lengths[k], float(amps[k]), float(xs[k])))
        t += lengths[k]
    items.append(ScriptItem(IDLE, t, n, 1.0, float(xs[-1]) if len(xs) else 0.0))
    return items


def walking_script(rounds: int = 3, fps: float = 30.0, seed: int = 0, span: float = 0.2,
                   actions: Sequence[str] = ("squat", "kick")) -> list[tuple[str, int, float, float]]:
    """A script of walks across the frame and back, with actions done in place at each end.

    Each round walks right from ``-span`` to ``+span`` (a fraction of the width
    from the centre), does ``actions[0]`` there, walks back left and does
    ``actions[1]`` (cycling through ``actions``), with rests of 0.8 to 1.3 s
    between and walks and actions varied in tempo by up to
    :data:`TEMPO_VARIATION`. Give it to :func:`generate` as ``script``.
    """
    if not (0.05 <= span <= 0.25):
        raise PeopletexError(f"span must be 0.05 to 0.25 of the width, not {span!r}")
    if rounds < 1 or not actions:
        raise PeopletexError("a walking script needs at least one round and one action")
    rng = np.random.default_rng([int(seed), 5])
    fps = float(fps)
    walk_frames = 2 * span * fps / 0.15  # 0.15 of the width a second
    # The footage starts with the figure at the centre: the first rest side-steps to -span and
    # then stands long enough to be a rest of its own before the first walk.
    script: list[tuple[str, int, float, float]] = [(IDLE, int(2.5 * fps), 1.0, -span)]
    todo = list(actions)

    def vary() -> float:
        return float(rng.uniform(1 - TEMPO_VARIATION, 1 + TEMPO_VARIATION))

    for r in range(rounds):
        for way, x in (("walk_right", span), ("walk_left", -span)):
            action = todo[(2 * r + (way == "walk_left")) % len(todo)]
            script.append((way, int(round(walk_frames * vary())), 1.0, x))
            script.append((IDLE, int(round(fps * rng.uniform(0.8, 1.3))), 1.0, x))
            seconds = ACTION_SECONDS.get(action, MORE_ACTION_SECONDS.get(action, 1.3))
            script.append((action, int(round(seconds * fps * vary())), 1.0, x))
            script.append((IDLE, int(round(fps * rng.uniform(0.8, 1.3))), 1.0, x))
    return script


def user_script(script: Sequence[Any], n: int | None) -> tuple[list[ScriptItem], int]:
    """Items from ``(action, frames[, amplitude[, x]])`` tuples, dicts or :class:`ScriptItem`."""
    known = ACTIONS + MORE_ACTIONS + WALKS + (IDLE,)
    items: list[ScriptItem] = []
    t = 0
    for k, entry in enumerate(script):
        if isinstance(entry, ScriptItem):
            action, frames, amp, x = entry.action, entry.frames, entry.amplitude, entry.x
        elif isinstance(entry, Mapping):
            try:
                action, frames = entry["action"], entry["frames"]
            except KeyError as exc:
                raise PeopletexError(f"script entry {k} lacks {exc}: give 'action' and 'frames'") from None
            amp, x = entry.get("amplitude", 1.0), entry.get("x", items[-1].x if items else 0.0)
        elif isinstance(entry, (tuple, list)) and 2 <= len(entry) <= 4:
            action, frames = entry[0], entry[1]
            amp = entry[2] if len(entry) > 2 else 1.0
            x = entry[3] if len(entry) > 3 else (items[-1].x if items else 0.0)
        else:
            raise PeopletexError(
                f"script entry {k} is {entry!r}: give (action, frames[, amplitude[, x]]), a dict or a ScriptItem")
        if action not in known:
            raise UnknownActionError(f"script entry {k}: unknown action {action!r}; known: {', '.join(known)}")
        if not isinstance(frames, (int, np.integer)) or frames < 1:
            raise PeopletexError(f"script entry {k}: frames must be a positive integer, not {frames!r}")
        if not (0.2 <= float(amp) <= 2.0):
            raise PeopletexError(f"script entry {k}: amplitude {amp} is outside 0.2 to 2.0")
        if not (-0.25 <= float(x) <= 0.25):
            raise PeopletexError(f"script entry {k}: x {x} is outside -0.25 to 0.25 (fraction of the width)")
        if action in WALKS:
            x0 = items[-1].x if items else 0.0
            way = float(x) - x0 if action == "walk_right" else x0 - float(x)
            if way < 0.02:
                raise PeopletexError(
                    f"script entry {k}: {action} from x {x0:g} to x {float(x):g} does not walk "
                    f"{action.split('_')[1]}; give an x at least 0.02 of the width that way")
        items.append(ScriptItem(str(action), t, t + int(frames), float(amp), float(x)))
        t += int(frames)
    if not items:
        raise PeopletexError("the script is empty: give at least one (action, frames) entry")
    total = t if n is None else n
    if total > t:
        items.append(ScriptItem(IDLE, t, total, 1.0, items[-1].x))
    elif total < t:
        kept = [it for it in items if it.start < total]
        last = kept[-1]
        kept[-1] = ScriptItem(last.action, last.start, total, last.amplitude, last.x)
        items = kept
    return items, total
