"""Fuzzing the asset reader: every corrupt file loads consistently or raises AssetError.

A seeded mutator makes 1,600 corruptions of tiny assets: flipped bits,
overwritten and inserted bytes, truncations, garbage spliced in, a garbled
header, and (to get past the checksums and reach the validators and decoders)
header and chunk edits whose checksums are then recomputed. For each one,
loading and reading every frame either succeeds with frames whose shape
matches their placement, or raises AssetError. Any other exception fails.
"""

from __future__ import annotations

import signal
import struct
import zlib
from pathlib import Path

import msgpack
import numpy as np
import pytest

from peopletex import AssetError
from peopletex.asset_format import FORMAT_VERSION, MAGIC, PREAMBLE_SIZE, AssetWriter, load

N_PER_ENCODING = 500


def tiny_asset(path: Path, encoding: str) -> bytes:
    rng = np.random.default_rng(1)
    frames = []
    for i in range(5):
        h, w = 6 + i % 2, 4 + i % 3
        f = rng.integers(0, 256, (h, w, 4), dtype=np.uint8)
        f[0, :, 3] = 0
        frames.append(f)
    frames[2] = np.zeros((0, 0, 4), np.uint8)
    header = {
        "fps": 24,
        "source_size": [32, 24],
        "source_start": 3,
        "placement": [[i, i, f.shape[1], f.shape[0]] for i, f in enumerate(frames)],
        "features": {"aspect": np.linspace(1, 2, 5)},
        "motifs": [{"id": 1, "length": 2, "occurrences": [[0, 2], [3, 5]]}],
        "actions": [{"name": "step", "motif": 1}],
        "transitions": [{"from": 1, "to": 3, "cost": 0.5, "motif": 1, "kind": "fork",
                         "lines": [[0, 0, 0, 5, 1, 0, 1, 5]]}],
        "graph": {"segments": [[0, 5]]},
        "bake": {"seed": 7, "lengths": [40, 80]},
    }
    lm = rng.uniform(0, 20, (5, 33, 3)).astype(np.float32)
    lm[..., 2] = rng.uniform(0, 1, (5, 33))
    lm[2] = np.nan  # the empty frame has no pose
    header["pose"] = {"landmarks": lm, "presence": np.array([0.9, 0.8, 0.0, 0.95, 0.7], np.float32)}
    with AssetWriter(path, encoding) as w:
        for f in frames:
            w.add_frame(f)
        w.finish(header)
    return path.read_bytes()


def _parts(b: bytes) -> tuple[int, int]:
    """(header length, data start) of a well-formed asset."""
    hlen = struct.unpack_from("<I", b, 12)[0]
    return hlen, PREAMBLE_SIZE + hlen


def _repack(header_bytes: bytes, data: bytes, version: int = FORMAT_VERSION) -> bytes:
    return struct.pack("<8sIII", MAGIC, version, len(header_bytes), zlib.crc32(header_bytes)) + header_bytes + data


HOSTILE_VALUES = [
    None, True, -1, 0, 1, 2**31, 2**63 - 1, -(2**63), 2**64 - 1, 0.5, float("nan"), float("inf"),
    "", "x", b"\x00\x01", [], [[]], [[0, 1]], [0, 2**40], {}, {"dtype": "<u8", "shape": [1], "bytes": b"\0" * 8},
    {"dtype": "<f4", "shape": [2**40, 2**40], "bytes": b""}, {"dtype": "|u1", "shape": [-1], "bytes": b""},
    [[[[[[[[[[[[[[[[1]]]]]]]]]]]]]]]], {"a": {"b": {"c": {"d": {"e": {"f": {"g": {"h": {"i": {"j": {"k": {"l": {"m": 1}}}}}}}}}}}}},
]


def _nodes(obj, path=()):
    """Every (container, key) position inside a decoded header (iteratively)."""
    out, stack = [], [(obj, path)]
    while stack:
        o, p = stack.pop()
        items = o.items() if isinstance(o, dict) else enumerate(o) if isinstance(o, list) else ()
        for k, v in items:
            out.append((o, k))
            stack.append((v, p + (k,)))
    return out


