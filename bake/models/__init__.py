"""The learned models the baker runs, shipped as package data (see NOTICE and LICENSE here).

:func:`load_net` reads a model through :mod:`importlib.resources`, so an
installed wheel works as well as a checkout, checks its size and SHA-256
against the table below and builds an OpenCV DNN network from the bytes.
Nothing is ever downloaded.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import cv2
import numpy as np

from ...errors import BakeError


@dataclass(frozen=True)
class ModelFile:
    """One shipped model: its file name, size in bytes, SHA-256 and input side in pixels."""

    file: str
    size: int
    sha256: str
    input_side: int


MODELS = {
    # MediaPipe Selfie Segmentation (general): 1x3x256x256 RGB in [0, 1] -> 1x1x256x256 probability.
    "selfie_segmentation": ModelFile(
        "selfie_segmentation.tflite", 249_505,
        "9ee168ec7c8f2a16c56fe8e1cfbc514974cbbb7e434051b455635f1bd1462f5c", 256),
    # BlazePose GHUM full: 1x3x256x256 crop around one person -> 39 landmarks x (x, y, z, visibility,
    # presence logits), a pose-presence probability, a segmentation, heatmaps, world landmarks.
    "pose_landmark_full": ModelFile(
        "pose_landmark_full.tflite", 6_440_512,
        "e9a5c5cb17f736fafd4c2ec1da3b3d331d6edbe8a0d32395855aeb2cdfd64b9f", 256),
}


def read_model(name: str, folder: Path | None = None) -> bytes:
    """The bytes of model ``name``, checked against :data:`MODELS`.

    ``folder`` replaces the package's own folder (for a copy kept elsewhere).

    Raises
    ------
    BakeError
        The name is unknown, or the file is missing, truncated or altered.
    """
    if name not in MODELS:
        raise BakeError(f"unknown model {name!r}; the package ships {', '.join(MODELS)}")
    spec = MODELS[name]
    where = resources.files(__name__) if folder is None else Path(folder)
    path = where / spec.file
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise BakeError(
            f"the model file {spec.file} is missing from {where} ({exc.strerror or exc}); "
            "reinstall peopletex, or bake with another --segment mode"
        ) from None
    if len(data) != spec.size or hashlib.sha256(data).hexdigest() != spec.sha256:
        raise BakeError(
            f"the model file {path} is corrupt ({len(data):,} bytes, expected {spec.size:,} with "
            f"SHA-256 {spec.sha256[:12]}...); reinstall peopletex, or bake with another --segment mode"
        )
    return data


def load_net(name: str, folder: Path | None = None) -> cv2.dnn.Net:
    """An OpenCV DNN network of model ``name`` (see :func:`read_model` for the checks)."""
    data = read_model(name, folder)
    try:
        net = cv2.dnn.readNetFromTFLite(np.frombuffer(data, np.uint8))
    except cv2.error as exc:
        raise BakeError(f"OpenCV cannot load the model {name}: {str(exc).strip().splitlines()[-1]}") from None
    if net.empty():
        raise BakeError(f"OpenCV loaded an empty network from the model {name}")
    return net
