"""The sprite: one person's playback state, driven by action commands.

A :class:`Sprite` plays an asset the way section 3 of the paper describes:
it follows the footage, and to perform an action it heads for a fork into an
occurrence of that action, morphs across the join (section 3.2) and plays the
occurrence. The asset and its :class:`~peopletex.runtime.graph.PlaybackGraph`
are shared and immutable; the sprite holds only a few integers, a bounded
queue of pending actions and its own random generator, so thousands of them
are cheap, and a snapshot (:meth:`Sprite.get_state`) restores one exactly.

Time is explicit: :meth:`Sprite.update` advances the clock by ``dt`` and the
footage by ``dt * fps * time_scale`` frames, one frame boundary at a time, so
a huge ``dt`` fires every event exactly once and in order. The frame on
screen changes only at frame boundaries. The full rules, with a timeline,
are in ``docs/runtime.md``.

Beside this module: the settings, one frozen
:class:`~peopletex.runtime.sprite_settings.SpriteSettings` with their bounds and
checks (their defaults in :mod:`~peopletex.runtime.defaults`), the snapshot format and its checks
(:mod:`~peopletex.runtime.sprite_snapshot`), the fixed-point phase
(:mod:`~peopletex.runtime.phase`) and the walk that forecasts an action's start
(:mod:`~peopletex.runtime.forecast`).
"""

from __future__ import annotations

import copy
import math
import numbers
import operator
from collections import deque
from itertools import compress, repeat

import numpy as np

from ..errors import SpriteError
from .events import VIA_DISSOLVE, VIA_WRAP, Event, PathStep
from .forecast import frames_until
from .graph import CONTINUE, EMPTY_LINES, UNREACHABLE, WRAP, UnreachableActionError, playback_graph
from .phase import CROSS, ONE
from .rng import MASK64
from .sprite_settings import SETTING_NAMES, SpriteSettings, check_int, describe, end_window_frames, is_int
from .sprite_snapshot import STATE_FORMAT, STATE_VERSION, CheckedSnapshot
from .draw_batch import DrawItem, DrawList, carry
from .views import FrameView, MorphView

__all__ = ["Sprite", "SpriteSettings", "SpriteError", "UnreachableActionError", "Event", "PathStep", "STATE_FORMAT", "STATE_VERSION"]


