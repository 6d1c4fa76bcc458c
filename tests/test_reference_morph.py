"""The numpy Beier-Neely reference against slow scalar versions and hand-worked cases."""

from __future__ import annotations

import math

import numpy as np
import pytest
import reference_morph as mr


def scalar_warp(x, y, dst, src, a, b, p):
    """Beier and Neely's multiple-line algorithm, one point at a time, as the paper writes it."""
    dsum_x = dsum_y = wsum = 0.0
    for (px, py, qx, qy), (spx, spy, sqx, sqy) in zip(dst, src):
        ex, ey = qx - px, qy - py
        fx, fy = sqx - spx, sqy - spy
        le, lf = math.hypot(ex, ey), math.hypot(fx, fy)
        if le < mr.MIN_LINE_LENGTH or lf < mr.MIN_LINE_LENGTH:
            continue
        u = ((x - px) * ex + (y - py) * ey) / (le * le)
        v = ((x - px) * -ey + (y - py) * ex) / le
        xs = spx + u * fx + v * -fy / lf
        ys = spy + u * fy + v * fx / lf
        if u < 0:
            dist = math.hypot(x - px, y - py)
        elif u > 1:
            dist = math.hypot(x - qx, y - qy)
        else:
            dist = abs(v)
        w = (le**p / (a + dist)) ** b
        dsum_x += w * (xs - x)
        dsum_y += w * (ys - y)
        wsum += w
    if wsum == 0:
        return x, y
    return x + dsum_x / wsum, y + dsum_y / wsum


def scalar_bilinear(img, x, y):
    h, w = img.shape[:2]
    fx, fy = x - 0.5, y - 0.5
    x0, y0 = math.floor(fx), math.floor(fy)
    ax, ay = fx - x0, fy - y0
    out = np.zeros(4)
    for dx, dy, wt in ((0, 0, (1 - ax) * (1 - ay)), (1, 0, ax * (1 - ay)), (0, 1, (1 - ax) * ay), (1, 1, ax * ay)):
        i, j = x0 + dx, y0 + dy
        if 0 <= i < w and 0 <= j < h:
            out += wt * img[j, i]
    return out


def smooth_image(h, w, seed):
    rng = np.random.default_rng(seed)
    return rng.uniform(0, 1, (h, w, 4))


def test_warp_matches_scalar_algorithm():
    rng = np.random.default_rng(0)
    dst = rng.uniform(0, 30, (4, 4))
    src = dst + rng.uniform(-5, 5, (4, 4))
    pts = rng.uniform(-10, 40, (50, 2))
    for a, b, p in ((1.0, 2.0, 0.5), (0.1, 0.5, 0.0), (5.0, 1.25, 1.0)):
        xs, ys = mr.warp_points(pts[:, 0], pts[:, 1], dst, src, mr.MorphParams(a, b, p))
        for k, (x, y) in enumerate(pts):
            ex, ey = scalar_warp(x, y, dst, src, a, b, p)
            assert xs[k] == pytest.approx(ex, abs=1e-9)
            assert ys[k] == pytest.approx(ey, abs=1e-9)


def test_warp_identity_when_lines_agree():
    lines = np.array([[2.0, 3.0, 20.0, 5.0], [4.0, 4.0, 4.0, 30.0]])
    x, y = np.meshgrid(np.linspace(-5, 40, 9), np.linspace(-5, 40, 7))
    xs, ys = mr.warp_points(x, y, lines, lines)
    np.testing.assert_allclose(xs, x, atol=1e-9)
    np.testing.assert_allclose(ys, y, atol=1e-9)


def test_one_line_translates_and_rotates_the_plane():
    dst = np.array([[0.0, 0.0, 10.0, 0.0]])
    # shift: every point comes from 3 right, 2 down
    xs, ys = mr.warp_points(np.array([1.0, -7.0]), np.array([5.0, 2.0]), dst, dst + [3, 2, 3, 2])
    np.testing.assert_allclose(xs, [4.0, -4.0])
    np.testing.assert_allclose(ys, [7.0, 4.0])
    # a quarter turn about the origin, twice as long: u scales along, v keeps its length
    src = np.array([[0.0, 0.0, 0.0, 20.0]])
    xs, ys = mr.warp_points(np.array([5.0]), np.array([1.0]), dst, src)
    # u = 0.5 -> (0, 10); v = 1 along perp(dst) = (0, 1) ... perp(src) = (-1, 0) -> x -1
    np.testing.assert_allclose([xs[0], ys[0]], [-1.0, 10.0])


