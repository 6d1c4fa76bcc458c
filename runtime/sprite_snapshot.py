"""The sprite snapshot format: its name, version and keys, and the checks a snapshot passes
before :meth:`peopletex.Sprite.set_state` restores it.

:meth:`~peopletex.Sprite.get_state` writes the format; :class:`CheckedSnapshot`
reads it back field by field and refuses anything malformed with a
:class:`~peopletex.errors.SpriteError` naming the field, first what needs no
playback graph, then (:meth:`CheckedSnapshot.check_against`) what does. A bad value is
quoted through :func:`~peopletex.runtime.sprite_settings.describe`, so a huge integer
anywhere in a snapshot is refused like any other bad value.

``facing``, ``turn`` and ``hold`` must agree as play leaves them. ``facing`` is 1 or -1;
``turn`` is 0 or the other facing (:meth:`~peopletex.Sprite.face` asks for no turn to the
way the sprite already faces, and a mirrored join reaching the asked-for facing ends the
turn). ``hold`` is 0, or, with an action pending, the facing that action will start with:
``turn`` while a turn waits, else ``facing``. So ``perform(facing=f)`` leaves hold ``f``
with turn ``f`` or facing ``f``; :meth:`~peopletex.Sprite.face` moves a hold with the turn
it asks for; the turn's mirrored join makes the held facing the sprite's facing; on the
way to the action no further mirrored join is taken while the hold lasts (the steady
plan), and the hold is dropped when only a mirrored join leads there, when the action
starts and at cancel. Anything else contradicts itself: a turn toward the facing the
sprite already has, a hold of the facing a waiting turn is leaving, a hold of the other
facing with no turn to it, or a hold with nothing pending. (Playback reads only whether a
facing is held, never which: the steady plan keeps whatever facing the sprite has. A
snapshot made before face() moved a hold can hold a stale facing, and is refused.)
"""

from __future__ import annotations

from ..errors import PeopletexError, SpriteError
from .graph import DISSOLVE, WRAP
from .phase import ONE, SNAP
from .rng import MASK64
from .sprite_settings import SETTING_NAMES, SpriteSettings, describe, is_int

__all__ = ["STATE_FORMAT", "STATE_VERSION", "MAX_CLOCK", "STATE_KEYS", "FACING_KEYS", "HOLD_KEY", "SETTING_KEYS",
           "CheckedSnapshot"]

STATE_FORMAT = "peopletex.sprite"
STATE_VERSION = 1

MAX_CLOCK = 1e12  # seconds of footage time a snapshot may hold (some 30,000 years)

STATE_KEYS = frozenset(
    ("format", "version", "asset", "settings", "clock", "acc", "paused", "rng",
     "pos", "morph", "action", "occurrence", "locked", "pending")
)
FACING_KEYS = frozenset(("facing", "turn"))  # absent from snapshots made before sprites could turn
HOLD_KEY = "hold"  # optional beside them: absent from snapshots made before perform(facing=) held it
SETTING_KEYS = frozenset(SETTING_NAMES)


def _bad(field: str, what: str) -> SpriteError:
    return SpriteError(f"sprite snapshot field {field!r}: {what}")


