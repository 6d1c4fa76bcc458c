"""The sprite's settings: their bounds and the checks the constructor, the setters and
:meth:`~peopletex.Sprite.set_state` share.

Each check raises :class:`~peopletex.errors.SpriteError` naming the setting and
returns the value as a plain Python bool, int or float. A bad value is quoted in the
message through :func:`describe`, which names an integer of more than 30 digits by its
number of digits instead of writing it out (Python refuses to write out an int of more
than 4,300 digits, so formatting one in full would raise a plain ValueError instead).
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from ..errors import SpriteError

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
    "checked_settings",
]

MAX_TIME_SCALE = 100.0  # the fastest playback: footage time per real time
MAX_END_WINDOW = 60.0  # seconds: the longest window before an occurrence's end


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


def checked_settings(s: dict) -> dict:
    """The settings of a sprite (the keys of a snapshot's ``"settings"``), checked in this
    order and made plain values; the first bad one raises."""
    return {
        "random": check_bool("random", s["random"]),
        "time_scale": check_at_most("time_scale", check_float("time_scale", s["time_scale"]), MAX_TIME_SCALE),
        "morph_frames": check_int("morph_frames", s["morph_frames"], 1, 1024),
        "sigma": check_float("sigma", s["sigma"], positive=True, allow_none=True),
        "end_window": check_at_most("end_window", check_float("end_window", s["end_window"]), MAX_END_WINDOW),
        "exit_time": check_exit_time(s["exit_time"]),
        "max_pending": check_int("max_pending", s["max_pending"], 1, 1 << 20),
        "max_events": check_int("max_events", s["max_events"], 0, 1 << 30),
    }
