"""Atlas pages: every frame's crop packed unrotated into RGBA pages, and their TexturePacker JSON.

Packing is by shelves: frames sorted by height (tallest first) fill rows left to right; a row
that is full starts the next below it, a page that is full the next page. Each frame keeps
``PADDING`` transparent pixels on every side, so bilinear filtering in an engine never bleeds
a neighbour in. Pages are RGBA with straight alpha, as the asset's crops are.

The JSON beside each page is TexturePacker's "JSON Hash" layout (what PixiJS and Phaser read):
``frames`` keyed by frame name, each with ``frame`` (its rectangle in the page), ``rotated``
false, ``trimmed`` true, ``spriteSourceSize`` (the crop's place in the source frame, exactly
the asset's placement, times the scale), ``sourceSize`` (the source frame) and ``anchor`` (the
feet, as a fraction of ``sourceSize``); ``meta`` and, in the first page's file, ``animations``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ExportError

PADDING = 2
"""Transparent pixels kept around each frame in a page."""

MAX_PAGE_DEFAULT = 4096


def scaled_size(w: int, h: int, scale: float) -> tuple[int, int]:
    """A crop's size in the atlas at ``scale`` (rounded, at least one pixel a side; 0 stays 0)."""
    if w == 0 or h == 0:
        return 0, 0
    return max(1, round(w * scale)), max(1, round(h * scale))


@dataclass
class Packing:
    """Where each frame went: ``regions[i]`` is ``(page, x, y, w, h)`` or None, and each page's size."""

    regions: list
    pages: list


def pack(sizes, max_page: int) -> Packing:
    """Shelf-pack frames of ``sizes`` ((w, h) each, 0 for empty) into pages of at most ``max_page``
    pixels a side. Each page is as small as its frames need.

    Raises
    ------
    ExportError
        A frame (with its padding) larger than a page.
    """
    regions: list = [None] * len(sizes)
    order = sorted((i for i, (w, h) in enumerate(sizes) if w > 0), key=lambda i: (-sizes[i][1], -sizes[i][0], i))
    pages: list[list[int]] = []  # per page: used width, used height
    # Shelves about as wide as a square page of all the frames would be (never narrower than the
    # widest frame, never wider than a page), so pages come out near square rather than one long row.
    area = sum((w + 2 * PADDING) * (h + 2 * PADDING) for w, h in sizes if w > 0)
    widest = max((w + 2 * PADDING for w, h in sizes if w > 0), default=0)
    width = min(max_page, max(widest, math.ceil(math.sqrt(area))))
    page = -1
    x = y = shelf_h = 0
    for i in order:
        w, h = sizes[i]
        fw, fh = w + 2 * PADDING, h + 2 * PADDING
        if fw > max_page or fh > max_page:
            raise ExportError(
                f"frame {i} is {w}x{h} pixels in the atlas, more than a {max_page}-pixel page holds with "
                f"its {PADDING}-pixel padding: give a larger --max-page or a smaller --scale")
        if page < 0:
            page, x, y, shelf_h = 0, 0, 0, 0
            pages.append([0, 0])
        if x + fw > width:  # next shelf
            x, y, shelf_h = 0, y + shelf_h, 0
        if y + fh > max_page:  # next page
            page += 1
            pages.append([0, 0])
            x = y = shelf_h = 0
        regions[i] = (page, x + PADDING, y + PADDING, w, h)
        x += fw
        shelf_h = max(shelf_h, fh)
        pages[page][0] = max(pages[page][0], x)
        pages[page][1] = max(pages[page][1], y + shelf_h)
    return Packing(regions, [tuple(p) for p in pages])


