"""Bake benchmark: a 9,000-frame 720x480 clip (the paper's database size).

Prints
- the total bake time and the time of each stage (goal: at most 60 s on 2 cores);
- the motif search alone on n = 9,000, length 80 (goal for exact: at most 0.5 s),
  against stumpy's matrix profile on the same series (first call with its
  compile, and warm), as ratios;
- the transition stage against an exhaustive all-pairs frame comparison at the
  same silhouette resolution (what video textures does): ratios of
  comparisons and of time;
- ``--segment person`` (the learned matte) on 640x360 footage, generated and
  real, standing and walking (goal: at least 30 frames/s on 2 cores), and the
  same bake without the closer look at the legs (``closer_legs=False``: the
  rates, and the ratio of the two bakes' CPU time), beside its floor: the
  model's own forward passes (two per frame) on both cores, and decoding
  alone (``--only person-640``); and the default bake of the real 1280x720
  clips (``--only person-hd``; ``--only person``: both).

- where the per-frame pass runs (``--only workers``): the chroma bake on 1
  process, on every core (the default) and on a 2-worker Dask LocalCluster,
  against the floors (decoding alone; decoding plus ``cv2.inRange`` and
  ``cv2.boundingRect`` per frame) measured in the same run, and whether the
  assets are byte-identical; ``--only workers-person`` the same for the
  learned matte on 900 frames of generated 640x360 footage.

- how the pass grows with cores (``--only scaling``): each bake a fresh process held to 1, 2,
  4, ... cores (as many workers) and to all of them in one process, alternated twice, for the
  chroma clip and the learned matte's 640x360 clip, against the key floor.

Usage: python bench/bake.py [--frames 9000] [--size 720x480] [--cache DIR] [--only person|person-640|person-hd|workers|workers-person|scaling]
stumpy is installed for this benchmark only (pip install stumpy); without it
that line is skipped.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np


def best_of(fn, repeat=3):
    times = []
    out = None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return min(times), out


def make_clip(cache: Path, frames: int, size: tuple[int, int]) -> Path:
    from peopletex.sample_footage import generate, write_video

    path = cache / f"sample_{frames}_{size[0]}x{size[1]}.mp4"
    if not path.exists():
        t = time.perf_counter()
        fp = generate(n_frames=frames, size=size, seed=0, background="green")
        tmp = path.with_suffix(".part.mp4")
        write_video(fp, str(tmp))
        os.replace(tmp, path)
        print(f"generated {path.name} in {time.perf_counter() - t:.1f} s")
    return path


def person_clip(cache: Path, frames: int = 900) -> Path:
    """Generated 640x360 footage on a textured plate, for ``--segment person``."""
    from peopletex.sample_footage import generate, write_video

    gen = cache / f"person_{frames}_640x360.mp4"
    if not gen.exists():
        write_video(generate(n_frames=frames, size=(640, 360), seed=7, background="textured"), str(gen))
    return gen


def person_speed(cache: Path, frames: int = 900) -> None:
    """``--segment person`` at 640x360: the bake's frame rate against the model's floor."""
    import threading

    import cv2

    from peopletex.bake.footage import open_footage
    from peopletex.bake.person_matte import Model
    from peopletex.bake.pipeline import BakeWarning, bake

    clips = [("generated, textured plate", person_clip(cache, frames))]
    for name, fps in (("lateral_raise.mp4", 29.97), ("walk_wall.mp4", 30.0)):  # standing, walking
        real = Path(__file__).resolve().parents[2] / "shared" / "footage" / name
        if not real.exists():
            continue
        small = cache / f"{Path(name).stem}_640x360.mp4"
        if not small.exists():
            cap = cv2.VideoCapture(str(real))
            out = cv2.VideoWriter(str(small), cv2.VideoWriter_fourcc(*"mp4v"), fps, (640, 360))
            while True:
                ok, f = cap.read()
                if not ok:
                    break
                out.write(cv2.resize(f, (640, 360), interpolation=cv2.INTER_AREA))
            out.release()
        clips.append((f"{name} scaled to 640x360", small))
    print(f"\n== --segment person at 640x360 ({os.cpu_count()} cores)")
    for label, clip in clips:
        n = len(open_footage(str(clip)))
        t = time.perf_counter()
        for _ in open_footage(str(clip)):
            pass
        decode = time.perf_counter() - t
        wall, cpu, seg = {}, {}, {}
        for closer in (True, False):  # the default, and without the closer look at the legs
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", BakeWarning)
                t, c = time.perf_counter(), time.process_time()
                r = bake(clip, cache / "person.ptex", segment="person", motifs=3, closer_legs=closer)
                wall[closer], cpu[closer] = time.perf_counter() - t, time.process_time() - c
            seg[closer] = r.timings["segment"]
        print(f"  {label}: {n} frames")
        print(f"    segment stage {n / seg[True]:6.1f} frames/s, whole bake {n / wall[True]:6.1f} frames/s "
              "(goal >= 30)")
        print(f"    without the closer look at the legs: segment stage {n / seg[False]:6.1f} frames/s, whole "
              f"bake {n / wall[False]:6.1f} frames/s; the whole bake's CPU time (all threads) with it "
              f"{cpu[True] / cpu[False]:.2f} times that without")
        print(f"    decoding alone {n / decode:6.0f} frames/s")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", BakeWarning)
            t = time.perf_counter()
            bake(clip, cache / "person.ptex", segment="person", motifs=3, pose=True)
            wall_pose = time.perf_counter() - t
        print(f"    with --pose (the skeleton too): whole bake {n / wall_pose:6.1f} frames/s")
    # The floor: two forward passes per frame, one stage on each core.
    img = np.zeros((256, 256, 3), np.uint8)
    nets = [Model(), Model()]
    reps = 200

    def run(m):
        for _ in range(reps):
            m(img)

    t = time.perf_counter()
    threads = [threading.Thread(target=run, args=(m,)) for m in nets]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    both = time.perf_counter() - t
    t = time.perf_counter()
    run(nets[0])
    one = time.perf_counter() - t
    print(f"  model floor: one forward pass {one / reps * 1e3:.1f} ms on one core; two passes per frame "
          f"on two cores: {reps / both:.0f} frames/s")
    from peopletex.bake.pose import PoseModel

    cap = cv2.VideoCapture(str(clips[-1][1]))
    cap.set(cv2.CAP_PROP_POS_FRAMES, 100)
    ok, frame = cap.read()
    cap.release()
    pm = PoseModel()
    box = (frame.shape[1] // 3, frame.shape[0] // 10, frame.shape[1] // 3, frame.shape[0] * 8 // 10)
    pm(frame, box)
    t = time.perf_counter()
    for _ in range(40):
        pm(frame, box)
    print(f"  pose pass (BlazePose full on a crop, landmarks out): {(time.perf_counter() - t) / 40 * 1e3:.1f} ms "
          "a frame on one core (goal <= 60)")


def person_speed_hd(cache: Path) -> None:
    """The default bake of the real 1280x720 clips (the learned matte): the segment stage's frame rate."""
    from peopletex.bake.footage import open_footage
    from peopletex.bake.pipeline import BakeWarning, bake

    footage = Path(__file__).resolve().parents[2] / "shared" / "footage"
    print(f"\n== the default bake of real 1280x720 clips ({os.cpu_count()} cores)")
    for name in ("lateral_raise.mp4", "walk_wall.mp4"):
        clip = footage / name
        if not clip.exists():
            print(f"  {name}: not found, skipped")
            continue
        n = len(open_footage(str(clip)))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", BakeWarning)
            r = bake(clip, cache / "person_hd.ptex")
        print(f"  {name}: {n} frames, segment stage {n / r.timings['segment']:6.1f} frames/s "
              f"({r.segmentation})")


