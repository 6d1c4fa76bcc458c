"""``peopletex export``: atlas pages, TexturePacker JSON, sprite.json and its schema, sprite.tres."""

from __future__ import annotations

import copy
import json
import os
import re
from pathlib import Path

import cv2
import numpy as np
import pytest
from export_builders import EMPTY, N, textured_asset

from peopletex.cli import main
from peopletex.export import ExportError, export_sprite
from peopletex.export.schema_check import SchemaViolation, load_schema, validate
from peopletex.export.sprite_json import morph_step_pairs
from peopletex.runtime.graph import playback_graph


@pytest.fixture(scope="module")
def asset(tmp_path_factory):
    a = textured_asset(tmp_path_factory.mktemp("asset"))
    yield a
    a.close()


@pytest.fixture(scope="module")
def exported(asset, tmp_path_factory):
    out = tmp_path_factory.mktemp("exp") / "out"
    export_sprite(asset, out)
    return out


def read_rgba(path: Path) -> np.ndarray:
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    assert img is not None and img.ndim == 3 and img.shape[2] == 4, f"{path} is not an RGBA image"
    return img[..., [2, 1, 0, 3]]


def atlas_frames(out: Path):
    """Yield (frame name, its entry, its pixels) from every page of an export."""
    doc = json.loads((out / "sprite.json").read_text())
    for page in doc["atlases"]:
        tp = json.loads((out / page["json"]).read_text())
        img = read_rgba(out / tp["meta"]["image"])
        assert img.shape[:2] == (tp["meta"]["size"]["h"], tp["meta"]["size"]["w"])
        for name, e in tp["frames"].items():
            f = e["frame"]
            yield name, e, img[f["y"]:f["y"] + f["h"], f["x"]:f["x"] + f["w"]]


def assert_same_crop(got: np.ndarray, want: np.ndarray, what: str) -> None:
    assert got.shape == want.shape, f"{what}: {got.shape} in the atlas, {want.shape} in the asset"
    assert np.array_equal(got[..., 3], want[..., 3]), f"{what}: alpha differs"
    live = want[..., 3] > 0
    diff = np.abs(got[..., :3].astype(int) - want[..., :3].astype(int))[live]
    assert diff.size == 0 or diff.max() <= 2, f"{what}: colour off by {diff.max()} levels where alpha > 0"


def test_every_atlas_frame_is_the_assets_crop(asset, exported):
    doc = json.loads((exported / "sprite.json").read_text())
    seen = set()
    for name, e, px in atlas_frames(exported):
        i = doc["frames"].index(name)
        seen.add(i)
        assert_same_crop(px, np.asarray(asset.frame(i)), name)
        x, y, w, h = (int(v) for v in asset.placements[i])
        assert e["spriteSourceSize"] == {"x": x, "y": y, "w": w, "h": h}
        assert e["sourceSize"] == {"w": 96, "h": 72}
        assert e["rotated"] is False and e["trimmed"] is True
        p = asset.placement(i)
        assert e["anchor"] == pytest.approx({"x": p.feet_x / 96, "y": p.feet_y / 72})
    assert seen == set(range(N)) - {EMPTY}, "every frame with pixels is in the atlas, the empty one is not"
    assert doc["frames"][EMPTY] == f"frame_{EMPTY:05d}" and doc["atlasRegion"][EMPTY] is None
    assert len(doc["frames"]) == N


def test_frames_keep_their_padding(exported):
    """Around each frame the page is transparent for PADDING pixels (no neighbour bleeds in)."""
    from peopletex.export.atlas import PADDING

    doc = json.loads((exported / "sprite.json").read_text())
    img = read_rgba(exported / "atlas-0.png")
    mask = np.zeros(img.shape[:2], bool)
    for r in doc["atlasRegion"]:
        if r is not None:
            _, x, y, w, h = r
            mask[y:y + h, x:x + w] = True
    assert not img[..., 3][~mask].any(), "pixels outside the frames' rectangles"
    rects = [r for r in doc["atlasRegion"] if r is not None]
    for i, (_, x, y, w, h) in enumerate(rects):
        for _, x2, y2, w2, h2 in rects[i + 1:]:
            apart = (x + w + 2 * PADDING <= x2 or x2 + w2 + 2 * PADDING <= x
                     or y + h + 2 * PADDING <= y2 or y2 + h2 + 2 * PADDING <= y)
            assert apart, "two frames closer than their padding"


