"""Hand-drawn masks of the legs and feet of the shared clips, and the tool to look at them.

Each CLIP.json holds, for a dozen frames of ``../shared/footage/CLIP``, a ``top`` row and the
polygons (frame pixels, x then y) that cover everything of the person on and below that row:
legs, feet and whatever else of the person lies there. They were placed by eye on enlarged
crops of the frames with a pixel grid drawn over them, and checked by drawing them over the frames.

    python tests/data/feet/masks.py walk_wall.mp4 out.png   # the polygons over their frames
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import cv2
import numpy as np

HERE = Path(__file__).resolve().parent


def load(clip: str) -> dict:
    """The drawing of ``clip`` (a file name such as ``walk_wall.mp4``): frame -> {top, polygons};
    empty when there is none."""
    path = HERE / (Path(clip).stem + ".json")
    if not path.exists():
        return {}
    return {int(k): v for k, v in json.loads(path.read_text())["frames"].items()}


def rasterise(item: dict, shape: tuple[int, int]) -> np.ndarray:
    """One frame's drawing as a bool mask of ``shape`` (h, w)."""
    m = np.zeros(shape, np.uint8)
    for poly in item["polygons"]:
        cv2.fillPoly(m, [np.round(np.asarray(poly, np.float64)).astype(np.int32)], 1)
    return m.astype(bool)


def masks(clip: str, shape: tuple[int, int]) -> dict[int, tuple[int, np.ndarray]]:
    """frame -> (top row, bool mask) for every drawn frame of ``clip``."""
    return {i: (int(item["top"]), rasterise(item, shape)) for i, item in load(clip).items()}


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print(__doc__)
        return 2
    clip, out = argv
    drawn = load(clip)
    if not drawn:
        print(f"no drawing for {clip} in {HERE}")
        return 2
    cap = cv2.VideoCapture(str(HERE.parents[3] / "shared" / "footage" / clip))
    tiles, i = [], 0
    while i <= max(drawn):
        ok, frame = cap.read()
        if not ok:
            break
        if i in drawn:
            for poly in drawn[i]["polygons"]:
                cv2.polylines(frame, [np.round(np.asarray(poly)).astype(np.int32)], True, (0, 255, 0), 1)
            cv2.line(frame, (0, drawn[i]["top"]), (frame.shape[1], drawn[i]["top"]), (255, 0, 255), 1)
            cv2.putText(frame, str(i), (4, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 255), 1)
            tiles.append(frame)
        i += 1
    rows = [np.hstack(tiles[k : k + 4] + [np.zeros_like(tiles[0])] * (4 - len(tiles[k : k + 4])))
            for k in range(0, len(tiles), 4)]
    cv2.imwrite(out, np.vstack(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
