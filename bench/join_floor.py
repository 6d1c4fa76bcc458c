"""The full-resolution floor on kept joins (``--join-floor``): what each floor keeps, per clip.

The bake gates its joins on coarse masks (``--join-overlap``), then checks every join that
pruning keeps on the frames as the asset stores them: a join whose two people overlap under
the floor at their feet (``bake.join_gate.frame_overlap``) is dropped, and the graph pruned
again. This bench bakes each clip once with no floor (``join_floor=0``, no morph flows), finds
the overlap of each of its kept joins, and prunes the graph again at each floor as the bake
does (``bake.pruning.prune``), printing per clip and floor:

- **joins**: the joins kept (of those the clip keeps with no floor);
- **<.6**: the share of them whose two frames overlap under 0.6 at full resolution;
- **playable**: the frames in the playable graph;
- **actions**: the actions reachable (of the clip's actions).

The bake prunes from every join it made; this bench from those the no-floor bake kept. The two
differ only where dropping joins leaves another strongly connected part the largest, which the
bench cannot see; ``bench/joins.py`` gives the real bake at the default floor.

The clips are ``bench/joins.py``'s: the shared real clips and the generated TUNE and REPORT sets.

Usage: python bench/join_floor.py [--set tune|report|shared|all] [--out DIR] [--floors 0,0.55,...]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import peopletex  # noqa: E402
from peopletex.bake.join_flow import PlacedFrame  # noqa: E402
from peopletex.bake.join_gate import frame_overlap  # noqa: E402
from peopletex.bake.pipeline import bake  # noqa: E402
from peopletex.bake.pruning import prune  # noqa: E402

import joins_footage  # noqa: E402  (the generated sets, beside this script)
from joins import SHARED, SHARED_CLIPS  # noqa: E402

FLOORS = (0.0, 0.5, 0.55, 0.6, 0.65, 0.7)
GATE = 0.6  # the share under this is printed (bench/joins.py's gate)


def clip_overlaps(video: Path, out: Path, name: str):
    """The clip baked with no floor (cached): its valid frames, kept joins and their overlaps,
    its actions' occurrences and its frame count."""
    asset_path = out / f"{name}-nofloor.ptex"
    valid_path = out / f"{name}-nofloor-valid.npy"
    if not (asset_path.exists() and valid_path.exists()):
        result = bake(video, asset_path, join_floor=0.0, join_flow=False)
        np.save(valid_path, np.asarray(result.valid, bool))
    valid = np.load(valid_path)
    with peopletex.load(asset_path) as asset:
        def placed(i):
            p, a = asset.placement(i), asset.anchors[i]
            return PlacedFrame(np.asarray(asset.frame(i)), p.x, p.y, float(a[2]), float(a[3]))

        cache: dict[int, PlacedFrame] = {}

        def at(i):
            if i not in cache:
                cache[i] = placed(i)
            return cache[i]

        joins = [(t.src, t.dst) for t in asset.transitions]
        overlaps = np.array([frame_overlap(at(t.src), at(t.dst), t.kind == "mirror") for t in asset.transitions])
        occ = {n: list(asset.action(n).occurrences) for n in asset.actions}
        n = asset.frame_count
    return valid, joins, overlaps, occ, n


def floor_row(valid, joins, overlaps, occ, floor: float) -> dict:
    keep = [j for j, ov in zip(joins, overlaps) if ov >= floor]
    ov = np.array([o for o in overlaps if o >= floor])
    g = prune(valid, keep, occ)
    kept_ov = ov[g.kept] if len(ov) else ov
    return {"joins": len(g.kept), "under": float(np.mean(kept_ov < GATE)) if len(kept_ov) else float("nan"),
            "playable": sum(e - s for s, e in g.segments), "actions": len(occ) - len(g.unreachable)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--set", choices=("tune", "report", "shared", "all"), default="all")
    ap.add_argument("--out", default=str(Path(tempfile.gettempdir()) / "peopletex-join-floor"),
                    help="cache of footage and assets (default: %(default)s)")
    ap.add_argument("--floors", default=",".join(f"{f:g}" for f in FLOORS))
    args = ap.parse_args()
    floors = [float(v) for v in args.floors.split(",")]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    warnings.simplefilter("ignore")
    sets = ("shared", "tune", "report") if args.set == "all" else (args.set,)
    t_all = time.perf_counter()
    print("per floor: joins kept / playable frames / actions reachable; <.6: share of the kept joins "
          "whose frames overlap under 0.6 at full resolution")
    print(f"{'clip':<16}" + "".join(f"{f'floor {f:g}':>26}" for f in floors))
    for which in sets:
        if which == "shared":
            clips = [(Path(n).stem, SHARED / n) for n in SHARED_CLIPS if (SHARED / n).exists()]
        else:
            clips = [(c.name, c) for c in joins_footage.clips(which)]
        print(f"-- {which}")
        for name, src in clips:
            video = src if isinstance(src, Path) else joins_footage.video(src, out / "footage")
            try:
                valid, joins, overlaps, occ, n = clip_overlaps(video, out, name)
            except peopletex.PeopletexError as exc:
                print(f"{name:<16} failed: {str(exc).splitlines()[0][:100]}")
                continue
            cells = []
            for f in floors:
                r = floor_row(valid, joins, overlaps, occ, f)
                cells.append(f"{r['joins']:>4} {r['under']:.2f} {r['playable']:>5}/{n:<5} {r['actions']}/{len(occ)}")
            print(f"{name:<16}" + "".join(f"{c:>26}" for c in cells), flush=True)
    print(f"({time.perf_counter() - t_all:.0f} s in all)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
