"""Bake every clip of ../shared/footage with the options that suit it and print what came out.

The figures in docs/footage.md come from this script. Each entry is the
command line a user would type; a refusal is printed as the one-line error
the command gives (that is the expected outcome for some clips).

With ``--pictures DIR`` it also writes ``footage_person.jpg`` there: per clip
a source frame, what the bake made of it before the learned matte (the old
default, or the workaround docs/footage.md gave), and the default bake now.

Usage: python bench/real_footage.py [--footage DIR] [--out DIR] [--pictures DIR]
"""

from __future__ import annotations

import argparse
import contextlib
import io
import shlex
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent

# (clip, options, what the options are for)
RUNS = [
    ("walk_wall.mp4", "", "the default: auto weighs the median plate against the learned matte"),
    ("kth_boxing.avi", "", "the default: no clean plate, so the learned person matte"),
    ("lateral_raise.mp4", "", "the default: no clean plate, so the learned person matte"),
    ("group_exercise.avi", "", "the default: the largest of three, tracked, with a warning"),
    ("group_exercise.avi", "--roi 135,60,100,228", "the default on the middle person alone"),
    ("walk_wall.mp4", "--segment median --motif-length 30",
     "the actor leaves every part of the frame, so the temporal median is a clean plate"),
    ("walk_wall.mp4", "--segment mog2 --motif-length 30", "the adaptive model on the same clip"),
    ("kth_boxing.avi", "--segment median", "refused: he never leaves, the median holds him"),
    ("kth_boxing.avi", "--segment color --color 0,0,0:180,255,80",
     "colour tracking of his dark clothes on the grey grass"),
    ("kth_boxing.avi", "--segment color --color 0,0,0:180,255,80 --motif-length 8 --motifs 3",
     "one punch per motif"),
    ("lateral_raise.mp4", "--segment median", "refused: no clean plate exists"),
    ("lateral_raise.mp4", "--segment knn --motif-length 60",
     "what an adaptive model makes of it: the moving arms only"),
    ("group_exercise.avi", "--segment color --color purple --roi 135,60,100,228",
     "the middle of three people, by the purple of the suits"),
    ("group_exercise.avi", "--segment color --color purple --roi 135,60,100,228 --motif-length 20 --range 2.5",
     "the same with longer motifs and a tighter range"),
]


# (clip, source frame, run index of "before" or None for a refusal, why, run index of "after")
PICTURES = [
    ("walk_wall.mp4", 200, 5, "before: median plate (the old default)", 0),
    ("lateral_raise.mp4", 100, None, "before: refused (no clean plate)", 2),
    ("kth_boxing.avi", 100, None, "before: refused (no clean plate)", 1),
    ("group_exercise.avi", 150, 12, "before: colour tracking of the suit", 4),
]


def _sprite(asset_path: Path, frame: int, height: int):
    import cv2
    import numpy as np

    import peopletex

    with peopletex.load(asset_path) as a:
        rgba = a.frame(frame)
    if rgba.size == 0:
        return np.full((height, height // 2, 3), 235, np.uint8)
    h, w = rgba.shape[:2]
    yy, xx = np.mgrid[0:h, 0:w]
    chk = ((((yy * 24 // h) + (xx * 24 // h)) % 2) * 60 + 150).astype(np.float32)[..., None] * np.array([0.7, 1.0, 0.7])
    a = rgba[..., 3:4].astype(np.float32) / 255
    img = (rgba[..., :3][..., ::-1].astype(np.float32) * a + chk * (1 - a)).astype(np.uint8)
    return cv2.resize(img, (max(1, round(w * height / h)), height), interpolation=cv2.INTER_AREA)


def pictures(footage: Path, out: Path, baked: dict[int, Path], folder: Path) -> Path:
    """The before/after picture of docs/footage.md."""
    import cv2
    import numpy as np

    height, rows = 220, []
    for clip, frame, before, why, after in PICTURES:
        cap = cv2.VideoCapture(str(footage / clip))
        cap.set(cv2.CAP_PROP_POS_FRAMES, frame)
        ok, src = cap.read()
        cap.release()
        src = cv2.resize(src, (round(src.shape[1] * height / src.shape[0]), height), interpolation=cv2.INTER_AREA)
        if before is None or before not in baked:
            old = np.full((height, 200, 3), 235, np.uint8)
            cv2.putText(old, "refused", (50, height // 2), cv2.FONT_HERSHEY_SIMPLEX, 0.7, (40, 40, 160), 2, cv2.LINE_AA)
        else:
            old = _sprite(baked[before], frame, height)
        new = _sprite(baked[after], frame, height)
        gap = np.full((height, 8, 3), 255, np.uint8)
        row = np.concatenate([src, gap, old, gap, new], 1)
        band = np.full((22, row.shape[1], 3), 255, np.uint8)
        cv2.putText(band, f"{clip} frame {frame}   |   {why}   |   now: the default bake", (4, 16),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.45, (30, 30, 30), 1, cv2.LINE_AA)
        rows.append(np.concatenate([band, row], 0))
    width = max(r.shape[1] for r in rows)
    sheet = np.concatenate([np.pad(r, ((0, 8), (0, width - r.shape[1]), (0, 0)), constant_values=255) for r in rows])
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "footage_person.jpg"
    cv2.imwrite(str(path), sheet, [cv2.IMWRITE_JPEG_QUALITY, 88])
    return path


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--footage", default=str(REPO.parent / "shared" / "footage"))
    ap.add_argument("--out", default=tempfile.mkdtemp(prefix="peopletex-footage-"))
    ap.add_argument("--pictures", metavar="DIR", help="write footage_person.jpg into DIR")
    args = ap.parse_args()
    from peopletex.cli import main as cli

    footage = Path(args.footage)
    if not footage.is_dir():
        print(f"no footage folder at {footage}")
        return 1
    Path(args.out).mkdir(parents=True, exist_ok=True)
    baked: dict[int, Path] = {}
    for k, (clip, options, why) in enumerate(RUNS):
        out = Path(args.out) / f"{Path(clip).stem}_{k}.ptex"
        argv = ["bake", str(footage / clip), "-o", str(out), *shlex.split(options)]
        print(f"\n$ peopletex bake {clip} -o {out.name} {options}\n  ({why})")
        stdout, stderr = io.StringIO(), io.StringIO()
        t = time.perf_counter()
        with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
            code = cli(argv)
        secs = time.perf_counter() - t
        for line in (stderr.getvalue() + stdout.getvalue()).splitlines():
            print("  " + line)
        print(f"  -> exit {code} in {secs:.1f} s")
        if code == 0:
            baked[k] = out
    if args.pictures:
        print(f"\nwrote {pictures(footage, Path(args.out), baked, Path(args.pictures))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
