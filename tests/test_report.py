"""The bake's picture report: every picture written and linked, the matrix against a brute-force reference."""

from __future__ import annotations

import dataclasses
import re
import sys
import warnings

import cv2
import numpy as np
import pytest

import peopletex
from peopletex.bake import report
from peopletex.bake.motifs import FoundMotif
from peopletex.bake.pipeline import bake
from peopletex.bake.report import folder, sheets
from peopletex.sample_footage import generate, write_video

pytest.importorskip("matplotlib")

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def baked(tmp_path_factory):
    """A tiny bake with its report: 300 frames at 10 fps hold three repetitions of each action."""
    tmp = tmp_path_factory.mktemp("report")
    video = write_video(generate(n_frames=300, size=(160, 120), fps=10.0), tmp / "clip.mp4")
    rep = tmp / "nested" / "rep"  # a folder that does not exist yet
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = bake(video, tmp / "a.ptex", report=str(rep), motifs=3, motif_length=10, join_flow=False)
    return tmp, video, rep, result


def _png(path):
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC, f"{path.name} is not a PNG"
    img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    assert img is not None, f"{path.name} does not decode"
    return img


def test_every_picture_is_a_sensible_png(baked):
    _, _, rep, result = baked
    assert len(result.actions) >= 2, "the tiny bake should find several actions"
    names = list(folder.FIGURES) + [report.action_filename(a) for a in result.actions]
    for name in names:
        img = _png(rep / name)
        h, w = img.shape[:2]
        assert 100 <= w <= 4000 and 60 <= h <= 4000, f"{name} is {w}x{h}"
        assert img.std() > 5, f"{name} is blank"


def test_index_links_every_picture_relatively(baked):
    _, _, rep, result = baked
    page = (rep / "index.html").read_text(encoding="utf-8")
    assert page.startswith("<!DOCTYPE html>")
    srcs = set(re.findall(r'<img src="([^"]+)"', page))
    hrefs = set(re.findall(r'<a href="([^"]+)"', page))
    expected = set(folder.FIGURES) | {report.action_filename(a) for a in result.actions}
    assert expected <= srcs
    for link in srcs | hrefs:
        assert "/" not in link and ":" not in link, f"{link} is not a relative link"
        assert (rep / link).is_file(), f"index.html links {link}, which is missing"
    for name in result.actions:
        assert name in page
    assert f"{len(result.transitions)} (" in page  # the transition count in the summary


def test_action_sheet_rows_show_the_person(baked):
    _, _, rep, result = baked
    for k, name in enumerate(result.actions):
        img = _png(rep / report.action_filename(name))
        # The figure's red shirt appears in every sheet (BGR: red is high in channel 2).
        red = (img[..., 2] > 150) & (img[..., 1] < 90) & (img[..., 0] < 90)
        assert red.sum() > 200, f"no person drawn in the sheet of {name}"
        rows = min(len(result.motifs[k].occurrences), sheets.SHEET_ROWS)
        assert img.shape[0] >= rows * sheets.CELL_HEIGHT


def test_matrix_blocks_match_brute_force():
    motifs = [FoundMotif(0, 4, 2, [(2, 6), (10, 14), (20, 24)]), FoundMotif(1, 3, 7, [(7, 10), (15, 18)])]
    n = 27
    img, step = report.transition_image(n, motifs, size=100)
    assert step == 1 and img.shape == (n, n, 3)
    want = np.full((n, n), -1)
    for k in (1, 0):  # motif 0 on top
        for a0, a1 in motifs[k].occurrences:
            for b0, b1 in motifs[k].occurrences:
                for i in range(a0, a1):
                    for j in range(b0, b1):
                        want[i, j] = k
    white = (img == 255).all(axis=2)
    assert np.array_equal(white, want == -1)
    for k in (0, 1):
        colours = {tuple(c) for c in img[want == k]}
        assert len(colours) == 2, "a motif's blocks take its light colour, its diagonal blocks a darker one"
    # Downsampled: a pixel is coloured when any pair of frames it covers would be.
    small, step = report.transition_image(n, motifs, size=9)
    assert step == 3 and small.shape == (9, 9, 3)
    for i in range(9):
        for j in range(9):
            coloured = not (small[i, j] == 255).all()
            assert coloured == (want[i * 3 : i * 3 + 3, j * 3 : j * 3 + 3] >= 0).any(), (i, j)


def test_mask_sheet_frames_occurrences_in_their_motif_colour():
    thumbs = [(i, np.full((6, 8), 255 if i % 2 else 0, np.uint8)) for i in range(0, 40, 5)]
    motifs = [FoundMotif(0, 5, 10, [(10, 15), (30, 35)])]
    img = report.mask_sheet(thumbs, motifs, ["wave"], columns=4)
    c = np.asarray(report.colour(0), np.uint8)
    assert (img == c).all(axis=2).sum() > 0
    # cell of frame 10 (third cell) is framed in the colour; frame 5 (second) is not
    cw = 8 * sheets.THUMB_SCALE + 2 * 3 + 6
    assert (img[6, 6 + 2 * cw + 1] == c).all()
    assert not (img[6, 6 + cw + 1] == c).all()


