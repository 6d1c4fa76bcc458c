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

Beside this module: the settings' bounds and checks
(:mod:`~peopletex.runtime.sprite_settings`), the snapshot format and its checks
(:mod:`~peopletex.runtime.sprite_snapshot`), the fixed-point phase
(:mod:`~peopletex.runtime.phase`) and the walk that forecasts an action's start
(:mod:`~peopletex.runtime.forecast`).
"""

from __future__ import annotations

import copy
import math
import numbers
from collections import deque

import numpy as np

from ..errors import SpriteError
from .events import Event, PathStep
from .forecast import frames_until
from .graph import CONTINUE, EMPTY_LINES, UNREACHABLE, WRAP, UnreachableActionError, playback_graph
from .phase import CROSS, ONE
from .rng import MASK64
from .sprite_settings import (MAX_TIME_SCALE, check_at_most, check_bool, check_float, check_int, checked_settings,
                              describe, is_int)
from .sprite_snapshot import STATE_FORMAT, STATE_VERSION, CheckedSnapshot
from .views import FrameView, MorphView

__all__ = ["Sprite", "SpriteError", "UnreachableActionError", "Event", "PathStep", "STATE_FORMAT", "STATE_VERSION"]


class Sprite:
    """One controllable person playing a shared asset.

    Parameters
    ----------
    asset
        A loaded asset (:func:`peopletex.load`); shared, never modified.
    seed
        Seeds the sprite's own SplitMix64 generator (random mode only).
    random
        With nothing pending, take forks at random as a video texture does,
        each weighted ``exp(-cost / sigma)`` against 1 for continuing, never
        into a dead end. False: follow the footage and leave each stretch of
        it by its cheapest exit.
    time_scale
        Playback speed: the footage advances ``asset.fps * time_scale`` frames
        per second of ``dt``. 0 holds the sprite still while its clock runs.
    morph_frames
        Frames of every morph across a join (paper section 3.2's "short,
        fixed length transition").
    sigma
        Random mode's cost scale; None: the median of the asset's positive
        transition costs (1.0 if there are none).
    end_window
        Seconds of footage before the end of a stretch within which an idle
        sprite takes the cheapest exit.
    exit_time
        Fraction of an occurrence after which the sprite may leave it (as
        Unity's Animator "exit time"): until then a performed action is
        protected from transitions (unless a new ``perform(queue=False)``
        lifts that), and leaving at or after it counts as ``finished``. With
        1.0 every frame of the occurrence is shown plainly first. The baker's
        exits leave from a little before an occurrence's end, which is why
        the default is 0.75.
    max_pending
        Most actions :meth:`perform` may have queued; one more raises.
    max_events
        Most undrained events kept; past it the oldest are dropped and counted
        in :attr:`events_dropped`. 0 records no events (unless ``on_event`` is set).
    start_frame
        Asset frame to start on; None: the start of the largest playable stretch.

    Attributes
    ----------
    on_event
        None, or a callable given each :class:`Event` right after the frame
        boundary that made it, inside :meth:`update` (instead of queueing it).
        It may call :meth:`perform`, :meth:`cancel`, :meth:`pause` (which stops
        this update at that boundary) and any query, but not :meth:`update` or
        :meth:`set_state`.

    State
    -----
    The whole state, one slot a row. Frames are asset frame indices, action ids
    index ``graph.actions`` and fork ids ``graph.forks``; a *boundary* is a frame
    boundary (one :meth:`_tick`). Quoted: the slot's :meth:`get_state` key.

    ======================  =====================================================================
    slot                    what it holds; when it changes
    ======================  =====================================================================
    *settings*              set by the constructor and :meth:`set_state`, unless said otherwise;
                            snapshot keys: "asset" and those of "settings"
    ``_asset``              the shared asset (its frame count and fingerprint in "asset")
    ``_graph``              the shared :class:`~peopletex.runtime.graph.PlaybackGraph` of the asset
                            for ``_morph_frames`` and ``_end_window`` (in whole frames)
    ``_morph_frames``       ``k``, frames of every morph
    ``_last_morph_step``    ``k - 1``, the last morph step: on it the sprite is free again
    ``_end_window``         seconds of footage before a stretch's end where idle looks for its exit
    ``_exit_time``          fraction of an occurrence after which leaving it counts as finished
    ``_sigma``              random mode's cost scale as given; None: ``graph.default_sigma``
    ``_random``             whether idle playback draws forks at random; the ``random`` setter too
    ``_random_options``     per free node, None or ``(total weight, ((running weight, choice), ...))``:
                            the draw of random mode (``graph.random_tables`` for the sigma in use)
    ``_random_fallback``    per free node, the choice of random mode where nothing is offered
    ``_time_scale``         footage time per real time; the ``time_scale`` setter too
    ``_phase_rate``         phase units per second of ``dt``: ``asset.fps * _time_scale * ONE``;
                            changes with ``_time_scale``
    ``_update_rate``        ``_phase_rate`` as it was when the current (or last) update began
                            crossing boundaries: event times and a stop at a boundary divide by it
    ``_max_pending``        most actions :meth:`perform` may queue
    ``_max_events``         most undrained events kept (0: none)
    *clock*
    ``_clock``              the sprite clock, seconds ("clock"); each unpaused :meth:`update`, and
                            set back to the boundary where a handler pauses or raises
    ``_phase``              progress towards the next boundary, in units of 2**-32 frame
                            (:data:`~peopletex.runtime.phase.ONE` is a frame), ``-SNAP .. ONE - 1``
                            ("acc"); each :meth:`update`
    ``_paused``             whether :meth:`update` stands still ("paused"); :meth:`pause`, :meth:`resume`
    *playback*              boundaries change these
    ``_frame``              the frame playback is at: the plain frame, or the morph's b frame ("pos")
    ``_morph_step``         -1 with no morph on screen, else the morph frame shown, ``0 .. k - 1``
    ``_morph_a_first``      the morph's a frame at step 0 (the launch node + 1): step ``j`` shows a
                            frame ``min(_morph_a_first + j, _morph_a_last)``; set at a launch
    ``_morph_a_last``       where the a frames stop: the fork's ``src``, or the segment's last frame
    ``_morph_b_base``       the join's ``dst - k``: step ``j`` shows b frame
                            ``max(_morph_b_base + j, _morph_b_floor)``; set at a launch
    ``_morph_b_floor``      the first frame of ``dst``'s segment, before which b frames hold
    ``_morph_join``         what the morph crosses: a fork id, ``DISSOLVE`` or ``WRAP`` (these six
                            are "morph", in this order)
    ``_facing``             +1 as filmed, -1 mirrored ("facing"); flips at a mirrored launch
    ``_turn_to``            0, or the facing :meth:`face` asked for and not yet reached ("turn")
    ``_motion_dx``          root motion of the last :meth:`update`, source pixels, facing applied;
    ``_motion_dy``          zeroed at each update, added to at each boundary it crosses
    ``_rng_state``          SplitMix64 state, below 2**64 ("rng"); advances at each random draw
    *actions*
    ``_action``             id of the performed action playing, or -1 ("action", by name); set when
                            it starts, -1 when it finishes or is interrupted
    ``_occurrence_start``   its occurrence ``[start, end)``, frames ("occurrence")
    ``_occurrence_end``
    ``_release_frame``      the first node from which leaving it counts as finishing it
    ``_protected``          whether the playing action keeps the sprite until ``_release_frame``
                            ("locked"); False after ``perform(queue=False)``, True again at
                            :meth:`cancel` and when an action starts or ends
    ``_pending``            ids of the actions asked for and not started, in order ("pending", by
                            name); :meth:`perform`, :meth:`cancel`, and a start pops the first
    ``_target``             ``_pending[0]``, or -1 when nothing is pending (kept for the step)
    ``_hold_facing``        0, or the facing the next action must start with (``perform(facing=)``,
                            "hold"); 0 once it starts, at :meth:`cancel`, and where only a
                            mirrored join leads there
    *events*                not part of a snapshot
    ``_events``             undrained :class:`Event` s, oldest first; :meth:`poll_events` drains it
    ``_events_dropped``     events dropped past ``_max_events`` (:attr:`events_dropped`)
    ``_in_handler``         True while ``on_event`` runs, so :meth:`update` and :meth:`set_state` refuse
    ``on_event``            the event handler, or None (see Attributes); set by game code
    ======================  =====================================================================
    """

    __slots__ = (
        "_asset", "_graph", "_morph_frames", "_last_morph_step", "_end_window", "_exit_time", "_sigma",
        "_random", "_random_options", "_random_fallback", "_time_scale", "_phase_rate", "_update_rate",
        "_max_pending", "_max_events",
        "_clock", "_phase", "_paused",
        "_frame", "_morph_step", "_morph_a_first", "_morph_a_last", "_morph_b_base", "_morph_b_floor",
        "_morph_join", "_facing", "_turn_to", "_motion_dx", "_motion_dy", "_rng_state",
        "_action", "_occurrence_start", "_occurrence_end", "_release_frame", "_protected",
        "_pending", "_target", "_hold_facing",
        "_events", "_events_dropped", "_in_handler",
        "on_event", "__weakref__",
    )

    def __init__(self, asset, seed: int = 0, *, random: bool = False, time_scale: float = 1.0,
                 morph_frames: int = 4, sigma: float | None = None, end_window: float = 1.0,
                 exit_time: float = 0.75, max_pending: int = 8, max_events: int = 1024, start_frame: int | None = None):
        if not is_int(seed):
            raise SpriteError(f"seed must be an integer, got {describe(seed)}")
        self._asset = asset
        self.on_event = None
        self._in_handler = False
        self._events: deque[Event] = deque()
        self._events_dropped = 0
        self._apply_settings({
            "random": random, "time_scale": time_scale, "morph_frames": morph_frames, "sigma": sigma,
            "end_window": end_window, "exit_time": exit_time, "max_pending": max_pending, "max_events": max_events,
        })
        g = self._graph
        if start_frame is None:
            start = g.wrap_start
        else:
            start = check_int("start_frame", start_frame, 0, g.n - 1)
            if not g.in_graph[start]:
                raise SpriteError(
                    f"start_frame {start} is outside the playable graph; pick a frame in one of "
                    f"the segments {list(g.segments)}"
                )
        self._rng_state = int(seed) & MASK64
        self._motion_dx = self._motion_dy = 0.0
        self._facing = 1
        self._turn_to = 0
        self._hold_facing = 0  # the facing the next action must start with (perform's facing=), or 0
        self._phase = 0
        self._clock = 0.0
        self._paused = False
        self._frame = start
        self._morph_step = -1
        self._morph_a_first = self._morph_a_last = self._morph_b_base = self._morph_b_floor = 0
        self._morph_join = 0
        self._action = -1
        self._occurrence_start = self._occurrence_end = self._release_frame = 0
        self._protected = True
        self._pending: list[int] = []
        self._target = -1

    def _apply_settings(self, settings: dict) -> None:
        s = checked_settings(settings)
        k, ew, sigma, ts = s["morph_frames"], s["end_window"], s["sigma"], s["time_scale"]
        asset = self._asset
        fps = float(asset.fps)
        g = playback_graph(asset, k, max(1, round(ew * fps)))
        self._graph = g
        self._morph_frames = k
        self._last_morph_step = k - 1
        self._end_window = ew
        self._exit_time = s["exit_time"]
        self._sigma = sigma
        self._random = s["random"]
        self._random_options, self._random_fallback = g.random_tables(g.default_sigma if sigma is None else sigma)
        self._time_scale = ts
        self._phase_rate = fps * ts * ONE
        self._update_rate = self._phase_rate
        self._max_pending = s["max_pending"]
        self._max_events = s["max_events"]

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
    def random(self) -> bool:
        """Whether idle playback takes forks at random (settable)."""
        return self._random

    @random.setter
    def random(self, value: bool) -> None:
        self._random = check_bool("random", value)

    @property
    def time_scale(self) -> float:
        """Playback speed factor (settable; takes effect from the next update)."""
        return self._time_scale

    @time_scale.setter
    def time_scale(self, value: float) -> None:
        self._time_scale = check_at_most("time_scale", check_float("time_scale", value), MAX_TIME_SCALE)
        self._phase_rate = float(self._asset.fps) * self._time_scale * ONE

    @property
    def morph_frames(self) -> int:
        return self._morph_frames

    @property
    def sigma(self) -> float:
        """Random mode's cost scale in use."""
        return self._graph.default_sigma if self._sigma is None else self._sigma

    # -- what is on screen ----------------------------------------------------

    @property
    def current(self) -> FrameView | MorphView:
        """What to draw now: a :class:`FrameView`, or a :class:`MorphView` during a morph."""
        step = self._morph_step
        if step < 0:
            return FrameView(self._frame, self._facing < 0)
        a = self._morph_a_first + step
        if a > self._morph_a_last:
            a = self._morph_a_last
        join = self._morph_join
        b = self._frame
        if join < 0:  # a dissolve: no lines
            return MorphView(a, b, (step + 1) / (self._morph_frames + 1), EMPTY_LINES, self._facing < 0, False)
        g = self._graph
        lines = g.step_cache.get((join, a, b))  # the join's lines in frames a and b (step_lines.py)
        if lines is None:
            lines = g.step_lines(join, a, b)
        mirror = g.fork_mirror[join]
        return MorphView(a, b, (step + 1) / (self._morph_frames + 1), lines,
                         (-self._facing if mirror else self._facing) < 0, mirror)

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
            if len(self._pending) >= self._max_pending:
                raise SpriteError(
                    f"cannot queue {action!r}: {self._max_pending} actions are already pending "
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
            raise SpriteError("update() was called from inside an on_event handler; "
                              "call it from the game loop instead")
        if dt.__class__ is not float:
            if isinstance(dt, (bool, np.bool_)) or not isinstance(dt, numbers.Real):
                raise SpriteError(f"dt must be a number of seconds, got {describe(dt)}")
            try:
                dt = float(dt)
            except OverflowError:  # an integer too large for a float
                raise SpriteError(f"dt must be a finite number of seconds >= 0, got {describe(dt)}") from None
        if not 0.0 <= dt < math.inf:
            raise SpriteError(f"dt must be a finite number of seconds >= 0, got {describe(dt)}")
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
        """Cross one frame boundary: choose and show the next frame, record events."""
        g = self._graph
        p = self._frame
        step = self._morph_step
        if 0 <= step < self._last_morph_step:
            step += 1
            self._morph_step = step
            q = self._morph_b_base + step
            rx = g.root_dx
            if rx is not None:  # the blend's motion: each stream's step, weighted as drawn
                t = (step + 1) / (self._morph_frames + 1)
                a = self._morph_a_first + step
                fb = self._facing
                if a <= self._morph_a_last:
                    self._motion_dx += (1.0 - t) * self._facing_a() * rx[a]
                    self._motion_dy += (1.0 - t) * g.root_dy[a]
                if q > p and q > self._morph_b_floor:
                    self._motion_dx += t * fb * rx[q]
                    self._motion_dy += t * g.root_dy[q]
            if q <= p:  # b stream held at its segment's start
                return
            self._frame = q
            launched = False
        else:
            if self._action >= 0 and self._protected and p < self._release_frame:
                c = CONTINUE
            elif self._turn_to and (p in g.mirror_at or (g.turn_plan is not None and g.turn_plan[p] != UNREACHABLE)):
                # face(): the cheapest mirrored join here, or the way to the nearest one
                c = g.mirror_at[p][0] if p in g.mirror_at else g.turn_plan[p]
            elif self._target >= 0:
                c = g.plan[self._target][p]
                hold = self._hold_facing
                if hold:  # perform(facing=): keep the facing on the way there
                    steady = g.steady_plan(self._target)[p]
                    if steady != UNREACHABLE:
                        c = steady
                    else:  # only a mirrored join leads there: the action starts facing the other way
                        self._hold_facing = 0
            elif self._random:
                opt = self._random_options[p]
                if opt is None:
                    c = self._random_fallback[p]
                else:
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
                rx = g.root_dx
                if rx is not None and p + 1 <= self._morph_a_last:  # the a stream steps on; b only jumped
                    t = 1.0 - 1.0 / (self._morph_frames + 1)
                    self._motion_dx += t * self._facing_a() * rx[p + 1]
                    self._motion_dy += t * g.root_dy[p + 1]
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
        """Begin the morph of choice ``c`` (fork id, DISSOLVE or WRAP) from free node ``p``."""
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
        return q

    def _facing_a(self) -> int:
        """During a morph, the facing its a frames are drawn with: the other way across a
        mirrored join (the sprite's facing flipped when the join launched)."""
        join = self._morph_join
        return -self._facing if join >= 0 and self._graph.fork_mirror[join] else self._facing

    def _release_frame_of(self, s: int, e: int) -> int:
        """The first node from which leaving occurrence ``[s, e)`` counts as finishing it."""
        r = s - 1 + math.ceil(self._exit_time * (e - s))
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
                       ss + self._morph_a_last, ss + dst, None, "wrap" if c == WRAP else "dissolve")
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
            "settings": {
                "random": self._random, "time_scale": self._time_scale, "morph_frames": self._morph_frames,
                "sigma": self._sigma, "end_window": self._end_window, "exit_time": self._exit_time,
                "max_pending": self._max_pending, "max_events": self._max_events,
            },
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
        old = {name: getattr(self, name) for name in (
            "_graph", "_morph_frames", "_last_morph_step", "_end_window", "_exit_time", "_sigma", "_random",
            "_random_options", "_random_fallback", "_time_scale", "_phase_rate", "_update_rate",
            "_max_pending", "_max_events")}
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
        self._events.clear()
