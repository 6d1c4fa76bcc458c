"""The per-frame pass: every frame segmented, measured, cut out and encoded, in chunks.

The footage is cut into chunks of :data:`CHUNK_FRAMES` frames counted from
its first frame, the last cut finer (:func:`chunks`). Each chunk is read and
processed on its own (in this process, or on a worker of any
``concurrent.futures.Executor``), starting
:data:`WARMUP_FRAMES` frames early so that whatever the segmentation carries
from frame to frame (the person tracked from the frame before, the learned
matte's steady crop) has settled by the chunk's first frame; the warm-up
frames' results are dropped. The results come back in order and are
written in order. Chunk boundaries depend on the footage alone, so the asset
is the same byte for byte whatever the number of workers or the executor.

A scorer that learns the scene as it goes (MOG2, KNN) cannot restart
mid-clip; its footage is one chunk, done in this process.
"""

from __future__ import annotations

import os
import sys
import weakref
from collections import deque
from contextlib import contextmanager
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field

import cv2
import numpy as np

from .. import asset_format
from ..errors import BakeError
from .features import frame_features
from .footage import Footage
from .matte_check import Sample
from .person_matte import largest_box
from .pose import NO_POSE, Pose, PoseModel
from .root_motion import soles_x
from .matte import Scorer, SegmentSettings, clean_mask
from .silhouette import GRID, normalized_silhouette
from .stages import run_pool

CHUNK_FRAMES = 600  # frames a worker segments at a time
WARMUP_FRAMES = 30  # frames read before a chunk's first, so its first frame has a past
THUMB_COUNT = 48  # frames kept small for the report


@dataclass
class FramePass:
    """What the per-frame pass keeps of each frame, in frame order."""

    features: list[tuple[float, ...]] = field(default_factory=list)
    placement: list[tuple[int, int, int, int]] = field(default_factory=list)
    anchors: list[tuple[float, float, float, float]] = field(default_factory=list)
    silhouettes: list[np.ndarray] = field(default_factory=list)
    thumbs: list[tuple[int, np.ndarray]] = field(default_factory=list)
    samples: list[Sample] = field(default_factory=list)  # for the matte check
    poses: list[Pose] = field(default_factory=list)  # with --pose
    soles: list[float] = field(default_factory=list)  # x of the feet on the ground (root motion)
    frames: list[tuple[bytes, tuple[int, int]]] = field(default_factory=list)  # encoded crop, (w, h)
    stats: list = field(default_factory=list)  # the scorer's stats() of each chunk, for its notes()

    def extend(self, other: "FramePass") -> None:
        for name in ("features", "placement", "anchors", "silhouettes", "thumbs", "samples", "poses",
                     "soles", "frames", "stats"):
            getattr(self, name).extend(getattr(other, name))


@dataclass
class Chunk:
    """One chunk's work: everything a worker needs, and nothing it cannot be sent."""

    footage: Footage  # the chunk's frames, warm-up included
    first: int  # index in the whole footage of the footage's first frame
    skip: int  # warm-up frames at the front whose results are dropped
    scorer: Scorer
    settings: SegmentSettings
    pad: int
    pose: bool
    encoding: str
    quality: int | None
    picks: frozenset[int]  # frame indices (whole footage) kept as samples for the matte check
    thumb_every: int


def chunks(n: int) -> list[tuple[int, int]]:
    """The chunks of ``n`` frames, ``(start, end)``, end exclusive.

    :data:`CHUNK_FRAMES` frames each from the first frame; where there are three chunks or
    more and the last holds at least half a chunk, the last is cut into a half and two
    quarters, so that the workers finish nearly together instead of one working through a
    whole last chunk while the others wait. The cut depends on ``n`` alone.
    """
    out = [(a, min(n, a + CHUNK_FRAMES)) for a in range(0, n, CHUNK_FRAMES)]
    a, b = out[-1] if out else (0, 0)
    if len(out) >= 3 and 2 * (b - a) >= CHUNK_FRAMES:
        half, three_quarters = a + (b - a) // 2, a + 3 * (b - a) // 4
        out[-1:] = [(a, half), (half, three_quarters), (three_quarters, b)]
    return out


