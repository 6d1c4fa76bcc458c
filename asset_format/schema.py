"""The header schema: the one validator the writer and the reader both run.

:func:`_validate` checks a header (as given to ``AssetWriter.finish`` or as
decoded from a file) and returns it in canonical form, so a file the writer
accepts is a file the reader accepts.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..errors import AssetError
from .values import (
    MAX_DEPTH,
    MAX_FPS,
    MAX_FRAME_SIDE,
    FLOW_CODE_MAX,
    LINE_BONE,
    LINE_EDGES,
    LINE_IDS,
    MIN_FPS,
    POSE_LANDMARKS,
    Action,
    Motif,
    MorphFlows,
    Placement,
    PoseTrack,
    Transition,
    TransitionKind,
)

_TRANSITION_KINDS = tuple(k.value for k in TransitionKind)  # as the file stores them
_KIND_OF = {k.value: k for k in TransitionKind}  # a stored kind -> its TransitionKind
_MIRROR = TransitionKind.MIRROR  # (an enum member read from its class costs an attribute lookup each time)
_USER_FIELDS = (
    "fps",
    "source_size",
    "source_start",
    "placement",
    "anchors",
    "features",
    "pose",
    "root_motion",
    "motifs",
    "actions",
    "transitions",
    "morph_flows",
    "graph",
    "bake",
)
_REQUIRED_FIELDS = ("fps", "source_size", "placement")
_STORED_FIELDS = _USER_FIELDS + ("frame_count", "encoding", "quality", "data_size", "index", "writer")
_BLOB_DTYPES = ("|u1", "|i1", "<i4", "<u4", "<u8", "<f2", "<f4")
_INT32_MAX = (1 << 31) - 1

MAX_POSITION = 1 << 24
"""How far from the source frame's origin, in source pixels, any position may lie (each of x and y,
either sign): placements (both corners), anchors, the box and centroid features, pose landmarks and
morph lines. float32 holds every whole number up to 2**24 exactly, and the renderer's arithmetic on
such positions (differences, a scale, squared distances: at most about 2**52) stays far inside
float32's range (about 2**128), so every valid asset draws with finite screen positions."""
POSE_PRESENCE = 0.5
"""A frame whose ``pose.presence`` is under this has no pose (its landmarks NaN): the baker's
threshold (``bake.pose.PRESENCE``)."""
_POSITION_FEATURES = ("bbox_x", "bbox_y", "bbox_w", "bbox_h", "centroid_x", "centroid_y")
_OUT_OF_RANGE = f"outside the positions allowed, -{MAX_POSITION} to {MAX_POSITION} source pixels (2**24)"


def _beyond(values: np.ndarray) -> np.ndarray:
    """Where ``values`` lie beyond :data:`MAX_POSITION` either side (infinities included; NaN not)."""
    return np.abs(values) > MAX_POSITION


def _position_error(where: str, values: np.ndarray, beyond: np.ndarray, what: str = "") -> AssetError:
    """The error for the first frame (the first axis of ``values``) where ``beyond`` holds."""
    frame = int(np.flatnonzero(beyond.reshape(len(beyond), -1).any(axis=1))[0])
    value = float(np.asarray(values[frame])[np.asarray(beyond[frame])].flat[0])
    text = str(int(value)) if value.is_integer() and abs(value) < 1e18 else f"{value:.9g}"
    return _fail(where, f"frame {frame}{what} holds {text}, {_OUT_OF_RANGE}")


def _fail(where: str, what: str) -> AssetError:
    return AssetError(f"header field {where}: {what}")


def _is_int(v: Any) -> bool:
    t = type(v)
    if t is int:  # most of a header: a plain int is checked without the slower isinstance
        return True
    return isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_))


def _int(v: Any, where: str, lo: int | None = None, hi: int | None = None) -> int:
    if not _is_int(v):
        raise _fail(where, f"expected an integer, got {type(v).__name__}")
    v = int(v)
    if lo is not None and v < lo:
        raise _fail(where, f"{v} is below the minimum {lo}")
    if hi is not None and v > hi:
        raise _fail(where, f"{v} is above the maximum {hi}")
    return v


def _float(v: Any, where: str, positive: bool = False) -> float:
    if not (_is_int(v) or isinstance(v, (float, np.floating))):
        raise _fail(where, f"expected a number, got {type(v).__name__}")
    v = float(v)
    if not math.isfinite(v):
        raise _fail(where, f"{v} is not finite")
    if positive and v <= 0:
        raise _fail(where, f"{v} must be > 0")
    return v


def _str(v: Any, where: str) -> str:
    if not isinstance(v, str) or not v:
        raise _fail(where, f"expected a non-empty string, got {type(v).__name__}")
    return v


def _list(v: Any, where: str) -> list:
    if isinstance(v, np.ndarray):
        return v.tolist()
    if not isinstance(v, (list, tuple)):
        raise _fail(where, f"expected a list, got {type(v).__name__}")
    return list(v)


