"""Each morph step's lines: the join's named lines taken in the step's own two frames."""

from __future__ import annotations

import warnings
from types import SimpleNamespace

import numpy as np
import pytest
import reference_morph as mr
from reference_step_lines import step_lines_reference

import peopletex
from peopletex.asset_format import BONES, LINE_BONE, LINE_EDGES, Transition
from peopletex.bake import pose as bake_pose
from peopletex.bake import transitions as bake_transitions
from peopletex.bake.pipeline import BakeWarning, bake
from peopletex.runtime import graph as graph_module
from peopletex.runtime import step_lines
from peopletex.runtime.graph import playback_graph
from peopletex.runtime.sprite import Sprite
from peopletex.runtime.step_lines import StepLines
from peopletex.runtime.views import FrameView, MorphView
from peopletex.sample_footage import generate, walking_script, write_video


def test_the_baker_and_the_runtime_share_their_names_and_rules():
    assert bake_pose.BONES is BONES and bake_transitions.EDGES == LINE_EDGES
    assert step_lines.BONE_VISIBLE == bake_transitions.BONE_VISIBLE
    assert step_lines.BONE_MIN_LENGTH == bake_transitions.BONE_MIN_LENGTH


def fake_asset(n: int = 40, seed: int = 0):
    """What StepLines reads of an asset: float32 box features (NaN on frames without a person),
    float32 anchors with fractional feet, and a pose with visibilities about the baker's 0.5."""
    rng = np.random.default_rng(seed)
    f = {"bbox_x": rng.uniform(0, 300, n), "bbox_y": rng.uniform(0, 200, n),
         "bbox_w": rng.uniform(20, 80, n) + 1 / 3, "bbox_h": rng.uniform(60, 200, n) + 1 / 7}
    f = {k: v.astype(np.float32) for k, v in f.items()}
    for k in f:
        f[k][[5, 6]] = np.nan
    f["bbox_w"][7] = np.nan  # only the width unknown: the left and top edges are still there
    anchors = np.zeros((n, 4), np.float32)
    anchors[:, 2] = f["bbox_x"] + rng.uniform(0, 1, n) * f["bbox_w"] + 1 / 3
    lm = rng.uniform(0, 300, (n, 33, 3)).astype(np.float32)
    lm[..., 2] = rng.choice([0.3, 0.5, np.nextafter(np.float32(0.5), np.float32(0)), 0.9], (n, 33))
    lm[[5, 9]] = np.nan
    return SimpleNamespace(features=f, anchors=anchors, pose=SimpleNamespace(landmarks=lm), frame_count=n)


def test_the_lines_of_every_step_are_the_references(seed=3):
    asset = fake_asset()
    sl = StepLines(asset)
    rng = np.random.default_rng(seed)
    n = asset.frame_count
    every_bone = [LINE_BONE + i for i in range(len(BONES))]
    joins = [Transition(0, 1, 0.0, -1, "fork", np.zeros((16, 8), np.float32), np.array([0, 1, 2, 3] + every_bone)),
             Transition(0, 1, 0.0, -1, "mirror", np.zeros((4, 8), np.float32), np.array([3, 1, 0, 2])),
             Transition(0, 1, 0.0, -1, "exit", np.zeros((3, 8), np.float32), np.array([104, 2, 111])),
             Transition(0, 1, 0.0, -1, "exit", np.zeros((0, 8), np.float32), np.zeros(0, np.int32))]
    kept = 0
    for t in joins:
        for a, b in [(int(x), int(y)) for x, y in rng.integers(0, n, (300, 2))] + [(5, 1), (1, 7), (7, 7), (9, 2)]:
            got, want = sl.lines(t, a, b), step_lines_reference(asset, t, a, b)
            assert got.dtype == np.float32 and got.shape == want.shape and got.tobytes() == want.tobytes(), (t, a, b)
            assert not got.flags.writeable
            kept += len(got)
    assert kept > 2000  # not vacuous: most lines are there in most steps
    box = Transition(0, 1, 0.0, -1, "fork", np.zeros((4, 8), np.float32), np.array([0, 1, 2, 3], np.int32))
    assert len(sl.lines(box, 8, 9)) == 4 and len(sl.lines(box, 7, 8)) == 1  # frame 7: only its left edge
    assert len(sl.lines(box, 5, 8)) == 0  # frame 5 has no person
    old = Transition(0, 1, 0.0, -1, "fork", np.ones((2, 8), np.float32))  # no ids: the join's lines, as stored
    assert sl.lines(old, 3, 4) is old.lines