def floors(clip: Path) -> tuple[float, float]:
    """Decoding the clip with OpenCV; and decoding plus a plain chroma key and box per frame.

    OpenCV's default decoding threads: FFmpeg's second thread decodes ahead while the key runs,
    which makes this the smaller floor (with one decoding thread the key waits for every frame;
    the bake decodes with one, on a thread of its own).
    """
    import cv2

    t = time.perf_counter()
    cap = cv2.VideoCapture(str(clip))
    while cap.grab():
        cap.retrieve()
    cap.release()
    decode = time.perf_counter() - t
    t = time.perf_counter()
    cap = cv2.VideoCapture(str(clip))
    while True:
        ok, f = cap.read()
        if not ok:
            break
        key = cv2.inRange(f, (0, 100, 0), (120, 255, 120))
        cv2.boundingRect(cv2.bitwise_not(key))
    cap.release()
    return decode, time.perf_counter() - t


def workers_speed(cache: Path, clip: Path, segment: str = "chroma") -> None:
    """The bake on 1 process, on every core and on a 2-worker Dask LocalCluster, beside the floors.

    This machine's speed drifts by a factor of up to two over minutes, so the floors are measured
    before every bake and after the last, and each bake is set against the mean of the floors
    just before and just after it."""
    import hashlib

    from peopletex.bake.frame_pass import default_workers
    from peopletex.bake.pipeline import BakeWarning, bake

    cores = default_workers()
    print(f"\n== where the per-frame pass runs: {clip.name}, --segment {segment}, {cores} cores")

    def floor_now() -> float:
        decode, keyed = floors(clip)
        print(f"  floor: decode alone {decode:6.2f} s; decode + cv2.inRange key + boundingRect {keyed:6.2f} s")
        return keyed

    runs = [("1 worker", dict(workers=1)), (f"{cores} workers (the default)", {})]
    try:
        import distributed
    except ImportError:
        distributed = None
        print("  distributed not installed (pip install 'peopletex[cluster]'): no LocalCluster line")
    digests = {}
    before = floor_now()
    for label, kw in runs + ([("2-worker Dask LocalCluster", None)] if distributed else []):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", BakeWarning)
            out = cache / "workers.ptex"
            t = time.perf_counter()
            if kw is None:
                import dask

                # Dask's nanny gives its workers MALLOC_TRIM_THRESHOLD_=65536, which makes glibc hand
                # back every large array freed; the per-frame pass frees several a frame and runs a
                # third slower so (docs/baking.md, "Where the work runs"). Unset, as the docs advise.
                dask.config.set({"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None})
                with distributed.LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None,
                                              silence_logs=40) as cl, distributed.Client(cl) as client:
                    # the cluster's start and its workers' first imports are not the bake's
                    client.run(lambda: __import__("peopletex.bake.frame_pass"))
                    t = time.perf_counter()
                    r = bake(clip, out, motifs=5, segment=segment, executor=client.get_executor())
            else:
                r = bake(clip, out, motifs=5, segment=segment, **kw)
            wall = time.perf_counter() - t
        digests[label] = hashlib.sha256(out.read_bytes()).hexdigest()
        stages = ", ".join(f"{k} {v:.2f}" for k, v in r.timings.items() if k != "total")
        after = floor_now()
        keyed = (before + after) / 2
        print(f"  {label:28s} {wall:7.2f} s  ({wall / keyed:4.1f}x the key floor around it; {stages})")
        before = after
    same = len(set(digests.values())) == 1
    print(f"  assets byte-identical across all of them: {'yes' if same else 'NO'}")


def _pinned_bake(clip: Path, out: Path, segment: str, workers: int) -> None:
    """One bake in this process (started by :func:`scaling` on a set of cores): its timings as JSON."""
    import json

    from peopletex.bake.pipeline import BakeWarning, bake

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BakeWarning)
        t = time.perf_counter()
        r = bake(clip, out, motifs=5, segment=segment, workers=workers)
        print(json.dumps(dict(wall=time.perf_counter() - t, **r.timings)))