def _map(v: Any, where: str, allowed: tuple[str, ...], required: tuple[str, ...] = ()) -> Mapping:
    if not isinstance(v, Mapping):
        raise _fail(where, f"expected a map, got {type(v).__name__}")
    for k in v:
        if not isinstance(k, str):
            raise _fail(where, f"key {k!r} is not a string")
        if k not in allowed:
            raise _fail(where, f"unknown key {k!r} (known: {', '.join(allowed)})")
    for k in required:
        if k not in v:
            raise _fail(where, f"missing key {k!r}")
    return v


_BLOB_KEYS = ("dtype", "shape", "bytes")  # a stored numeric array (see _blob)
_TRANSITION_KEYS = ("from", "to", "cost", "motif", "kind", "lines")  # required
_TRANSITION_ALL_KEYS = _TRANSITION_KEYS + ("line_ids",)  # ... and the optional one
_BLOB_KEY_SET, _TRANSITION_KEY_SET = frozenset(_BLOB_KEYS), frozenset(_TRANSITION_KEYS)  # for _transition
_TRANSITION_ID_KEY_SET = frozenset(_TRANSITION_ALL_KEYS)
_EDGE_IDS = frozenset(range(len(LINE_EDGES)))  # the line ids a mirrored join may hold
_BBOX_FEATURES = ("bbox_x", "bbox_y", "bbox_w", "bbox_h")  # what a box edge's line is made from
_SCALARS = frozenset({int, float, str, bytes, bool, type(None)})  # what msgpack gives besides maps and lists


def _check_depth(obj: Any, where: str, string_keys: bool = False) -> None:
    """Reject maps and lists nested deeper than MAX_DEPTH (iteratively, no recursion).

    With ``string_keys``, also maps at any depth whose keys are not all strings. The containers
    are visited a level at a time; plain dicts and lists, nearly all of a header, are told by
    their exact type before the slower abstract checks.
    """
    level, depth = [obj], 0
    while level:
        below = []
        for o in level:
            t = type(o)
            if t is dict or (t is not list and t is not tuple and isinstance(o, Mapping)):
                if string_keys and not all(isinstance(k, str) for k in o):
                    raise _fail(where, "a nested map has a key that is not a string")
                items = o.values()
            elif t is list or t is tuple or isinstance(o, (list, tuple)):
                items = o
            else:
                continue
            if depth >= MAX_DEPTH:
                raise _fail(where, f"nested deeper than {MAX_DEPTH} levels")
            # plain scalars, most of a header, hold nothing: only what may nest is looked into
            below += [x for x in items if type(x) not in _SCALARS]
        level, depth = below, depth + 1


def _blob(arr: np.ndarray) -> dict:
    """A typed binary blob: how numeric arrays are stored in the header."""
    arr = np.ascontiguousarray(arr)
    return {"dtype": arr.dtype.str, "shape": list(arr.shape), "bytes": arr.tobytes()}


def _unblob(v: Any, where: str, dtype: str) -> np.ndarray:
    """Turn a stored blob back into a read-only array, checking dtype and size."""
    b = _map(v, where, _BLOB_KEYS, _BLOB_KEYS)
    dt = b["dtype"]
    if dt not in _BLOB_DTYPES:
        raise _fail(where, f"dtype {dt!r} is not one of {', '.join(_BLOB_DTYPES)}")
    if dt != dtype:
        raise _fail(where, f"dtype {dt!r}, expected {dtype!r}")
    shape = [_int(s, f"{where}.shape", 0, 1 << 40) for s in _list(b["shape"], f"{where}.shape")]
    if not 1 <= len(shape) <= 5:
        raise _fail(where, f"shape {shape} has {len(shape)} dimensions")
    data = b["bytes"]
    if not isinstance(data, (bytes, bytearray)):
        raise _fail(where, f"bytes is {type(data).__name__}, not binary")
    n = math.prod(shape) * np.dtype(dt).itemsize
    if n != len(data):
        raise _fail(where, f"shape {shape} of {dt} needs {n} bytes, blob holds {len(data)}")
    return np.frombuffer(bytes(data), dtype=dt).reshape(shape)


def _array(v: Any, where: str, dtype: str, shape: tuple[int, ...], stored: bool) -> np.ndarray:
    """Check an array field's dtype and shape; return it read-only in ``dtype``.

    ``stored`` is true when reading a file (the value must be a blob of exactly
    ``dtype``); when writing, any array-like of a compatible kind is converted.
    """
    if stored:
        arr = _unblob(v, where, dtype)
    else:
        try:
            arr = np.asarray(v)
        except Exception as exc:  # ragged lists and the like
            raise _fail(where, f"not an array ({exc})") from exc
        want = np.dtype(dtype)
        if arr.size == 0 and arr.dtype.kind == "f" and want.kind == "i":
            arr = arr.astype(want)  # [] comes out as float64
        if want.kind == "i" and arr.dtype.kind not in "iu":
            raise _fail(where, f"expected integers, got dtype {arr.dtype}")
        if want.kind == "f" and arr.dtype.kind not in "iuf":
            raise _fail(where, f"expected numbers, got dtype {arr.dtype}")
        if arr.size == 0 and len(shape) == 2 and arr.ndim == 1:
            arr = arr.reshape(0, shape[1])
        if want.kind == "i" and arr.size and (arr.min() < -(1 << 31) or arr.max() > _INT32_MAX):
            raise _fail(where, "values do not fit in int32")
        arr = np.array(arr, dtype=want, order="C", copy=True)  # never freeze the caller's array
    if arr.shape != shape:
        raise _fail(where, f"shape {arr.shape}, expected {shape}")
    arr.flags.writeable = False
    return arr


