"""``peopletex bake``: the command line over :func:`peopletex.bake.pipeline.bake`.

Several clips bake one after another into a folder (:func:`plan` names each
asset and refuses collisions) on one shared process pool, or on a Dask
cluster given by its scheduler's address (:func:`cluster`); a clip that
fails is reported and the others still bake. :func:`summary` is the text
printed after each bake.
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from ..bake.options import parse_names
from ..bake.pipeline import BakeWarning, bake
from ..errors import BakeError, PeopletexError

CONNECT_SECONDS = 10  # how long --scheduler waits for the scheduler to answer and have a worker


def bake_options(args: argparse.Namespace) -> dict:
    """The keyword options of :func:`~peopletex.bake.pipeline.bake` that parsed ``peopletex bake`` options give.

    An option left out has its :class:`~peopletex.bake.options.BakeOptions`
    default (the parser reads its defaults from there).
    """
    return dict(
        motif_length=args.motif_length, motifs=args.motifs, range=args.range, method=args.method,
        signal=args.signal, names=parse_names(args.name), seed=args.seed, segment=args.segment,
        background=args.background, color=args.color, person=args.person, closer_legs=args.closer_legs,
        pose=args.pose, matte=args.matte,
        start=args.start, end=args.end, roi=args.roi, fps=args.fps, encoding=args.encoding, report=args.report,
        progress=not args.quiet and sys.stderr.isatty(), workers=args.workers, join_overlap=args.join_overlap,
        join_floor=args.join_floor, join_flow=args.join_flow,
    )


def run(args: argparse.Namespace) -> int:
    try:
        return _run(args)
    except BaseException:  # interrupted (Ctrl-C, SIGTERM) or failed: no worker is left running or waited on
        from ..bake.frame_pass import stop_pools

        stop_pools()
        raise


def _run(args: argparse.Namespace) -> int:
    options = bake_options(args)
    jobs = plan(args.footage, args.output, args.report)
    if len(jobs) == 1:
        with cluster(args.scheduler) as executor:
            _bake_one(jobs[0], options, executor, args.quiet)
        return 0
    failed = []
    with cluster(args.scheduler) as executor, _shared_pool(executor, args.workers) as shared:
        for k, job in enumerate(_overall(jobs, options["progress"])):
            if not args.quiet:
                print(f"[{k + 1}/{len(jobs)}] {job.footage} -> {job.output}")
            try:
                _bake_one(job, options, shared, args.quiet)
            except PeopletexError as exc:  # this clip fails; the others still bake
                failed.append(job.footage)
                print(f"peopletex bake: error: {job.footage}: {exc}", file=sys.stderr)
    if failed:
        print(f"peopletex bake: {len(failed)} of {len(jobs)} clips failed: {', '.join(failed)}", file=sys.stderr)
        return 2
    return 0


@dataclass(frozen=True)
class Job:
    footage: str
    output: Path
    report: str | None


def clip_name(footage: str) -> str:
    """The asset name for a clip: a video's file name without its suffix, a folder's or a glob's folder name."""
    path = Path(footage)
    if any(c in footage for c in "*?["):
        path = path.parent
    return path.stem if path.suffix and not path.is_dir() else path.name


def plan(footage: list[str], output: str, report: str | None) -> list[Job]:
    """Where each clip's asset (and report) goes; refuses outputs that would collide."""
    out = Path(output)
    as_folder = output.endswith(("/", os.sep))  # -o NAME/ names a folder, made if need be
    if as_folder and out.exists() and not out.is_dir():
        raise BakeError(f"-o {output}: {out} is a file, not a folder; give a folder, or a file name without the "
                        "trailing slash")
    if len(footage) == 1 and not out.is_dir() and not as_folder:
        return [Job(footage[0], out, report)]
    if out.exists() and not out.is_dir():
        raise BakeError(f"-o {output} is a file; with several clips give a folder to write NAME.ptex into")
    jobs, seen = [], {}
    for f in footage:
        name = clip_name(f)
        if not name:
            raise BakeError(f"cannot name an asset after {f!r}; bake it on its own with -o FILE.ptex")
        if name in seen:
            raise BakeError(f"{seen[name]} and {f} would both write {out / (name + '.ptex')}; "
                            "rename one or bake them into different folders")
        seen[name] = f
        jobs.append(Job(f, out / f"{name}.ptex", str(Path(report) / name) if report else None))
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BakeError(f"cannot make the output folder {out}: {exc.strerror}") from None
    return jobs


