"""The bake: footage in, one asset file out (paper sections 2 to 3.2).

Stages, each timed in :attr:`BakeResult.timings`:

1. ``segment``: read every frame once; segment the person, measure the
   features, encode the RGBA crop into the asset and keep a normalized
   silhouette (the frames themselves are never all held in memory);
2. ``motifs``: find the top-K motifs on the feature signal;
3. ``transitions``: forks within each motif and exit forks, with morph lines;
4. ``graph``: keep the largest strongly connected part;
5. ``flows``: an optical flow for every pair of frames a morph step shows (:mod:`.join_flow`);
6. ``write``: the header, then the file is moved into place atomically.

Nothing is written under the output name unless every stage succeeds.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from .. import asset_format
from ..asset_format import Action, Transition
from ..errors import AssetError, BakeError
from .features import FEATURE_NAMES, features_table, motif_signal, running_median, travel_channel
from .footage import Roi, open_footage, read_image
from .pruning import prune
from .discovery import AUTO_LENGTHS, MIN_OCCURRENCES, discover
from .motifs import FoundMotif
from .rest import Rest
from .root_motion import root_motion
from .options import BakeOptions
from .matte_check import MatteCheck, Sample, check_matte, sample_indices
from .pose import pose_channels
from .matte import SegmentSettings, clean_mask
from .person_scorer import PersonScorer
from .segment import make_scorer
from .frame_pass import default_workers, frame_pass, local_workers
from .transitions import build_transitions
from .join_flow import PlacedFrame, morph_flows, step_pairs
from .join_gate import frame_overlap


class BakeWarning(UserWarning):
    """Something the bake could do only in part (fewer motifs than asked, an unreachable action)."""


@dataclass(kw_only=True)
class BakeResult:
    """What a bake made, for the command line's summary and for tests."""

    path: Path  # the asset written
    frames: int  # frames in the asset
    fps: float  # the asset's frame rate
    segmentation: str  # the segmentation mode used, described
    motif_length: int  # the search window (frames); with search "spans", the median span
    range: float  # the range R of the motif search
    motifs: list[FoundMotif]  # as the search found them (FoundMotif.as_motif: as the asset stores them)
    actions: list[str]  # the name of each motif, in the same order
    transitions: list[Transition]  # the transitions written: those inside the playable part
    segments: list[tuple[int, int]]  # playable frame ranges, end exclusive
    unreachable: list[str]  # actions with an occurrence outside the playable part
    join_overlap: float = 0.0  # the join gate the transitions were made under (0: none)
    join_floor: float = 0.0  # the full-resolution overlap every kept join was checked against (0: none)
    below_floor: list[Transition] = field(default_factory=list)  # joins pruning kept, dropped by that check
    morph_flows: int = 0  # pairs of frames with a baked optical flow (0: none, or join_flow off)
    timings: dict[str, float] = field(default_factory=dict)  # seconds per stage
    warnings: list[str] = field(default_factory=list)  # the messages also raised as BakeWarning
    stochastic: dict | None = None  # rounds, iterations, exact motifs recovered
    comparisons: int = 0  # frame-to-frame silhouette comparisons made for the transitions
    lengths_tried: list = field(default_factory=list)  # (length, score) of --motif-length auto
    source_start: int = 0  # source frame number of asset frame 0
    series: np.ndarray | None = None  # the standardized motif signal the search ran on, per frame
    valid: np.ndarray | None = None  # (N,) bool: the frames the search and the graph use
    silhouettes: np.ndarray | None = None  # (N, D) normalized silhouettes (section 3.1)
    segmentation_chosen: str | None = None  # why --segment auto chose the mode it did
    matte_check: MatteCheck | None = None  # the matte check on the sampled frames
    rest: Rest | None = None  # the rest pose, where one recurs
    search: str = "windows"  # "spans": each action from one rest to the next; "windows": the paper's


def _read_image(path: str, what: str) -> np.ndarray:
    img = read_image(path, cv2.IMREAD_COLOR)
    if img is None:
        raise BakeError(f"cannot read {what} {path}: not an image OpenCV can decode")
    return img


def _progress(iterable, total, desc, enabled):
    """A progress bar over ``iterable`` (None: one to ``update`` by hand), or None when not enabled."""
    if not enabled:
        return iterable
    from tqdm import tqdm

    return tqdm(iterable, total=total, desc=desc, unit="frame", leave=False)