class Sprite:
    """One controllable person playing a shared asset.

    Parameters
    ----------
    asset
        A loaded asset (:func:`peopletex.load`); shared, never modified.
    seed
        Seeds the sprite's own SplitMix64 generator (random mode only).
    start_frame
        Asset frame to start on; None: the start of the largest playable stretch.
    settings
        A :class:`~peopletex.runtime.sprite_settings.SpriteSettings`; None: the defaults
        (:mod:`~peopletex.runtime.defaults`).
    **changes
        Settings by name, over ``settings``: ``random``, ``time_scale``, ``morph_frames``,
        ``sigma``, ``end_window``, ``exit_time``, ``max_pending`` and ``max_events``, each
        documented on :class:`~peopletex.runtime.sprite_settings.SpriteSettings`.

    Attributes
    ----------
    on_event
        None, or a callable given each :class:`Event` right after the frame
        boundary that made it, inside :meth:`update` (instead of queueing it).
        It may call :meth:`perform`, :meth:`cancel`, :meth:`pause` (which stops
        this update at that boundary) and any query, but not :meth:`update` or
        :meth:`set_state`.

    What each private slot holds, and when it changes, is in ``docs/runtime.md``
    ("The sprite's state").
    """

    __slots__ = (
        "_asset", "_settings", "_graph", "_morph_frames", "_last_morph_step", "_random", "_random_options",
        "_random_fallback", "_phase_rate", "_update_rate", "_max_events",
        "_clock", "_phase", "_paused",
        "_frame", "_morph_step", "_morph_a_first", "_morph_a_last", "_morph_b_base", "_morph_b_floor",
        "_morph_join", "_facing", "_turn_to", "_motion_dx", "_motion_dy", "_rng_state",
        "_action", "_occurrence_start", "_occurrence_end", "_release_frame", "_protected",
        "_pending", "_target", "_hold_facing",
        "_events", "_events_dropped", "_in_handler", "_view", "_plain", "_morph_views",
        "on_event", "__weakref__",
    )

    #: The slots :meth:`_apply_settings` sets, which :meth:`set_state` puts back when it refuses.
    _SETTING_SLOTS = ("_settings", "_graph", "_morph_frames", "_last_morph_step", "_random", "_random_options",
                      "_random_fallback", "_phase_rate", "_update_rate", "_max_events", "_plain")

    def __init__(self, asset, seed: int = 0, *, start_frame: int | None = None,
                 settings: SpriteSettings | None = None, **changes):
        if not is_int(seed):
            raise SpriteError(f"seed must be an integer, got {describe(seed)}")
        unknown = sorted(set(changes) - set(SETTING_NAMES))
        if unknown:
            raise TypeError(f"Sprite() got unexpected keyword argument(s) {', '.join(unknown)}; "
                            f"its settings are {', '.join(SETTING_NAMES)}")
        if settings is not None and not isinstance(settings, SpriteSettings):
            raise SpriteError(f"settings must be a SpriteSettings, got {describe(settings)}")
        self._asset = asset
        self.on_event = None
        self._in_handler = False
        self._events: deque[Event] = deque()
        self._events_dropped = 0
        if settings is None:
            settings = SpriteSettings(**changes)
        elif changes:
            settings = settings.replace(**changes)
        self._apply_settings(settings)
        self._frame = self._start_frame(start_frame)
        self._rng_state = int(seed) & MASK64
        self._motion_dx = self._motion_dy = 0.0
        self._facing = 1
        self._turn_to = 0
        self._hold_facing = 0  # the facing the next action must start with (perform's facing=), or 0
        self._phase = 0
        self._clock = 0.0
        self._paused = False
        self._morph_step = -1
        self._morph_a_first = self._morph_a_last = self._morph_b_base = self._morph_b_floor = 0
        self._morph_join = 0
        self._action = -1
        self._occurrence_start = self._occurrence_end = self._release_frame = 0
        self._protected = True
        self._pending: list[int] = []
        self._target = -1
        self._view = None
        self._morph_views = None

    def _start_frame(self, start_frame) -> int:
        g = self._graph
        if start_frame is None:
            return g.wrap_start
        start = check_int("start_frame", start_frame, 0, g.n - 1)
        if not g.in_graph[start]:
            raise SpriteError(
                f"start_frame {start} is outside the playable graph; pick a frame in one of "
                f"the segments {list(g.segments)}"
            )
        return start

    def _apply_settings(self, s: SpriteSettings) -> None:
        """Take checked settings: the shared graph and tables they pick, and the step's copies of them."""
        asset = self._asset
        fps = float(asset.fps)
        g = playback_graph(asset, s.morph_frames, end_window_frames(s.end_window, fps))
        self._settings = s
        self._graph = g
        self._morph_frames = s.morph_frames
        self._last_morph_step = s.morph_frames - 1
        self._random = s.random
        self._random_options, self._random_fallback = g.random_tables(g.default_sigma if s.sigma is None else s.sigma)
        self._phase_rate = fps * s.time_scale * ONE
        self._update_rate = self._phase_rate
        self._max_events = s.max_events
        self._view = None
        self._morph_views = None
        self._plain = _plain_steps(g, s.random, self._random_options, self._random_fallback)

    # -- settings -------------------------------------------------------------

    @property
    def asset(self):
        """The shared asset this sprite plays."""
        return self._asset

    @property
    def graph(self):
        """The shared :class:`~peopletex.runtime.graph.PlaybackGraph` (read-only)."""
        return self._graph

    @property
    def settings(self) -> SpriteSettings:
        """The sprite's settings (frozen; the ``random`` and ``time_scale`` setters replace them)."""
        return self._settings

    @property
    def random(self) -> bool:
        """Whether idle playback takes forks at random (settable)."""
        return self._random

    @random.setter
    def random(self, value: bool) -> None:
        self._settings = self._settings.replace(random=value)
        self._random = self._settings.random
        self._plain = _plain_steps(self._graph, self._random, self._random_options, self._random_fallback)

    @property
    def time_scale(self) -> float:
        """Playback speed factor (settable; takes effect from the next update)."""
        return self._settings.time_scale

    @time_scale.setter
    def time_scale(self, value: float) -> None:
        self._settings = self._settings.replace(time_scale=value)
        self._phase_rate = float(self._asset.fps) * self._settings.time_scale * ONE

    @property
    def morph_frames(self) -> int:
        return self._morph_frames

    @property
    def sigma(self) -> float:
        """Random mode's cost scale in use."""
        sigma = self._settings.sigma
        return self._graph.default_sigma if sigma is None else sigma

    # -- what is on screen ----------------------------------------------------

    @property
    def current(self) -> FrameView | MorphView:
        """What to draw now: a :class:`FrameView`, or a :class:`MorphView` during a morph.

        Views are immutable, so sprites showing the same thing share one view object
        (:func:`_frame_view`, :func:`_morph_view`): making one costs more than the rest of this.
        The sprite keeps the view it handed out until its next boundary (or ``set_state``)."""
        v = self._view
        if v is not None:
            return v
        step = self._morph_step
        if step < 0:  # (_current_view's first case, without the call)
            k = 2 * self._frame + (self._facing < 0)
            if 0 <= k < len(_FRAME_VIEWS):
                v = self._view = _FRAME_VIEWS[k]
                return v
        else:  # a morph: its step's view, from the views of the whole morph worked out at its first
            run = self._morph_views
            if run is None:
                run = self._morph_views = self._morph_run()
            if step < len(run):
                v = run[step]
                if v.frame_b == self._frame:  # (the b frame the morph's steps show, as _morph_on moves it)
                    self._view = v
                    return v
        v = self._view = self._current_view()
        return v

    def _morph_run(self) -> tuple:
        """The view of each step of the morph under way (:meth:`_current_view` at each step: frame a
        steps on to its last, frame b steps on from its base, held at its floor), shared by the
        sprites that launch the same morph (:data:`_MORPH_RUNS`)."""
        g = self._graph
        key = (self._morph_join, self._morph_a_first, self._morph_a_last, self._morph_b_base, self._morph_b_floor,
               self._facing, self._morph_frames)
        got = _MORPH_RUNS.get(id(g))
        if got is None or got[0] is not g:
            if len(_MORPH_RUNS) >= 64:
                _MORPH_RUNS.clear()
            got = _MORPH_RUNS[id(g)] = (g, {})  # (the graph kept alive: its id stays its own)
        runs = got[1]
        run = runs.get(key)
        if run is None:
            join, a_first, a_last, b_base, b_floor, facing, frames = key
            views = []
            for step in range(frames):
                a = a_first + step
                if a > a_last:
                    a = a_last
                b = b_base + step
                if b < b_floor:
                    b = b_floor
                if join < 0:  # a dissolve: no lines
                    views.append(_morph_view(a, b, step, frames, EMPTY_LINES, facing < 0, False))
                    continue
                lines = g.step_cache.get((join, a, b))
                if lines is None:
                    lines = g.step_lines(join, a, b)
                mirror = g.fork_mirror[join]
                views.append(_morph_view(a, b, step, frames, lines, (-facing if mirror else facing) < 0, mirror))
            if len(runs) >= _MORPH_VIEWS_MAX:
                runs.clear()
            run = runs[key] = tuple(views)
        return run

    def _current_view(self) -> FrameView | MorphView:
        step = self._morph_step
        if step < 0:
            k = 2 * self._frame + (self._facing < 0)
            if 0 <= k < len(_FRAME_VIEWS):
                return _FRAME_VIEWS[k]
            return _frame_view(self._frame, self._facing < 0)
        a = self._morph_a_first + step
        if a > self._morph_a_last:
            a = self._morph_a_last
        join = self._morph_join
        b = self._frame
        if join < 0:  # a dissolve: no lines
            return _morph_view(a, b, step, self._morph_frames, EMPTY_LINES, self._facing < 0, False)
        g = self._graph
        lines = g.step_cache.get((join, a, b))  # the join's lines in frames a and b (step_lines.py)
        if lines is None:
            lines = g.step_lines(join, a, b)
        mirror = g.fork_mirror[join]
        return _morph_view(a, b, step, self._morph_frames, lines, (-self._facing if mirror else self._facing) < 0,
                           mirror)

    def draw_item(self, x: float, y: float, scale: float = 1.0, flip: bool = False) -> DrawItem:
        """``DrawItem(sprite.asset, sprite.current, x, y, scale, flip)``, what a game hands
        ``Renderer.draw`` for this sprite, made for less (no call of the item's constructor)."""
        v = self._view
        return _new_tuple(DrawItem, (self._asset, self.current if v is None else v, x, y, scale, flip))

    @staticmethod
    def draw_items(sprites, xs, ys, scale=1.0, flip=False) -> DrawList:
        """``[s.draw_item(x, y, sc, f) for ...]`` over ``sprites`` and ``xs``, ``ys`` (one
        position each) and ``scale``, ``flip`` (one value for all, or one each): the list of
        ``DrawItem`` a game hands ``Renderer.draw``, made in a few passes (the items are made
        without a Python call each). It is a :class:`~peopletex.runtime.draw_batch.DrawList`,
        which carries the items' positions, scales, flips and views as columns for the renderer
        to read instead of the items, for as long as it is not changed.

        Raises
        ------
        SpriteError
            a sequence of another length than ``sprites``.
        """
        sprites = sprites if isinstance(sprites, list) else list(sprites)
        return _draw_list(sprites, list(map(_ASSET_OF, sprites)), None, xs, ys, scale, flip)

    def upcoming(self, n: int = 8) -> tuple[int, ...]:
        """The asset frames the sprite will show over its next ``n`` footage frames, as things
        stand (no new command, no pause), soonest first, each once: what a renderer can decode
        ahead (``Renderer.prefetch``). Exact: a twin of the sprite plays them; the sprite itself
        does not change."""
        if isinstance(n, bool) or not is_int(n) or not 0 <= n <= 10_000:
            raise SpriteError(f"upcoming() takes a number of frames from 0 to 10000, got {describe(n)}")
        twin = copy.copy(self)
        twin._pending = list(self._pending)
        twin._events = deque()
        twin.on_event = None
        twin._max_events = 0
        seen: dict[int, None] = {}
        for _ in range(int(n)):
            twin._tick()
            v = twin.current
            if isinstance(v, MorphView):
                seen.setdefault(v.frame_a)
                seen.setdefault(v.frame_b)
            else:
                seen.setdefault(v.frame)
        return tuple(seen)

    @property
    def frame(self) -> int:
        """The asset frame playback is at: the plain frame, or the morph's b frame."""
        return self._frame

    @property
    def facing(self) -> int:
        """+1 while the sprite faces as the footage was filmed, -1 after a mirrored join."""
        return self._facing

    def face(self, direction: int) -> None:
        """Turn to ``direction`` (+1 as filmed, -1 mirrored) by the nearest mirrored join, or stop
        waiting to turn when the sprite already faces that way.

        Playback heads for the nearest place a mirrored join can launch from
        (``graph.turn_plan``, planned as ``perform`` plans an action: fewest
        frames, through forks where that is shorter) and takes the cheapest join
        there. The turn waits while a performed action is still protected and
        comes before pending actions; an asset baked without mirrored joins
        never turns (see ``graph.fork_mirror``). A facing a pending action holds to
        (``perform(facing=)``) becomes ``direction`` too: the facing asked for last.
        """
        if isinstance(direction, bool) or not is_int(direction) or direction not in (1, -1):
            raise SpriteError(f"face() takes +1 or -1, got {describe(direction)}")
        self._turn_to = 0 if int(direction) == self._facing else int(direction)
        if self._hold_facing:
            self._hold_facing = int(direction)

    @property
    def turning(self) -> bool:
        """Whether a :meth:`face` request waits for a mirrored join."""
        return self._turn_to != 0

    @property
    def root_motion(self) -> tuple[float, float]:
        """How far the filmed person's feet moved during the last :meth:`update`: ``(dx, dy)``
        in source pixels (scale them to the game's world).

        The sprite's facing applies: after a mirrored join, dx is the footage's
        reversed. Add it to the character's position to move the sprite as the footage moves,
        so a walk does not slide its feet; ignore it to keep the sprite where the
        game puts it (the behaviour of assets baked without root motion, for which
        it is always ``(0.0, 0.0)``). Through a morph, each stream's step counts
        with the weight it is drawn with; the jump of a transition itself moves
        nothing. Standing still in the footage is no motion (the baker zeroes it).
        """
        return (self._motion_dx, self._motion_dy)

    @property
    def time(self) -> float:
        """The sprite clock in seconds (advances with unpaused :meth:`update` calls)."""
        return self._clock

    @property
    def paused(self) -> bool:
        return self._paused

    @property
    def in_transition(self) -> bool:
        """Whether a morph is on screen."""
        return self._morph_step >= 0

    @property
    def action(self) -> str | None:
        """The performed action being played, or None (idle, or still heading for one)."""
        return self._graph.actions[self._action] if self._action >= 0 else None

    @property
    def pending(self) -> tuple[str, ...]:
        """Actions asked for and not yet started, in order."""
        names = self._graph.actions
        return tuple(names[a] for a in self._pending)

    @property
    def events_dropped(self) -> int:
        """Events dropped because more than ``max_events`` were left undrained."""
        return self._events_dropped

    def __repr__(self) -> str:
        return (f"<Sprite {self.current!r} action={self.action!r} pending={list(self.pending)} "
                f"time={self._clock:.3f}{' paused' if self._paused else ''}>")

    # -- commands -------------------------------------------------------------

    def perform(self, action: str, *, queue: bool = False, facing: int | None = None) -> None:
        """Play ``action`` at its next reachable occurrence.

        The sprite plans the fewest frames until the action's first frame,
        along the footage and through transitions, morphs across each join,
        plays the occurrence to its end and carries on.

        Parameters
        ----------
        action
            A name from ``asset.actions``.
        queue
            False: replace whatever is pending; an action already playing
            stops being protected, so it is interrupted if the path leaves it
            early (a morph under way always completes first). True: append,
            to start after the playing and pending actions have finished.
        facing
            +1 or -1: turn to face that way first (:meth:`face`), then go for
            the action by a way that crosses no further mirrored join
            (``graph.steady_plan``), so the action starts facing that way.
            Where only a mirrored join leads to the action, it takes the
            usual way and starts facing the other way (read :attr:`facing` at
            the ``started`` event). With ``queue=True`` it is only accepted when nothing
            is pending (it applies to the next action to start).

        Raises
        ------
        UnknownActionError
            Not an action of this asset (a KeyError); the message lists them.
        UnreachableActionError
            An action none of whose occurrences lies in the playable graph.
        SpriteError
            ``queue=True`` with ``max_pending`` actions already pending.
        """
        a = self._graph.action_id(action)
        if facing is not None:
            if queue and self._pending:
                raise SpriteError(
                    f"perform({action!r}, queue=True, facing=...) with {len(self._pending)} action(s) "
                    "pending: facing= applies to the next action to start; queue without it and call "
                    "face() at that action's 'finished' event, or perform with queue=False")
            self.face(facing)
        if queue:
            if len(self._pending) >= self._settings.max_pending:
                raise SpriteError(
                    f"cannot queue {action!r}: {self._settings.max_pending} actions are already pending "
                    f"({', '.join(self.pending)}); wait for a 'started' event, call perform with "
                    "queue=False, or make the sprite with a larger max_pending"
                )
            self._pending.append(a)
            if facing is not None:
                self._hold_facing = int(facing)
        else:
            self._pending = [a]
            self._hold_facing = 0 if facing is None else int(facing)
            if self._action >= 0:
                self._protected = False
        self._target = self._pending[0]

    def cancel(self) -> None:
        """Forget every pending action; an action already playing plays to its end."""
        self._pending = []
        self._target = -1
        self._hold_facing = 0
        self._protected = True

    def pause(self) -> None:
        """Stop the clock and the footage until :meth:`resume`."""
        self._paused = True

    def resume(self) -> None:
        self._paused = False

    def poll_events(self) -> list[Event]:
        """Every event since the last call, oldest first (and forget them)."""
        out = list(self._events)
        self._events.clear()
        return out

    # -- time -----------------------------------------------------------------

    def update(self, dt: float) -> None:
        """Advance the clock by ``dt`` seconds and the footage accordingly.

        Frame boundaries are crossed one at a time, so whatever ``dt`` is,
        every event fires once, in order, with the time of its boundary.

        Raises
        ------
        SpriteError
            ``dt`` negative, not finite or not a number; or called from ``on_event``.
        """
        if self._in_handler:
            raise SpriteError(_IN_HANDLER)
        if dt.__class__ is not float or not 0.0 <= dt < _INF:  # (a plain float in range: as it is)
            dt = _seconds(dt)
        self._motion_dx = self._motion_dy = 0.0
        if self._paused:
            return
        rate = self._phase_rate
        self._clock += dt
        phase = self._phase + round(dt * rate)
        if phase < CROSS:
            self._phase = phase
            return
        self._update_rate = rate
        if phase < _CROSS_ONE and self._action < 0 and self._target < 0:
            step = self._morph_step
            if 0 <= step < self._last_morph_step or (not self._turn_to and self._plain[self._frame]):
                # one boundary of plain playback (_tick's first cases without its call: a morph's
                # next step, or the next frame with no choice, nothing to settle)
                self._phase = phase - ONE
                g = self._graph
                rx = g.root_dx
                if step >= 0 and step < self._last_morph_step:
                    self._view = None
                    if rx is not None:
                        self._morph_on(step + 1, self._frame)
                    else:
                        step += 1
                        self._morph_step = step
                        q = self._morph_b_base + step
                        if q > self._frame:
                            self._frame = q
                else:
                    q = self._frame + 1
                    self._frame = q
                    self._morph_step = -1
                    k = q + q + (self._facing < 0)  # the view current would give (its first case)
                    self._view = _FRAME_VIEWS[k] if k < len(_FRAME_VIEWS) else None
                    if rx is not None:
                        self._motion_dx += self._facing * rx[q]
                        self._motion_dy += g.root_dy[q]
                if self.on_event is not None and self._events:
                    self._deliver()
                    if self._paused:
                        self._stop_at_boundary()
                return
        tick = self._tick
        while phase >= CROSS:
            phase -= ONE
            self._phase = phase
            tick()
            if self.on_event is not None and self._events:
                self._deliver()
                if self._paused:  # paused by a handler: stop at this boundary
                    self._stop_at_boundary()
                    return
        self._phase = phase

    @staticmethod
    def update_all(sprites, dt: float) -> None:
        """``sprite.update(dt)`` for each of ``sprites`` in turn, with exactly its effects (events,
        frames, clocks, handlers called, errors raised at the same sprite), for less: ``dt`` is
        checked once and the frames it advances worked out once for each playback rate.

        Raises
        ------
        SpriteError
            ``dt`` negative, not finite or not a number (before any sprite is updated); or a
            sprite's ``update`` called from its ``on_event`` (the sprites before it are updated).
        """
        dt = _seconds(dt)
        rate_seen = step = None
        one_more, frame_views = CROSS + ONE, _FRAME_VIEWS
        for s in sprites:
            if s._in_handler:
                raise SpriteError(_IN_HANDLER)
            s._motion_dx = s._motion_dy = 0.0
            if s._paused:
                continue
            rate = s._phase_rate
            s._clock += dt
            if rate != rate_seen:
                rate_seen, step = rate, round(dt * rate)
            phase = s._phase + step
            if phase < CROSS:
                s._phase = phase
                continue
            s._update_rate = rate
            if phase < one_more and s._action < 0 and s._target < 0:
                # one boundary of plain playback, as in update(): _tick's first cases without the call
                m = s._morph_step
                if m < 0 or m >= s._last_morph_step:  # not within a morph: the next frame, if no choice
                    p = s._frame
                    if s._turn_to or not s._plain[p]:
                        plain = False
                    else:
                        plain = True
                        s._phase = phase - ONE
                        q = p + 1
                        s._frame = q
                        if m != -1:
                            s._morph_step = -1
                        f = s._facing
                        k = q + q + (f < 0)  # the view current would give (its first case)
                        s._view = frame_views[k] if k < len(frame_views) else None
                        rx = s._graph.root_dx
                        if rx is not None:
                            s._motion_dx += f * rx[q]
                            s._motion_dy += s._graph.root_dy[q]
                else:  # a morph's next step
                    plain = True
                    s._phase = phase - ONE
                    s._view = None
                    if s._graph.root_dx is not None:
                        s._morph_on(m + 1, s._frame)
                    else:
                        m += 1
                        s._morph_step = m
                        q = s._morph_b_base + m
                        if q > s._frame:
                            s._frame = q
                if plain:
                    if s.on_event is not None and s._events:
                        s._deliver()
                        if s._paused:
                            s._stop_at_boundary()
                    continue
            tick = s._tick
            while phase >= CROSS:
                phase -= ONE
                s._phase = phase
                tick()
                if s.on_event is not None and s._events:
                    s._deliver()
                    if s._paused:  # paused by a handler: stop at this boundary
                        s._stop_at_boundary()
                        break
            else:
                s._phase = phase

    def _stop_at_boundary(self) -> None:
        self._clock -= self._phase / self._update_rate
        self._phase = 0

    def _deliver(self) -> None:
        handler = self.on_event
        evs = list(self._events)
        self._events.clear()
        self._in_handler = True
        i = 0
        try:
            for i, e in enumerate(evs):
                handler(e)
        except BaseException:
            self._events.extendleft(reversed(evs[i + 1:]))
            self._stop_at_boundary()
            raise
        finally:
            self._in_handler = False

    # -- the step (hot path) ----------------------------------------------------

    def _tick(self) -> None:
        """Cross one frame boundary: choose and show the next frame, record events.

        The common steps run here without a call: a free sprite following the footage,
        a morph step with no action to settle, and random mode's draw (SplitMix64 and
        the multiply-shift of :mod:`~peopletex.runtime.rng`, inlined: a call per draw
        costs more than the draw). A morph's step, the way toward a pending action and
        what follows a step that moves an action on each have their own method."""
        self._view = None
        g = self._graph
        p = self._frame
        step = self._morph_step
        if 0 <= step < self._last_morph_step:
            q = self._morph_on(step + 1, p)
            if q <= p or (self._action < 0 and self._target < 0):  # b stream held, or nothing to settle
                return
            launched = False
        else:
            if self._action >= 0 and self._protected and p < self._release_frame:
                c = CONTINUE
            elif self._turn_to and (p in g.mirror_at or (g.turn_plan is not None and g.turn_plan[p] != UNREACHABLE)):
                # face(): the cheapest mirrored join here, or the way to the nearest one
                c = g.mirror_at[p][0] if p in g.mirror_at else g.turn_plan[p]
            elif self._target >= 0:
                c = self._toward_target(p)
            elif self._random:
                opt = self._random_options[p]
                if opt is None:
                    c = self._random_fallback[p]
                else:  # one SplitMix64 draw over the node's weights
                    s = (self._rng_state + 0x9E3779B97F4A7C15) & MASK64
                    self._rng_state = s
                    z = ((s ^ (s >> 30)) * 0xBF58476D1CE4E5B9) & MASK64
                    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK64
                    r = ((z ^ (z >> 31)) * opt[0]) >> 64
                    for cum, c in opt[1]:
                        if r < cum:
                            break
            else:
                c = g.idle[p]
            if c == CONTINUE:
                q = p + 1
                self._frame = q
                self._morph_step = -1
                rx = g.root_dx
                if rx is not None:
                    self._motion_dx += self._facing * rx[q]
                    self._motion_dy += g.root_dy[q]
                if self._action < 0 and self._target < 0:
                    return
                launched = False
            else:
                q = self._launch(c, p)
                launched = True
        self._settle(p, q, launched)

    def _morph_on(self, step: int, p: int) -> int:
        """Show morph step ``step`` (from free-of-choice frame ``p``), adding the blend's motion:
        each stream's step, weighted as drawn. Returns the b frame, ``p`` itself while the
        b stream holds at its segment's start (the frame on screen then stays ``p``)."""
        self._morph_step = step
        q = self._morph_b_base + step
        g = self._graph
        rx = g.root_dx
        if rx is not None:
            t = (step + 1) / (self._morph_frames + 1)
            a = self._morph_a_first + step
            fb = self._facing
            if a <= self._morph_a_last:
                self._motion_dx += (1.0 - t) * self._facing_a() * rx[a]
                self._motion_dy += (1.0 - t) * g.root_dy[a]
            if q > p and q > self._morph_b_floor:
                self._motion_dx += t * fb * rx[q]
                self._motion_dy += t * g.root_dy[q]
        if q <= p:
            return p
        self._frame = q
        return q

    def _toward_target(self, p: int) -> int:
        """The choice at free node ``p`` on the way to the pending action: its plan, or with
        ``perform(facing=)`` the steady plan, which crosses no mirrored join."""
        g = self._graph
        c = g.plan[self._target][p]
        if self._hold_facing:
            steady = g.steady_plan(self._target)[p]
            if steady != UNREACHABLE:
                return steady
            self._hold_facing = 0  # only a mirrored join leads there: the action starts facing the other way
        return c

    def _settle(self, p: int, q: int, launched: bool) -> None:
        """After a step from ``p`` onto ``q`` (``launched``: by a join): end the playing action
        where it is left or over, record the transition, and start the pending action where
        ``q`` is the first frame of one of its occurrences."""
        g = self._graph
        if self._action >= 0:
            if launched:
                self._end_action("finished" if p >= self._release_frame else "interrupted", q)
            elif p == self._occurrence_end - 1:
                self._end_action("finished", q)
        if launched and (self._max_events or self.on_event is not None):
            self._emit_transition(q)
        t = self._target
        if t >= 0 and (self._action < 0 or not self._protected) and not (
                self._hold_facing and self._turn_to and g.turn_plan is not None and g.turn_plan[q] != UNREACHABLE):
            # (an action held to a facing starts only once turned, where a turn can be made)
            e = g.end_at[t][q]
            if e:
                self._start_action(t, p, q, e)

    def _start_action(self, t: int, p: int, q: int, e: int) -> None:
        """Start pending action ``t`` at ``q``, the first frame of its occurrence ``[q, e)``."""
        if self._action >= 0:
            self._end_action("finished" if p >= self._release_frame else "interrupted", q)
        self._pending.pop(0)
        self._target = self._pending[0] if self._pending else -1
        self._hold_facing = 0
        self._action = t
        self._occurrence_start = q
        self._occurrence_end = e
        self._release_frame = self._release_frame_of(q, e)
        self._protected = True
        self._emit("started", t, q)

    def _launch(self, c: int, p: int) -> int:
        """Begin the morph of choice ``c`` (fork id, DISSOLVE or WRAP) from free node ``p``, adding
        the a stream's first step to the root motion; returns the b frame now shown."""
        g = self._graph
        if c >= 0:
            a_last = g.fork_src[c]
            dst = g.fork_dst[c]
            b_floor = g.fork_bstart[c]
        elif c == WRAP:
            a_last = g.seg_end[p] - 1
            dst = g.wrap_dst
            b_floor = g.wrap_start
        else:  # DISSOLVE: nothing reaches the target; go straight to its first occurrence
            a_last = g.seg_end[p] - 1
            dst = g.first_start[self._target]
            b_floor = g.seg_start[dst]
        self._morph_join = c
        self._morph_views = None
        if c >= 0 and g.fork_mirror[c]:
            self._facing = -self._facing
            if self._turn_to == self._facing:
                self._turn_to = 0
        self._morph_a_first = p + 1
        self._morph_a_last = a_last
        base = dst - self._morph_frames
        self._morph_b_base = base
        self._morph_b_floor = b_floor
        self._morph_step = 0
        q = base if base > b_floor else b_floor
        self._frame = q
        rx = g.root_dx
        if rx is not None and p + 1 <= a_last:  # the a stream steps on; b only jumped
            t = 1.0 - 1.0 / (self._morph_frames + 1)
            self._motion_dx += t * self._facing_a() * rx[p + 1]
            self._motion_dy += t * g.root_dy[p + 1]
        return q

    def _facing_a(self) -> int:
        """During a morph, the facing its a frames are drawn with: the other way across a
        mirrored join (the sprite's facing flipped when the join launched)."""
        join = self._morph_join
        return -self._facing if join >= 0 and self._graph.fork_mirror[join] else self._facing

    def _release_frame_of(self, s: int, e: int) -> int:
        """The first node from which leaving occurrence ``[s, e)`` counts as finishing it."""
        r = s - 1 + math.ceil(self._settings.exit_time * (e - s))
        return min(max(r, s), e - 1)

    def _end_action(self, kind: str, q: int) -> None:
        a = self._action
        self._action = -1
        self._protected = True
        self._emit(kind, a, q)

    def _emit(self, kind: str, a: int, q: int) -> None:
        if not self._max_events and self.on_event is None:
            return
        self._push(Event(kind, self._graph.actions[a], self._graph.source_start + q,
                         self._clock - self._phase / self._update_rate))

    def _emit_transition(self, q: int) -> None:
        g = self._graph
        c = self._morph_join
        ss = g.source_start
        dst = self._morph_b_base + self._morph_frames
        if c >= 0:
            f = g.forks[c]
            ev = Event("transition", None, ss + q, self._clock - self._phase / self._update_rate,
                       ss + f.src, ss + f.dst, f.cost, f.kind)
        else:
            ev = Event("transition", None, ss + q, self._clock - self._phase / self._update_rate,
                       ss + self._morph_a_last, ss + dst, None, VIA_WRAP if c == WRAP else VIA_DISSOLVE)
        self._push(ev)

    def _push(self, ev: Event) -> None:
        q = self._events
        if self.on_event is None and len(q) >= self._max_events:
            if not self._max_events:
                return
            q.popleft()
            self._events_dropped += 1
        q.append(ev)

    # -- queries --------------------------------------------------------------

    def _forecast(self, a: int, respect_lock: bool, steps: list | None):
        """Frames until action ``a``'s first frame if it were the target now (:func:`frames_until`,
        which follows exactly the rules of :meth:`_tick`); ``respect_lock``: a protected action
        keeps the sprite until its release frame."""
        lock_end = self._release_frame if (respect_lock and self._action >= 0 and self._protected) else -1
        return frames_until(self._graph, a, self._frame, self._morph_step, self._morph_b_base, lock_end, steps)

    @property
    def planned_path(self) -> tuple[PathStep, ...]:
        """The transitions the sprite will take to reach the next pending action (may be empty)."""
        if self._target < 0:
            return ()
        steps: list[PathStep] = []
        self._forecast(self._target, True, steps)
        return tuple(steps)

    def time_until(self, action: str | None = None) -> float | None:
        """Seconds of sprite clock until an action's first frame comes on screen.

        Parameters
        ----------
        action
            None: the next pending action, as things stand (None if nothing is
            pending). A name: that action, if :meth:`perform` were called with
            it now (``queue=False``).

        Returns
        -------
        float or None
            Exact while nothing else is commanded and ``time_scale`` stays the
            same; ``inf`` when ``time_scale`` is 0.
        """
        if action is None:
            if self._target < 0:
                return None
            ticks = self._forecast(self._target, True, None)
        else:
            ticks = self._forecast(self._graph.action_id(action), False, None)
        if self._phase_rate <= 0:
            return math.inf
        return (ticks * ONE - self._phase) / self._phase_rate

    # -- snapshots ------------------------------------------------------------

    def get_state(self) -> dict:
        """A snapshot of the playback state: plain ints, floats, strs, bools, lists and dicts.

        msgpack- and JSON-able. Restoring it with :meth:`set_state` (on this
        sprite or another of the same asset) continues exactly as this sprite
        would. Undrained events and ``on_event`` are not part of it.
        """
        g = self._graph
        names = g.actions
        return {
            "format": STATE_FORMAT,
            "version": STATE_VERSION,
            "asset": [g.n, g.fingerprint],
            "settings": self._settings.as_dict(),
            "clock": self._clock,
            "acc": self._phase,
            "paused": self._paused,
            "rng": self._rng_state,
            "pos": self._frame,
            "morph": [self._morph_step, self._morph_a_first, self._morph_a_last,
                      self._morph_b_base, self._morph_b_floor, self._morph_join],
            "action": names[self._action] if self._action >= 0 else None,
            "occurrence": [self._occurrence_start, self._occurrence_end] if self._action >= 0 else None,
            "locked": self._protected,
            "pending": [names[a] for a in self._pending],
            "facing": self._facing,
            "turn": self._turn_to,
            "hold": self._hold_facing,
        }

    def set_state(self, state: dict) -> None:
        """Restore a snapshot from :meth:`get_state`; undrained events are discarded.

        Raises
        ------
        SpriteError
            The snapshot is malformed, of another format version, or of another
            asset; the message names the field. The sprite is left unchanged.
        """
        if self._in_handler:
            raise SpriteError("set_state() was called from inside an on_event handler; "
                              "call it from the game loop instead")
        v = CheckedSnapshot(state)
        old = {name: getattr(self, name) for name in self._SETTING_SLOTS}
        try:
            self._apply_settings(v.settings)
            v.check_against(self._graph)
        except BaseException:
            for name, value in old.items():
                setattr(self, name, value)
            raise
        self._clock = v.clock
        self._phase = v.acc
        self._paused = v.paused
        self._rng_state = v.rng
        self._frame = v.pos
        (self._morph_step, self._morph_a_first, self._morph_a_last,
         self._morph_b_base, self._morph_b_floor, self._morph_join) = v.morph
        self._action = v.act
        self._occurrence_start, self._occurrence_end = v.occurrence
        self._release_frame = self._release_frame_of(*v.occurrence) if v.act >= 0 else 0
        self._protected = v.locked
        self._pending = list(v.pending)
        self._target = self._pending[0] if self._pending else -1
        self._facing, self._turn_to, self._hold_facing = v.facing, v.turn, v.hold
        self._view = None
        self._morph_views = None
        self._events.clear()


