"""The format's constants and the public value types an asset is read into."""

from __future__ import annotations

import struct
from enum import StrEnum
from typing import NamedTuple

import numpy as np

from ..errors import AssetError

MAGIC = b"\x89PTEX\r\n\x1a"
"""First 8 bytes of every asset (a high byte and CR LF catch text-mode copies)."""

FORMAT_VERSION = 1
"""The layout version this package writes; it reads every version up to this one."""

_PREAMBLE = struct.Struct("<8sIII")  # magic, version, header length, header crc32
PREAMBLE_SIZE = _PREAMBLE.size  # 20

MAX_HEADER_BYTES = 1 << 28
"""Largest header accepted (256 MiB; a 9,000-frame header is about 1 MB)."""

# A map or list costs 56 to 64 bytes of memory however small it is in the file (an empty one is
# one byte there). Headers the baker writes hold one per 70 bytes or more (a generated walker's
# asset, 78: its per-frame tables are single blobs, each fork one map with a blob of lines and one
# of line ids, each blob a map and its shape a list); a header with more
# than one per HEADER_BYTES_PER_CONTAINER bytes is refused as it is read, which keeps a hostile
# header's memory within about 8 times its size (a list of nils: 8 bytes a slot).
HEADER_BYTES_PER_CONTAINER = 16
HEADER_CONTAINERS_FREE = 4096  # maps and lists any header may hold, whatever its size

MAX_DEPTH = 12
"""Deepest nesting of maps and lists accepted in a header (the schema needs 6)."""

MAX_FRAME_SIDE = 8192
"""Largest crop width or height accepted, in pixels (bounds what one decode allocates)."""

MAX_DETAIL_LEVEL = 3
"""Frames decode at detail levels 0 (full size) to this: level L is 1/2**L of each side
(``Asset.frame(i, level)``), what a sprite drawn that much smaller needs."""


def is_detail_level(value) -> bool:
    """Whether ``value`` is a detail level: a whole number (not a bool) from 0 to ``MAX_DETAIL_LEVEL``."""
    return not isinstance(value, bool) and isinstance(value, (int, np.integer)) and 0 <= value <= MAX_DETAIL_LEVEL

ENCODINGS = ("jpeg", "webp", "webp_lossless", "png")
"""Frame encodings. ``jpeg`` is JPEG colour plus a zlib-coded alpha plane."""

DEFAULT_ENCODING = "jpeg"
"""Chosen by measured size against decode time: see docs/asset-format.md."""

_DEFAULT_QUALITY = {"jpeg": 90, "webp": 90, "webp_lossless": None, "png": None}
_LOSSY = ("jpeg", "webp")

FEATURE_NAMES = (
    "bbox_x",
    "bbox_y",
    "bbox_w",
    "bbox_h",
    "aspect",
    "area",
    "centroid_x",
    "centroid_y",
)
"""The per-frame features the baker records (section 2.1); others may be added."""

MIN_FPS, MAX_FPS = 0.001, 1000.0
"""The frame rates an asset may have (and ``bake --fps`` accepts): every time product stays finite."""

POSE_LANDMARKS = 33
"""Landmarks per frame in the optional ``pose`` field: MediaPipe's body landmarks, in its order."""

BONES = (
    (11, 13), (13, 15), (12, 14), (14, 16),  # left upper and lower arm, right upper and lower arm
    (23, 25), (25, 27), (24, 26), (26, 28),  # left thigh and shin, right thigh and shin
    (11, 12), (23, 24), (11, 23), (12, 24),  # the shoulders, the hips, the left and right sides of the torso
)
"""The skeleton's bones, as (from, to) pairs of ``pose`` landmarks: a transition's line id
``LINE_BONE + i`` is the line along ``BONES[i]``, from landmark ``from`` to ``to``."""

LINE_EDGES = ("left", "right", "top", "bottom")
"""A transition's line ids 0 to 3: the edges of the person's box (the ``bbox_*`` features). Left
and right run down the box, top and bottom to the right (as the baker draws them)."""

LINE_BONE = 100
"""A transition's line id ``LINE_BONE + i`` is the bone ``BONES[i]``."""

