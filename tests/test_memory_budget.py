"""Memory budgets of the reader, measured with resource.getrusage in a child process.

Each case runs in a fresh interpreter so that the parent's own memory does not
count; the child reports how far its peak resident set grew over the work.
"""

from __future__ import annotations

import json
import struct
import subprocess
import sys
import zlib

import numpy as np

from peopletex.asset_format import FORMAT_VERSION, MAGIC, AssetWriter

CHILD = r"""
import json, resource, sys
import peopletex
from peopletex.errors import AssetError
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
out = {"error": None}
try:
    with peopletex.load(sys.argv[1], cache_frames=64) as a:
        for i in range(len(a)):
            a.frame(i)
        out["cached_bytes"] = a.cache_info()["bytes"]
except AssetError as exc:
    out["error"] = str(exc)
out["grew_mb"] = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before) / 1024
print(json.dumps(out))
"""


def _child(path) -> dict:
    r = subprocess.run([sys.executable, "-c", CHILD, str(path)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout.strip().splitlines()[-1])


def test_a_header_of_empty_maps_costs_megabytes_not_gigabytes(tmp_path):
    n = 32 << 20  # 32 MiB: one array of 33 million empty maps, about 2.4 GB as Python dicts
    blob = b"\xdd" + struct.pack(">I", n) + b"\x80" * n
    path = tmp_path / "maps.ptex"
    path.write_bytes(struct.pack("<8sIII", MAGIC, FORMAT_VERSION, len(blob), zlib.crc32(blob)) + blob)
    out = _child(path)
    assert out["error"] and "maps and lists for its" in out["error"]
    assert out["grew_mb"] < 300, out  # the 32 MiB blob, and a sixteenth of the maps


def test_big_frames_stay_within_the_cache_byte_budget(tmp_path):
    side, count = 4096, 6  # 64 MiB decoded per frame: 384 MiB in a cache bounded by count alone
    frame = np.zeros((side, side, 4), np.uint8)
    frame[..., 3] = 255
    path = tmp_path / "big.ptex"
    with AssetWriter(path, encoding="png") as w:
        for _ in range(count):
            w.add_frame(frame)
        w.finish({"fps": 10.0, "source_size": [side, side],
                  "placement": np.tile(np.array([[0, 0, side, side]], np.int32), (count, 1))})
    del frame
    out = _child(path)
    assert out["error"] is None, out
    assert out["cached_bytes"] <= 128 << 20
    assert out["grew_mb"] < 300, out  # two frames cached, one decoding
