"""The asset file: round trip, every validation case, atomic writes, cache, read-ahead, threads."""

from __future__ import annotations

import json
import os
import re
import stat
import struct
import threading
import zlib
from pathlib import Path

import msgpack
import numpy as np
import pytest

import peopletex
from peopletex import AssetError, UnknownActionError
from peopletex.asset_format import (
    ENCODINGS,
    FORMAT_VERSION,
    MAGIC,
    PREAMBLE_SIZE,
    Action,
    AssetWriter,
    FrameIndexError,
    Motif,
    Placement,
    PoseTrack,
    Transition,
    load,
)
from peopletex.asset_format.values import TransitionKind

FPS = 25.0
SOURCE = [64, 48]


def person_crop(h: int, w: int, seed: int) -> np.ndarray:
    """A tiny standing-figure crop: textured colour, soft-edged elliptical alpha."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    r = ((xx - (w - 1) / 2) / (w / 2)) ** 2 + ((yy - (h - 1) / 2) / (h / 2)) ** 2
    alpha = np.clip((1.15 - r) * 4, 0, 1)
    rgb = np.stack([80 + 3 * xx + 2 * yy, 120 + 40 * np.sin(yy / 3), 60 + 4 * yy], -1)
    rgb = rgb + rng.normal(0, 4, rgb.shape)
    out = np.dstack([np.clip(rgb, 0, 255), alpha * 255]).round().astype(np.uint8)
    return out


def make_frames(n: int = 6) -> list[np.ndarray]:
    frames = [person_crop(10 + i % 3, 6 + i % 2, i) for i in range(n)]
    frames[3] = np.zeros((0, 0, 4), np.uint8)  # one empty frame: nobody in view
    return frames


def make_header(frames: list[np.ndarray]) -> dict:
    n = len(frames)
    placement = np.array([[2 * i, 3 + i, f.shape[1], f.shape[0]] for i, f in enumerate(frames)], np.int32)
    anchors = np.array([[x + w / 2, y + h / 2, x + w / 2, y + h] for x, y, w, h in placement], np.float32)
    features = {name: np.arange(n, dtype=np.float32) * (k + 1) for k, name in enumerate(("aspect", "area"))}
    return {
        "fps": FPS,
        "source_size": SOURCE,
        "source_start": 100,
        "placement": placement,
        "anchors": anchors,
        "features": features,
        "motifs": [
            {"id": 0, "length": 2, "occurrences": [[0, 2], [4, 6]]},
            {"id": 7, "length": 1, "occurrences": [[2, 3]]},
        ],
        "actions": [{"name": "wave", "motif": 0}, {"name": "nod", "motif": 7}],
        "transitions": [
            {"from": 1, "to": 4, "cost": 0.25, "motif": 0, "kind": "fork", "lines": [[0, 0, 0, 9, 1, 1, 1, 9]]},
            {"from": 5, "to": 0, "cost": 1.5, "motif": -1, "kind": "exit", "lines": []},
        ],
        "graph": {"segments": [[0, 3], [4, 6]]},
        "bake": {"threshold": 0.5, "lengths": [40, 80], "nested": {"a": "b"}},
    }


def simple_header(frames: list[np.ndarray]) -> dict:
    """The required fields only, for any list of frames."""
    return {"fps": 1, "source_size": [64, 64], "placement": [[0, 0, f.shape[1], f.shape[0]] for f in frames]}


def write_asset(path: Path, frames=None, header=None, encoding="png") -> Path:
    frames = make_frames() if frames is None else frames
    header = make_header(frames) if header is None else header
    with AssetWriter(path, encoding) as w:
        for f in frames:
            w.add_frame(f)
        w.finish(header)
    return path


def split(path: Path) -> tuple[bytes, dict, bytes]:
    """(preamble, decoded header, frame data) of an asset file."""
    b = path.read_bytes()
    _, _, hlen, _ = struct.unpack_from("<8sIII", b)
    header = msgpack.unpackb(b[PREAMBLE_SIZE : PREAMBLE_SIZE + hlen], raw=False)
    return b[:PREAMBLE_SIZE], header, b[PREAMBLE_SIZE + hlen :]


def rewrite(path: Path, mutate=None, data=None, version=FORMAT_VERSION) -> Path:
    """Rewrite an asset's header (or data) with correct length and checksum."""
    _, header, old = split(path)
    if mutate is not None:
        mutate(header)
    blob = msgpack.packb(header, use_bin_type=True)
    data = old if data is None else data
    path.write_bytes(struct.pack("<8sIII", MAGIC, version, len(blob), zlib.crc32(blob)) + blob + data)
    return path


@pytest.fixture
def asset_path(tmp_path) -> Path:
    return write_asset(tmp_path / "a.ptex")


# ---------------------------------------------------------------------------
# Round trip
# ---------------------------------------------------------------------------


STORED_TRANSITION_VARIANTS = {
    "as written": lambda t: None,
    "an int cost": lambda t: t.update(cost=2),
    "a float frame index": lambda t: t.update({"from": 1.0}),
    "a bool motif": lambda t: t.update(motif=True),
    "a motif not in motifs": lambda t: t.update(motif=3),
    "a frame past the end": lambda t: t.update(to=99),
    "an unknown kind": lambda t: t.update(kind="jump"),
    "a non-finite line": lambda t: t["lines"].update(bytes=struct.pack("<8f", *([0.0] * 7 + [float("nan")]))),
    "lines of 7 columns": lambda t: t["lines"].update(shape=[1, 7], bytes=b"\0" * 28),
    "a short blob": lambda t: t["lines"].update(bytes=b"\0" * 31),
    "an extra key": lambda t: t.update(note="x"),
    "float64 lines": lambda t: t["lines"].update(dtype="<f8", bytes=b"\0" * 64),
}


# What each variant below gives (the transitions read back, those stored, or the error without
# the file's name), as the schema gave it when it had a quick check and a field-by-field one that
# had to agree: its one check per field gives the same.
VARIANT_OUTCOMES = json.loads((Path(__file__).parent / "golden" / "transition_variants.json").read_text())