def test_degenerate_lines_are_left_out():
    good = np.array([[0.0, 0.0, 10.0, 0.0]])
    bad = np.array([[5.0, 5.0, 5.0, 5.0]])
    x, y = np.array([1.0, 3.0]), np.array([2.0, 9.0])
    ref = mr.warp_points(x, y, good, good + 1)
    got = mr.warp_points(x, y, np.r_[good, bad], np.r_[good + 1, bad + [0, 0, 3, 0]])
    np.testing.assert_allclose(got, ref)
    # all lines degenerate: identity
    np.testing.assert_allclose(mr.warp_points(x, y, bad, bad), (x, y))


def test_nearer_line_pulls_harder():
    # two lines moving in opposite directions; a point near line 0 follows it
    dst = np.array([[0.0, 0.0, 10.0, 0.0], [0.0, 20.0, 10.0, 20.0]])
    src = dst + [[0, -4, 0, -4], [0, 4, 0, 4]]
    xs, ys = mr.warp_points(np.array([5.0]), np.array([1.0]), dst, src)
    assert ys[0] < 1.0 - 3.0


def test_bilinear_matches_scalar_and_is_transparent_outside():
    img = smooth_image(5, 7, 1)
    rng = np.random.default_rng(2)
    x = rng.uniform(-2, 9, 200)
    y = rng.uniform(-2, 7, 200)
    got = mr.sample_bilinear(img, x, y)
    for k in range(len(x)):
        np.testing.assert_allclose(got[k], scalar_bilinear(img, x[k], y[k]), atol=1e-12)
    # pixel centres give the pixels exactly
    yy, xx = np.mgrid[0:5, 0:7] + 0.5
    np.testing.assert_array_equal(mr.sample_bilinear(img, xx, yy), img)
    # half a pixel beyond the left border: half of the edge pixel, not the edge pixel (no clamping)
    np.testing.assert_allclose(mr.sample_bilinear(img, np.array([0.0]), np.array([2.5]))[0], 0.5 * img[2, 0])
    # a pixel or more outside: nothing
    far = mr.sample_bilinear(img, np.array([-0.5, 7.5, 3.0, 3.0, -50.0]), np.array([2.5, 2.5, -0.5, 5.5, 1e9]))
    np.testing.assert_array_equal(far, 0.0)
    # an empty image samples as transparent
    assert not mr.sample_bilinear(np.zeros((0, 0, 4)), np.array([0.5]), np.array([0.5])).any()


def test_zero_lines_is_a_cross_dissolve():
    a, b = smooth_image(6, 8, 3), smooth_image(6, 8, 4)
    for t in (0.0, 0.25, 1.0):
        np.testing.assert_allclose(mr.morph(a, b, [], [], t), (1 - t) * a + t * b, atol=1e-12)


def test_end_weights_give_the_end_images():
    a, b = smooth_image(12, 10, 5), smooth_image(12, 10, 6)
    la = np.array([[1.0, 1.0, 1.0, 11.0], [1.0, 11.0, 9.0, 11.0]])
    lb = la + [[1, 0, 1, -1], [0, -1, 2, -1]]
    np.testing.assert_allclose(mr.morph(a, b, la, lb, 0.0), a, atol=1e-9)
    np.testing.assert_allclose(mr.morph(a, b, la, lb, 1.0), b, atol=1e-9)
    mid = mr.morph(a, b, la, lb, 0.5)
    assert np.abs(mid - 0.5 * (a + b)).max() > 0.01  # the lines do move things


def test_morph_of_a_shifted_copy_lands_halfway():
    # frame b is frame a moved 4 px right; at t = 0.5 both warp to the 2 px position
    a = np.zeros((10, 20, 4))
    a[3:7, 4:8] = 1.0
    b = np.roll(a, 4, axis=1)
    la = np.array([[4.0, 2.0, 4.0, 8.0]])
    lb = la + [4, 0, 4, 0]
    mid = mr.morph(a, b, la, lb, 0.5)
    np.testing.assert_allclose(mid, np.roll(a, 2, axis=1), atol=1e-9)