def _ranges(v: Any, where: str, n: int) -> list[list[int]]:
    out = []
    for j, r in enumerate(_list(v, where)):
        r = _list(r, f"{where}[{j}]")
        if len(r) != 2:
            raise _fail(f"{where}[{j}]", f"expected [start, end], got {len(r)} values")
        s = _int(r[0], f"{where}[{j}][0]", 0, n)
        e = _int(r[1], f"{where}[{j}][1]", 0, n)
        if not s < e:
            raise _fail(f"{where}[{j}]", f"start {s} must be < end {e} (end exclusive, frames 0..{n})")
        out.append([s, e])
    return out


def _pose(v: Any, n: int, stored: bool, empty: np.ndarray) -> dict:
    """The optional ``pose`` field: landmarks (n, 33, 3) and presence (n,)."""
    p = _map(v, "pose", ("landmarks", "presence"), ("landmarks", "presence"))
    lm = _array(p["landmarks"], "pose.landmarks", "<f4", (n, POSE_LANDMARKS, 3), stored)
    pr = _array(p["presence"], "pose.presence", "<f4", (n,), stored)
    if not (np.isfinite(pr) & (pr >= 0) & (pr <= 1)).all():
        raise _fail("pose.presence", "holds a value that is not a probability in 0..1")
    flat = lm.reshape(n, -1)
    inf = np.isinf(flat)
    if inf.any():
        raise _fail("pose.landmarks", f"frame {int(np.flatnonzero(inf.any(axis=1))[0])} holds an infinite value: "
                                      "only NaN marks a frame without a pose")
    finite = np.isfinite(flat)
    mixed = finite.any(axis=1) & ~finite.all(axis=1)
    if mixed.any():
        raise _fail("pose.landmarks", f"frame {int(np.flatnonzero(mixed)[0])} is partly NaN: a frame has "
                                      "all its landmarks or none")
    found = finite.all(axis=1)
    if (found & empty).any():
        raise _fail("pose.landmarks", f"frame {int(np.flatnonzero(found & empty)[0])} has a pose but no person")
    beyond = _beyond(lm[:, :, :2])
    if beyond.any():
        raise _position_error("pose.landmarks", lm[:, :, :2], beyond, " (x, y)")
    unposed = found & (pr < POSE_PRESENCE)
    if unposed.any():
        i = int(np.flatnonzero(unposed)[0])
        raise _fail("pose.landmarks", f"frame {i} has landmarks but a presence of {float(pr[i]):g}, under "
                    f"{POSE_PRESENCE:g}: a frame without a pose has all its values NaN")
    vis = lm[found, :, 2]
    if vis.size and ((vis < 0) | (vis > 1)).any():
        raise _fail("pose.landmarks", "a visibility lies outside 0..1")
    return {"landmarks": lm, "presence": pr}


MAX_FLOW_GRID = 64
"""The most rows or columns a morph flow's grid may have."""


def _flow_numbers(v: Any, where: str, dtype: str, stored: bool) -> np.ndarray:
    """A flow field's array as stored (a blob of exactly ``dtype``) or as given (any numbers)."""
    if stored:
        return _unblob(v, where, dtype)
    try:
        arr = np.asarray(v)
    except Exception as exc:
        raise _fail(where, f"not an array ({exc})") from exc
    if arr.dtype.kind not in "iuf":
        raise _fail(where, f"expected numbers, got dtype {arr.dtype}")
    return arr