def _stored_bytes(o):
    """A decoded header value with its bytes as hex, as the outcomes file holds them."""
    if isinstance(o, bytes):
        return {"hex": o.hex()}
    if isinstance(o, dict):
        return {k: _stored_bytes(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_stored_bytes(v) for v in o]
    return o


def _error(exc: AssetError) -> str:
    text = str(exc)
    return text.split(": ", 1)[1] if text.startswith("/") else text  # the message without the file's name


def _read_outcome(path, ids: bool):
    try:
        with peopletex.load(path) as a:
            if ids:
                return [[t.lines.tolist(), None if t.line_ids is None else [t.line_ids.tolist(), t.line_ids.dtype.str]]
                        for t in a.transitions]
            return [[t.src, t.dst, t.cost, t.motif, str(t.kind), t.lines.tolist(), t.lines.dtype.str]
                    for t in a.transitions]
    except AssetError as exc:
        return _error(exc)


def _written_outcome(path, frames, header):
    try:
        return _stored_bytes(split(write_asset(path, frames, header))[1]["transitions"])
    except AssetError as exc:
        return _error(exc)


@pytest.mark.parametrize("variant", sorted(STORED_TRANSITION_VARIANTS))
def test_a_stored_transition_reads_as_the_schema_has_always_read_it(tmp_path, variant):
    path = rewrite(write_asset(tmp_path / "a.ptex"), lambda h: STORED_TRANSITION_VARIANTS[variant](h["transitions"][0]))
    assert _read_outcome(path, False) == VARIANT_OUTCOMES[f"stored transition: {variant}"]


WRITTEN_TRANSITION_VARIANTS = {
    "float32 lines": lambda t: t.update(lines=np.array(t["lines"], np.float32).reshape(-1, 8)),
    "listed lines": lambda t: None,
    "float64 lines": lambda t: t.update(lines=np.array(t["lines"], np.float64).reshape(-1, 8)),
    "big-endian lines": lambda t: t.update(lines=np.array(t["lines"], ">f4").reshape(-1, 8)),
    "a numpy int frame": lambda t: t.update(lines=np.array(t["lines"], np.float32).reshape(-1, 8), to=np.int64(3)),
    "an int cost": lambda t: t.update(lines=np.array(t["lines"], np.float32).reshape(-1, 8), cost=2),
    "a non-finite line": lambda t: t.update(lines=np.full((1, 8), np.inf, np.float32)),
    "lines of 7 columns": lambda t: t.update(lines=np.zeros((1, 7), np.float32)),
    "a frame past the end": lambda t: t.update(lines=np.zeros((0, 8), np.float32), to=99),
}


@pytest.mark.parametrize("variant", sorted(WRITTEN_TRANSITION_VARIANTS))
def test_a_written_transition_is_stored_as_the_schema_has_always_stored_it(tmp_path, variant):
    frames = make_frames()
    header = make_header(frames)
    for t in header["transitions"]:
        WRITTEN_TRANSITION_VARIANTS[variant](t)
    assert _written_outcome(tmp_path / "a.ptex", frames, header) == VARIANT_OUTCOMES[f"written transition: {variant}"]


def test_round_trip_lossless_header_and_frames(tmp_path):
    frames = make_frames()
    header = make_header(frames)
    path = write_asset(tmp_path / "a.ptex", frames, header)
    with peopletex.load(path) as a:
        assert a.fps == FPS and a.frame_count == len(frames) == len(a)
        assert a.source_size == tuple(SOURCE) and a.source_start == 100
        assert a.encoding == "png" and a.format_version == FORMAT_VERSION
        np.testing.assert_array_equal(a.placements, header["placement"])
        np.testing.assert_array_equal(a.anchors, header["anchors"])
        assert a.placements.dtype == np.int32 and a.anchors.dtype == np.float32
        assert set(a.features) == {"aspect", "area"}
        np.testing.assert_array_equal(a.features["area"], header["features"]["area"])
        assert [m.id for m in a.motifs] == [0, 7]
        assert a.motifs[0].occurrences == ((0, 2), (4, 6)) and a.motifs[0].length == 2
        assert a.actions == ["wave", "nod"]
        act = a.action("nod")
        assert act.name == "nod" and act.motif == 7 and act.occurrences == ((2, 3),)
        t0, t1 = a.transitions
        assert (t0.src, t0.dst, t0.cost, t0.motif, t0.kind) == (1, 4, 0.25, 0, "fork")
        np.testing.assert_array_equal(t0.lines, [[0, 0, 0, 9, 1, 1, 1, 9]])
        assert t1.lines.shape == (0, 8) and t1.lines.dtype == np.float32 and t1.kind == "exit"
        # the kinds come back as the enum, whose members are the strings the file stores
        assert t0.kind is TransitionKind.FORK and t1.kind is TransitionKind.EXIT
        assert a.graph_segments == ((0, 3), (4, 6))
        assert a.bake_settings == header["bake"]
        assert a.placement(2) == Placement(4, 5, 6, 12, 7.0, 11.0, 7.0, 17.0)
        for i, f in enumerate(frames):
            got = a.frame(i)
            assert got.dtype == np.uint8 and got.shape == f.shape
            np.testing.assert_array_equal(got, f)
        assert a.header["frame_count"] == len(frames) and a.header["writer"].startswith("peopletex")
        assert a.chunk_sizes[3] == 0 and a.chunk_sizes[0] > 0


def test_returned_arrays_are_read_only(asset_path):
    with load(asset_path) as a:
        for arr in (a.frame(0), a.placements, a.anchors, a.features["area"], a.transitions[0].lines):
            with pytest.raises(ValueError):
                arr[0] = 0
        h = a.header
        h["fps"] = 1.0
        h["motifs"].clear()
        assert a.header["fps"] == FPS and a.header["motifs"]
        bake = a.bake_settings
        bake["nested"]["a"] = "changed"
        assert a.bake_settings["nested"]["a"] == "b"


def test_writer_does_not_freeze_callers_arrays(tmp_path):
    frames = make_frames()
    header = make_header(frames)
    write_asset(tmp_path / "a.ptex", frames, header)
    header["placement"][0, 0] = 5  # still writable
    assert header["anchors"].flags.writeable


@pytest.mark.parametrize("encoding", ["webp_lossless"])
def test_webp_lossless_keeps_visible_pixels_exactly(tmp_path, encoding):
    frames = make_frames()
    path = write_asset(tmp_path / "a.ptex", frames, encoding=encoding)
    with load(path) as a:
        for i, f in enumerate(frames):
            got = a.frame(i)
            visible = f[..., 3] > 0
            np.testing.assert_array_equal(got[visible], f[visible])
            np.testing.assert_array_equal(got[..., 3], f[..., 3])


@pytest.mark.parametrize("encoding", ["jpeg", "webp"])
def test_lossy_round_trip_within_tolerance(tmp_path, encoding):
    frames = [person_crop(48, 24, s) for s in range(3)]
    path = write_asset(tmp_path / "a.ptex", frames, simple_header(frames), encoding=encoding)
    with load(path) as a:
        assert a.encoding == encoding and a.quality == 90
        for i, f in enumerate(frames):
            got = a.frame(i).astype(int)
            assert got.shape == f.shape
            np.testing.assert_array_equal(got[..., 3], f[..., 3])  # alpha is coded losslessly
            solid = f[..., 3] == 255
            err = np.abs(got[..., :3] - f[..., :3].astype(int))[solid]
            assert err.mean() < 6, err.mean()


def test_defaults_for_optional_fields(tmp_path):
    frames = [person_crop(8, 4, 0), person_crop(6, 4, 1)]
    header = {"fps": 30, "source_size": (20, 10), "placement": [[1, 2, 4, 8], [3, 4, 4, 6]]}
    path = write_asset(tmp_path / "a.ptex", frames, header)
    with load(path) as a:
        assert a.source_start == 0 and a.actions == [] and a.motifs == () and a.transitions == ()
        assert a.graph_segments == ((0, 2),) and dict(a.features) == {} and a.bake_settings == {}
        p = a.placement(1)
        assert (p.centroid_x, p.centroid_y, p.feet_x, p.feet_y) == (5.0, 7.0, 5.0, 10.0)


def test_empty_asset_round_trips(tmp_path):
    path = write_asset(tmp_path / "a.ptex", [], {"fps": 30, "source_size": [4, 4], "placement": []})
    with load(path) as a:
        assert a.frame_count == 0 and a.graph_segments == ()
        with pytest.raises(FrameIndexError):
            a.frame(0)


def test_unknown_action_lists_known_ones(asset_path):
    with load(asset_path) as a:
        with pytest.raises(UnknownActionError, match="'wave', 'nod'") as e:
            a.action("jump")
        assert isinstance(e.value, KeyError)


@pytest.mark.parametrize("bad", [-1, 6, 1.0, "0", None])
def test_frame_number_out_of_range(asset_path, bad):
    with load(asset_path) as a:
        with pytest.raises(FrameIndexError):
            a.frame(bad)
        with pytest.raises(AssetError):
            a.placement(bad)
    assert issubclass(FrameIndexError, IndexError)


def test_numpy_integer_frame_numbers(asset_path):
    with load(asset_path) as a:
        assert a.frame(np.int64(1)).shape == a.frame(1).shape


# ---------------------------------------------------------------------------
# Validation at load
# ---------------------------------------------------------------------------


def test_missing_file(tmp_path):
    with pytest.raises(AssetError, match="no such asset file"):
        load(tmp_path / "nope.ptex")


def test_directory_is_not_an_asset(tmp_path):
    with pytest.raises(AssetError, match="not a regular file"):
        load(tmp_path)


@pytest.mark.skipif(os.geteuid() == 0, reason="root can read a mode-000 file")
def test_unreadable_file(asset_path):
    asset_path.chmod(0)
    with pytest.raises(AssetError, match="cannot open"):
        load(asset_path)


def test_wrong_magic(asset_path):
    b = bytearray(asset_path.read_bytes())
    b[1:5] = b"JUNK"
    asset_path.write_bytes(bytes(b))
    with pytest.raises(AssetError, match="wrong magic"):
        load(asset_path)


def test_text_file_is_not_an_asset(tmp_path):
    p = tmp_path / "x.ptex"
    p.write_text("hello, this is not an asset at all\n")
    with pytest.raises(AssetError, match="wrong magic"):
        load(p)


def test_newer_format_version(asset_path):
    rewrite(asset_path, version=FORMAT_VERSION + 1)
    with pytest.raises(AssetError, match=f"format version {FORMAT_VERSION + 1} is newer"):
        load(asset_path)


def test_version_zero(asset_path):
    rewrite(asset_path, version=0)
    with pytest.raises(AssetError, match="not a valid version"):
        load(asset_path)


@pytest.mark.parametrize("keep", [0, 5, PREAMBLE_SIZE - 1, PREAMBLE_SIZE + 10])
def test_truncated_in_preamble_or_header(asset_path, keep):
    asset_path.write_bytes(asset_path.read_bytes()[:keep])
    with pytest.raises(AssetError, match="truncated"):
        load(asset_path)


def test_truncated_frame_data(asset_path):
    asset_path.write_bytes(asset_path.read_bytes()[:-7])
    with pytest.raises(AssetError, match="truncated"):
        load(asset_path)


def test_trailing_bytes(asset_path):
    asset_path.write_bytes(asset_path.read_bytes() + b"extra")
    with pytest.raises(AssetError, match="trailing bytes"):
        load(asset_path)


def test_bad_header_checksum(asset_path):
    b = bytearray(asset_path.read_bytes())
    b[PREAMBLE_SIZE + 30] ^= 0x40
    asset_path.write_bytes(bytes(b))
    with pytest.raises(AssetError, match="header checksum mismatch"):
        load(asset_path)


def test_huge_header_length(asset_path):
    b = bytearray(asset_path.read_bytes())
    struct.pack_into("<I", b, 12, 0xFFFFFFF0)
    asset_path.write_bytes(bytes(b))
    with pytest.raises(AssetError, match="header length"):
        load(asset_path)


def test_bad_chunk_checksum_is_found_when_the_frame_is_read(asset_path):
    b = bytearray(asset_path.read_bytes())
    b[-3] ^= 0x01  # inside the last frame's chunk
    asset_path.write_bytes(bytes(b))
    with load(asset_path) as a:  # the header is fine
        a.frame(0)
        with pytest.raises(AssetError, match="frame 5 chunk checksum mismatch"):
            a.frame(5)


def _set_index(h, i, col, value):
    idx = np.frombuffer(h["index"]["bytes"], "<u8").reshape(-1, 3).copy()
    idx[i, col] = value
    h["index"]["bytes"] = idx.tobytes()


@pytest.mark.parametrize("col,value", [(0, 10**9), (1, 10**9), (0, 2**64 - 1)])
def test_index_pointing_outside_the_file(asset_path, col, value):
    rewrite(asset_path, lambda h: _set_index(h, 2, col, value))
    with pytest.raises(AssetError, match="frame 2 chunk .* points outside"):
        load(asset_path)


def test_undecodable_chunk(asset_path):
    _, header, data = split(asset_path)
    idx = np.frombuffer(header["index"]["bytes"], "<u8").reshape(-1, 3)
    off, length = int(idx[1, 0]), int(idx[1, 1])
    garbage = bytes(range(256)) * (length // 256 + 1)
    new = data[:off] + garbage[:length] + data[off + length :]
    rewrite(asset_path, lambda h: _set_index(h, 1, 2, zlib.crc32(garbage[:length])), data=new)
    with load(asset_path) as a:
        with pytest.raises(AssetError, match="frame 1 chunk cannot be decoded as png"):
            a.frame(1)


def test_placement_size_not_matching_the_decoded_crop(asset_path):
    def grow(h):
        pl = np.frombuffer(h["placement"]["bytes"], "<i4").reshape(-1, 4).copy()
        pl[0, 2] += 1
        h["placement"]["bytes"] = pl.tobytes()

    rewrite(asset_path, grow)
    with load(asset_path) as a:
        with pytest.raises(AssetError, match="frame 0 .*placement says 7x10"):
            a.frame(0)
        a.frame(1)


def test_chunk_for_an_empty_placement(asset_path):
    def empty(h):
        pl = np.frombuffer(h["placement"]["bytes"], "<i4").reshape(-1, 4).copy()
        pl[0, 2:] = 0
        h["placement"]["bytes"] = pl.tobytes()

    rewrite(asset_path, empty)
    with pytest.raises(AssetError, match="frame 0: chunk length"):
        load(asset_path)


def _blob_set(field, fn):
    def mutate(h):
        blob = h[field]
        arr = np.frombuffer(blob["bytes"], blob["dtype"]).reshape(blob["shape"]).copy()
        arr = fn(arr)
        h[field] = {"dtype": arr.dtype.str, "shape": list(arr.shape), "bytes": arr.tobytes()}

    return mutate


BAD_HEADERS = {
    "frame count vs placement": (lambda h: h.update(frame_count=5), r"index: shape \(6, 3\), expected \(5, 3\)"),
    "placement rows": (_blob_set("placement", lambda a: a[:5]), r"placement: shape \(5, 4\), expected \(6, 4\)"),
    "anchors dtype": (_blob_set("anchors", lambda a: a.astype("<i4")), "anchors: dtype '<i4', expected '<f4'"),
    "anchors dtype float64": (_blob_set("anchors", lambda a: a.astype("<f8")), "dtype '<f8' is not one of"),
    "blob dtype not whitelisted": (
        lambda h: h["placement"].update(dtype="O"),
        "dtype 'O' is not one of",
    ),
    "blob size": (lambda h: h["anchors"].update(bytes=b"\0" * 5), "needs 96 bytes, blob holds 5"),
    "blob shape type": (lambda h: h["anchors"].update(shape="6,4"), "anchors.shape: expected a list"),
    "feature length": (lambda h: h["features"].update(area={"dtype": "<f4", "shape": [2], "bytes": b"\0" * 8}),
                       r"features\['area'\]: shape \(2,\)"),
    "fps type": (lambda h: h.update(fps="fast"), "fps: expected a number, got str"),
    "fps zero": (lambda h: h.update(fps=0.0), "fps: 0.0 must be > 0"),
    "fps nan": (lambda h: h.update(fps=float("nan")), "fps: nan is not finite"),
    "fps huge": (lambda h: h.update(fps=1e300), "fps: 1e[+]300 is outside 0.001 to 1000"),
    "fps tiny": (lambda h: h.update(fps=5e-324), "fps: .* is outside 0.001 to 1000"),
    "fps bool": (lambda h: h.update(frame_count=True), "frame_count: expected an integer, got bool"),
    "source size": (lambda h: h.update(source_size=[64]), r"source_size: expected \[width, height\]"),
    "missing field": (lambda h: h.pop("placement"), "missing key 'placement'"),
    "unknown field": (lambda h: h.update(fsp=25), "unknown key 'fsp'"),
    "encoding": (lambda h: h.update(encoding="gif"), "encoding: 'gif' is not an encoding"),
    "motif occurrence past the end": (
        lambda h: h["motifs"][0].update(occurrences=[[0, 2], [5, 7]]),
        r"motifs\[0\].occurrences\[1\]\[1\]: 7 is above the maximum 6",
    ),
    "motif occurrence reversed": (
        lambda h: h["motifs"][0].update(occurrences=[[2, 2]]),
        "start 2 must be < end 2",
    ),
    "duplicate motif id": (lambda h: h["motifs"][1].update(id=0), "motif id 0 appears twice"),
    "action's motif missing": (lambda h: h["actions"][1].update(motif=3), "motif 3 is not in motifs"),
    "duplicate action": (lambda h: h["actions"][1].update(name="wave"), "action 'wave' appears twice"),
    "transition target": (lambda h: h["transitions"][0].update(to=6), r"transitions\[0\].to: 6 is above the maximum 5"),
    "transition source": (lambda h: h["transitions"][0].update(**{"from": -1}), "below the minimum 0"),
    "transition kind": (lambda h: h["transitions"][0].update(kind="jump"), "'jump' is not one of"),
    "transition cost": (lambda h: h["transitions"][0].update(cost=float("inf")), "cost: inf is not finite"),
    "transition lines shape": (
        lambda h: h["transitions"][0].update(lines={"dtype": "<f4", "shape": [7], "bytes": b"\0" * 28}),
        r"lines: shape \(7,\)",
    ),
    "transition lines width": (
        lambda h: h["transitions"][0].update(lines={"dtype": "<f4", "shape": [3, 7], "bytes": b"\0" * 84}),
        r"transitions\[0\]\.lines: shape \(3, 7\), expected \(3, 8\)",
    ),
    "graph segment": (lambda h: h["graph"].update(segments=[[0, 99]]), "graph.segments"),
    "bake not a map": (lambda h: h.update(bake=[1, 2]), "bake: expected a map"),
    "too deep": (lambda h: h["bake"].update(deep=[[[[[[[[[[[[[[1]]]]]]]]]]]]]]), "nested deeper than"),
    "bake nested byte key": (lambda h: h["bake"].update(nested={b"k": 1}), "key that is not a string"),
}


@pytest.mark.parametrize("case", list(BAD_HEADERS))
def test_inconsistent_or_badly_typed_header(asset_path, case):
    mutate, message = BAD_HEADERS[case]
    rewrite(asset_path, mutate)
    with pytest.raises(AssetError, match=message):
        load(asset_path)


def test_hostile_msgpack_lengths_do_not_allocate(asset_path):
    # A map claiming 2**32-1 entries, an array claiming 2**32-1 items, a bin claiming 4 GB.
    for blob in (b"\xdf\xff\xff\xff\xff", b"\xdd\xff\xff\xff\xff", b"\xc6\xff\xff\xff\xff" + b"x" * 20):
        asset_path.write_bytes(struct.pack("<8sIII", MAGIC, FORMAT_VERSION, len(blob), zlib.crc32(blob)) + blob)
        with pytest.raises(AssetError, match="not valid msgpack"):
            load(asset_path)


def test_a_header_of_countless_empty_maps_is_refused_before_it_fills_memory(asset_path):
    import tracemalloc

    n = 1 << 22  # 4 MiB of file: one array of 4 million one-byte empty maps (about 300 MB as dicts)
    blob = b"\xdd" + struct.pack(">I", n) + b"\x80" * n
    asset_path.write_bytes(struct.pack("<8sIII", MAGIC, FORMAT_VERSION, len(blob), zlib.crc32(blob)) + blob)
    tracemalloc.start()
    try:
        with pytest.raises(AssetError, match="maps and lists for its"):
            load(asset_path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 60 * 2**20, peak  # the file's 4 MiB twice over, and a sixteenth of the maps


def test_hostile_msgpack_nesting(asset_path):
    blob = b"\x91" * 100_000 + b"\x90"
    asset_path.write_bytes(struct.pack("<8sIII", MAGIC, FORMAT_VERSION, len(blob), zlib.crc32(blob)) + blob)
    with pytest.raises(AssetError, match="not valid msgpack|nested deeper"):
        load(asset_path)


def test_header_that_is_not_a_map(asset_path):
    rewrite(asset_path)
    blob = msgpack.packb([1, 2, 3])
    asset_path.write_bytes(struct.pack("<8sIII", MAGIC, FORMAT_VERSION, len(blob), zlib.crc32(blob)) + blob)
    with pytest.raises(AssetError, match="expected a map"):
        load(asset_path)


def test_load_argument_checks(asset_path):
    with pytest.raises(AssetError, match="cache_frames must be"):
        load(asset_path, cache_frames=-1)
    with pytest.raises(AssetError, match="needs cache_frames > readahead"):
        load(asset_path, cache_frames=2, readahead=2)


# ---------------------------------------------------------------------------
# Validation at write time
# ---------------------------------------------------------------------------


WRITE_ERRORS = {
    "missing fps": (lambda h: h.pop("fps"), "missing key 'fps'"),
    "unknown key": (lambda h: h.update(colour="red"), "unknown key 'colour'"),
    "placement rows": (lambda h: h.update(placement=h["placement"][:4]), r"shape \(4, 4\), expected \(6, 4\)"),
    "placement w,h vs crop": (
        lambda h: h["placement"].__setitem__((2, 2), 99),
        "frame 2 is 6x12 but placement w, h is 99x12",
    ),
    "placement floats": (lambda h: h.update(placement=h["placement"] + 0.5), "expected integers"),
    "anchors shape": (lambda h: h.update(anchors=np.zeros((6, 3))), r"anchors: shape \(6, 3\)"),
    "anchors nan on a non-empty frame": (lambda h: h["anchors"].__setitem__((0, 0), np.nan), "frame 0 has a non-finite"),
    "feature length": (lambda h: h["features"].update(area=np.zeros(5)), r"shape \(5,\), expected \(6,\)"),
    "transition out of range": (lambda h: h["transitions"][0].update(to=6), "above the maximum 5"),
    "lines shape": (lambda h: h["transitions"][0].update(lines=[[1, 2, 3]]), r"shape \(1, 3\), expected \(1, 8\)"),
    "lines ragged": (lambda h: h["transitions"][0].update(lines=[[1, 2, 3], [1]]), "lines"),
    "bad kind": (lambda h: h["transitions"][1].update(kind=None), "kind"),
    "action unknown motif": (lambda h: h["actions"].append({"name": "hop", "motif": 42}), "motif 42 is not in motifs"),
    "bake not storable": (lambda h: h["bake"].update(fn=print), "cannot store a builtin_function_or_method"),
    "bake non-string key": (lambda h: h["bake"].update({1: 2}), "bake: expected a map with string keys"),
}


@pytest.mark.parametrize("case", list(WRITE_ERRORS))
def test_writer_refuses_a_malformed_header_before_writing(tmp_path, case):
    target = tmp_path / "a.ptex"
    frames = make_frames()
    mutate, message = WRITE_ERRORS[case]
    with AssetWriter(target, "png") as w:
        for f in frames:
            w.add_frame(f)
        header = make_header(frames)
        mutate(header)
        with pytest.raises(AssetError, match=message):
            w.finish(header)
        assert not target.exists()
        w.finish(make_header(frames))  # the writer stays usable for a corrected header
    assert load(target).frame_count == 6
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.ptex"]


@pytest.mark.parametrize(
    "frame,message",
    [
        (np.zeros((4, 4, 3), np.uint8), "uint8 \\(h, w, 4\\) RGBA"),
        (np.zeros((4, 4, 4), np.float32), "uint8 \\(h, w, 4\\) RGBA"),
        ([[1, 2]], "got list"),
        (np.zeros((0, 4, 4), np.uint8), "use \\(0, 0, 4\\) for an empty frame"),
    ],
)
def test_add_frame_refuses_bad_arrays(tmp_path, frame, message):
    with AssetWriter(tmp_path / "a.ptex") as w:
        with pytest.raises(AssetError, match=message):
            w.add_frame(frame)


def test_writer_argument_checks(tmp_path):
    with pytest.raises(AssetError, match="unknown frame encoding 'gif'"):
        AssetWriter(tmp_path / "a.ptex", "gif")
    with pytest.raises(AssetError, match="lossless and takes no quality"):
        AssetWriter(tmp_path / "a.ptex", "png", quality=50)
    with pytest.raises(AssetError, match="quality must be"):
        AssetWriter(tmp_path / "a.ptex", "jpeg", quality=0)
    with pytest.raises(AssetError, match="does not exist"):
        AssetWriter(tmp_path / "no" / "a.ptex")
    with pytest.raises(AssetError, match="is a directory"):
        AssetWriter(tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_writer_refuses_work_after_finish(tmp_path):
    with AssetWriter(tmp_path / "a.ptex", "png") as w:
        w.finish({"fps": 1, "source_size": [1, 1], "placement": []})
        with pytest.raises(AssetError, match="already finished"):
            w.add_frame(person_crop(4, 4, 0))


def test_a_writer_given_no_encoding_writes_the_default_one(tmp_path):
    from peopletex.asset_format import DEFAULT_ENCODING

    frames = make_frames()
    with AssetWriter(tmp_path / "plain.ptex") as w:  # no encoding named
        for f in frames:
            w.add_frame(f)
        w.finish(make_header(frames))
    named = write_asset(tmp_path / "named.ptex", frames, encoding=DEFAULT_ENCODING)
    assert (tmp_path / "plain.ptex").read_bytes() == named.read_bytes()
    a = load(tmp_path / "plain.ptex")
    assert a.encoding == DEFAULT_ENCODING and DEFAULT_ENCODING in ENCODINGS
    for i, f in enumerate(frames):
        assert a.frame(i).shape == f.shape


# ---------------------------------------------------------------------------
# Headers given as the value types
# ---------------------------------------------------------------------------


def typed_header(frames: list[np.ndarray]) -> dict:
    """make_header's header, with a pose, its motifs, actions, transitions, pose and placement given as
    the value types the reader returns (the anchors inside the Placement rows)."""
    h = make_header(frames)
    motifs = [Motif(m["id"], m["length"], tuple(tuple(r) for r in m["occurrences"])) for m in h["motifs"]]
    by_id = {m.id: m for m in motifs}
    h["motifs"] = motifs
    h["actions"] = [Action(a["name"], a["motif"], by_id[a["motif"]].occurrences) for a in h["actions"]]
    h["transitions"] = [Transition(t["from"], t["to"], t["cost"], t["motif"], t["kind"], t["lines"])
                        for t in h["transitions"]]
    h["pose"] = PoseTrack(**_pose(len(frames)))
    h["placement"] = [Placement(*map(int, p), *map(float, a)) for p, a in zip(h["placement"], h.pop("anchors"))]
    return h


def finish_error(path: Path, frames: list[np.ndarray], header: dict) -> str:
    """The message of the AssetError that finish(header) raises (nothing is written)."""
    with AssetWriter(path, "png") as w:
        for f in frames:
            w.add_frame(f)
        with pytest.raises(AssetError) as info:
            w.finish(header)
    assert not path.exists()
    return str(info.value)


def test_a_header_of_value_types_writes_the_file_of_the_same_header_as_maps(tmp_path):
    frames = make_frames()
    maps = make_header(frames)
    maps["pose"] = _pose(len(frames))
    typed = typed_header(frames)
    assert isinstance(typed["motifs"][0], Motif) and isinstance(typed["placement"][0], Placement)
    a = write_asset(tmp_path / "maps.ptex", frames, maps)
    b = write_asset(tmp_path / "typed.ptex", frames, typed)
    assert a.read_bytes() == b.read_bytes()
    mixed = dict(typed, motifs=[typed["motifs"][0], maps["motifs"][1]],
                 transitions=[maps["transitions"][0], typed["transitions"][1]])
    assert write_asset(tmp_path / "mixed.ptex", frames, mixed).read_bytes() == a.read_bytes()


def test_an_asset_written_from_what_load_returns_is_the_same_file(tmp_path):
    frames = make_frames()
    header = make_header(frames)
    header["pose"] = _pose(len(frames))
    first = write_asset(tmp_path / "a.ptex", frames, header)
    with load(first) as a:
        again = {
            "fps": a.fps, "source_size": a.source_size, "source_start": a.source_start,
            "placement": [a.placement(i) for i in range(len(a))], "features": dict(a.features), "pose": a.pose,
            "motifs": a.motifs, "actions": [a.action(name) for name in a.actions], "transitions": a.transitions,
            "graph": {"segments": a.graph_segments}, "bake": a.bake_settings,
        }
        second = write_asset(tmp_path / "b.ptex", [a.frame(i) for i in range(len(a))], again)
    assert second.read_bytes() == first.read_bytes()


# Each case: a change to typed_header's header, the same change to make_header's maps (None where
# the maps have no such form), and the message, which names the field.
TYPED_ERRORS = {
    "motif id not an integer": (
        lambda h: h["motifs"].__setitem__(0, h["motifs"][0]._replace(id="0")),
        lambda h: h["motifs"][0].update(id="0"),
        r"header field motifs\[0\]\.id: expected an integer, got str",
    ),
    "motif range backwards": (
        lambda h: h["motifs"].__setitem__(1, h["motifs"][1]._replace(occurrences=((3, 2),))),
        lambda h: h["motifs"][1].update(occurrences=[[3, 2]]),
        r"header field motifs\[1\]\.occurrences\[0\]: start 3 must be < end 2",
    ),
    "action name empty": (
        lambda h: h["actions"].__setitem__(1, h["actions"][1]._replace(name="")),
        lambda h: h["actions"][1].update(name=""),
        r"header field actions\[1\]\.name: expected a non-empty string, got str",
    ),
    "action of an unknown motif": (
        lambda h: h["actions"].append(Action("hop", 42, ())),
        lambda h: h["actions"].append({"name": "hop", "motif": 42}),
        r"header field actions\[2\]\.motif: motif 42 is not in motifs",
    ),
    "transition from a float": (
        lambda h: h["transitions"].__setitem__(0, h["transitions"][0]._replace(src=1.5)),
        lambda h: h["transitions"][0].update({"from": 1.5}),
        r"header field transitions\[0\]\.from: expected an integer, got float",
    ),
    "transition kind": (
        lambda h: h["transitions"].__setitem__(1, h["transitions"][1]._replace(kind="jump")),
        lambda h: h["transitions"][1].update(kind="jump"),
        r"header field transitions\[1\]\.kind: 'jump' is not one of",
    ),
    "transition lines": (
        lambda h: h["transitions"].__setitem__(0, h["transitions"][0]._replace(lines=[[1, 2, 3]])),
        lambda h: h["transitions"][0].update(lines=[[1, 2, 3]]),
        r"header field transitions\[0\]\.lines: shape \(1, 3\), expected \(1, 8\)",
    ),
    "pose landmarks": (
        lambda h: h.update(pose=h["pose"]._replace(landmarks=h["pose"].landmarks[:, :30])),
        lambda h: h["pose"].update(landmarks=h["pose"]["landmarks"][:, :30]),
        r"header field pose\.landmarks: shape \(6, 30, 3\)",
    ),
    "pose presence": (
        lambda h: h.update(pose=h["pose"]._replace(presence="high")),
        lambda h: h["pose"].update(presence="high"),
        r"header field pose\.presence: expected numbers",
    ),
    "placement x a float": (
        lambda h: h["placement"].__setitem__(0, h["placement"][0]._replace(x=2.5)),
        lambda h: h.update(placement=h["placement"] + 0.5),
        r"header field placement: expected integers, got dtype float64",
    ),
    "placement rows of two kinds": (
        lambda h: h["placement"].__setitem__(1, list(h["placement"][1][:4])),
        None,
        r"header field placement\[1\]: expected a Placement like the other rows, got list",
    ),
    "placement rows and anchors": (
        lambda h: h.update(anchors=np.zeros((6, 4), np.float32)),
        None,
        r"header field anchors: placement is given as Placement rows, which hold the anchors",
    ),
    "action occurrences not its motif's": (
        lambda h: h["actions"].__setitem__(0, h["actions"][0]._replace(occurrences=((0, 2),))),
        None,
        r"header field actions\[0\]\.occurrences: are not those of motif 0",
    ),
}


@pytest.mark.parametrize("case", list(TYPED_ERRORS))
def test_a_bad_value_type_fails_naming_its_field_as_its_map_does(tmp_path, case):
    change_typed, change_maps, message = TYPED_ERRORS[case]
    frames = make_frames()
    typed = typed_header(frames)
    change_typed(typed)
    got = finish_error(tmp_path / "a.ptex", frames, typed)
    assert re.match(message, got), got
    if change_maps is not None:
        maps = make_header(frames)
        maps["pose"] = _pose(len(frames))
        change_maps(maps)
        assert finish_error(tmp_path / "a.ptex", frames, maps) == got


# ---------------------------------------------------------------------------
# Atomic writes
# ---------------------------------------------------------------------------


def _previous(tmp_path) -> tuple[Path, bytes]:
    target = write_asset(tmp_path / "a.ptex")
    return target, target.read_bytes()


def test_exception_mid_bake_leaves_previous_file_and_no_temps(tmp_path):
    target, before = _previous(tmp_path)
    with pytest.raises(RuntimeError, match="boom"):
        with AssetWriter(target, "png") as w:
            w.add_frame(person_crop(8, 8, 1))
            # the spool beside the target: opened there, and on POSIX unlinked at once (no name a kill could leave)
            assert len(list(tmp_path.iterdir())) == (1 if os.name == "posix" else 2)
            raise RuntimeError("boom")
    assert target.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["a.ptex"]


def test_leaving_without_finish_writes_nothing(tmp_path):
    target, before = _previous(tmp_path)
    with AssetWriter(target, "png") as w:
        w.add_frame(person_crop(8, 8, 1))
    assert target.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["a.ptex"]
    new = tmp_path / "b.ptex"
    with AssetWriter(new) as w:
        w.add_frame(person_crop(8, 8, 1))
    assert not new.exists()


def test_abandoned_writer_is_cleaned_up_when_collected(tmp_path):
    import gc

    w = AssetWriter(tmp_path / "a.ptex")
    w.add_frame(person_crop(8, 8, 1))
    del w
    gc.collect()
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("victim", ["replace", "fsync"])
def test_failure_inside_finish_leaves_previous_file(tmp_path, monkeypatch, victim):
    target, before = _previous(tmp_path)
    frames = make_frames()

    def fail(*args, **kwargs):
        raise OSError(28, "No space left on device")

    with pytest.raises(AssetError, match="No space left on device"):
        with AssetWriter(target, "png") as w:
            for f in frames:
                w.add_frame(f)
            monkeypatch.setattr(os, victim, fail)
            w.finish(make_header(frames))
    monkeypatch.undo()
    assert target.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["a.ptex"]


def test_frames_are_spooled_to_disk_as_they_are_added(tmp_path):
    noisy = np.random.default_rng(0).integers(0, 256, (64, 64, 4), dtype=np.uint8)
    with AssetWriter(tmp_path / "a.ptex", "png") as w:
        sizes = []
        for _ in range(6):
            w.add_frame(noisy)
            sizes.append(os.fstat(w._spool.fileno()).st_size)  # on POSIX the spool has no name
        assert sizes[-1] > sizes[0] and sizes[-1] > 3 * 16384  # not held in memory
        assert not hasattr(w, "_frames")


def test_replacing_the_file_does_not_disturb_an_open_asset(tmp_path):
    frames = make_frames()
    target = write_asset(tmp_path / "a.ptex", frames)
    with load(target, cache_frames=0) as old:
        other = [person_crop(5, 5, 9)]
        write_asset(target, other, {"fps": 1, "source_size": [5, 5], "placement": [[0, 0, 5, 5]]})
        np.testing.assert_array_equal(old.frame(4), frames[4])  # still the old inode
    assert load(target).frame_count == 1


# ---------------------------------------------------------------------------
# Cache, read-ahead, threads
# ---------------------------------------------------------------------------


def test_lru_cache_is_bounded(tmp_path):
    frames = [person_crop(6, 4, i) for i in range(10)]
    header = {"fps": 1, "source_size": [8, 8], "placement": [[0, 0, 4, 6]] * 10}
    path = write_asset(tmp_path / "a.ptex", frames, header)
    with load(path, cache_frames=3) as a:
        for i in range(10):
            a.frame(i)
        info = a.cache_info()
        assert info["size"] == 3 and info["misses"] == 10 and info["hits"] == 0
        a.frame(9)
        a.frame(7)  # 7, 8, 9 are cached
        assert a.cache_info()["hits"] == 2
        a.frame(0)  # evicts 8, the least recently used
        a.frame(8)
        assert a.cache_info()["misses"] == 12 and a.cache_info()["size"] == 3
        assert a.frame(3) is not a.frame(0) and a.frame(0) is a.frame(0)
    with load(path, cache_frames=0) as a:
        a.frame(1)
        a.frame(1)
        assert a.cache_info()["size"] == 0 and a.cache_info()["misses"] == 2


def _readahead(asset):
    """The asset's read-ahead worker (asset_format/frame_store.py's ``_ReadAhead``), which the
    reader keeps private: these tests wait on it and watch its thread."""
    worker = asset._readahead
    assert worker is not None, "the asset was loaded without read-ahead"
    return worker


def test_readahead_decodes_the_next_frames_and_close_stops_it(tmp_path):
    frames = [person_crop(6, 4, i) for i in range(10)]
    header = {"fps": 1, "source_size": [8, 8], "placement": [[0, 0, 4, 6]] * 10}
    path = write_asset(tmp_path / "a.ptex", frames, header)
    a = load(path, cache_frames=8, readahead=3)
    names = {t.name for t in threading.enumerate()}
    worker = _readahead(a)
    assert worker.alive and "peopletex-readahead" in names
    a.frame(0)
    assert worker.wait_idle(timeout=30)
    info = a.cache_info()
    assert info["prefetched"] == 3 and info["misses"] == 1
    for i in (1, 2, 3):
        np.testing.assert_array_equal(a.frame(i), frames[i])
    assert a.cache_info()["misses"] == 1  # all three were already decoded
    a.frame(9)  # nothing after the last frame
    assert worker.wait_idle(timeout=30)
    a.close()
    assert not worker.alive and a.closed
    assert "peopletex-readahead" not in {t.name for t in threading.enumerate()}
    a.close()  # twice is fine
    with pytest.raises(AssetError, match="closed"):
        a.frame(0)
    assert a.fps == 1  # header fields stay readable


def test_readahead_of_a_corrupt_frame_raises_when_it_is_read(asset_path):
    b = bytearray(asset_path.read_bytes())
    b[-3] ^= 0x01  # frame 5's chunk
    asset_path.write_bytes(bytes(b))
    with load(asset_path, cache_frames=8, readahead=4) as a:
        a.frame(4)
        assert _readahead(a).wait_idle(timeout=30)
        with pytest.raises(AssetError, match="frame 5 chunk checksum"):
            a.frame(5)


def test_many_threads_read_frames_consistently(tmp_path):
    frames = [person_crop(6 + i % 4, 4 + i % 3, i) for i in range(24)]
    header = {"fps": 1, "source_size": [16, 16],
              "placement": [[0, 0, f.shape[1], f.shape[0]] for f in frames]}
    path = write_asset(tmp_path / "a.ptex", frames, header)
    errors: list[BaseException] = []
    with load(path, cache_frames=5, readahead=2) as a:

        def reader(seed: int) -> None:
            rng = np.random.default_rng(seed)
            try:
                for i in rng.integers(0, len(frames), 150):
                    got = a.frame(int(i))
                    if not np.array_equal(got, frames[i]):
                        raise AssertionError(f"frame {i} differs")
            except BaseException as exc:  # collected and re-raised below
                errors.append(exc)

        threads = [threading.Thread(target=reader, args=(s,)) for s in range(4)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        assert a.cache_info()["size"] <= 5
    assert errors == []


def test_close_while_other_threads_read(tmp_path):
    frames = [person_crop(6, 4, i) for i in range(8)]
    header = {"fps": 1, "source_size": [8, 8], "placement": [[0, 0, 4, 6]] * 8}
    path = write_asset(tmp_path / "a.ptex", frames, header)
    a = load(path, cache_frames=0)
    bad: list[BaseException] = []
    start = threading.Barrier(3)

    def reader():
        start.wait()
        for _ in range(200):
            try:
                a.frame(3)
            except AssetError as exc:
                if "closed" not in str(exc):
                    bad.append(exc)
                return
            except BaseException as exc:
                bad.append(exc)
                return

    ts = [threading.Thread(target=reader) for _ in range(2)]
    for t in ts:
        t.start()
    start.wait()
    a.close()
    for t in ts:
        t.join()
    assert bad == []


# ---------------------------------------------------------------------------
# The optional pose field
# ---------------------------------------------------------------------------


def _pose(n: int, empty=(3,)) -> dict:
    rng = np.random.default_rng(5)
    lm = rng.uniform(0, 50, (n, 33, 3)).astype(np.float32)
    lm[..., 2] = rng.uniform(0, 1, (n, 33))
    presence = np.full(n, 0.99, np.float32)
    for i in empty:
        lm[i] = np.nan
        presence[i] = 0.0
    return {"landmarks": lm, "presence": presence}


def test_pose_round_trips_and_old_assets_have_none(tmp_path):
    frames = make_frames()
    header = make_header(frames)
    header["pose"] = _pose(len(frames))
    with peopletex.load(write_asset(tmp_path / "p.ptex", frames, header)) as a:
        p = a.pose
        assert p.landmarks.shape == (6, 33, 3) and p.landmarks.dtype == np.float32
        np.testing.assert_array_equal(p.landmarks, header["pose"]["landmarks"])
        np.testing.assert_array_equal(p.found, [True, True, True, False, True, True])
        assert not p.landmarks.flags.writeable and p.presence[3] == 0
    with peopletex.load(write_asset(tmp_path / "old.ptex")) as a:
        assert a.pose is None


@pytest.mark.parametrize("change,message", [
    (lambda p: p["landmarks"][1, 4].__setitem__(0, np.nan), "frame 1 is partly NaN"),
    (lambda p: p["landmarks"].__setitem__(3, 1.0), "frame 3 has a pose but no person"),
    (lambda p: p["presence"].__setitem__(0, 1.5), "not a probability"),
    (lambda p: p["landmarks"][0, 0].__setitem__(2, -0.5), "visibility lies outside"),
    (lambda p: p.update(landmarks=p["landmarks"][:, :30]), r"pose.landmarks: shape \(6, 30, 3\)"),
    (lambda p: p.pop("presence"), "missing key 'presence'"),
])
def test_bad_pose_is_refused(tmp_path, change, message):
    frames = make_frames()
    header = make_header(frames)
    header["pose"] = _pose(len(frames))
    change(header["pose"])
    with pytest.raises(AssetError, match=message):
        write_asset(tmp_path / "p.ptex", frames, header)
    assert not (tmp_path / "p.ptex").exists()


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no named pipes on this system")
def test_a_fifo_is_refused_without_waiting_for_a_writer(tmp_path):
    fifo = tmp_path / "f.ptex"
    os.mkfifo(fifo)
    result = {}

    def open_it():
        try:
            load(fifo)
        except AssetError as exc:
            result["error"] = str(exc)

    t = threading.Thread(target=open_it, daemon=True)
    t.start()
    t.join(5)
    assert not t.is_alive(), "opening a FIFO blocked"
    assert "not a regular file" in result["error"]


def test_a_killed_writers_temp_files_are_removed_by_the_next_write(tmp_path):
    import subprocess
    import sys

    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                          text=True, check=True)
    pid = int(dead.stdout)
    stale = [tmp_path / f"a.ptex.tmp-{pid}-x1y2.frames", tmp_path / f"a.ptex.tmp-{pid}-z3w4"]
    live = tmp_path / f"a.ptex.tmp-{os.getpid()}-busy.frames"  # a writer that still runs
    other = tmp_path / "b.ptex.tmp-1-q.frames"  # another asset's
    for p in stale + [live, other]:
        p.write_bytes(b"partial")
    write_asset(tmp_path / "a.ptex")
    assert not any(p.exists() for p in stale)
    assert live.exists() and other.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["a.ptex", live.name, other.name])


def test_the_written_file_keeps_the_old_permissions_or_takes_the_umask(tmp_path):
    path = write_asset(tmp_path / "a.ptex")
    mask = os.umask(0o022)
    os.umask(mask)
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o666 & ~mask
    os.chmod(path, 0o640)
    write_asset(path)
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o640


def test_the_frame_cache_is_bounded_in_bytes(tmp_path, monkeypatch):
    import peopletex.asset_format.frame_store as frame_store

    frames = [person_crop(40, 30, i) for i in range(8)]  # 4,800 decoded bytes each
    header = simple_header(frames)
    path = write_asset(tmp_path / "a.ptex", frames, header)
    monkeypatch.setattr(frame_store, "CACHE_BYTES", 3 * 40 * 30 * 4)
    with load(path, cache_frames=64) as a:
        for i in range(8):
            a.frame(i)
        info = a.cache_info()
        assert info["size"] == 3 and info["bytes"] == 3 * 4800 <= info["budget"]
        a.frame(7)
        assert a.cache_info()["hits"] == 1  # the newest frames are the ones kept
    monkeypatch.setattr(frame_store, "CACHE_BYTES", 1000)
    with load(path, cache_frames=64) as a:
        a.frame(0)
        assert a.cache_info()["size"] == 0  # larger than the whole budget: not kept


@pytest.mark.parametrize("encoding", ["jpeg", "webp", "webp_lossless", "png"])
def test_encoding_a_crop_from_its_planes_gives_the_bytes_of_its_rgba(encoding):
    from peopletex.asset_format import encode_crop, encode_frame
    from peopletex.asset_format.values import _DEFAULT_QUALITY

    rng = np.random.default_rng(5)
    rgba = rng.integers(0, 256, (37, 23, 4), dtype=np.uint8)
    rgba[:10, :, 3] = 0  # a transparent band, which the lossy coders fill first
    rgba[20:, 5:9, 3] = 255
    q = _DEFAULT_QUALITY[encoding]
    bgr = np.ascontiguousarray(rgba[..., 2::-1])
    assert encode_crop(encoding, q, bgr, rgba[..., 3]) == encode_frame(encoding, q, rgba)
    empty = encode_crop(encoding, q, np.zeros((0, 0, 3), np.uint8), np.zeros((0, 0), np.uint8))
    assert empty == (b"", (0, 0))


@pytest.mark.parametrize("encoding", ["jpeg", "webp", "webp_lossless", "png"])
def test_a_one_pixel_crop_encodes_and_decodes(encoding):
    from peopletex.asset_format import encode_frame
    from peopletex.asset_format.image_codecs import _decode
    from peopletex.asset_format.values import _DEFAULT_QUALITY

    for alpha in (0, 200):  # OpenCV takes a 1x1 array for a scalar; the fill must not
        rgba = np.array([[[10, 120, 230, alpha]]], np.uint8)
        chunk, size = encode_frame(encoding, _DEFAULT_QUALITY[encoding], rgba)
        back = _decode(encoding, chunk, *size)
        assert size == (1, 1) and back.shape == (1, 1, 4) and back[0, 0, 3] == alpha


@pytest.mark.parametrize("encoding", ["jpeg", "webp", "webp_lossless", "png"])
def test_a_wholly_opaque_crop_reads_back(encoding, tmp_path):
    # libwebp writes no alpha plane when every pixel is opaque; the reader takes that as alpha 255
    from peopletex.asset_format import encode_frame
    from peopletex.asset_format.image_codecs import _decode
    from peopletex.asset_format.values import _DEFAULT_QUALITY

    rgba = np.full((6, 5, 4), 255, np.uint8)
    rgba[..., :3] = (10, 120, 230)
    chunk, size = encode_frame(encoding, _DEFAULT_QUALITY[encoding], rgba)
    back = _decode(encoding, chunk, *size)
    assert back.shape == (6, 5, 4) and (back[..., 3] == 255).all()
    assert np.abs(back[..., :3].astype(int) - (10, 120, 230)).max() <= 4


def test_the_transparent_fill_is_the_block_means_scaled_up():
    """The lossy coders' fill of transparent pixels, against its plain computation: visible pixels
    untouched, the others within a level of the reference (OpenCV's bilinear works in fixed point)."""
    from reference_frame_pass import fill_transparent_reference

    from peopletex.asset_format.image_codecs import _fill_transparent

    rng = np.random.default_rng(3)
    for _ in range(200):
        h, w = int(rng.integers(1, 60)), int(rng.integers(1, 60))
        rgb = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
        alpha = np.zeros((h, w), np.uint8)
        for _ in range(rng.integers(0, 4)):
            y, x = int(rng.integers(0, h)), int(rng.integers(0, w))
            alpha[y : y + int(rng.integers(1, 30)), x : x + int(rng.integers(1, 30))] = rng.integers(1, 256)
        got = _fill_transparent(rgb, alpha)
        ref = fill_transparent_reference(rgb, alpha)
        assert got.shape == rgb.shape and got.dtype == np.uint8
        assert np.array_equal(got[alpha > 0], rgb[alpha > 0])
        assert np.abs(got.astype(int) - ref).max() <= 1


@pytest.mark.parametrize("wrap", [lambda x: [x], lambda x: (x,), lambda x: {"k": x}, lambda x: {"k": [x, np.zeros(2)]}])
def test_nesting_is_refused_one_level_past_the_limit_and_not_before(wrap):
    from peopletex.asset_format.schema import _check_depth
    from peopletex.asset_format.values import MAX_DEPTH

    def nested(levels):
        x = 1.5
        for _ in range(levels):
            x = wrap(x)
        return x

    per = 2 if isinstance(wrap(1), dict) and isinstance(wrap(1)["k"], list) else 1  # a map and a list a level
    _check_depth(nested(MAX_DEPTH // per), "w")
    with pytest.raises(AssetError, match="nested deeper than"):
        _check_depth(nested(MAX_DEPTH // per + 1), "w")
    with pytest.raises(AssetError, match="key that is not a string"):
        _check_depth([[{"a": {3: 1}}]], "w", string_keys=True)


# ---------------------------------------------------------------------------
# Line ids: what each morph line of a transition is
# ---------------------------------------------------------------------------


def id_header(frames: list[np.ndarray]) -> dict:
    """make_header's header with the box features, a pose, a bone line and line ids on every
    transition, and a mirrored join of two box edges."""
    h = make_header(frames)
    n = len(frames)
    for k in ("bbox_x", "bbox_y", "bbox_w", "bbox_h"):
        h["features"][k] = np.arange(n, dtype=np.float32) + 3
    h["pose"] = _pose(n)
    h["transitions"][0].update(lines=[[0, 0, 0, 9, 1, 1, 1, 9], [0, 1, 2, 3, 4, 5, 6, 7]], line_ids=[3, 105])
    h["transitions"][1].update(line_ids=[])
    h["transitions"].append({"from": 2, "to": 2, "cost": 0.5, "motif": -1, "kind": "mirror",
                             "lines": np.zeros((2, 8), np.float32), "line_ids": np.array([0, 2], np.int32)})
    return h


def test_line_ids_round_trip_and_assets_without_them_load_with_none(tmp_path):
    from peopletex.asset_format import BONES, LINE_BONE, LINE_EDGES, LINE_IDS

    assert LINE_EDGES == ("left", "right", "top", "bottom") and LINE_BONE == 100 and len(BONES) == 12
    assert LINE_IDS == {0, 1, 2, 3} | {100 + i for i in range(12)}
    frames = make_frames()
    with load(write_asset(tmp_path / "a.ptex", frames, id_header(frames))) as a:
        t0, t1, t2 = a.transitions
        assert t0.line_ids.tolist() == [3, 105] and t0.line_ids.dtype == np.int32
        assert t1.line_ids.shape == (0,) and t2.line_ids.tolist() == [0, 2] and t2.kind == "mirror"
        with pytest.raises(ValueError):
            t0.line_ids[0] = 1  # read-only, as every array the reader returns
        # what load returns writes the same file back
        again = write_asset(tmp_path / "b.ptex", [a.frame(i) for i in range(len(a))],
                            dict(id_header(frames), transitions=list(a.transitions)))
    assert again.read_bytes() == (tmp_path / "a.ptex").read_bytes()
    with load(write_asset(tmp_path / "old.ptex")) as a:  # written without line ids: an older asset
        assert all(t.line_ids is None for t in a.transitions)
        assert "line_ids" not in split(tmp_path / "old.ptex")[1]["transitions"][0]


LINE_ID_ERRORS = {
    "fewer ids than lines": (lambda h: h["transitions"][0].update(line_ids=[3]),
                             r"transitions\[0\]\.line_ids: shape \(1,\): expected one id per line, \(2,\)"),
    "more ids than lines": (lambda h: h["transitions"][1].update(line_ids=[0]),
                            r"transitions\[1\]\.line_ids: shape \(1,\): expected one id per line, \(0,\)"),
    "an unknown id": (lambda h: h["transitions"][0].update(line_ids=[3, 4]),
                      r"transitions\[0\]\.line_ids: 4 is not a line id \(0 to 3: the box's left, right, top, "
                      r"bottom edge; 100 to 111: a bone\)"),
    "a bone past the list": (lambda h: h["transitions"][0].update(line_ids=[3, 112]), "112 is not a line id"),
    "a negative id": (lambda h: h["transitions"][0].update(line_ids=[-1, 3]), "-1 is not a line id"),
    "an id twice": (lambda h: h["transitions"][0].update(line_ids=[3, 3]), "line id 3 appears twice"),
    "a bone in a mirrored join": (lambda h: h["transitions"][2].update(line_ids=[0, 101]),
                                  r"transitions\[2\]\.line_ids: 101 is a bone: a mirrored join's lines are box "
                                  r"edges only"),
    "float ids": (lambda h: h["transitions"][0].update(line_ids=[3.0, 105.0]), "line_ids: expected integers"),
    "a box edge without the box": (lambda h: h["features"].pop("bbox_w"),
                                   r"transitions\[0\]\.line_ids: 3 is the box's bottom edge, but features has no "
                                   r"'bbox_w'"),
    "a bone without a pose": (lambda h: h.pop("pose"),
                              r"transitions\[0\]\.line_ids: 105 is a bone, but the header has no pose"),
}


@pytest.mark.parametrize("case", list(LINE_ID_ERRORS))
def test_bad_line_ids_are_refused_when_written_and_when_read(tmp_path, case):
    mutate, message = LINE_ID_ERRORS[case]
    frames = make_frames()
    header = id_header(frames)
    mutate(header)
    assert re.search(message, finish_error(tmp_path / "w.ptex", frames, header))
    # the same header in a file (written as it was, then changed): the reader words it alike
    path = write_asset(tmp_path / "r.ptex", frames, id_header(frames))

    def change(h):
        good = id_header(frames)
        mutate(good)
        for t, g in zip(h["transitions"], good["transitions"]):
            ids = np.asarray(g["line_ids"])
            ids = ids.astype(np.int32) if ids.dtype.kind in "iu" or ids.size == 0 else ids.astype("<f4")
            t["line_ids"] = {"dtype": ids.dtype.str, "shape": list(ids.shape), "bytes": ids.tobytes()}
        for k in list(h["features"]):
            if k not in good["features"]:
                del h["features"][k]
        if "pose" not in good:
            del h["pose"]

    rewrite(path, change)
    with pytest.raises(AssetError, match=message if "expected integers" not in message else "dtype '<f4', expected '<i4'"):
        load(path)


STORED_ID_VARIANTS = {
    "as written": lambda t: None,
    "ids of another dtype": lambda t: t["line_ids"].update(dtype="<u4"),
    "ids of two dimensions": lambda t: t["line_ids"].update(shape=[1, 2]),
    "a short id blob": lambda t: t["line_ids"].update(bytes=b"\0" * 7),
    "an unknown id": lambda t: t["line_ids"].update(bytes=struct.pack("<2i", 3, 7)),
    "an id twice": lambda t: t["line_ids"].update(bytes=struct.pack("<2i", 3, 3)),
    "one id for two lines": lambda t: t["line_ids"].update(shape=[1], bytes=struct.pack("<i", 3)),
    "ids not a blob": lambda t: t.update(line_ids=[3, 105]),
}


@pytest.mark.parametrize("variant", sorted(STORED_ID_VARIANTS))
def test_stored_line_ids_read_as_the_schema_has_always_read_them(tmp_path, variant):
    frames = make_frames()
    path = rewrite(write_asset(tmp_path / "a.ptex", frames, id_header(frames)),
                   lambda h: STORED_ID_VARIANTS[variant](h["transitions"][0]))
    assert _read_outcome(path, True) == VARIANT_OUTCOMES[f"stored line ids: {variant}"]


WRITTEN_ID_VARIANTS = {
    "int32 ids": lambda t: t.update(lines=np.array(t["lines"], np.float32), line_ids=np.array(t["line_ids"], np.int32)),
    "listed ids": lambda t: t.update(lines=np.array(t["lines"], np.float32)),
    "int64 ids": lambda t: t.update(lines=np.array(t["lines"], np.float32), line_ids=np.array(t["line_ids"], np.int64)),
    "an unknown id": lambda t: t.update(lines=np.array(t["lines"], np.float32), line_ids=np.array([3, 9], np.int32)),
}


@pytest.mark.parametrize("variant", sorted(WRITTEN_ID_VARIANTS))
def test_written_line_ids_are_stored_as_the_schema_has_always_stored_them(tmp_path, variant):
    frames = make_frames()
    header = id_header(frames)
    WRITTEN_ID_VARIANTS[variant](header["transitions"][0])
    assert _written_outcome(tmp_path / "a.ptex", frames, header) == VARIANT_OUTCOMES[f"written line ids: {variant}"]


def test_transition_kinds_are_one_enum_from_the_writer_to_the_reader(tmp_path):
    """A kind given as the enum or as its string is stored as the string and read back as the
    enum member; the file's bytes are the same either way."""
    assert [k.value for k in TransitionKind] == ["fork", "exit", "mirror"]
    assert TransitionKind.MIRROR == "mirror" and str(TransitionKind.EXIT) == "exit"
    assert f"{TransitionKind.FORK}" == "fork"
    files = []
    for name, kinds in (("strings", ("fork", "exit")), ("enum", (TransitionKind.FORK, TransitionKind.EXIT))):
        frames = make_frames()
        header = make_header(frames)
        for t, kind in zip(header["transitions"], kinds):
            t["kind"] = kind
        path = write_asset(tmp_path / f"{name}.ptex", frames, header)
        files.append(path.read_bytes())
        assert [t["kind"] for t in split(path)[1]["transitions"]] == ["fork", "exit"]
        with peopletex.load(path) as a:
            assert [type(t.kind) for t in a.transitions] == [TransitionKind, TransitionKind]
            assert [t.kind for t in a.transitions] == [TransitionKind.FORK, TransitionKind.EXIT]
    assert files[0] == files[1]
