"""SplitMix64: the sprite's own random generator, in plain Python integers.

Its whole state is one integer below 2**64 (:data:`MASK64` bounds it), so a snapshot
holds it exactly and the same seed gives the same numbers on every machine (Steele,
Lea and Flood, "Fast splittable pseudorandom number generators", OOPSLA 2014, with the
constants of Java's SplittableRandom). A seed is taken modulo 2**64. Each draw advances
the state and maps the 64-bit output to ``[0, total)`` by Lemire's multiply-shift
(``output * total >> 64``). The sprite's step inlines the draw
(:meth:`~peopletex.runtime.sprite.Sprite._tick`); tests/reference_rng.py writes it
out step by step, and the tests hold the sprite's draws to it.
"""

from __future__ import annotations

__all__ = ["MASK64"]

MASK64 = (1 << 64) - 1
