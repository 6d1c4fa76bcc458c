"""The sprite's settings as one frozen type, :class:`SpriteSettings`, with their bounds
and the checks the constructor, the setters and :meth:`~peopletex.Sprite.set_state` share.

The settings' names are :class:`SpriteSettings`'s fields (:data:`SETTING_NAMES`, the keys
of a snapshot's ``"settings"``); their defaults are in :mod:`~peopletex.runtime.defaults`.
Each check raises :class:`~peopletex.errors.SpriteError` naming the setting and
returns the value as a plain Python bool, int or float. A bad value is quoted in the
message through :func:`describe`, which names an integer of more than 30 digits by its
number of digits instead of writing it out (Python refuses to write out an int of more
than 4,300 digits, so formatting one in full would raise a plain ValueError instead).
"""

from __future__ import annotations

import dataclasses
import math
import numbers

import numpy as np

from ..errors import SpriteError
from . import defaults

__all__ = [
    "MAX_TIME_SCALE",
    "MAX_END_WINDOW",
    "is_int",
    "describe",
    "check_int",
    "check_float",
    "check_at_most",
    "check_exit_time",
    "check_bool",
    "SpriteSettings",
    "SETTING_NAMES",
    "end_window_frames",
]

MAX_TIME_SCALE = 100.0  # the fastest playback: footage time per real time
MAX_END_WINDOW = 60.0  # seconds: the longest window before an occurrence's end
MAX_MORPH_FRAMES = 1024
MAX_PENDING = 1 << 20  # the largest max_pending
MAX_EVENTS = 1 << 30  # the largest max_events


def is_int(v) -> bool:
    return isinstance(v, numbers.Integral) and not isinstance(v, (bool, np.bool_))


_SHOWN_INT = 10 ** 30  # integers at least this big are described by their number of digits
_EXACT_DIGITS_BITS = 1 << 17  # up to this size (about 39,000 digits) the count of digits is exact
_SHOWN_ITEMS = 8  # items of a list, tuple or dict shown before "..."
_SHOWN_CHARS = 80  # longest repr of anything else shown
_SHOWN_DEPTH = 3  # levels of nested containers shown


def _int_text(v: int) -> str:
    if -_SHOWN_INT < v < _SHOWN_INT:
        return str(v)
    m = -v if v < 0 else v
    bits = m.bit_length()
    digits = int((bits - 1) * math.log10(2)) + 1  # 2**(bits-1) <= m has this many digits, or one more
    if bits <= _EXACT_DIGITS_BITS:
        about = ""
        if m >= 10 ** digits:
            digits += 1
        elif m < 10 ** (digits - 1):  # (a float rounding of the estimate, whichever way)
            digits -= 1
    else:
        about = "about "
    return f"{'a negative' if v < 0 else 'an'} integer of {about}{digits:,} digits"


def describe(v) -> str:
    """``v`` as an error message quotes it: its repr, except that an integer of more than 30
    digits is named by its number of digits ("an integer of 5,001 digits"), containers show
    their first few items so described and anything else at most 80 characters of its repr.
    Never raises and never writes out a huge integer; containers nested deeper than
    three levels (or holding themselves) are shown as ``[...]``, ``(...)`` or ``{...}``."""
    return _describe(v, 0)


def _describe(v, depth: int) -> str:
    if is_int(v):
        return _int_text(int(v))
    if isinstance(v, (list, tuple, dict)) and depth >= _SHOWN_DEPTH:
        return "[...]" if isinstance(v, list) else "(...)" if isinstance(v, tuple) else "{...}"
    if isinstance(v, (list, tuple)):
        items = [_describe(x, depth + 1) for x in v[:_SHOWN_ITEMS]] + (["..."] if len(v) > _SHOWN_ITEMS else [])
        if isinstance(v, list):
            return "[" + ", ".join(items) + "]"
        return "(" + ", ".join(items) + ("," if len(v) == 1 else "") + ")"
    if isinstance(v, dict):
        items = [f"{_describe(k, depth + 1)}: {_describe(x, depth + 1)}" for k, x in list(v.items())[:_SHOWN_ITEMS]]
        return "{" + ", ".join(items + (["..."] if len(v) > _SHOWN_ITEMS else [])) + "}"
    try:
        text = repr(v)
    except Exception:  # e.g. an object array holding a huge integer
        return f"an object of type {type(v).__name__}"
    return text if len(text) <= _SHOWN_CHARS else text[: _SHOWN_CHARS - 3] + "..."


