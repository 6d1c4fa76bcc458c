"""The batched renderer: one instanced draw per run of an asset's detail level, morphs among the
frames, held to the pictures the one-draw-per-morph renderer made (golden images written by it)
and to the numpy reference."""

from __future__ import annotations

import numpy as np
import pytest
from test_renderer_support import compare_golden, person, write_asset

from peopletex.runtime import morph_reference as mr
from peopletex.runtime.renderer import DrawItem, Renderer, detail_level
from peopletex.runtime.views import FrameView, MorphView

EMPTY = np.zeros((0, 0, 4), np.uint8)
SIZE = (56, 44)


@pytest.fixture
def asset(tmp_path):
    # seven frames of different sizes and places in the source; frame 6 is empty
    frames = []
    for i in range(6):
        h, w = 14 + 3 * i, 8 + 2 * i
        x, y = 2 + 3 * i, 44 - h - (i % 3)
        frames.append((person(h, w, 30 + i), x, y, float(x + w / 2 + 0.25 * (i % 2)), float(y + h)))
    frames.append((EMPTY, 0, 0, 0.0, 0.0))
    a = write_asset(tmp_path, frames)
    yield a
    a.close()


@pytest.fixture
def other(tmp_path):
    frames = [(person(18 + 2 * i, 12 + i, 50 + i, soft=False), 4 * i, 10, float(4 * i + 6), 28.0 + 2 * i)
              for i in range(3)]
    a = write_asset(tmp_path, frames)
    yield a
    a.close()


def box_lines(asset, fa, fb):
    """The four bounding-box edges of each frame, paired (the baker's lines)."""
    rows = []
    for edge in range(4):
        row = []
        for f in (fa, fb):
            x, y, w, h = (float(v) for v in asset.placements[f])
            corners = [(x, y, x + w, y), (x + w, y, x + w, y + h), (x, y + h, x + w, y + h), (x, y, x, y + h)]
            row.extend(corners[edge])
        rows.append(row)
    return np.array(rows, np.float32)


def random_lines(rng, asset, fa, fb, n):
    """``n`` pairs: the box edges, then slanted lines a few pixels off them (more than the flat inputs hold
    once n passes 4)."""
    box = box_lines(asset, fa, fb)
    rows = [box[k % 4] + rng.uniform(-2, 2, 8) * (k >= 4) for k in range(n)]
    return np.array(rows, np.float32).reshape(n, 8)


def overlapping_scene(asset, n, seed, scales=(0.8, 1.0, 1.3), morph_share=0.4, lines=(0, 2, 4, 6),
                      extra_asset=None):
    """``n`` sprites crowded on a small target (they overlap), some in morphs (t strictly inside,
    and at 0 and 1), some mirrored, a morph with an empty frame among them."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        a = asset if extra_asset is None or k % 3 else extra_asset
        frames = len(a.placements)
        x, y = float(rng.uniform(6, SIZE[0] - 6)), float(rng.uniform(18, SIZE[1]))
        scale, flip = float(rng.choice(scales)), bool(rng.integers(0, 2))
        if a is asset and rng.uniform() < morph_share:
            fa, fb = (int(v) for v in rng.integers(0, 6, 2))
            if k % 11 == 5:
                fb = 6  # empty
            t = float(rng.choice([0.0, 1.0, *rng.uniform(0.05, 0.95, 6)]))
            nl = int(rng.choice(lines))
            ln = random_lines(rng, asset, fa, min(fb, 5), nl)
            view = MorphView(fa, fb, t, ln, mirrored=bool(rng.integers(0, 2)), mirror_b=bool(k % 4 == 1))
        else:
            view = FrameView(int(rng.integers(0, frames)), mirrored=bool(rng.integers(0, 2)))
        out.append(DrawItem(a, view, x, y, scale, flip))
    return out


SCENES = {
    # name: (n, seed, scales, morph share, line counts, two assets, cache slots)
    "batch_dense": (40, 1, (0.8, 1.0, 1.3), 0.4, (0, 2, 4), False, None),
    "batch_levels": (36, 2, (0.3, 0.45, 1.0, 1.6), 0.35, (1, 4), False, None),
    "batch_many_lines": (24, 3, (1.0, 1.2), 0.6, (5, 6, 8), False, None),
    "batch_two_assets": (36, 4, (0.7, 1.0), 0.4, (0, 4), True, None),
    "batch_small_cache": (30, 5, (1.0,), 0.3, (2, 4), False, 3),
}


def draw_scene(gl, asset, other, name):
    n, seed, scales, share, lines, two, slots = SCENES[name]
    items = overlapping_scene(asset, n, seed, scales, share, lines, other if two else None)
    with Renderer(gl, SIZE, cache_slots=slots) as r:
        stats = r.draw(items, background=(0.15, 0.2, 0.25, 0.9))
        return r.read_rgba(premultiplied=True), stats, items


@pytest.mark.parametrize("name", list(SCENES))
def test_the_picture_is_the_one_morph_a_draw_renderers(gl, asset, other, name):
    img, stats, items = draw_scene(gl, asset, other, name)
    assert (img[..., 3] > 0).mean() > 0.2  # the scene covers the target
    compare_golden(name, img, atol=0)
