"""Benchmark of the asset file: frame size and decode speed per encoding, streaming memory.

Prints, for each frame encoding (peopletex.asset_format.ENCODINGS):

* bytes per frame and quality (PSNR of the colour where the person is opaque),
* frames encoded per second (the bake side),
* frames decoded per second through ``Asset.frame`` with the cache off, one
  core, in sequential and in random order,

for three kinds of crop cut from 720x480 footage:

``photo``   a standing person of about 180x400 with photographic texture
            (gradients, fabric stripes, sensor noise) and a soft alpha edge:
            the typical crop the default encoding is chosen for;
``sample``  the figure of peopletex.sample_footage at 720x480 (drawn, with
            camera noise), cut out with its true matte, when that module is present;
``real``    real camera texture from ../shared/footage (a window of
            walk_wall.mp4 scaled to 720x480) under a person-shaped soft matte,
            when that folder is present.

Then it writes a 9,000-frame asset (the paper's database size) in a child
process and streams through it in another, printing each child's peak resident
memory (VmHWM), so neither the parent nor the writer counts against the reader.

Goal: >= 400 frames/s sequential on one core for the ``photo`` crop, and peak
memory < 200 MB while streaming. Run: ``python bench/asset_io.py`` (about a
minute or two; ``--quick`` for a smaller run).

``--header-load`` times ``load`` alone (the header read and validated, no frame decoded) on a
9,000-frame asset whose header is laid out as a bake's: eight features, ten motifs, 22,386
transitions (the 9,000-frame chroma clip's count, baked without the skeleton) of 0 to 4
box-edge lines each, with their line ids. With ``--against DIR`` (a folder holding another
copy of the package, e.g. ``git archive REV`` unpacked), the two copies load the same file in
one process, in turns (the order swapped each round), and the least CPU time of ``--repeat``
loads of each is printed with the ratio.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

from peopletex.asset_format import DEFAULT_ENCODING, ENCODINGS, AssetWriter, load

FOOTAGE = (720, 480)
CROP = (180, 400)  # w, h of a standing person in 720x480 footage
SHARED = Path(__file__).resolve().parent.parent.parent / "shared" / "footage"


# ---------------------------------------------------------------------------- crops


def person_alpha(w: int, h: int, rng: np.random.Generator) -> np.ndarray:
    """A standing-person silhouette (head, torso, arms, legs), soft-edged, as float 0..1."""
    m = np.zeros((h, w), np.float32)
    cx = w / 2 + rng.normal(0, w * 0.02)
    s = h / 400
    cv2.ellipse(m, (int(cx), int(45 * s)), (int(26 * s), int(33 * s)), 0, 0, 360, 1.0, -1, cv2.LINE_AA)
    cv2.ellipse(m, (int(cx), int(165 * s)), (int(52 * s), int(95 * s)), 0, 0, 360, 1.0, -1, cv2.LINE_AA)
    for side in (-1, 1):
        swing = rng.normal(0, 6) * s
        arm = np.array([[cx + side * 48 * s, 95 * s], [cx + side * (62 * s) + swing, 250 * s]])
        cv2.line(m, tuple(arm[0].astype(int)), tuple(arm[1].astype(int)), 1.0, int(22 * s), cv2.LINE_AA)
        leg = np.array([[cx + side * 22 * s, 240 * s], [cx + side * 30 * s + swing / 2, 392 * s]])
        cv2.line(m, tuple(leg[0].astype(int)), tuple(leg[1].astype(int)), 1.0, int(34 * s), cv2.LINE_AA)
    return np.clip(cv2.GaussianBlur(m, (0, 0), 1.6 * s), 0, 1)


def photo_crop(rng: np.random.Generator, w: int = CROP[0], h: int = CROP[1]) -> np.ndarray:
    """A photographic-looking person crop: shading, fabric pattern, skin, sensor noise."""
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    shirt = rng.uniform(40, 200, 3)
    trousers = rng.uniform(20, 120, 3)
    skin = np.array([120, 150, 200], np.float32) + rng.normal(0, 10, 3)
    rgb = np.where((yy < 90 * h / 400)[..., None], skin, np.where((yy < 240 * h / 400)[..., None], shirt, trousers))
    shading = 0.75 + 0.25 * np.cos((xx - w / 2) / w * 2.6)  # round body, lit from the front
    fold = 8 * np.sin(xx / 5.0 + 3 * np.sin(yy / 31.0)) + 5 * np.sin(yy / 3.0)  # fabric folds and weave
    low = cv2.GaussianBlur(rng.normal(0, 30, (h, w, 3)).astype(np.float32), (0, 0), 7)
    rgb = rgb * shading[..., None] + fold[..., None] + low + rng.normal(0, 5, (h, w, 3))
    a = person_alpha(w, h, rng)
    return np.dstack([np.clip(rgb, 0, 255), a * 255]).round().astype(np.uint8)


def photo_crops(n: int, seed: int = 0) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [photo_crop(rng, CROP[0] + int(rng.integers(-8, 9)), CROP[1] + int(rng.integers(-6, 7))) for _ in range(n)]


def sample_crops(n: int) -> list[np.ndarray] | None:
    """Person crops cut from peopletex.sample_footage at 720x480, or None if unavailable."""
    try:
        from peopletex.sample_footage import generate

        foot = generate(n_frames=max(n * 4, 120), size=FOOTAGE, background="textured", seed=3)
        out = []
        for i in range(0, len(foot), max(1, len(foot) // n))[:n]:
            bgr, mask = foot.render(i)
            x, y, w, h = cv2.boundingRect((mask > 0).astype(np.uint8))
            if w == 0:
                continue
            rgb = cv2.cvtColor(bgr[y : y + h, x : x + w], cv2.COLOR_BGR2RGB)
            out.append(np.dstack([rgb, mask[y : y + h, x : x + w]]))
        return out or None
    except Exception as exc:  # the generator is optional for this bench
        print(f"  (sample footage unavailable: {type(exc).__name__}: {exc})")
        return None


def real_crops(n: int) -> list[np.ndarray] | None:
    """Real camera texture under a person-shaped matte, from ../shared/footage/walk_wall.mp4."""
    clip = SHARED / "walk_wall.mp4"
    if not clip.is_file():
        return None
    cap = cv2.VideoCapture(str(clip))
    rng = np.random.default_rng(5)
    out = []
    i = 0
    while len(out) < n:
        ok, bgr = cap.read()
        if not ok:
            break
        i += 1
        if i % 3:
            continue
        frame = cv2.resize(bgr, FOOTAGE, interpolation=cv2.INTER_AREA)
        x = int(rng.integers(0, FOOTAGE[0] - CROP[0]))
        win = cv2.cvtColor(frame[FOOTAGE[1] - CROP[1] :, x : x + CROP[0]], cv2.COLOR_BGR2RGB)
        a = person_alpha(CROP[0], CROP[1], rng)
        out.append(np.dstack([win, (a * 255).round().astype(np.uint8)]))
    cap.release()
    return out or None


# ---------------------------------------------------------------------------- measuring


def psnr_opaque(a: np.ndarray, b: np.ndarray) -> float:
    m = b[..., 3] == 255
    d = (a[..., :3].astype(np.float64) - b[..., :3])[m]
    mse = float((d**2).mean()) if d.size else 0.0
    return float("inf") if mse == 0 else 10 * np.log10(255**2 / mse)


def write_asset(path: Path, crops: list[np.ndarray], n: int, encoding: str) -> float:
    """Write n frames cycling through crops; return frames encoded per second."""
    t = time.perf_counter()
    with AssetWriter(path, encoding) as w:
        for i in range(n):
            w.add_frame(crops[i % len(crops)])
        placement = [[0, 0, crops[i % len(crops)].shape[1], crops[i % len(crops)].shape[0]] for i in range(n)]
        w.finish({"fps": 30.0, "source_size": list(FOOTAGE), "placement": placement})
    return n / (time.perf_counter() - t)


def decode_rate(path: Path, order: np.ndarray, repeat: int = 1) -> float:
    with load(path, cache_frames=0) as a:
        a.frame(int(order[0]))  # warm up the decoder and the page cache
        best = 0.0
        for _ in range(repeat):
            t = time.perf_counter()
            for i in order:
                a.frame(int(i))
            best = max(best, len(order) / (time.perf_counter() - t))
    return best


def bench_encodings(kind: str, crops: list[np.ndarray], n: int, tmp: Path) -> list[dict]:
    rows = []
    rng = np.random.default_rng(1)
    for enc in ENCODINGS:
        path = tmp / f"{kind}-{enc}.ptex"
        enc_fps = write_asset(path, crops, n, enc)
        with load(path, cache_frames=0) as a:
            bpf = float(a.chunk_sizes.mean())
            q = min(psnr_opaque(a.frame(i), crops[i]) for i in range(min(len(crops), 10)))
        seq = decode_rate(path, np.arange(n), repeat=2)
        rnd = decode_rate(path, rng.permutation(n), repeat=2)
        rows.append({"crop": kind, "encoding": enc, "bytes_per_frame": bpf, "psnr_db": q,
                     "encode_fps": enc_fps, "sequential_fps": seq, "random_fps": rnd})
        path.unlink()
    return rows


def bench_alpha_coders(crops: list[np.ndarray]) -> list[tuple[str, float, float]]:
    """Bytes and decodes/s of the alpha plane alone, zlib (what ``jpeg`` uses) against PNG."""
    import zlib

    alphas = [np.ascontiguousarray(c[..., 3]) for c in crops]
    coders = {
        "zlib level 6": (lambda a: zlib.compress(a.tobytes(), 6), lambda b, a: zlib.decompress(b)),
        "png level 3": (lambda a: cv2.imencode(".png", a, [cv2.IMWRITE_PNG_COMPRESSION, 3])[1].tobytes(),
                        lambda b, a: cv2.imdecode(np.frombuffer(b, np.uint8), cv2.IMREAD_UNCHANGED)),
    }
    out = []
    for name, (enc, dec) in coders.items():
        blobs = [enc(a) for a in alphas]
        t = time.perf_counter()
        for _ in range(3):
            for b, a in zip(blobs, alphas):
                dec(b, a)
        rate = 3 * len(blobs) / (time.perf_counter() - t)
        out.append((name, float(np.mean([len(b) for b in blobs])), rate))
    return out


# ---------------------------------------------------------------------------- children


def _vm_hwm_mb() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def child_write(path: str, n: int, encoding: str) -> dict:
    cv2.setNumThreads(1)
    base = _vm_hwm_mb()
    crops = photo_crops(48, seed=11)
    fps = write_asset(Path(path), crops, n, encoding)
    return {"frames": n, "encode_fps": fps, "peak_mb": _vm_hwm_mb(), "baseline_mb": base,
            "file_mb": os.path.getsize(path) / 1e6}


def child_read(path: str, readahead: int) -> dict:
    cv2.setNumThreads(1)
    base = _vm_hwm_mb()
    t = time.perf_counter()
    with load(path, cache_frames=64, readahead=readahead) as a:
        t_load = time.perf_counter() - t
        n = a.frame_count
        t = time.perf_counter()
        px = 0
        for i in range(n):
            px += a.frame(i).shape[0]
        dt = time.perf_counter() - t
    return {"frames": n, "load_s": t_load, "stream_fps": n / dt, "peak_mb": _vm_hwm_mb(), "baseline_mb": base}


def baked_like_header(n: int = 9000, transitions: int = 22_386, seed: int = 0) -> tuple[list, dict]:
    """Tiny frames and a header shaped as a bake's of ``n`` frames (see ``--header-load``)."""
    rng = np.random.default_rng(seed)
    frame = np.zeros((2, 2, 4), np.uint8)
    frame[..., 3] = 255
    x, y = rng.uniform(100, 500, n).astype(np.float32), rng.uniform(20, 60, n).astype(np.float32)
    w, h = rng.uniform(80, 120, n).astype(np.float32), rng.uniform(300, 380, n).astype(np.float32)
    features = {"bbox_x": x, "bbox_y": y, "bbox_w": w, "bbox_h": h, "aspect": w / h, "area": w * h,
                "centroid_x": x + w / 2, "centroid_y": y + h / 2}
    motifs = [{"id": m, "length": 40, "occurrences": [[s, s + 40] for s in range(m * 80, n - 40, 900)]}
              for m in range(10)]
    trans = []
    for j in range(transitions):
        src, dst = (int(v) for v in rng.integers(0, n, 2))
        kind = ("fork", "exit", "mirror")[j % 3]
        ids = np.array(sorted(rng.choice(4, int(rng.integers(0, 5)), replace=False).tolist()), np.int32)
        lines = rng.uniform(0, 640, (len(ids), 8)).astype(np.float32)
        trans.append({"from": src, "to": dst, "cost": float(rng.uniform(0, 2)), "motif": j % 10 if kind == "fork" else -1,
                      "kind": kind, "lines": lines, "line_ids": ids})
    header = {"fps": 30.0, "source_size": [720, 480], "placement": [[0, 0, 2, 2]] * n, "features": features,
              "motifs": motifs,
              "actions": [{"name": f"a{m}", "motif": m} for m in range(10)], "transitions": trans,
              "graph": {"segments": [[0, n]]}}
    return [frame] * n, header


