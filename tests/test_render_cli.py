"""``peopletex render``: PNG sequences and videos read back, the sprite is there and moves; errors exit 2.

The asset is written straight from the sample footage's truth (no baker): the
figure cut out with its true matte, two actions whose occurrences are the true
segments, forks between them with bounding-box morph lines.
"""

from __future__ import annotations

import glob
from pathlib import Path

import cv2
import numpy as np
import pytest

from peopletex import cli
from peopletex.asset_format import AssetWriter, load
from peopletex.cli import values
from peopletex.errors import RenderError
from peopletex.runtime import defaults, offline, stage
from peopletex.sample_footage import generate

SIZE = (96, 72)
FPS = 15.0
SCRIPT = [("idle", 5), ("kick", 12), ("idle", 5), ("wave", 14), ("idle", 5),
          ("kick", 12), ("idle", 5), ("wave", 14), ("idle", 5)]


def write_figure_asset(path) -> Path:
    """A 77-frame asset of the sample figure (kick and wave twice each), from the footage's truth."""
    fp = generate(script=SCRIPT, size=SIZE, fps=FPS, noise=0.0)
    n = len(fp)
    placement = np.zeros((n, 4), np.int32)
    anchors = np.zeros((n, 4), np.float32)
    boxes = []
    with AssetWriter(path, encoding="png") as w:
        for i in range(n):
            frame, alpha = fp.render(i)
            ys, xs = np.nonzero(alpha >= 128)
            x0, y0 = max(0, xs.min() - 2), max(0, ys.min() - 2)
            x1, y1 = min(SIZE[0], xs.max() + 3), min(SIZE[1], ys.max() + 3)
            rgba = np.dstack([frame[y0:y1, x0:x1, ::-1], alpha[y0:y1, x0:x1]])
            w.add_frame(np.ascontiguousarray(rgba))
            placement[i] = (x0, y0, x1 - x0, y1 - y0)
            anchors[i] = (xs.mean(), ys.mean(), (xs.min() + xs.max() + 1) / 2, ys.max() + 1)
            boxes.append((xs.min(), ys.min(), xs.max() + 1, ys.max() + 1))
        occ = {"kick": [], "wave": []}
        for seg in fp.segments:
            occ[seg.action].append([seg.start, seg.end])

        def lines(a, b):  # the top and bottom bbox edges of frame a and frame b
            ax0, ay0, ax1, ay1 = boxes[a]
            bx0, by0, bx1, by1 = boxes[b]
            return [[ax0, ay0, ax1, ay0, bx0, by0, bx1, by0], [ax0, ay1, ax1, ay1, bx0, by1, bx1, by1]]

        transitions = []
        for mid, name in enumerate(("kick", "wave")):
            (s1, _), (s2, _) = occ[name]
            for a, b in ((s1 + 2, s2 + 3), (s2 + 2, s1 + 3)):
                transitions.append({"from": a, "to": b, "cost": 1.0, "motif": mid, "kind": "fork",
                                    "lines": lines(a, b)})
        transitions.append({"from": n - 1, "to": 2, "cost": 2.0, "motif": -1, "kind": "exit",
                            "lines": lines(n - 1, 2)})
        w.finish({
            "fps": FPS, "source_size": list(SIZE), "source_start": 0, "placement": placement,
            "anchors": anchors,
            "motifs": [{"id": mid, "length": 12, "occurrences": occ[name]}
                       for mid, name in enumerate(("kick", "wave"))],
            "actions": [{"name": "kick", "motif": 0}, {"name": "wave", "motif": 1}],
            "transitions": transitions,
            "graph": {"segments": [[0, n]]},
            "bake": {"made_by": "tests/test_render_cli.py"},
        })
    return Path(path)


@pytest.fixture(scope="module")
def figure(tmp_path_factory) -> Path:
    return write_figure_asset(tmp_path_factory.mktemp("figure") / "figure.ptex")


def read_pngs(pattern_dir: Path) -> list[np.ndarray]:
    files = sorted(glob.glob(str(pattern_dir / "*.png")))
    return [cv2.imread(f, cv2.IMREAD_UNCHANGED) for f in files]


def read_video(path: Path) -> list[np.ndarray]:
    cap = cv2.VideoCapture(str(path))
    out = []
    while True:
        ok, frame = cap.read()
        if not ok:
            break
        out.append(frame)
    cap.release()
    return out


def alpha_box(alpha: np.ndarray):
    ys, xs = np.nonzero(alpha > 0)
    return xs.min(), ys.min(), xs.max() + 1, ys.max() + 1


