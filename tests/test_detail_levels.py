"""Frames at detail levels (``Asset.frame(i, level)``), held to a plain numpy block mean, and the
texture cache that keeps them."""

from __future__ import annotations

import numpy as np
import pytest
from test_renderer_support import person, write_asset

from peopletex.asset_format import MAX_DETAIL_LEVEL
from peopletex.asset_format.image_codecs import level_size
from peopletex.errors import AssetError, RenderError
from peopletex.runtime.texture_cache import TextureCache


def block_mean(rgba: np.ndarray, level: int) -> np.ndarray:
    """The reference: each 2**level square block (the crop padded with transparent pixels) becomes one
    texel, alpha the block's mean and colour its alpha-weighted mean; float, straight alpha."""
    f = 1 << level
    h, w = rgba.shape[:2]
    rw, rh = -(-w // f), -(-h // f)
    pad = np.zeros((rh * f, rw * f, 4))
    pad[:h, :w] = rgba
    a = pad[..., 3:4]
    pre = np.concatenate([pad[..., :3] * a, a], axis=2)
    means = pre.reshape(rh, f, rw, f, 4).mean(axis=(1, 3))
    out = np.zeros_like(means)
    seen = means[..., 3] > 0
    out[seen, :3] = means[seen, :3] / means[seen, 3:4]
    out[..., 3] = means[..., 3]
    return out


def crops():
    """Crops of awkward sizes: odd, under one block, one pixel, hard-edged."""
    return [person(37, 23, 1), person(64, 40, 2), person(5, 3, 3), person(1, 1, 4), person(29, 30, 5, soft=False)]


@pytest.fixture(params=["png", "webp_lossless", "jpeg"])
def encoded(request, tmp_path):
    made = crops()
    asset = write_asset(tmp_path, [(c, 2 * i, 3, 2.0 * i + c.shape[1] / 2, 3.0 + c.shape[0]) for i, c in enumerate(made)],
                        encoding=request.param)
    yield request.param, made, asset
    asset.close()


@pytest.mark.parametrize("level", range(1, MAX_DETAIL_LEVEL + 1))
def test_a_level_is_the_block_mean_of_the_crop(encoded, level):
    encoding, made, asset = encoded
    for i, original in enumerate(made):
        h, w = original.shape[:2]
        got = np.asarray(asset.frame(i, level)).astype(np.float64)
        rw, rh = level_size(w, h, level)
        assert got.shape == (rh, rw, 4)
        if encoding == "jpeg":
            # Alpha is stored losslessly and reduced like the others; colour comes from the JPEG
            # decoder's scaled inverse DCT, a low-pass of the lossy colour rather than a box mean:
            # close to the reference wherever the block is mostly opaque. (These blobs' colours
            # swing fast, which JPEG itself keeps only to about 4 levels; on baked footage the
            # difference is about 1 level. A texel's shift would be off by tens.)
            full = np.asarray(asset.frame(i)).astype(np.float64)
            ref = block_mean(full, level)
            assert np.abs(got[..., 3] - ref[..., 3]).max() <= 1
            solid = ref[..., 3] >= 192
            if solid.any():
                err = np.abs(got[..., :3] - ref[..., :3])[solid]
                assert err.mean() <= 8 and err.max() <= 48, (i, err.mean(), err.max())
        else:
            ref = block_mean(original.astype(np.float64), level)
            assert np.abs(got[..., 3] - ref[..., 3]).max() <= 1
            seen = ref[..., 3] > 0
            assert np.abs(got[..., :3] - ref[..., :3])[seen].max() <= 1
            assert not got[~seen].any()  # a fully transparent texel is transparent black


def test_what_lies_under_transparent_pixels_never_bleeds_into_a_level(tmp_path):
    # a crop half opaque red, half transparent green: each level's colour stays red
    crop = np.zeros((8, 8, 4), np.uint8)
    crop[:, :4] = (255, 0, 0, 255)
    crop[:, 4:] = (0, 255, 0, 0)
    crop[:, 3, 3] = 128  # one column of half alpha at the edge
    with write_asset(tmp_path, [(crop, 0, 0, 4.0, 8.0)], encoding="png") as asset:
        for level in (1, 2, 3):
            img = np.asarray(asset.frame(0, level))
            seen = img[..., 3] > 0
            assert seen.any() and (img[seen, 1] == 0).all() and (img[seen, 0] == 255).all()


def test_each_level_is_cached_on_its_own(encoded):
    _, _, asset = encoded
    a0, a2 = asset.frame(1), asset.frame(1, 2)
    assert asset.frame(1, 2) is a2 and asset.frame(1) is a0 and a0.shape != a2.shape
    info = asset.cache_info()
    assert info["size"] == 2 and info["hits"] == 2 and info["bytes"] == a0.nbytes + a2.nbytes


@pytest.mark.parametrize("level", [-1, MAX_DETAIL_LEVEL + 1, 1.0, True, "1"])
def test_a_level_outside_0_to_max_is_refused(encoded, level):
    _, _, asset = encoded
    with pytest.raises(AssetError, match="detail level"):
        asset.frame(0, level)


def test_a_texture_cache_at_a_level_holds_the_reduced_frames(gl, encoded):
    _, made, asset = encoded
    full = TextureCache(gl, asset, slots=4)
    small = TextureCache(gl, asset, slots=4, level=2)
    try:
        sw, sh = full.slot_size
        assert small.slot_size == level_size(sw, sh, 2) and small.texel == 4
        assert small.nbytes < full.nbytes / 8
        layers = small.prepare([0, 1])
        assert small.stats.uploads == 2 and small.stats.upload_bytes == sum(
            np.asarray(asset.frame(i, 2)).nbytes for i in (0, 1))
        texels = np.frombuffer(small.texture.read(), np.uint8).reshape(small.capacity, small.slot_size[1],
                                                                      small.slot_size[0], 4)
        for f, layer in layers.items():
            h, w = np.asarray(asset.frame(f, 2)).shape[:2]
            np.testing.assert_array_equal(texels[layer, :h, :w], asset.frame(f, 2))
        with pytest.raises(RenderError, match="detail level"):
            TextureCache(gl, asset, level=MAX_DETAIL_LEVEL + 1)
    finally:
        full.release()
        small.release()