def _flow_grids(f: Mapping, stored: bool) -> tuple[str, np.ndarray, np.ndarray | None]:
    """The flows' grids, as ``grids`` (float16) or as ``codes`` (int8) with their ``scales``
    (float32, one a grid): (the key, the grids or the codes, the scales or None)."""
    if ("grids" in f) == ("codes" in f) or ("codes" in f) != ("scales" in f):
        raise _fail("morph_flows", "holds either grids, or codes with their scales")
    key = "grids" if "grids" in f else "codes"
    where = f"morph_flows.{key}"
    grids = _flow_numbers(f[key], where, "<f2" if key == "grids" else "|i1", stored)
    if grids.ndim != 5 or grids.shape[1] != 2 or grids.shape[4] != 2:
        raise _fail(where, f"shape {grids.shape}, expected (pairs, 2, rows, columns, 2)")
    _, _, gh, gw, _ = grids.shape
    if not (2 <= gh <= MAX_FLOW_GRID and 2 <= gw <= MAX_FLOW_GRID):
        raise _fail(where, f"a grid of {gh}x{gw} cells: each side must be 2 to {MAX_FLOW_GRID}")
    scales = None
    if key == "codes":
        if grids.dtype.kind not in "iu" or (grids.size and (grids.min() < -FLOW_CODE_MAX or grids.max() > FLOW_CODE_MAX)):
            raise _fail(where, f"a code that is not a whole number from -{FLOW_CODE_MAX} to {FLOW_CODE_MAX}")
        scales = _flow_numbers(f["scales"], "morph_flows.scales", "<f4", stored)
        if scales.shape != grids.shape[:2]:
            raise _fail("morph_flows.scales", f"shape {scales.shape}, expected {grids.shape[:2]} (one scale a grid)")
        with np.errstate(invalid="ignore"):
            if not np.isfinite(scales).all() or (scales < 0).any():
                raise _fail("morph_flows.scales", "a scale that is negative or not finite")
            if (scales * FLOW_CODE_MAX > MAX_FRAME_SIDE * 4).any():
                raise _fail("morph_flows.scales", f"a displacement above {MAX_FRAME_SIDE * 4} pixels")
        if not stored:
            grids = _array(grids, where, "|i1", grids.shape, False)
            scales = _array(scales, "morph_flows.scales", "<f4", scales.shape, False)
        return key, grids, scales
    with np.errstate(invalid="ignore"):
        if not np.isfinite(grids).all():
            raise _fail(where, "holds a value that is not finite")
        if (np.abs(grids) > MAX_FRAME_SIDE * 4).any():
            raise _fail(where, f"a displacement above {MAX_FRAME_SIDE * 4} pixels")
    if not stored:
        grids = _array(grids, where, "<f2", grids.shape, False)
    return key, grids, None


def _morph_flows(v: Any, n: int, stored: bool, empty: np.ndarray) -> dict:
    """The optional ``morph_flows`` field: frame pairs, each with a box and two displacement grids
    (stored as float16 ``grids``, or as int8 ``codes`` with a float32 scale a grid)."""
    f = _map(v, "morph_flows", ("pairs", "boxes", "grids", "codes", "scales"), ("pairs", "boxes"))
    key, grids, scales = _flow_grids(f, stored)
    m = grids.shape[0]
    pairs = _array(f["pairs"], "morph_flows.pairs", "<i4", (m, 3), stored)
    boxes = _array(f["boxes"], "morph_flows.boxes", "<f4", (m, 4), stored)
    if m:
        frames = pairs[:, :2]
        if frames.min() < 0 or frames.max() >= n:
            raise _fail("morph_flows.pairs", f"a frame number outside 0..{n - 1}")
        if not np.isin(pairs[:, 2], (0, 1)).all():
            raise _fail("morph_flows.pairs", "a mirror_b value other than 0 or 1")
        if empty[frames].any():
            i = int(np.flatnonzero(empty[frames].any(axis=1))[0])
            raise _fail("morph_flows.pairs", f"pair {i} names a frame without a person")
        if len(np.unique(pairs, axis=0)) != m:
            raise _fail("morph_flows.pairs", "a pair appears twice")
        if not np.isfinite(boxes).all() or (boxes[:, 2] <= boxes[:, 0]).any() or (boxes[:, 3] <= boxes[:, 1]).any():
            raise _fail("morph_flows.boxes", "a box that is not finite or has no area (x1 <= x0 or y1 <= y0)")
        beyond = _beyond(boxes)
        if beyond.any():
            raise _position_error("morph_flows.boxes", boxes, beyond)
    out = {"pairs": pairs, "boxes": boxes, key: grids}
    if scales is not None:
        out["scales"] = scales
    return out


def _range_pairs(v: Any) -> tuple[tuple[int, int], ...] | None:
    """``v`` as (start, end) pairs of integers, or None where it is not a list of such pairs."""
    try:
        pairs = [tuple(r) for r in v]
    except TypeError:
        return None
    if not all(len(p) == 2 and _is_int(p[0]) and _is_int(p[1]) for p in pairs):
        return None
    return tuple((int(s), int(e)) for s, e in pairs)


