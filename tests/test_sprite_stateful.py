"""Random command sequences against the sprite, with invariants checked after every step.

Hypothesis drives perform / update / pause / resume / cancel / get_state /
set_state on a sprite and on a twin given the same commands (or restored from
the sprite's snapshot), and checks after every step that:

* ``current`` is a playable frame, or a morph whose frames, weight and lines
  are exactly those of a baked transition (or a dissolve without lines);
* every ``started`` is followed by ``finished`` or ``interrupted`` of that
  action before the next ``started``, and ``sprite.action`` agrees;
* every transition event is one of the asset's transitions, with its cost;
* the pending queue never exceeds ``max_pending``;
* the twin is identical (determinism, and exact snapshots).
"""

from __future__ import annotations

import atexit
import shutil
import tempfile
from pathlib import Path

import msgpack
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, initialize, invariant, precondition, rule

from peopletex.asset_format import load
from peopletex.errors import UnknownActionError
from peopletex.runtime.sprite import Sprite, SpriteError
from peopletex.runtime.views import FrameView, MorphView

from asset_builders import TINY, tiny_asset, write_asset

_ASSETS: list = []


def assets():
    """The assets the machine plays, written once per test session."""
    if not _ASSETS:
        d = Path(tempfile.mkdtemp(prefix="peopletex-stateful-"))
        atexit.register(shutil.rmtree, d, True)
        _ASSETS.append(tiny_asset(d))
        # a stretch with no way out, an action outside the graph, two segments
        _ASSETS.append(load(write_asset(
            d / "dead.ptex", 30, fps=12.0, source_start=7,
            motifs=[(0, [(4, 8), (12, 16)]), (1, [(24, 27)]), (2, [(20, 22)]), (3, [(6, 10)])],
            actions=[("a", 0), ("b", 1), ("gone", 2), ("overlap", 3)],
            transitions=[(19, 2, 1.0, "exit"), (10, 25, 0.2, "fork"), (6, 13, 0.4, "fork", 0)],
            segments=[(0, 20), (23, 30)])))
        # no transitions at all: only the wrap dissolve
        _ASSETS.append(load(write_asset(d / "bare.ptex", 9, motifs=[(0, [(2, 5)])], actions=[("a", 0)])))
        # mirrored joins: into the mirror image, one of them a turn in place
        _ASSETS.append(load(write_asset(d / "mirror.ptex", **dict(
            TINY, transitions=TINY["transitions"] + [(9, 30, 0.4, "mirror"), (29, 10, 0.5, "mirror"),
                                                     (20, 21, 0.3, "mirror")]))))
    return _ASSETS


STEPS = [0.0, 1 / 60, 1 / 30, 0.1, 0.35, 1.0, 4.0]


