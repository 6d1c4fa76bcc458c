"""Assets the runtime can draw: the bound on every position, NaN as the only "no pose", and no
root motion where nobody is in view (docs/asset-format.md, "Header fields" and "Validation").

Each refused value is tried through the writer (``AssetWriter.finish``) and through the reader
(a file whose header was changed after writing, its checksum recomputed), which run the one
validator. Real bakes of generated footage, with the skeleton, stay valid.
"""

from __future__ import annotations

import math
import struct
import warnings
import zlib
from pathlib import Path

import cv2
import msgpack
import numpy as np
import pytest

import peopletex
from peopletex import AssetError
from peopletex.asset_format import FORMAT_VERSION, MAGIC, PREAMBLE_SIZE, AssetWriter, load
from peopletex.asset_format import schema
from peopletex.asset_format.schema import MAX_POSITION, POSE_PRESENCE

N, EMPTY = 6, 3  # frames; the one without a person
LIMIT = 2 ** 24
RANGE = r"outside the positions allowed, -16777216 to 16777216 source pixels \(2\*\*24\)"


def _frames() -> list[np.ndarray]:
    rng = np.random.default_rng(3)
    frames = []
    for i in range(N):
        f = rng.integers(0, 256, (8 + i % 2, 5 + i % 3, 4), dtype=np.uint8)
        f[..., 3] = 255
        frames.append(f)
    frames[EMPTY] = np.zeros((0, 0, 4), np.uint8)
    return frames


def _header(frames, offset=(0, 0)) -> dict:
    """A header whose positions lie near ``offset`` (source pixels): placement, anchors, box and
    centroid features, pose, root motion and two joins with lines."""
    ox, oy = offset
    rng = np.random.default_rng(4)
    placement = np.zeros((N, 4), np.int32)
    anchors = np.full((N, 4), np.nan, np.float32)
    box = {k: np.full(N, np.nan, np.float32) for k in ("bbox_x", "bbox_y", "bbox_w", "bbox_h", "centroid_x",
                                                        "centroid_y")}
    lm = np.full((N, 33, 3), np.nan, np.float32)
    presence = np.zeros(N, np.float32)
    for i, f in enumerate(frames):
        if i == EMPTY:
            continue
        h, w = f.shape[:2]
        x, y = ox + 2 * i, oy + 3 + i
        placement[i] = (x, y, w, h)
        anchors[i] = (x + w / 2, y + h / 2, x + w / 2, y + h)
        for k, v in zip(box, (x, y, w, h, x + w / 2, y + h / 2)):
            box[k][i] = v
        lm[i, :, 0] = x + rng.uniform(0, w, 33)
        lm[i, :, 1] = y + rng.uniform(0, h, 33)
        lm[i, :, 2] = rng.uniform(0, 1, 33)
        presence[i] = 0.9
    motion = np.zeros((N, 2), np.float32)
    motion[[1, 2, 5]] = (2.0, 1.0)  # none on frame 0, the empty frame 3 and frame 4 after it
    a, b = anchors[1], anchors[4]
    return {
        "fps": 25.0,
        "source_size": [64, 48],
        "placement": placement,
        "anchors": anchors,
        "features": box,
        "pose": {"landmarks": lm, "presence": presence},
        "root_motion": motion,
        "motifs": [{"id": 0, "length": 2, "occurrences": [[0, 2], [4, 6]]}],
        "actions": [{"name": "wave", "motif": 0}],
        "transitions": [
            {"from": 1, "to": 4, "cost": 0.25, "motif": 0, "kind": "fork",
             "lines": np.array([[a[0], a[1] - 3, a[0], a[1] + 3, b[0], b[1] - 3, b[0], b[1] + 3],
                                [a[0] - 2, a[1], a[0] + 2, a[1], b[0] - 2, b[1], b[0] + 2, b[1]]], np.float32)},
            {"from": 5, "to": 0, "cost": 1.5, "motif": -1, "kind": "exit", "lines": np.zeros((0, 8), np.float32)},
        ],
        "graph": {"segments": [[0, 3], [4, 6]]},
    }


def _write(path: Path, header=None, offset=(0, 0)) -> Path:
    frames = _frames()
    with AssetWriter(path, "png") as w:
        for f in frames:
            w.add_frame(f)
        w.finish(_header(frames, offset) if header is None else header)
    return path