def _from_value_types(h: Any) -> tuple[Any, dict[int, Any]]:
    """The header given to the writer, its fields given as value types turned into the schema's maps.

    ``motifs`` may hold :class:`Motif`, ``actions`` :class:`Action` and
    ``transitions`` :class:`Transition` values (each alone or among maps),
    ``pose`` may be a :class:`PoseTrack`, and ``placement`` may be a list of
    :class:`Placement` rows, which give the ``anchors`` too. Everything else is
    left as given, for :func:`_validate` to check like any other value.

    Returns the header and, for each action given as an :class:`Action`, its
    occurrences by its place in ``actions``: the file stores only the motif's
    id, so :func:`_validate` checks that they are the motif's.
    """
    if not isinstance(h, Mapping):
        return h, {}
    h = dict(h)
    rows = h.get("placement")
    if isinstance(rows, (list, tuple)) and any(isinstance(r, Placement) for r in rows):
        for j, r in enumerate(rows):
            if not isinstance(r, Placement):
                raise _fail(f"placement[{j}]", f"expected a Placement like the other rows, got {type(r).__name__}")
        if "anchors" in h:
            raise _fail("anchors", "placement is given as Placement rows, which hold the anchors: leave anchors out")
        h["placement"] = [[r.x, r.y, r.w, r.h] for r in rows]
        h["anchors"] = [[r.centroid_x, r.centroid_y, r.feet_x, r.feet_y] for r in rows]
    if isinstance(h.get("pose"), PoseTrack):
        h["pose"] = {"landmarks": h["pose"].landmarks, "presence": h["pose"].presence}
    if isinstance(h.get("morph_flows"), MorphFlows):
        f = h["morph_flows"]
        h["morph_flows"] = ({"pairs": f.pairs, "boxes": f.boxes, "codes": f.codes, "scales": f.scales}
                            if f.codes is not None else {"pairs": f.pairs, "boxes": f.boxes, "grids": f.grids})
    motifs = h.get("motifs")
    if isinstance(motifs, (list, tuple)):
        h["motifs"] = [
            {"id": m.id, "length": m.length, "occurrences": m.occurrences} if isinstance(m, Motif) else m
            for m in motifs
        ]
    action_occurrences: dict[int, Any] = {}
    actions = h.get("actions")
    if isinstance(actions, (list, tuple)):
        plain = []
        for j, a in enumerate(actions):
            if isinstance(a, Action):
                action_occurrences[j] = a.occurrences
                a = {"name": a.name, "motif": a.motif}
            plain.append(a)
        h["actions"] = plain
    transitions = h.get("transitions")
    if isinstance(transitions, (list, tuple)):
        h["transitions"] = [
            {"from": t.src, "to": t.dst, "cost": t.cost, "motif": t.motif, "kind": t.kind, "lines": t.lines,
             **({} if t.line_ids is None else {"line_ids": t.line_ids})}
            if isinstance(t, Transition) else t
            for t in transitions
        ]
    return h, action_occurrences


def _transition(t: Any, j: int, n: int, ids: set, stored: bool, memo: dict) -> dict:
    """``transitions[j]`` in canonical form, or an error that says what is wrong with it.

    Each field is checked once, in the order the errors are given: the keys, ``motif``,
    ``kind``, ``lines`` (a blob or array of shape (L, 8), all finite), ``from``, ``to``,
    ``cost``, the lines' positions and the optional ``line_ids``. A field of the exact type a
    bake or a file gives (a plain int, a float, a float32 blob or array) is taken after a few
    comparisons here; anything else goes to the field's general checker (:func:`_int`,
    :func:`_float`, :func:`_lines`, :func:`_transition_line_ids`), which accepts what it accepts (an int
    cost, listed lines) and words the error. ``stored``: the lines (and line ids) are a file's
    blobs; else arrays or lists, copied, so the caller's are never frozen. ``memo`` keeps the
    stored line ids already found right, by their bytes and whether the join is mirrored (a
    header holds few distinct ones), and gives the same read-only array for each again.
    """
    if type(t) is not dict or (t.keys() != _TRANSITION_ID_KEY_SET and t.keys() != _TRANSITION_KEY_SET):
        t = _map(t, f"transitions[{j}]", _TRANSITION_ALL_KEYS, _TRANSITION_KEYS)
    src, dst, cost, motif, kind, lines = t["from"], t["to"], t["cost"], t["motif"], t["kind"], t["lines"]
    if not (type(motif) is int and (motif == -1 or motif in ids)):
        motif = _int(motif, f"transitions[{j}].motif", -1, _INT32_MAX)
        if motif != -1 and motif not in ids:
            raise _fail(f"transitions[{j}].motif", f"motif {motif} is not in motifs (use -1 for none)")
    kind = _KIND_OF.get(kind) if isinstance(kind, str) else None
    if kind is None:
        raise _fail(f"transitions[{j}].kind", f"{t['kind']!r} is not one of {_TRANSITION_KINDS}")
    if stored:
        shape = lines["shape"] if type(lines) is dict and lines.keys() == _BLOB_KEY_SET else None
        if (type(shape) is list and len(shape) == 2 and lines["dtype"] == "<f4" and type(shape[0]) is int
                and shape[1] == 8 and type(shape[1]) is int and type(lines["bytes"]) is bytes
                and len(lines["bytes"]) == 32 * shape[0]):  # the usual blob
            lines = np.frombuffer(lines["bytes"], "<f4").reshape(shape[0], 8)
        else:
            lines = _lines(lines, j, stored)
    elif type(lines) is np.ndarray and lines.dtype == np.float32 and lines.ndim == 2 and lines.shape[1] == 8:
        lines = lines.copy()  # the baker's
        lines.flags.writeable = False
    else:
        lines = _lines(lines, j, stored)
    # finite and within the bounds at once (a NaN fails the comparison); which, is told below
    outside = lines.size and not np.abs(lines).max() <= MAX_POSITION
    if outside and not np.isfinite(lines).all():
        raise _fail(f"transitions[{j}].lines", "holds a non-finite value")
    if not (type(src) is int and 0 <= src < n):
        src = _int(src, f"transitions[{j}].from", 0, n - 1)
    if not (type(dst) is int and 0 <= dst < n):
        dst = _int(dst, f"transitions[{j}].to", 0, n - 1)
    if not (type(cost) is float and math.isfinite(cost)):
        cost = _float(cost, f"transitions[{j}].cost")
    if outside:
        row, col = (int(v[0]) for v in np.nonzero(_beyond(lines)))
        raise _fail(f"transitions[{j}].lines", f"line {row}, in frame {src if col < 4 else dst}, holds "
                    f"{float(lines[row, col]):.9g}, {_OUT_OF_RANGE}")
    out = {"from": src, "to": dst, "cost": cost, "motif": motif, "kind": kind, "lines": lines}
    if "line_ids" in t:
        out["line_ids"] = _transition_line_ids(t["line_ids"], j, len(lines), kind, stored, memo)
    return out


