"""The learned matte's work made ahead on a helper thread gives the mattes made frame by frame, exactly.

The matte stage makes what needs the frame alone (the guided filter's windows, the pockets' colours,
the grey of the still test) on a helper thread while its own thread runs the model, and in a stream
makes the model's look at the next frame ahead on the crop that frame will have if it holds. None of
it may change a single value: each piece is held here to the plain computation it replaces.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from peopletex.bake import pockets
from peopletex.bake.guided_filter import GuideWindows, guided_filter
from peopletex.bake.person_matte import Model, PersonFinder, PersonMatter, guide_windows, guided_refine, smooth_boxes
from peopletex.sample_footage import generate


@pytest.mark.parametrize("h,w,r,scale", [(40, 33, 3, 1), (120, 90, 8, 4), (97, 131, 6, 2)])
def test_the_guided_filter_with_windows_made_beforehand_is_the_same(h, w, r, scale):
    rng = np.random.default_rng(h * w + r)
    guide = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
    eps = 0.005 * 255 * 255
    windows = GuideWindows(guide, r, eps, scale)
    for k in range(2):  # the same windows serve any source
        src = rng.random((h, w), dtype=np.float32)
        assert np.array_equal(guided_filter(guide, src, r, eps, scale, windows), guided_filter(guide, src, r, eps, scale))
    with pytest.raises(ValueError, match="another guide"):
        guided_filter(guide, src, r + 1, eps, scale, windows)
    with pytest.raises(ValueError, match="another guide"):
        guided_filter(guide[1:], src[1:], r, eps, scale, windows)


def test_guided_refine_with_windows_made_beforehand_is_the_same():
    rng = np.random.default_rng(3)
    guide = rng.integers(0, 256, (150, 120, 3), dtype=np.uint8)
    prob = cv2.GaussianBlur((rng.random((150, 120)) > 0.5).astype(np.float32), (0, 0), 3.0)
    for radius in (2, 7, 12):  # 2: OpenCV's exact filter, which makes its own windows
        windows = guide_windows(guide, radius)
        assert (windows is None) == (radius < 4)
        assert np.array_equal(guided_refine(guide, prob, radius, windows=windows), guided_refine(guide, prob, radius))


def _legs(h=160, w=120):
    """Two legs on a floor with the floor between them filled in by the probability (a pocket)."""
    img = np.full((h, w, 3), (90, 140, 170), np.uint8)  # floor
    img[10:150, 30:50] = (40, 30, 160)
    img[10:150, 70:90] = (40, 30, 160)
    img[10:60, 30:90] = (40, 30, 160)  # hips
    prob = np.zeros((h, w), np.float32)
    prob[8:152, 28:92] = 1.0
    return img, prob


def test_the_pockets_cut_with_colours_made_beforehand_is_the_same():
    img, prob = _legs()
    plain = pockets.cut_pockets(img, prob)
    assert plain is not prob and plain[100, 60] < 0.5  # a pocket was cut: the test sees the cut
    lab = pockets.grid_colours(img)
    assert np.array_equal(pockets.cut_pockets(img, prob, lab), plain)
    with pytest.raises(ValueError, match="grid"):
        pockets.cut_pockets(img, prob, lab[1:])


def _walk(n=40):
    """A figure walking across a textured plate: the crop moves on some frames and holds on others."""
    return generate(n_frames=n, size=(320, 240), seed=8, background="textured",
                    script=[("walk_right", n, 1.0, 0.25)])


def test_a_stream_with_looks_made_ahead_gives_the_mattes_made_frame_by_frame():
    fp = _walk()
    frames = [fp[i] for i in range(len(fp))]
    found = list(smooth_boxes(PersonFinder(Model())(f) for f in frames))
    ahead = PersonMatter(Model(), ahead_model=Model())
    plain = PersonMatter(Model(), ahead=False)
    streamed = list(ahead.stream(iter(found)))
    one_by_one = [plain(f) for f in found]
    assert len(streamed) == len(one_by_one) == len(frames)
    crops = []
    for a, b in zip(streamed, one_by_one):
        assert a.origin == b.origin and a.prob is not None
        assert np.array_equal(a.prob, b.prob)
        crops.append(a.origin + a.prob.shape)
    # both ways through were taken: looks made ahead kept, and looks made again where the crop moved
    moved = sum(1 for p, q in zip(crops, crops[1:]) if p != q)
    assert moved >= 1 and 0 < ahead.looked_ahead < len(frames) - 1
    assert ahead._helper is None  # the stream's end stops the helper thread


def test_a_stream_stopped_early_stops_its_helper_and_a_frame_without_a_person_drops_the_look_ahead():
    fp = _walk(12)
    found = list(smooth_boxes(PersonFinder(Model())(fp[i]) for i in range(len(fp))))
    matter = PersonMatter(Model(), ahead_model=Model())
    stream = matter.stream(iter(found))
    next(stream), next(stream)
    assert matter._helper is not None and matter._next is not None
    stream.close()
    assert matter._helper is None and matter._next is None
    # a look made ahead is not kept for another frame: a frame without a person comes in between
    from peopletex.bake.person_matte import Found

    plain = PersonMatter(Model(), ahead=False)
    empty = Found(fp[3], None)
    seq = [found[0], found[1], empty, found[2], found[3]]
    got = list(PersonMatter(Model(), ahead_model=Model()).stream(iter(seq)))
    want = [plain(f) for f in seq]
    assert got[2].prob is None and want[2].prob is None
    for a, b in zip(got, want):
        if b.prob is not None:
            assert np.array_equal(a.prob, b.prob)
