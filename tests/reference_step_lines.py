"""The lines of a morph step, the plain way: the reference ``runtime/step_lines.py`` is held to.

Every frame's four box edges are laid out as one (N, 4, 4) table, as the baker's ``fork_lines``
lays them (float64 sums of the float32 features, then float32), and each id of the join looks
its line up there or in the skeleton; a line with a non-finite coordinate, or a bone the
baker's rules would not take in these two frames, is left out.
"""

from __future__ import annotations

import numpy as np

from peopletex.asset_format import BONES, LINE_BONE

PARTNER = (1, 0, 2, 3)  # a box edge's partner in the mirror image: left <-> right


def step_lines_reference(asset, transition, a: int, b: int, visible: float = 0.5, min_length: float = 0.25):
    """(L', 8) float32: ``transition``'s lines taken in frames ``a`` and ``b`` of ``asset``."""
    ids = transition.line_ids
    if ids is None:
        return transition.lines
    f = asset.features
    x, y, w, h = (np.asarray(f[k], np.float64) for k in ("bbox_x", "bbox_y", "bbox_w", "bbox_h"))
    right, bottom = x + w, y + h
    table = np.stack([np.stack([x, y, x, bottom], 1), np.stack([right, y, right, bottom], 1),
                      np.stack([x, y, right, y], 1), np.stack([x, bottom, right, bottom], 1)], 1)
    feet = np.asarray(asset.anchors, np.float64)[:, 2]
    rows = []
    for c in ids:
        c = int(c)
        if c < LINE_BONE:
            line_a = table[a, c]
            if transition.kind == "mirror":
                p = table[b, PARTNER[c]]
                line_b = np.array([2 * feet[b] - p[0], p[1], 2 * feet[b] - p[2], p[3]])
                if c >= 2:  # top and bottom run the other way in the mirror image
                    line_b = line_b[[2, 3, 0, 1]]
            else:
                line_b = table[b, c]
            row = np.concatenate([line_a, line_b])
            if np.isfinite(row).all():
                rows.append(row)
            continue
        la, lb = asset.pose.landmarks[a], asset.pose.landmarks[b]
        if not (np.isfinite(la).all() and np.isfinite(lb).all()):
            continue
        i, j = BONES[c - LINE_BONE]

        def torso(p):
            return np.linalg.norm((p[11, :2] + p[12, :2]) / 2 - (p[23, :2] + p[24, :2]) / 2, axis=-1)

        def length(p):
            return np.linalg.norm(p[i, :2] - p[j, :2])

        if (min(la[i, 2], la[j, 2], lb[i, 2], lb[j, 2]) >= visible
                and float(length(la)) >= min_length * float(torso(la))
                and float(length(lb)) >= min_length * float(torso(lb))):
            rows.append(np.concatenate([la[i, :2], la[j, :2], lb[i, :2], lb[j, :2]]))
    return np.array(rows, np.float32).reshape(-1, 8)
