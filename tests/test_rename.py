"""``peopletex rename ASSET OLD=NEW ...``: action names rewritten atomically, frames untouched."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
from export_builders import write_textured_asset

from peopletex.asset_format import AssetWriter, PREAMBLE_SIZE, load
from peopletex.asset_format.rename import parse_renames, rename_actions
from peopletex.cli import main
from peopletex.errors import AssetError, UnknownActionError


def frame_data(path) -> bytes:
    """The frame data section of an asset file (everything after the preamble and header)."""
    raw = open(path, "rb").read()
    hlen = int.from_bytes(raw[12:16], "little")
    return raw[PREAMBLE_SIZE + hlen:]


@pytest.fixture
def asset_path(tmp_path):
    return write_textured_asset(tmp_path / "a.ptex", actions=(("motif_0", 0), ("motif_1", 1)))


def test_rename_keeps_frames_and_everything_else(asset_path, capsys):
    before_data = frame_data(asset_path)
    with load(asset_path) as a:
        before = a.header
        frames = [np.asarray(a.frame(i)).copy() for i in range(a.frame_count)]
    assert main(["rename", str(asset_path), "motif_0=wave", "motif_1=kick"]) == 0
    assert "wave, kick" in capsys.readouterr().out
    assert frame_data(asset_path) == before_data, "the frame chunks are the same bytes"
    with load(asset_path) as a:
        assert a.actions == ["wave", "kick"]
        assert a.action("wave").occurrences == ((5, 10), (20, 25))
        after = a.header
        for i, f in enumerate(frames):
            assert np.array_equal(np.asarray(a.frame(i)), f)
    for key in set(before) | set(after):
        if key in ("actions", "writer"):
            continue
        b, c = before[key], after[key]
        if isinstance(b, np.ndarray):
            assert np.array_equal(b, c, equal_nan=b.dtype.kind == "f"), key
        else:
            assert repr(b) == repr(c), key
    assert [x["motif"] for x in after["actions"]] == [x["motif"] for x in before["actions"]]


def test_a_lossy_asset_keeps_its_bytes(tmp_path):
    """A JPEG asset is not decoded and encoded again: its chunks are copied."""
    p = tmp_path / "j.ptex"
    with AssetWriter(p, "jpeg", quality=70) as w:
        rng = np.random.default_rng(1)
        for _ in range(3):
            img = rng.integers(0, 256, (9, 7, 4), dtype=np.uint8)
            img[..., 3] = 255
            w.add_frame(img)
        w.finish({"fps": 5.0, "source_size": [20, 20], "placement": [[0, 0, 7, 9]] * 3,
                  "motifs": [{"id": 0, "length": 2, "occurrences": [[0, 2]]}],
                  "actions": [{"name": "motif_0", "motif": 0}]})
    data = frame_data(p)
    assert rename_actions(p, {"motif_0": "bow"}) == ["bow"]
    assert frame_data(p) == data
    with load(p) as a:
        assert a.actions == ["bow"] and a.quality == 70 and a.encoding == "jpeg"


def test_the_export_uses_the_new_names(asset_path, tmp_path):
    assert main(["rename", str(asset_path), "motif_1=kick", "-q"]) == 0
    out = tmp_path / "exp"
    assert main(["export", str(asset_path), "-o", str(out), "-q"]) == 0
    doc = json.loads((out / "sprite.json").read_text())
    assert [a["name"] for a in doc["actions"]] == ["motif_0", "kick"]
    assert json.loads((out / "atlas-0.json").read_text())["animations"].keys() == {"motif_0", "kick"}
    assert '"name": &"kick"' in (out / "sprite.tres").read_text()


def test_bad_renames_exit_2_and_leave_the_file(asset_path, tmp_path, capsys):
    original = asset_path.read_bytes()
    stat = os.stat(asset_path)
    for args, words in (
        (["motif_9=wave"], ["unknown action 'motif_9'", "'motif_0'"]),
        (["motif_0=motif_1"], ["would be called 'motif_1'"]),
        (["motif_0=wave", "motif_1=wave"], ["would be called 'wave'"]),
        (["motif_0"], ["is not OLD=NEW"]),
        (["motif_0="], ["is not OLD=NEW"]),
        (["motif_0=a", "motif_0=b"], ["renamed twice"]),
    ):
        assert main(["rename", str(asset_path), *args]) == 2
        err = capsys.readouterr().err
        assert err.startswith("peopletex rename: error:"), err
        for w in words:
            assert w in err, err
    assert asset_path.read_bytes() == original and os.stat(asset_path).st_ino == stat.st_ino
    junk = tmp_path / "junk.ptex"
    junk.write_bytes(b"nope")
    assert main(["rename", str(junk), "a=b"]) == 2
    assert "not a peopletex asset" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.ptex", "junk.ptex"], "no temporary file left"


def test_swapping_two_names(asset_path):
    assert rename_actions(asset_path, {"motif_0": "motif_1", "motif_1": "motif_0"}) == ["motif_1", "motif_0"]
    with load(asset_path) as a:
        assert a.action("motif_1").motif == 0 and a.action("motif_0").motif == 1


def test_a_corrupt_chunk_renames_nothing(asset_path):
    raw = bytearray(asset_path.read_bytes())
    raw[-5] ^= 0xFF  # inside the last frame's chunk
    asset_path.write_bytes(bytes(raw))
    with pytest.raises(AssetError, match="checksum"):
        rename_actions(asset_path, {"motif_0": "wave"})
    assert asset_path.read_bytes() == bytes(raw)


def test_parse_renames():
    assert parse_renames(["a=b", " c = d "]) == {"a": "b", "c": "d"}
    with pytest.raises(AssetError, match="no renames"):
        parse_renames([])

def test_an_unknown_action_is_a_key_error_naming_the_known_ones(asset_path):
    with pytest.raises(UnknownActionError, match="'motif_0', 'motif_1'"):
        rename_actions(asset_path, {"kick": "wave"})
