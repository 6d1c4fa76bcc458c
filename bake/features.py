"""Per-frame features of the segmented person (paper section 2.1).

The paper found the bounding box's aspect ratio the most useful single
series: it mixes vertical and horizontal motion and is blind to the actor
moving toward or away from the camera. The multi-feature signal adds the
box's height and width, the centroid's height and the area, each
standardized over the clip (the paper's "more information than the aspect
ratio", named there as future work). Where the person travels across the
frame (a walk), both signals beyond ``aspect`` also carry the travel channel
(:func:`travel_channel`): which way and how fast the feet move, so that a
walk is not taken for standing and a walk to the left is not the same
action as a walk to the right.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..asset_format import FEATURE_NAMES  # the per-frame features the asset stores
from ..errors import BakeError

SIGNALS = ("aspect", "multi", "pose", "auto")
# Channels of the multi-feature signal; each is standardized over the clip
# (motif_signal) so that none dominates by its units.
MULTI_CHANNELS = ("aspect", "bbox_h", "bbox_w", "centroid_y", "area")
TRAVEL_SECONDS = 0.5  # the travel channel's smoothing
TRAVEL_UNIT = 0.25  # person heights per second that make one unit of the travel channel
TRAVEL_MIN_SECONDS = 1.5  # shorter travel (a step to a new place between actions) is not a walk
TRAVEL_MIN_HEIGHTS = 0.5  # nor is travel that ends less than this many person heights from its start
TRAVEL_GAP_SECONDS = 0.2  # pauses this short inside travel do not end it


#: Frames whose windows :func:`running_median` sorts at once (bounds its memory on long footage).
MEDIAN_BLOCK = 4096


def running_median(v: np.ndarray, half: int) -> np.ndarray:
    """Each finite value of ``v`` replaced by the median of the finite values within ``half``
    frames of it (float64; NaN stays NaN).

    The same numbers as ``np.nanmedian`` of each window: the windows (NaN beyond the ends) are
    sorted, NaN last, a block of frames at a time, and the middle finite value is taken, or the
    mean of the middle two.
    """
    v = np.asarray(v, np.float64)
    out = v.copy()
    n = len(v)
    if n == 0:
        return out
    padded = np.concatenate([np.full(half, np.nan), v, np.full(half, np.nan)])
    windows = np.lib.stride_tricks.sliding_window_view(padded, 2 * half + 1)
    for a in range(0, n, MEDIAN_BLOCK):
        rows = np.flatnonzero(np.isfinite(v[a : a + MEDIAN_BLOCK])) + a
        if not len(rows):
            continue
        part = np.sort(windows[rows], axis=1)  # NaN sort last
        k = np.isfinite(part).sum(axis=1)  # >= 1: the window's own value is finite
        at = np.arange(len(rows))
        lo, hi = part[at, (k - 1) // 2], part[at, k // 2]
        out[rows] = np.where(k % 2 == 1, lo, (lo + hi) / 2)
    return out


def true_runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(start, end) of each run of True in a boolean vector, end exclusive."""
    m = np.concatenate([[False], np.asarray(mask, bool), [False]])
    d = np.flatnonzero(m[1:] != m[:-1])
    return list(zip(d[::2].tolist(), d[1::2].tolist()))


def close_gaps(mask: np.ndarray, gap: float, inside: np.ndarray | None = None) -> np.ndarray:
    """``mask`` with its runs of False no longer than ``gap`` frames set True, where they lie
    between two runs of True (not at either end) and, with ``inside``, wholly within it."""
    out = np.asarray(mask, bool).copy()
    n = len(out)
    for a, b in true_runs(~out):
        if b - a <= gap and a > 0 and b < n and (inside is None or inside[a:b].all()):
            out[a:b] = True
    return out


def frame_features(matte) -> tuple[float, ...]:
    """The features of one frame (a :class:`~.matte.Matte`) in :data:`FEATURE_NAMES` order.

    All NaN when no person was found.
    """
    if matte.bbox is None:
        return (np.nan,) * len(FEATURE_NAMES)
    x, y, w, h = matte.bbox
    m8 = matte.mask.view(np.uint8)
    # The mask's moments from its column and row counts: whole numbers, so the same doubles as
    # cv2.moments(binaryImage=True) gives, for a third of its time.
    cols = cv2.reduce(m8, 0, cv2.REDUCE_SUM, dtype=cv2.CV_32S).ravel()
    rows = cv2.reduce(m8, 1, cv2.REDUCE_SUM, dtype=cv2.CV_32S).ravel()
    area = float(cols.sum())
    m10 = float(cols @ np.arange(len(cols)))
    m01 = float(rows @ np.arange(len(rows)))
    ox, oy = matte.origin
    return (float(x), float(y), float(w), float(h), h / w, area, ox + m10 / area, oy + m01 / area)