def _blob(arr) -> dict:
    arr = np.ascontiguousarray(arr)
    return {"dtype": arr.dtype.str, "shape": list(arr.shape), "bytes": arr.tobytes()}


def _store_changed(path: Path, header: dict) -> Path:
    """Put the arrays of ``header`` (a writer's header, changed) into the file at ``path`` as a
    hostile writer would: the blobs replaced, the header's length and checksum recomputed."""
    b = path.read_bytes()
    hlen = struct.unpack_from("<I", b, 12)[0]
    stored = msgpack.unpackb(b[PREAMBLE_SIZE:PREAMBLE_SIZE + hlen], raw=False)
    stored["placement"] = _blob(np.asarray(header["placement"], np.int32))
    for k in ("anchors", "root_motion"):
        stored[k] = _blob(np.asarray(header[k], np.float32))
    stored["features"] = {k: _blob(np.asarray(v, np.float32)) for k, v in header["features"].items()}
    stored["pose"] = {k: _blob(np.asarray(v, np.float32)) for k, v in header["pose"].items()}
    for t, ht in zip(stored["transitions"], header["transitions"]):
        t["lines"] = _blob(np.asarray(ht["lines"], np.float32).reshape(-1, 8))
    blob = msgpack.packb(stored, use_bin_type=True)
    path.write_bytes(struct.pack("<8sIII", MAGIC, FORMAT_VERSION, len(blob), zlib.crc32(blob)) + blob
                     + b[PREAMBLE_SIZE + hlen:])
    return path


def _set(field, index, value):
    def change(h):
        h[field][index] = value
    return change


def _set_in(field, key, index, value):
    def change(h):
        h[field][key][index] = value
    return change


def _line(h, row, col, value):
    h["transitions"][0]["lines"][row, col] = value


# Each value that used to validate though it cannot be drawn or contradicts the format, as a change
# to a valid header, and what the refusal says.
REFUSED = {
    # Anchors the renderer turned into inf screen positions (3e38 is a finite float32).
    "anchor 3e38": (_set("anchors", (1, 3), 3e38), r"anchors: frame 1 holds 3\.00000001e\+38, " + RANGE),
    "anchor -3e38": (_set("anchors", (2, 0), -3e38), r"anchors: frame 2 holds -3\.00000001e\+38, " + RANGE),
    "anchor just past the bound": (_set("anchors", (4, 2), LIMIT + 2), r"anchors: frame 4 holds 16777218, "),
    "anchor inf on the empty frame": (_set("anchors", (EMPTY, 3), np.inf), r"anchors: frame 3 holds inf, "),
    "placement x": (_set("placement", (1, 0), LIMIT + 1),
                    r"placement: frame 1 \(the crop's x, y, x \+ w, y \+ h\) holds 16777217, " + RANGE),
    "placement far corner": (_set("placement", (2, 0), LIMIT - 2), r"placement: frame 2 .* holds 16777221, "),
    "placement y": (_set("placement", (5, 1), -(2 ** 31)), r"placement: frame 5 .* holds -2147483648, "),
    "box feature": (_set_in("features", "bbox_y", 0, 3e38), r"features\['bbox_y'\]: frame 0 holds 3\.00000001e\+38, "),
    "centroid feature": (_set_in("features", "centroid_x", 2, -np.inf), r"features\['centroid_x'\]: frame 2 holds -inf"),
    "morph line, frame from": (lambda h: _line(h, 0, 1, 3e38),
                               r"transitions\[0\]\.lines: line 0, in frame 1, holds 3\.00000001e\+38, " + RANGE),
    "morph line, frame to": (lambda h: _line(h, 1, 6, -(LIMIT + 2)),
                             r"transitions\[0\]\.lines: line 1, in frame 4, holds -16777218, " + RANGE),
    # A frame of +-inf landmarks was taken as "no pose": only NaN is.
    "landmarks +inf": (_set_in("pose", "landmarks", 2, np.inf),
                       r"pose\.landmarks: frame 2 holds an infinite value: only NaN marks a frame without a pose"),
    "landmarks -inf": (_set_in("pose", "landmarks", 5, -np.inf), r"pose\.landmarks: frame 5 holds an infinite"),
    "one landmark inf": (_set_in("pose", "landmarks", (4, 7, 0), np.inf), r"pose\.landmarks: frame 4 holds an infinite"),
    # Landmarks at 3e38, with presence 0 or not.
    "landmarks 3e38": (_set_in("pose", "landmarks", (1, 20, 1), 3e38),
                       r"pose\.landmarks: frame 1 \(x, y\) holds 3\.00000001e\+38, " + RANGE),
    "landmarks 3e38 at presence 0": (
        lambda h: (h["pose"]["presence"].__setitem__(2, 0.0), h["pose"]["landmarks"].__setitem__((2, 0, 0), 3e38)),
        r"pose\.landmarks: frame 2 \(x, y\) holds 3\.00000001e\+38, " + RANGE),
    # Landmarks where the presence says there is no pose (the baker writes NaN there).
    "landmarks at presence 0": (_set_in("pose", "presence", 1, 0.0),
                                r"pose\.landmarks: frame 1 has landmarks but a presence of 0, under 0\.5: "
                                r"a frame without a pose has all its values NaN"),
    "landmarks at presence 0.4": (_set_in("pose", "presence", 5, 0.4), r"frame 5 has landmarks but a presence of 0\.4,"),
    # Root motion on a frame without a person.
    "root motion on the empty frame": (_set("root_motion", EMPTY, (2.0, 0.0)),
                                       r"root_motion: frame 3 has no person \(a 0x0 crop\) but a displacement of "
                                       r"\(2, 0\): a frame without a person has 0"),
    "root motion dy on the empty frame": (_set("root_motion", (EMPTY, 1), -0.5), r"root_motion: frame 3 .*\(0, -0\.5\)"),
}