def _draw_list(sprites: list, assets: list, codes, xs, ys, scale, flip) -> DrawList:
    """:meth:`Sprite.draw_items` of ``sprites`` whose assets are ``assets`` (one a sprite), and
    ``codes`` their distinct assets and each one's index among them (``draw_batch``'s asset
    codes), or None to work them out."""
    n = len(sprites)
    columns = [xs, ys]
    for value in (scale, flip):
        columns.append(value if hasattr(value, "__len__") else repeat(value, n))
    for name, col in zip(("xs", "ys", "scale", "flip"), columns):
        if hasattr(col, "__len__") and len(col) != n:
            raise SpriteError(f"draw_items: {name} has {len(col)} values for {n} sprites; give one a sprite")
    views = list(map(_VIEW_KEPT, sprites))
    for i in compress(range(n), map(operator.is_, views, repeat(None, n))):  # not worked out since a boundary
        views[i] = sprites[i].current
    items = map(_new_tuple, repeat(DrawItem, n), zip(assets, views, *columns))
    return DrawList(items, carry(assets, views, xs, ys, scale, flip, codes))


_new_tuple = tuple.__new__
_VIEW_KEPT = operator.attrgetter("_view")
_ASSET_OF = operator.attrgetter("_asset")

_INF = math.inf
_CROSS_ONE = CROSS + ONE  # a phase below it crosses one boundary at most