def _bake_one(job: Job, options: dict, executor, quiet: bool) -> None:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", BakeWarning)
        result = bake(job.footage, job.output, executor=executor, **dict(options, report=job.report))
    for w in caught:
        print(f"peopletex bake: warning: {w.message}", file=sys.stderr)
    if not quiet:
        print(summary(result))


def _overall(jobs: list[Job], enabled: bool):
    if not enabled:
        return jobs
    from tqdm import tqdm

    return tqdm(jobs, desc="clips", unit="clip", position=0)


@contextmanager
def _shared_pool(executor, workers: int | None):
    """One process pool for every clip (workers start once), unless a cluster or one worker is asked for."""
    if executor is not None or workers == 1:
        yield executor
        return
    from ..bake.frame_pass import local_workers, process_pool, stop_pool

    try:
        pool = process_pool(local_workers(workers))
    except OSError:  # no process pool here: each bake runs in this process
        yield None
        return
    try:
        yield pool
    except BaseException:  # interrupted: the chunks in flight are not waited for
        stop_pool(pool)
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


@contextmanager
def cluster(address: str | None):
    """The executor of the Dask cluster at ``address`` (None: no cluster, the bake's own pool)."""
    if address is None:
        yield None
        return
    url = scheduler_url(address)
    try:
        from distributed import Client
    except ImportError:
        raise BakeError("--scheduler needs Dask's distributed package: pip install 'peopletex[cluster]'") from None
    import time

    deadline = time.monotonic() + CONNECT_SECONDS
    _check_scheduler(address, url, deadline)
    try:
        client = Client(url, timeout=max(1.0, deadline - time.monotonic()))
    except Exception as exc:  # answered the check a moment ago, then stopped answering
        raise BakeError(f"--scheduler {address}: the scheduler stopped answering ({_reason(exc)}); "
                        "check that it is still running") from None
    try:
        yield client.get_executor()
    finally:
        client.close()


SCHEDULER_PORT = 8786  # Dask's own default, taken where an address gives no port


def scheduler_url(address: str) -> str:
    """``address`` as the ``tcp://HOST:PORT`` the scheduler is reached at; BakeError for any other form.

    Only TCP is taken: ``tls://`` needs certificates that ``peopletex bake`` has no options for, and
    ``ucx://`` or ``inproc://`` cannot reach a scheduler from this command.
    """
    text = address.strip()
    scheme, sep, rest = text.partition("://")
    if not sep:
        scheme, rest = "tcp", text
    if scheme.lower() != "tcp":
        raise BakeError(f"--scheduler {address}: {scheme}:// is not supported; peopletex reaches a Dask "
                        "scheduler over TCP only: give tcp://HOST:PORT or HOST:PORT")
    host, port = rest, ""
    if rest.startswith("["):  # [IPv6]:PORT
        end = rest.find("]")
        host, port = (rest[:end + 1], rest[end + 1:]) if end > 0 else ("", "")
        if port and not port.startswith(":"):
            host = ""
        port = port[1:]
    elif rest.count(":") == 1:
        host, port = rest.split(":")
    elif ":" in rest:
        host = ""  # an IPv6 address needs its brackets before a port
    if not port:
        port = str(SCHEDULER_PORT)
    if (not host or any(c in host for c in "/?#@ ") or not port.isdigit() or not 0 < int(port) < 65536):
        raise BakeError(f"--scheduler {address}: not a scheduler address; give tcp://HOST:PORT or HOST:PORT "
                        "(the address 'dask scheduler' prints)")
    return f"tcp://{host}:{int(port)}"


def _reason(exc: BaseException) -> str:
    """One short line for an exception a connection attempt raised."""
    if isinstance(exc, MemoryError):  # a length read from bytes that are not Dask's protocol
        return "its answer is not Dask's protocol"
    text = " ".join(str(exc).split())
    return (text[:120] + "...") if len(text) > 120 else (text or type(exc).__name__)


async def _ask_scheduler(url: str, deadline: float, stage: list) -> str:
    """Connect, ask the scheduler who it is, then wait for a worker; ``stage[0]`` says how far it got."""
    import asyncio
    import time

    from distributed.comm import connect

    # distributed bounds the TCP connect by its timeout but waits for the handshake's answer for good,
    # so the caller bounds the whole attempt; this timeout ends a refused connection's retries first
    comm = await connect(url, timeout=max(0.1, deadline - time.monotonic() - 0.5))
    stage[0] = "asking"
    try:
        while True:
            await comm.write({"op": "identity", "n_workers": 0, "reply": True})
            info = await comm.read()
            if not isinstance(info, dict) or info.get("type") != "Scheduler":
                return "not a scheduler"
            if info.get("n_workers", 0) > 0:
                return "ok"
            stage[0] = "waiting for a worker"
            await asyncio.sleep(0.1)
    finally:
        comm.abort()