class SpriteMachine(RuleBasedStateMachine):
    @initialize(which=st.integers(0, 3), k=st.integers(1, 4), random=st.booleans(),
                seed=st.integers(0, (1 << 64) - 1), exit_time=st.sampled_from([0.5, 0.75, 1.0]),
                max_pending=st.integers(1, 4))
    def setup(self, which, k, random, seed, exit_time, max_pending):
        self.asset = assets()[which]
        self.kw = dict(seed=seed, random=random, morph_frames=k, exit_time=exit_time,
                       max_pending=max_pending, max_events=1 << 20)
        self.s = Sprite(self.asset, **self.kw)
        self.twin = Sprite(self.asset, **self.kw)
        self.g = self.s.graph
        self.names = list(self.asset.actions) + ["no_such_action"]
        self.open = None
        self.saved = None
        self.baked = {(t.src, t.dst, t.kind == "mirror"): t for t in self.asset.transitions}

    # -- commands ---------------------------------------------------------------

    @rule(i=st.integers(0, 4), queue=st.booleans())
    def perform(self, i, queue):
        name = self.names[i % len(self.names)]
        outcomes = []
        for sp in (self.s, self.twin):
            try:
                sp.perform(name, queue=queue)
                outcomes.append("ok")
            except UnknownActionError:
                outcomes.append("unknown")
            except SpriteError:
                assert queue and len(sp.pending) == self.kw["max_pending"]
                outcomes.append("full")
        assert outcomes[0] == outcomes[1]
        if outcomes[0] == "unknown":
            assert name == "no_such_action" or not self.g.occurrences[self.g.action_index[name]]

    @rule(i=st.integers(0, 3), queue=st.booleans(), facing=st.sampled_from([1, -1]))
    def perform_facing(self, i, queue, facing):
        """perform(facing=): a held facing, which snapshots (restore, clone) must carry."""
        name = self.names[i % len(self.names)]
        outcomes = []
        for sp in (self.s, self.twin):
            try:
                sp.perform(name, queue=queue, facing=facing)
                outcomes.append("ok")
            except UnknownActionError:
                outcomes.append("unknown")
            except SpriteError:  # queue=True behind a pending action
                assert queue and sp.pending
                outcomes.append("refused")
        assert outcomes[0] == outcomes[1]
        if outcomes[0] == "ok":
            state = self.s.get_state()
            assert state["hold"] == (state["turn"] or state["facing"]) == facing

    @rule(direction=st.sampled_from([1, -1]))
    def face(self, direction):
        for sp in (self.s, self.twin):
            sp.face(direction)
        assert self.s.turning == (direction != self.s.facing)

    @rule(dt=st.sampled_from(STEPS))
    def update(self, dt):
        self.s.update(dt)
        self.twin.update(dt)
        self.drain()

    @rule(n=st.integers(1, 12))
    def step_frames(self, n):
        """Cross ``n`` boundaries one at a time, checking each view follows from the one before."""
        k = self.g.k
        for _ in range(n):
            before = self.s.get_state()
            prev = self.s.current
            self.s.update(1 / self.g.fps)
            self.twin.update(1 / self.g.fps)
            now = self.s.current
            mj, ma, macap, mbase, mbstart, mf = self.s.get_state()["morph"]
            if before["paused"]:
                assert repr(now) == repr(prev)
                continue
            pmj = before["morph"][0]
            if 0 <= pmj < k - 1:  # inside a morph: the next morph frame of the same transition
                assert isinstance(now, MorphView) and mj == pmj + 1 and mf == before["morph"][5]
                assert now.frame_a == min(prev.frame_a + 1, macap)
                assert now.frame_b in (prev.frame_b, prev.frame_b + 1)
                continue
            x = prev.frame if isinstance(prev, FrameView) else prev.frame_b  # free at x
            if isinstance(now, FrameView):
                assert now.frame == x + 1 and x + 1 < self.g.seg_end[x]
            else:  # a launch from x: a starts right after x, b k frames before dst
                assert mj == 0 and ma == x + 1 and now.frame_a == min(x + 1, macap)
                if mf >= 0:
                    f = self.g.forks[mf]
                    assert f.lo <= x <= f.src and now.frame_b == max(f.dst - k, f.bstart)
                    assert now.lines is self.asset.transitions[f.index].lines
        self.drain()

    @rule()
    def pause(self):
        self.s.pause()
        self.twin.pause()

    @rule()
    def resume(self):
        self.s.resume()
        self.twin.resume()

    @rule()
    def cancel(self):
        self.s.cancel()
        self.twin.cancel()

    @rule()
    def snapshot(self):
        st_ = self.s.get_state()
        self.saved = msgpack.unpackb(msgpack.packb(st_), raw=False)
        assert self.saved == st_

    @precondition(lambda self: self.saved is not None)
    @rule()
    def restore(self):
        self.drain()
        self.s.set_state(self.saved)
        self.twin.set_state(self.saved)
        self.open = self.s.action

    @rule()
    def clone(self):
        """Replace the twin with a fresh sprite restored from the sprite's snapshot."""
        self.drain()
        fresh = Sprite(self.asset)
        fresh.set_state(self.s.get_state())
        self.twin = fresh

    # -- checks -----------------------------------------------------------------

    def drain(self, with_twin=True):
        ev = self.s.poll_events()
        if with_twin:
            tw = self.twin.poll_events()
            assert [(e.kind, e.action, e.frame, e.src, e.dst, e.via) for e in ev] == \
                   [(e.kind, e.action, e.frame, e.src, e.dst, e.via) for e in tw]
        ss = self.g.source_start
        for e in ev:
            if e.kind == "started":
                assert self.open is None, f"{e} while {self.open} is open"
                self.open = e.action
            elif e.kind in ("finished", "interrupted"):
                assert self.open == e.action, f"{e} but {self.open} is open"
                self.open = None
            else:
                assert e.kind == "transition"
                if e.via in ("fork", "exit", "mirror"):
                    t = self.baked[(e.src - ss, e.dst - ss, e.via == "mirror")]
                    assert e.cost == t.cost and e.via == t.kind
                else:
                    assert e.via in ("wrap", "dissolve") and e.cost is None
        assert self.s.action == self.open

    @invariant()
    def current_is_valid_and_as_baked(self):
        if not hasattr(self, "s"):
            return
        g, v = self.g, self.s.current
        state = self.s.get_state()
        mj, ma, macap, mbase, mbstart, mf = state["morph"]
        if isinstance(v, FrameView):
            assert mj == -1 and g.in_graph[v.frame] and v.frame == self.s.frame
            assert v.mirrored == (self.s.facing < 0)
            return
        mirror = mf >= 0 and g.fork_mirror[mf]
        assert v.mirror_b == mirror and v.mirrored == ((-self.s.facing if mirror else self.s.facing) < 0)
        assert isinstance(v, MorphView) and 0 <= mj < g.k
        assert g.in_graph[v.frame_a] and g.in_graph[v.frame_b]
        assert v.t == (mj + 1) / (g.k + 1) and 0 < v.t < 1
        assert v.frame_a == min(ma + mj, macap) and v.frame_b == max(mbase + mj, mbstart)
        if mf >= 0:
            f = g.forks[mf]
            t = self.asset.transitions[f.index]
            assert v.lines is t.lines
            assert (macap, mbase + g.k, mbstart) == (t.src, t.dst, g.seg_start[t.dst])
            assert f.lo <= ma - 1 <= t.src
        else:
            assert len(v.lines) == 0

    @invariant()
    def queue_is_bounded(self):
        if hasattr(self, "s"):
            assert len(self.s.pending) <= self.kw["max_pending"]

    @invariant()
    def twin_is_identical(self):
        if hasattr(self, "s"):
            assert repr(self.twin.current) == repr(self.s.current)
            assert self.twin.get_state() == self.s.get_state()

    def teardown(self):
        if not hasattr(self, "s"):
            return
        # With nothing more asked, whatever started must finish.
        self.s.resume()
        self.s.cancel()
        for _ in range(30):
            self.s.update(1.0)
        self.drain(with_twin=False)
        assert self.open is None and self.s.action is None


SpriteMachine.TestCase.settings = settings(
    max_examples=120, stateful_step_count=30, deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)
TestSprite = SpriteMachine.TestCase
