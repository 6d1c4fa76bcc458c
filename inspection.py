"""What an asset holds, as ``peopletex inspect ASSET [--json]`` prints it.

:func:`describe` makes the JSON description and :func:`format_text` the text
(the command is :mod:`peopletex.cli.inspect`). The text form lists the action
alphabet (section 2.2 of the paper) with each action's occurrences, the
motifs, and the transition table with its costs (section 3.1). Every frame
number printed is a SOURCE frame number (``source_start + asset frame``), so
it can be looked up in the footage. ``--json`` prints the same as one JSON
object; its schema is in docs/inspect.md.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .asset_format import Asset

JSON_SCHEMA_VERSION = 1


def _src_ranges(ranges, start: int) -> list[list[int]]:
    return [[int(s) + start, int(e) + start] for s, e in ranges]


def _plain(o: Any) -> Any:
    """Make bake settings JSON-safe (bytes become hex strings)."""
    if isinstance(o, dict):
        return {str(k): _plain(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_plain(v) for v in o]
    if isinstance(o, (bytes, bytearray)):
        return o.hex()
    if isinstance(o, float) and not math.isfinite(o):
        return None  # JSON has no NaN or infinity
    return o


def describe(asset: Asset) -> dict:
    """The JSON description of an asset (frame numbers in source frames).

    Parameters
    ----------
    asset
        A loaded asset.

    Returns
    -------
    dict
        The object ``peopletex inspect --json`` prints; see docs/inspect.md.
    """
    s0 = asset.source_start
    motifs = {m.id: m for m in asset.motifs}
    sizes = asset.chunk_sizes
    n = asset.frame_count
    empty = int((asset.placements[:, 2] == 0).sum()) if n else 0
    raw = asset.header
    return {
        "schema": JSON_SCHEMA_VERSION,
        "path": str(asset.path),
        "format_version": asset.format_version,
        "writer": raw.get("writer"),
        "encoding": asset.encoding,
        "quality": asset.quality,
        "fps": asset.fps,
        "frames": n,
        "duration_s": n / asset.fps,
        "source_size": list(asset.source_size),
        "source_start": s0,
        "source_frames": [s0, s0 + n],
        "empty_frames": empty,
        "frame_bytes": int(sizes.sum()) if n else 0,
        "mean_frame_bytes": float(sizes[sizes > 0].mean()) if (n - empty) else 0.0,
        "actions": [
            {
                "name": name,
                "motif": asset.action(name).motif,
                "length": motifs[asset.action(name).motif].length,
                "occurrences": _src_ranges(asset.action(name).occurrences, s0),
            }
            for name in asset.actions
        ],
        "motifs": [
            {"id": m.id, "length": m.length, "occurrences": _src_ranges(m.occurrences, s0)} for m in asset.motifs
        ],
        "transitions": len(asset.transitions),
        "transition_table": [
            {
                "from": t.src + s0,
                "to": t.dst + s0,
                "cost": t.cost,
                "motif": t.motif,
                "kind": t.kind,
                "lines": t.lines.tolist(),
            }
            for t in asset.transitions
        ],
        "graph_segments": _src_ranges(asset.graph_segments, s0),
        "join_overlap": asset.bake_settings.get("join_overlap"),
        "join_floor": asset.bake_settings.get("join_floor"),
        "unplayable_actions": [name for name in asset.actions if not any(
            any(a <= s and e <= b for a, b in asset.graph_segments) for s, e in asset.action(name).occurrences)],
        "morph_flows": ({"pairs": len(asset.morph_flows), "grid": list(asset.morph_flows.grid_shape)}
                        if asset.morph_flows is not None else None),
        "features": sorted(asset.features),
        "pose_frames": int(asset.pose.found.sum()) if asset.pose is not None else None,
        "root_motion_px": (float(np.abs(np.asarray(asset.root_motion[:, 0], np.float64)).sum())
                           if asset.root_motion is not None else None),
        "bake": _plain(asset.bake_settings),
    }


def _n(k: int, word: str) -> str:
    return f"{k} {word}" if k == 1 else f"{k} {word}s"


def _ranges_text(ranges: list[list[int]]) -> str:
    return ", ".join(f"{s}-{e - 1}" if e - s > 1 else f"{s}" for s, e in ranges) or "none"


def format_text(d: dict) -> str:
    """The human-readable form of :func:`describe`'s result."""
    out = []
    w, h = d["source_size"]
    q = f" (quality {d['quality']})" if d["quality"] is not None else ""
    out.append(f"{d['path']}")
    out.append(
        f"  {d['frames']} frames at {d['fps']:g} fps ({d['duration_s']:.1f} s), source {w}x{h}, "
        f"source frames {d['source_frames'][0]}-{d['source_frames'][1] - 1}"
    )
    out.append(
        f"  format version {d['format_version']}, encoding {d['encoding']}{q}, "
        f"{d['frame_bytes'] / 1e6:.2f} MB of frames ({d['mean_frame_bytes']:.0f} bytes per frame), "
        f"{d['empty_frames']} empty"
    )
    covered = sum(e - s for s, e in d["graph_segments"])
    out.append(f"  playable graph: {covered} frames in {_n(len(d['graph_segments']), 'segment')}: "
               f"{_ranges_text(d['graph_segments'])}")
    out.append(f"  features: {', '.join(d['features']) or 'none'}")
    pose = d.get("pose_frames")
    skeleton = "not baked" if pose is None else f"33 landmarks in {pose} of {d['frames']} frames"
    out.append(f"  skeleton: {skeleton}")
    travel = d.get("root_motion_px")
    out.append("  root motion: " + ("not baked (re-bake for sprite.root_motion)" if travel is None else
                                    f"{travel:.0f} source pixels of travel in all"))
    out.append("")
    out.append(f"alphabet ({_n(len(d['actions']), 'action')}, most significant first; source frames, inclusive):")
    if not d["actions"]:
        out.append("  (none)")
    width = max((len(a["name"]) for a in d["actions"]), default=0)
    for k, a in enumerate(d["actions"]):
        out.append(
            f"  {k + 1:2d}. {a['name']:<{width}}  motif {a['motif']}, length {a['length']}, "
            f"{_n(len(a['occurrences']), 'occurrence')}: {_ranges_text(a['occurrences'])}"
        )
    named = {a["motif"] for a in d["actions"]}
    spare = [m for m in d["motifs"] if m["id"] not in named]
    if spare:
        out.append("")
        out.append(f"motifs without an action ({len(spare)}):")
        for m in spare:
            out.append(f"  motif {m['id']}, length {m['length']}, {_n(len(m['occurrences']), 'occurrence')}: "
                       f"{_ranges_text(m['occurrences'])}")
    if d.get("unplayable_actions"):
        out.append("  not playable (no occurrence inside the playable graph: no join alike enough leads into "
                   "it and out again): " + ", ".join(d["unplayable_actions"]))
    out.append("")
    gate = d.get("join_overlap")
    floor = d.get("join_floor")
    gate_text = ("no join between people overlapping under " f"{gate:g} at the feet" if gate else
                 "no join gate")
    if floor:
        gate_text += f", nor under {floor:g} at full resolution"
    flows = d.get("morph_flows")
    out.append("morph flows: " + ("none (every morph is drawn with its lines)" if flows is None else
                                  f"{_n(flows['pairs'], 'pair')} of frames, {flows['grid'][0]}x{flows['grid'][1]} "
                                  "grids (a morph step whose pair has one is drawn with it)"))
    out.append(f"transitions ({d['transitions']}; {gate_text}; playing frame FROM, the next frame may be TO):")
    if not d["transition_table"]:
        out.append("  (none)")
    else:
        out.append(f"  {'from':>7} {'to':>7} {'cost':>10}  {'kind':<5} {'motif':>5}  lines")
        for t in d["transition_table"]:
            motif = "-" if t["motif"] == -1 else str(t["motif"])
            out.append(f"  {t['from']:>7} {t['to']:>7} {t['cost']:>10.4g}  {t['kind']:<5} {motif:>5}  {len(t['lines'])}")
    return "\n".join(out)