def crop_at_scale(crop: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """The crop resized to ``size`` (w, h): itself at scale 1, area-averaged in premultiplied
    colour otherwise (so transparent pixels' colour does not bleed in), straight alpha out."""
    h0, w0 = crop.shape[:2]
    if (w0, h0) == tuple(size):
        return crop
    import cv2

    from ..runtime.morph_params import premultiply, unpremultiply

    interp = cv2.INTER_AREA if size[0] < w0 else cv2.INTER_LINEAR
    small = cv2.resize(premultiply(crop), size, interpolation=interp)
    return unpremultiply(small.reshape(size[1], size[0], 4))


def page_images(asset, packing: Packing) -> list[np.ndarray]:
    """The pages' pixels, uint8 (h, w, 4) straight RGBA, each frame decoded from the asset."""
    imgs = [np.zeros((ph, pw, 4), np.uint8) for pw, ph in packing.pages]
    for i, r in enumerate(packing.regions):
        if r is None:
            continue
        page, x, y, w, h = r
        imgs[page][y:y + h, x:x + w] = crop_at_scale(np.asarray(asset.frame(i)), (w, h))
    return imgs


def write_page(path, img: np.ndarray, fmt: str) -> None:
    """Write one page as PNG or lossless WebP (straight RGBA)."""
    import cv2

    bgra = np.ascontiguousarray(img[..., [2, 1, 0, 3]])
    params = [cv2.IMWRITE_WEBP_QUALITY, 101] if fmt == "webp" else [cv2.IMWRITE_PNG_COMPRESSION, 6]
    ok, buf = cv2.imencode("." + fmt, bgra, params)
    if not ok:
        raise ExportError(f"could not encode an atlas page as {fmt}")
    with open(path, "wb") as f:
        f.write(buf.tobytes())


def texturepacker_json(asset, packing: Packing, page: int, names, image_names, json_names, scale: float,
                       animations: dict | None) -> dict:
    """TexturePacker's JSON Hash for one page (see the module docstring)."""
    sw, sh = (int(v) for v in asset.source_size)
    src_w, src_h = scaled_size(sw, sh, scale)
    placements = np.asarray(asset.placements)
    anchors = np.asarray(asset.anchors)
    frames = {}
    for i, r in enumerate(packing.regions):
        if r is None or r[0] != page:
            continue
        _, x, y, w, h = r
        px, py = int(placements[i, 0]), int(placements[i, 1])
        fx, fy = float(anchors[i, 2]), float(anchors[i, 3])
        frames[names[i]] = {
            "frame": {"x": x, "y": y, "w": w, "h": h},
            "rotated": False,
            "trimmed": True,
            "spriteSourceSize": {"x": round(px * scale), "y": round(py * scale), "w": w, "h": h},
            "sourceSize": {"w": src_w, "h": src_h},
            "anchor": {"x": fx / sw, "y": fy / sh},
        }
    pw, ph = packing.pages[page]
    doc = {
        "frames": frames,
        "meta": {
            "app": "peopletex",
            "version": "1.0",
            "image": image_names[page],
            "format": "RGBA8888",
            "size": {"w": pw, "h": ph},
            "scale": _scale_text(scale),
            "related_multi_packs": [j for k, j in enumerate(json_names) if k != page],
        },
    }
    if animations is not None:
        doc["animations"] = animations
    return doc


def _scale_text(scale: float) -> str:
    return "1" if scale == 1.0 else repr(float(scale))


def first_occurrence_frames(asset, names, action_names) -> dict:
    """Each action's frames, its first occurrence, for players that know nothing else (frames
    without pixels left out)."""
    placements = np.asarray(asset.placements)
    out = {}
    for name in action_names:
        occ = asset.action(name).occurrences
        if not occ:
            continue
        s, e = occ[0]
        out[name] = [names[i] for i in range(int(s), int(e)) if placements[i, 2] > 0]
    return out


def check_scale(scale, asset) -> float:
    """``--scale`` as a float in (0, 4] that leaves the largest crop at least one pixel a side."""
    try:
        s = float(scale)
    except (TypeError, ValueError):
        raise ExportError(f"--scale {scale!r} is not a number; give e.g. 0.5 or 1") from None
    if not (math.isfinite(s) and 0 < s <= 4):
        raise ExportError(f"--scale {scale!r} must be a number above 0 and at most 4")
    p = np.asarray(asset.placements)
    live = p[:, 2] > 0
    if live.any():
        big = int(p[live, 2:4].min(axis=1).max())
        if big * s < 0.5:
            raise ExportError(
                f"--scale {scale!r} makes no pixels: the largest crop's shorter side is {big} pixels, "
                f"{big * s:.3g} at that scale; give a scale of at least {0.5 / big:.3g}")
    return s