def scaling(cache: Path, clip: Path, segment: str, repeat: int = 2) -> None:
    """The bake on 1, 2, 4, ... cores (as many workers as cores) and on all cores in one process,
    each run a fresh process held to its cores (``sched_setaffinity``), alternated ``repeat``
    times: how the pass's speed grows with the cores its workers are given, which one process's
    threads cannot show. A chroma bake's best runs are set against the key floor (all cores)
    measured before the runs and after (the goal's measure; for another mode it says nothing)."""
    import hashlib
    import json
    import subprocess

    try:
        cores = sorted(os.sched_getaffinity(0))
    except AttributeError:
        print("\n== scaling with cores: needs Linux's sched_setaffinity; skipped")
        return
    if len(cores) < 2:
        print("\n== scaling with cores: this machine has one core; skipped")
        return
    print(f"\n== scaling with cores: {clip.name}, --segment {segment}, each run a fresh process on its cores")
    counts = [n for n in (1, 2, 4, 8, 16, 32, 64) if n < len(cores)] + [len(cores)]
    runs = [(f"{n} core{'s' if n > 1 else ''}, {n} worker{'s' if n > 1 else ''}", cores[:n], n) for n in counts]
    runs.append((f"{len(cores)} cores, 1 process", cores, 1))
    got: dict[str, list[dict]] = {label: [] for label, _, _ in runs}
    digests = set()
    keyed = segment == "chroma"  # the key floor is the goal's measure for a chroma bake only
    before = floors(clip)[1] if keyed else None
    for _ in range(repeat):
        for label, use, workers in runs:
            out = cache / "scaling.ptex"
            p = subprocess.run([sys.executable, __file__, "--pinned-bake", str(clip), str(out), segment, str(workers)],
                               capture_output=True, text=True, preexec_fn=lambda use=use: os.sched_setaffinity(0, use))
            if p.returncode:
                raise SystemExit(f"{label}: the bake failed\n{p.stderr[-2000:]}")
            r = json.loads(p.stdout.strip().splitlines()[-1])
            got[label].append(r)
            digests.add(hashlib.sha256(out.read_bytes()).hexdigest())
            print(f"  {label:22s} bake {r['wall']:7.2f} s, per-frame pass {r['segment']:7.2f} s", flush=True)
    floor = None
    if keyed:
        floor = (before + floors(clip)[1]) / 2
        print(f"  key floor (decode + cv2.inRange + boundingRect, all cores), mean of before and after: {floor:.2f} s")
    one = min(r["segment"] for r in got[runs[0][0]])
    for label, _, _ in runs:
        best = min(got[label], key=lambda r: r["segment"])
        ratio = f" ({best['wall'] / floor:.1f}x the key floor)" if floor is not None else ""
        print(f"  best of {repeat}: {label:22s} per-frame pass {best['segment']:7.2f} s ({one / best['segment']:.2f}x "
              f"the speed of 1 core), bake {best['wall']:7.2f} s{ratio}")
    print(f"  assets byte-identical across all runs: {'yes' if len(digests) == 1 else 'NO'}")