def header_load(args) -> None:
    """``--header-load``: the least time of ``load`` over ``--repeat`` runs, this package (and another)."""
    import gc
    import importlib.util

    loaders = {"this tree": load}
    if args.against:
        root = Path(args.against).resolve()
        spec = importlib.util.spec_from_file_location("peopletex_against", root / "__init__.py",
                                                      submodule_search_locations=[str(root)])
        other = importlib.util.module_from_spec(spec)
        sys.modules["peopletex_against"] = other
        spec.loader.exec_module(other)
        loaders = {"against": importlib.import_module("peopletex_against.asset_format").load, **loaders}
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "baked_like.ptex"
        frames, header = baked_like_header()
        with AssetWriter(path, "png") as w:
            for f in frames:
                w.add_frame(f)
            w.finish(header)
        hsize = int.from_bytes(path.read_bytes()[12:16], "little")
        best = {k: float("inf") for k in loaders}
        for r in range(args.repeat):
            for name, fn in (list(loaders.items())[::-1] if r % 2 else loaders.items()):
                gc.collect()
                t = time.process_time()  # CPU time: what another program on the machine takes is not counted
                a = fn(path)
                dt = time.process_time() - t
                assert len(a.transitions) == len(header["transitions"])
                a.close()
                best[name] = min(best[name], dt)
    print(f"load of a 9,000-frame asset laid out as a bake's ({len(header['transitions']):,} transitions, "
          f"a {hsize / 1e6:.1f} MB header), least CPU time of {args.repeat}:")
    for name, t in best.items():
        print(f"  {name:<10} {t * 1e3:7.1f} ms")
    if args.against:
        print(f"  ratio (this tree / against): {best['this tree'] / best['against']:.3f}")