def mutate(original: bytes, rng: np.random.Generator) -> tuple[str, bytes]:
    b = bytearray(original)
    hlen, data_start = _parts(original)
    kind = rng.integers(0, 10)
    if kind == 0:  # flip bits anywhere
        for _ in range(rng.integers(1, 4)):
            b[rng.integers(0, len(b))] ^= 1 << rng.integers(0, 8)
        return "flip", bytes(b)
    if kind == 1:  # overwrite bytes with random values
        for _ in range(rng.integers(1, 6)):
            b[rng.integers(0, len(b))] = rng.integers(0, 256)
        return "overwrite", bytes(b)
    if kind == 2:  # truncate
        return "truncate", bytes(b[: rng.integers(0, len(b))])
    if kind == 3:  # splice garbage in (insert or replace)
        at = int(rng.integers(0, len(b)))
        junk = rng.integers(0, 256, int(rng.integers(1, 40)), dtype=np.uint8).tobytes()
        cut = int(rng.integers(0, 2)) * len(junk)
        return "splice", bytes(b[:at] + junk + b[at + cut :])
    if kind == 4:  # garble the preamble fields
        field = rng.integers(0, 3)
        value = int(rng.choice([0, 1, 2, FORMAT_VERSION + 1, hlen - 1, hlen + 1, 2**31, 2**32 - 1]))
        struct.pack_into("<I", b, 8 + 4 * int(field), value)
        return "preamble", bytes(b)
    if kind == 5:  # garble a stretch of the header (checksum left stale)
        at = int(rng.integers(PREAMBLE_SIZE, data_start))
        n = int(rng.integers(1, 30))
        b[at : at + n] = rng.integers(0, 256, len(b[at : at + n]), dtype=np.uint8).tobytes()
        return "header garbage", bytes(b)
    header_bytes, data = bytes(b[PREAMBLE_SIZE:data_start]), bytes(b[data_start:])
    if kind == 6:  # garble the header bytes, then fix the checksum: reaches msgpack and the validator
        hb = bytearray(header_bytes)
        for _ in range(rng.integers(1, 8)):
            hb[rng.integers(0, len(hb))] = rng.integers(0, 256)
        return "header bytes, crc fixed", _repack(bytes(hb), data)
    if kind in (7, 8):  # replace one value in the decoded header, then fix the checksum
        header = msgpack.unpackb(header_bytes, raw=False)
        container, key = _nodes(header)[rng.integers(0, len(_nodes(header)))]
        if rng.random() < 0.15 and isinstance(container, dict):
            del container[key]
        elif isinstance(container[key], bytes) and rng.random() < 0.5:
            v = container[key]
            container[key] = v[: rng.integers(0, len(v) + 1)] + bytes(rng.integers(0, 256, rng.integers(0, 9), dtype=np.uint8))
        elif isinstance(container[key], int) and not isinstance(container[key], bool) and rng.random() < 0.5:
            container[key] += int(rng.choice([-2, -1, 1, 2, 1000]))
        else:
            container[key] = HOSTILE_VALUES[rng.integers(0, len(HOSTILE_VALUES))]
        return "header value, crc fixed", _repack(msgpack.packb(header, use_bin_type=True), data)
    # kind 9: garble a chunk and fix its checksum in the index: reaches the decoders
    header = msgpack.unpackb(header_bytes, raw=False)
    idx = np.frombuffer(header["index"]["bytes"], "<u8").reshape(-1, 3).copy()
    i = int(rng.choice(np.flatnonzero(idx[:, 1])))
    off, length = int(idx[i, 0]), int(idx[i, 1])
    chunk = bytearray(data[off : off + length])
    for _ in range(rng.integers(1, 6)):
        chunk[rng.integers(0, len(chunk))] = rng.integers(0, 256)
    idx[i, 2] = zlib.crc32(bytes(chunk))
    header["index"]["bytes"] = idx.tobytes()
    data = data[:off] + bytes(chunk) + data[off + length :]
    return "chunk, crc fixed", _repack(msgpack.packb(header, use_bin_type=True), data)


class _Hang(Exception):
    pass


def _alarm(signum, frame):
    raise _Hang("the fuzz run took over 120 s: something hangs")


@pytest.mark.parametrize("encoding", ["png", "jpeg", "webp", "webp_lossless"])
def test_every_corruption_loads_consistently_or_raises_asset_error(tmp_path, encoding):
    original = tiny_asset(tmp_path / "orig.ptex", encoding)
    rng = np.random.default_rng(20240 + len(encoding))
    target = tmp_path / "fuzz.ptex"
    outcomes: dict[str, int] = {}
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(120)  # a hang guard, not a timing check
    try:
        for trial in range(N_PER_ENCODING):
            kind, data = mutate(original, rng)
            target.write_bytes(data)
            try:
                asset = load(target, cache_frames=0)
            except AssetError:
                outcomes["load error"] = outcomes.get("load error", 0) + 1
                continue
            except Exception as exc:
                pytest.fail(f"trial {trial} ({kind}): load raised {type(exc).__name__}: {exc}")
            with asset:
                assert asset.placements.shape == (asset.frame_count, 4)
                for i in range(asset.frame_count):
                    try:
                        img = asset.frame(i)
                    except AssetError:
                        outcomes["frame error"] = outcomes.get("frame error", 0) + 1
                        continue
                    except Exception as exc:
                        pytest.fail(f"trial {trial} ({kind}): frame({i}) raised {type(exc).__name__}: {exc}")
                    x, y, w, h = asset.placements[i]
                    assert img.dtype == np.uint8 and img.shape == (h, w, 4), (trial, kind, i)
                for name in asset.actions:
                    asset.action(name)
                outcomes["loaded"] = outcomes.get("loaded", 0) + 1
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    # The mutator must reach every stage: refused headers, refused chunks, and files that load.
    assert outcomes.get("load error", 0) > N_PER_ENCODING // 4, outcomes
    assert outcomes.get("frame error", 0) > 0, outcomes
    assert outcomes.get("loaded", 0) > 0, outcomes
