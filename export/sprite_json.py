"""``sprite.json``: everything the sprite plays by, as plain JSON.

Two kinds of field (``docs/export.md`` lists each):

* **the asset's own data**, as it holds it: frames and their placement in the source
  frame, anchors, root motion, the actions and their occurrences, every transition
  with its kind, cost and Beier-Neely lines, the playable segments;
* **tables the runtime computes** from it (:class:`~peopletex.runtime.graph.PlaybackGraph`
  for the morph length and exit window that :class:`~peopletex.Sprite` uses by default):
  the playable forks with their launch ranges, what an idle sprite does at each frame, the
  plan towards each action, random mode's weighted choices, where each action starts and
  ends, the mirrored joins and the way to them, and the lines of every morph step a sprite
  can show (:mod:`~peopletex.runtime.step_lines`). A player follows these tables with a few
  integers of state instead of planning again, so it makes exactly the Python sprite's choices.

Every position is in source pixels (the footage's frame, origin top-left, y down), every
frame index an asset frame index (source frame = ``sourceStart`` + index), times in seconds.
"""

from __future__ import annotations

import math

import numpy as np

from .. import __version__
from ..asset_format import encode_flow_grids

FORMAT = "peopletex-sprite"
VERSION = 1

from ..runtime import defaults as _defaults

#: Sprite defaults the tables are made for (:class:`peopletex.Sprite`'s own, from runtime/defaults.py).
MORPH_FRAMES = _defaults.MORPH_FRAMES
END_WINDOW_SECONDS = _defaults.END_WINDOW
EXIT_TIME = _defaults.EXIT_TIME
MAX_PENDING = _defaults.MAX_PENDING

REST_ACTION = "rest"
"""The action the baker names for the rest pose (``bake/rest.py``), where the footage has one."""


def frame_names(n: int) -> list[str]:
    """One name per asset frame: ``frame_00000`` ... (at least five digits, sortable)."""
    width = max(5, len(str(max(n - 1, 0))))
    return [f"frame_{i:0{width}d}" for i in range(n)]


def _num(v) -> float | None:
    """A float for JSON, None for NaN (JSON has no NaN)."""
    v = float(v)
    return v if math.isfinite(v) else None


def _lines(arr) -> list[list[float]]:
    return [[float(v) for v in row] for row in np.asarray(arr, np.float32).reshape(-1, 8)]


def morph_step_pairs(fork, k: int) -> list[tuple[int, int]]:
    """Every (a, b) pair a morph across ``fork`` (a :class:`PlayableFork`) can show: launched
    from any node ``u`` in ``[lo, src]``, step ``j`` shows ``a = min(u + 1 + j, src)`` and
    ``b = max(dst - k + j, bstart)`` (runtime/graph.py's module docstring)."""
    pairs = {}
    for u in range(fork.lo, fork.src + 1):
        for j in range(k):
            pairs[(min(u + 1 + j, fork.src), max(fork.dst - k + j, fork.bstart))] = None
    return sorted(pairs)


def _stage_feet_y(asset) -> float:
    """The feet height ``runtime.stage.stage_for`` stands a sprite at (median over live frames)."""
    sh = float(asset.source_size[1])
    placements = np.asarray(asset.placements)
    live = placements[:, 2] > 0
    feet = np.asarray(asset.anchors)[live, 3] if live.any() else np.array([sh])
    feet = feet[np.isfinite(feet)]
    return float(np.median(feet)) if feet.size else sh


def build_sprite_json(asset, graph, action_names, atlas_regions, atlases, scale: float) -> dict:
    """The ``sprite.json`` document of ``asset``.

    Parameters
    ----------
    asset
        A loaded asset.
    graph
        Its :class:`~peopletex.runtime.graph.PlaybackGraph` (``MORPH_FRAMES``, the exit window).
    action_names
        The actions to export (all, or the ``--actions`` subset), in the asset's order.
    atlas_regions
        Per frame, ``[page, x, y, w, h]`` in the atlas (scaled pixels) or None for an empty frame.
    atlases
        Per page, ``{"image", "json", "size": {"w", "h"}}``.
    scale
        Atlas pixels per source pixel.
    """
    n = int(asset.frame_count)
    sw, sh = (int(v) for v in asset.source_size)
    placements = np.asarray(asset.placements)
    anchors = np.asarray(asset.anchors)
    rm = asset.root_motion
    names = list(action_names)
    occ_by_name = dict(zip(graph.actions, graph.occurrences))
    rest = REST_ACTION if REST_ACTION in names else None

    actions = []
    for name in names:
        a = asset.action(name)
        actions.append({
            "name": name,
            "motif": int(a.motif),
            "occurrences": [[int(s), int(e)] for s, e in a.occurrences],
            "playable": [[s, e] for s, e in occ_by_name[name]],
        })
    transitions = []
    for t in asset.transitions:
        transitions.append({
            "src": int(t.src), "dst": int(t.dst), "kind": str(t.kind), "cost": float(t.cost),
            "motif": int(t.motif), "lines": _lines(t.lines),
            "lineIds": None if t.line_ids is None else [int(v) for v in t.line_ids],
        })
    doc = {
        "format": FORMAT,
        "version": VERSION,
        "generator": f"peopletex {__version__}",
        "fps": float(asset.fps),
        "frameCount": n,
        "sourceStart": int(asset.source_start),
        "sourceSize": {"w": sw, "h": sh},
        "scale": float(scale),
        "frames": frame_names(n),
        "placement": [[int(v) for v in row] for row in placements],
        "anchors": [[_num(v) for v in row] for row in anchors],
        "atlasRegion": atlas_regions,
        "atlases": atlases,
        "rootMotion": None if rm is None else [[float(dx), float(dy)] for dx, dy in np.asarray(rm)],
        "restPose": rest,
        "actions": actions,
        "transitions": transitions,
        "segments": [[int(s), int(e)] for s, e in asset.graph_segments],
        "stage": {"feetY": _stage_feet_y(asset)},
        "morph": _morph_section(asset, graph),
        "playback": _playback_section(graph, names),
    }
    return doc


