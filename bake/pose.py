"""A 2-D skeleton per frame: BlazePose's 33 landmarks on a crop around the person.

Beyond the paper, which drives everything from the bounding box: MediaPipe's
BlazePose GHUM "full" landmark model (shipped in :mod:`peopletex.bake.models`)
takes a 256x256 crop around one person and gives 39 landmarks (the 33 of the
body and 6 helpers) as x, y in crop pixels, a depth, and a visibility and a
presence logit each, plus a pose-presence probability for the whole crop.

The crop is the person's box from the matte, made square with
:data:`CROP_MARGIN` to spare, as MediaPipe's own pipeline frames a person for
this model (upright here: the footage is of people standing, not lying). A
frame whose presence is under :data:`PRESENCE` is marked as having no pose
(its landmarks NaN), never filled in.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..asset_format import BONES
from .features import running_median
from .models import MODELS, load_net
from .person_matte import crop_around, cut

MODEL = "pose_landmark_full"
LANDMARKS = 33  # MediaPipe's body landmarks (the model's 6 helper points are dropped)
PRESENCE = 0.5  # pose-presence probability under which a frame has no pose
CROP_MARGIN = 1.25  # the square crop's side over the longer side of the person's box

# Landmark indices (MediaPipe's order).
NOSE, L_SHOULDER, R_SHOULDER, L_ELBOW, R_ELBOW, L_WRIST, R_WRIST = 0, 11, 12, 13, 14, 15, 16
L_HIP, R_HIP, L_KNEE, R_KNEE, L_ANKLE, R_ANKLE = 23, 24, 25, 26, 27, 28

# BONES, (from, to): the bones the morph lines follow. The file names a line by its bone's place in
# this list (a transition's line ids), so the list is the format's (asset_format.BONES).
JOINTS = (NOSE, L_ELBOW, R_ELBOW, L_WRIST, R_WRIST, L_KNEE, R_KNEE, L_ANKLE, R_ANKLE)
"""The joints of the pose signal and the pose distance: the ones that move relative to the trunk."""


@dataclass
class Pose:
    """One frame's skeleton: (33, 3) x, y in source pixels and visibility in [0, 1]; NaN when absent."""

    landmarks: np.ndarray
    presence: float


NO_POSE = Pose(np.full((LANDMARKS, 3), np.nan, np.float32), 0.0)


def _sigmoid(x: np.ndarray) -> np.ndarray:
    return 1.0 / (1.0 + np.exp(-np.clip(x, -60, 60)))


class PoseModel:
    """The landmark model on a person's box in a BGR frame. One instance per thread."""

    def __init__(self, net: cv2.dnn.Net | None = None):
        self.net = net if net is not None else load_net(MODEL)
        self.side = MODELS[MODEL].input_side
        self.outputs = self.net.getUnconnectedOutLayersNames()

    def __call__(self, frame: np.ndarray, box: tuple[int, int, int, int] | None) -> Pose:
        if box is None:
            return NO_POSE
        crop = crop_around(box, CROP_MARGIN)
        img = cv2.resize(cut(frame, crop), (self.side, self.side), interpolation=cv2.INTER_AREA
                         if crop.side > self.side else cv2.INTER_LINEAR)
        self.net.setInput(cv2.dnn.blobFromImage(img, 1 / 255, swapRB=True))
        outs = dict(zip(self.outputs, self.net.forward(self.outputs)))
        raw = next(o for o in outs.values() if o.size == 39 * 5).reshape(39, 5)[:LANDMARKS]
        presence = float(next(o for o in outs.values() if o.size == 1).reshape(()))
        if not presence >= PRESENCE:
            return Pose(NO_POSE.landmarks, presence)
        k = crop.side / self.side
        lm = np.empty((LANDMARKS, 3), np.float32)
        lm[:, 0] = crop.x + raw[:, 0] * k
        lm[:, 1] = crop.y + raw[:, 1] * k
        lm[:, 2] = _sigmoid(raw[:, 3]) * _sigmoid(raw[:, 4])  # visible and present
        return Pose(lm, presence)