def default_workers() -> int:
    """The cores this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def local_workers(asked: int | None) -> int:
    """The processes a local pool starts for ``asked`` workers (None: every core): at most one a
    core this process may run on. The per-frame pass keeps a core busy per worker, so more
    processes than cores only add their memory and their switching (12 workers on 2 cores for a
    6,000-frame clip: 1.16 GB and 22.9 s, against 423 MB and 12.7 s with 2)."""
    cores = default_workers()
    return cores if asked is None else max(1, min(int(asked), cores))


def _checked(footage: Footage):
    """The footage's frames, each checked to match the clip's first in size and channels."""
    for i, frame in enumerate(footage.prefetch()):
        if frame.shape[1] != footage.size[0] or frame.shape[0] != footage.size[1]:
            raise BakeError(f"frame {footage.start + i} of {footage.source} changes size mid-clip")
        if (frame.ndim == 3 and frame.shape[2] == 4) != footage.has_alpha:
            raise BakeError(
                f"frame {footage.start + i} of {footage.source} "
                f"{'has' if not footage.has_alpha else 'lacks'} an alpha channel unlike the first; "
                "give images that all have a matte or none")
        yield frame


def _pose_stage(threshold: float):
    """One worker's pose function: (frame, score) -> (frame, score, Pose), with its own network.

    The person's box is the largest part of the score above ``threshold``
    (the clean-up's), found on a grid of about 320 pixels a side.
    """
    model = PoseModel()

    def run(item):
        frame, score = item
        return frame, score, model(frame, largest_box(score, threshold, max_side=320))

    return run


def run_chunk(job: Chunk, tick=None) -> FramePass:
    """Segment, measure, cut out and encode the frames of one chunk (warm-up results dropped).

    ``tick``, if given, is called once per frame kept (a progress bar).
    """
    out = FramePass()
    scorer, settings = job.scorer, job.settings
    scorer.start(job.footage)
    previous = None
    zero = np.zeros(GRID[0] * GRID[1], np.float32)
    if job.pose:  # the pose stage finds the person's box on the whole score
        frames = run_pool(scorer.stream(_checked(job.footage)), lambda: _pose_stage(settings.threshold),
                          workers=2, name="peopletex-pose")
    else:
        frames = ((frame, score, None) for frame, score in scorer.scores(_checked(job.footage)))
    try:
        for k, (frame, score, pose) in enumerate(frames):
            i = job.first + k
            matte = clean_mask(score, settings, previous)
            feats = frame_features(matte)
            if matte.bbox is not None:
                previous = (feats[6], feats[7])
            if k < job.skip:
                continue
            if tick is not None:
                tick()
            if job.pose:
                out.poses.append(pose if matte.bbox is not None else NO_POSE)
            out.features.append(feats)
            if i in job.picks:
                out.samples.append(Sample(i, frame, matte.full("mask")))
            if i % job.thumb_every == 0:
                tw = 64
                th = max(1, tw * frame.shape[0] // frame.shape[1])
                out.thumbs.append((i, cv2.resize(matte.full("alpha"), (tw, th), interpolation=cv2.INTER_AREA)))
            if matte.bbox is None:
                out.frames.append((b"", (0, 0)))
                out.placement.append((0, 0, 0, 0))
                out.anchors.append((np.nan,) * 4)
                out.soles.append(np.nan)
                out.silhouettes.append(zero)
                continue
            x, y, w, h = matte.bbox
            cx, cy = feats[6], feats[7]
            ox, oy = matte.origin
            rh, rw = matte.alpha.shape
            x0, y0 = max(ox, x - job.pad), max(oy, y - job.pad)
            x1, y1 = min(ox + rw, x + w + job.pad), min(oy + rh, y + h + job.pad)
            alpha = matte.alpha[y0 - oy : y1 - oy, x0 - ox : x1 - ox]
            colour, alpha = scorer.finish_frame(frame[y0:y1, x0:x1], alpha, (x0, y0))
            out.frames.append(asset_format.encode_crop(job.encoding, job.quality, colour, alpha))
            out.placement.append((x0, y0, x1 - x0, y1 - y0))
            out.anchors.append((cx, cy, cx, float(y + h)))  # feet on the floor: ground_anchors
            out.soles.append(soles_x(matte.mask, ox))
            out.silhouettes.append(normalized_silhouette(frame, matte, (cx, cy)))
    finally:
        frames.close()  # every stage's thread stops and is joined here, whatever ended the loop
    out.stats = [scorer.stats()]
    return out


def frame_pass(footage: Footage, scorer: Scorer, settings: SegmentSettings, *, pad: int, pose: bool,
               encoding: str, quality: int | None, picks, executor=None, workers: int = 1,
               progress=None, write=None) -> FramePass:
    """Every frame of ``footage``, chunk by chunk (see the module docstring).

    Parameters
    ----------
    executor : concurrent.futures.Executor, optional
        Runs the chunks; default: a local process pool of ``workers`` processes,
        or this process where ``workers`` is 1 or the footage is one chunk.
    progress : callable, optional
        Called with the number of frames done as each chunk finishes.
    write : callable, optional
        Given each frame's encoded crop and (w, h), in frame order, as each chunk comes back
        (``AssetWriter.add_encoded``); the crops are then not kept in the result, so they take
        the memory of the chunks in flight, not of the footage.
    """
    n = len(footage)
    parts = chunks(n) if scorer.chunkable else [(0, n)]
    thumb_every = max(1, n // THUMB_COUNT)
    picks = frozenset(int(p) for p in picks)

    def job(a: int, b: int) -> Chunk:
        lo = max(0, a - WARMUP_FRAMES)  # the first chunk (a = 0) has no warm-up
        return Chunk(footage.window(lo, b), lo, a - lo, scorer.for_chunk(), settings, pad, pose, encoding,
                     quality, picks, thumb_every)

    out = FramePass()

    def merge(part: FramePass) -> None:
        if write is not None:
            for chunk, size in part.frames:
                write(chunk, size)
            part.frames = []
        out.extend(part)

    def serial() -> FramePass:
        for a, b in parts:
            tick = (lambda: progress(1)) if progress is not None else None
            merge(run_chunk(job(a, b), tick))
        return out

    if len(parts) == 1 or (executor is None and (workers <= 1 or not _main_reimportable())):
        return serial()
    own = executor is None
    if own:
        try:
            executor = process_pool(min(workers, len(parts)))
        except OSError:  # no process pool on this machine (no shared memory for its locks): one process
            return serial()
    _in_pool(executor, own, parts, job, merge, progress, workers)
    return out


def _in_pool(executor, own: bool, parts, job, merge, progress, workers: int) -> None:
    """Run the chunks ``parts`` on ``executor``, a few in flight at a time, and ``merge`` each
    result in frame order (see :func:`frame_pass`); ``own``: the pool is this bake's, shut down here."""
    pending: deque = deque()
    try:
        ahead = 2 * max(1, workers) + 1  # chunks in flight: bounds the memory results take
        todo = iter(parts)
        for a, b in todo:
            pending.append((b - a, executor.submit(run_chunk, job(a, b))))
            if len(pending) >= ahead:
                break
        while pending:
            size, fut = pending.popleft()
            merge(fut.result())
            if progress is not None:
                progress(size)
            nxt = next(todo, None)
            if nxt is not None:
                pending.append((nxt[1] - nxt[0], executor.submit(run_chunk, job(*nxt))))
    except BrokenProcessPool as exc:
        raise BakeError(
            "a bake worker process stopped before finishing its chunk (out of memory, killed, or a script "
            "that calls bake() outside an 'if __name__ == \"__main__\":' block, which the worker processes "
            "import again); bake with workers=1 (--workers 1) to stay in one process") from exc
    except BaseException:
        for _, fut in pending:
            fut.cancel()
        if own:  # failed or interrupted (Ctrl-C, SIGTERM): the chunks in flight are not waited for
            stop_pool(executor)
        raise
    finally:
        if own:
            executor.shutdown(wait=True, cancel_futures=True)


def _main_reimportable() -> bool:
    """Whether a spawned worker can import this process's main module again, as spawning does:
    not where it was read from standard input (``python - < script``), which a worker cannot
    read again. There the chunks run in this process instead (the same bytes, one core)."""
    main = sys.modules.get("__main__")
    if main is None or getattr(main, "__spec__", None) is not None:
        return True
    path = getattr(main, "__file__", None)
    return path is None or os.path.exists(path)


_pools: "weakref.WeakSet" = weakref.WeakSet()  # the process pools this process started (stop_pools)


def process_pool(workers: int):
    """A local pool of ``workers`` fresh processes (spawned: never a fork of this process's threads)
    that leave Ctrl-C to this one and end with it, killed or not (:mod:`.worker_lifetime`; on
    Linux a worker also ends with the thread that started it: the first to submit work to it)."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    from .worker_lifetime import start_worker

    pool = ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                               initializer=start_worker, initargs=(os.getpid(),))
    _pools.add(pool)
    return pool


STOP_SECONDS = 5.0  # the longest stop_pool waits for a stopped pool's manager thread to end


def stop_pool(pool) -> None:
    """Stop ``pool`` now: its processes are terminated mid-chunk, and no chunk is waited for.

    For an interrupted bake, whose chunks in flight nobody will read: waiting for them
    (``shutdown(wait=True)``) takes up to a chunk's time, and a second Ctrl-C in that wait left
    the workers to the interpreter's exit, which then waited on them for good. Once the
    processes are gone the pool's manager thread finds the pool broken and ends; it is waited
    for here (at most :data:`STOP_SECONDS`), not left to the interpreter's exit. A Ctrl-C or
    SIGTERM that comes meanwhile is dropped: the bake is already stopping. Safe to call again,
    and on a pool already shut down.
    """
    with _signals_dropped():
        manager = getattr(pool, "_executor_manager_thread", None)  # ProcessPoolExecutor has no public handle
        for p in list((getattr(pool, "_processes", None) or {}).values()):
            try:
                p.terminate()
            except (OSError, ValueError, AttributeError):  # gone already, or closed
                pass
        pool.shutdown(wait=False, cancel_futures=True)
        if manager is not None:
            manager.join(STOP_SECONDS)


@contextmanager
def _signals_dropped():
    """SIGINT and SIGTERM ignored inside the block (in the main thread; elsewhere nothing changes)."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    names = [getattr(signal, n) for n in ("SIGINT", "SIGTERM") if hasattr(signal, n)]
    before = {sig: signal.signal(sig, signal.SIG_IGN) for sig in names}
    try:
        yield
    finally:
        for sig, handler in before.items():
            signal.signal(sig, handler if handler is not None else signal.SIG_DFL)


def stop_pools() -> None:
    """:func:`stop_pool` on every process pool :func:`process_pool` started here that is still open."""
    for pool in list(_pools):
        stop_pool(pool)
