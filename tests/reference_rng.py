"""SplitMix64 in plain steps: the reference the sprite's inlined random draw is held to.

The sprite (runtime/sprite.py, ``Sprite._tick``) advances its generator and maps the
output to a weighted choice in a few inlined lines, since a function call per draw costs
more than the draw; tests/test_sprite.py holds those lines to these functions (Steele, Lea
and Flood, "Fast splittable pseudorandom number generators", OOPSLA 2014; the constants
are those of Java's SplittableRandom).
"""

from __future__ import annotations

from peopletex.runtime.rng import MASK64

GOLDEN = 0x9E3779B97F4A7C15
MIX1 = 0xBF58476D1CE4E5B9
MIX2 = 0x94D049BB133111EB


def splitmix64_next(state: int) -> tuple[int, int]:
    """Advance ``state``; return ``(new_state, output)``, both in ``[0, 2**64)``."""
    s = (state + GOLDEN) & MASK64
    z = ((s ^ (s >> 30)) * MIX1) & MASK64
    z = ((z ^ (z >> 27)) * MIX2) & MASK64
    return s, z ^ (z >> 31)


def seed_state(seed: int) -> int:
    """The generator state for an integer seed (any int; taken modulo 2**64)."""
    return int(seed) & MASK64


def below(output: int, total: int) -> int:
    """Map a 64-bit output to ``[0, total)`` without bias beyond 2**-64 (Lemire's multiply-shift)."""
    return (output * total) >> 64
