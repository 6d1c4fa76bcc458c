"""``peopletex bake``: the command line over :func:`peopletex.bake.pipeline.bake`."""

from __future__ import annotations

import argparse
import sys
import warnings
from contextlib import contextmanager

from ..errors import BakeError

from .options import parse_names
from .pipeline import BakeWarning, bake

CONNECT_SECONDS = 10  # how long --scheduler waits for the scheduler to answer


def run(args: argparse.Namespace) -> int:
    options = dict(
        motif_length=args.motif_length, motifs=args.motifs, range=args.range, method=args.method,
        signal=args.signal, names=parse_names(args.name), seed=args.seed, segment=args.segment,
        background=args.background, color=args.color, person=args.person, pose=args.pose, matte=args.matte, start=args.start,
        end=args.end, roi=args.roi, fps=args.fps, encoding=args.encoding, report=args.report,
        progress=not args.quiet and sys.stderr.isatty(), workers=args.workers,
    )
    with warnings.catch_warnings(record=True) as caught, cluster(args.scheduler) as executor:
        warnings.simplefilter("always", BakeWarning)
        result = bake(args.footage, args.output, executor=executor, **options)
    for w in caught:
        print(f"peopletex bake: warning: {w.message}", file=sys.stderr)
    if not args.quiet:
        print(summary(result))
    return 0


@contextmanager
def cluster(address: str | None):
    """The executor of the Dask cluster at ``address`` (None: no cluster, the bake's own pool)."""
    if address is None:
        yield None
        return
    try:
        from distributed import Client
    except ImportError:
        raise BakeError("--scheduler needs Dask's distributed package: pip install 'peopletex[cluster]'") from None
    try:
        client = Client(address, timeout=CONNECT_SECONDS)
    except (OSError, TimeoutError, ValueError) as exc:
        raise BakeError(f"--scheduler {address}: cannot reach a Dask scheduler there ({exc}); start one with "
                        "'dask scheduler' and workers with 'dask worker ADDRESS'") from None
    try:
        yield client.get_executor()
    finally:
        client.close()


def summary(result) -> str:
    lines = [
        f"wrote {result.path}: {result.frames} frames at {result.fps:g} fps",
        f"segmentation: {result.segmentation}",
    ]
    if result.segmentation_chosen:
        lines.append(f"  ({result.segmentation_chosen})")
    mc = result.matte_check
    if mc is not None:
        overlap = (f"IoU {mc.iou:.2f} with the learned person matte ({mc.inside:.0%} of it on the person), "
                   if mc.iou is not None else "")
        verdict = "no problem found" if not mc.problems else f"{len(mc.problems)} problem(s), see the warnings"
        lines.append(f"matte check on {len(mc.samples)} frames: {overlap}covers {mc.cover:.0%} of the frame; {verdict}")
    if result.rest is not None:
        share = result.rest.frames[result.valid].mean() if result.valid is not None else 0.0
        lines.append(f"rest pose: {len(result.rest.runs)} rests, {share:.0%} of the frames with a person")
    if result.search == "spans":
        lines.append(f"actions searched whole, from one rest to the next (median {result.motif_length} "
                     f"frames), range R = {result.range:.3g}")
    else:
        lines.append(f"motif length {result.motif_length} frames, range R = {result.range:.3g}")
    if result.lengths_tried:
        lines.append("motif length chosen from: " + ", ".join(
            f"{m} frames (score {score:.2f})" for m, score in result.lengths_tried))
    if result.stochastic:
        s = result.stochastic
        lines.append(
            f"stochastic search: {s['iterations']} iterations in {s['rounds']} rounds, "
            f"found {s['exact_found']} of the exact search's {s['exact_total']} motifs"
        )
    lines.append("actions (source frames, inclusive):")
    for name, mo in zip(result.actions, result.motifs):
        first = result.source_start  # as `peopletex inspect` prints them: source frames, inclusive
        occ = ", ".join(f"{first + s}-{first + e - 1}" for s, e in mo.occurrences)
        lines.append(f"  {name}: {mo.count} occurrences, {mo.length} frames ({occ})")
    kinds = {}
    for f in result.transitions:
        kinds[f.kind] = kinds.get(f.kind, 0) + 1
    lines.append("transitions: " + ", ".join(f"{v} {k}" for k, v in sorted(kinds.items())))
    playable = sum(e - s for s, e in result.segments)
    lines.append(f"playable: {playable} of {result.frames} frames")
    t = result.timings
    lines.append("time: " + ", ".join(f"{k} {v:.2f}s" for k, v in t.items()))
    return "\n".join(lines)
