"""Rename an asset's actions in place, without a second bake.

:func:`rename_actions` reads an asset with :func:`~.reader.load`, gives its actions the new
names and writes it again with :class:`~.writer.AssetWriter`, which validates the header and
renames the new file over the old one, so the file is either the old asset or the new one,
never half of each. The frame chunks are copied as they are stored (each checked against its
CRC-32 on the way), so the frames are the same bytes: a lossy encoding is not decoded and
encoded again. Every other header field is carried over unchanged.
"""

from __future__ import annotations

import os
import zlib
from pathlib import Path

import numpy as np

from ..errors import AssetError, UnknownActionError
from .reader import load
from .writer import AssetWriter

__all__ = ["rename_actions", "parse_renames"]

#: Header keys the writer makes itself (they are not given to ``AssetWriter.finish``).
_WRITER_KEYS = ("frame_count", "encoding", "quality", "data_size", "index", "writer")


def parse_renames(items) -> dict[str, str]:
    """``["motif_0=wave", "motif_1=kick"]`` -> ``{"motif_0": "wave", "motif_1": "kick"}``.

    Raises
    ------
    AssetError
        An item that is not ``OLD=NEW`` with both names given, or one old name given twice.
    """
    out: dict[str, str] = {}
    for item in items:
        old, sep, new = str(item).partition("=")
        old, new = old.strip(), new.strip()
        if not sep or not old or not new:
            raise AssetError(f"{item!r} is not OLD=NEW (an action's name, '=', its new name), e.g. motif_0=wave")
        if old in out:
            raise AssetError(f"action {old!r} is renamed twice ({old}={out[old]} and {item}); give each once")
        out[old] = new
    if not out:
        raise AssetError("no renames given; give OLD=NEW pairs, e.g. motif_0=wave motif_1=kick")
    return out


def _new_names(names: list[str], renames: dict[str, str]) -> list[str]:
    for old in renames:
        if old not in names:
            known = ", ".join(repr(a) for a in names) or "none (this asset has no actions)"
            raise UnknownActionError(f"unknown action {old!r}; this asset knows {known}")
    new = [renames.get(a, a) for a in names]
    seen: dict[str, str] = {}
    for before, after in zip(names, new):
        if after in seen:
            raise AssetError(f"two actions would be called {after!r} ({seen[after]!r} and {before!r}); "
                             "action names must stay unique")
        seen[after] = before
    return new


def rename_actions(path, renames: dict[str, str]) -> list[str]:
    """Rename the actions of the asset file ``path`` (``{old: new}``); return the new names in order.

    Raises
    ------
    UnknownActionError
        An old name the asset does not have (the file is left as it was).
    AssetError
        The file is not a loadable asset, a new name is empty or taken by another action, or
        the new file cannot be written (the old one is then left as it was).
    """
    path = Path(path)
    with load(path, cache_frames=0) as asset:
        names = list(asset.actions)
        new = _new_names(names, renames)
        header = {k: v for k, v in asset.header.items() if k not in _WRITER_KEYS}
        by_name = dict(zip(names, new))
        header["actions"] = [dict(a, name=by_name[a["name"]]) for a in header.get("actions", [])]
        index = np.asarray(asset.header["index"])
        data_size = int(asset.header["data_size"])
        sizes = asset.placements[:, 2:4].tolist()
        with open(path, "rb") as f:
            data_start = os.fstat(f.fileno()).st_size - data_size  # the frame data ends the file
            with AssetWriter(path, asset.encoding, quality=asset.quality) as w:
                for i, (off, length, crc) in enumerate(index.tolist()):
                    chunk = os.pread(f.fileno(), int(length), data_start + int(off)) if length else b""
                    if len(chunk) != length or zlib.crc32(chunk) != crc:
                        raise AssetError(f"{path}: frame {i}'s chunk fails its checksum (corrupt file); "
                                         "nothing was renamed")
                    w.add_encoded(chunk, (int(sizes[i][0]), int(sizes[i][1])))
                w.finish(header)
    return new
