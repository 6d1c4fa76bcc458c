"""Sample footage: a drawn person performing known actions, with the truth known.

The test suite, the benchmarks and ``peopletex demo`` need footage of a person
that repeats a few actions, as the paper's actors did (section 2: "the actor is
recorded performing several combinations of the predefined sets of actions"),
without any file from outside the repository. :func:`generate` makes it: an
articulated 2-D figure (head, torso, upper and lower arms and legs, hands,
shoes) drawn with OpenCV's antialiased primitives over a green screen, a plain
wall or a textured plate, with seeded camera noise.

Every frame is rendered on demand from the script, so footage of any length
costs only its background, and the same seed gives the same bytes. The truth
comes with it: the person's alpha matte (:meth:`SampleFootage.mask`), the clean
plate (:attr:`SampleFootage.background`) and the action segments
(:attr:`SampleFootage.segments`).

The actions differ in their bounding-box trajectory, which is what the motif
search of section 2.2 runs on (the aspect ratio, bbox height / bbox width):

========  ================================================================
``wave``  the image-right arm goes up overhead and waves three times:
          taller, aspect above the standing value and oscillating
``squat`` the pelvis drops with the feet planted, knees out, hands in front:
          shorter, a long U-shaped dip of the aspect
``kick``  the image-right leg chambers and kicks out sideways, the body leans
          away: much wider, one sharp deep V of the aspect
``jump``  two star jumps (crouch, flight with arms up and out and legs
          spread, land): the whole box rises, two deep dips of the aspect
========  ================================================================

Run ``python -m peopletex.demos.sample_footage OUT.mp4`` to write a clip.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from bisect import bisect_right
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any, NamedTuple

import cv2
import numpy as np

from ..errors import PeopletexError, UnknownActionError

__all__ = [
    "ACTIONS",
    "actions_found",
    "ACTION_SECONDS",
    "BACKGROUNDS",
    "FIGURES",
    "Figure",
    "IDLE",
    "MORE_ACTIONS",
    "STRIDE",
    "WALKS",
    "SampleFootage",
    "ScriptItem",
    "Segment",
    "generate",
    "min_frames",
    "walking_script",
    "write_video",
]

ACTIONS: tuple[str, ...] = ("wave", "squat", "kick", "jump")
"""The built-in actions, the letters the baker should find."""

IDLE = "idle"
"""The rest pose between actions (never a segment)."""

ACTION_SECONDS: Mapping[str, float] = {"wave": 1.5, "squat": 1.3, "kick": 1.0, "jump": 1.4}
"""Nominal length of each action in seconds (each repetition varies it by up to 10 %)."""

MORE_ACTIONS: tuple[str, ...] = ("reach", "punch", "raise", "march", "side_bend", "clap")
"""Further actions a script may name (the default script uses :data:`ACTIONS` only):
``reach`` both arms overhead, up on the toes; ``punch`` four punches out to the
sides from a guard; ``raise`` a lateral raise of both arms; ``march`` four knees
up toward the camera; ``side_bend`` a lean to each side, the far arm overhead;
``clap`` three claps overhead, arms in front."""

WALKS: tuple[str, ...] = ("walk_left", "walk_right")
"""Actions that travel: the figure side-steps, stride by stride, from the previous
item's ``x`` to its own (to image left or right, as named; a stride covers at most
:data:`STRIDE` of the width), arms swinging. A script may name them; the default
script does not."""

STRIDE = 0.07
"""The longest stride of a walk, as a fraction of the frame width."""

BACKGROUNDS: tuple[str, ...] = ("green", "plain", "textured")

DEFAULT_FRAMES = 600
MIN_REPEATS = 3
TEMPO_VARIATION = 0.10
AMPLITUDE_VARIATION = 0.10
REST_SECONDS = (0.5, 1.5)  # range of a rest when the footage is long enough
MIN_REST_SECONDS = 0.15

# Body proportions in units of the standing height S (feet on the ground to the top of the head).
_HEIGHT = 0.68  # S as a fraction of the frame height
_GROUND = 0.93  # the ground line (soles), as a fraction of the frame height
_REACH = 0.62  # widest half-extent of any pose from the body centre, in S (the kick)
_HIP_Y = 0.52  # hip joints above the ground
_ANKLE_Y = 0.04  # ankles above the ground
_HIP_X = 0.06  # hip joints either side of the centre
_FOOT_X = 0.075  # ankles either side of the centre when standing
_NECK = 0.30  # pelvis to the base of the neck
_SHOULDER = (0.115, 0.275)  # shoulder joints: out, up from the pelvis
_HEAD = 0.115  # base of the neck to the centre of the head
_HEAD_R = 0.066
_UPPER_ARM, _FOREARM = 0.17, 0.15
_WIDTH = {"upper_arm": 0.06, "forearm": 0.05, "thigh": 0.088, "shin": 0.07, "neck": 0.052}
_HAND_R = 0.03
_IDLE_ARM = (0.10, 0.10)  # shoulder and elbow angle of the rest pose (radians from hanging)

# Clothing and skin, BGR, chosen far from every background's colours.
_SKIN = (120, 160, 215)
_SHIRT = (45, 60, 200)
_TROUSERS = (80, 50, 40)
_SHOES = (32, 30, 34)
_HAIR = (30, 45, 75)
_LIGHT = np.array([-0.45, -0.89])  # light from the upper left (image coordinates, y down)

@dataclass(frozen=True)
class Figure:
    """Build and clothes of a drawn person (lengths in units of the standing height S, colours BGR)."""

    hip_y: float = _HIP_Y
    neck: float = _NECK
    shoulder: tuple[float, float] = _SHOULDER
    head: float = _HEAD
    head_r: float = _HEAD_R
    upper_arm: float = _UPPER_ARM
    forearm: float = _FOREARM
    girth: float = 1.0  # limb and neck widths relative to _WIDTH
    torso: float = 1.0  # shirt and hips width relative to the default cut
    skin: tuple[int, int, int] = _SKIN
    shirt: tuple[int, int, int] = _SHIRT
    trousers: tuple[int, int, int] = _TROUSERS
    shoes: tuple[int, int, int] = _SHOES
    hair: tuple[int, int, int] = _HAIR

    @property
    def leg(self) -> float:
        """Thigh and shin length: just over half the standing hip-ankle distance."""
        return math.hypot(0.5 * math.hypot(self.hip_y - _ANKLE_Y, _FOOT_X - _HIP_X), 0.008)


FIGURES: Mapping[str, Figure] = {
    "ada": Figure(),
    # Stockier, longer-armed, shorter-legged, in other clothes: footage to report on
    # when the defaults were tuned on "ada".
    "ben": Figure(hip_y=0.48, neck=0.32, shoulder=(0.135, 0.29), head=0.11, head_r=0.072,
                  upper_arm=0.185, forearm=0.165, girth=1.25, torso=1.22,
                  skin=(95, 125, 175), shirt=(40, 125, 235), trousers=(70, 62, 58),
                  shoes=(230, 230, 235), hair=(25, 25, 30)),
}
"""The drawn people: ``ada`` (the default) and ``ben``."""


_SHIFT = 4  # OpenCV fixed-point bits: coordinates are drawn to 1/16 pixel
_ONE = 1 << _SHIFT


class Segment(NamedTuple):
    """One true action segment: frames ``start`` to ``end`` (end exclusive)."""

    action: str
    start: int
    end: int


@dataclass(frozen=True)
class ScriptItem:
    """One entry of the footage's script.

    Attributes
    ----------
    action : str
        An action of :data:`ACTIONS`, or :data:`IDLE` for a rest.
    start, end : int
        Frames, end exclusive.
    amplitude : float
        Size of the movement relative to the nominal action (1.0 = nominal).
    x : float
        Horizontal position of the body during the item, as a fraction of the frame
        width from its centre. A rest walks from the previous item's position to this one.
    """

    action: str
    start: int
    end: int
    amplitude: float = 1.0
    x: float = 0.0

    @property
    def frames(self) -> int:
        return self.end - self.start


@dataclass
class _Pose:
    """Pose parameters of the figure (lengths in units of S, angles in radians)."""

    x: float = 0.0  # body centre, pixels from the frame centre
    lift: float = 0.0  # whole body raised off the ground
    drop: float = 0.0  # pelvis lowered with the feet planted
    lean: float = 0.0  # upper body rotated about the pelvis, + toward image right
    head_tilt: float = 0.0
    # per side (index 0: image left, 1: image right): shoulder angle from hanging
    # (outward +), elbow angle relative to the upper arm, and the projected length
    # factor of the arm (1 in the image plane, less when it points at the camera)
    arms: list[list[float]] = field(default_factory=lambda: [list(_IDLE_ARM) + [1.0] for _ in range(2)])
    # per side: ankle offset from the standing position, outward and up
    feet: list[list[float]] = field(default_factory=lambda: [[0.0, 0.0], [0.0, 0.0]])
    # per side: how much of the knee bend shows sideways (1 = all, less = toward the camera)
    splay: list[float] = field(default_factory=lambda: [1.0, 1.0])


_SIDES = (-1, 1)


def _smooth(t: float) -> float:
    """Smoothstep of ``t`` clamped to [0, 1]."""
    t = 0.0 if t < 0.0 else 1.0 if t > 1.0 else t
    return t * t * (3.0 - 2.0 * t)


def _keys(u: float, keys: Sequence[tuple[float, float]]) -> float:
    """Value at ``u`` of keyframes ``(u_k, v_k)``, eased with smoothstep between keys."""
    if u <= keys[0][0]:
        return keys[0][1]
    for (u0, v0), (u1, v1) in zip(keys, keys[1:]):
        if u <= u1:
            return v0 + (v1 - v0) * _smooth((u - u0) / (u1 - u0))
    return keys[-1][1]


def _lerp(a: float, b: float, t: float) -> float:
    return a + (b - a) * t


# --------------------------------------------------------------------------- actions
# Each takes the rest pose and the phase u in [0, 1) of the action and moves the
# pose; at u = 0 and u = 1 each one is exactly the rest pose, so joins are smooth.


def _pose_wave(p: _Pose, u: float, a: float) -> None:
    raised = _keys(u, [(0.0, 0.0), (0.2, 1.0), (0.8, 1.0), (1.0, 0.0)])
    waving = _keys(u, [(0.15, 0.0), (0.25, 1.0), (0.75, 1.0), (0.85, 0.0)])
    arm = p.arms[1]
    arm[0] = _lerp(arm[0], 2.9 + 0.1 * (a - 1.0), raised)
    # The forearm swings between upright and over the head, so the box grows taller, not wider.
    arm[1] = _lerp(arm[1], 0.3, raised) + waving * 0.32 * a * math.sin(2 * math.pi * 3 * (u - 0.2) / 0.6)
    # The arm goes up in front of the body (toward the camera), so it looks short on the way.
    arm[2] = 1.0 - 0.92 * math.sin(arm[0]) ** 2 * min(1.0, 4.0 * raised)
    p.head_tilt = -0.08 * raised


def _pose_squat(p: _Pose, u: float, a: float) -> None:
    d = _keys(u, [(0.0, 0.0), (0.35, 1.0), (0.62, 1.0), (1.0, 0.0)])
    p.drop = 0.20 * a * d
    for k in range(2):
        p.splay[k] = _lerp(1.0, 0.55, d)
        p.feet[k][0] = 0.02 * d
        arm = p.arms[k]
        arm[0] = _lerp(arm[0], 0.5, d)
        arm[1] = _lerp(arm[1], -1.5, d)
        arm[2] = _lerp(1.0, 0.55, d)


def _pose_kick(p: _Pose, u: float, a: float) -> None:
    body = _keys(u, [(0.0, 0.0), (0.3, 1.0), (0.7, 1.0), (1.0, 0.0)])
    p.drop = 0.02 * body  # the standing knee gives a little
    # Kicking ankle, relative to the hip joint (out, up): planted, chambered, extended.
    rest = (_FOOT_X - _HIP_X, _ANKLE_Y - (_HIP_Y - p.drop))
    chamber = (0.12, -0.30)
    angle = math.radians(70.0) * a
    extend = (0.475 * math.sin(angle), -0.475 * math.cos(angle))
    knots = [(0.0, rest), (0.12, rest), (0.32, chamber), (0.48, extend), (0.58, extend),
             (0.72, chamber), (0.9, rest), (1.0, rest)]
    rel = [_keys(u, [(t, v[c]) for t, v in knots]) for c in range(2)]
    # Back to the ankle parameters (offset from the standing ankle, out and up, feet planted).
    p.feet[1][0] = _HIP_X + rel[0] - _FOOT_X
    p.feet[1][1] = (_HIP_Y - p.drop + rel[1]) - _ANKLE_Y
    p.lean = -0.22 * body
    p.arms[0][0] = _lerp(p.arms[0][0], 0.9, body)
    p.arms[1][0] = _lerp(p.arms[1][0], 0.5, body)
    p.arms[1][1] = _lerp(p.arms[1][1], -0.6, body)


def _pose_jump(p: _Pose, u: float, a: float) -> None:
    v = (2.0 * u) % 1.0  # two hops
    p.drop = _keys(v, [(0.0, 0.0), (0.18, 0.07), (0.3, 0.0), (0.72, 0.0), (0.84, 0.07), (1.0, 0.0)])
    if 0.3 < v < 0.72:
        tau = (v - 0.3) / 0.42
        p.lift = 4.0 * 0.12 * a * tau * (1.0 - tau)
    up = _keys(v, [(0.0, 0.0), (0.18, 0.12), (0.36, 1.0), (0.62, 1.0), (0.86, 0.0), (1.0, 0.0)])
    spread = _keys(v, [(0.28, 0.0), (0.45, 1.0), (0.6, 1.0), (0.74, 0.0)])
    for k in range(2):
        p.arms[k][0] = _lerp(p.arms[k][0], 2.2 * a, up)
        p.arms[k][1] = _lerp(p.arms[k][1], 0.05, up)
        p.feet[k][0] = 0.09 * a * spread
        p.splay[k] = _lerp(1.0, 0.6, p.drop / 0.07)


def _pose_reach(p: _Pose, u: float, a: float) -> None:
    up = _keys(u, [(0.0, 0.0), (0.3, 1.0), (0.7, 1.0), (1.0, 0.0)])
    toes = _keys(u, [(0.25, 0.0), (0.4, 1.0), (0.6, 1.0), (0.75, 0.0)])
    p.lift = 0.035 * a * toes  # up on the toes at the top
    for k in range(2):
        p.arms[k][0] = _lerp(p.arms[k][0], 2.75 + 0.1 * (a - 1.0), up)
        p.arms[k][1] = _lerp(p.arms[k][1], 0.0, up)
        p.feet[k][1] = -p.lift * 0.6  # the toes stay down: the heels rise


def _pose_punch(p: _Pose, u: float, a: float) -> None:
    guard = _keys(u, [(0.0, 0.0), (0.12, 1.0), (0.88, 1.0), (1.0, 0.0)])
    p.drop = 0.03 * guard
    for k in range(2):
        p.feet[k][0] = 0.03 * guard
        p.arms[k][0] = _lerp(p.arms[k][0], 0.7, guard)
        p.arms[k][1] = _lerp(p.arms[k][1], -2.3, guard)
        p.arms[k][2] = _lerp(1.0, 0.8, guard)
    for n in range(4):  # left, right, left, right, straight out to the side
        k = n % 2
        c = 0.19 + 0.2 * n
        hit = _keys(u, [(c - 0.08, 0.0), (c - 0.01, 1.0), (c + 0.02, 1.0), (c + 0.09, 0.0)])
        if hit > 0.0:
            arm = p.arms[k]
            arm[0] = _lerp(arm[0], 1.5 + 0.1 * (a - 1.0), hit)
            arm[1] = _lerp(arm[1], 0.0, hit)
            arm[2] = _lerp(arm[2], 1.0, hit)
            p.lean = 0.08 * hit * (1 if k == 1 else -1)


def _pose_raise(p: _Pose, u: float, a: float) -> None:
    lift = _keys(u, [(0.0, 0.0), (0.1, 0.0), (0.45, 1.0), (0.6, 1.0), (0.95, 0.0), (1.0, 0.0)])
    for k in range(2):
        p.arms[k][0] = _lerp(p.arms[k][0], 1.55 * a, lift)
        p.arms[k][1] = _lerp(p.arms[k][1], 0.15, lift)
    p.head_tilt = 0.0


def _pose_march(p: _Pose, u: float, a: float) -> None:
    for n in range(4):  # knees up toward the camera, left and right in turn
        k = n % 2
        c = 0.125 + 0.25 * n
        knee = _keys(u, [(c - 0.12, 0.0), (c, 1.0), (c + 0.12, 0.0)])
        if knee > 0.0:
            p.feet[k][1] += 0.2 * a * knee
            p.splay[k] = _lerp(1.0, 0.25, knee)
            p.arms[1 - k][0] = _lerp(p.arms[1 - k][0], 0.35, knee)
            p.arms[1 - k][1] = _lerp(p.arms[1 - k][1], -1.4, knee)
            p.arms[1 - k][2] = _lerp(1.0, 0.6, knee)


def _pose_side_bend(p: _Pose, u: float, a: float) -> None:
    side = _keys(u, [(0.0, 0.0), (0.25, 1.0), (0.4, 1.0), (0.5, 0.0), (0.75, -1.0), (0.9, -1.0), (1.0, 0.0)])
    p.lean = 0.38 * a * side
    k_up = 0 if side > 0 else 1  # the arm on the far side goes over the head
    w = abs(side)
    p.arms[k_up][0] = _lerp(p.arms[k_up][0], 2.6, w)
    p.arms[k_up][1] = _lerp(p.arms[k_up][1], 0.5, w)
    p.head_tilt = 0.1 * side


def _pose_clap(p: _Pose, u: float, a: float) -> None:
    up = _keys(u, [(0.0, 0.0), (0.2, 1.0), (0.8, 1.0), (1.0, 0.0)])
    beat = 0.5 - 0.5 * math.cos(2 * math.pi * 3 * (u - 0.2) / 0.6) if 0.2 < u < 0.8 else 0.0
    for k in range(2):
        arm = p.arms[k]
        # Arms go up in front toward the camera, opening and meeting overhead three times.
        arm[0] = _lerp(arm[0], 2.5 + 0.35 * a * (1.0 - beat), up)
        arm[1] = _lerp(arm[1], 0.35 + 0.25 * beat, up)
        arm[2] = 1.0 - 0.5 * math.sin(arm[0]) ** 2 * min(1.0, 3.0 * up)


_ACTION_POSES = {"wave": _pose_wave, "squat": _pose_squat, "kick": _pose_kick, "jump": _pose_jump,
                 "reach": _pose_reach, "punch": _pose_punch, "raise": _pose_raise, "march": _pose_march,
                 "side_bend": _pose_side_bend, "clap": _pose_clap}


def _walk(p: _Pose, u: float, x0: float, x1: float, scale: float, width: int) -> None:
    """Walk from ``x0`` to ``x1`` (pixels) at phase ``u``: equal strides of at most
    :data:`STRIDE` of the ``width``, each a side-step, arms swinging."""
    strides = max(2, math.ceil(abs(x1 - x0) / (STRIDE * width) - 1e-9))
    j = min(int(u * strides), strides - 1)
    a, b = x0 + (x1 - x0) * j / strides, x0 + (x1 - x0) * (j + 1) / strides
    _sidestep(p, u * strides - j, a, b, scale)
    swing = 0.18 * math.sin(math.pi * _smooth(u * strides - j)) * math.sin(math.pi * min(1.0, 4 * u, 4 * (1 - u)))
    for k, s in enumerate(_SIDES):
        p.arms[k][0] += swing * (1 if (j + k) % 2 else -0.5)


def _rest_pose(t: float) -> _Pose:
    """The idle pose at time ``t`` seconds: standing, arms swaying a little as it breathes."""
    p = _Pose()
    for k, s in enumerate(_SIDES):
        p.arms[k][0] += 0.025 * math.sin(2 * math.pi * t / 3.1 + 0.7 * s)
    return p


def _sidestep(p: _Pose, tau: float, x0: float, x1: float, scale: float) -> None:
    """Walk from ``x0`` to ``x1`` (pixels) during a rest at phase ``tau``: lead foot, then the other."""
    dx = x1 - x0
    if abs(dx) < 0.5:
        p.x = x1
        return
    lead = _smooth((tau - 0.15) / 0.35)
    trail = _smooth((tau - 0.45) / 0.35)
    mid = 0.5 * (lead + trail)
    p.x = x0 + dx * mid
    k_lead = 1 if dx > 0 else 0  # index of the foot on the side it walks toward
    for k, phase, lo in ((k_lead, lead, 0.15), (1 - k_lead, trail, 0.45)):
        s = _SIDES[k]
        p.feet[k][0] += s * dx * (phase - mid) / scale
        p.feet[k][1] += 0.03 * math.sin(math.pi * _smooth((tau - lo) / 0.35)) * min(1.0, abs(dx) / (0.05 * scale))


# --------------------------------------------------------------------------- the figure


def _joints(p: _Pose, scale: float, cx0: float, ground: float, fig: Figure) -> dict[str, np.ndarray]:
    """Joint positions in image pixels for pose ``p``."""
    S = scale
    cx = cx0 + p.x
    pelvis = np.array([cx, ground - (fig.hip_y - p.drop + p.lift) * S])
    up = np.array([math.sin(p.lean), -math.cos(p.lean)])
    right = np.array([math.cos(p.lean), math.sin(p.lean)])

    def body(a: float, b: float) -> np.ndarray:
        return pelvis + (a * right + b * up) * S

    j: dict[str, np.ndarray] = {"pelvis": pelvis, "neck": body(0.0, fig.neck)}
    head_up = np.array([math.sin(p.lean + p.head_tilt), -math.cos(p.lean + p.head_tilt)])
    j["head"] = j["neck"] + head_up * fig.head * S
    j["head_up"] = head_up
    for k, s in enumerate(_SIDES):
        name = "l" if s < 0 else "r"
        sh = body(s * fig.shoulder[0], fig.shoulder[1])
        th_s, th_e, reach = p.arms[k]

        def along(theta: float) -> np.ndarray:
            return s * math.sin(theta) * right - math.cos(theta) * up

        elbow = sh + along(th_s) * fig.upper_arm * reach * S
        d2 = along(th_s + th_e)
        wrist = elbow + d2 * fig.forearm * reach * S
        j[f"shoulder_{name}"], j[f"elbow_{name}"], j[f"wrist_{name}"] = sh, elbow, wrist
        j[f"hand_{name}"] = wrist + d2 * 0.6 * _HAND_R * S
        # Legs: two-bone IK from the hip to the ankle, the knee bending outward.
        hip = pelvis + np.array([s * _HIP_X * S, 0.0])
        fdx, fdy = p.feet[k]
        ankle = np.array([cx + s * (_FOOT_X + fdx) * S, ground - (_ANKLE_Y + fdy + p.lift) * S])
        leg = ankle - hip
        d = float(math.hypot(leg[0], leg[1]))
        reach_max = 2.0 * fig.leg * S * 0.999
        if d > reach_max:
            ankle = hip + leg * (reach_max / d)
            leg, d = ankle - hip, reach_max
        v = leg / d
        h = math.sqrt(max(0.0, (fig.leg * S) ** 2 - (0.5 * d) ** 2))
        knee = hip + 0.5 * leg + np.array([s * v[1], -s * v[0]]) * h * p.splay[k]
        j[f"hip_{name}"], j[f"knee_{name}"], j[f"ankle_{name}"] = hip, knee, ankle
    return j


def _fx(p: np.ndarray) -> tuple[int, int]:
    """A point in OpenCV's fixed point (``_SHIFT`` fractional bits)."""
    x, y = p.tolist()
    return math.floor(x * _ONE + 0.5), math.floor(y * _ONE + 0.5)