def _check_matte(samples: list[Sample], features, scorer, opts: BakeOptions, settings) -> MatteCheck:
    """The matte check on the sampled frames; a matte that is clearly not a person is refused."""
    learned_mode = scorer.name == "person"
    if not learned_mode:
        learned = PersonScorer(opts.person, steady=False)
        for s in samples:
            s.learned = clean_mask(learned.score(s.frame), settings).full("mask")
    check = check_matte(samples, features["bbox_h"], learned_mode)
    if check.refuse:
        advice = ("bake a --roi around one person, or give a plate or a matte" if learned_mode else
                  "use --segment person (the learned person matte, which --segment auto picks when no "
                  "plate, screen or matte is given), or give a clean plate or a matte")
        raise BakeError(f"the matte made by {scorer.description} is not a person: "
                        f"{'; '.join(check.problems)}. Nothing was written; {advice}")
    return check


def cut_by_frame_edge(features: dict[str, np.ndarray], size: tuple[int, int]) -> np.ndarray:
    """Frames whose person touches the left, right or top edge of the frame.

    The bottom edge is left out: footage framed tightly at the feet is common,
    and the person is still whole there.
    """
    x, y = features["bbox_x"], features["bbox_y"]
    w = features["bbox_w"]
    with np.errstate(invalid="ignore"):
        return (x <= 0) | (y <= 0) | (x + w >= size[0])


def ground_anchors(anchors: np.ndarray, fps: float) -> np.ndarray:
    """Put each frame's feet point on the floor under the person.

    The bottom of the bounding box leaves the floor in a jump; pinning it to
    the sprite's position would keep a jumping sprite on the ground. The
    floor is taken as the running median of the box bottom over one second
    either side, which a jump (well under a second in the air) does not move
    but a walk toward or away from the camera does. Returns float32 (N, 4).
    """
    out = anchors.copy()
    out[:, 3] = running_median(anchors[:, 3], max(1, int(round(fps))))
    return out.astype(np.float32)


POSE_SIGNAL_SHARE = 0.8  # --signal pose needs a skeleton in this share of the frames with a person
AUTO_POSE_SHARE = 0.95  # --signal auto takes the skeleton where it is found in this share of them
REST_NAME = "rest"


def _name_actions(motifs: list[FoundMotif], names: dict[str, int], rest: FoundMotif | None) -> list[Action]:
    """One action per motif: ``--name`` names (by action index), ``motif_K`` otherwise, ``rest`` for the rest pose."""
    actions = [mo for mo in motifs if mo is not rest]
    for name, k in names.items():
        if k >= len(actions):
            raise BakeError(
                f"--name {name}={k}: the bake found {len(actions)} action motifs (0..{len(actions) - 1}); "
                "pick one of those or ask for more with --motifs"
            )
        if name == REST_NAME and rest is not None:
            raise BakeError(f"--name {name}={k}: {REST_NAME!r} is the name of the rest pose; choose another")
    by_index = {k: name for name, k in names.items()}
    out = []
    taken = set(names)
    for mo in actions:
        name = by_index.get(mo.id, f"motif_{mo.id}")
        if mo.id not in by_index and name in taken:
            raise BakeError(f"--name {name} clashes with the default name of motif {mo.id}")
        out.append(Action(name, mo.id, mo.as_motif().occurrences))
    if rest is not None:
        out.append(Action(REST_NAME, rest.id, rest.as_motif().occurrences))
    return out


@dataclass
class _Input:
    """What the bake reads: the footage, its search window and its segmentation, prepared."""

    footage: object  # the opened footage (open_footage)
    m: int  # the motif window the footage must hold twice
    scorer: PersonScorer  # the segmentation, prepared on the footage
    settings: SegmentSettings


@dataclass
class _Frames:
    """The per-frame pass's output: every frame segmented, cropped and written."""

    got: object  # frame_pass's result (features, silhouettes, anchors, poses, samples, ...)
    n: int  # frames
    features: dict[str, np.ndarray]  # the per-frame features table
    landmarks: np.ndarray | None  # (n, 33, 3), with --pose
    check: MatteCheck


