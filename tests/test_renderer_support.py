"""Helpers for the renderer and morph tests: tiny assets written with the real AssetWriter.

(No tests here; pytest collects the file and finds none.)
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

import peopletex
from peopletex.asset_format import AssetWriter

GOLDEN = Path(__file__).resolve().parent / "golden"


def person(h: int, w: int, seed: int, soft: bool = True) -> np.ndarray:
    """A smooth, colourful RGBA blob of size (h, w): an ellipse with a soft alpha edge."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    rgb = np.zeros((h, w, 3))
    for c in range(3):
        fx, fy, ph = rng.uniform(0.1, 0.5), rng.uniform(0.1, 0.5), rng.uniform(0, 6.3)
        rgb[..., c] = 0.5 + 0.45 * np.sin(fx * xx + fy * yy + ph)
    d = ((xx + 0.5 - w / 2) / (w / 2)) ** 2 + ((yy + 0.5 - h / 2) / (h / 2)) ** 2
    alpha = np.clip((1.0 - d) * 2.5, 0.0, 1.0) if soft else (d < 1.0).astype(np.float64)
    out = np.concatenate([rgb, alpha[..., None]], axis=2)
    return np.floor(out * 255 + 0.5).astype(np.uint8)


def solid(h: int, w: int, rgba) -> np.ndarray:
    out = np.empty((h, w, 4), np.uint8)
    out[...] = rgba
    return out


def write_asset(directory, frames, source_size=(64, 64), transitions=(), encoding="png"):
    """Write and load an asset.

    ``frames``: list of ``(rgba, x, y, feet_x, feet_y)``; ``rgba`` may be
    ``np.zeros((0, 0, 4), np.uint8)`` for an empty frame.
    """
    path = Path(directory) / f"asset_{len(os.listdir(directory))}.ptex"
    n = len(frames)
    placement = np.zeros((n, 4), np.int32)
    anchors = np.zeros((n, 4), np.float32)
    with AssetWriter(path, encoding=encoding) as w:
        for i, (rgba, x, y, fx, fy) in enumerate(frames):
            w.add_frame(rgba)
            h_, w_ = rgba.shape[:2]
            placement[i] = (x, y, w_, h_)
            anchors[i] = (x + w_ / 2, y + h_ / 2, fx, fy)
        w.finish(
            {
                "fps": 30.0,
                "source_size": list(source_size),
                "source_start": 0,
                "placement": placement,
                "anchors": anchors,
                "transitions": list(transitions),
            }
        )
    return peopletex.load(path)


def compare_golden(name: str, image: np.ndarray, atol: int = 1) -> None:
    """Compare a uint8 RGBA image with ``golden/<name>.png`` at ``atol``.

    ``PEOPLETEX_REGEN_GOLDEN=1`` rewrites the golden file instead. On a
    mismatch an image (expected | actual | 8x amplified difference) is written
    to a temporary folder and its path is in the failure message.
    """
    import cv2

    path = GOLDEN / f"{name}.png"
    if os.environ.get("PEOPLETEX_REGEN_GOLDEN") == "1":
        GOLDEN.mkdir(exist_ok=True)
        cv2.imwrite(str(path), cv2.cvtColor(image, cv2.COLOR_RGBA2BGRA))
        return
    if not path.exists():
        raise AssertionError(f"golden image {path} is missing; run with PEOPLETEX_REGEN_GOLDEN=1 to make it")
    expected = cv2.cvtColor(cv2.imread(str(path), cv2.IMREAD_UNCHANGED), cv2.COLOR_BGRA2RGBA)
    if expected.shape != image.shape:
        raise AssertionError(f"golden {name}: shape {image.shape} differs from the stored {expected.shape}")
    diff = np.abs(expected.astype(np.int16) - image.astype(np.int16))
    if diff.max() > atol:
        out = Path(tempfile.mkdtemp(prefix="peopletex-golden-")) / f"{name}-diff.png"
        amp = np.clip(diff * 8, 0, 255).astype(np.uint8)
        amp[..., 3] = 255
        panel = np.concatenate([expected, image, amp], axis=1)
        cv2.imwrite(str(out), cv2.cvtColor(panel, cv2.COLOR_RGBA2BGRA))
        bad = int((diff.max(axis=2) > atol).sum())
        print(f"golden {name}: diff image written to {out}")
        raise AssertionError(
            f"golden {name}: {bad} pixels differ by more than {atol} (max {int(diff.max())}); "
            f"expected | actual | 8x difference written to {out}"
        )