def test_small_pages_split_into_linked_packs(asset, tmp_path):
    out = tmp_path / "pages"
    result = export_sprite(asset, out, max_page=64, fmt="webp")
    assert len(result.pages) > 3 and all(w <= 64 and h <= 64 for w, h in result.pages)
    names = [f"atlas-{k}.json" for k in range(len(result.pages))]
    for k, name in enumerate(names):
        tp = json.loads((out / name).read_text())
        assert tp["meta"]["image"] == f"atlas-{k}.webp"
        assert sorted(tp["meta"]["related_multi_packs"]) == sorted(set(names) - {name})
        assert ("animations" in tp) == (k == 0)
    count = 0
    for name, _, px in atlas_frames(out):
        assert_same_crop(px, np.asarray(asset.frame(int(name.split("_")[1]))), name + " (webp)")
        count += 1
    assert count == N - 1


def test_animations_list_each_actions_first_occurrence(exported):
    tp = json.loads((exported / "atlas-0.json").read_text())
    assert tp["animations"] == {"wave": [f"frame_{i:05d}" for i in range(5, 10)],
                                "kick": [f"frame_{i:05d}" for i in range(12, 18)]}
    assert tp["meta"]["scale"] == "1" and tp["meta"]["format"] == "RGBA8888"


def test_scale_halves_the_atlas(asset, tmp_path):
    out = tmp_path / "half"
    export_sprite(asset, out, scale=0.5)
    doc = json.loads((out / "sprite.json").read_text())
    tp = json.loads((out / "atlas-0.json").read_text())
    for i, r in enumerate(doc["atlasRegion"]):
        if r is None:
            continue
        w, h = (int(v) for v in asset.placements[i, 2:4])
        assert (r[3], r[4]) == (max(1, round(w / 2)), max(1, round(h / 2)))
    assert tp["meta"]["scale"] == "0.5" and tp["frames"]["frame_00000"]["sourceSize"] == {"w": 48, "h": 36}
    assert doc["scale"] == 0.5 and doc["placement"][0] == [int(v) for v in asset.placements[0]]


def test_sprite_json_holds_the_assets_actions_and_transitions(asset, exported):
    doc = json.loads((exported / "sprite.json").read_text())
    validate(doc)
    assert doc["format"] == "peopletex-sprite" and doc["version"] == 1
    assert doc["fps"] == 10.0 and doc["sourceStart"] == 500 and doc["sourceSize"] == {"w": 96, "h": 72}
    assert [a["name"] for a in doc["actions"]] == ["wave", "kick"]
    assert doc["actions"][0]["occurrences"] == [[5, 10], [20, 25]]
    assert len(doc["transitions"]) == len(asset.transitions)
    for t, d in zip(asset.transitions, doc["transitions"]):
        assert (d["src"], d["dst"], d["kind"], d["cost"]) == (t.src, t.dst, t.kind, t.cost)
        assert np.array_equal(np.array(d["lines"], np.float32), t.lines)
    assert doc["segments"] == [[0, 38]]
    assert np.array_equal(np.array(doc["rootMotion"], np.float32), asset.root_motion)
    assert doc["anchors"][EMPTY] == [None] * 4
    assert doc["placement"] == asset.placements.tolist()


def test_playback_tables_are_the_runtimes(asset, exported):
    doc = json.loads((exported / "sprite.json").read_text())
    from peopletex import Sprite

    g = Sprite(asset).graph  # the tables a sprite with the default settings plays by
    assert g is playback_graph(asset, 4, 10)
    pb = doc["playback"]
    assert pb["idle"] == g.idle and pb["startFrame"] == g.wrap_start and pb["fingerprint"] == g.fingerprint
    for i, a in enumerate(pb["actions"]):
        assert a["plan"] == g.plan[i] and a["steadyPlan"] == g.steady_plan(i)
        ends = {s: e for s, e in a["endAt"]}
        assert [ends.get(u, 0) for u in range(N)] == g.end_at[i]
    options, fallback = g.random_tables(g.default_sigma)
    assert pb["random"]["fallback"] == fallback
    for o, d in zip(options, pb["random"]["options"]):
        assert (o is None) == (d is None)
        if o is not None:
            assert int(d[0]) == o[0] and [(int(c), ch) for c, ch in d[1]] == list(o[1])
    assert pb["turnPlan"] == g.turn_plan and dict((u, f) for u, f in pb["mirrorAt"]) == g.mirror_at
    assert [f["mirror"] for f in pb["forks"]] == g.fork_mirror and any(g.fork_mirror)
    steps = doc["morph"]["stepLines"]
    assert len(steps) == len(g.forks)
    for fid, f in enumerate(g.forks):
        pairs = [(a, b) for a, b, _ in steps[fid]]
        assert pairs == morph_step_pairs(f, 4)
        assert (f.src, max(f.dst - 1, f.bstart)) in pairs, "the pair the baker matched is among the steps"
        for a, b, lines in steps[fid]:
            assert np.array_equal(np.array(lines, np.float32).reshape(-1, 8), g.step_lines(fid, a, b))