@lru_cache(maxsize=None)
def _shade(colour: tuple[int, int, int], k: float) -> tuple[int, int, int]:
    return tuple(int(min(255, max(0, round(c * k)))) for c in colour)  # type: ignore[return-value]


class _Ops:
    """Drawing operations of one figure: silhouette ones go into the mask too."""

    def __init__(self) -> None:
        self.ops: list[tuple] = []

    def capsule(self, p0: np.ndarray, p1: np.ndarray, width: float, colour) -> None:
        t = max(1, int(round(width)))
        self.ops.append(("line", True, _shade(colour, 0.72), _fx(p0), _fx(p1), t))
        if t < 5:
            self.ops.append(("line", False, colour, _fx(p0), _fx(p1), max(1, t - 2)))
            return
        d = p1 - p0
        n = float(math.hypot(d[0], d[1]))
        normal = np.array([-d[1], d[0]]) / n if n > 1e-6 else -_LIGHT
        if normal @ _LIGHT < 0:
            normal = -normal
        for frac, k in ((0.62, 1.0), (0.26, 1.28)):
            ti = max(1, int(round(t * frac)))
            off = max(0.0, 0.5 * (t - ti) - 1.0) * 0.8
            q = normal * off
            self.ops.append(("line", False, _shade(colour, k), _fx(p0 + q), _fx(p1 + q), ti))

    def disc(self, c: np.ndarray, r: float, colour) -> None:
        self.ops.append(("circle", True, _shade(colour, 0.75), _fx(c), int(round(r * _ONE))))
        if r >= 3:
            self.ops.append(("circle", False, colour, _fx(c + _LIGHT * 0.15 * r), int(round(0.78 * r * _ONE))))
            self.ops.append(("circle", False, _shade(colour, 1.2), _fx(c + _LIGHT * 0.4 * r), int(round(0.3 * r * _ONE))))

    def poly(self, pts: np.ndarray, colour, scale: float) -> None:
        fixed = np.round(pts * _ONE).astype(np.int32)
        self.ops.append(("poly", True, _shade(colour, 0.75), fixed))
        c = pts.mean(axis=0)
        inner = c + 0.8 * (pts - c) + _LIGHT * 0.006 * scale
        self.ops.append(("poly", False, colour, np.round(inner * _ONE).astype(np.int32)))

    def ellipse(self, c: np.ndarray, axes: tuple[float, float], angle: float, a0: float, a1: float,
                colour, silhouette: bool = True) -> None:
        ax = (max(1, int(round(axes[0] * _ONE))), max(1, int(round(axes[1] * _ONE))))
        self.ops.append(("ellipse", silhouette, colour, _fx(c), ax, angle, a0, a1))


