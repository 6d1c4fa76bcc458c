"""The plain numpy version of a morph step drawn with a baked flow (``asset.morph_flows``).

What a renderer draws for ``MorphView(a, b, t)`` when the asset holds a flow for
``(a, b, mirror_b)``: at weight ``t``, an output point ``X`` (relative to the feet, in the
morph's own frame, before the whole view's mirroring) samples frame a at ``X - t F_ab(X)`` and
frame b at ``X - (1 - t) F_ba(X)`` (b's x negated where ``mirror_b``: b is the mirror image of
its footage about its feet), and the two are blended ``(1 - t) A + t B`` premultiplied. ``F`` is
the grid read bilinearly at cell centres, clamped to the edge cells outside
(:class:`peopletex.asset_format.MorphFlows`). The renderer's shader and the web player are held
to this.
"""

from __future__ import annotations

import numpy as np

from reference_morph import sample_bilinear


def flow_at(box, grid, x, y) -> tuple[np.ndarray, np.ndarray]:
    """The displacement ``(dx, dy)`` of ``grid`` (GH, GW, 2) over ``box`` at points ``(x, y)``."""
    grid = np.asarray(grid, np.float64)
    gh, gw = grid.shape[:2]
    x0, y0, x1, y1 = (float(v) for v in box)
    u = np.clip((np.asarray(x, np.float64) - x0) / (x1 - x0) * gw - 0.5, 0.0, gw - 1.0)
    v = np.clip((np.asarray(y, np.float64) - y0) / (y1 - y0) * gh - 0.5, 0.0, gh - 1.0)
    i0 = np.minimum(np.floor(u).astype(int), gw - 2) if gw > 1 else np.zeros_like(u, int)
    j0 = np.minimum(np.floor(v).astype(int), gh - 2) if gh > 1 else np.zeros_like(v, int)
    fu, fv = (u - i0)[..., None], (v - j0)[..., None]
    top = grid[j0, i0] * (1 - fu) + grid[j0, i0 + 1] * fu
    bottom = grid[j0 + 1, i0] * (1 - fu) + grid[j0 + 1, i0 + 1] * fu
    d = top * (1 - fv) + bottom * fv
    return d[..., 0], d[..., 1]


def flow_morph_anchored(crop_a, origin_a, feet_a, crop_b, origin_b, feet_b, box, grids, t, gx, gy,
                        mirror_b: bool = False, texel: int = 1) -> np.ndarray:
    """A morph step drawn with its flow, sampled at feet-relative points ``(gx, gy)``.

    The arguments are those of ``morph_anchored`` (premultiplied float crops, their top-left
    corners and feet in source pixels, detail-level ``texel``) with the pair's ``box`` and
    ``grids`` (2, GH, GW, 2) in place of the lines. Returns premultiplied RGBA (..., 4).
    """
    t = float(t)
    gx, gy = np.asarray(gx, np.float64), np.asarray(gy, np.float64)
    dax, day = flow_at(box, grids[0], gx, gy)
    dbx, dby = flow_at(box, grids[1], gx, gy)
    ax, ay = gx - t * dax, gy - t * day
    bx, by = gx - (1.0 - t) * dbx, gy - (1.0 - t) * dby
    if mirror_b:
        bx = -bx
    a = sample_bilinear(crop_a, (ax + feet_a[0] - origin_a[0]) / texel, (ay + feet_a[1] - origin_a[1]) / texel)
    b = sample_bilinear(crop_b, (bx + feet_b[0] - origin_b[0]) / texel, (by + feet_b[1] - origin_b[1]) / texel)
    return (1.0 - t) * a + t * b
