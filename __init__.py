"""peopletex: controllable photoreal sprites from live-action footage.

The offline half (:mod:`peopletex.bake`) turns footage of a person into one
asset file; the online half (:mod:`peopletex.runtime`) streams that file and
plays it as a sprite that game code drives with action commands. The asset
format (:mod:`peopletex.asset_format`) is the one package both halves share.

The method is Celly and Zordan, "Animated People Textures".
"""

from __future__ import annotations

from .errors import (
    AssetError,
    BakeError,
    ExportError,
    PeopletexError,
    RenderError,
    ShaderError,
    SpriteError,
    UnknownActionError,
)

__version__ = "0.1.0"

__all__ = [
    "Asset",
    "AssetError",
    "BakeError",
    "ExportError",
    "PeopletexError",
    "RenderError",
    "ShaderError",
    "SpriteError",
    "Event",
    "UnknownActionError",
    "load",
    "bake",
    "Sprite",
    "SpriteSettings",
    "Renderer",
    "__version__",
]

# Heavy parts are imported on first use, so `import peopletex` stays cheap and
# the runtime never pulls in the baker (or the baker the renderer).
_LAZY = {
    "Asset": ("peopletex.asset_format", "Asset"),
    "load": ("peopletex.asset_format", "load"),
    "bake": ("peopletex.bake", None),  # the package itself is callable: bake(footage, out)
    "Sprite": ("peopletex.runtime.sprite", "Sprite"),
    "SpriteSettings": ("peopletex.runtime.sprite_settings", "SpriteSettings"),
    "Renderer": ("peopletex.runtime.renderer", "Renderer"),
    "Event": ("peopletex.runtime.events", "Event"),
}


def __getattr__(name: str):
    try:
        module_name, attr = _LAZY[name]
    except KeyError:
        raise AttributeError(f"module 'peopletex' has no attribute {name!r}") from None
    import importlib

    module = importlib.import_module(module_name)
    value = module if attr is None else getattr(module, attr)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY))