def _morph_section(asset, graph) -> dict:
    from ..runtime.morph_params import DEFAULT_PARAMS, MIN_LINE_LENGTH
    from ..runtime.renderer import DEFAULT_MORPH_MARGIN

    k = graph.k
    return {
        "method": "beier-neely",
        "frames": k,
        "a": DEFAULT_PARAMS.a, "b": DEFAULT_PARAMS.b, "p": DEFAULT_PARAMS.p,
        "minLineLength": MIN_LINE_LENGTH,
        "margin": DEFAULT_MORPH_MARGIN,
        # The lines of every step a morph can show, per fork: [a, b, lines (L, 8)].
        "stepLines": [
            [[a, b, _lines(graph.step_lines(fid, a, b))] for a, b in morph_step_pairs(f, k)]
            for fid, f in enumerate(graph.forks)
        ],
        "correspondence": correspondence(asset),
    }


FLOWS_FILE = "morph-flows.bin"
"""The export's file of the asset's morph flows (8-bit codes, a scale a grid in sprite.json), where it has any."""


def correspondence(asset) -> dict | None:
    """The asset's dense correspondences for morph steps (``Asset.morph_flows``), or None: the
    pairs and boxes here, the grids in :data:`FLOWS_FILE` (see ``docs/export.md``)."""
    flows = getattr(asset, "morph_flows", None)
    if flows is None:
        return None
    gh, gw = flows.grid_shape
    _, scales = flow_codes(flows)
    return {
        "method": "flow",
        "file": FLOWS_FILE,
        "dtype": "int8",
        "layout": "pairs x 2 (a to b, b to a) x rows x columns x (dx, dy), C order; a grid is its codes times its scale",
        "gridShape": [gh, gw],
        "pairs": [[int(a), int(b), int(m)] for a, b, m in np.asarray(flows.pairs).tolist()],
        "boxes": [[float(v) for v in row] for row in np.asarray(flows.boxes)],
        "scales": [[float(v) for v in row] for row in scales],
    }


def flow_codes(flows) -> tuple[np.ndarray, np.ndarray]:
    """The flows' grids as 8-bit codes and a float32 scale a grid: the asset's own where it stores
    them so, else made from its float16 grids (``asset_format.encode_flow_grids``)."""
    if flows.codes is not None:
        return np.asarray(flows.codes), np.asarray(flows.scales, np.float32)
    return encode_flow_grids(flows.grids)


def flows_bytes(asset) -> bytes:
    """The codes of the asset's morph flows as :data:`FLOWS_FILE` holds them."""
    return np.ascontiguousarray(flow_codes(asset.morph_flows)[0], dtype="i1").tobytes()


def _playback_section(graph, names) -> dict:
    from ..runtime.graph import WEIGHT_ONE

    sigma = graph.default_sigma
    options, fallback = graph.random_tables(sigma)
    plan_actions = []
    for name in names:
        i = graph.actions.index(name)
        occ = graph.occurrences[i]
        plan_actions.append({
            "name": name,
            "plan": list(graph.plan[i]) if occ else None,
            "steadyPlan": list(graph.steady_plan(i)) if occ else None,
            "firstStart": graph.first_start[i],
            "endAt": [[s, e] for s, e in sorted({s: e for s, e in reversed(occ)}.items())],
        })
    return {
        "settings": {
            "morphFrames": graph.k,
            "endWindowFrames": graph.end_window,
            "endWindowSeconds": END_WINDOW_SECONDS,
            "exitTime": EXIT_TIME,
            "sigma": sigma,
            "maxPending": MAX_PENDING,
        },
        "startFrame": graph.wrap_start,
        "wrapStart": graph.wrap_start,
        "wrapDst": graph.wrap_dst,
        "segStart": list(graph.seg_start),
        "segEnd": list(graph.seg_end),
        "forks": [{"transition": f.index, "src": f.src, "dst": f.dst, "lo": f.lo, "bstart": f.bstart,
                   "land": f.land, "cost": f.cost, "kind": f.kind, "mirror": f.kind == "mirror"}
                  for f in graph.forks],
        "idle": list(graph.idle),
        "actions": plan_actions,
        "mirrorAt": [[u, list(fids)] for u, fids in sorted(graph.mirror_at.items())],
        "turnPlan": None if graph.turn_plan is None else list(graph.turn_plan),
        "random": {
            "weightOne": WEIGHT_ONE,
            # Weights are exact integers (decimal strings: a sum may pass 2**53).
            "options": [None if o is None else [str(o[0]), [[str(cum), c] for cum, c in o[1]]] for o in options],
            "fallback": list(fallback),
        },
        "fingerprint": graph.fingerprint,
    }
