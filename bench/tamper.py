"""Tampered sprite snapshots at scale: ``python bench/tamper.py [--cases 10000] [--seed 0]``.

The suite runs a few hundred cases (tests/test_sprite_tamper.py); this runs as
many as asked on the same tiny hand-made asset and prints how many were
refused with SpriteError and how many restored a sprite that then played.
Any other exception stops it, naming the case.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from asset_builders import tiny_asset  # noqa: E402
from snapshot_tampering import exercise, snapshots  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", type=int, default=10_000)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        asset = tiny_asset(Path(d))
        t = time.perf_counter()
        counts = exercise(asset, snapshots(asset), args.cases, args.seed)
        secs = time.perf_counter() - t
    print(f"{args.cases} tampered snapshots in {secs:.1f} s: {counts['refused']} refused with SpriteError, "
          f"{counts['restored']} restored and played on; no other exception")
    return 0


if __name__ == "__main__":
    sys.exit(main())