def test_png_sequence_is_rgba_with_the_sprite_planted_and_moving(figure, tmp_path, capsys):
    rc = cli.main(["render", str(figure), "-o", str(tmp_path / "seq" / "%05d.png"),
                   "--perform", "kick", "--seconds", "2"])
    assert rc == 0
    assert "wrote" in capsys.readouterr().out
    frames = read_pngs(tmp_path / "seq")
    assert len(frames) == 30  # 2 s at the asset's 15 fps
    assert all(f.shape == (SIZE[1], SIZE[0], 4) for f in frames)
    first = frames[0][..., 3]
    # transparent around the sprite, opaque on it
    assert first[0, 0] == 0 and first[-1, -1] == 0
    assert (first == 255).sum() > 200
    # feet planted at the horizontal centre, at the footage's feet height
    x0, y0, x1, y1 = alpha_box(first)
    assert abs((x0 + x1) / 2 - SIZE[0] / 2) < 6
    assert abs(y1 - 0.93 * SIZE[1]) < 3
    # it moves: the kick makes the silhouette much wider than the rest pose at some point
    widths = [alpha_box(f[..., 3])[2] - alpha_box(f[..., 3])[0] for f in frames]
    assert max(widths) > 1.4 * widths[0]
    changed = sum(not np.array_equal(a, b) for a, b in zip(frames, frames[1:]))
    assert changed >= 10


def test_video_has_the_background_and_the_sprite(figure, tmp_path):
    out = tmp_path / "clip.mp4"
    rc = cli.main(["render", str(figure), "-o", str(out), "--perform", "wave,kick", "--size", "192x144",
                   "--background", "#204060", "-q"])
    assert rc == 0
    frames = read_video(out)
    assert len(frames) > 20
    assert frames[0].shape == (144, 192, 3)
    corner = frames[5][:8, :8].reshape(-1, 3).mean(axis=0)
    assert np.abs(corner - (0x60, 0x40, 0x20)).max() < 12  # BGR of #204060
    # the red shirt is on screen (BGR: red high, blue low) in the middle
    mid = frames[5][40:110, 70:122].reshape(-1, 3).astype(int)
    assert ((mid[:, 2] > 150) & (mid[:, 0] < 90)).sum() > 50
    diffs = [np.abs(a.astype(int) - b.astype(int)).max() for a, b in zip(frames, frames[5:])]
    assert max(diffs) > 60


def test_perform_without_seconds_plays_every_action_and_stops(figure, tmp_path, gl):
    with load(figure) as asset:
        res = offline.render(asset, tmp_path / "p" / "%03d.png", perform=["wave", "kick", "wave"], ctx=gl)
    kinds = [(e.kind, e.action) for e in res.events if e.kind != "transition"]
    assert [a for k, a in kinds if k == "started"] == ["wave", "kick", "wave"]
    assert kinds[-1][0] in ("finished", "interrupted")
    last_end = max(e.time for e in res.events if e.kind in ("finished", "interrupted"))
    assert res.complete
    assert abs(res.seconds - (last_end + defaults.TAIL_SECONDS)) <= 2 / FPS
    assert len(glob.glob(str(tmp_path / "p" / "*.png"))) == res.frames


def test_background_image_makes_pngs_opaque(figure, tmp_path, gl):
    bg = np.zeros((10, 20, 3), np.uint8)
    bg[:] = (0, 200, 0)  # BGR green
    cv2.imwrite(str(tmp_path / "bg.png"), bg)
    with load(figure) as asset:
        offline.render(asset, tmp_path / "o" / "%03d.png", seconds=0.2,
                       background=values.parse_background(str(tmp_path / "bg.png")), ctx=gl)
    frames = read_pngs(tmp_path / "o")
    assert len(frames) == 3
    assert (frames[0][..., 3] == 255).all()
    assert tuple(frames[0][0, 0]) == (0, 200, 0, 255)


def test_same_seed_same_pictures(figure, tmp_path, gl):
    runs = []
    for k in range(2):
        with load(figure) as asset:
            offline.render(asset, tmp_path / f"r{k}" / "%03d.png", seconds=2, random=True, seed=7, ctx=gl)
        runs.append(read_pngs(tmp_path / f"r{k}"))
    assert len(runs[0]) == len(runs[1]) == 30
    assert all(np.array_equal(a, b) for a, b in zip(*runs))


def test_fps_changes_frame_count_not_speed(figure, tmp_path, gl):
    with load(figure) as asset:
        res = offline.render(asset, tmp_path / "f" / "%03d.png", perform=["kick"], seconds=1, fps=30, ctx=gl)
    assert res.frames == 30
    started = [e for e in res.events if e.kind == "started"]
    assert started and started[0].time < 1.0


@pytest.mark.parametrize("args, words", [
    (["--perform", "kick,jump"], ["unknown action 'jump'", "'kick'", "'wave'"]),
    (["--perform", "kick,,wave"], ["--perform"]),
    (["--size", "100"], ["--size", "WIDTHxHEIGHT"]),
    (["--size", "0x10"], ["--size"]),
    (["--fps", "0"], ["--fps"]),
    (["--seconds", "-1"], ["--seconds"]),
    (["--background", "nowhere.png"], ["background image", "does not exist"]),
    (["--background", "2,0,0"], ["--background"]),
])
def test_bad_arguments_exit_2_with_one_line(figure, tmp_path, capsys, args, words):
    out = tmp_path / "x.mp4"
    rc = cli.main(["render", str(figure), "-o", str(out)] + args)
    err = capsys.readouterr().err
    assert rc == 2
    assert len(err.strip().splitlines()) == 1, err
    assert err.startswith("peopletex render: error: ")
    for w in words:
        assert w in err
    assert not out.exists()