def main() -> int:
    if len(sys.argv) == 6 and sys.argv[1] == "--pinned-bake":
        _pinned_bake(Path(sys.argv[2]), Path(sys.argv[3]), sys.argv[4], int(sys.argv[5]))
        return 0
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=9000)
    ap.add_argument("--size", default="720x480")
    ap.add_argument("--cache", default=os.path.join(tempfile.gettempdir(), "peopletex-bench"))
    ap.add_argument("--only", choices=("person", "person-640", "person-hd", "workers", "workers-person", "scaling"),
                    help="run only this part (person: person-640 and person-hd)")
    args = ap.parse_args()
    size = tuple(int(v) for v in args.size.split("x"))
    cache = Path(args.cache)
    cache.mkdir(parents=True, exist_ok=True)
    if args.only in ("person", "person-640"):
        person_speed(cache)
        if args.only == "person":
            person_speed_hd(cache)
        return 0
    if args.only == "person-hd":
        person_speed_hd(cache)
        return 0
    if args.only == "workers-person":
        workers_speed(cache, person_clip(cache), segment="person")
        return 0
    clip = make_clip(cache, args.frames, size)
    if args.only == "scaling":
        from peopletex.bake.frame_pass import CHUNK_FRAMES, default_workers

        scaling(cache, clip, "chroma")
        # a chunk for every core at least, so that each core count has its workers' work
        scaling(cache, person_clip(cache, max(900, CHUNK_FRAMES * default_workers())), "person")
        return 0
    if args.only == "workers":
        workers_speed(cache, clip)
        return 0

    from peopletex.bake.motif_exact import find_motifs_exact, match_counts
    from peopletex.bake.motifs import Windows, default_range
    from peopletex.bake.pipeline import BakeWarning, bake
    from peopletex.bake.silhouette import comparison_matrix

    print(f"\n== bake of {clip.name}: {args.frames} frames at {size[0]}x{size[1]}, {os.cpu_count()} cores")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BakeWarning)
        t = time.perf_counter()
        r = bake(clip, cache / "bench.ptex", motifs=5)
        wall = time.perf_counter() - t
    for stage, secs in r.timings.items():
        print(f"  {stage:12s} {secs:7.2f} s")
    print(f"  wall         {wall:7.2f} s   (goal <= 60 s)   {args.frames / wall:.0f} frames/s")
    print(f"  actions: {len(r.motifs)}, transitions: {len(r.transitions)}, "
          f"asset {os.path.getsize(r.path) / 1e6:.1f} MB")

    print("\n== motif search alone: n = %d, length 80, aspect-ratio signal" % len(r.series))
    series, valid = r.series, r.valid
    win = Windows(series, valid, 80)
    R = default_range(win)
    t_exact, motifs = best_of(lambda: find_motifs_exact(win, R, 5))
    t_counts, _ = best_of(lambda: match_counts(win, R))
    print(f"  exact top-5 motifs       {t_exact * 1e3:8.1f} ms   (goal <= 500 ms; "
          f"all-pairs counts and matrix profile {t_counts * 1e3:.1f} ms of it)")
    try:
        import stumpy
    except ImportError:
        print("  stumpy not installed: pip install stumpy to compare")
    else:
        x = np.ascontiguousarray(series[:, 0], dtype=np.float64)
        t = time.perf_counter()
        stumpy.stump(x, 80, normalize=False)
        first = time.perf_counter() - t
        warm, _ = best_of(lambda: stumpy.stump(x, 80, normalize=False))
        print(f"  stumpy.stump (non-normalized matrix profile only): first call {first:.2f} s, "
              f"warm {warm * 1e3:.1f} ms")
        print(f"  ratio stumpy / exact motifs: first {first / t_exact:.1f}x, warm {warm / t_exact:.2f}x")

    print("\n== transitions against exhaustive all-pairs comparison (video textures)")
    sil = r.silhouettes
    n = len(sil)
    exhaustive = n * n

    def all_pairs():
        best = np.empty(n, np.float32)
        for lo in range(0, n, 1024):
            block = comparison_matrix(sil[lo : lo + 1024], sil)
            best[lo : lo + 1024] = block.min(axis=1)
        return best

    t_all, _ = best_of(all_pairs, repeat=1)
    t_ours = r.timings["transitions"]
    print(f"  motif-guided: {r.comparisons:,} comparisons in {t_ours:.2f} s (forks, exits and morph lines)")
    print(f"  all pairs:    {exhaustive:,} comparisons in {t_all:.2f} s (the comparison matrix alone)")
    print(f"  ratio: {exhaustive / max(1, r.comparisons):.0f}x fewer comparisons, "
          f"{t_all / max(t_ours, 1e-9):.1f}x less time")
    person_speed(cache)
    return 0


if __name__ == "__main__":
    sys.exit(main())
