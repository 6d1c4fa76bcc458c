"""Helpers the sprite tests share (not collected as a test module)."""

from __future__ import annotations


def facing_when_started(sprite, action: str = "wave", steps: int = 200, dt: float = 0.1) -> int:
    """Step ``sprite`` by ``dt`` until ``action`` starts and return the way it faces then.

    Raises AssertionError when ``action`` has not started within ``steps`` updates.
    """
    for _ in range(steps):
        sprite.update(dt)
        for e in sprite.poll_events():
            if e.kind == "started" and e.action == action:
                return sprite.facing
    raise AssertionError(f"{action} never started")