def _figure_ops(j: dict[str, np.ndarray], S: float, fig: Figure) -> list[tuple]:
    """The figure as drawing operations, back to front."""
    o = _Ops()
    for name in ("l", "r"):
        s = -1 if name == "l" else 1
        hip, knee, ankle = j[f"hip_{name}"], j[f"knee_{name}"], j[f"ankle_{name}"]
        o.capsule(hip, knee, _WIDTH["thigh"] * fig.girth * S, fig.trousers)
        o.capsule(knee, ankle, _WIDTH["shin"] * fig.girth * S, fig.trousers)
        shin = ankle - knee
        angle = math.degrees(math.atan2(shin[1], shin[0])) - 90.0
        c = ankle + np.array([s * 0.012 * S, 0.018 * S])
        o.ellipse(c, (0.042 * S, 0.022 * S), angle, 0, 360, fig.shoes)
    pelvis, neck = j["pelvis"], j["neck"]
    up = (neck - pelvis) / (fig.neck * S)
    right = np.array([-up[1], up[0]])

    def body(a: float, b: float) -> np.ndarray:
        return pelvis + (a * fig.torso * right + b * up) * S

    # Trousers over the hips, then the shirt from the waist to the shoulders.
    o.poly(np.array([body(-0.095, 0.08), body(0.095, 0.08), body(0.105, -0.035), body(-0.105, -0.035)]),
           fig.trousers, S)
    shirt = np.array([body(-0.09, 0.06), body(-0.1, 0.16), body(-0.13, 0.255), body(-0.11, 0.305),
                      body(0.11, 0.305), body(0.13, 0.255), body(0.1, 0.16), body(0.09, 0.06)])
    o.poly(shirt, fig.shirt, S)
    o.capsule(neck - up * 0.01 * S, neck + up * 0.05 * S, _WIDTH["neck"] * fig.girth * S, fig.skin)
    head, head_up = j["head"], j["head_up"]
    o.disc(head, fig.head_r * S, fig.skin)
    hair_angle = math.degrees(math.atan2(head_up[1], head_up[0])) + 90.0
    o.ellipse(head - head_up * 0.004 * S, (fig.head_r * 1.06 * S, fig.head_r * 1.08 * S), hair_angle, 180, 360, fig.hair)
    for name in ("l", "r"):
        sh, elbow, wrist = j[f"shoulder_{name}"], j[f"elbow_{name}"], j[f"wrist_{name}"]
        o.capsule(sh, elbow, _WIDTH["upper_arm"] * fig.girth * S, fig.shirt)
        o.capsule(elbow, wrist, _WIDTH["forearm"] * fig.girth * S, fig.skin)
        o.disc(j[f"hand_{name}"], _HAND_R * fig.girth * S, fig.skin)
    return o.ops