_IN_HANDLER = "update() was called from inside an on_event handler; call it from the game loop instead"


def _seconds(dt) -> float:
    """``dt`` as a float number of seconds, checked (:meth:`Sprite.update`)."""
    if dt.__class__ is not float:
        if isinstance(dt, (bool, np.bool_)) or not isinstance(dt, numbers.Real):
            raise SpriteError(f"dt must be a number of seconds, got {describe(dt)}")
        try:
            dt = float(dt)
        except OverflowError:  # an integer too large for a float
            raise SpriteError(f"dt must be a finite number of seconds >= 0, got {describe(dt)}") from None
    if not 0.0 <= dt < math.inf:
        raise SpriteError(f"dt must be a finite number of seconds >= 0, got {describe(dt)}")
    return dt


#: ``FrameView(f, False)`` and ``FrameView(f, True)`` at ``2 f`` and ``2 f + 1``, for every frame
#: shown so far: every sprite hands out these.
_FRAME_VIEWS: list[FrameView] = []

#: Morph views made so far, by their lines' identity and the rest of their values (at most
#: ``_MORPH_VIEWS_MAX``, then begun again).
_MORPH_VIEWS: dict[tuple, MorphView] = {}
_MORPH_VIEWS_MAX = 4096


#: By the identity of a playback graph: the graph and the views of every step of each morph its
#: sprites have launched (:meth:`Sprite._morph_run`), by the morph's join, frames and facing.
_MORPH_RUNS: dict[int, tuple[object, dict]] = {}