@dataclass
class _Motifs:
    """The motif search and what it ran on."""

    signal: str  # the signal used (with "+travel" where the travel channel joined it)
    height: float  # the person's median height, source pixels
    anchors: np.ndarray  # (n, 4) centroid and feet, grounded
    motion: np.ndarray  # (n, 2) root motion
    series: np.ndarray  # the standardized motif signal
    valid: np.ndarray  # (n,) bool: the frames the search and the graph use
    disc: object  # discover's result: motifs, m, R, rest, ...


@dataclass
class _Joins:
    """The actions and the transitions kept in the playable graph."""

    actions: list[Action]
    silhouettes: np.ndarray  # (n, D)
    forks: list[Transition]
    comparisons: int
    graph: object  # prune's result: segments, kept, unreachable


def _check_output(out: Path, opts: BakeOptions) -> None:
    if out.is_dir():
        raise BakeError(f"output {out} is a folder; give a file name such as {out / 'actor.ptex'}")
    if not out.parent.exists():
        raise BakeError(f"the output folder {out.parent} does not exist")
    if not out.parent.is_dir():
        raise BakeError(f"cannot write {out}: {out.parent} is a file, not a folder")
    if opts.report:
        from .report import check_report

        check_report(opts.report)  # fail before the work, not after it


def _open_input(footage, opts: BakeOptions) -> _Input:
    """The footage opened (long enough for two motif windows) and its segmentation prepared."""
    roi = Roi.parse(opts.roi) if opts.roi else None
    fp = open_footage(footage, start=opts.start, end=opts.end, roi=roi, fps=opts.fps)
    if opts.motif_length is None:
        m = max(4, round(fp.fps * 4 / 3))
    elif opts.motif_length == "auto":
        m = max(4, round(fp.fps * AUTO_LENGTHS[0]))  # the shortest candidate window must fit
    else:
        m = opts.motif_length
    if len(fp) < 2 * m:
        raise BakeError(
            f"the footage has {len(fp)} frames, fewer than two motif lengths (2 x {m}); "
            "use a shorter --motif-length or more footage"
        )
    background = None
    if opts.background:
        background = _read_image(opts.background, "background image")
        if roi is not None:
            background = background[roi.y : roi.y + roi.h, roi.x : roi.x + roi.w]
    matte = open_footage(opts.matte, start=opts.start, end=opts.end, roi=roi) if opts.matte else None
    settings = SegmentSettings()
    scorer = make_scorer(opts.segment, fp, background=background, color=opts.color, matte=matte,
                         settings=settings, person=opts.person, closer_legs=opts.closer_legs)
    scorer.prepare(fp)
    return _Input(fp, m, scorer, settings)


def _segment_frames(inp: _Input, opts: BakeOptions, writer, executor, msgs: list[str]) -> _Frames:
    """The per-frame pass (segmentation, crops written to ``writer``, features) and the matte check."""
    fp, scorer = inp.footage, inp.scorer
    bar = _progress(None, len(fp), "segment", opts.progress)
    try:
        got = frame_pass(fp, scorer, inp.settings, pad=opts.pad, pose=opts.pose, encoding=writer.encoding,
                         quality=writer.quality, picks=sample_indices(len(fp)), executor=executor,
                         workers=local_workers(opts.workers),
                         progress=bar.update if bar is not None else None, write=writer.add_encoded)
    finally:
        if bar is not None:
            bar.close()
    n = len(got.features)
    if n == 0:
        raise BakeError(f"{fp.source} yielded no frames in the range {fp.start}..{fp.end}")
    features = features_table(got.features)
    valid = np.isfinite(features["aspect"])
    if not valid.any():
        raise BakeError(
            f"no person was found in any frame by {scorer.description}; try another --segment "
            "mode, a --background plate, or a --roi around the person"
        )
    msgs.extend(scorer.notes(got.stats))
    landmarks = np.stack([p.landmarks for p in got.poses]) if opts.pose else None
    check = _check_matte(got.samples, features, scorer, opts, inp.settings)
    msgs.extend(check.problems)
    return _Frames(got, n, features, landmarks, check)