def _paint(img: np.ndarray, ops: list[tuple], mask: bool = False) -> None:
    """Draw ``ops`` on ``img`` (antialiased); with ``mask``, only the silhouette, in 255."""
    aa = cv2.LINE_AA
    for op in ops:
        if mask and not op[1]:
            continue
        colour = 255 if mask else op[2]
        kind = op[0]
        if kind == "line":
            cv2.line(img, op[3], op[4], colour, op[5], aa, _SHIFT)
        elif kind == "circle":
            cv2.circle(img, op[3], op[4], colour, -1, aa, _SHIFT)
        elif kind == "poly":
            cv2.fillPoly(img, [op[3]], colour, aa, _SHIFT)
        else:
            cv2.ellipse(img, op[3], op[4], op[5], op[6], op[7], colour, -1, aa, _SHIFT)


# --------------------------------------------------------------------------- backgrounds


def _field(rng: np.random.Generator, size: tuple[int, int], cells: tuple[int, int]) -> np.ndarray:
    """A smooth random field of unit-ish amplitude, (H, W) float32."""
    w, h = size
    grid = rng.standard_normal((cells[1] + 3, cells[0] + 3)).astype(np.float32)
    big = cv2.resize(grid, (w + 2 * (w // cells[0] + 1), h + 2 * (h // cells[1] + 1)),
                     interpolation=cv2.INTER_CUBIC)
    ox, oy = w // cells[0] + 1, h // cells[1] + 1
    return big[oy:oy + h, ox:ox + w]


def _make_background(kind: str, size: tuple[int, int], rng: np.random.Generator, ground: float) -> np.ndarray:
    w, h = size
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    xn, yn = xx / max(1, w - 1) - 0.5, yy / max(1, h - 1) - 0.5
    if kind == "green":
        light = 1.0 + 0.06 * _field(rng, size, (4, 3)) - 0.35 * (xn * xn + yn * yn) + 0.05 * xn
        folds = 0.015 * np.sin(xx * (2 * math.pi / max(8.0, w / 9.0)) + rng.uniform(0, 6.3))
        img = np.array([60, 172, 45], np.float32) * (light + folds)[..., None]
    elif kind == "plain":
        wall = 178.0 - 40.0 * (yn + 0.5) + 12.0 * xn + 3.0 * _field(rng, size, (5, 4))
        img = wall[..., None] * np.array([0.97, 1.0, 1.03], np.float32)
        floor_y = ground - 0.035 * h
        floor = (128.0 + 30.0 * (yy - floor_y) / max(1.0, h - floor_y))[..., None] * np.array(
            [1.0, 1.0, 0.96], np.float32)
        t = np.clip((yy - floor_y) / 1.5 + 0.5, 0.0, 1.0)[..., None]
        img = img * (1 - t) + floor * t
        img -= 25.0 * np.exp(-(((yy - floor_y) / 1.2) ** 2))[..., None]  # the skirting line
    elif kind == "textured":
        f = (0.5 * _field(rng, size, (5, 4)) + 0.3 * _field(rng, size, (17, 13))
             + 0.2 * _field(rng, size, (53, 40)))
        grain = rng.standard_normal((h, w)).astype(np.float32)
        mix = np.clip(0.5 + 0.6 * f, 0.0, 1.0)[..., None]
        c0, c1 = np.array([118, 132, 150], np.float32), np.array([155, 150, 138], np.float32)
        value = (1.0 + 0.18 * _field(rng, size, (9, 7)) + 0.05 * grain)[..., None]
        img = (c0 * (1 - mix) + c1 * mix) * value
    else:
        raise PeopletexError(f"unknown background {kind!r}: use one of {', '.join(BACKGROUNDS)}")
    return np.clip(np.round(img), 0, 255).astype(np.uint8)


# --------------------------------------------------------------------------- scripts


def actions_found(segments: Sequence[Segment], motifs) -> int:
    """How many planted actions one motif captures: most of their segments, few strays.

    An action counts as found when one motif's occurrences (``(start, end)``
    frame ranges, end exclusive) cover at least two thirds of the action's
    segments (each by half its length) and at least two thirds of the
    occurrences lie on a segment of that action.
    """

    def ov(a, b):
        return max(0, min(a[1], b[1]) - max(a[0], b[0]))

    found = 0
    for action in sorted({s.action for s in segments}):
        segs = [(s.start, s.end) for s in segments if s.action == action]
        for mo in motifs:
            rec = np.mean([any(ov(o, s) >= 0.5 * (s[1] - s[0]) for o in mo.occurrences) for s in segs])
            prec = np.mean([any(ov(o, s) >= 0.5 * min(o[1] - o[0], s[1] - s[0]) for s in segs)
                            for o in mo.occurrences])
            if rec >= 0.66 and prec >= 0.66:
                found += 1
                break
    return found


def min_frames(fps: float = 30.0) -> int:
    """Fewest frames for the default script to hold each action :data:`MIN_REPEATS` times at ``fps``."""
    rest_min = max(1, math.ceil(MIN_REST_SECONDS * fps))
    per_round = sum(ACTION_SECONDS.values()) * fps * (1 + TEMPO_VARIATION) + len(ACTIONS) * (rest_min + 1)
    return int(math.ceil(MIN_REPEATS * per_round)) + rest_min


def _default_script(n: int, fps: float, rng: np.random.Generator, drift: float) -> list[ScriptItem]:
    """Shuffled rounds of every action with rests between, fitted to ``n`` frames.

    Each round holds each action once, in a new order (never the same action twice
    in a row). The number of rounds is what fits with rests of about 0.5 to 1.5 s,
    and at least :data:`MIN_REPEATS` where that fits with short rests; footage
    shorter than one round gets as many actions of one round as fit.
    """
    rest_min = max(1, math.ceil(MIN_REST_SECONDS * fps))
    nominal = {a: ACTION_SECONDS[a] * fps for a in ACTIONS}
    round_len = sum(nominal.values())
    rest_nominal = 0.5 * sum(REST_SECONDS) * fps
    rounds = int(n // (round_len + len(ACTIONS) * rest_nominal))
    if rounds < MIN_REPEATS:
        fit = int((n - rest_min) // (round_len * (1 + TEMPO_VARIATION) + len(ACTIONS) * (rest_min + 1)))
        rounds = max(rounds, min(MIN_REPEATS, fit))
    order: list[str] = []
    for _ in range(rounds):
        perm = [ACTIONS[i] for i in rng.permutation(len(ACTIONS))]
        if order and perm[0] == order[-1]:
            perm[0], perm[-1] = perm[-1], perm[0]
        order += perm
    if rounds == 0:  # shorter than a round: as many actions of one shuffled round as fit
        budget = n - rest_min
        for i in rng.permutation(len(ACTIONS)):
            need = nominal[ACTIONS[i]] * (1 + TEMPO_VARIATION) + 1 + rest_min
            if need > budget:
                break
            order.append(ACTIONS[i])
            budget -= need
    lengths = [max(2, int(round(nominal[a] * rng.uniform(1 - TEMPO_VARIATION, 1 + TEMPO_VARIATION))))
               for a in order]
    amps = rng.uniform(1 - AMPLITUDE_VARIATION, 1 + AMPLITUDE_VARIATION, len(order))
    xs = rng.uniform(-drift, drift, len(order))
    gaps = len(order) + 1
    spare = n - sum(lengths) - gaps * rest_min
    if not order or spare < 0:  # shorter than one round: nothing but rest
        return [ScriptItem(IDLE, 0, n)]
    weights = rng.uniform(0.5, 1.5, gaps)
    edges = np.round(spare * np.cumsum(weights) / weights.sum()).astype(int)
    rests = [rest_min + int(r) for r in np.diff(edges, prepend=0)]
    items, t = [], 0
    for k, action in enumerate(order):
        items.append(ScriptItem(IDLE, t, t + rests[k], 1.0, float(xs[k])))
        t += rests[k]
        items.append(ScriptItem(action, t, t + lengths[k], float(amps[k]), float(xs[k])))
        t += lengths[k]
    items.append(ScriptItem(IDLE, t, n, 1.0, float(xs[-1]) if len(xs) else 0.0))
    return items


def walking_script(rounds: int = 3, fps: float = 30.0, seed: int = 0, span: float = 0.2,
                   actions: Sequence[str] = ("squat", "kick")) -> list[tuple[str, int, float, float]]:
    """A script of walks across the frame and back, with actions done in place at each end.

    Each round walks right from ``-span`` to ``+span`` (a fraction of the width
    from the centre), does ``actions[0]`` there, walks back left and does
    ``actions[1]`` (cycling through ``actions``), with rests of 0.8 to 1.3 s
    between and walks and actions varied in tempo by up to
    :data:`TEMPO_VARIATION`. Give it to :func:`generate` as ``script``.
    """
    if not (0.05 <= span <= 0.25):
        raise PeopletexError(f"span must be 0.05 to 0.25 of the width, not {span!r}")
    if rounds < 1 or not actions:
        raise PeopletexError("a walking script needs at least one round and one action")
    rng = np.random.default_rng([int(seed), 5])
    fps = float(fps)
    walk_frames = 2 * span * fps / 0.15  # 0.15 of the width a second
    # The footage starts with the figure at the centre: the first rest side-steps to -span and
    # then stands long enough to be a rest of its own before the first walk.
    script: list[tuple[str, int, float, float]] = [(IDLE, int(2.5 * fps), 1.0, -span)]
    todo = list(actions)

    def vary() -> float:
        return float(rng.uniform(1 - TEMPO_VARIATION, 1 + TEMPO_VARIATION))

    for r in range(rounds):
        for way, x in (("walk_right", span), ("walk_left", -span)):
            action = todo[(2 * r + (way == "walk_left")) % len(todo)]
            script.append((way, int(round(walk_frames * vary())), 1.0, x))
            script.append((IDLE, int(round(fps * rng.uniform(0.8, 1.3))), 1.0, x))
            script.append((action, int(round(ACTION_SECONDS.get(action, 1.3) * fps * vary())), 1.0, x))
            script.append((IDLE, int(round(fps * rng.uniform(0.8, 1.3))), 1.0, x))
    return script


def _user_script(script: Sequence[Any], n: int | None) -> tuple[list[ScriptItem], int]:
    """Items from ``(action, frames[, amplitude[, x]])`` tuples, dicts or :class:`ScriptItem`."""
    known = ACTIONS + MORE_ACTIONS + WALKS + (IDLE,)
    items: list[ScriptItem] = []
    t = 0
    for k, entry in enumerate(script):
        if isinstance(entry, ScriptItem):
            action, frames, amp, x = entry.action, entry.frames, entry.amplitude, entry.x
        elif isinstance(entry, Mapping):
            try:
                action, frames = entry["action"], entry["frames"]
            except KeyError as exc:
                raise PeopletexError(f"script entry {k} lacks {exc}: give 'action' and 'frames'") from None
            amp, x = entry.get("amplitude", 1.0), entry.get("x", items[-1].x if items else 0.0)
        elif isinstance(entry, (tuple, list)) and 2 <= len(entry) <= 4:
            action, frames = entry[0], entry[1]
            amp = entry[2] if len(entry) > 2 else 1.0
            x = entry[3] if len(entry) > 3 else (items[-1].x if items else 0.0)
        else:
            raise PeopletexError(
                f"script entry {k} is {entry!r}: give (action, frames[, amplitude[, x]]), a dict or a ScriptItem")
        if action not in known:
            raise UnknownActionError(f"script entry {k}: unknown action {action!r}; known: {', '.join(known)}")
        if not isinstance(frames, (int, np.integer)) or frames < 1:
            raise PeopletexError(f"script entry {k}: frames must be a positive integer, not {frames!r}")
        if not (0.2 <= float(amp) <= 2.0):
            raise PeopletexError(f"script entry {k}: amplitude {amp} is outside 0.2 to 2.0")
        if not (-0.25 <= float(x) <= 0.25):
            raise PeopletexError(f"script entry {k}: x {x} is outside -0.25 to 0.25 (fraction of the width)")
        if action in WALKS:
            x0 = items[-1].x if items else 0.0
            way = float(x) - x0 if action == "walk_right" else x0 - float(x)
            if way < 0.02:
                raise PeopletexError(
                    f"script entry {k}: {action} from x {x0:g} to x {float(x):g} does not walk "
                    f"{action.split('_')[1]}; give an x at least 0.02 of the width that way")
        items.append(ScriptItem(str(action), t, t + int(frames), float(amp), float(x)))
        t += int(frames)
    if not items:
        raise PeopletexError("the script is empty: give at least one (action, frames) entry")
    total = t if n is None else n
    if total > t:
        items.append(ScriptItem(IDLE, t, total, 1.0, items[-1].x))
    elif total < t:
        kept = [it for it in items if it.start < total]
        last = kept[-1]
        kept[-1] = ScriptItem(last.action, last.start, total, last.amplitude, last.x)
        items = kept
    return items, total


# --------------------------------------------------------------------------- footage


class _FrameView(Sequence):
    """Lazy, read-only sequence of rendered frames or masks."""

    def __init__(self, footage: "SampleFootage", what: str) -> None:
        self._footage, self._what = footage, what

    def __len__(self) -> int:
        return len(self._footage)

    def __getitem__(self, i):  # type: ignore[override]
        get = self._footage.frame if self._what == "frame" else self._footage.mask
        if isinstance(i, slice):
            return [get(k) for k in range(*i.indices(len(self)))]
        return get(i)

    def __iter__(self) -> Iterator[np.ndarray]:
        get = self._footage.frame if self._what == "frame" else self._footage.mask
        for k in range(len(self)):
            yield get(k)


class SampleFootage:
    """Generated footage of a person, rendered on demand, with its ground truth.

    Made by :func:`generate`. Holds only the background, the camera-noise bank and
    the script; frame ``i`` is drawn when asked for, so footage of any length is
    cheap to hold. Immutable and safe to read from several threads.

    Attributes
    ----------
    fps : float
    size : tuple of int
        ``(width, height)`` in pixels, OpenCV's order.
    n_frames : int
    seed : int
    background_name : str
    background : ndarray
        ``(H, W, 3)`` uint8 BGR clean plate: the background without the person and
        without camera noise (read-only).
    script : tuple of ScriptItem
        Every frame's item: the actions and the rests between them.
    segments : list of Segment
        The true action segments ``(action, start, end)``, end exclusive, in order.
    frames, masks : Sequence of ndarray
        Lazy sequences over :meth:`frame` and :meth:`mask`.
    """

    def __init__(self, script: list[ScriptItem], n_frames: int, size: tuple[int, int], fps: float,
                 seed: int, background: str, noise: float, figure: Figure | None = None,
                 height: float = _HEIGHT) -> None:
        self.fps = float(fps)
        self.size = (int(size[0]), int(size[1]))
        self.n_frames = int(n_frames)
        self.seed = int(seed)
        self.background_name = background
        self.noise = float(noise)
        self.script: tuple[ScriptItem, ...] = tuple(script)
        self.segments: list[Segment] = [Segment(it.action, it.start, it.end)
                                        for it in self.script if it.action != IDLE]
        self._starts = [it.start for it in self.script]
        w, h = self.size
        self.ground = _GROUND * h
        self.figure = figure or FIGURES["ada"]
        self.scale = min(height * h, 0.5 * w * (1 - 2 * self._max_drift()) / _REACH)
        self._cx0 = 0.5 * w
        rngs = [np.random.default_rng([self.seed, k]) for k in range(3)]
        bg = _make_background(background, self.size, rngs[0], self.ground)
        bg.setflags(write=False)
        self.background = bg
        self._noise_bank: list[tuple[np.ndarray, np.ndarray]] = []
        self._noise_at = np.zeros((self.n_frames, 3), np.int64)
        if self.noise > 0:
            pad = max(8, min(w, h) // 6)
            for _ in range(4):
                g = np.clip(np.round(rngs[1].standard_normal((h + pad, w + pad, 3)) * self.noise),
                            -math.ceil(3 * self.noise), math.ceil(3 * self.noise)).astype(np.int16)
                self._noise_bank.append((np.clip(g, 0, 255).astype(np.uint8), np.clip(-g, 0, 255).astype(np.uint8)))
            self._noise_at[:, 0] = rngs[2].integers(0, len(self._noise_bank), self.n_frames)
            self._noise_at[:, 1:] = rngs[2].integers(0, pad + 1, (self.n_frames, 2))
        self.frames = _FrameView(self, "frame")
        self.masks = _FrameView(self, "mask")

    def _max_drift(self) -> float:
        return max((abs(it.x) for it in self.script), default=0.0)

    # -- sequence protocol
    def __len__(self) -> int:
        return self.n_frames

    def __iter__(self) -> Iterator[np.ndarray]:
        for i in range(self.n_frames):
            yield self.frame(i)

    def __getitem__(self, i: int) -> np.ndarray:
        return self.frame(i)

    def __repr__(self) -> str:
        return (f"SampleFootage({self.n_frames} frames, {self.size[0]}x{self.size[1]}, {self.fps:g} fps, "
                f"{self.background_name}, seed {self.seed}, {len(self.segments)} segments)")

    # -- the truth
    def _index(self, i: int) -> int:
        if not isinstance(i, (int, np.integer)) or isinstance(i, bool):
            raise TypeError(f"frame index must be an integer, not {type(i).__name__}")
        i = int(i)
        if i < 0:
            i += self.n_frames
        if not 0 <= i < self.n_frames:
            raise IndexError(f"frame {i} is outside 0..{self.n_frames - 1}")
        return i

    def item_at(self, i: int) -> ScriptItem:
        """The script item that frame ``i`` belongs to."""
        i = self._index(i)
        return self.script[bisect_right(self._starts, i) - 1]

    def action_at(self, i: int) -> str:
        """The action performed at frame ``i`` (:data:`IDLE` in a rest)."""
        return self.item_at(i).action

    def _pose(self, i: int) -> _Pose:
        k = bisect_right(self._starts, i) - 1
        item = self.script[k]
        p = _rest_pose(i / self.fps)
        w = self.size[0]
        tau = (i - item.start + 0.5) / item.frames
        x0 = self.script[k - 1].x if k > 0 else 0.0  # where a rest or a walk sets out from
        if item.action == IDLE:
            _sidestep(p, tau, x0 * w, item.x * w, self.scale)
        elif item.action in WALKS:
            _walk(p, tau, x0 * w, item.x * w, self.scale, w)
        else:
            p.x = item.x * w
            _ACTION_POSES[item.action](p, tau, item.amplitude)
        return p

    def joints(self, i: int) -> dict[str, tuple[float, float]]:
        """Joint positions of frame ``i`` in pixels: pelvis, neck, head, and per side
        (``_l`` image left, ``_r`` image right) shoulder, elbow, wrist, hand, hip, knee, ankle."""
        j = _joints(self._pose(self._index(i)), self.scale, self._cx0, self.ground, self.figure)
        return {k: (float(v[0]), float(v[1])) for k, v in j.items() if k != "head_up"}

    def _ops(self, i: int) -> list[tuple]:
        return _figure_ops(_joints(self._pose(i), self.scale, self._cx0, self.ground, self.figure),
                           self.scale, self.figure)

    def _noisy(self, img: np.ndarray, i: int) -> np.ndarray:
        if not self._noise_bank:
            return img
        k, dy, dx = self._noise_at[i]
        pos, neg = self._noise_bank[k]
        h, w = img.shape[:2]
        cv2.add(img, pos[dy:dy + h, dx:dx + w], dst=img)
        cv2.subtract(img, neg[dy:dy + h, dx:dx + w], dst=img)
        return img

    def render(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """Frame ``i`` and its mask in one go: ``((H, W, 3) uint8 BGR, (H, W) uint8 alpha)``."""
        i = self._index(i)
        ops = self._ops(i)
        frame = self.background.copy()
        _paint(frame, ops)
        mask = np.zeros(frame.shape[:2], np.uint8)
        _paint(mask, ops, mask=True)
        return self._noisy(frame, i), mask

    def frame(self, i: int) -> np.ndarray:
        """Frame ``i`` as a video read would give it: ``(H, W, 3)`` uint8 BGR, camera noise included."""
        i = self._index(i)
        frame = self.background.copy()
        _paint(frame, self._ops(i))
        return self._noisy(frame, i)

    def mask(self, i: int) -> np.ndarray:
        """The person's true alpha in frame ``i``: ``(H, W)`` uint8, 0 background, 255 person,
        antialiased in between. ``frame = background * (1 - a) + person * a + noise``."""
        i = self._index(i)
        mask = np.zeros((self.size[1], self.size[0]), np.uint8)
        _paint(mask, self._ops(i), mask=True)
        return mask

    def bbox(self, i: int, threshold: int = 128) -> tuple[int, int, int, int]:
        """Tight box ``(x, y, w, h)`` of the pixels whose alpha is at least ``threshold``."""
        return tuple(int(v) for v in cv2.boundingRect((self.mask(i) >= threshold).astype(np.uint8)))  # type: ignore[return-value]

    def bboxes(self, threshold: int = 128) -> np.ndarray:
        """``(n_frames, 4)`` int32 array of :meth:`bbox` for every frame."""
        return np.array([self.bbox(i, threshold) for i in range(self.n_frames)], np.int32).reshape(-1, 4)

    def truth(self) -> dict[str, Any]:
        """The ground truth as a JSON-ready dict (segments, script, settings)."""
        return {
            "fps": self.fps,
            "size": list(self.size),
            "frames": self.n_frames,
            "seed": self.seed,
            "background": self.background_name,
            "noise": self.noise,
            "actions": list(ACTIONS),
            "segments": [[s.action, s.start, s.end] for s in self.segments],
            "script": [{"action": it.action, "start": it.start, "end": it.end,
                        "amplitude": round(it.amplitude, 4), "x": round(it.x, 4)} for it in self.script],
        }


def generate(seconds: float | None = None, n_frames: int | None = None, size: tuple[int, int] = (320, 240),
             fps: float = 30.0, seed: int = 0, background: str = "green", script: Sequence[Any] | None = None,
             noise: float = 2.0, drift: float = 0.03, figure: str = "ada",
             height: float = _HEIGHT) -> SampleFootage:
    """Make footage of a figure performing the built-in actions.

    Parameters
    ----------
    seconds : float, optional
        Length in seconds; overrides ``n_frames``.
    n_frames : int, optional
        Length in frames. Default 600, or the script's length when ``script`` is given.
    size : (int, int)
        ``(width, height)`` in pixels, each 32 to 8192.
    fps : float
        Frames per second; the actions last a fixed time (:data:`ACTION_SECONDS`), so
        a lower rate gives fewer frames per action.
    seed : int
        Seeds the script, the backgrounds and the camera noise: the same seed and
        settings give byte-identical frames.
    background : {"green", "plain", "textured"}
        A green screen with uneven lighting, a grey wall with a floor, or a noisy
        textured plate. The clean plate is :attr:`SampleFootage.background`.
    script : sequence, optional
        Entries ``(action, frames[, amplitude[, x]])``, dicts with those keys, or
        :class:`ScriptItem`, played back to back (``x``: position as a fraction of the
        width from the centre; :data:`IDLE` rests walk between positions). Padded with
        rest or cut (the cut segment is clipped) to ``n_frames`` when that is given.
        Default: shuffled rounds of all :data:`ACTIONS`, at least :data:`MIN_REPEATS`
        of each when the footage is long enough (:func:`min_frames`), each
        repetition varied in tempo and amplitude by up to 10 % and in position by
        up to ``drift``, with rests of varying length between.
    noise : float
        Standard deviation of the per-frame camera noise in grey levels (Gaussian,
        clipped at 3 sigma); 0 for none.
    drift : float
        Largest horizontal offset of a repetition from the centre, as a fraction of the width.
    figure : str
        Who performs: a name of :data:`FIGURES` (``"ada"``, or the stockier ``"ben"``).
    height : float
        The figure's standing height as a fraction of the frame height, 0.2 to 0.8
        (less when the frame is too narrow for the widest pose).

    Returns
    -------
    SampleFootage

    Notes
    -----
    The figure's standing height is 68 % of the frame height (less when the frame
    is too narrow for the kick), its soles on a ground line at 93 % of the height.
    """
    try:
        w, h = (int(size[0]), int(size[1]))
    except (TypeError, ValueError, IndexError):
        raise PeopletexError(f"size must be (width, height), not {size!r}") from None
    if not (32 <= w <= 8192 and 32 <= h <= 8192):
        raise PeopletexError(f"size {w}x{h} is outside 32 to 8192 pixels a side")
    if not (isinstance(fps, (int, float)) and math.isfinite(fps) and 1 <= fps <= 1000):
        raise PeopletexError(f"fps must be a number from 1 to 1000, not {fps!r}")
    if background not in BACKGROUNDS:
        raise PeopletexError(f"unknown background {background!r}: use one of {', '.join(BACKGROUNDS)}")
    if figure not in FIGURES:
        raise PeopletexError(f"unknown figure {figure!r}: use one of {', '.join(FIGURES)}")
    if not (isinstance(height, (int, float)) and 0.2 <= height <= 0.8):
        raise PeopletexError(f"height must be 0.2 to 0.8 of the frame height, not {height!r}")
    if not (isinstance(noise, (int, float)) and 0 <= noise <= 50):
        raise PeopletexError(f"noise must be 0 to 50 grey levels, not {noise!r}")
    if not (0 <= drift <= 0.2):
        raise PeopletexError(f"drift must be 0 to 0.2 of the width, not {drift!r}")
    if seconds is not None:
        if not (isinstance(seconds, (int, float)) and seconds > 0):
            raise PeopletexError(f"seconds must be positive, not {seconds!r}")
        n_frames = max(1, int(round(seconds * fps)))
    if n_frames is not None and (not isinstance(n_frames, (int, np.integer)) or n_frames < 1):
        raise PeopletexError(f"n_frames must be a positive integer, not {n_frames!r}")
    if script is None:
        n = DEFAULT_FRAMES if n_frames is None else int(n_frames)
        items = _default_script(n, float(fps), np.random.default_rng([int(seed), 99]), drift)
    else:
        items, n = _user_script(script, None if n_frames is None else int(n_frames))
    return SampleFootage(items, n, (w, h), float(fps), int(seed), background, float(noise),
                         FIGURES[figure], float(height))


# --------------------------------------------------------------------------- writing


def _png_pattern(path: str | os.PathLike) -> str | None:
    """The ``%d`` file pattern when ``path`` names a PNG folder or pattern, else None."""
    s = os.fspath(path)
    if "%" in s:
        return s
    p = Path(s)
    if p.is_dir() or s.endswith(("/", os.sep)) or p.suffix == "":
        return str(p / "%05d.png")
    return None


def write_video(fp: SampleFootage, path: str | os.PathLike, codec: str = "mp4v", *, alpha: bool = False,
                start: int = 0, end: int | None = None) -> Path:
    """Write footage frames ``start`` to ``end`` as a video, or as PNGs.

    Parameters
    ----------
    fp : SampleFootage
    path : str or path
        A video file (written with ``cv2.VideoWriter``), or a folder (a path that
        is a directory, ends with a slash or has no suffix: files ``%05d.png``), or a
        ``printf`` pattern such as ``dir/%05d.png``. PNGs are numbered by frame index.
    codec : str
        FOURCC of the video codec, e.g. ``"mp4v"`` for .mp4, ``"MJPG"`` for .avi.
    alpha : bool
        PNGs only: write BGRA images whose alpha is the true mask (pre-keyed footage).
    start, end : int
        Frame range, end exclusive (default: all).

    Returns
    -------
    Path
        ``path`` as given.
    """
    end = fp.n_frames if end is None else end
    if not (0 <= start < end <= fp.n_frames):
        raise PeopletexError(f"frame range {start}..{end} is not inside 0..{fp.n_frames}")
    pattern = _png_pattern(path)
    if pattern is not None:
        try:
            pattern % 0
        except (TypeError, ValueError):
            raise PeopletexError(f"{pattern!r} is not a usable file pattern: give one like dir/%05d.png") from None
        Path(pattern % 0).parent.mkdir(parents=True, exist_ok=True)
        for i in range(start, end):
            if alpha:
                frame, mask = fp.render(i)
                img = np.dstack([frame, mask])
            else:
                img = fp.frame(i)
            if not cv2.imwrite(pattern % i, img):
                raise PeopletexError(f"could not write {pattern % i}: check the folder is writable")
        return Path(path)
    if alpha:
        raise PeopletexError("alpha=True needs PNG output: give a folder or a pattern like dir/%05d.png")
    if not (isinstance(codec, str) and len(codec) == 4):
        raise PeopletexError(f"codec must be a four-character FOURCC such as 'mp4v' or 'MJPG', not {codec!r}")
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    writer = cv2.VideoWriter(str(target), cv2.VideoWriter_fourcc(*codec), fp.fps, fp.size)
    if not writer.isOpened():
        raise PeopletexError(f"cannot open a {codec!r} video writer for {target}: try codec='MJPG' with an "
                             ".avi file, or a folder for PNGs")
    try:
        for i in range(start, end):
            writer.write(fp.frame(i))
    finally:
        writer.release()
    if not target.is_file() or target.stat().st_size == 0:
        raise PeopletexError(f"the video writer made no file at {target}: try codec='MJPG' with an .avi file")
    return target


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m peopletex.demos.sample_footage OUT``: write sample footage and its truth."""
    ap = argparse.ArgumentParser(prog="python -m peopletex.demos.sample_footage",
                                 description="Write generated footage of a person performing known actions.")
    ap.add_argument("output", help="a video file (.mp4, .avi), a folder or a pattern like dir/%%05d.png")
    ap.add_argument("--frames", type=int, default=None, help=f"length in frames (default {DEFAULT_FRAMES})")
    ap.add_argument("--seconds", type=float, default=None, help="length in seconds (overrides --frames)")
    ap.add_argument("--size", default="320x240", help="WIDTHxHEIGHT (default 320x240)")
    ap.add_argument("--fps", type=float, default=30.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--background", choices=BACKGROUNDS, default="green")
    ap.add_argument("--noise", type=float, default=2.0, help="camera noise in grey levels (default 2)")
    ap.add_argument("--codec", default=None, help="FOURCC (default mp4v, or MJPG for .avi)")
    ap.add_argument("--alpha", action="store_true", help="PNG output with the true mask as alpha")
    ap.add_argument("--plate", help="also write the clean plate to this image file")
    ap.add_argument("--truth", help="also write the truth (segments, script) to this JSON file")
    args = ap.parse_args(argv)
    try:
        try:
            w, h = (int(v) for v in args.size.lower().split("x"))
        except ValueError:
            raise PeopletexError(f"--size {args.size!r} is not WIDTHxHEIGHT, e.g. 720x480") from None
        fp = generate(seconds=args.seconds, n_frames=args.frames, size=(w, h), fps=args.fps, seed=args.seed,
                      background=args.background, noise=args.noise)
        codec = args.codec or ("MJPG" if str(args.output).lower().endswith(".avi") else "mp4v")
        out = write_video(fp, args.output, codec, alpha=args.alpha)
        if args.plate and not cv2.imwrite(args.plate, fp.background):
            raise PeopletexError(f"could not write the plate {args.plate}: give a .png path in a writable folder")
        if args.truth:
            Path(args.truth).write_text(json.dumps(fp.truth(), indent=1) + "\n")
    except PeopletexError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    counts = {a: sum(s.action == a for s in fp.segments) for a in ACTIONS}
    print(f"wrote {out}: {fp!r}; " + ", ".join(f"{a} x{c}" for a, c in counts.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