@pytest.mark.parametrize("output, words", [
    ("x.png", ["%05d.png"]),
    ("x.gif", ["must be a video"]),
    ("d/%05d.jpg", ["PNG"]),
    ("d/%q.png", ["pattern"]),
])
def test_bad_outputs_exit_2(figure, tmp_path, capsys, output, words):
    rc = cli.main(["render", str(figure), "-o", str(tmp_path / output), "--seconds", "0.2"])
    err = capsys.readouterr().err
    assert rc == 2
    for w in words:
        assert w in err


@pytest.mark.parametrize("size", ["1x1", "8192x16", "16x8192", "15x16", "16x9"])
def test_an_mp4_size_its_codec_would_not_store_exits_2_before_rendering(figure, tmp_path, capsys, size):
    out = tmp_path / "x.mp4"
    rc = cli.main(["render", str(figure), "-o", str(out), "--size", size, "--seconds", "0.2"])
    err = capsys.readouterr().err
    assert rc == 2 and len(err.strip().splitlines()) == 1, err
    assert f"not {size}" in err and "even sizes from 2x2 to 8190x8190" in err and ".avi" in err
    assert not out.exists()


def test_avi_sizes_are_stored_as_asked_and_odd_ones_refused(figure, tmp_path, capsys, gl):
    import cv2

    for w, h in ((2, 2), (8192, 16)):
        out = tmp_path / f"x{w}x{h}.avi"
        assert cli.main(["render", str(figure), "-o", str(out), "--size", f"{w}x{h}", "--seconds", "0.1"]) == 0
        ok, frame = cv2.VideoCapture(str(out)).read()
        assert ok and frame.shape[:2] == (h, w)
    capsys.readouterr()
    assert cli.main(["render", str(figure), "-o", str(tmp_path / "odd.avi"), "--size", "15x9"]) == 2
    assert "even sizes from 2x2 to 8192x8192, not 15x9" in capsys.readouterr().err
    assert cli.main(["render", str(figure), "-o", str(tmp_path / "one/%05d.png"), "--size", "1x1",
                     "--seconds", "0.1"]) == 0  # a PNG sequence takes any size


def test_a_default_size_is_made_one_the_video_stores():
    from peopletex.runtime.frame_sink import storable_size

    assert storable_size("a.mp4", (641, 361)) == (640, 360)
    assert storable_size("a.avi", (1, 9000)) == (2, 8192)
    assert storable_size("a.mov", (9000, 20)) == (8190, 20)
    assert storable_size("d/%05d.png", (641, 1)) == (641, 1)


def test_missing_asset_exits_2(tmp_path, capsys):
    rc = cli.main(["render", str(tmp_path / "none.ptex"), "-o", str(tmp_path / "x.mp4")])
    assert rc == 2
    assert "none.ptex" in capsys.readouterr().err


def test_parse_helpers():
    assert values.parse_size("1280x720") == (1280, 720)
    assert values.parse_size(" 64X48 ") == (64, 48)
    assert values.parse_actions("kick, wave") == ["kick", "wave"]
    assert values.parse_actions(None) == []
    assert values.parse_background("#ff8000") == (1.0, 128 / 255, 0.0)
    assert values.parse_background("0.5,0.25,1") == (0.5, 0.25, 1.0)
    for bad in ("x", "12x", "-3x4", "9000x10"):
        with pytest.raises(RenderError):
            values.parse_size(bad)


def test_stage_plants_the_feet_at_the_footage_height(figure):
    with load(figure) as asset:
        st = stage.stage_for(asset, (192, 144))
        feet = float(np.median(np.asarray(asset.anchors)[:, 3]))
    assert st.scale == 2.0
    assert st.x == 96.0
    assert st.y == pytest.approx(feet * 2)
    with load(figure) as asset:  # wider target: letterboxed horizontally, same height mapping
        st = stage.stage_for(asset, (400, 72))
    assert st.scale == 1.0 and st.x == 200.0


def test_a_render_with_its_own_context_leaves_the_callers_context_current(figure, tmp_path, gl):
    fbo = gl.simple_framebuffer((2, 2))
    rc = cli.main(["render", str(figure), "-o", str(tmp_path / "own.mp4"), "--seconds", "0.2", "-q"])
    assert rc == 0
    fbo.use()
    fbo.clear(0.0, 0.0, 1.0, 1.0)
    assert fbo.read(components=4)[:4] == bytes((0, 0, 255, 255))
    gl.detect_framebuffer(0).use()  # never leave a released framebuffer bound
    fbo.release()
