"""Drawing the figure: its joints as OpenCV drawing operations, painted into a frame or its mask.

Coordinates are drawn in OpenCV's fixed point, to 1/16 pixel, with antialiased
primitives; each part has a darker rim and a lit side, the light coming from
the upper left.
"""

from __future__ import annotations

import math
from functools import lru_cache

import cv2
import numpy as np

from .figure import CHEST_DEPTH, HAND_R, LIMB_WIDTH, Figure

_SHIFT = 4  # OpenCV fixed-point bits: coordinates are drawn to 1/16 pixel
_ONE = 1 << _SHIFT
_LIGHT = np.array([-0.45, -0.89])  # light from the upper left (image coordinates, y down)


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


def figure_ops(j: dict[str, np.ndarray], S: float, fig: Figure) -> list[tuple]:
    """The figure as drawing operations, back to front."""
    o = _Ops()
    for name in ("l", "r"):
        s = -1 if name == "l" else 1
        hip, knee, ankle = j[f"hip_{name}"], j[f"knee_{name}"], j[f"ankle_{name}"]
        o.capsule(hip, knee, LIMB_WIDTH["thigh"] * fig.girth * S, fig.trousers)
        o.capsule(knee, ankle, LIMB_WIDTH["shin"] * fig.girth * S, fig.trousers)
        shin = ankle - knee
        angle = math.degrees(math.atan2(shin[1], shin[0])) - 90.0
        c = ankle + np.array([s * 0.012 * S, 0.018 * S])
        o.ellipse(c, (0.042 * S, 0.022 * S), angle, 0, 360, fig.shoes)
    pelvis, neck = j["pelvis"], j["neck"]
    up = (neck - pelvis) / (fig.neck * S)  # shortened (or turned over) when the body is bent
    right = np.array([-up[1], up[0]])
    bend = j.get("bend")
    if bend is not None:
        # Bent toward the camera: the width stays, and the body shows its depth as well as its
        # shortened length, a slab seen from above and in front.
        body_up = j["body_up"]
        right = np.array([-body_up[1], body_up[0]])
        depth = body_up * (0.5 * CHEST_DEPTH * math.sin(bend[0]) * S)

    def body(a: float, b: float) -> np.ndarray:
        return pelvis + (a * fig.torso * right + b * up) * S

    def slab(pts: np.ndarray) -> np.ndarray:
        if bend is None:
            return pts
        both = np.concatenate([pts + depth, pts - depth]).astype(np.float32)
        return cv2.convexHull(both)[:, 0, :].astype(np.float64)

    # Trousers over the hips, then the shirt from the waist to the shoulders.
    o.poly(slab(np.array([body(-0.095, 0.08), body(0.095, 0.08), body(0.105, -0.035), body(-0.105, -0.035)])),
           fig.trousers, S)
    shirt = np.array([body(-0.09, 0.06), body(-0.1, 0.16), body(-0.13, 0.255), body(-0.11, 0.305),
                      body(0.11, 0.305), body(0.13, 0.255), body(0.1, 0.16), body(0.09, 0.06)])
    o.poly(slab(shirt), fig.shirt, S)
    o.capsule(neck - up * 0.01 * S, neck + up * 0.05 * S, LIMB_WIDTH["neck"] * fig.girth * S, fig.skin)
    head, head_up = j["head"], j["head_up"]
    o.disc(head, fig.head_r * S, fig.skin)
    hair_angle = math.degrees(math.atan2(head_up[1], head_up[0])) + 90.0
    o.ellipse(head - head_up * 0.004 * S, (fig.head_r * 1.06 * S, fig.head_r * 1.08 * S), hair_angle, 180, 360, fig.hair)
    if bend is not None and bend[1] > 0:
        # The head bowed toward the camera shows its crown: the hairline, a great circle, is seen
        # as a half ellipse below the middle of the face, lower the further the head bows.
        low = fig.head_r * 1.06 * S * min(1.0, math.sin(min(bend[1], 0.5 * math.pi)))
        o.ellipse(head - head_up * 0.004 * S, (fig.head_r * 1.06 * S, max(1.0 / _ONE, low)), hair_angle,
                  0, 180, fig.hair)
    for name in ("l", "r"):
        sh, elbow, wrist = j[f"shoulder_{name}"], j[f"elbow_{name}"], j[f"wrist_{name}"]
        o.capsule(sh, elbow, LIMB_WIDTH["upper_arm"] * fig.girth * S, fig.shirt)
        o.capsule(elbow, wrist, LIMB_WIDTH["forearm"] * fig.girth * S, fig.skin)
        o.disc(j[f"hand_{name}"], HAND_R * fig.girth * S, fig.skin)
    return o.ops


def paint(img: np.ndarray, ops: list[tuple], mask: bool = False) -> None:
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
