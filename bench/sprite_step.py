"""Benchmark: ``Sprite.update`` per sprite, this tree's code against a git revision's.

For judging a change to the sprite's step: both versions run in one process, their
sprites in the same state under the same commands, timed in turns (CPU time, so other
work on the machine weighs less) and each kept at the least of many short runs. Prints,
per asset and kind of sprite, the microseconds per sprite per update of each and their
ratio.

Kinds: ``idle`` (following the footage), ``random`` (random mode) and ``mix`` (one in
three random, and a third of them told to perform a random action every 30 updates).
Assets: the synthetic one of ``bench/runtime.py`` and any baked ``--asset X.ptex``.

Run: ``python bench/sprite_step.py --against HEAD`` (about a minute per asset);
``--rounds`` sets how many turns each version gets.
"""

from __future__ import annotations

import argparse
import gc
import random
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from runtime import synthetic_asset  # noqa: E402  (bench/runtime.py)

import peopletex  # noqa: E402
from peopletex.runtime.sprite import Sprite  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
COUNT = 300  # sprites per kind
DT = 1 / 30
UPDATES = 20  # updates per timed run


def reference_package(rev: str, into: Path):
    """The package as of git revision ``rev``, imported as ``peopletex_ref``."""
    archive = into / "ref.tar"
    with archive.open("wb") as f:
        subprocess.run(["git", "-C", str(ROOT), "archive", rev], stdout=f, check=True)
    with tarfile.open(archive) as t:
        t.extractall(into / "peopletex_ref", filter="data")
    sys.path.insert(0, str(into))
    import peopletex_ref
    from peopletex_ref.runtime.sprite import Sprite as RefSprite

    return peopletex_ref, RefSprite


def sprites(load, sprite_type, path, kind: str) -> list:
    asset = load(path)
    out = [sprite_type(asset, seed=i, random=(kind == "random" or (kind == "mix" and i % 3 == 1)), max_events=64)
           for i in range(COUNT)]
    rng = random.Random(1)
    for s in out:  # spread them over the footage
        s.update(rng.uniform(0, 3))
    return out


def timed_run(group: list, actions: list, seed: int, commands: bool) -> float:
    """Microseconds of CPU per sprite per update over one run."""
    rng = random.Random(seed)
    total = 0.0
    for r in range(UPDATES):
        if commands and r % 30 == 0:
            for j in range(0, len(group), 3):
                group[j].perform(rng.choice(actions))
        t0 = time.process_time()
        for s in group:
            s.update(DT)
        total += time.process_time() - t0
        if r % 16 == 0:
            for s in group:
                s.poll_events()
    return total / (UPDATES * len(group)) * 1e6


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--against", default="HEAD", help="the git revision to compare with (default HEAD)")
    ap.add_argument("--asset", action="append", default=[], help="a baked .ptex to include (repeatable)")
    ap.add_argument("--rounds", type=int, default=60, help="timed runs of each version per cell (default 60)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        ref, RefSprite = reference_package(args.against, tmp)
        synthetic_asset(tmp / "synthetic.ptex")
        paths = {"synthetic": tmp / "synthetic.ptex", **{Path(a).stem: Path(a) for a in args.asset}}
        print(f"Sprite.update per sprite, {COUNT} sprites, dt = 1/30 s; this tree against {args.against}")
        print(f"{'asset':14s} {'kind':7s} {args.against[:10]:>10s} {'this tree':>10s}  ratio")
        for name, path in paths.items():
            for kind in ("idle", "random", "mix"):
                groups = {"ref": sprites(ref.load, RefSprite, path, kind),
                          "new": sprites(peopletex.load, Sprite, path, kind)}
                actions = list(groups["new"][0].graph.performable)
                best = {"ref": float("inf"), "new": float("inf")}
                gc.disable()
                try:
                    for i in range(args.rounds):
                        for which in (("ref", "new") if i % 2 else ("new", "ref")):
                            best[which] = min(best[which], timed_run(groups[which], actions, i, kind == "mix"))
                finally:
                    gc.enable()
                print(f"{name:14s} {kind:7s} {best['ref']:8.3f}us {best['new']:8.3f}us  {best['new'] / best['ref']:.3f}",
                      flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
