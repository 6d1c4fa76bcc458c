"""A crowd: many sprites updated and drawn together, as a game does its extras.

:class:`Crowd` holds a fixed list of :class:`~peopletex.runtime.sprite.Sprite`. Its
:meth:`~Crowd.update` is ``Sprite.update_all`` over them (each sprite's state stays its own, so
every sprite's methods, commands and snapshots work as they do outside a crowd), and its
:meth:`~Crowd.draw_items` is ``Sprite.draw_items``: the list of ``DrawItem`` a game hands
``Renderer.draw``, carrying its columns, made without looking up the sprites' assets each frame
(a sprite's asset never changes).
"""

from __future__ import annotations

import numpy as np

from ..errors import SpriteError
from .draw_batch import DrawList, asset_codes
from .sprite import Sprite, _draw_list

__all__ = ["Crowd"]


class Crowd:
    """Sprites updated and drawn together.

    Parameters
    ----------
    sprites
        The sprites, in draw order (later over earlier); each once.

    Raises
    ------
    SpriteError
        Something other than a :class:`Sprite` among them, or a sprite twice.
    """

    __slots__ = ("_sprites", "_assets", "_codes")

    def __init__(self, sprites):
        sprites = list(sprites)
        for i, s in enumerate(sprites):
            if not isinstance(s, Sprite):
                raise SpriteError(f"Crowd: item {i} is a {type(s).__name__}, not a Sprite; give it sprites")
        if len(set(map(id, sprites))) != len(sprites):
            raise SpriteError("Crowd: a sprite is in the list twice; give each sprite once "
                              "(draw one sprite at two places with two sprites)")
        self._sprites = sprites
        self._assets = [s.asset for s in sprites]
        if sprites:
            assets, codes = asset_codes(self._assets)
        else:
            assets, codes = [], np.zeros(0, np.int64)
        codes.setflags(write=False)  # (handed to every frame's columns)
        self._codes = (assets, codes)

    @property
    def sprites(self) -> tuple[Sprite, ...]:
        """The sprites, in draw order."""
        return tuple(self._sprites)

    def __len__(self) -> int:
        return len(self._sprites)

    def update(self, dt: float) -> None:
        """``sprite.update(dt)`` for each sprite in turn, with exactly its effects
        (``Sprite.update_all``).

        Raises
        ------
        SpriteError
            As ``Sprite.update_all``: ``dt`` not a finite number >= 0 (nothing updated), or a
            sprite's update called from its own ``on_event``.
        """
        Sprite.update_all(self._sprites, dt)

    def draw_items(self, xs, ys, scale=1.0, flip=False) -> DrawList:
        """``Sprite.draw_items(crowd.sprites, xs, ys, scale, flip)``: ``xs``, ``ys`` one position a
        sprite, ``scale`` and ``flip`` one value for all or one a sprite.

        Raises
        ------
        SpriteError
            a sequence of another length than the crowd.
        """
        assets, codes = self._codes
        return _draw_list(self._sprites, self._assets, (list(assets), codes), xs, ys, scale, flip)
