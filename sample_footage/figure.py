"""The drawn person: its build and clothes, a pose's parameters and the joints a pose puts it at.

Lengths are in units of the standing height S (feet on the ground to the top of
the head), angles in radians, colours BGR. :func:`joint_positions` turns a
:class:`Pose` into image positions; what the actions do to a pose is in
:mod:`peopletex.sample_footage.actions`, how the figure is drawn in
:mod:`peopletex.sample_footage.paint`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

# Body proportions in units of the standing height S (feet on the ground to the top of the head).
REACH = 0.62  # widest half-extent of any pose from the body centre, in S (the kick)
HIP_Y = 0.52  # hip joints above the ground
ANKLE_Y = 0.04  # ankles above the ground
HIP_X = 0.06  # hip joints either side of the centre
FOOT_X = 0.075  # ankles either side of the centre when standing
_NECK = 0.30  # pelvis to the base of the neck
_SHOULDER = (0.115, 0.275)  # shoulder joints: out, up from the pelvis
_HEAD = 0.115  # base of the neck to the centre of the head
_HEAD_R = 0.066
_UPPER_ARM, _FOREARM = 0.17, 0.15
LIMB_WIDTH = {"upper_arm": 0.06, "forearm": 0.05, "thigh": 0.088, "shin": 0.07, "neck": 0.052}
HAND_R = 0.03
CHEST_DEPTH = 0.12  # front to back of the torso: what shows of it when it is bent toward the camera
HEAD_PITCH = 0.9  # the head's forward bend as a share of the torso's
NOT_JOINTS = ("head_up", "body_up", "bend")  # entries of joint_positions that are directions, not joints
_IDLE_ARM = (0.10, 0.10)  # shoulder and elbow angle of the rest pose (radians from hanging)

# Clothing and skin, BGR, chosen far from every background's colours.
_SKIN = (120, 160, 215)
_SHIRT = (45, 60, 200)
_TROUSERS = (80, 50, 40)
_SHOES = (32, 30, 34)
_HAIR = (30, 45, 75)


@dataclass(frozen=True)
class Figure:
    """Build and clothes of a drawn person (lengths in units of the standing height S, colours BGR)."""

    hip_y: float = HIP_Y
    neck: float = _NECK
    shoulder: tuple[float, float] = _SHOULDER
    head: float = _HEAD
    head_r: float = _HEAD_R
    upper_arm: float = _UPPER_ARM
    forearm: float = _FOREARM
    girth: float = 1.0  # limb and neck widths relative to LIMB_WIDTH
    torso: float = 1.0  # shirt and hips width relative to the default cut
    skin: tuple[int, int, int] = _SKIN
    shirt: tuple[int, int, int] = _SHIRT
    trousers: tuple[int, int, int] = _TROUSERS
    shoes: tuple[int, int, int] = _SHOES
    hair: tuple[int, int, int] = _HAIR

    @property
    def leg(self) -> float:
        """Thigh and shin length: just over half the standing hip-ankle distance."""
        return math.hypot(0.5 * math.hypot(self.hip_y - ANKLE_Y, FOOT_X - HIP_X), 0.008)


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


@dataclass
class Pose:
    """Pose parameters of the figure (lengths in units of S, angles in radians)."""

    x: float = 0.0  # body centre, pixels from the frame centre
    lift: float = 0.0  # whole body raised off the ground
    drop: float = 0.0  # pelvis lowered with the feet planted
    lean: float = 0.0  # upper body rotated about the pelvis, + toward image right
    head_tilt: float = 0.0
    # upper body bent forward at the hips, toward the camera (0 upright, pi/2 level): the torso
    # and head are seen foreshortened, the arms still hang with gravity
    pitch: float = 0.0
    # per side (index 0: image left, 1: image right): shoulder angle from hanging
    # (outward +), elbow angle relative to the upper arm, and the projected length
    # factor of the arm (1 in the image plane, less when it points at the camera)
    arms: list[list[float]] = field(default_factory=lambda: [list(_IDLE_ARM) + [1.0] for _ in range(2)])
    # per side: ankle offset from the standing position, outward and up
    feet: list[list[float]] = field(default_factory=lambda: [[0.0, 0.0], [0.0, 0.0]])
    # per side: how much of the knee bend shows sideways (1 = all, less = toward the camera)
    splay: list[float] = field(default_factory=lambda: [1.0, 1.0])


SIDES = (-1, 1)


def joint_positions(p: Pose, scale: float, cx0: float, ground: float, fig: Figure) -> dict[str, np.ndarray]:
    """Joint positions in image pixels for pose ``p``."""
    S = scale
    cx = cx0 + p.x
    pelvis = np.array([cx, ground - (fig.hip_y - p.drop + p.lift) * S])
    up = np.array([math.sin(p.lean), -math.cos(p.lean)])
    right = np.array([math.cos(p.lean), math.sin(p.lean)])
    # Bent toward the camera, the body's length is seen shortened by the cosine of the pitch
    # (and turned over past level); its width is not.
    fold = math.cos(p.pitch)

    def body(a: float, b: float) -> np.ndarray:
        return pelvis + (a * right + b * fold * up) * S

    j: dict[str, np.ndarray] = {"pelvis": pelvis, "neck": body(0.0, fig.neck)}
    head_up = np.array([math.sin(p.lean + p.head_tilt), -math.cos(p.lean + p.head_tilt)])
    head_pitch = HEAD_PITCH * p.pitch  # the head bends a little less than the back: it looks ahead
    j["head"] = j["neck"] + head_up * fig.head * S * math.cos(head_pitch)
    j["head_up"] = head_up
    if p.pitch != 0.0:  # what the painter needs to draw a bent body (not joints)
        j["body_up"] = up
        j["bend"] = np.array([p.pitch, head_pitch])
    for k, s in enumerate(SIDES):
        name = "l" if s < 0 else "r"
        sh = body(s * fig.shoulder[0], fig.shoulder[1])
        th_s, th_e, reach = p.arms[k]

        def along(theta: float) -> np.ndarray:
            return s * math.sin(theta) * right - math.cos(theta) * up

        elbow = sh + along(th_s) * fig.upper_arm * reach * S
        d2 = along(th_s + th_e)
        wrist = elbow + d2 * fig.forearm * reach * S
        j[f"shoulder_{name}"], j[f"elbow_{name}"], j[f"wrist_{name}"] = sh, elbow, wrist
        j[f"hand_{name}"] = wrist + d2 * 0.6 * HAND_R * S
        # Legs: two-bone IK from the hip to the ankle, the knee bending outward.
        hip = pelvis + np.array([s * HIP_X * S, 0.0])
        fdx, fdy = p.feet[k]
        ankle = np.array([cx + s * (FOOT_X + fdx) * S, ground - (ANKLE_Y + fdy + p.lift) * S])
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
