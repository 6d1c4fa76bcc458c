"""An asset's baked morph flows (``asset.morph_flows``) on the GPU, for the renderer's flow morphs.

Every grid of the asset (two a pair: a -> b, b -> a) is one tile of one ``RG32F`` texture, tiles
side by side in rows of :data:`TILES_PER_ROW`: grid ``2 i + d`` of pair row ``i`` has its cell
``(r, c)`` at texel ``(tile_x + c, tile_y + r)``. ``shaders/batch.frag`` reads a grid by hand
(``texelFetch``, bilinear between cell centres, clamped to the edge cells), exactly as
``tests/reference_flow_morph.py: flow_at`` does, so nothing depends on the driver's filter.
"""

from __future__ import annotations

import numpy as np

from ..errors import AssetError

#: Grids side by side in one row of the flow texture.
TILES_PER_ROW = 64


class FlowTextures:
    """One asset's flows: the texture, each pair's box, tiles and largest displacement each way."""

    def __init__(self, ctx, flows):
        grids = np.asarray(flows.grids, dtype=np.float32)
        m = len(flows)
        gh, gw = flows.grid_shape
        if grids.shape != (m, 2, gh, gw, 2) or gh < 2 or gw < 2:
            raise AssetError(f"morph flows must be (pairs, 2, GH, GW, 2) grids of at least 2x2 cells, got {grids.shape}")
        if not np.isfinite(grids).all():
            raise AssetError("a morph flow has a displacement that is not finite")
        self.grid_shape = (gh, gw)
        self.flows = flows
        self.boxes = np.asarray(flows.boxes, dtype=np.float64).reshape(m, 4)
        #: (M, 2): the largest displacement of each pair's grid a -> b and b -> a (the bilinear read is a
        #: mean of cells with positive weights, so it never moves a point further than a cell does).
        self.reach = np.hypot(grids[..., 0], grids[..., 1]).max(axis=(2, 3)) if m else np.zeros((0, 2))
        n = 2 * m
        cols = max(1, min(n, TILES_PER_ROW))
        rows = max(1, -(-n // cols))
        max_side = int(ctx.info.get("GL_MAX_TEXTURE_SIZE", 2048))
        if cols * gw > max_side or rows * gh > max_side:
            raise AssetError(
                f"the asset's {m} morph flows of {gw}x{gh} cells take a {cols * gw}x{rows * gh} texture; this GPU's "
                f"textures stop at {max_side}x{max_side}: bake with fewer flows or smaller grids"
            )
        atlas = np.zeros((rows, gh, cols, gw, 2), np.float32)
        flat = grids.reshape(n, gh, gw, 2)
        k = np.arange(n)
        atlas[k // cols, :, k % cols] = flat
        self.texture = ctx.texture((cols * gw, rows * gh), 2, atlas.reshape(rows * gh, cols * gw, 2).tobytes(),
                                   dtype="f4")
        import moderngl

        self.texture.filter = (moderngl.NEAREST, moderngl.NEAREST)
        #: (2 M, 2): each grid's tile's first texel (x, y)
        self.tiles = np.stack([(k % cols) * gw, (k // cols) * gh], axis=1).astype(np.float64)

    def rows_of(self, frames_a, frames_b, mirror_b) -> np.ndarray:
        """The flow row of each morph ``(a, b, mirror_b)``, -1 where the asset has none."""
        find = self.flows.find
        return np.fromiter((find(a, b, m) for a, b, m in zip(frames_a.tolist(), frames_b.tolist(),
                                                              mirror_b.tolist())), dtype=np.int64, count=len(frames_a))

    def use(self, location: int) -> None:
        self.texture.use(location)

    def release(self) -> None:
        if self.texture is not None:
            self.texture.release()
            self.texture = None


def flow_support(rows, t, box_a, box_b, texel, reach) -> np.ndarray:
    """Each flow morph's quad: where its warped frames can land. A point X shows frame a where
    ``X - t F_ab(X)`` is within a texel of a's crop, so within its crop grown by ``t`` times the
    grid's largest displacement (and b likewise with ``1 - t``), plus a texel and a pixel, out to
    whole pixels; the union of the two. ``box_a``, ``box_b``: (K, 4) crops relative to the feet
    (b mirrored in a mirrored join; NaN without a crop); ``reach``: :attr:`FlowTextures.reach`."""
    ra = (1.0 + texel + t * reach[rows, 0])[:, None]
    rb = (1.0 + texel + (1.0 - t) * reach[rows, 1])[:, None]
    ga = np.concatenate([np.floor(box_a[:, :2] - ra), np.ceil(box_a[:, 2:] + ra)], axis=1)
    gb = np.concatenate([np.floor(box_b[:, :2] - rb), np.ceil(box_b[:, 2:] + rb)], axis=1)
    return np.concatenate([np.fmin(ga[:, :2], gb[:, :2]), np.fmax(ga[:, 2:], gb[:, 2:])], axis=1)