def features_table(rows: list[tuple[float, ...]]) -> dict[str, np.ndarray]:
    """Stack per-frame feature rows into named float32 columns."""
    arr = np.asarray(rows, dtype=np.float32).reshape(len(rows), len(FEATURE_NAMES))
    return {name: arr[:, k].copy() for k, name in enumerate(FEATURE_NAMES)}


def travel_channel(root_dx: np.ndarray | None, height: float, fps: float) -> np.ndarray | None:
    """The person's horizontal travel per frame, in units of :data:`TRAVEL_UNIT`, or None
    where they never travel.

    ``root_dx`` is the root motion's horizontal step per frame (source pixels,
    zero where the person stands: :func:`.root_motion.root_motion`); the
    channel is its speed in person heights per second, averaged over
    :data:`TRAVEL_SECONDS` and signed (+ toward image right). It is in fixed
    units rather than standardized over the clip, so a little travel stays
    small however rarely the person travels. Only sustained travel counts:
    runs of moving frames one way (a run splits where the travel reverses)
    that are shorter than :data:`TRAVEL_MIN_SECONDS` or end less than
    :data:`TRAVEL_MIN_HEIGHTS` from where they began (a step or two to a new
    place between actions, feet shuffling in place) are left out, pauses of up to
    :data:`TRAVEL_GAP_SECONDS` inside a run not ending it.
    """
    if root_dx is None:
        return None
    height = max(float(height), 1.0)
    dx = np.asarray(root_dx, np.float64).copy()
    moving = close_gaps(dx != 0, TRAVEL_GAP_SECONDS * fps)  # a stride's planted moment inside a walk
    k = max(1, int(round(TRAVEL_SECONDS * fps)))
    way = np.sign(np.convolve(dx, np.ones(k) / k, mode="same"))
    for a, b in true_runs(moving):
        # one way at a time: a run splits where the smoothed travel reverses
        cuts = [a] + [i for i in range(a + 1, b) if way[i] and way[i] != way[i - 1] and way[i - 1]] + [b]
        for lo, hi in zip(cuts, cuts[1:]):
            if hi - lo < TRAVEL_MIN_SECONDS * fps or abs(dx[lo:hi].sum()) < TRAVEL_MIN_HEIGHTS * height:
                dx[lo:hi] = 0.0
    if not np.any(dx):
        return None
    speed = np.convolve(dx, np.ones(k) / k, mode="same") * fps / height
    return speed / TRAVEL_UNIT


def motif_signal(features: dict[str, np.ndarray], signal: str,
                 pose: np.ndarray | None = None,
                 travel: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The series that drives the motif search, and which frames have a person.

    ``pose`` (the (n, d) channels of :func:`~.pose.pose_channels`, NaN where no
    pose was found) is the series of ``signal="pose"``; its frames without a
    pose are not valid. ``travel`` (:func:`travel_channel`), where given, is
    one more channel of the ``multi`` and ``pose`` signals, as it is.

    Returns
    -------
    series : ndarray (n, d) float64
        Each channel standardized to zero mean and unit variance over the
        frames that have a person; frames without one are filled by linear
        interpolation so that the series stays continuous.
    valid : ndarray (n,) bool
        Frames where a person was found. Windows containing an invalid frame
        are never motif candidates nor matches.
    """
    if signal not in SIGNALS or signal == "auto":
        raise BakeError(f"--signal {signal!r} is not one of {', '.join(s for s in SIGNALS if s != 'auto')}")
    names = ("aspect",) if signal == "aspect" else MULTI_CHANNELS
    valid = np.isfinite(features["aspect"])
    if not valid.any():
        raise BakeError("no person was found in any frame, so there is nothing to search for actions")
    if signal == "pose":
        if pose is None:
            raise BakeError("--signal pose needs the skeleton: bake with --pose")
        valid = valid & np.isfinite(pose).all(axis=1)
        if not valid.any():
            raise BakeError("no skeleton was found in any frame: bake with --signal aspect")
        columns = [pose[:, k] for k in range(pose.shape[1])]
    else:
        columns = [features[name] for name in names]
    cols = []
    idx = np.arange(len(valid))
    for v in columns:
        v = v.astype(np.float64)
        v = np.interp(idx, idx[valid], v[valid])
        sd = v[valid].std()
        cols.append((v - v[valid].mean()) / (sd if sd > 1e-9 else 1.0))
    if travel is not None and signal != "aspect":
        cols.append(np.where(valid, np.asarray(travel, np.float64), 0.0))
    return np.stack(cols, axis=1), valid