LINE_IDS = frozenset(range(len(LINE_EDGES))) | frozenset(LINE_BONE + i for i in range(len(BONES)))
"""Every valid line id."""


class Motif(NamedTuple):
    """A repeated pattern found in the footage (section 2.2).

    ``occurrences`` are ``(start, end)`` asset frame ranges, end exclusive.
    """

    id: int
    length: int
    occurrences: tuple[tuple[int, int], ...]


class Action(NamedTuple):
    """A letter of the action alphabet: a named motif and where it occurs."""

    name: str
    motif: int
    occurrences: tuple[tuple[int, int], ...]


class TransitionKind(StrEnum):
    """What a transition joins (the ``kind`` a file stores: each member is that string).

    ``FORK``: two occurrences of one motif (its ``motif`` is that motif's id). ``EXIT``: a place
    where playback leaves an occurrence (or a stretch of footage) to the start of an occurrence of
    any motif (``motif`` -1). ``MIRROR``: as an exit, into the mirror image of that start; after
    one the sprite faces the other way.

    A member compares equal to its string (``TransitionKind.FORK == "fork"``), and ``str()`` and
    formatting give the string, so code and files written with the strings read the same.
    """

    FORK = "fork"
    EXIT = "exit"
    MIRROR = "mirror"


TRANSITION_KINDS = tuple(TransitionKind)
"""Every transition kind, in the order the format documents them."""


class Transition(NamedTuple):
    """A jump from asset frame ``src`` to ``dst`` instead of ``src + 1`` (section 3.1).

    ``lines`` is a read-only float32 (L, 8) array of Beier-Neely line pairs
    ``ax0, ay0, ax1, ay1, bx0, by0, bx1, by1``: line a in frame ``src``'s source
    coordinates, line b in frame ``dst``'s (section 3.2).

    ``line_ids`` says what each line is, so that it can be found again in other
    frames: None (an asset baked before line ids), or a read-only int32 (L,)
    array of :data:`LINE_IDS`: 0 to 3 a box edge (:data:`LINE_EDGES`; for a
    ``mirror`` join, line b is the partner edge of frame ``dst``'s mirror
    image: its right edge for the left one), ``LINE_BONE + i`` the bone
    ``BONES[i]``.

    ``kind`` is a :class:`TransitionKind`. The baker makes these values, the writer stores them,
    the reader gives them back and the runtime plays them: one record for a join throughout.
    """

    src: int
    dst: int
    cost: float
    motif: int
    kind: TransitionKind
    lines: np.ndarray
    line_ids: np.ndarray | None = None


class Placement(NamedTuple):
    """Where frame i's crop sits in its source frame, in source pixels."""

    x: int
    y: int
    w: int
    h: int
    centroid_x: float
    centroid_y: float
    feet_x: float
    feet_y: float


class PoseTrack(NamedTuple):
    """The person's 2-D skeleton in every frame (the optional ``pose`` field).

    ``landmarks`` is a read-only float32 (N, 33, 3) array: x and y in source
    pixels and a visibility in [0, 1], for MediaPipe's 33 body landmarks in
    its order (0 nose, 11/12 shoulders, 13/14 elbows, 15/16 wrists, 23/24
    hips, 25/26 knees, 27/28 ankles, ...); all NaN on a frame where no pose
    was found. ``presence`` is the model's pose-presence probability per
    frame (0 where it did not run).
    """

    landmarks: np.ndarray
    presence: np.ndarray

    @property
    def found(self) -> np.ndarray:
        """Bool (N,): frames that have a pose."""
        return np.isfinite(self.landmarks[:, 0, 0])


FLOW_CODE_MAX = 127
"""The largest magnitude of a stored flow code (codes are int8 from -127 to 127)."""


def encode_flow_grids(grids) -> tuple[np.ndarray, np.ndarray]:
    """Flow grids (M, 2, GH, GW, 2) as stored: int8 codes and a float32 scale per grid, (M, 2),
    so that ``codes * scale`` is each grid to within half its scale (the grid's largest
    displacement over :data:`FLOW_CODE_MAX`); a grid of zeros has scale 0."""
    g = np.asarray(grids, np.float32)
    if g.ndim != 5:
        raise ValueError(f"flow grids of shape {g.shape}, expected (pairs, 2, rows, columns, 2)")
    peak = np.abs(g).reshape(g.shape[0], g.shape[1], -1).max(axis=2, initial=0.0)
    scales = (peak / np.float32(FLOW_CODE_MAX)).astype(np.float32)
    safe = np.where(scales > 0, scales, np.float32(1.0))[:, :, None, None, None]
    codes = np.clip(np.rint(g / safe), -FLOW_CODE_MAX, FLOW_CODE_MAX).astype(np.int8)
    return codes, scales