def test_composite_over_background():
    bg = np.full((1, 3, 3), 100, np.uint8)
    rgba = np.array([[[200, 0, 50, 0], [200, 0, 50, 255], [200, 0, 50, 128]]], np.uint8)
    out = report.composite(rgba, bg)
    assert out[0, 0].tolist() == [100, 100, 100]
    assert out[0, 1].tolist() == [200, 0, 50]
    a = 128 / 255
    assert out[0, 2].tolist() == [round(200 * a + 100 * (1 - a)), round(100 * (1 - a)), round(50 * a + 100 * (1 - a))]


def test_action_filenames_are_safe_and_distinct():
    assert report.action_filename("high_kick") == "action_high_kick.png"
    assert report.action_filename("a/b") == "action_a_b.png"
    assert report.action_filename("../x") == "action__x.png"
    assert report.action_filename("a/b", {"action_a_b.png"}) == "action_a_b_2.png"


def test_report_with_missing_person_and_stochastic_figures(baked, tmp_path):
    _, _, _, result = baked
    asset = peopletex.load(result.path)
    features = {k: np.array(v, np.float32) for k, v in asset.features.items()}
    asset.close()
    for v in features.values():
        v[100:120] = np.nan
    valid = np.isfinite(features["aspect"])
    stoch = {"rounds": 3, "iterations": 40, "exact_found": 2, "exact_total": 3}
    series = np.random.default_rng(0).standard_normal((result.frames, 5))  # a multi-channel signal
    res = dataclasses.replace(result, valid=valid, stochastic=stoch, series=series,
                              warnings=["found 2 motifs of the 3 asked for"])
    index = report.write_report(tmp_path / "r", res, [], features)
    page = index.read_text(encoding="utf-8")
    assert "2 of the exact search" in page
    assert "found 2 motifs of the 3 asked for" in page
    _png(tmp_path / "r" / "masks.png")
    _png(tmp_path / "r" / "series.png")


def test_report_path_that_is_a_file_is_refused(baked, tmp_path):
    _, video, _, result = baked
    f = tmp_path / "rep"
    f.write_text("not a folder")
    with pytest.raises(peopletex.BakeError, match="is a file"):
        report.write_report(f, result, [], {})
    with pytest.raises(peopletex.BakeError, match="is a file"):
        report.check_report(f)
    with pytest.raises(peopletex.BakeError, match="is a file"), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        bake(video, tmp_path / "b.ptex", report=str(f), motifs=3, motif_length=10)
    assert f.read_text() == "not a folder"


def test_missing_matplotlib_says_what_to_install(baked, tmp_path, monkeypatch):
    _, _, _, result = baked
    for mod in ("matplotlib", "matplotlib.figure", "matplotlib.colors"):
        monkeypatch.setitem(sys.modules, mod, None)
    with pytest.raises(peopletex.BakeError, match=r"pip install 'peopletex\[report\]'"):
        report.write_report(tmp_path / "r", result, [], {})
    with pytest.raises(peopletex.BakeError, match=r"pip install 'peopletex\[report\]'"):
        report.check_report(tmp_path / "r")
    assert not (tmp_path / "r").exists()


def test_matte_overlay_darkens_what_the_matte_leaves_out_and_outlines_the_learned_one():
    frame = np.full((120, 160, 3), 200, np.uint8)
    mask = np.zeros((120, 160), bool)
    mask[:, :80] = True
    learned = np.zeros((120, 160), bool)
    learned[20:100, 100:140] = True
    img = report.matte_overlay(frame, mask, learned, width=160)
    assert img.shape == (120, 160, 3)
    assert (img[60, 20] == 200).all()  # inside the matte: the footage as it is (RGB)
    out = img[10, 150].astype(int)
    assert out[0] > out[1] + 30 and out.sum() < 3 * 200 * 0.8  # outside: darker and red
    cyan = (img[..., 0] < 60) & (img[..., 1] > 150) & (img[..., 2] > 180)
    assert cyan[15:105, 95:145].any() and not cyan[:, :80].any()


def test_matte_sheet_tiles_every_sample_with_its_iou():
    from peopletex.bake.matte_check import Sample, check_matte

    frame = np.full((60, 80, 3), 128, np.uint8)
    m = np.zeros((60, 80), bool)
    m[10:50, 30:50] = True
    check = check_matte([Sample(i, frame, m, m) for i in range(6)], np.full(6, 40.0), False)
    sheet = report.matte_sheet(check, columns=3)
    tile_h = 240 * 60 // 80 + 18
    assert sheet.shape[0] == 2 * (tile_h + 6) + 6 and sheet.shape[1] == 3 * (240 + 6) + 6
    empty = report.matte_sheet(None)
    assert empty.std() > 5  # says so in words
