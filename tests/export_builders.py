"""A small asset with real pixels for the export tests (a helper module: it holds no tests): textured
place from frame to frame, soft edges, an empty frame, forks with box-edge lines, a mirrored
join and root motion, written with the real AssetWriter."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from peopletex.asset_format import AssetWriter, load

N = 40
EMPTY = 39  # a frame without pixels, outside the playable segment


def crop(i: int) -> np.ndarray:
    """Frame ``i``'s crop: a figure-like blob whose colours and shape depend on ``i``."""
    w, h = 18 + i % 5, 34 + (i * 7) % 6
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    img = np.zeros((h, w, 4), np.uint8)
    img[..., 0] = (40 + 5 * xx + 3 * i) % 256
    img[..., 1] = (60 + 4 * yy + 11 * i) % 256
    img[..., 2] = (200 - 3 * xx - 2 * yy + 7 * i) % 256
    # an ellipse with a soft rim and a head, so edges carry partial alpha
    cx = (w - 1) / 2 + np.sin(i / 3.0) * 2
    body = 1.0 - (((xx - cx) / (w / 2.2)) ** 2 + ((yy - h * 0.62) / (h * 0.4)) ** 2)
    head = 1.0 - (((xx - cx) / 4.0) ** 2 + ((yy - 5.0) / 4.5) ** 2)
    a = np.clip(np.maximum(body, head) * 4.0, 0.0, 1.0)
    img[..., 3] = np.round(a * 255).astype(np.uint8)
    return img


def box_lines(placement, src: int, dst: int, mirror: bool = False, feet_x=None) -> list[list[float]]:
    """Box-edge line pairs of ``src`` and ``dst`` (left, right, top, bottom), b in the mirror image
    of ``dst`` about its feet when ``mirror``."""
    def edges(f):
        x, y, w, h = (float(v) for v in placement[f])
        return [(x, y, x, y + h), (x + w, y, x + w, y + h), (x, y, x + w, y), (x, y + h, x + w, y + h)]

    ea, eb = edges(src), edges(dst)
    rows = []
    for c in range(4):
        if mirror:
            tw = 2 * float(feet_x[dst])
            x0, y0, x1, y1 = eb[(1, 0, 2, 3)[c]]
            m = (tw - x0, y0, tw - x1, y1)
            b = m if c < 2 else (m[2], m[3], m[0], m[1])
        else:
            b = eb[c]
        rows.append(list(ea[c]) + list(b))
    return rows


def write_textured_asset(path, *, actions=(("wave", 0), ("kick", 1)), flows: bool = False) -> Path:
    """Write the asset; ``flows``: with morph flows (4x4 grids) for three step pairs."""
    path = Path(path)
    placement = np.zeros((N, 4), np.int32)
    anchors = np.full((N, 4), np.nan, np.float32)
    root = np.zeros((N, 2), np.float32)
    with AssetWriter(path, encoding="png") as w:
        for i in range(N):
            if i == EMPTY:
                w.add_frame(np.zeros((0, 0, 4), np.uint8))
                continue
            c = crop(i)
            w.add_frame(c)
            h, wd = c.shape[:2]
            x, y = 30 + (i * 3) % 5, 60 - h
            placement[i] = (x, y, wd, h)
            anchors[i] = (x + wd / 2, y + h / 2, x + wd / 2 + 0.25, y + h - 0.5)
            if 0 < i < EMPTY:
                root[i] = (0.5 + 0.1 * (i % 3), -0.05 * (i % 2))
        feet_x = anchors[:, 2]
        forks = [(7, 22, 1.0, "fork", 0), (23, 8, 1.5, "fork", 0), (14, 30, 2.0, "fork", 1),
                 (31, 15, 0.5, "fork", 1), (17, 21, 0.7, "exit", -1), (37, 2, 3.0, "exit", -1),
                 (26, 4, 1.2, "mirror", -1)]
        header = {
            "fps": 10.0,
            "source_size": [96, 72],
            "source_start": 500,
            "placement": placement,
            "anchors": anchors,
            "root_motion": root,
            "motifs": [{"id": 0, "length": 5, "occurrences": [[5, 10], [20, 25]]},
                       {"id": 1, "length": 6, "occurrences": [[12, 18], [28, 34]]}],
            "actions": [{"name": n, "motif": m} for n, m in actions],
            "transitions": [{"from": s, "to": d, "cost": c, "kind": k, "motif": m,
                             "lines": box_lines(placement, s, d, k == "mirror", feet_x)}
                            for s, d, c, k, m in forks],
            "graph": {"segments": [[0, 38]]},
            "bake": {"made_by": "tests/export_assets.py"},
        }
        if flows:
            rng = np.random.default_rng(26)
            header["morph_flows"] = {
                "pairs": np.array([[6, 20, 0], [23, 6, 0], [25, 1, 1]], np.int32),
                "boxes": np.array([[-12, -40, 12, 2], [-11.5, -39, 12.5, 1], [-13, -41, 13, 3]], np.float32),
                "grids": rng.normal(0, 2, (3, 2, 4, 4, 2)).astype(np.float16),
            }
        w.finish(header)
    return path


def textured_asset(directory):
    return load(write_textured_asset(Path(directory) / "textured.ptex"))