def _transition_line_ids(v: Any, j: int, count: int, kind: TransitionKind, stored: bool, memo: dict) -> np.ndarray:
    """``transitions[j].line_ids``: the usual blob or baked array taken after a few comparisons
    (a stored one kept in ``memo``), anything else checked by :func:`_line_ids`."""
    allowed = _EDGE_IDS if kind is _MIRROR else LINE_IDS
    key = None
    if stored:
        shape = v["shape"] if type(v) is dict and v.keys() == _BLOB_KEY_SET else None
        if (type(shape) is list and len(shape) == 1 and v["dtype"] == "<i4" and type(shape[0]) is int
                and shape[0] == count and type(v["bytes"]) is bytes and len(v["bytes"]) == 4 * count):
            key = (v["bytes"], allowed is _EDGE_IDS)
            got = memo.get(key)
            if got is not None:
                return got
            got = np.frombuffer(v["bytes"], "<i4")
    elif type(v) is np.ndarray and v.dtype == np.int32 and v.shape == (count,):
        got = v.copy()
        got.flags.writeable = False
        key = ()
    if key is not None:
        codes = got.tolist()
        if not (allowed.issuperset(codes) and len(set(codes)) == count):
            key = None
    if key is None:
        return _line_ids(v, f"transitions[{j}].line_ids", count, kind, stored)
    if stored:
        memo[key] = got
    return got


def _lines(v: Any, j: int, stored: bool) -> np.ndarray:
    """A transition's ``lines`` given otherwise than as a bake or a file gives them: a read-only
    float32 (L, 8) array (its values not yet checked), or the error that says why not."""
    where = f"transitions[{j}].lines"
    if stored:
        lines = _unblob(v, where, "<f4")  # a fresh read-only array: only its shape is left to check
        lshape = (lines.shape[0], 8) if lines.ndim == 2 else (-1, 8)
        if lines.shape != lshape:
            raise _fail(where, f"shape {lines.shape}, expected {lshape}")
        return lines
    try:
        lines = np.asarray(v, dtype=np.float32)
    except Exception as exc:
        raise _fail(where, f"not an (L, 8) array of numbers ({exc})") from exc
    if lines.size == 0:
        lines = lines.reshape(0, 8)
    lshape = (lines.shape[0], 8) if lines.ndim == 2 else (-1, 8)
    return _array(lines, where, "<f4", lshape, False)


def _transitions(v: Any, n: int, ids: set, stored: bool) -> list[dict]:
    """The ``transitions`` field: each one by :func:`_transition`."""
    memo: dict = {}
    return [_transition(t, j, n, ids, stored, memo) for j, t in enumerate(_list(v, "transitions"))]


def _line_ids(v: Any, where: str, count: int, kind: TransitionKind, stored: bool) -> np.ndarray:
    """A transition's optional ``line_ids``: one id of :data:`LINE_IDS` per line, each once, box
    edges only for a mirrored join; a read-only int32 (count,) array."""
    if stored:
        ids = _unblob(v, where, "<i4")
    else:
        try:
            arr = np.asarray(v)
        except Exception as exc:  # ragged lists and the like
            raise _fail(where, f"not a list of integers ({exc})") from exc
        ids = _array(arr, where, "<i4", arr.shape, False)
    if ids.shape != (count,):
        raise _fail(where, f"shape {ids.shape}: expected one id per line, ({count},)")
    codes = ids.tolist()
    for c in codes:
        if c not in LINE_IDS:
            raise _fail(where, f"{c} is not a line id (0 to {len(LINE_EDGES) - 1}: the box's "
                        f"{', '.join(LINE_EDGES)} edge; {LINE_BONE} to {max(LINE_IDS)}: a bone)")
        if kind is _MIRROR and c not in _EDGE_IDS:
            raise _fail(where, f"{c} is a bone: a mirrored join's lines are box edges only "
                        f"(0 to {len(LINE_EDGES) - 1})")
    if len(set(codes)) != count:
        raise _fail(where, f"line id {next(c for c in codes if codes.count(c) > 1)} appears twice")
    return ids


