"""The playback graph's liveness (``alive``) and planning tables on many small graphs and a long chain.

``alive`` is held bit for bit to the pass-by-pass fixpoint it replaced
(``reference_alive_passes``) and to the plain per-node fixpoint
(``reference_alive``); the distances to ``reference_distances``. The graphs are
drawn at random (chains, cycles, dead ends, gaps between segments) and fed to
:class:`PlaybackGraph` through a stand-in asset that carries only what the graph
reads, so that hundreds of them take no files.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from peopletex.asset_format import Transition
from peopletex.runtime.graph import CONTINUE, UNREACHABLE, WRAP, PlaybackGraph, playback_graph
from peopletex.runtime.sprite import Sprite

from asset_builders import chained_asset
from reference_playback import reference_alive, reference_alive_passes, reference_distances

LINES = np.zeros((1, 8), np.float32)


class GraphOnlyAsset:
    """What :class:`PlaybackGraph` reads of an asset: frames, segments, transitions and actions."""

    def __init__(self, n, segments, transitions, actions=()):
        self.frame_count = n
        self.fps = 30.0
        self.source_start = 0
        self.graph_segments = [list(s) for s in segments]
        self.transitions = [Transition(s, d, c, -1, kind, LINES) for s, d, c, kind in transitions]
        self.actions = tuple(name for name, _ in actions)
        self._occ = dict(actions)
        self.features = {}
        self.anchors = np.zeros((n, 4), np.float32)
        self.pose = None
        self.root_motion = None

    def action(self, name):
        return SimpleNamespace(occurrences=self._occ[name])


def check_tables(asset, ks=(1, 2, 4)):
    for k in ks:
        g = PlaybackGraph(asset, k, 5)
        want = reference_alive_passes(g)
        assert g.alive.dtype == want.dtype and g.alive.shape == want.shape
        assert np.array_equal(g.alive, want), (k, g.alive.tolist(), want.tolist())
        assert g.alive.tolist() == reference_alive(g)
        for ai in range(len(g.actions)):
            ref = reference_distances(g, ai)
            assert g.dist[ai].tolist() == ref, (k, ai)
            starts = {s for s, _ in g.occurrences[ai]}
            for u in range(g.n):
                c = g.plan[ai][u]
                if not g.in_graph[u] or math.isinf(ref[u]):
                    assert c == UNREACHABLE
                    continue
                cont = 1 + (0 if u + 1 in starts else ref[u + 1]) if u + 1 < g.seg_end[u] else math.inf
                if c == CONTINUE:
                    assert cont == ref[u]
                else:
                    f = g.forks[c]
                    assert f.lo <= u <= f.src and cont > ref[u]


@st.composite
def small_graphs(draw):
    n = draw(st.integers(1, 40))
    # Segments: cut the frames into runs, each a segment or a gap; sometimes raw (overlapping)
    # spans, which the graph merges.
    if draw(st.booleans()):
        segs, u = [], 0
        while u < n:
            length = draw(st.integers(1, 8))
            if draw(st.integers(0, 3)):  # mostly segments, some gaps
                segs.append((u, min(n, u + length)))
            u += length
    else:
        spans = draw(st.lists(st.tuples(st.integers(0, n), st.integers(0, n)), max_size=4))
        segs = [(min(a, b), max(a, b)) for a, b in spans]
    node = st.integers(0, n - 1)
    cost = st.sampled_from([0.0, 0.5, 1.0, 2.0, math.inf])
    kind = st.sampled_from(["fork", "exit", "mirror"])
    trans = draw(st.lists(st.tuples(node, node, cost, kind), max_size=12))
    acts = []
    for name in ("a", "b")[: draw(st.integers(0, 2))]:
        occ = draw(st.lists(st.tuples(node, st.integers(1, 4)), max_size=3))
        acts.append((name, [(s, min(n, s + length)) for s, length in occ]))
    return GraphOnlyAsset(n, segs, trans, acts)


@settings(max_examples=400, deadline=None)
@given(small_graphs())
def test_alive_and_plans_match_the_references_on_random_small_graphs(asset):
    check_tables(asset)


def _chain(m, wrap=False, seg=2, gap=1):
    step = seg + gap
    n = step * m
    trans = [(step * i + seg - 1, step * (i + 1), 1.0, "exit") for i in range(m - 1)]
    if wrap:
        trans.append((step * (m - 1) + seg - 1, 0, 1.0, "exit"))
    return n, [(step * i, step * i + seg) for i in range(m)], trans


def _shapes():
    out = {}
    n, segs, tr = _chain(12)
    out["chain ending nowhere"] = (n, segs, tr, [("a", [(33, 35)])])
    out["chain that wraps (one cycle)"] = (n, segs, tr + [(34, 0, 1.0, "exit")], [("a", [(33, 35)])])
    n, segs, tr = _chain(10, seg=4, gap=0)
    out["chain of touching segments (merged into one)"] = (n, segs, tr, [("a", [(4, 6)])])
    n, segs, tr = _chain(10, seg=5, gap=2)
    # a cycle over segments 3..6, reached from the start, with a dead branch off it
    out["cycle in the middle of a chain, dead branch"] = (n, segs, tr + [(46, 21, 1.0, "fork"), (23, 60, 0.5, "exit")],
                                                       [("a", [(0, 3)]), ("b", [(63, 65)])])
    out["self-loop of one frame"] = (6, [(0, 6)], [(3, 3, 1.0, "fork")], [("a", [(0, 2)])])
    out["loop back within a segment, then dead tail"] = (20, [(0, 20)], [(12, 4, 1.0, "fork")], [("a", [(15, 18)])])
    out["only dead ends"] = (20, [(0, 6), (8, 14), (16, 20)], [(2, 9, 1.0, "exit"), (10, 17, 1.0, "exit")],
                             [("a", [(17, 19)])])
    out["transitions into gaps and back from them"] = (20, [(0, 6), (10, 16)],
                                                       [(3, 7, 1.0, "exit"), (8, 12, 1.0, "exit"), (14, 1, 1.0, "exit")],
                                                       [("a", [(11, 13)])])
    out["no transitions"] = (10, [(0, 10)], [], [("a", [(2, 4)])])
    out["two cycles joined one way"] = (30, [(0, 10), (12, 30)],
                                        [(8, 1, 1.0, "fork"), (5, 14, 1.0, "exit"), (28, 13, 0.5, "fork")],
                                        [("a", [(2, 5)]), ("b", [(20, 24)])])
    return out


@pytest.mark.parametrize("shape", sorted(_shapes()))
def test_alive_and_plans_match_the_references_on_chains_cycles_and_dead_ends(shape):
    n, segs, trans, acts = _shapes()[shape]
    check_tables(GraphOnlyAsset(n, segs, trans, acts))


def test_seeded_random_graphs_of_many_segments_match_the_references():
    # Larger than the property test's graphs: dozens of short segments and long dead chains.
    rng = np.random.default_rng(5)
    for case in range(40):
        m = int(rng.integers(5, 40))
        segs, u = [], 0
        for _ in range(m):
            length = int(rng.integers(1, 6))
            segs.append((u, u + length))
            u += length + int(rng.integers(0, 3))
        n = u + 1
        inside = [v for s, e in segs for v in range(s, e)]
        t = int(rng.integers(0, 2 * m))
        trans = [(int(rng.choice(inside)), int(rng.choice(inside)), 1.0, "exit") for _ in range(t)]
        acts = [("a", [(segs[-1][0], segs[-1][1])])]
        check_tables(GraphOnlyAsset(n, segs, trans, acts), ks=(1, 3))


@pytest.fixture(scope="module")
def chain_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("chain")


def test_sprite_on_a_long_chain_that_ends_nowhere(chain_dir):
    m, k = 300, 4
    a = chained_asset(chain_dir, m)
    s = Sprite(a, morph_frames=k)
    g = s.graph
    assert np.array_equal(g.alive, reference_alive_passes(g))
    assert not g.alive.any()
    # Every exit leads on to a dead end, so none is taken when idle: each segment wraps to 0.
    assert g.idle[:3] == [WRAP, WRAP, CONTINUE] and g.idle[3:6] == [WRAP, WRAP, CONTINUE]
    assert (g.wrap_start, g.wrap_dst) == (0, 1)
    # From segment i < m - 1 the action is one exit away per segment left: each exit's morph
    # shows the next segment's start as its first b frame, k frames on from the one before.
    dist = g.dist[0].tolist()
    assert dist == reference_distances(g, 0)
    for i in range(m - 1):
        assert dist[3 * i] == dist[3 * i + 1] == (m - 2 - i) * k + 1
        assert math.isinf(dist[3 * i + 2])
    assert math.isinf(dist[3 * (m - 1)]) and math.isinf(dist[3 * (m - 1) + 1])
    s.perform("a")
    path = s.planned_path
    assert [(p.src, p.dst) for p in path] == [(3 * i + 1, 3 * (i + 1)) for i in range(m - 1)]
    frames = round(s.time_until() * a.fps)
    assert frames == dist[0]
    taken = 0
    for step in range(1, frames + 1):
        s.update(1 / a.fps)
        ev = s.poll_events()
        taken += sum(e.kind == "transition" for e in ev)
        if any(e.kind == "started" for e in ev):
            break
    assert step == frames and taken == m - 1


def test_sprite_on_a_long_chain_that_wraps_plays_forever(chain_dir):
    m = 300
    a = chained_asset(chain_dir, m, wrap=True)
    g = playback_graph(a, 4, 30)
    assert np.array_equal(g.alive, reference_alive_passes(g))
    assert g.alive.tolist() == [u % 3 != 2 for u in range(3 * m)]
    # Idle, the sprite takes each segment's exit in turn (a k-frame morph each), never the wrap
    # dissolve, and comes round to the first segment again.
    s = Sprite(a)
    for _ in range(4 * (m + 1)):
        s.update(1 / a.fps)
    taken = [(e.via, e.src, e.dst) for e in s.poll_events() if e.kind == "transition"]
    assert taken[:m] == [("exit", 3 * i + 1, 3 * (i + 1) % (3 * m)) for i in range(m)]