def test_at_the_join_the_lines_are_the_bakers_bit_for_bit():
    asset = fake_asset(seed=1)
    f, feet, lm = asset.features, asset.anchors[:, 2], asset.pose.landmarks
    sl = StepLines(asset)
    rng = np.random.default_rng(2)
    fixed = rng.random((asset.frame_count, 4)) < 0.7  # which edges hold still around each frame
    person = np.flatnonzero(np.isfinite(bake_transitions.edge_positions(f)).all(axis=1))  # joins are made there only
    forks = [(int(a), int(b), 0.1, -1, kind) for a, b, kind in
             zip(rng.choice(person, 300), rng.choice(person, 300), rng.choice(["fork", "exit", "mirror"], 300))]
    made = bake_transitions.fork_lines(f, forks, fixed, feet, with_ids=True)
    assert [m[0].tobytes() for m in made] == [m.tobytes() for m in bake_transitions.fork_lines(f, forks, fixed, feet)]
    edges = bones = 0
    for (src, dst, _, _, kind), (lines, ids) in zip(forks, made):
        if kind != "mirror":
            bl, bi = bake_transitions.bone_lines(lm, src, dst, with_ids=True)
            assert bl.tobytes() == bake_transitions.bone_lines(lm, src, dst).tobytes()
            lines, ids = np.concatenate([lines, bl]), np.concatenate([ids, bi])
            bones += len(bi)
        edges += int((ids < LINE_BONE).sum())
        assert ids.dtype == np.int32 and len(ids) == len(lines)
        got = sl.lines(Transition(src, dst, 0.1, -1, kind, lines, ids), src, dst)
        assert got.shape == lines.shape and got.tobytes() == lines.tobytes(), (src, dst, kind)
    assert edges > 300 and bones > 100