def _signal(fr: _Frames, fps: float, opts: BakeOptions, msgs: list[str]) -> tuple[str, np.ndarray | None]:
    """The signal the motif search runs on (``--signal auto`` decided) and the pose channels, if used."""
    pose_signal, signal = None, opts.signal
    if opts.pose and signal in ("pose", "auto"):
        pose_signal, found = pose_channels(fr.landmarks, fps)
        share = found[np.isfinite(fr.features["aspect"])].mean()
        if signal == "auto":
            signal = "pose" if share >= AUTO_POSE_SHARE else "multi"
            msgs.append(f"--signal auto used the {'skeleton' if signal == 'pose' else 'box features'}: "
                        f"a skeleton was found in {share:.0%} of the frames with a person")
        elif share < POSE_SIGNAL_SHARE:
            raise BakeError(
                f"the skeleton was found in only {share:.0%} of the frames with a person, too few to "
                "drive the motif search: bake with --signal aspect (or multi)")
    elif signal == "auto":
        signal = "multi"  # no skeleton baked
    return signal, pose_signal


def _find_motifs(inp: _Input, fr: _Frames, opts: BakeOptions, msgs: list[str]) -> _Motifs:
    """The motif signal (with root motion's travel), the frames it may use, and the search."""
    fp, features, n = inp.footage, fr.features, fr.n
    signal, pose_signal = _signal(fr, fp.fps, opts, msgs)
    height = float(np.nanmedian(features["bbox_h"]))
    anchors = ground_anchors(np.asarray(fr.got.anchors, np.float64).reshape(n, 4), fp.fps)
    motion = root_motion(np.asarray(fr.got.soles, np.float64), anchors[:, 2], anchors[:, 3], height, fp.fps)
    # the aspect signal stays the paper's one channel
    travel = travel_channel(motion[:, 0], height, fp.fps) if signal != "aspect" else None
    series, valid = motif_signal(features, signal, pose_signal, travel)
    if travel is not None:
        signal += "+travel"
    cut = cut_by_frame_edge(features, fp.size)
    if cut.any() and cut[valid].mean() < 0.5:
        # Half in view is no sprite frame (and its box is not the person's):
        # such frames stay in the asset but out of the search and the graph.
        valid = valid & ~cut
        msgs.append(f"{int(cut.sum())} frames where the person is cut by the frame's edge are left out")
    disc = discover(series, valid, fp.fps, None if opts.motifs == "auto" else opts.motifs,
                    motif_length=opts.motif_length, R=opts.range, method=opts.method, seed=opts.seed)
    m, R = disc.m, disc.R
    if not disc.actions:
        if disc.search == "spans":
            raise BakeError(
                f"no repeated action was found: of the {len(disc.rest.active_runs(valid))} stretches "
                f"between returns to the rest pose, none is repeated within range R={R:.3g}. Try a larger "
                f"--range, or footage where each action is done at least {MIN_OCCURRENCES} times")
        raise BakeError(
            f"no repeated action was found: no {m}-frame stretch repeats within range R={R:.3g}. Try a shorter --motif-length, a larger --range, or footage where actions repeat"
        )
    if opts.motifs != "auto" and len(disc.actions) < opts.motifs:
        k = len(disc.actions)
        msgs.append(
            f"found {k} action{'s' if k != 1 else ''} of the {opts.motifs} asked for: at range "
            f"R = {R:.3g} the rest of the footage matches those or is not repeated; a smaller "
            "--range may separate more"
        )
    return _Motifs(signal, height, anchors, motion, series, valid, disc)


