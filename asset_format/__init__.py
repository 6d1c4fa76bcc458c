"""The asset file: one baked person, written by the baker and streamed by the runtime.

An asset holds the person's tight RGBA crop for every footage frame, where each
crop sits in the source frame, the per-frame features the motif search used
(section 2.1 of the paper), the motifs and the action alphabet built from them
(section 2.2), and the transition table with its Beier-Neely morph lines
(sections 3.1 and 3.2).

Byte layout (all integers little-endian)::

    offset  size  field
    0       8     MAGIC            b"\\x89PTEX\\r\\n\\x1a"
    8       4     format version   uint32, FORMAT_VERSION
    12      4     header length    uint32, bytes of the msgpack header
    16      4     header CRC-32    uint32, zlib.crc32 of the header bytes
    20      H     header           msgpack map (see docs/asset-format.md)
    20+H    D     frame data       the frame chunks; the header's ``index``
                                   gives each chunk's (offset, length, crc32),
                                   offsets counted from the start of this section

Every field is documented in ``docs/asset-format.md``. The modules:

* :mod:`.values`: the constants of the layout and the public value types
  (:class:`Motif`, :class:`Action`, :class:`Transition`, :class:`Placement`,
  :class:`PoseTrack`, :class:`MorphFlows`);
* :mod:`.image_codecs`: a crop to its chunk's bytes and back, for each encoding;
* :mod:`.schema`: the header schema, the one validator the writer and the
  reader share, so a file the writer accepts is a file the reader accepts;
* :mod:`.writer`: :class:`AssetWriter`, which writes an asset atomically;
* :mod:`.reader`: :func:`load` and :class:`Asset`, with the frame cache and
  read-ahead thread of :mod:`.frame_store`.
"""

from __future__ import annotations

from ..errors import AssetError
from .image_codecs import encode_crop, encode_frame
from .reader import Asset, load
from .values import (
    BONES,
    DEFAULT_ENCODING,
    ENCODINGS,
    FEATURE_NAMES,
    FORMAT_VERSION,
    LINE_BONE,
    LINE_EDGES,
    LINE_IDS,
    MAGIC,
    MAX_DETAIL_LEVEL,
    MAX_FPS,
    MIN_FPS,
    POSE_LANDMARKS,
    PREAMBLE_SIZE,
    Action,
    FrameIndexError,
    Motif,
    MorphFlows,
    Placement,
    PoseTrack,
    Transition,
    TransitionKind,
    encode_flow_grids,
)
from .writer import AssetWriter

__all__ = [
    "MAGIC",
    "FORMAT_VERSION",
    "ENCODINGS",
    "DEFAULT_ENCODING",
    "MAX_DETAIL_LEVEL",
    "FEATURE_NAMES",
    "AssetWriter",
    "Asset",
    "Motif",
    "Action",
    "Transition",
    "TransitionKind",
    "Placement",
    "MorphFlows",
    "PoseTrack",
    "POSE_LANDMARKS",
    "BONES",
    "LINE_EDGES",
    "LINE_BONE",
    "LINE_IDS",
    "MIN_FPS",
    "MAX_FPS",
    "FrameIndexError",
    "load",
    # used by the baker, the tests and the benchmarks
    "AssetError",
    "PREAMBLE_SIZE",
    "encode_frame",
    "encode_crop",
    "encode_flow_grids",
]