@pytest.mark.parametrize("name", list(REFUSED))
def test_the_writer_refuses_it_naming_field_frame_and_range(tmp_path, name):
    change, message = REFUSED[name]
    header = _header(_frames())
    change(header)
    with pytest.raises(AssetError, match=message):
        _write(tmp_path / "a.ptex", header)
    assert not (tmp_path / "a.ptex").exists()


@pytest.mark.parametrize("name", list(REFUSED))
def test_the_reader_refuses_it_in_a_file(tmp_path, name):
    change, message = REFUSED[name]
    path = _write(tmp_path / "a.ptex")
    header = _header(_frames())
    change(header)
    _store_changed(path, header)
    with pytest.raises(AssetError, match=message):
        load(path)


def test_the_unchanged_header_and_its_stored_copy_are_valid(tmp_path):
    # The refusals above come from the one change each makes, not from the header they change.
    path = _write(tmp_path / "a.ptex")
    _store_changed(path, _header(_frames()))
    with load(path) as a:
        assert a.pose.found.tolist() == [True, True, True, False, True, True]
        assert a.root_motion[EMPTY].tolist() == [0.0, 0.0]


def test_the_bound_is_float32_exact_and_the_bakers_presence():
    from peopletex.bake.pose import PRESENCE

    assert MAX_POSITION == LIMIT and float(np.float32(MAX_POSITION)) == MAX_POSITION
    assert float(np.float32(MAX_POSITION - 1)) == MAX_POSITION - 1  # every whole pixel below it, exactly
    assert POSE_PRESENCE == PRESENCE


@pytest.mark.parametrize("offset", [(LIMIT - 64, LIMIT - 64), (-LIMIT, -LIMIT), (LIMIT - 64, -LIMIT)],
                         ids=["far corner", "near corner", "mixed"])
def test_positions_at_the_bound_are_valid(tmp_path, offset):
    header = _header(_frames(), offset)
    at = header["transitions"][0]["lines"]
    at[0, 0] = math.copysign(LIMIT, offset[0])  # one line end on the bound itself
    path = _write(tmp_path / "a.ptex", header)
    with load(path) as a:
        assert a.transitions[0].lines[0, 0] == math.copysign(LIMIT, offset[0])
        np.testing.assert_array_equal(a.transitions[0].lines, at)
        assert np.nanmax(np.abs(a.pose.landmarks[..., :2])) <= LIMIT


def test_a_line_past_the_bound_is_refused_written_or_stored():
    header = _header(_frames())
    t = dict(header["transitions"][0])
    assert schema._transition(t, 0, N, {0}, False, {})["lines"].tobytes() == t["lines"].tobytes()
    t["lines"] = t["lines"].copy()
    t["lines"][1, 2] = LIMIT + 2
    stored = {**t, "lines": _blob(t["lines"])}
    for given, from_file in ((t, False), (stored, True)):
        with pytest.raises(AssetError, match=r"transitions\[0\]\.lines: line 1, in frame \d+, holds 16777218"):
            schema._transition(given, 0, N, {0}, from_file, {})