def _build_joins(fr: _Frames, mo: _Motifs, fps: float, opts: BakeOptions) -> _Joins:
    """The actions named and every transition of the footage with its morph lines (graph not yet pruned)."""
    disc, valid, n = mo.disc, mo.valid, fr.n
    actions = _name_actions(disc.motifs, opts.names, disc.rest_motif)
    sil = np.stack(fr.got.silhouettes)
    fr.got.silhouettes.clear()  # held once, as the one (N, D) array
    ends = [int(i) for i in np.flatnonzero(valid[:-1] & ~valid[1:]) + 1] + [n]
    tally = [0]
    forks = build_transitions(sil, valid, fr.features, disc.motifs, ends,
                              opts.exit_window or max(2, disc.m // 4), opts.line_threshold * mo.height, tally,
                              fr.landmarks, fps, mo.anchors[:, 2], mo.anchors[:, 3], opts.join_overlap)
    return _Joins(actions, sil, forks, tally[0], None)


def _placed(writer, placement: np.ndarray, anchors: np.ndarray) -> Callable[[int], PlacedFrame]:
    """Asset frame ``i``'s crop, read back from the asset being written, and where it sits."""
    return lambda i: PlacedFrame(writer.read_frame(i), int(placement[i, 0]), int(placement[i, 1]),
                                 float(anchors[i, 2]), float(anchors[i, 3]))


def _prune_joins(joins: _Joins, mo: _Motifs, opts: BakeOptions, msgs: list[str],
                 frame: Callable[[int], PlacedFrame]) -> tuple[_Joins, list[Transition]]:
    """The playable graph: the transitions it keeps, and the actions left unreachable said.

    The gate the transitions were made under compares coarse masks (:mod:`.join_gate`). The joins
    pruning keeps are checked again on the frames as the asset stores them: a join whose two
    frames overlap under ``join_floor`` at full resolution (:func:`.join_gate.frame_overlap`) is
    dropped and the graph pruned again without it. Returns the joins and those dropped."""
    occ_by_name = {a.name: list(a.occurrences) for a in joins.actions}
    forks = joins.forks
    graph = prune(mo.valid, [(f.src, f.dst) for f in forks], occ_by_name)
    below: list[Transition] = []
    if opts.join_floor > 0 and graph.kept:
        placed: dict[int, PlacedFrame] = {}

        def at(i: int) -> PlacedFrame:
            if i not in placed:
                placed[i] = frame(i)
            return placed[i]

        low = {i for i in graph.kept
               if frame_overlap(at(forks[i].src), at(forks[i].dst), forks[i].kind == "mirror") < opts.join_floor}
        if low:
            below = [forks[i] for i in sorted(low)]
            forks = [f for i, f in enumerate(forks) if i not in low]
            graph = prune(mo.valid, [(f.src, f.dst) for f in forks], occ_by_name)
    if not graph.segments:
        raise BakeError(
            "the footage and its transitions form no loop that playback could follow forever; "
            "try more --motifs or a longer clip"
        )
    for name in graph.unreachable:
        msgs.append(f"action {name} cannot be reached from every state and left again"
                    + (f": no join between frames overlapping at least {opts.join_overlap:g} at the feet "
                       "leads into it and out (a lower --join-overlap makes more joins, some of them "
                       "between unlike poses)" if opts.join_overlap > 0 else ""))
    return _Joins(joins.actions, joins.silhouettes, [forks[i] for i in graph.kept], joins.comparisons, graph), below


def _flows(joins: _Joins, placement: np.ndarray, anchors: np.ndarray, writer, opts: BakeOptions):
    """The morph flows of the kept joins' steps (bake/join_flow.py), or None without ``join_flow``."""
    if not opts.join_flow:
        return None
    pairs = step_pairs(joins.forks, joins.graph.segments)
    bar = _progress(None, len(pairs), "flows", opts.progress)
    try:
        return morph_flows(pairs, _placed(writer, placement, anchors),
                           progress=bar.update if bar is not None else None,
                           workers=local_workers(opts.workers))
    finally:
        if bar is not None:
            bar.close()


def _header(inp: _Input, fr: _Frames, mo: _Motifs, joins: _Joins, placement: np.ndarray, flows,
            opts: BakeOptions) -> dict:
    """The asset's header, as the writer takes it."""
    fp, disc = inp.footage, mo.disc
    return {
        "fps": fp.fps,
        "source_size": list(fp.size),
        "source_start": fp.start,
        "placement": placement,
        "anchors": mo.anchors,
        "root_motion": mo.motion,
        "features": fr.features,
        **({"pose": {"landmarks": fr.landmarks,
                     "presence": np.array([p.presence for p in fr.got.poses], np.float32)}}
           if opts.pose else {}),
        "actions": joins.actions,
        "motifs": [m.as_motif() for m in disc.motifs],
        "transitions": joins.forks,
        **({"morph_flows": flows} if flows is not None else {}),
        "graph": {"segments": [list(s) for s in joins.graph.segments]},
        "bake": {**opts.settings(), "motif_length": disc.m, "range": disc.R, "signal_used": mo.signal,
                 "search": disc.search,
                 "segmentation": inp.scorer.description},
    }


def bake(footage, out, *, executor=None, **options) -> BakeResult:
    """Bake footage of a person into an asset file.

    Its stages read and return typed values: :class:`_Input` (the footage and its segmentation),
    :class:`_Frames` (the per-frame pass), :class:`_Motifs`, :class:`_Joins`; then the flows.

    Parameters
    ----------
    footage : str or path
        A video, a folder or glob of images, or RGBA images.
    out : str or path
        The asset to write; replaced atomically, untouched on any error.
    executor : concurrent.futures.Executor, optional
        Runs the per-frame pass's chunks (:mod:`.frame_pass`): a process pool, a
        Dask ``Client``'s executor, ... Its workers must reach the footage at the
        same path. Default: a local process pool of ``workers`` processes.
    **options
        Any field of :class:`~peopletex.bake.options.BakeOptions`.

    Returns
    -------
    BakeResult

    Raises
    ------
    BakeError
        Bad input or options, no person, too little footage, no motif found.
    """
    try:
        opts = BakeOptions(**options)
    except TypeError as exc:
        raise BakeError(f"unknown bake option: {exc}") from None
    opts.check()
    out = Path(out)
    _check_output(out, opts)
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    inp = _open_input(footage, opts)
    timings["prepare"] = time.perf_counter() - t0

    msgs: list[str] = []
    if executor is None and opts.workers is not None and opts.workers > local_workers(opts.workers):
        msgs.append(f"--workers {opts.workers}: this process may run on {default_workers()} cores, so "
                    f"the bake starts {local_workers(opts.workers)} workers (one a core)")
    try:
        writer = asset_format.AssetWriter(out, encoding=opts.encoding)
    except AssetError as exc:
        raise BakeError(str(exc)) from None
    with writer:
        t = time.perf_counter()
        fr = _segment_frames(inp, opts, writer, executor, msgs)
        timings["segment"] = time.perf_counter() - t
        t = time.perf_counter()
        mo = _find_motifs(inp, fr, opts, msgs)
        timings["motifs"] = time.perf_counter() - t
        t = time.perf_counter()
        joins = _build_joins(fr, mo, inp.footage.fps, opts)
        timings["transitions"] = time.perf_counter() - t
        t = time.perf_counter()
        placement = np.asarray(fr.got.placement, np.int32).reshape(fr.n, 4)
        joins, below = _prune_joins(joins, mo, opts, msgs, _placed(writer, placement, mo.anchors))
        timings["graph"] = time.perf_counter() - t
        t = time.perf_counter()
        flows = _flows(joins, placement, mo.anchors, writer, opts)
        timings["flows"] = time.perf_counter() - t
        t = time.perf_counter()
        path = writer.finish(_header(inp, fr, mo, joins, placement, flows, opts))
        timings["write"] = time.perf_counter() - t
    timings["total"] = time.perf_counter() - t0
    for msg in msgs:
        warnings.warn(msg, BakeWarning, stacklevel=2)
    result = _result(Path(path), inp, fr, mo, joins, opts, timings, msgs, below)
    result.morph_flows = len(flows) if flows is not None else 0
    if opts.report:
        from .report import write_report

        t = time.perf_counter()
        write_report(opts.report, result, fr.got.thumbs, fr.features)
        timings["report"] = time.perf_counter() - t
    return result


def _result(path: Path, inp: _Input, fr: _Frames, mo: _Motifs, joins: _Joins, opts: BakeOptions,
            timings: dict[str, float], msgs: list[str], below: list[Transition]) -> BakeResult:
    disc, scorer = mo.disc, inp.scorer
    return BakeResult(
        path=path, frames=fr.n, fps=inp.footage.fps, segmentation=scorer.description, motif_length=disc.m,
        range=disc.R, motifs=disc.motifs, actions=[a.name for a in joins.actions], transitions=joins.forks,
        segments=joins.graph.segments, unreachable=joins.graph.unreachable, join_overlap=opts.join_overlap,
        join_floor=opts.join_floor, below_floor=below,
        timings=timings, warnings=msgs, stochastic=disc.stochastic, comparisons=joins.comparisons,
        lengths_tried=disc.tried, source_start=inp.footage.start, series=mo.series, valid=mo.valid,
        silhouettes=joins.silhouettes, segmentation_chosen=scorer.chosen, matte_check=fr.check, rest=disc.rest,
        search=disc.search)


__all__ = ["bake", "BakeResult", "BakeWarning", "FEATURE_NAMES"]
