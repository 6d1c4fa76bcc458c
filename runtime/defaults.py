"""The sprite's, render's and play's defaults, and the render and play limits, in one place.

What a :class:`~peopletex.Sprite` (through
:class:`~peopletex.runtime.sprite_settings.SpriteSettings`) and its playback graph, and
:func:`~peopletex.runtime.offline.render` and the window
(:mod:`peopletex.runtime.window`) use when a setting is not given, and the
bounds render and play hold the given ones to (the sprite's own bounds are in
:mod:`~peopletex.runtime.sprite_settings`); the command line's help texts and
argparse defaults read them from here.
"""

from __future__ import annotations

# -- the sprite (each a field of SpriteSettings, which documents it) -----------------

#: Playback speed: footage time per real time.
TIME_SCALE = 1.0

#: Frames of every morph across a join.
MORPH_FRAMES = 4

#: Seconds of footage before a stretch's end within which an idle sprite takes the cheapest exit.
END_WINDOW = 1.0

#: Fraction of an occurrence after which leaving it counts as finishing it.
EXIT_TIME = 0.75

#: Most actions a sprite may have queued.
MAX_PENDING = 8

#: Most undrained events a sprite keeps.
MAX_EVENTS = 1024

# -- render and play ------------------------------------------------------------------

#: The sprite's random seed when none is given (random mode).
DEFAULT_SEED = 0

#: Length of a render with no actions to perform and no length given.
DEFAULT_SECONDS = 5.0

#: With actions to perform and no length given: footage kept after the last action ends.
TAIL_SECONDS = 0.5

#: A render without a length given stops here even if the actions have not all played.
MAX_AUTO_SECONDS = 600.0

#: Longest render a length may ask for (an hour).
MAX_SECONDS = 3600.0

#: Highest output frame rate of a render.
MAX_FPS = 1000.0

#: Largest output side in pixels (a render's size or a window's).
MAX_SIDE = 8192

#: Background of a video or a window when none is given: a dark slate grey (straight RGB in [0, 1]).
DEFAULT_BACKGROUND = (0.13, 0.14, 0.16)

#: Renders of at least this many frames show a progress bar (on a terminal).
PROGRESS_FRAMES = 90

#: Default window: the footage's size scaled to fit this box ...
MAX_WINDOW = (1280, 720)
#: ... and scaled up (at most) to be this tall.
MIN_WINDOW_HEIGHT = 480
