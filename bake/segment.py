"""People extraction (paper section 2.1): footage frame -> the person's matte.

The segmentation modes (:data:`MODES`) and the choice among them:
:func:`make_scorer` gives the scorer of a mode, ``auto`` picking one from
what the input offers. Each scorer (:class:`~.matte.Scorer`) turns a frame
into a soft foreground score in [0, 1], from which :func:`~.matte.clean_mask`
makes the person's matte. The scorers are :mod:`.background_subtraction`'s
(a given plate, the median plate, MOG2 and KNN), :mod:`.color_key`'s (a
screen, a suit's colour), :mod:`.person_scorer`'s (the learned person matte)
and :mod:`.supplied_matte`'s (a matte given with the footage).
"""

from __future__ import annotations

import numpy as np

from ..errors import BakeError
from .background_subtraction import (PLATE_SAMPLES, MedianScorer, PlateScorer, SubtractorScorer,
                                     estimate_median_plate, median_plate_problem)
from .color_key import SCREEN_SAMPLES, ChromaScorer, ColorScorer, detect_screen
from .footage import Footage
from .matte import Scorer, SegmentSettings, clean_mask
from .matte_check import iou, sample_indices
from .person_scorer import PersonScorer
from .supplied_matte import AlphaScorer

MODES = ("auto", "person", "plate", "median", "mog2", "knn", "chroma", "color", "alpha")
AUTO_PLATE_IOU = 0.9  # the median plate's matte must overlap the learned one this much (docs/baking.md)
AUTO_CHECK_FRAMES = 12  # sampled frames on which the two are compared


def _auto_samples(footage: Footage) -> tuple[list[np.ndarray], list[np.ndarray] | None]:
    """The frames auto's screen test looks at, and the median plate's where they come at no cost.

    Where sampling the screen test's frames decodes every frame between them anyway (a short
    video), the plate's frames are taken in the same read instead of a second read through
    the clip; otherwise only the screen test's are read, and the plate's later if needed.
    """
    if not footage.reads_through(SCREEN_SAMPLES):
        return footage.sample(SCREEN_SAMPLES), None
    screen, plate = footage.sample_positions(SCREEN_SAMPLES), footage.sample_positions(PLATE_SAMPLES)
    at = footage.frames_at(sorted(set(screen) | set(plate)))
    return [at[p] for p in screen if p in at], [at[p] for p in plate if p in at]


def choose_plate_or_person(footage: Footage, settings: SegmentSettings, person: str | None,
                           samples: list[np.ndarray] | None = None, closer_legs: bool = True) -> Scorer:
    """``--segment auto`` with no matte, plate or screen: a median plate where it is clean, else the learned matte.

    The temporal median is the paper's background subtraction and gives edges
    refined against a true plate, but only where the actor leaves every part
    of the frame. It is used when it passes its own check and its matte
    overlaps the learned person matte with IoU of at least
    :data:`AUTO_PLATE_IOU` on sampled frames; otherwise the learned matte is
    used and :attr:`Scorer.chosen` says why. ``samples``: the plate's frames, where already read;
    ``closer_legs``: the learned matte looks at the legs a second time (:class:`PersonScorer` ``lower``).
    """
    plate, stack = estimate_median_plate(footage, frames=samples)
    median = MedianScorer(settings, plate)
    learned = PersonScorer(person, lower=closer_legs)
    problem = median_plate_problem(plate, stack, median, settings)
    if problem is None:
        picks = stack[sorted(sample_indices(len(stack), AUTO_CHECK_FRAMES))]
        ious = []
        probe = PersonScorer(person, steady=False)
        for frame in picks:
            a = clean_mask(median.score(frame), settings)
            b = clean_mask(probe.score(frame), settings)
            if a.bbox is not None or b.bbox is not None:
                ious.append(iou(a.full("mask"), b.full("mask")))
        overlap = float(np.median(ious)) if ious else 0.0
        if overlap >= AUTO_PLATE_IOU:
            median.chosen = (f"auto chose the median plate: its matte overlaps the learned person matte "
                             f"with IoU {overlap:.2f} on {len(ious)} sampled frames")
            return median
        learned.chosen = (f"auto chose the learned person matte: the median plate's matte overlaps it with "
                          f"IoU {overlap:.2f} on {len(ious)} sampled frames, under {AUTO_PLATE_IOU:g}")
        return learned
    learned.chosen = f"auto chose the learned person matte: the median plate is not clean ({problem})"
    return learned


def make_scorer(mode: str, footage: Footage, *, background: np.ndarray | None = None,
                color: str = "purple", matte: Footage | None = None,
                settings: SegmentSettings | None = None, person: str | None = None,
                closer_legs: bool = True) -> Scorer:
    """The scorer for ``mode``; ``auto`` picks one from what the input offers."""
    settings = settings or SegmentSettings()
    if mode not in MODES:
        raise BakeError(f"--segment {mode!r} is not a mode; choose one of {', '.join(MODES)}")
    screen = "auto"  # a chroma scorer detects it in prepare() unless auto mode already did
    if mode == "auto":
        if footage.has_alpha or matte is not None:
            mode = "alpha"
        elif background is not None:
            mode = "plate"
        else:
            screen_frames, plate_frames = _auto_samples(footage)
            if (screen := detect_screen(screen_frames)):
                mode = "chroma"
            else:
                return choose_plate_or_person(footage, settings, person, plate_frames, closer_legs)
    if mode == "person":
        return PersonScorer(person, lower=closer_legs)
    if mode == "plate":
        if background is None:
            raise BakeError("--segment plate needs --background IMG, an image of the empty scene")
        return PlateScorer(background)
    if mode == "median":
        return MedianScorer(settings)
    if mode in ("mog2", "knn"):
        return SubtractorScorer(mode)
    if mode == "chroma":
        return ChromaScorer(screen)
    if mode == "color":
        return ColorScorer(color)
    return AlphaScorer(matte)