#: By the identity of a choice table (random mode's options, or the graph's idle table): the table
#: and the free nodes where the step is the next frame alone (:func:`_plain_steps`).
_PLAIN_STEPS: dict[int, tuple[object, bytes]] = {}


def _plain_steps(g, random: bool, options, fallback) -> bytes:
    """1 at each free node where a free sprite with nothing pending steps on to the next frame
    without a choice (random mode: no options there and the fallback continues; else the idle
    table continues); 0 elsewhere. Shared by the sprites of one table."""
    source = options if random else g.idle
    got = _PLAIN_STEPS.get(id(source))
    if got is not None and got[0] is source:
        return got[1]
    if random:
        table = bytes(o is None and f == CONTINUE for o, f in zip(options, fallback))
    else:
        table = bytes(c == CONTINUE for c in g.idle)
    if len(_PLAIN_STEPS) >= 64:
        _PLAIN_STEPS.clear()
    _PLAIN_STEPS[id(source)] = (source, table)  # (the table kept alive: its id stays its own)
    return table


def _frame_view(frame: int, mirrored: bool) -> FrameView:
    """The shared ``FrameView(frame, mirrored)``."""
    if frame < 0:  # (never for a sprite's frame; no table entry for it)
        return FrameView(frame, mirrored)
    while len(_FRAME_VIEWS) <= 2 * frame + 1:
        f = len(_FRAME_VIEWS) // 2
        _FRAME_VIEWS.extend((FrameView(f, False), FrameView(f, True)))
    return _FRAME_VIEWS[2 * frame + mirrored]


def _morph_view(a: int, b: int, step: int, morph_frames: int, lines, mirrored: bool, mirror_b: bool) -> MorphView:
    """The shared ``MorphView`` of step ``step`` of ``morph_frames`` from ``a`` to ``b`` along ``lines``."""
    key = (id(lines), a, b, step, morph_frames, mirrored, mirror_b)
    view = _MORPH_VIEWS.get(key)
    if view is None or view.lines is not lines:
        if len(_MORPH_VIEWS) >= _MORPH_VIEWS_MAX:
            _MORPH_VIEWS.clear()
        view = _MORPH_VIEWS[key] = MorphView(a, b, (step + 1) / (morph_frames + 1), lines, mirrored, mirror_b)
    return view
