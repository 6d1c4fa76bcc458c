"""The report's ``index.html``: a summary of the bake and its tables, then every picture with how to read it."""

from __future__ import annotations

import html
from urllib.parse import quote

import numpy as np

from .palette import hex_colour


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def _table(rows, head=None) -> str:
    out = ["<table>"]
    if head:
        out.append("<tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in head) + "</tr>")
    for row in rows:
        out.append("<tr>" + "".join(f"<td>{c}</td>" for c in row) + "</tr>")
    out.append("</table>")
    return "\n".join(out)


def _ranges_text(ranges, most: int = 8) -> str:
    parts = [f"{s}&ndash;{e - 1}" for s, e in ranges[:most]]
    if len(ranges) > most:
        parts.append(f"&hellip; ({len(ranges) - most} more)")
    return ", ".join(parts)


_CSS = """
body{font:14px/1.45 system-ui,sans-serif;margin:2em auto;max-width:1250px;padding:0 1em;color:#222}
h1{font-size:1.5em}h2{font-size:1.15em;margin-top:2em;border-bottom:1px solid #ddd}
table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #ddd;padding:.2em .6em;text-align:left}
th{background:#f3f3f3}img{max-width:100%;border:1px solid #eee}.sw{display:inline-block;width:.9em;
height:.9em;margin-right:.4em;vertical-align:middle}p.how{color:#555;max-width:60em}.warn{color:#a40}
"""


def _summary(result, asset) -> list[tuple[str, str]]:
    """The summary table's rows: (name, HTML)."""
    e = html.escape
    forks = [f for f in result.transitions if f.kind == "fork"]
    exits = [f for f in result.transitions if f.kind == "exit"]
    mirrors = [f for f in result.transitions if f.kind == "mirror"]
    costs = np.array([f.cost for f in result.transitions], np.float64)
    covered = sum(b - a for a, b in result.segments)
    return [
        ("asset", e(str(result.path))),
        ("frames", f"{result.frames} ({result.frames / result.fps:.1f} s at {result.fps:g} fps); "
                   + (f"asset frame i is source frame {asset.source_start} + i" if asset.source_start
                      else "asset frames are source frames")),
        ("source size", f"{asset.source_size[0]} x {asset.source_size[1]}"),
        ("segmentation", e(str(result.segmentation))),
        ("motif length", f"{result.motif_length} frames ({result.motif_length / result.fps:.2f} s)"),
        ("range R", f"{result.range:.4g}"),
        ("actions", str(len(result.actions))),
        ("transitions", f"{len(result.transitions)} ({len(forks)} forks inside motifs, {len(exits)} exits, "
                        f"{len(mirrors)} mirrored joins)"
         + (f"; cost min {costs.min():.3g}, median {np.median(costs):.3g}, max {costs.max():.3g}"
            if len(costs) else "")),
        ("playable", f"{covered} of {result.frames} frames in {len(result.segments)} segment(s): "
                     f"{_ranges_text(result.segments)}"),
        ("unreachable actions", e(", ".join(result.unreachable)) or "none"),
    ]


def _action_rows(result, sheets: dict[str, str]) -> list[tuple]:
    """The action alphabet's rows, one a motif, as HTML cells."""
    e = html.escape
    forks = [f for f in result.transitions if f.kind == "fork"]
    actions = []
    for k, mo in enumerate(result.motifs):
        name = result.actions[k]
        d = [x for (s, _), x in zip(mo.occurrences, mo.distances) if s != mo.center]
        n_forks = sum(1 for f in forks if f.motif == mo.id)
        link = f'<a href="{quote(sheets[name])}">{e(sheets[name])}</a>'
        actions.append((f'<span class="sw" style="background:{hex_colour(k)}"></span>{e(name)}', str(mo.id),
                        str(mo.count), str(mo.length), f"{np.mean(d):.3g}" if d else "&ndash;",
                        str(n_forks), _ranges_text(mo.occurrences), link))
    return actions


#: The report's figures: title, file and how to read it, in the page's order.
_FIGURES = (
    ("Matte check", "mattes.png",
     "The frames the matte check sampled: outside the baked matte the footage is darkened and tinted "
     "red; where the bake used another mode than the learned person matte, that matte's outline is "
     "drawn in cyan and the caption gives the two mattes' IoU. Background inside the sprite, or a "
     "part of the person outside it, shows here first."),
    ("Motif signal", "series.png",
     "The bounding box's aspect ratio (height / width) over the clip, in black; the other channels of "
     "the motif signal faintly (standardized, right axis). Each motif's occurrences are coloured spans, "
     "and the lanes below give one row per action; the occurrence outlined in black is the motif itself. "
     "Hatched grey: frames with no person."),
    ("Motif-transition matrix", "transition_matrix.png",
     "Frame against frame. For every pair of occurrences of one motif, the block of their frames takes "
     "the motif's colour, so a motif shows as an ordered grid of vertical and horizontal repetition "
     "(darker blocks on the diagonal: each occurrence with itself). Points are the transitions at "
     "(to, from): circles fork inside a motif, triangles exit an action; colour is the cost."),
    ("Bounding-box trajectories", "trajectories.png",
     "Each motif's matches overlaid from their first frame: the aspect ratio on the left, the box's "
     "height and width (over the clip's median person height) on the right. Black is the motif itself; "
     "the closer the coloured lines follow it, the tighter the match."),
    ("Mask contact sheet", "masks.png",
     "Evenly spaced frames of the person's matte, numbered by asset frame, framed in the colour of the "
     "action they lie in (light grey: none)."),
)


def index_page(result, asset, sheets: dict[str, str]) -> str:
    """The text of ``index.html`` for a bake, its asset open, and the file names of its action sheets by action."""
    e = html.escape
    summary = _summary(result, asset)
    actions = _action_rows(result, sheets)
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>Bake report: {e(result.path.name)}</title><style>{_CSS}</style></head><body>",
        f"<h1>Bake report: {e(result.path.name)}</h1>",
        _table([(e(a), b) for a, b in summary]),
        "<h2>Action alphabet</h2>",
        _table(actions, ("action", "motif", "occurrences", "frames", "mean distance to the motif",
                         "forks", "occurrences (asset frames)", "contact sheet")),
    ]
    if result.stochastic:
        parts += ["<h2>Stochastic search</h2>",
                  _table([(e(str(k)), e(_fmt(v))) for k, v in result.stochastic.items()])]
        st = result.stochastic
        if "exact_found" in st and "exact_total" in st:
            parts.append(f"<p>The stochastic search found {st['exact_found']} of the exact search's "
                         f"top {st['exact_total']} motifs.</p>")
    timings = [(e(k), f"{v:.3f} s") for k, v in result.timings.items()]
    parts += ["<h2>Timings</h2>", _table(timings, ("stage", "time")) if timings else "<p>none recorded</p>"]
    parts.append("<h2>Warnings</h2>")
    if result.warnings:
        parts.append("<ul>" + "".join(f'<li class="warn">{e(w)}</li>' for w in result.warnings) + "</ul>")
    else:
        parts.append("<p>none</p>")
    for title, src, how in _FIGURES:
        parts += [f"<h2>{e(title)}</h2>", f'<p class="how">{e(how)}</p>',
                  f'<img src="{quote(src)}" alt="{e(title)}">']
    parts += ["<h2>Actions</h2>",
              '<p class="how">A row per occurrence, evenly spaced frames of it left to right, each in its '
              "place in the footage (feet on the ground line of the row), over a checkerboard where the "
              "frame is transparent.</p>"]
    for name in result.actions:
        parts += [f"<h3>{e(name)}</h3>", f'<img src="{quote(sheets[name])}" alt="{e(name)}">']
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"
