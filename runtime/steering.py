"""Walking a sprite to a spot by its own root motion.

Game code that moves a character through its world adds ``sprite.root_motion``
to the character's position every update, so a walk does not slide its feet.
To send the character somewhere it must also choose what to perform: the
action that carries the feet toward the spot (``graph.travel``), and the
facing that makes it go that way (facing -1 reverses the footage's travel).
:class:`WalkTo` does that, one performance at a time, choosing again as each
walk finishes, and stands at ``rest`` once the spot is within half a walk.

A walk that starts facing the other way (only a mirrored join led to it from
where the sprite was) carries the character away; it is not chosen again from
there. Where no walk toward the spot can start facing the right way (footage
whose walks never turn round, like walk_wall's), :attr:`WalkTo.stuck` says so
and the character stops trying.
"""

from __future__ import annotations

from ..errors import PeopletexError

MIN_WALK = 0.1  # an action travels when it carries the feet this share of the longest travel or more
ARRIVE = 0.5  # the spot is reached within this share of the walk that would go there


class NoWalkError(PeopletexError):
    """The asset has no action that travels, so a character cannot be walked anywhere."""


def walks_of(graph) -> dict[str, float]:
    """The performable actions that carry the character, and how far (source pixels, as filmed).

    Raises
    ------
    NoWalkError
        No action travels: the asset has no root motion, or its person never walks.
    """
    travel = {a: graph.travel(a)[0] for a in graph.performable}
    longest = max((abs(v) for v in travel.values()), default=0.0)
    if longest < 1.0:
        raise NoWalkError(
            "no action of this asset travels (its root motion is zero or absent), so the character "
            "cannot walk anywhere: bake footage of the person walking, with a baker that stores root motion")
    return {a: v for a, v in travel.items() if abs(v) >= MIN_WALK * longest}


class WalkTo:
    """Steers ``sprite`` to spots along x by its root motion.

    Parameters
    ----------
    sprite : Sprite
    x : float
        Where the character is, in source pixels (any origin; + toward image right).
    say : callable, optional
        Given a line of text for each choice it makes (a game's debug overlay, a demo's printout).

    Attributes
    ----------
    x : float
        Where the character is now (the root motion of every update added).
    target : float or None
        The spot it walks to; None once there (or never sent).
    walks : dict
        The actions that travel and how far, as filmed (:func:`walks_of`).
    stuck : bool
        No walk toward the target starts facing the right way from here.
    """

    def __init__(self, sprite, x: float = 0.0, say=None):
        self.sprite = sprite
        self.walks = walks_of(sprite.graph)
        self.can_turn = bool(sprite.graph.mirror_at)
        self.rest = "rest" if "rest" in sprite.graph.performable else None
        self.x = float(x)
        self.target: float | None = None
        self.stuck = False
        self._say = say if say is not None else (lambda line: None)
        self._doing: tuple[str, int] | None = None  # the walk performed and its facing
        self._failed: set[tuple[str, int]] = set()

    def go(self, target: float) -> None:
        """Walk to ``target`` (source pixels, the same origin as :attr:`x`), from wherever it is."""
        self.target = float(target)
        self.stuck = False
        self._failed.clear()
        self._doing = None
        self._choose()

    def update(self, dt: float) -> list:
        """Advance the sprite by ``dt`` seconds, move :attr:`x` by its root motion, and choose
        again where a walk finished; returns the sprite's events (drained)."""
        self.sprite.update(dt)
        self.x += self.sprite.root_motion[0]
        events = self.sprite.poll_events()
        for ev in events:
            if self._doing is None or ev.action != self._doing[0]:
                continue
            if ev.kind == "started" and self.sprite.facing != self._doing[1]:
                # only a mirrored join led there: it walks the other way, so choose again
                self._say(f"{ev.time:6.2f}s    {ev.action} started facing the other way; choosing again")
                self._failed.add(self._doing)
                self._doing = None
                self._choose()
            elif ev.kind in ("finished", "interrupted"):
                self._doing = None
                self._choose()
        return events

    @property
    def walking(self) -> bool:
        return self.target is not None and not self.stuck

    def _choose(self) -> None:
        if self.target is None or self.stuck:
            return
        d = self.target - self.x
        s = self.sprite
        facings = (1, -1) if self.can_turn else (s.facing,)
        ahead = [(a, f, f * v) for a, v in self.walks.items() for f in facings if f * v * d > 0]
        if not ahead or abs(d) <= ARRIVE * min(abs(o[2]) for o in ahead):
            self._say(f"{s.time:6.2f}s    stopped at x = {self.x:+.0f} px, {abs(d):.0f} px from the spot")
            self.target = None
            if self.rest is not None:
                s.perform(self.rest)  # stand at rest until the next spot
            return
        ahead = [o for o in ahead if o[:2] not in self._failed]
        if not ahead:
            self.stuck = True
            self._say(f"{s.time:6.2f}s    no walk toward the spot starts from here facing the right way "
                            "(the footage never turns round between its walks); the character stops trying")
            return
        action, facing, step = min(ahead, key=lambda o: (o[1] != s.facing, abs(abs(o[2]) - abs(d))))
        turn = facing != s.facing
        s.perform(action, facing=facing)  # the walk starts facing this way
        self._doing = (action, facing)
        self._say(f"{s.time:6.2f}s    {action}" + (" after turning round" if turn else "") + f" ({step:+.0f} px)")