def _check_scheduler(address: str, url: str, deadline: float) -> None:
    """BakeError unless a Dask scheduler with at least one worker answers at ``url`` before ``deadline``.

    The attempt runs on an event loop of its own in a thread, and is abandoned at the deadline
    whatever it is waiting for (a port that accepts and never answers, a scheduler without workers).
    """
    import asyncio
    import threading
    import time

    from distributed.comm.core import CommClosedError

    stage = ["connecting"]
    outcome: dict = {}

    def attempt():
        try:
            outcome["result"] = asyncio.run(asyncio.wait_for(
                _ask_scheduler(url, deadline, stage), max(0.1, deadline - time.monotonic())))
        except BaseException as exc:  # every failure becomes one line below
            outcome["error"] = exc

    thread = threading.Thread(target=attempt, name="peopletex-scheduler-check", daemon=True)
    thread.start()
    thread.join(max(0.0, deadline - time.monotonic()) + 2.0)  # the margin lets a cancelled attempt close
    error = outcome.get("error")
    if outcome.get("result") == "ok":
        return
    if stage[0] == "waiting for a worker":
        raise BakeError(f"the scheduler at {address} has no workers; start one with 'dask worker {url}'")
    start = "start one with 'dask scheduler' and give the address it prints"
    if outcome.get("result") == "not a scheduler" or (error is not None and stage[0] == "asking"):
        why = f" ({_reason(error)})" if error is not None else ""
        raise BakeError(f"--scheduler {address}: what answers there is not a Dask scheduler{why}; {start}")
    if error is None or isinstance(error, TimeoutError):  # the attempt was abandoned at the deadline
        raise BakeError(f"--scheduler {address}: nothing answered as a Dask scheduler within {CONNECT_SECONDS} s "
                        f"(the port accepts connections but does not answer); {start}")
    if isinstance(error, CommClosedError) or not isinstance(error, OSError):
        raise BakeError(f"--scheduler {address}: what answers there is not a Dask scheduler "
                        f"({_reason(error)}); {start}")
    chain, link = [], error
    while link is not None and len(chain) < 8:  # the retries' last error is the cause of distributed's own
        chain.append(link)
        link = link.__cause__ or link.__context__
    why = ("connection refused: nothing listens on that port"
           if any(isinstance(e, ConnectionRefusedError) or "Connection refused" in str(e) for e in chain)
           else "no connection could be made")
    raise BakeError(f"--scheduler {address}: cannot reach a Dask scheduler there within {CONNECT_SECONDS} s "
                    f"({why}); {start}")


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
        check = (f", found {s['exact_found']} of the exact search's {s['exact_total']} motifs"
                 if "exact_found" in s else "")
        lines.append(f"stochastic search: {s['iterations']} iterations in {s['rounds']} rounds{check}")
    lines.append("actions (source frames, inclusive):")
    for name, mo in zip(result.actions, result.motifs):
        first = result.source_start  # as `peopletex inspect` prints them: source frames, inclusive
        occ = ", ".join(f"{first + s}-{first + e - 1}" for s, e in mo.occurrences)
        lines.append(f"  {name}: {mo.count} occurrences, {mo.length} frames ({occ})")
    kinds = {}
    for f in result.transitions:
        kinds[f.kind] = kinds.get(f.kind, 0) + 1
    gate = result.join_overlap
    lines.append("transitions: " + (", ".join(f"{v} {k}" for k, v in sorted(kinds.items())) or "none")
                 + (f" (none between people overlapping under {gate:.2f} at the feet)" if gate > 0 else
                    " (no join gate)"))
    if result.below_floor:
        s0, low = result.source_start, result.below_floor
        joins = ", ".join(f"{f.src + s0}->{f.dst + s0} {f.kind.value}" for f in low[:6])
        lines.append(f"  {len(low)} more dropped, their frames overlapping under {result.join_floor:.2f} at "
                     f"full resolution: {joins}" + (", ..." if len(low) > 6 else ""))
    lines.append(f"morph flows: {result.morph_flows} pairs of frames" if result.morph_flows else
                 "morph flows: none (every morph is drawn along its lines)")
    if result.unreachable:
        lines.append("unreachable actions (no join alike enough leads into them and out again): "
                     + ", ".join(result.unreachable))
    playable = sum(e - s for s, e in result.segments)
    lines.append(f"playable: {playable} of {result.frames} frames")
    t = result.timings
    lines.append("time: " + ", ".join(f"{k} {v:.2f}s" for k, v in t.items()))
    return "\n".join(lines)
