"""The actions: their names and lengths, and how each one moves the figure's rest pose.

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

Walks (:data:`WALKS`) and the rests between actions side-step the figure from
one place to the next.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from .figure import ANKLE_Y, FOOT_X, HIP_X, HIP_Y, SIDES, Pose

ACTIONS: tuple[str, ...] = ("wave", "squat", "kick", "jump")
"""The built-in actions, the letters the baker should find."""

IDLE = "idle"
"""The rest pose between actions (never a segment)."""

ACTION_SECONDS: Mapping[str, float] = {"wave": 1.5, "squat": 1.3, "kick": 1.0, "jump": 1.4}
"""Nominal length of each action in seconds (each repetition varies it by up to 10 %)."""

MORE_ACTIONS: tuple[str, ...] = ("reach", "punch", "raise", "march", "side_bend", "clap", "bend")
"""Further actions a script may name (the default script uses :data:`ACTIONS` only):
``reach`` both arms overhead, up on the toes; ``punch`` four punches out to the
sides from a guard; ``raise`` a lateral raise of both arms; ``march`` four knees
up toward the camera; ``side_bend`` a lean to each side, the far arm overhead;
``clap`` three claps overhead, arms in front; ``bend`` a lift: bent double toward
the camera, hands to the floor, knees bent (the box under half the standing
height), up again with the hands at the shoulders, a press overhead and down."""

MORE_ACTION_SECONDS: Mapping[str, float] = {"bend": 3.0}
"""Nominal length in seconds of those of :data:`MORE_ACTIONS` that need a length of their own
(the others take any length a script gives them)."""

WALKS: tuple[str, ...] = ("walk_left", "walk_right")
"""Actions that travel: the figure side-steps, stride by stride, from the previous
item's ``x`` to its own (to image left or right, as named; a stride covers at most
:data:`STRIDE` of the width), arms swinging. A script may name them; the default
script does not."""

STRIDE = 0.07
"""The longest stride of a walk, as a fraction of the frame width."""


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


def _pose_wave(p: Pose, u: float, a: float) -> None:
    raised = _keys(u, [(0.0, 0.0), (0.2, 1.0), (0.8, 1.0), (1.0, 0.0)])
    waving = _keys(u, [(0.15, 0.0), (0.25, 1.0), (0.75, 1.0), (0.85, 0.0)])
    arm = p.arms[1]
    arm[0] = _lerp(arm[0], 2.9 + 0.1 * (a - 1.0), raised)
    # The forearm swings between upright and over the head, so the box grows taller, not wider.
    arm[1] = _lerp(arm[1], 0.3, raised) + waving * 0.32 * a * math.sin(2 * math.pi * 3 * (u - 0.2) / 0.6)
    # The arm goes up in front of the body (toward the camera), so it looks short on the way.
    arm[2] = 1.0 - 0.92 * math.sin(arm[0]) ** 2 * min(1.0, 4.0 * raised)
    p.head_tilt = -0.08 * raised


def _pose_squat(p: Pose, u: float, a: float) -> None:
    d = _keys(u, [(0.0, 0.0), (0.35, 1.0), (0.62, 1.0), (1.0, 0.0)])
    p.drop = 0.20 * a * d
    for k in range(2):
        p.splay[k] = _lerp(1.0, 0.55, d)
        p.feet[k][0] = 0.02 * d
        arm = p.arms[k]
        arm[0] = _lerp(arm[0], 0.5, d)
        arm[1] = _lerp(arm[1], -1.5, d)
        arm[2] = _lerp(1.0, 0.55, d)


def _pose_kick(p: Pose, u: float, a: float) -> None:
    body = _keys(u, [(0.0, 0.0), (0.3, 1.0), (0.7, 1.0), (1.0, 0.0)])
    p.drop = 0.02 * body  # the standing knee gives a little
    # Kicking ankle, relative to the hip joint (out, up): planted, chambered, extended.
    rest = (FOOT_X - HIP_X, ANKLE_Y - (HIP_Y - p.drop))
    chamber = (0.12, -0.30)
    angle = math.radians(70.0) * a
    extend = (0.475 * math.sin(angle), -0.475 * math.cos(angle))
    knots = [(0.0, rest), (0.12, rest), (0.32, chamber), (0.48, extend), (0.58, extend),
             (0.72, chamber), (0.9, rest), (1.0, rest)]
    rel = [_keys(u, [(t, v[c]) for t, v in knots]) for c in range(2)]
    # Back to the ankle parameters (offset from the standing ankle, out and up, feet planted).
    p.feet[1][0] = HIP_X + rel[0] - FOOT_X
    p.feet[1][1] = (HIP_Y - p.drop + rel[1]) - ANKLE_Y
    p.lean = -0.22 * body
    p.arms[0][0] = _lerp(p.arms[0][0], 0.9, body)
    p.arms[1][0] = _lerp(p.arms[1][0], 0.5, body)
    p.arms[1][1] = _lerp(p.arms[1][1], -0.6, body)


def _pose_jump(p: Pose, u: float, a: float) -> None:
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


def _pose_reach(p: Pose, u: float, a: float) -> None:
    up = _keys(u, [(0.0, 0.0), (0.3, 1.0), (0.7, 1.0), (1.0, 0.0)])
    toes = _keys(u, [(0.25, 0.0), (0.4, 1.0), (0.6, 1.0), (0.75, 0.0)])
    p.lift = 0.035 * a * toes  # up on the toes at the top
    for k in range(2):
        p.arms[k][0] = _lerp(p.arms[k][0], 2.75 + 0.1 * (a - 1.0), up)
        p.arms[k][1] = _lerp(p.arms[k][1], 0.0, up)
        p.feet[k][1] = -p.lift * 0.6  # the toes stay down: the heels rise


def _pose_punch(p: Pose, u: float, a: float) -> None:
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


def _pose_raise(p: Pose, u: float, a: float) -> None:
    lift = _keys(u, [(0.0, 0.0), (0.1, 0.0), (0.45, 1.0), (0.6, 1.0), (0.95, 0.0), (1.0, 0.0)])
    for k in range(2):
        p.arms[k][0] = _lerp(p.arms[k][0], 1.55 * a, lift)
        p.arms[k][1] = _lerp(p.arms[k][1], 0.15, lift)
    p.head_tilt = 0.0


def _pose_march(p: Pose, u: float, a: float) -> None:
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


def _pose_side_bend(p: Pose, u: float, a: float) -> None:
    side = _keys(u, [(0.0, 0.0), (0.25, 1.0), (0.4, 1.0), (0.5, 0.0), (0.75, -1.0), (0.9, -1.0), (1.0, 0.0)])
    p.lean = 0.38 * a * side
    k_up = 0 if side > 0 else 1  # the arm on the far side goes over the head
    w = abs(side)
    p.arms[k_up][0] = _lerp(p.arms[k_up][0], 2.6, w)
    p.arms[k_up][1] = _lerp(p.arms[k_up][1], 0.5, w)
    p.head_tilt = 0.1 * side


def _pose_clap(p: Pose, u: float, a: float) -> None:
    up = _keys(u, [(0.0, 0.0), (0.2, 1.0), (0.8, 1.0), (1.0, 0.0)])
    beat = 0.5 - 0.5 * math.cos(2 * math.pi * 3 * (u - 0.2) / 0.6) if 0.2 < u < 0.8 else 0.0
    for k in range(2):
        arm = p.arms[k]
        # Arms go up in front toward the camera, opening and meeting overhead three times.
        arm[0] = _lerp(arm[0], 2.5 + 0.35 * a * (1.0 - beat), up)
        arm[1] = _lerp(arm[1], 0.35 + 0.25 * beat, up)
        arm[2] = 1.0 - 0.5 * math.sin(arm[0]) ** 2 * min(1.0, 3.0 * up)


BEND_PITCH = 1.66
"""How far ``bend`` bends the body toward the camera at amplitude 1 (radians, just past level)."""


def _pose_bend(p: Pose, u: float, a: float) -> None:
    # Down to the floor, held, up with the weight at the shoulders, a dip and a press
    # overhead, held, and the arms down again.
    down = _keys(u, [(0.0, 0.0), (0.06, 0.0), (0.28, 1.0), (0.4, 1.0), (0.54, 0.0), (1.0, 0.0)])
    p.pitch = BEND_PITCH * a * down
    p.drop = 0.11 * a * down + _keys(u, [(0.54, 0.0), (0.58, 0.03), (0.63, 0.0)])
    hang = _keys(u, [(0.06, 0.0), (0.28, 1.0), (0.4, 1.0), (0.52, 0.0)])
    rack = _keys(u, [(0.4, 0.0), (0.52, 1.0), (0.58, 1.0), (0.68, 0.0)])
    over = _keys(u, [(0.58, 0.0), (0.68, 1.0), (0.8, 1.0), (0.97, 0.0)])
    for k in range(2):
        # The knees bend forward, toward the camera, so little of the bend shows sideways.
        p.splay[k] = _lerp(1.0, 0.45, down)
        arm = p.arms[k]
        rest = 1.0 - hang - rack - over
        # Hanging straight to the floor, hands in front of the shins; at the shoulders, elbows
        # down and forearms toward the camera; overhead, straight up and a little out.
        arm[0] = rest * arm[0] + hang * -0.04 + rack * 0.3 + over * (2.85 + 0.1 * (a - 1.0))
        arm[1] = rest * arm[1] + hang * 0.0 + rack * -2.7 + over * 0.1
        arm[2] = rest * arm[2] + hang * 1.0 + rack * 0.75 + over * 1.0
    p.head_tilt = 0.0


ACTION_POSES = {"wave": _pose_wave, "squat": _pose_squat, "kick": _pose_kick, "jump": _pose_jump,
                 "reach": _pose_reach, "punch": _pose_punch, "raise": _pose_raise, "march": _pose_march,
                 "side_bend": _pose_side_bend, "clap": _pose_clap, "bend": _pose_bend}


def walk(p: Pose, u: float, x0: float, x1: float, scale: float, width: int) -> None:
    """Walk from ``x0`` to ``x1`` (pixels) at phase ``u``: equal strides of at most
    :data:`STRIDE` of the ``width``, each a side-step, arms swinging."""
    strides = max(2, math.ceil(abs(x1 - x0) / (STRIDE * width) - 1e-9))
    j = min(int(u * strides), strides - 1)
    a, b = x0 + (x1 - x0) * j / strides, x0 + (x1 - x0) * (j + 1) / strides
    sidestep(p, u * strides - j, a, b, scale)
    swing = 0.18 * math.sin(math.pi * _smooth(u * strides - j)) * math.sin(math.pi * min(1.0, 4 * u, 4 * (1 - u)))
    for k, s in enumerate(SIDES):
        p.arms[k][0] += swing * (1 if (j + k) % 2 else -0.5)


def rest_pose(t: float) -> Pose:
    """The idle pose at time ``t`` seconds: standing, arms swaying a little as it breathes."""
    p = Pose()
    for k, s in enumerate(SIDES):
        p.arms[k][0] += 0.025 * math.sin(2 * math.pi * t / 3.1 + 0.7 * s)
    return p


def sidestep(p: Pose, tau: float, x0: float, x1: float, scale: float) -> None:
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
        s = SIDES[k]
        p.feet[k][0] += s * dx * (phase - mid) / scale
        p.feet[k][1] += 0.03 * math.sin(math.pi * _smooth((tau - lo) / 0.35)) * min(1.0, abs(dx) / (0.05 * scale))