def run_child(*args: str) -> dict:
    out = subprocess.run([sys.executable, __file__, "--child", *args], capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


# ---------------------------------------------------------------------------- main


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--frames", type=int, default=120, help="frames per encoding asset (default 120)")
    p.add_argument("--stream-frames", type=int, default=9000, help="frames in the streaming asset (default 9000)")
    p.add_argument("--quick", action="store_true", help="fewer frames, photo crops only")
    p.add_argument("--child", nargs="+", help=argparse.SUPPRESS)
    p.add_argument("--header-load", action="store_true", help="time load() alone on a bake-like 9,000-frame header")
    p.add_argument("--against", metavar="DIR", help="with --header-load: another copy of the package to time too")
    p.add_argument("--repeat", type=int, default=15, help="with --header-load: loads of each (default 15)")
    args = p.parse_args(argv)
    if args.header_load:
        header_load(args)
        return
    if args.child:
        what, *rest = args.child
        res = child_write(rest[0], int(rest[1]), rest[2]) if what == "write" else child_read(rest[0], int(rest[1]))
        print(json.dumps(res))
        return
    cv2.setNumThreads(1)
    n = 60 if args.quick else args.frames
    print(f"peopletex asset I/O benchmark: {n} frames per asset, one core (cv2 threads 1, cache off)")
    print(f"  cv2 {cv2.__version__}, numpy {np.__version__}, {os.cpu_count()} CPUs visible")
    kinds = {"photo": photo_crops(60)}
    if not args.quick:
        for k, fn in (("sample", sample_crops), ("real", real_crops)):
            c = fn(60)
            if c:
                kinds[k] = c
    rows = []
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        for kind, crops in kinds.items():
            sizes = np.array([c.shape[:2] for c in crops])
            print(f"\n{kind} crops: mean {sizes[:, 1].mean():.0f}x{sizes[:, 0].mean():.0f} (w x h) from "
                  f"{FOOTAGE[0]}x{FOOTAGE[1]} footage, raw RGBA {4 * sizes.prod(1).mean() / 1e3:.0f} kB")
            print(f"  {'encoding':<14} {'bytes/frame':>11} {'PSNR dB':>8} {'encode/s':>9} "
                  f"{'seq decode/s':>13} {'random/s':>9}")
            for r in bench_encodings(kind, crops, n, tmp):
                rows.append(r)
                mark = "  <- default" if r["encoding"] == DEFAULT_ENCODING else ""
                print(f"  {r['encoding']:<14} {r['bytes_per_frame']:>11.0f} {r['psnr_db']:>8.1f} "
                      f"{r['encode_fps']:>9.0f} {r['sequential_fps']:>13.0f} {r['random_fps']:>9.0f}{mark}")
        print("\nalpha plane alone (photo crops), as the jpeg encoding stores it:")
        for name, size, rate in bench_alpha_coders(kinds["photo"]):
            print(f"  {name:<14} {size:>7.0f} bytes  {rate:>7.0f} decodes/s")
        m = args.stream_frames if not args.quick else 1500
        path = str(tmp / "stream.ptex")
        print(f"\nstreaming a {m}-frame asset ({DEFAULT_ENCODING}, photo crops), each side in its own process:")
        w = run_child("write", path, str(m), DEFAULT_ENCODING)
        print(f"  write: {w['encode_fps']:.0f} frames/s, file {w['file_mb']:.0f} MB, "
              f"writer peak RSS {w['peak_mb']:.0f} MB (after imports {w['baseline_mb']:.0f} MB)")
        for ra in (0, 4):
            r = run_child("read", path, str(ra))
            print(f"  read, cache 64, readahead {ra}: header load {r['load_s'] * 1e3:.0f} ms, "
                  f"{r['stream_fps']:.0f} frames/s, reader peak RSS {r['peak_mb']:.0f} MB "
                  f"(after imports {r['baseline_mb']:.0f} MB)")
    photo = {r["encoding"]: r for r in rows if r["crop"] == "photo"}
    d = photo[DEFAULT_ENCODING]
    print(f"\ngoal: >= 400 frames/s sequential, one core, photo crop: {DEFAULT_ENCODING} "
          f"{d['sequential_fps']:.0f} frames/s -> {'met' if d['sequential_fps'] >= 400 else 'NOT met'}")
    print(f"goal: peak memory < 200 MB streaming: {r['peak_mb']:.0f} MB -> "
          f"{'met' if r['peak_mb'] < 200 else 'NOT met'}")


if __name__ == "__main__":
    main()
