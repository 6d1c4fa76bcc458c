"""The engine-neutral export: an asset as atlas pages, JSON, a Godot resource and a web player.

``peopletex export ASSET -o DIR`` (:func:`export_sprite`) writes into DIR:

* ``atlas-N.png`` (or ``.webp``) pages and beside each ``atlas-N.json``, TexturePacker's JSON
  Hash (:mod:`.atlas`), which PixiJS and Phaser load as they are;
* ``sprite.json`` (:mod:`.sprite_json`): the asset's frames, actions, transitions with their
  morph lines, root motion and segments, and the playback tables the runtime computes, so a
  player follows the Python sprite's rules exactly; ``sprite.schema.json`` validates it;
* ``sprite.tres`` (:mod:`.godot`): a Godot 4 SpriteFrames resource, one animation per action;
* ``index.html`` and ``peopletex.js`` (``web/``): a WebGL2 player of ``sprite.json`` in a
  page, with no network and no build step (serve DIR with ``python -m http.server``).

Everything is written into a temporary folder beside DIR, checked, and renamed into place,
so an interrupted or failed export leaves DIR as it was. Field by field: ``docs/export.md``.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from .atlas import (MAX_PAGE_DEFAULT, ExportError, check_scale, first_occurrence_frames, pack, page_images,
                    scaled_size, texturepacker_json, write_page)
from .sprite_json import END_WINDOW_SECONDS, FLOWS_FILE, MORPH_FRAMES, build_sprite_json, flows_bytes, frame_names

__all__ = ["ExportError", "ExportResult", "export_sprite", "FORMATS", "WEB_FILES"]

FORMATS = ("png", "webp")
WEB_FILES = ("index.html", "peopletex.js", "sprite.schema.json")
"""Files copied as they are from the package's ``web/`` folder into every export."""


@dataclass
class ExportResult:
    """What :func:`export_sprite` wrote."""

    path: Path
    pages: list = field(default_factory=list)      #: (width, height) of each atlas page
    frames: int = 0                                #: frames with pixels placed in the atlas
    actions: list = field(default_factory=list)    #: the exported action names
    files: list = field(default_factory=list)      #: file names written into the folder

    def summary(self) -> str:
        sizes = ", ".join(f"{w}x{h}" for w, h in self.pages) or "none"
        return (f"wrote {self.path}: {self.frames} frames on {len(self.pages)} atlas page(s) ({sizes}), "
                f"{len(self.actions)} actions; to play it in a browser: "
                f"cd {self.path} && python -m http.server --bind 127.0.0.1, then open http://127.0.0.1:8000/")


def _check_max_page(max_page) -> int:
    if isinstance(max_page, bool) or not isinstance(max_page, int) or not 16 <= max_page <= 16384:
        raise ExportError(f"--max-page {max_page!r} must be a whole number of pixels from 16 to 16384")
    return max_page


def _check_actions(asset, actions) -> list[str]:
    known = list(asset.actions)
    if actions is None:
        return known
    chosen = []
    for name in actions:
        if name not in known:
            listed = ", ".join(repr(a) for a in known) or "none (this asset has no actions)"
            raise ExportError(f"--actions: unknown action {name!r}; this asset knows {listed}")
        if name not in chosen:
            chosen.append(name)
    return [a for a in known if a in chosen]  # the asset's order


def _check_output(out: Path) -> Path:
    """The folder to write, refused when it cannot be one (see :func:`export_sprite`)."""
    if out.exists() and not out.is_dir():
        raise ExportError(f"-o {out}: is a file, not a folder; give a folder to write the export into")
    parent = Path(os.path.abspath(out)).parent
    if not parent.is_dir():
        raise ExportError(f"-o {out}: the folder it would go in, {parent}, does not exist (or is not a folder)")
    if out.is_dir() and any(out.iterdir()) and not (out / "sprite.json").is_file():
        raise ExportError(f"-o {out}: is a folder that holds other files and no earlier export (no sprite.json); "
                          "give a new or empty folder, or an earlier export's folder to replace it")
    return parent