@pytest.fixture(scope="module")
def walker(tmp_path_factory):
    """A generated figure walking right and left across the frame, with squats and kicks in place
    at each end, baked small: the asset, loaded."""
    root = tmp_path_factory.mktemp("walker")
    fp = generate(script=walking_script(rounds=2, fps=30, seed=0), size=(320, 240), fps=30, seed=0,
                  background="green", drift=0.2)
    video = write_video(fp, str(root / "walk.mp4"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BakeWarning)
        r = bake(video, root / "walk.ptex", motifs=3, join_flow=False)  # (the tests here draw lines, not flows)
    with peopletex.load(r.path) as a:
        yield a


def test_every_baked_join_names_its_lines_and_gives_them_back_at_its_frames(walker):
    g = playback_graph(walker, 4, 30)
    sl = StepLines(walker)
    assert len(walker.transitions) > 50 and any(t.kind == "mirror" for t in walker.transitions)
    for t in walker.transitions:
        assert t.line_ids is not None and t.line_ids.shape == (len(t.lines),)
        got = sl.lines(t, t.src, t.dst)
        assert got.shape == t.lines.shape and got.tobytes() == t.lines.tobytes(), t
    for fid, f in enumerate(g.forks):
        assert g.step_lines(fid, f.src, f.dst).tobytes() == f.lines.tobytes()


def played_morphs(asset, seeds=4, seconds=60.0):
    """Morphs sprites play across joins: ``(before, views, after, fork id)`` for each, the plain frame
    before and after it, from random sprites and from sprites performing each action from places
    spread over the footage. Each morph once; morphs run into one another left out."""
    runs = {}
    dt = 1 / asset.fps

    def play(s, frames):
        prev, cur = s.current, None
        for _ in range(frames):
            s.update(dt)
            v = s.current
            if isinstance(v, MorphView):
                if cur is None and isinstance(prev, FrameView):
                    cur = (prev, s.get_state()["morph"][5], [])
                if cur is not None:
                    cur[2].append(v)
            elif cur is not None:
                before, fid, views = cur
                if fid >= 0 and len(views) == s.morph_frames:
                    runs.setdefault((fid, tuple((w.frame_a, w.frame_b) for w in views)), (before, views, v, fid))
                cur = None
            prev = v

    for seed in range(seeds):
        play(Sprite(asset, seed=seed, random=True), int(seconds * asset.fps))
    g = Sprite(asset).graph
    for name in g.performable:
        for start in range(0, asset.frame_count, 97):
            if g.in_graph[start]:
                s = Sprite(asset, start_frame=start)
                s.perform(name)
                play(s, 150)
    return [runs[k] for k in sorted(runs)]


class Drawing:
    """Sprites of an asset drawn as the renderer draws them (the numpy reference), held at one
    spot: each frame anchored at its feet, source pixels relative to the feet."""

    def __init__(self, asset):
        self.asset = asset
        h = float(np.nanmedian(asset.features["bbox_h"]))
        w, hh = int(1.6 * h), int(1.3 * h)
        self.gx, self.gy = mr.sprite_grid((w, hh), (w / 2, 0.9 * hh))
        self.crops = {}

    def crop(self, i):
        if i not in self.crops:
            self.crops[i] = mr.premultiplied(np.asarray(self.asset.frame(i)))
        return self.crops[i]

    def plain(self, v: FrameView) -> np.ndarray:
        p = self.asset.placement(v.frame)
        return mr.frame_anchored(self.crop(v.frame), (p.x, p.y), (p.feet_x, p.feet_y),
                                 -self.gx if v.mirrored else self.gx, self.gy)[..., 3]

    def morph(self, v: MorphView, lines) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The morph's alpha as drawn (morph_anchored's blend), and frame a and frame b each warped
        onto the blended lines (the two halves of that blend)."""
        pa, pb = self.asset.placement(v.frame_a), self.asset.placement(v.frame_b)
        gx = -self.gx if v.mirrored else self.gx
        rel_a, rel_b = mr.relative_lines(lines, (pa.feet_x, pa.feet_y), (pb.feet_x, pb.feet_y))
        mid = mr.interpolate_lines(rel_a, rel_b, v.t)
        rel_a, rel_b, mid = mr.usable_pairs(rel_a, rel_b, mid)
        x, y = mr.warp_points(gx, self.gy, mid, rel_a)
        wa = mr.sample_bilinear(self.crop(v.frame_a), x + pa.feet_x - pa.x, y + pa.feet_y - pa.y)[..., 3]
        x, y = mr.warp_points(gx, self.gy, mid, rel_b)
        wb = mr.sample_bilinear(self.crop(v.frame_b), (-x if v.mirror_b else x) + pb.feet_x - pb.x,
                                y + pb.feet_y - pb.y)[..., 3]
        drawn = mr.morph_anchored(self.crop(v.frame_a), (pa.x, pa.y), (pa.feet_x, pa.feet_y), self.crop(v.frame_b),
                                  (pb.x, pb.y), (pb.feet_x, pb.feet_y), lines, v.t, gx, self.gy,
                                  mirror_b=v.mirror_b)[..., 3]
        return drawn, wa, wb

    def centre(self, alpha) -> np.ndarray:
        s = alpha.sum()
        return np.array([(alpha * self.gx).sum() / s, (alpha * self.gy).sum() / s])

    def box(self, alpha) -> np.ndarray:
        """Left, right, top, bottom of ``alpha >= 0.5``, to a fraction of a pixel (the crossing of
        0.5 between the last pixel out and the first in)."""
        xs, ys = self.gx[0], self.gy[:, 0]

        def edge(profile, coords, last):
            inside = np.flatnonzero(profile >= 0.5)
            i = inside[-1] if last else inside[0]
            j = i + 1 if last else i - 1
            if not 0 <= j < len(profile):
                return coords[i]
            return coords[j] + (0.5 - profile[j]) / (profile[i] - profile[j]) * (coords[i] - coords[j])

        col, row = alpha.max(axis=0), alpha.max(axis=1)
        return np.array([edge(col, xs, False), edge(col, xs, True), edge(row, ys, False), edge(row, ys, True)])


def held_edges(line_ids, mirrored: bool) -> list[int]:
    """The box edges (0 left, 1 right, 2 top, 3 bottom, as drawn) that a morph's box-edge lines pin
    to the blended lines in both frames: each line's own edge, and where every line runs one way,
    the box's extent along them too (their ends). (Beier-Neely keeps distances across a line, so
    a vertical line does not scale the width that a horizontal one does.)"""
    edges = [int(c) for c in line_ids if c < LINE_BONE]
    held = set(edges)
    if all(c >= 2 for c in edges):
        held |= {0, 1}
    if all(c < 2 for c in edges):
        held |= {2, 3}
    return sorted({(1, 0, 2, 3)[k] for k in held} if mirrored else held)


def test_a_walker_morphs_with_each_steps_own_lines_and_stays_in_place(walker):
    # The issue: during a morph both frames move on through the footage (the walker's feet and box
    # move some 2 px a frame), but every step carried the lines of the join's frames. Each step now
    # takes the lines in its own frames. Drawn held at one spot, anchored at each frame's feet:
    # - the drawn figure's centre stays on the straight way between the plain frames either side;
    # - the two frames warped onto the blended lines lie on each other at the box edges the lines
    #   hold: with the join's lines they lay apart by how far each frame had moved from the join's.
    g = playback_graph(walker, 4, 30)
    rm = np.abs(np.asarray(walker.root_motion)[:, 0])
    height = float(np.nanmedian(walker.features["bbox_h"]))
    moving = [r for r in played_morphs(walker)
              if len(g.forks[r[3]].lines) and sum(rm[v.frame_a] > 0 or rm[v.frame_b] > 0 for v in r[1]) >= 2]
    assert len(moving) >= 20  # morphs played while the figure walks, on one side or both
    pick = moving[:: max(1, len(moving) // 12)]
    draw = Drawing(walker)
    worst = {"off": 0.0, "apart": 0.0, "apart as before": 0.0}
    for before, views, after, fid in pick:
        t = g.forks[fid].transition
        c0, c1 = draw.centre(draw.plain(before)), draw.centre(draw.plain(after))
        d = c1 - c0
        for v in views:
            assert v.lines.tobytes() == step_lines_reference(walker, t, v.frame_a, v.frame_b).tobytes()
            held = held_edges(t.line_ids, v.mirrored)
            drawn, wa, wb = draw.morph(v, v.lines)
            c = draw.centre(drawn)
            u = np.clip(np.dot(c - c0, d) / max(np.dot(d, d), 1e-9), 0.0, 1.0)
            worst["off"] = max(worst["off"], float(np.linalg.norm(c - (c0 + u * d))) / height)
            worst["apart"] = max(worst["apart"], float(np.abs(draw.box(wa) - draw.box(wb))[held].max()) / height)
            _, wa, wb = draw.morph(v, t.lines)  # the join's lines at every step, as before
            worst["apart as before"] = max(worst["apart as before"],
                                           float(np.abs(draw.box(wa) - draw.box(wb))[held].max()) / height)
    assert worst["off"] < 0.01, worst
    assert worst["apart"] < 0.01, worst
    assert worst["apart as before"] > 0.03, worst  # these morphs do show what the join's lines did


def test_sprites_show_each_steps_lines_made_once(walker, monkeypatch):
    g = playback_graph(walker, 4, 30)
    seen = 0
    for seed in range(3):
        s = Sprite(walker, seed=seed, random=True)
        for _ in range(600):
            s.update(1 / walker.fps)
            v = s.current
            if not isinstance(v, MorphView):
                continue
            fid = s.get_state()["morph"][5]
            if fid < 0:
                assert len(v.lines) == 0
                continue
            t = g.forks[fid].transition
            want = step_lines_reference(walker, t, v.frame_a, v.frame_b)
            assert v.lines.tobytes() == want.tobytes() and v.lines.shape == want.shape
            assert s.current.lines is v.lines  # kept: made once per step, not per read
            seen += (v.frame_a, v.frame_b) != (t.src, t.dst)
    assert seen > 50
    # the kept lines are bounded: past the limit they are let go and made again
    monkeypatch.setattr(graph_module, "MAX_STEP_LINES", 3)
    g.step_cache.clear()
    s = Sprite(walker, seed=9, random=True)
    for _ in range(600):
        s.update(1 / walker.fps)
        v = s.current
        assert len(g.step_cache) <= 3
        if isinstance(v, MorphView) and s.get_state()["morph"][5] >= 0:
            t = g.forks[s.get_state()["morph"][5]].transition
            assert v.lines.tobytes() == step_lines_reference(walker, t, v.frame_a, v.frame_b).tobytes()


def test_a_snapshot_taken_mid_morph_restores_the_same_steps(walker):
    s = Sprite(walker, seed=4, random=True)
    while not (s.in_transition and s.get_state()["morph"][0] == 1 and s.get_state()["morph"][5] >= 0):
        s.update(1 / walker.fps)
    twin = Sprite(walker)
    twin.set_state(s.get_state())
    for _ in range(12):
        assert twin.current == s.current  # MorphView equality holds the lines to each other too
        s.update(1 / walker.fps)
        twin.update(1 / walker.fps)