def _check_line_sources(trans: list[dict], out: dict) -> None:
    """Line ids name what the runtime takes each line from in other frames: a box edge needs the
    ``bbox_*`` features, a bone the ``pose``."""
    missing = [k for k in _BBOX_FEATURES if k not in out["features"]]
    posed = "pose" in out
    if not missing and posed:
        return
    seen = set()  # the quick check gives one array for each distinct set of ids: each is looked at once
    for j, t in enumerate(trans):
        ids = t.get("line_ids")
        if ids is None or id(ids) in seen:
            continue
        seen.add(id(ids))
        for c in ids.tolist():
            if c < LINE_BONE and missing:
                raise _fail(f"transitions[{j}].line_ids", f"{c} is the box's {LINE_EDGES[c]} edge, but "
                            f"features has no {missing[0]!r} (a box edge's line is made from the bbox features)")
            if c >= LINE_BONE and not posed:
                raise _fail(f"transitions[{j}].line_ids", f"{c} is a bone, but the header has no pose "
                            "(a bone's line is made from its landmarks)")


def _fps(v: Any) -> float:
    fps = _float(v, "fps", positive=True)
    if not MIN_FPS <= fps <= MAX_FPS:
        raise _fail("fps", f"{fps:g} is outside {MIN_FPS:g} to {MAX_FPS:g} frames a second")
    return fps


def _source_size(v: Any) -> list[int]:
    ss = _list(v, "source_size")
    if len(ss) != 2:
        raise _fail("source_size", f"expected [width, height], got {len(ss)} values")
    return [_int(ss[0], "source_size[0]", 1, _INT32_MAX), _int(ss[1], "source_size[1]", 1, _INT32_MAX)]


def _placement(v: Any, n: int, stored: bool) -> np.ndarray:
    """Each frame's crop ``x, y, w, h``: sizes 0 to MAX_FRAME_SIDE (both 0 or neither), corners in bounds."""
    pl = _array(v, "placement", "<i4", (n, 4), stored)
    w, hh = pl[:, 2], pl[:, 3]
    if (w < 0).any() or (hh < 0).any():
        raise _fail("placement", f"negative crop size at frame {int(np.flatnonzero((w < 0) | (hh < 0))[0])}")
    if ((w > MAX_FRAME_SIDE) | (hh > MAX_FRAME_SIDE)).any():
        raise _fail("placement", f"crop side above {MAX_FRAME_SIDE} pixels")
    bad = (w == 0) != (hh == 0)
    if bad.any():
        raise _fail("placement", f"frame {int(np.flatnonzero(bad)[0])} has one side 0 and the other not")
    corners = np.concatenate([pl[:, :2], pl[:, :2].astype(np.int64) + pl[:, 2:]], axis=1)
    beyond = _beyond(corners)
    if beyond.any():
        raise _position_error("placement", corners, beyond, " (the crop's x, y, x + w, y + h)")
    return pl


def _anchors(h: Mapping, pl: np.ndarray, n: int, stored: bool, empty: np.ndarray) -> np.ndarray:
    """The optional ``anchors`` (centroid and feet per frame), or those of each crop where not given."""
    if "anchors" in h:
        an = _array(h["anchors"], "anchors", "<f4", (n, 4), stored)
    else:  # centroid at the crop centre, feet at its bottom centre
        an = np.empty((n, 4), np.float32)
        an[:, 0] = pl[:, 0] + pl[:, 2] / 2
        an[:, 1] = pl[:, 1] + pl[:, 3] / 2
        an[:, 2] = an[:, 0]
        an[:, 3] = pl[:, 1] + pl[:, 3]
        an.flags.writeable = False
    nonfinite = ~np.isfinite(an).all(axis=1) & ~empty
    if nonfinite.any():
        raise _fail("anchors", f"frame {int(np.flatnonzero(nonfinite)[0])} has a non-finite anchor")
    beyond = _beyond(an)  # on an empty frame too: there an anchor is NaN or a position
    if beyond.any():
        raise _position_error("anchors", an, beyond)
    return an


def _features(feats: Any, n: int, stored: bool) -> dict[str, np.ndarray]:
    """The per-frame features, name to float32 (n,); the box and centroid ones in bounds."""
    if not isinstance(feats, Mapping):
        raise _fail("features", f"expected a map of name to array, got {type(feats).__name__}")
    out = {_str(k, "features key"): _array(v, f"features[{k!r}]", "<f4", (n,), stored) for k, v in feats.items()}
    for k in _POSITION_FEATURES:  # positions (NaN where undefined)
        if k in out:
            beyond = _beyond(out[k])
            if beyond.any():
                raise _position_error(f"features[{k!r}]", out[k], beyond)
    return out


def _root_motion(v: Any, n: int, stored: bool, empty: np.ndarray) -> np.ndarray:
    """The optional ``root_motion``: the feet's finite displacement into each frame, 0 on one without a person."""
    rm = _array(v, "root_motion", "<f4", (n, 2), stored)
    if not np.isfinite(rm).all():
        raise _fail("root_motion", f"frame {int(np.flatnonzero(~np.isfinite(rm).all(axis=1))[0])} "
                    "has a non-finite displacement")
    if (np.abs(rm) > MAX_FRAME_SIDE * 4).any():
        raise _fail("root_motion", f"a displacement above {MAX_FRAME_SIDE * 4} pixels in one frame")
    moved = empty & (rm != 0).any(axis=1)
    if moved.any():
        i = int(np.flatnonzero(moved)[0])
        raise _fail("root_motion", f"frame {i} has no person (a 0x0 crop) but a displacement of "
                    f"({float(rm[i, 0]):g}, {float(rm[i, 1]):g}): a frame without a person has 0")
    return rm


