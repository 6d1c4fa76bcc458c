"""``peopletex inspect``: text and JSON output, errors as one line and exit 2."""

from __future__ import annotations

import json

import numpy as np
import pytest

from peopletex.asset_format import AssetWriter
from peopletex.cli import main


def crop(h, w, seed):
    rng = np.random.default_rng(seed)
    f = rng.integers(0, 256, (h, w, 4), dtype=np.uint8)
    f[..., 3] = 255
    return f


@pytest.fixture
def asset(tmp_path):
    frames = [crop(6, 4, i) for i in range(8)]
    header = {
        "fps": 30,
        "source_size": [320, 240],
        "source_start": 1000,
        "placement": [[10, 20, 4, 6]] * 8,
        "features": {"aspect": np.full(8, 1.5)},
        "motifs": [
            {"id": 0, "length": 2, "occurrences": [[0, 2], [4, 6]]},
            {"id": 1, "length": 1, "occurrences": [[7, 8]]},
            {"id": 2, "length": 3, "occurrences": [[1, 4]]},
        ],
        "actions": [{"name": "wave", "motif": 0}, {"name": "bow", "motif": 1}],
        "transitions": [
            {"from": 1, "to": 4, "cost": 0.125, "motif": 0, "kind": "fork", "lines": np.ones((2, 8))},
            {"from": 7, "to": 0, "cost": 2.5, "motif": -1, "kind": "exit", "lines": []},
        ],
        "graph": {"segments": [[0, 8]]},
        "bake": {"motif_lengths": [40, 80], "blob": b"\x01\x02"},
    }
    path = tmp_path / "a.ptex"
    with AssetWriter(path, "png") as w:
        for f in frames:
            w.add_frame(f)
        w.finish(header)
    return path


def test_json_output(asset, capsys):
    assert main(["inspect", str(asset), "--json"]) == 0
    out, err = capsys.readouterr()
    assert err == "" and out.count("\n") == 1
    d = json.loads(out)
    assert d["fps"] == 30 and d["frames"] == 8 and d["transitions"] == 2
    assert d["source_size"] == [320, 240] and d["encoding"] == "png" and d["format_version"] == 1
    assert d["source_frames"] == [1000, 1008]
    assert d["actions"] == [
        {"name": "wave", "motif": 0, "length": 2, "occurrences": [[1000, 1002], [1004, 1006]]},
        {"name": "bow", "motif": 1, "length": 1, "occurrences": [[1007, 1008]]},
    ]
    assert [m["id"] for m in d["motifs"]] == [0, 1, 2]
    assert d["motifs"][2]["occurrences"] == [[1001, 1004]]
    t = d["transition_table"][0]
    assert (t["from"], t["to"], t["cost"], t["kind"], len(t["lines"])) == (1001, 1004, 0.125, "fork", 2)
    assert d["graph_segments"] == [[1000, 1008]]
    assert d["features"] == ["aspect"] and d["bake"] == {"motif_lengths": [40, 80], "blob": "0102"}
    assert d["empty_frames"] == 0 and d["frame_bytes"] > 0
    assert d["pose_frames"] is None
    assert d["root_motion_px"] is None  # the test asset stores no root motion


def test_text_output(asset, capsys):
    assert main(["inspect", str(asset)]) == 0
    out = capsys.readouterr().out
    assert "8 frames at 30 fps" in out and "source 320x240" in out
    assert "alphabet (2 actions" in out
    assert "wave  motif 0, length 2, 2 occurrences: 1000-1001, 1004-1005" in out
    assert "bow   motif 1, length 1, 1 occurrence: 1007" in out
    assert "motifs without an action (1)" in out and "1001-1003" in out
    assert "transitions (2;" in out
    rows = [line.split() for line in out.splitlines() if line.strip().startswith(("1001", "1007"))]
    assert ["1001", "1004", "0.125", "fork", "0", "2"] in rows
    assert ["1007", "1000", "2.5", "exit", "-", "0"] in rows


def test_actions_outside_the_playable_graph_and_the_join_gate_are_named(tmp_path, capsys):
    frames = [crop(6, 4, i) for i in range(8)]
    header = {
        "fps": 30, "source_size": [320, 240], "placement": [[10, 20, 4, 6]] * 8,
        "motifs": [{"id": 0, "length": 2, "occurrences": [[0, 2], [2, 4]]},
                   {"id": 1, "length": 2, "occurrences": [[5, 7]]}],
        "actions": [{"name": "wave", "motif": 0}, {"name": "bow", "motif": 1}],
        "transitions": [{"from": 3, "to": 0, "cost": 0.5, "motif": -1, "kind": "exit", "lines": []}],
        "graph": {"segments": [[0, 4]]},
        "bake": {"join_overlap": 0.6, "join_floor": 0.55},
    }
    path = tmp_path / "g.ptex"
    with AssetWriter(path, "png") as w:
        for f in frames:
            w.add_frame(f)
        w.finish(header)
    assert main(["inspect", str(path), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["unplayable_actions"] == ["bow"] and d["join_overlap"] == 0.6 and d["join_floor"] == 0.55
    assert main(["inspect", str(path)]) == 0
    out = capsys.readouterr().out
    assert "not playable" in out and "bow" in out.split("not playable")[1].splitlines()[0]
    assert "no join between people overlapping under 0.6 at the feet, nor under 0.55 at full resolution" in out
    assert d["morph_flows"] is None and "morph flows: none" in out


def test_inspect_counts_the_morph_flows(tmp_path, capsys):
    frames = [np.full((4, 3, 4), 200, np.uint8)] * 3
    header = {"fps": 10, "source_size": [16, 16], "placement": [[1, 1, 3, 4]] * 3,
              "morph_flows": {"pairs": [[0, 1, 0], [1, 2, 1]], "boxes": [[-3, -5, 3, 1]] * 2,
                              "grids": np.zeros((2, 2, 5, 4, 2), np.float32)}}
    path = tmp_path / "f.ptex"
    with AssetWriter(path, "png") as w:
        for f in frames:
            w.add_frame(f)
        w.finish(header)
    assert main(["inspect", str(path), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["morph_flows"] == {"pairs": 2, "grid": [5, 4]}
    assert main(["inspect", str(path)]) == 0
    assert "morph flows: 2 pairs of frames, 5x4 grids" in capsys.readouterr().out


def test_empty_asset(tmp_path, capsys):
    path = tmp_path / "e.ptex"
    with AssetWriter(path, "png") as w:
        w.finish({"fps": 24, "source_size": [8, 8], "placement": []})
    assert main(["inspect", str(path), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["frames"] == 0 and d["actions"] == [] and d["transitions"] == 0
    assert main(["inspect", str(path)]) == 0
    assert "(none)" in capsys.readouterr().out


@pytest.mark.parametrize("what", ["missing", "garbage", "truncated"])
def test_bad_file_is_one_line_and_exit_2(asset, capsys, what):
    if what == "missing":
        asset.unlink()
    elif what == "garbage":
        asset.write_bytes(b"not an asset")
    else:
        asset.write_bytes(asset.read_bytes()[:-10])
    assert main(["inspect", str(asset)]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert err.count("\n") == 1 and err.startswith("peopletex inspect: error: ")
    assert "Traceback" not in err


def test_stdlib_inspect_is_not_shadowed_from_the_repository_root():
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    code = "import inspect, dataclasses; print(inspect.__file__); print(callable(inspect.signature))"
    out = subprocess.run([sys.executable, "-c", code], cwd=root, capture_output=True, text=True, check=True)
    path, ok = out.stdout.split()
    assert Path(path).resolve().parent != root and ok == "True"