def decode_flow_grids(codes: np.ndarray, scales: np.ndarray) -> np.ndarray:
    """Stored codes and scales back as float16 grids: ``codes * scale``, worked out in float32."""
    c = np.asarray(codes, np.float32)
    return (c * np.asarray(scales, np.float32)[:, :, None, None, None]).astype(np.float16)


class MorphFlows:
    """Dense correspondences for morph steps (the optional ``morph_flows`` field).

    A morph step shows frame ``a`` blending into frame ``b`` (``b`` mirrored about its feet in a
    mirrored join). For some such pairs the baker stores an optical flow both ways, and a morph
    step whose pair has one is drawn with it instead of its lines (docs/asset-format.md,
    ``morph_flows``; the numpy reference is ``tests/reference_flow_morph.py``).

    ``pairs``: read-only int32 (M, 3), each row ``(a, b, mirror_b)`` (``mirror_b`` 0 or 1), each
    pair once. ``boxes``: read-only float32 (M, 4), the grid's box ``(x0, y0, x1, y1)`` in source
    pixels relative to the feet (both frames placed with their feet at the origin, frame b's
    coordinates those of its mirror image where ``mirror_b``). ``grids``: read-only float16
    (M, 2, GH, GW, 2): ``grids[i, 0]`` the displacement from a point of frame a to its partner in
    frame b, ``grids[i, 1]`` from frame b to frame a, in source pixels; cell ``(r, c)`` is centred
    at ``(x0 + (c + 0.5) (x1 - x0) / GW, y0 + (r + 0.5) (y1 - y0) / GH)``, read bilinearly and
    clamped to the edge cells outside.

    A file stores the grids as 8-bit codes (:func:`encode_flow_grids`): ``codes`` read-only int8
    (M, 2, GH, GW, 2) and ``scales`` read-only float32 (M, 2), one a grid, the grid being
    ``codes * scale`` (the two given instead of ``grids``; ``grids`` is then made from them).
    Flows given as ``grids`` alone (an asset written before the codes) have ``codes`` and
    ``scales`` None and are stored as they are.
    """

    __slots__ = ("pairs", "boxes", "grids", "codes", "scales", "_index")

    def __init__(self, pairs: np.ndarray, boxes: np.ndarray, grids: np.ndarray | None = None,
                 codes: np.ndarray | None = None, scales: np.ndarray | None = None):
        if (grids is None) == (codes is None) or (codes is None) != (scales is None):
            raise ValueError("MorphFlows takes grids, or codes with their scales")
        if codes is not None:
            grids = decode_flow_grids(codes, scales)
            grids.flags.writeable = False
        self.pairs = pairs
        self.boxes = boxes
        self.grids = grids
        self.codes = codes
        self.scales = scales
        self._index = {(int(a), int(b), bool(m)): i for i, (a, b, m) in enumerate(pairs.tolist())}

    def __len__(self) -> int:
        return len(self.pairs)

    @property
    def grid_shape(self) -> tuple[int, int]:
        """``(GH, GW)``: rows and columns of every grid."""
        return int(self.grids.shape[2]), int(self.grids.shape[3])

    def find(self, a: int, b: int, mirror_b: bool = False) -> int:
        """The row of pair ``(a, b, mirror_b)``, or -1 where it has no flow."""
        return self._index.get((a, b, bool(mirror_b)), -1)

    def __repr__(self) -> str:
        gh, gw = self.grid_shape
        return f"MorphFlows({len(self)} pairs, grid {gh}x{gw})"


class FrameIndexError(AssetError, IndexError):
    """A frame number outside ``0 .. frame_count - 1``."""


class _ArgumentError(AssetError, ValueError):
    """A bad argument to the writer or the reader (not a bad file)."""