def test_every_step_a_sprite_shows_is_exported(asset, exported):
    """Play sprites (idle, random, performing) and find every morph step's lines in sprite.json."""
    from peopletex import Sprite
    from peopletex.runtime.views import MorphView

    doc = json.loads((exported / "sprite.json").read_text())
    table = {(fid, a, b) for fid, steps in enumerate(doc["morph"]["stepLines"]) for a, b, _ in steps}
    shown = 0
    for seed in range(6):
        s = Sprite(asset, seed=seed, random=seed % 2 == 0)
        for k in range(300):
            if k % 40 == 5 and seed % 3:
                s.perform(("wave", "kick")[k % 2])
            if k % 70 == 9 and seed == 1:
                s.face(-s.facing)
            v = s.current
            if isinstance(v, MorphView) and s._morph_join >= 0:
                assert (s._morph_join, v.frame_a, v.frame_b) in table
                shown += 1
            s.update(0.1)
    assert shown > 50


def test_the_schema_refuses_what_is_not_a_sprite(exported):
    doc = json.loads((exported / "sprite.json").read_text())
    schema = load_schema()
    validate(doc, schema)
    bad = []
    for path, value in ((("format",), "other"), (("version",), 2), (("fps",), "10"),
                        (("transitions", 0, "kind"), "teleport"), (("playback", "idle", 3), -7),
                        (("morph", "stepLines", 0, 0, 2, 0), [1.0, 2.0]),
                        (("playback", "random", "options", 0), [12, []]), (("frames", 0), "f0")):
        d = copy.deepcopy(doc)
        node = d
        for key in path[:-1]:
            node = node[key]
        if isinstance(node, list) and path[-1] >= len(node):
            continue
        node[path[-1]] = value
        bad.append(d)
    d = copy.deepcopy(doc)
    del d["playback"]
    bad.append(d)
    d = copy.deepcopy(doc)
    d["extra"] = 1
    bad.append(d)
    for d in bad:
        with pytest.raises(SchemaViolation):
            validate(d, schema)
    assert len(bad) >= 8


def test_godot_sprite_frames(asset, exported):
    text = (exported / "sprite.tres").read_text()
    assert text.startswith('[gd_resource type="SpriteFrames"')
    assert '[ext_resource type="Texture2D" path="atlas-0.png" id="atlas_0"]' in text
    regions = json.loads((exported / "sprite.json").read_text())["atlasRegion"]
    for i in range(5, 10):
        _, x, y, w, h = regions[i]
        px, py = (int(v) for v in asset.placements[i, :2])
        block = re.search(rf'id="AtlasTexture_frame_{i:05d}"\]\n(.*?)\n\n', text, re.S).group(1)
        assert f"region = Rect2({x}, {y}, {w}, {h})" in block
        assert f"margin = Rect2({px}, {py}, {96 - w}, {72 - h})" in block
    anims = re.findall(r'"name": &"(\w+)"', text)
    assert anims == ["wave", "kick"]
    wave = text[text.index('"frames": ['):text.index('"name": &"wave"')]
    assert re.findall(r'SubResource\("AtlasTexture_frame_(\d+)"\)', wave) == [f"{i:05d}" for i in range(5, 10)]
    assert '"speed": 10' in text


def test_cli_export_and_a_subset_of_actions(asset, tmp_path, capsys):
    out = tmp_path / "cli"
    assert main(["export", str(asset.path), "-o", str(out), "--actions", "kick"]) == 0
    printed = capsys.readouterr().out
    assert "python -m http.server --bind 127.0.0.1" in printed and str(out) in printed
    doc = json.loads((out / "sprite.json").read_text())
    assert [a["name"] for a in doc["actions"]] == ["kick"] and len(doc["playback"]["actions"]) == 1
    assert json.loads((out / "atlas-0.json").read_text())["animations"].keys() == {"kick"}
    assert len(doc["frames"]) == N, "a subset of actions keeps every frame (playback goes through them)"
    # an earlier export is replaced whole
    assert main(["export", str(asset.path), "-o", str(out), "-q"]) == 0
    doc = json.loads((out / "sprite.json").read_text())
    assert [a["name"] for a in doc["actions"]] == ["wave", "kick"]
    assert [p.name for p in tmp_path.iterdir()] == ["cli"], "no temporary folder left beside DIR"


def _bad(args, capsys, *words):
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.startswith("peopletex export: error:"), err
    for w in words:
        assert w in err, err
    return err