POSE_DIMS = 4  # principal components of the normalised joints kept for the motif search
TORSO_SECONDS = 0.5  # the torso length that scales the joints is a running median over this either side


def torso_length(xy: np.ndarray) -> np.ndarray:
    """Shoulder midpoint to hip midpoint, for landmark positions (..., 33, 2): shape (...)."""
    shoulders = (xy[..., L_SHOULDER, :] + xy[..., R_SHOULDER, :]) / 2
    hips = (xy[..., L_HIP, :] + xy[..., R_HIP, :]) / 2
    return np.linalg.norm(shoulders - hips, axis=-1)


def normalised_joints(landmarks: np.ndarray, fps: float) -> tuple[np.ndarray, np.ndarray]:
    """:data:`JOINTS` relative to the hips' midpoint, in torso lengths, and their visibilities.

    The torso length (shoulder midpoint to hip midpoint) is a running median
    over :data:`TORSO_SECONDS` either side, so a bend does not rescale the body.

    Returns
    -------
    joints : ndarray (n, len(JOINTS), 2) float64, NaN where there is no pose
    visibility : ndarray (n, len(JOINTS)) float64, 0 where there is no pose
    """
    found = np.isfinite(landmarks[:, 0, 0])
    xy = landmarks[:, :, :2].astype(np.float64)
    hips = (xy[:, L_HIP] + xy[:, R_HIP]) / 2
    torso = torso_length(xy)
    smooth = running_median(np.where(found, torso, np.nan), max(1, int(round(TORSO_SECONDS * fps))))
    joints = (xy[:, JOINTS] - hips[:, None, :]) / np.maximum(smooth, 1e-6)[:, None, None]
    vis = np.where(found[:, None], landmarks[:, JOINTS, 2].astype(np.float64), 0.0)
    return joints, np.nan_to_num(vis)


JOINT_VISIBLE = 0.5  # joints less visible than this in either frame do not count in the largest gap


def pose_distance(ja: np.ndarray, va: np.ndarray, jb: np.ndarray, vb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """How far apart the joints of every frame of a and every frame of b lie, in torso lengths.

    Returns the mean joint distance (each joint weighing the smaller of its
    two visibilities) and the largest distance of a joint visible in both
    (:data:`JOINT_VISIBLE`): one raised arm is a small mean but a large gap.
    Pairs where either frame has no pose get NaN. Shapes: (A, J, 2), (A, J),
    (B, J, 2), (B, J) -> two (A, B).
    """
    d = np.linalg.norm(ja[:, None] - jb[None, :], axis=3)  # (A, B, J)
    w = np.minimum(va[:, None], vb[None, :])
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.nansum(d * w, axis=2) / w.sum(axis=2)
    gap = np.where(w >= JOINT_VISIBLE, np.nan_to_num(d, nan=0.0), 0.0).max(axis=2)
    none = ~(np.isfinite(ja).all(axis=(1, 2))[:, None] & np.isfinite(jb).all(axis=(1, 2))[None, :])
    mean[none] = np.nan
    gap[none] = np.nan
    return mean, gap


def pose_channels(landmarks: np.ndarray, fps: float, dims: int = POSE_DIMS) -> tuple[np.ndarray, np.ndarray]:
    """A body-size-normalised pose signal for the motif search, and the frames that have it.

    :func:`normalised_joints` (nose, elbows, wrists, knees, ankles relative to
    the hips, in torso lengths), reduced from 18 coordinates to their ``dims``
    principal components over the frames with a pose.

    Returns
    -------
    channels : ndarray (n, dims) float64, NaN where there is no pose
    found : ndarray (n,) bool
    """
    n = len(landmarks)
    found = np.isfinite(landmarks[:, 0, 0])
    out = np.full((n, dims), np.nan)
    if found.sum() < dims + 2:
        return out, found
    joints, _ = normalised_joints(landmarks, fps)
    flat = joints.reshape(n, -1)[found]
    centred = flat - flat.mean(axis=0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    out[found] = centred @ vt[:dims].T
    return out, found