class CheckedSnapshot:
    """A snapshot checked field by field (the part that needs no graph), its fields as plain values.

    The fields are checked in the order of the steps below, each field's own checks in turn;
    the first bad one raises."""

    def __init__(self, s):
        if not isinstance(s, dict):
            raise SpriteError(f"a sprite snapshot is a dict from Sprite.get_state(), got {type(s).__name__}")
        self._check_keys(s)
        self._check_header(s)
        self._check_clock(s)
        self._check_playback(s)
        self._check_actions(s)
        self._check_facing(s)

    @staticmethod
    def _check_keys(s: dict) -> None:
        keys = set(s)
        optional = FACING_KEYS | {HOLD_KEY}
        if (not (STATE_KEYS <= keys <= STATE_KEYS | optional) or len(keys & FACING_KEYS) == 1
                or (HOLD_KEY in keys and not FACING_KEYS <= keys)):
            missing, extra = sorted(STATE_KEYS - keys), sorted(map(describe, keys - STATE_KEYS - optional))
            raise SpriteError(f"sprite snapshot keys are wrong (missing {missing}, unexpected {extra}; "
                              "'facing' and 'turn' come together or not at all, and 'hold' only with them)")

    def _check_header(self, s: dict) -> None:
        """format, version, settings and asset."""
        if not isinstance(s["format"], str) or s["format"] != STATE_FORMAT:
            raise _bad("format", f"expected {STATE_FORMAT!r}, got {describe(s['format'])}")
        if not is_int(s["version"]) or s["version"] != STATE_VERSION:
            raise _bad("version", f"this peopletex reads version {STATE_VERSION}, got {describe(s['version'])}")
        st = s["settings"]
        if not isinstance(st, dict) or set(st) != SETTING_KEYS:
            raise _bad("settings", f"expected a dict with keys {sorted(SETTING_KEYS)}")
        try:
            self.settings = SpriteSettings(**st)
        except SpriteError as exc:
            raise _bad("settings", str(exc)) from None
        a = s["asset"]
        if not (isinstance(a, (list, tuple)) and len(a) == 2 and all(is_int(x) for x in a)):
            raise _bad("asset", f"expected [frame_count, fingerprint], got {describe(a)}")
        self.asset = tuple(int(x) for x in a)

    def _check_clock(self, s: dict) -> None:
        """clock, acc, paused and rng."""
        clock = s["clock"]
        if isinstance(clock, bool) or not isinstance(clock, (int, float)) or not (0 <= clock <= MAX_CLOCK):
            raise _bad("clock", f"expected a number of seconds from 0 to {MAX_CLOCK:g}, got {describe(clock)}")
        self.clock = float(clock)
        self.acc = s["acc"]
        if not is_int(self.acc) or not -SNAP <= self.acc < ONE:
            raise _bad("acc", f"expected an integer in {-SNAP}..{ONE - 1}, got {describe(self.acc)}")
        self.acc = int(self.acc)
        self.paused = s["paused"]
        if not isinstance(self.paused, bool):  # plain bool only: a snapshot is plain data
            raise _bad("paused", f"expected True or False, got {describe(self.paused)}")
        self.rng = s["rng"]
        if not is_int(self.rng) or not 0 <= self.rng <= MASK64:
            raise _bad("rng", f"expected an integer in 0..2**64-1, got {describe(self.rng)}")
        self.rng = int(self.rng)

    def _check_playback(self, s: dict) -> None:
        """pos and morph."""
        self.pos = s["pos"]
        if not is_int(self.pos):
            raise _bad("pos", f"expected an integer frame, got {describe(self.pos)}")
        self.pos = int(self.pos)
        m = s["morph"]
        if not (isinstance(m, (list, tuple)) and len(m) == 6 and all(is_int(x) for x in m)):
            raise _bad("morph", f"expected 6 integers, got {describe(m)}")
        self.morph = tuple(int(x) for x in m)

    def _check_actions(self, s: dict) -> None:
        """action, occurrence, locked and pending."""
        self.action = s["action"]
        if self.action is not None and not isinstance(self.action, str):
            raise _bad("action", f"expected None or an action name, got {describe(self.action)}")
        occ = s["occurrence"]
        if occ is None:
            self.occurrence = (0, 0)
        elif isinstance(occ, (list, tuple)) and len(occ) == 2 and all(is_int(x) for x in occ):
            self.occurrence = tuple(int(x) for x in occ)
        else:
            raise _bad("occurrence", f"expected None or [start, end], got {describe(occ)}")
        if (occ is None) != (self.action is None):
            raise _bad("occurrence", "must be given exactly when an action is playing")
        self.locked = s["locked"]
        if not isinstance(self.locked, bool):
            raise _bad("locked", f"expected True or False, got {describe(self.locked)}")
        p = s["pending"]
        if not isinstance(p, (list, tuple)) or not all(isinstance(x, str) for x in p):
            raise _bad("pending", f"expected a list of action names, got {describe(p)}")
        if len(p) > self.settings.max_pending:
            raise _bad("pending", f"{len(p)} actions pending, above max_pending={self.settings.max_pending}")
        self.pending_names = list(p)

    def _check_facing(self, s: dict) -> None:
        """facing, turn and hold, which must agree (the module docstring)."""
        self.facing, self.turn = s.get("facing", 1), s.get("turn", 0)
        if not is_int(self.facing) or self.facing not in (1, -1):
            raise _bad("facing", f"expected 1 or -1, got {describe(self.facing)}")
        if not is_int(self.turn) or self.turn not in (0, 1, -1) or self.turn == self.facing:
            raise _bad("turn", f"expected 0 or the other facing than {self.facing}, got {describe(self.turn)}"
                               + (" (a turn toward the facing it already has)" if self.turn == self.facing else ""))
        self.facing, self.turn = int(self.facing), int(self.turn)
        self.hold = s.get(HOLD_KEY, 0)
        if not is_int(self.hold) or self.hold not in (0, 1, -1):
            raise _bad("hold", f"expected 0, 1 or -1, got {describe(self.hold)}")
        if self.hold and not self.pending_names:
            raise _bad("hold", "a facing is held only for a pending action, and none is pending")
        self.hold = int(self.hold)
        held = self.turn or self.facing  # the facing the next action would start with
        if self.hold and self.hold != held:
            waits = f"a turn to {self.turn} waits" if self.turn else f"it faces {self.facing} with no turn waiting"
            raise _bad("hold", f"holds facing {self.hold} for the pending action, but {waits}, so that action "
                               f"would start facing {held}: facing, turn and hold contradict each other")

    def check_against(self, g) -> None:
        """The checks that need the playback graph of the snapshot's settings."""
        if self.asset != (g.n, g.fingerprint):
            raise _bad("asset", f"the snapshot is of another asset ({describe(self.asset[0])} frames, fingerprint "
                               f"{describe(self.asset[1])}; this one has {g.n} frames, fingerprint {g.fingerprint})")
        n, k = g.n, g.k
        if not 0 <= self.pos < n or not g.in_graph[self.pos]:
            raise _bad("pos", f"expected a frame in 0..{n - 1} inside the playable graph {list(g.segments)}, "
                             f"got {describe(self.pos)}")
        mj, ma, macap, mbase, mbstart, mf = self.morph
        if not -1 <= mj < k:
            raise _bad("morph", f"morph step {describe(mj)} is outside -1..{k - 1}")
        if mj >= 0:
            if not (0 <= mf < len(g.forks) or mf in (DISSOLVE, WRAP)):
                raise _bad("morph", f"morph id {describe(mf)} is neither a transition of this asset "
                                   f"(0..{len(g.forks) - 1}) nor a dissolve ({DISSOLVE}) or wrap ({WRAP})")
            if not (0 <= macap < n and g.in_graph[macap] and 0 <= ma <= macap + 1):
                raise _bad("morph", f"a frames {describe(ma)}..{describe(macap)} are not playable frames "
                                   f"(0..{n - 1} in {list(g.segments)})")
            if not (0 <= mbstart < n and g.in_graph[mbstart] and mbstart - k <= mbase < n):
                raise _bad("morph", f"b frames from {describe(mbase)} (not before {describe(mbstart)}) are not "
                                   f"playable frames (0..{n - 1} in {list(g.segments)})")
            if self.pos != max(mbase + mj, mbstart):
                raise _bad("morph", f"morph step {mj} puts the b frame at {max(mbase + mj, mbstart)}, not at pos {self.pos}")
            last_b = max(mbase + k - 1, mbstart)
            if not (last_b < n and all(g.in_graph[self.pos : last_b + 1])):
                raise _bad("morph", f"the morph's b frames run from {self.pos} to {last_b}, past the playable "
                                   f"frames {list(g.segments)}")
        try:
            self.pending = [g.action_id(name) for name in self.pending_names]
        except PeopletexError as exc:
            raise _bad("pending", str(exc)) from None
        if self.action is None:
            self.act = -1
        else:
            try:
                self.act = g.action_id(self.action)
            except PeopletexError as exc:
                raise _bad("action", str(exc)) from None
            s, e = self.occurrence
            if (s, e) not in g.occurrences[self.act] or not s <= self.pos < e:
                raise _bad("occurrence", f"[{describe(s)}, {describe(e)}) is not an occurrence of {self.action!r} "
                                        f"holding the current frame {self.pos}")
        if not self.locked and (self.act < 0 or not self.pending):
            raise _bad("locked", "an unprotected action needs both a playing action and a pending one")