def test_bad_input_exits_2_and_writes_nothing(asset, tmp_path, capsys):
    src = str(asset.path)
    out = tmp_path / "out"
    junk = tmp_path / "junk.ptex"
    junk.write_bytes(b"not an asset at all")
    _bad(["export", str(junk), "-o", str(out)], capsys, "not a peopletex asset")
    _bad(["export", str(tmp_path / "missing.ptex"), "-o", str(out)], capsys, "no such asset")
    afile = tmp_path / "a-file"
    afile.write_text("x")
    _bad(["export", src, "-o", str(afile)], capsys, "is a file")
    assert afile.read_text() == "x"
    _bad(["export", src, "-o", str(afile / "sub")], capsys, "does not exist")
    _bad(["export", src, "-o", "/proc/peopletex-export-test"], capsys, "cannot write")
    _bad(["export", src, "-o", str(out), "--scale", "0"], capsys, "--scale")
    _bad(["export", src, "-o", str(out), "--scale", "0.001"], capsys, "makes no pixels")
    _bad(["export", src, "-o", str(out), "--scale", "nan"], capsys, "--scale")
    _bad(["export", src, "-o", str(out), "--actions", "wave,dance"], capsys, "unknown action 'dance'", "'wave'")
    _bad(["export", src, "-o", str(out), "--actions", "wave,"], capsys, "--actions")
    _bad(["export", src, "-o", str(out), "--max-page", "8"], capsys, "--max-page")
    _bad(["export", src, "-o", str(out), "--max-page", "30"], capsys, "larger --max-page")
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    _bad(["export", src, "-o", str(other)], capsys, "holds other files")
    assert [p.name for p in other.iterdir()] == ["notes.txt"]
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-file", "junk.ptex", "other"], \
        "nothing half-written beside DIR"


def test_a_failed_write_leaves_an_earlier_export(asset, tmp_path, monkeypatch):
    out = tmp_path / "out"
    export_sprite(asset, out, actions=["wave"])
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    import peopletex.export.godot as godot

    def broken(*a, **k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(godot, "sprite_frames_tres", broken)
    with pytest.raises(ExportError, match="No space left"):
        export_sprite(asset, out)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_export_mode_follows_the_umask(asset, tmp_path):
    out = tmp_path / "m"
    old = os.umask(0o027)
    try:
        export_sprite(asset, out)
    finally:
        os.umask(old)
    assert out.stat().st_mode & 0o777 == 0o750


def test_the_current_folder_as_dir(asset, tmp_path, monkeypatch):
    here = tmp_path / "here"
    here.mkdir()
    monkeypatch.chdir(here)
    assert main(["export", str(asset.path), "-o", ".", "-q"]) == 0
    assert (tmp_path / "here" / "sprite.json").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["here"]


def test_morph_flows_are_carried(tmp_path):
    """An asset's dense correspondences of morph steps go into sprite.json (pairs, boxes) and
    morph-flows.bin (the grids as 8-bit codes, a scale a grid in sprite.json); an asset without
    them has none."""
    from peopletex.asset_format import load
    from export_builders import write_textured_asset

    with load(write_textured_asset(tmp_path / "f.ptex", flows=True)) as a:
        out = tmp_path / "f"
        export_sprite(a, out)
        doc = json.loads((out / "sprite.json").read_text())
        validate(doc)
        c = doc["morph"]["correspondence"]
        assert c["method"] == "flow" and c["gridShape"] == [4, 4] and c["file"] == "morph-flows.bin"
        assert c["pairs"] == a.morph_flows.pairs.tolist()
        assert np.array_equal(np.array(c["boxes"], np.float32), a.morph_flows.boxes)
        codes = np.frombuffer((out / "morph-flows.bin").read_bytes(), "i1").reshape(3, 2, 4, 4, 2)
        scales = np.array(c["scales"], np.float32)
        assert c["dtype"] == "int8" and scales.shape == (3, 2)
        grids = a.morph_flows.grids.astype(np.float32)  # this asset holds float16 grids: coded on export
        err = np.abs(codes * scales[:, :, None, None, None] - grids).reshape(3, 2, -1).max(axis=2)
        assert (err <= 0.5 * scales + 1e-3).all() and np.abs(codes).max() == 127
        bad = copy.deepcopy(doc)
        bad["morph"]["correspondence"]["pairs"][0][2] = 2
        with pytest.raises(SchemaViolation):
            validate(bad)


def test_no_flows_no_flow_file(exported):
    doc = json.loads((exported / "sprite.json").read_text())
    assert doc["morph"]["correspondence"] is None and not (exported / "morph-flows.bin").exists()
