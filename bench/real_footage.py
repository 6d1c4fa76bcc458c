"""Bake every clip of ../shared/footage with the options that suit it and print what came out.

The figures in docs/footage.md come from this script. Each entry is the
command line a user would type; a refusal is printed as the one-line error
the command gives (that is the expected outcome for some clips).

Usage: python bench/real_footage.py [--footage DIR] [--out DIR]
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


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--footage", default=str(REPO.parent / "shared" / "footage"))
    ap.add_argument("--out", default=tempfile.mkdtemp(prefix="peopletex-footage-"))
    args = ap.parse_args()
    from peopletex.cli import main as cli

    footage = Path(args.footage)
    if not footage.is_dir():
        print(f"no footage folder at {footage}")
        return 1
    Path(args.out).mkdir(parents=True, exist_ok=True)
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
    return 0


if __name__ == "__main__":
    sys.exit(main())