def export_sprite(asset, output, *, scale: float = 1.0, actions=None, max_page: int = MAX_PAGE_DEFAULT,
                  fmt: str = "png") -> ExportResult:
    """Export ``asset`` into the folder ``output`` (see the module docstring).

    Parameters
    ----------
    asset
        A loaded asset (:func:`peopletex.load`).
    output
        The folder to write. A new or empty folder, or an earlier export (replaced whole).
    scale
        Atlas pixels per source pixel, above 0 and at most 4 (1: the crops as they are).
    actions
        Names of the actions to export (None: all). Every frame is exported whatever the
        subset: playback goes through the whole playable footage.
    max_page
        Most pixels a side of an atlas page.
    fmt
        ``png`` or ``webp`` (lossless) pages.

    Raises
    ------
    ExportError
        A bad option, an unknown action, or an output that cannot be written (the folder is
        then left as it was).
    """
    from ..runtime.graph import playback_graph
    from ..runtime.sprite_settings import end_window_frames

    if fmt not in FORMATS:
        raise ExportError(f"--format {fmt!r}: choose one of {', '.join(FORMATS)}")
    max_page = _check_max_page(max_page)
    s = check_scale(scale, asset)
    names_chosen = _check_actions(asset, actions)
    out = Path(output)
    parent = _check_output(out)
    target = Path(os.path.abspath(out))  # "." and ".." named as the folders they are

    n = int(asset.frame_count)
    names = frame_names(n)
    sizes = [scaled_size(int(w), int(h), s) for w, h in asset.placements[:, 2:4].tolist()]
    packing = pack(sizes, max_page)
    graph = playback_graph(asset, MORPH_FRAMES, end_window_frames(END_WINDOW_SECONDS, float(asset.fps)))
    pages = len(packing.pages)
    image_names = [f"atlas-{k}.{fmt}" for k in range(pages)]
    json_names = [f"atlas-{k}.json" for k in range(pages)]
    regions = [None if r is None else list(r) for r in packing.regions]
    atlases = [{"image": image_names[k], "json": json_names[k], "size": {"w": w, "h": h}}
               for k, (w, h) in enumerate(packing.pages)]
    doc = build_sprite_json(asset, graph, names_chosen, regions, atlases, s)
    from .schema_check import validate

    validate(doc)  # a document its own schema refuses is a bug here: never write one

    try:
        tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.tmp-", dir=target.parent))
    except OSError as exc:
        raise ExportError(f"-o {out}: cannot write into {parent}: {exc.strerror or exc}") from None
    written: list[str] = []
    try:
        _write_files(tmp, written, asset, packing, doc, names, names_chosen, image_names, json_names, s, fmt)
        os.chmod(tmp, 0o777 & ~_umask())
        _swap_into_place(tmp, target)
    except OSError as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        raise ExportError(f"-o {out}: cannot write the export: {exc.strerror or exc}") from None
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return ExportResult(out, list(packing.pages), sum(r is not None for r in regions), names_chosen, written)


def _write_files(tmp: Path, written: list, asset, packing, doc, names, names_chosen, image_names, json_names,
                 s: float, fmt: str) -> None:
    """Write the export's files into the folder ``tmp``, appending each file's name to ``written``
    as it is written: the atlas pages and their JSON, ``sprite.json`` (``doc``), the flows where the
    morph has them, ``sprite.tres`` and the web player."""
    anims = first_occurrence_frames(asset, names, names_chosen)
    for k, img in enumerate(page_images(asset, packing)):
        write_page(tmp / image_names[k], img, fmt)
        tp = texturepacker_json(asset, packing, k, names, image_names, json_names, s, anims if k == 0 else None)
        _write_json(tmp / json_names[k], tp, indent=1)
        written += [image_names[k], json_names[k]]
    _write_json(tmp / "sprite.json", doc, indent=None)
    written.append("sprite.json")
    if doc["morph"]["correspondence"] is not None:
        (tmp / FLOWS_FILE).write_bytes(flows_bytes(asset))
        written.append(FLOWS_FILE)
    from .godot import sprite_frames_tres

    (tmp / "sprite.tres").write_text(sprite_frames_tres(asset, doc, names), "utf-8")
    written.append("sprite.tres")
    web = resources.files("peopletex.export").joinpath("web")
    for name in WEB_FILES:
        (tmp / name).write_bytes(web.joinpath(name).read_bytes())
        written.append(name)


def _write_json(path: Path, doc, indent) -> None:
    text = json.dumps(doc, indent=indent, separators=(",", ":") if indent is None else (",", ": "),
                      allow_nan=False, ensure_ascii=False)
    path.write_text(text + "\n", "utf-8")


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _swap_into_place(tmp: Path, out: Path) -> None:
    """Rename the finished folder ``tmp`` to ``out``; an earlier export (or empty folder) there is
    moved aside first and removed once the new one is in place."""
    if not out.exists():
        os.rename(tmp, out)
        return
    old = out.with_name(f".{out.name}.old-{os.getpid()}")
    os.rename(out, old)
    try:
        os.rename(tmp, out)
    except BaseException:
        os.rename(old, out)
        raise
    shutil.rmtree(old, ignore_errors=True)
