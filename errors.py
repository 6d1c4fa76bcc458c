"""Exception classes raised by peopletex.

Every error that bad input can cause is one of these, so callers can tell
"your file is wrong" from "the program is wrong". The command line turns any
:class:`PeopletexError` into one line on stderr and exit code 2.
"""

from __future__ import annotations


class PeopletexError(Exception):
    """Base class of every error peopletex raises on bad input."""


class AssetError(PeopletexError):
    """An asset file is missing, corrupt, truncated or of an unsupported version."""


class BakeError(PeopletexError):
    """Footage or bake options that cannot make a usable asset."""


class UnknownActionError(PeopletexError, KeyError):
    """An action name that the asset's alphabet does not hold."""

    def __str__(self) -> str:  # KeyError would quote the whole message
        return str(self.args[0]) if self.args else ""


class SpriteError(PeopletexError, ValueError):
    """A bad argument to a sprite, a malformed snapshot, or a full pending queue."""


class RenderError(PeopletexError, ValueError):
    """A bad argument to the renderer: a size, a colour, a background, a draw item."""


class ExportError(PeopletexError):
    """Export options or an output folder that cannot make an export."""


class ShaderError(PeopletexError):
    """A GLSL shader failed to compile or link; the message names file and line."""
