"""Is the baked matte one person? A check run on sampled frames of every bake.

Every segmentation mode can fail on footage it was not made for: a median
plate keeps a still actor in the background, a colour range catches the
scenery, a key finds no screen. Such a matte is silent garbage: the bake
would exit 0 with the background cut into the sprite. So after the
segmentation pass, on :data:`CHECK_FRAMES` frames spread over the clip, the
mode's matte is compared with the learned person matte (IoU), and its share
of the frame and the steadiness of its box are measured. The thresholds are
measured on varied footage (``bench/person_matte.py``, docs/baking.md).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

CHECK_FRAMES = 12  # frames sampled for the check
WARN_IOU = 0.7  # under this overlap with the learned matte, the bake warns
REFUSE_INSIDE = 0.5  # under this share of the matte on the person, the background is cut in: refuse
REFUSE_HELD = 0.15  # under this share of the person in the matte, the person is lost: refuse
WARN_COVER = 0.6  # a matte covering more of the frame than this has background in it
REFUSE_COVER = 0.9  # ... and one covering this much is the background
HEIGHT_SPREAD = 2.5  # box height p90 / p10 above this: the matte is not one steady person
LEARNED_FOUND = 0.5  # the learned matte must find someone in this share of samples to judge by it


@dataclass
class Sample:
    """One sampled frame: its index, the BGR frame, the mode's mask and the learned one."""

    index: int
    frame: np.ndarray
    mask: np.ndarray  # (H, W) bool
    learned: np.ndarray | None = None  # (H, W) bool, None in person mode (the mask is the learned one)


@dataclass
class MatteCheck:
    """The check's figures and verdict."""

    samples: list[Sample]
    iou: float | None  # median IoU with the learned matte over samples where it found someone
    inside: float | None  # median share of the matte that lies on the learned matte's person
    held: float | None  # median share of the learned matte's person that the matte holds
    learned_found: float  # share of samples where the learned matte found a person
    cover: float  # median share of the frame the mode's matte covers (frames with a person)
    spread: float  # p90 / p10 of the box height over all frames with a person
    problems: list[str] = field(default_factory=list)
    refuse: bool = False


def sample_indices(n: int, count: int = CHECK_FRAMES) -> set[int]:
    """``count`` frame indices spread evenly over ``n`` frames."""
    return set(np.linspace(0, n - 1, min(count, n)).round().astype(int).tolist())


def iou(a: np.ndarray, b: np.ndarray) -> float:
    """Intersection over union of two boolean masks (1 when both are empty)."""
    union = np.count_nonzero(a | b)
    return float(np.count_nonzero(a & b)) / union if union else 1.0


def share_inside(mask: np.ndarray, person: np.ndarray) -> float:
    """The share of ``mask`` on ``person``, dilated by 1 % of the frame's height (edges differ).

    1 when ``mask`` is empty."""
    total = np.count_nonzero(mask)
    if not total:
        return 1.0
    r = max(1, round(0.01 * mask.shape[0]))
    grown = cv2.dilate(person.view(np.uint8), cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1,) * 2))
    return float(np.count_nonzero(mask & grown.astype(bool))) / total


def check_matte(samples: list[Sample], heights: np.ndarray, learned_mode: bool) -> MatteCheck:
    """Judge the matte from its samples and every frame's box height.

    Parameters
    ----------
    samples : list of Sample
        With ``learned`` filled in unless ``learned_mode``.
    heights : ndarray
        The person's box height per frame (NaN where none).
    learned_mode : bool
        The bake's matte is the learned one: nothing to compare it with.
    """
    found = [s for s in samples if s.mask.any()]
    cover = float(np.median([s.mask.mean() for s in found])) if found else 0.0
    h = heights[np.isfinite(heights)]
    spread = float(np.percentile(h, 90) / max(1.0, np.percentile(h, 10))) if len(h) else 1.0
    if learned_mode:
        learned_found = len(found) / max(1, len(samples))
        overlap = on = held = None
    else:
        with_person = [s for s in samples if s.learned is not None and s.learned.any()]
        learned_found = len(with_person) / max(1, len(samples))
        overlap = float(np.median([iou(s.mask, s.learned) for s in with_person])) if with_person else None
        on = float(np.median([share_inside(s.mask, s.learned) for s in with_person])) if with_person else None
        held = float(np.median([share_inside(s.learned, s.mask) for s in with_person])) if with_person else None
    out = MatteCheck(samples, overlap, on, held, learned_found, cover, spread)
    n = len(samples)
    if overlap is not None and learned_found >= LEARNED_FOUND:
        if out.inside < REFUSE_INSIDE:
            out.refuse = True
            out.problems.append(
                f"only {out.inside:.0%} of the matte lies on the person found by the learned matte (IoU "
                f"{overlap:.2f}) on {n} sampled frames: the background is cut into it")
        elif out.held < REFUSE_HELD:
            out.refuse = True
            out.problems.append(
                f"the matte holds only {out.held:.0%} of the person found by the learned matte (IoU "
                f"{overlap:.2f}) on {n} sampled frames: the person is lost (only what moves is left?)")
        elif overlap < WARN_IOU:
            what = []
            if out.inside < 0.9:
                what.append(f"{1 - out.inside:.0%} of it is background")
            if out.held < 0.9:
                what.append(f"it holds only {out.held:.0%} of the person")
            out.problems.append(
                f"the matte overlaps the person found by the learned matte with IoU only {overlap:.2f} on "
                f"{n} sampled frames: {' and '.join(what) or 'their edges differ'}")
    if cover > REFUSE_COVER:
        out.refuse = True
        out.problems.append(f"the matte covers {cover:.0%} of the frame: that is the background, not a person")
    elif cover > WARN_COVER:
        out.problems.append(f"the matte covers {cover:.0%} of the frame, more than a person usually does")
    if spread > HEIGHT_SPREAD:
        out.problems.append(
            f"the matte's height changes {spread:.1f}x over the clip, more than one whole person's does")
    if learned_mode and learned_found < LEARNED_FOUND:
        out.problems.append(f"a person was found in only {learned_found:.0%} of {n} sampled frames")
    return out
