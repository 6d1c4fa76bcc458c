"""The command line's values: sizes, action lists and backgrounds read from their text.

``peopletex render``, ``play`` and ``demo`` turn ``--size``, ``--perform`` and
``--background`` into the plain values the runtime takes; ``--size`` is read by
:func:`~peopletex.runtime.stage.parse_size` (re-exported here), which the crowd
demo's own command line uses too. Bad text raises :class:`RenderError` with a
message that names the option, which the command line prints on one line.
"""

from __future__ import annotations

import re

from ..errors import RenderError
from ..runtime.stage import Background, parse_size, read_background

__all__ = ["parse_actions", "parse_background", "parse_size"]


def parse_actions(text: str | None) -> list[str]:
    """``"kick,wave"`` -> ``["kick", "wave"]`` (empty items are an error)."""
    if text is None:
        return []
    names = [s.strip() for s in str(text).split(",")]
    if not names or any(not n for n in names):
        raise RenderError(f"--perform {text!r} must be action names separated by commas, e.g. kick,wave")
    return names


def parse_background(text: str | None) -> Background | None:
    """A ``--background`` value: None, an RGB colour tuple, or an RGB image array.

    Accepts ``#rrggbb``, three floats ``r,g,b`` in [0, 1], or the path of an
    image file OpenCV can read (returned as uint8 (h, w, 3) RGB, or (h, w, 4)
    RGBA when the file has alpha).
    """
    if text is None:
        return None
    s = str(text).strip()
    m = re.fullmatch(r"#([0-9a-fA-F]{6})", s)
    if m:
        v = int(m.group(1), 16)
        return ((v >> 16) / 255.0, ((v >> 8) & 255) / 255.0, (v & 255) / 255.0)
    number = r"(?:\d+(?:\.\d*)?|\.\d+)"
    if re.fullmatch(rf"{number}\s*,\s*{number}\s*,\s*{number}", s):
        vals = tuple(float(x) for x in s.split(","))
        if not all(0.0 <= v <= 1.0 for v in vals):
            raise RenderError(f"--background {text!r}: a colour r,g,b needs three numbers in [0, 1]")
        return vals
    return read_background(s)