def check_int(name, v, lo, hi=None) -> int:
    if not is_int(v):
        raise SpriteError(f"{name} must be an integer, got {describe(v)}")
    if v < lo or (hi is not None and v > hi):
        rng = f">= {lo}" if hi is None else f"in {lo}..{hi}"
        raise SpriteError(f"{name} must be {rng}, got {describe(v)}")
    return int(v)


def check_float(name, v, *, positive=False, allow_none=False):
    if v is None and allow_none:
        return None
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Real):
        raise SpriteError(f"{name} must be a number, got {describe(v)}")
    try:
        v = float(v)
    except OverflowError:  # an int beyond any float
        raise SpriteError(f"{name} must be a finite number, got an integer of {int(v).bit_length()} bits") from None
    if not math.isfinite(v) or v < 0 or (positive and v == 0):
        raise SpriteError(f"{name} must be a finite number {'> 0' if positive else '>= 0'}, got {v!r}")
    return v


def check_at_most(name, v, top):
    if v > top:
        raise SpriteError(f"{name} must be at most {top:g}, got {v!r}")
    return v


def check_exit_time(v) -> float:
    v = check_float("exit_time", v)
    if not 0 < v <= 1:
        raise SpriteError(f"exit_time must be in (0, 1] (a fraction of the occurrence), got {v!r}")
    return v


def check_bool(name, v) -> bool:
    if not isinstance(v, (bool, np.bool_)):
        raise SpriteError(f"{name} must be True or False, got {describe(v)}")
    return bool(v)


@dataclasses.dataclass(frozen=True, slots=True)
class SpriteSettings:
    """A sprite's settings, checked when made (the first bad one raises
    :class:`~peopletex.errors.SpriteError` naming it) and held as plain values.

    Parameters
    ----------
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
        Most actions :meth:`~peopletex.Sprite.perform` may have queued; one more raises.
    max_events
        Most undrained events kept; past it the oldest are dropped and counted
        in :attr:`~peopletex.Sprite.events_dropped`. 0 records no events (unless
        ``on_event`` is set).
    """

    random: bool = False
    time_scale: float = defaults.TIME_SCALE
    morph_frames: int = defaults.MORPH_FRAMES
    sigma: float | None = None
    end_window: float = defaults.END_WINDOW
    exit_time: float = defaults.EXIT_TIME
    max_pending: int = defaults.MAX_PENDING
    max_events: int = defaults.MAX_EVENTS

    def __post_init__(self) -> None:
        put = object.__setattr__
        put(self, "random", check_bool("random", self.random))
        put(self, "time_scale", check_at_most("time_scale", check_float("time_scale", self.time_scale), MAX_TIME_SCALE))
        put(self, "morph_frames", check_int("morph_frames", self.morph_frames, 1, MAX_MORPH_FRAMES))
        put(self, "sigma", check_float("sigma", self.sigma, positive=True, allow_none=True))
        put(self, "end_window", check_at_most("end_window", check_float("end_window", self.end_window), MAX_END_WINDOW))
        put(self, "exit_time", check_exit_time(self.exit_time))
        put(self, "max_pending", check_int("max_pending", self.max_pending, 1, MAX_PENDING))
        put(self, "max_events", check_int("max_events", self.max_events, 0, MAX_EVENTS))

    def replace(self, **changes) -> "SpriteSettings":
        """These settings with ``changes`` (checked as when made)."""
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> dict:
        """The settings by name, in field order: a snapshot's ``"settings"``."""
        return {name: getattr(self, name) for name in SETTING_NAMES}


#: The settings' names, in order.
SETTING_NAMES: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(SpriteSettings))


def end_window_frames(seconds: float, fps: float) -> int:
    """An end window of ``seconds`` as the whole frames (at least one) a playback graph takes."""
    return max(1, round(seconds * fps))