def _motifs(v: Any, n: int) -> list[dict]:
    motifs, ids = [], set()
    for j, m in enumerate(_list(v, "motifs")):
        where = f"motifs[{j}]"
        m = _map(m, where, ("id", "length", "occurrences"), ("id", "length", "occurrences"))
        mid = _int(m["id"], f"{where}.id", 0, _INT32_MAX)
        if mid in ids:
            raise _fail(f"{where}.id", f"motif id {mid} appears twice")
        ids.add(mid)
        motifs.append(
            {
                "id": mid,
                "length": _int(m["length"], f"{where}.length", 1, max(n, 1)),
                "occurrences": _ranges(m["occurrences"], f"{where}.occurrences", n),
            }
        )
    return motifs


def _actions(v: Any, motifs: list[dict], action_occurrences: dict[int, Any]) -> list[dict]:
    """The action alphabet: unique names, each a motif's (``action_occurrences``: those given
    as :class:`Action` values, whose occurrences must be the motif's)."""
    ids = {m["id"] for m in motifs}
    actions, names = [], set()
    for j, a in enumerate(_list(v, "actions")):
        where = f"actions[{j}]"
        a = _map(a, where, ("name", "motif"), ("name", "motif"))
        name = _str(a["name"], f"{where}.name")
        if name in names:
            raise _fail(f"{where}.name", f"action {name!r} appears twice")
        names.add(name)
        mid = _int(a["motif"], f"{where}.motif", 0, _INT32_MAX)
        if mid not in ids:
            raise _fail(f"{where}.motif", f"motif {mid} is not in motifs")
        if j in action_occurrences:
            occurrences = next(tuple(map(tuple, m["occurrences"])) for m in motifs if m["id"] == mid)
            if _range_pairs(action_occurrences[j]) != occurrences:
                raise _fail(f"{where}.occurrences", f"are not those of motif {mid} "
                            "(an action occurs where its motif does)")
        actions.append({"name": name, "motif": mid})
    return actions


def _graph(h: Mapping, n: int) -> dict:
    if "graph" in h:
        g = _map(h["graph"], "graph", ("segments",), ("segments",))
        return {"segments": _ranges(g["segments"], "graph.segments", n)}
    return {"segments": [[0, n]] if n else []}


def _bake_settings(bake: Any) -> Mapping:
    if not isinstance(bake, Mapping) or not all(isinstance(k, str) for k in bake):
        raise _fail("bake", "expected a map with string keys")
    _check_depth(bake, "bake", string_keys=True)
    return bake


def _validate(h: Any, n: int, stored: bool) -> dict:
    """Check a header against the schema and return it in canonical form.

    Each field has its checker, called in this order (the first problem found is the one
    reported); the fields a later one depends on (the frames without a person, the motif ids,
    the features and pose a line id needs) are checked first.

    Parameters
    ----------
    h
        The header: the dict given to :meth:`AssetWriter.finish` (``stored``
        false; its value types are first turned into maps by
        :func:`_from_value_types`) or the decoded msgpack map of a file
        (``stored`` true).
    n
        The number of frames.
    stored
        Whether numeric arrays arrive as stored blobs.

    Returns
    -------
    dict
        The user fields with arrays as read-only numpy arrays and every frame
        number checked to lie in ``0 .. n - 1``.
    """
    allowed = _STORED_FIELDS if stored else _USER_FIELDS
    action_occurrences: dict[int, Any] = {}  # of the actions given as Action values
    if not stored:
        h, action_occurrences = _from_value_types(h)
    h = _map(h, "(top level)", allowed, _REQUIRED_FIELDS)
    _check_depth(h, "(top level)")
    out: dict[str, Any] = {}
    out["fps"] = _fps(h["fps"])
    out["source_size"] = _source_size(h["source_size"])
    out["source_start"] = _int(h.get("source_start", 0), "source_start", 0, _INT32_MAX)
    out["placement"] = _placement(h["placement"], n, stored)
    empty = out["placement"][:, 2] == 0  # frames without a person
    out["anchors"] = _anchors(h, out["placement"], n, stored, empty)
    out["features"] = _features(h.get("features", {}), n, stored)
    if "pose" in h:
        out["pose"] = _pose(h["pose"], n, stored, empty)
    if "root_motion" in h:
        out["root_motion"] = _root_motion(h["root_motion"], n, stored, empty)
    out["motifs"] = _motifs(h.get("motifs", []), n)
    out["actions"] = _actions(h.get("actions", []), out["motifs"], action_occurrences)
    out["transitions"] = _transitions(h.get("transitions", []), n, {m["id"] for m in out["motifs"]}, stored)
    _check_line_sources(out["transitions"], out)
    if "morph_flows" in h:
        out["morph_flows"] = _morph_flows(h["morph_flows"], n, stored, empty)
    out["graph"] = _graph(h, n)
    out["bake"] = _bake_settings(h.get("bake", {}))
    return out