def test_interpolated_lines_are_an_end_point_blend():
    la = np.array([[0.0, 0.0, 10.0, 0.0]])
    lb = np.array([[4.0, 2.0, 4.0, 12.0]])
    np.testing.assert_allclose(mr.interpolate_lines(la, lb, 0.25), [[1.0, 0.5, 8.5, 3.0]])


def test_anchored_morph_is_the_plain_morph_in_one_frame():
    a, b = smooth_image(9, 11, 7), smooth_image(9, 11, 8)
    la = np.array([[1.0, 8.0, 10.0, 8.0], [1.0, 1.0, 1.0, 8.0]])
    lb = la + [[0, 1, 0, 1], [1, 0, 1, 0]]
    yy, xx = np.mgrid[0:9, 0:11] + 0.5
    got = mr.morph_anchored(a, (0, 0), (0, 0), b, (0, 0), (0, 0), np.c_[la, lb], 0.4, xx, yy)
    np.testing.assert_allclose(got, mr.morph(a, b, la, lb, 0.4), atol=1e-12)


def test_anchored_morph_is_relative_to_each_frames_feet():
    a, b = smooth_image(9, 11, 9), smooth_image(10, 8, 10)
    lines = np.array([[3.0, 12.0, 12.0, 12.0, 20.0, 31.0, 27.0, 31.0]])
    gx, gy = mr.sprite_grid((24, 24), (12, 20))
    base = mr.morph_anchored(a, (2, 3), (7.0, 12.0), b, (19, 21), (24.0, 31.0), lines, 0.6, gx, gy)
    # move frame b (crop, feet and its lines) elsewhere in its source: nothing changes
    moved = lines + [0, 0, 0, 0, -9, 5, -9, 5]
    again = mr.morph_anchored(a, (2, 3), (7.0, 12.0), b, (10, 26), (15.0, 36.0), moved, 0.6, gx, gy)
    np.testing.assert_allclose(again, base, atol=1e-12)
    assert base[..., 3].max() > 0.5


def test_sprite_grid_places_flips_and_scales():
    gx, gy = mr.sprite_grid((4, 2), (2.0, 1.0), scale=2.0, flip=True)
    np.testing.assert_allclose(gx[0], [0.75, 0.25, -0.25, -0.75])
    np.testing.assert_allclose(gy[:, 0], [-0.25, 0.25])


def test_premultiply_rounds_and_round_trips():
    px = np.array([[[255, 128, 0, 255], [255, 128, 1, 128], [200, 100, 50, 0]]], np.uint8)
    pm = mr.premultiply(px)
    np.testing.assert_array_equal(pm, [[[255, 128, 0, 255], [128, 64, 1, 128], [0, 0, 0, 0]]])
    back = mr.unpremultiply(pm)
    np.testing.assert_array_equal(back[0, 0], px[0, 0])
    np.testing.assert_array_equal(back[0, 2], [0, 0, 0, 0])
    assert np.abs(back[0, 1].astype(int) - px[0, 1]).max() <= 1


def test_bad_arguments_are_rejected():
    a = np.zeros((4, 4, 4))
    with pytest.raises(ValueError, match=r"t must be in \[0, 1\]"):
        mr.morph(a, a, [], [], 1.5)
    with pytest.raises(ValueError, match="a must be"):
        mr.MorphParams(a=0.0)
    with pytest.raises(ValueError, match="b must be"):
        mr.MorphParams(b=-1.0)
    with pytest.raises(ValueError, match="shape"):
        mr.relative_lines(np.zeros((2, 4)), (0, 0), (0, 0))
    with pytest.raises(ValueError, match="pair up"):
        mr.interpolate_lines(np.zeros((1, 4)), np.zeros((2, 4)), 0.5)
    with pytest.raises(ValueError, match="uint8 RGBA"):
        mr.premultiply(np.zeros((2, 2, 3), np.uint8))