def test_the_findings_asset_is_refused_at_load_before_any_render(tmp_path):
    # Anchors of 3e38 used to load and inspect, then fail every render with an inf draw position.
    path = _write(tmp_path / "a.ptex")
    header = _header(_frames())
    header["anchors"][:, 3] = np.where(np.arange(N) == EMPTY, np.nan, 3e38)
    _store_changed(path, header)
    with pytest.raises(AssetError, match=r"anchors: frame 0 holds 3\.00000001e\+38"):
        peopletex.load(path)


@pytest.mark.parametrize("offset", [(LIMIT - 64, LIMIT - 64), (-LIMIT, -LIMIT)], ids=["far", "near"])
def test_an_asset_at_the_bound_renders_with_finite_positions(tmp_path, gl, offset):
    from peopletex.runtime import offline
    from peopletex.runtime.stage import stage_for

    path = _write(tmp_path / "a.ptex", offset=offset)
    with load(path) as a:
        stage = stage_for(a, (64, 48))
        assert all(math.isfinite(v) for v in (stage.x, stage.y, stage.scale))
        with warnings.catch_warnings():
            warnings.simplefilter("error", RuntimeWarning)  # no overflow on the way
            res = offline.render(a, tmp_path / "out" / "%03d.png", perform=["wave"], seconds=1.0, ctx=gl,
                                 log=lambda line: None)
    assert res.frames == 25
    assert len(list((tmp_path / "out").glob("*.png"))) == 25


# ---------------------------------------------------------------------------
# Real bakes stay valid
# ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def baked_with_pose(tmp_path_factory):
    """Generated footage of 70 frames, 30..39 without the person, baked with the skeleton."""
    from peopletex.bake.pipeline import BakeWarning, bake
    from peopletex.sample_footage import generate

    tmp = tmp_path_factory.mktemp("bake")
    fp = generate(n_frames=70, size=(320, 240), seed=8, background="plain")
    clip = tmp / "clip"
    clip.mkdir()
    for i in range(70):
        cv2.imwrite(str(clip / f"{i:04d}.png"), fp.background if 30 <= i < 40 else fp[i])
    cv2.imwrite(str(tmp / "plate.png"), fp.background)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BakeWarning)
        return bake(str(clip), tmp / "a.ptex", segment="plate", background=str(tmp / "plate.png"), pose=True,
                    motif_length=8).path


def test_a_real_bake_with_the_skeleton_loads_and_keeps_the_rules(baked_with_pose, tmp_path):
    with load(baked_with_pose) as a:
        empty = a.placements[:, 2] == 0
        assert empty[30:40].all() and empty.sum() == 10
        assert (a.root_motion[empty] == 0).all()
        pose = a.pose
        assert pose.found.sum() >= 50 and not (pose.found & empty).any()
        assert not np.isinf(pose.landmarks).any()
        assert (pose.presence[pose.found] >= POSE_PRESENCE).all()
        for v in (a.anchors, pose.landmarks[..., :2], *(t.lines for t in a.transitions)):
            assert not (np.abs(v) > MAX_POSITION).any()
        joins = [(t.src, t.dst, t.kind, t.lines.tobytes()) for t in a.transitions]
        assert joins
        # what load gives writes back through the writer, the same checks run
        frames = [a.frame(i) for i in range(len(a))]
        header = {"fps": a.fps, "source_size": list(a.source_size), "source_start": a.source_start,
                  "placement": a.placements, "anchors": a.anchors, "features": dict(a.features),
                  "pose": a.pose, "root_motion": a.root_motion, "motifs": a.motifs,
                  "actions": [a.action(name) for name in a.actions], "transitions": a.transitions,
                  "graph": {"segments": [list(s) for s in a.graph_segments]}}
    with AssetWriter(tmp_path / "again.ptex", "png") as w:
        for f in frames:
            w.add_frame(np.ascontiguousarray(f))
        w.finish(header)
    with load(tmp_path / "again.ptex") as a:
        assert [(t.src, t.dst, t.kind, t.lines.tobytes()) for t in a.transitions] == joins
