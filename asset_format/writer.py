"""The writer: frames spooled as they are added, then the asset written atomically."""

from __future__ import annotations

import os
import stat
import tempfile
import weakref
import zlib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import msgpack
import numpy as np

from ..errors import AssetError
from .image_codecs import _decode, encode_frame
from .schema import _blob, _fail, _is_int, _validate
from .values import (
    _DEFAULT_QUALITY,
    _LOSSY,
    _PREAMBLE,
    DEFAULT_ENCODING,
    ENCODINGS,
    FORMAT_VERSION,
    MAGIC,
    MAX_HEADER_BYTES,
    _ArgumentError,
)


def _pack_default(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (Path, os.PathLike)):
        return os.fspath(o)
    raise TypeError(f"cannot store a {type(o).__name__} in an asset header")


def _pack_header(canon: dict, extra: dict) -> bytes:
    """Serialise a canonical header (arrays become typed blobs)."""
    h = dict(extra)
    for k, v in canon.items():
        if k in ("placement", "anchors", "root_motion"):
            v = _blob(v)
        elif k in ("features", "pose", "morph_flows"):  # maps of name to array
            v = {name: _blob(a) for name, a in v.items()}
        elif k == "transitions":
            v = [dict(t, lines=_blob(t["lines"]), **({"line_ids": _blob(t["line_ids"])} if "line_ids" in t else {}))
                 for t in v]
        h[k] = v
    try:
        return msgpack.packb(h, use_bin_type=True, default=_pack_default, strict_types=False)
    except (TypeError, ValueError, OverflowError) as exc:
        raise AssetError(f"header cannot be stored: {exc}; bake settings must be plain numbers, strings, lists and maps") from exc


def _remove_quietly(paths: list[str], files: list) -> None:
    for f in files:
        try:
            f.close()
        except OSError:
            pass
    for p in paths:
        try:
            os.unlink(p)
        except FileNotFoundError:
            pass


def _temp_prefix(path: Path) -> str:
    """Temporary files of a write to ``path`` are named ``NAME.tmp-PID-...``: the writer's process id."""
    return f"{path.name}.tmp-{os.getpid()}-"


def _remove_stale_temps(path: Path) -> None:
    """Remove temporary files a killed writer left beside ``path`` (their process is gone).

    A write killed by SIGKILL cannot clean up after itself; the next write to
    the same path does. Files of a writer whose process still runs are kept.
    """
    prefix = f"{path.name}.tmp-"
    try:
        names = os.listdir(path.parent)
    except OSError:
        return
    for name in names:
        if not name.startswith(prefix):
            continue
        pid_text = name[len(prefix):].split("-", 1)[0]
        if not pid_text.isdigit() or _process_alive(int(pid_text)):
            continue
        try:
            os.unlink(path.parent / name)
        except OSError:
            pass  # gone already, or not ours to remove


def _process_alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError):
        return True  # another user's process, or not a pid: leave its files alone
    return True


def _new_file_mode(path: Path) -> int:
    """The permissions the written file takes: the old file's, or the umask's for a new one."""
    try:
        return stat.S_IMODE(os.stat(path).st_mode)
    except OSError:
        return 0o666 & ~_umask()


def _umask() -> int:
    """The process's umask, read without changing it where the system says (Linux), else set back at once."""
    try:
        with open("/proc/self/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


class AssetWriter:
    """Write an asset atomically, frame by frame.

    Frames are encoded as they are added and spooled to a temporary file beside
    the target, so memory stays bounded however long the footage is.
    :meth:`finish` validates the header, writes the final file under a
    temporary name, fsyncs it, renames it over the target and fsyncs the
    directory. An exception inside the ``with`` block, or leaving it without
    calling :meth:`finish`, removes the temporary files and leaves any previous
    file at ``path`` untouched. Temporary files are named ``NAME.tmp-PID-...``;
    those a killed writer left are removed by the next writer of the same path.
    On POSIX the spool has no name once opened (it is unlinked and read back
    through its descriptor), so a killed bake leaves one only if killed while
    :meth:`finish` writes the final file.
    The file takes the permissions of the one it replaces (the umask's for a
    new file).

    Parameters
    ----------
    path
        The asset file to write (conventionally ``*.ptex``).
    encoding
        One of :data:`ENCODINGS`; None picks :data:`DEFAULT_ENCODING`.
    quality
        1-100 for the lossy encodings (``jpeg``, ``webp``); None picks 90.
        Must be None for the lossless ones.

    Examples
    --------
    >>> with AssetWriter("out.ptex") as w:       # doctest: +SKIP
    ...     for crop in crops:
    ...         w.add_frame(crop)
    ...     w.finish(header)
    """

    def __init__(self, path: str | os.PathLike, encoding: str | None = None, *, quality: int | None = None):
        self.path = Path(path)
        self.encoding = DEFAULT_ENCODING if encoding is None else encoding
        if self.encoding not in ENCODINGS:
            raise _ArgumentError(f"unknown frame encoding {encoding!r}; use one of {', '.join(ENCODINGS)}")
        if quality is None:
            quality = _DEFAULT_QUALITY[self.encoding]
        elif self.encoding not in _LOSSY:
            raise _ArgumentError(f"encoding {self.encoding!r} is lossless and takes no quality; pass quality=None")
        elif not _is_int(quality) or not 1 <= quality <= 100:
            raise _ArgumentError(f"quality must be an integer 1..100, got {quality!r}")
        self.quality = None if quality is None else int(quality)
        parent = self.path.parent
        if not parent.is_dir():
            raise AssetError(f"cannot write {self.path}: directory {parent} does not exist; create it first")
        if self.path.is_dir():
            raise AssetError(f"cannot write {self.path}: it is a directory; give a file name")
        _remove_stale_temps(self.path)
        try:
            fd, self._spool_path = tempfile.mkstemp(prefix=_temp_prefix(self.path), suffix=".frames", dir=parent)
        except OSError as exc:
            raise AssetError(f"cannot write {self.path}: {exc.strerror or exc}") from exc
        self._spool = os.fdopen(fd, "w+b")
        self._paths = [self._spool_path]
        self._files = [self._spool]
        if os.name == "posix":  # the spool is read back through its descriptor: no name a kill could leave
            try:
                os.unlink(self._spool_path)
                self._paths.remove(self._spool_path)
            except OSError:
                pass
        self._cleanup = weakref.finalize(self, _remove_quietly, self._paths, self._files)
        self._index: list[tuple[int, int, int]] = []
        self._sizes: list[tuple[int, int]] = []
        self._offset = 0
        self._done = False

    @property
    def frame_count(self) -> int:
        """Frames added so far."""
        return len(self._index)

    def __enter__(self) -> AssetWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if not self._done:
            self.abort()

    def _check_open(self) -> None:
        if self._done:
            raise AssetError(f"the writer for {self.path} is already finished or aborted; make a new AssetWriter")

    def add_frame(self, rgba: np.ndarray) -> int:
        """Encode one RGBA crop and spool it; return its asset frame index.

        Parameters
        ----------
        rgba
            uint8 array of shape (h, w, 4), RGBA, straight (not premultiplied)
            alpha. A (0, 0, 4) array is an empty frame (no person in view).
        """
        self._check_open()
        chunk, size = encode_frame(self.encoding, self.quality, rgba)
        return self.add_encoded(chunk, size)

    def add_encoded(self, chunk: bytes, size: tuple[int, int]) -> int:
        """Spool one frame already encoded by :func:`encode_frame` with this writer's
        ``encoding`` and ``quality`` (on another process, say); return its index."""
        self._check_open()
        w, h = size
        if not isinstance(chunk, bytes) or (len(chunk) == 0) != (w == 0 or h == 0):
            raise _ArgumentError(f"add_encoded needs the bytes and (w, h) of encode_frame, got "
                                 f"{type(chunk).__name__} of {len(chunk) if isinstance(chunk, bytes) else '?'} "
                                 f"bytes for {size}")
        try:
            self._spool.write(chunk)
        except OSError as exc:
            self.abort()
            raise AssetError(f"cannot write {self.path}: {exc.strerror or exc}") from exc
        self._index.append((self._offset, len(chunk), zlib.crc32(chunk)))
        self._sizes.append((w, h))
        self._offset += len(chunk)
        return len(self._index) - 1

    def read_frame(self, i: int) -> np.ndarray:
        """Frame ``i`` as added, decoded back from the spool: uint8 (h, w, 4) RGBA, straight
        alpha (what the finished asset's ``frame(i)`` will give)."""
        self._check_open()
        if not _is_int(i) or not 0 <= i < len(self._index):
            raise _ArgumentError(f"frame {i!r} is not one of the {len(self._index)} frames added")
        offset, length, _ = self._index[i]
        w, h = self._sizes[i]
        if length == 0:
            return np.zeros((h, w, 4), np.uint8)
        try:
            self._spool.flush()
            chunk = os.pread(self._spool.fileno(), length, offset)
        except OSError as exc:
            raise AssetError(f"cannot read back frame {i} of {self.path}: {exc.strerror or exc}") from exc
        return _decode(self.encoding, chunk, w, h)

    def abort(self) -> None:
        """Drop everything written so far; the target file is left as it was."""
        self._done = True
        self._cleanup()

    def finish(self, header: Mapping) -> Path:
        """Validate ``header``, write the asset and rename it over the target.

        Parameters
        ----------
        header
            The fields listed in docs/asset-format.md (``fps``, ``source_size``,
            ``placement`` required). ``placement`` w, h must equal each added
            frame's crop size. Fields may also be given as the value types the
            reader returns: ``motifs`` as :class:`Motif`, ``actions`` as
            :class:`Action`, ``transitions`` as :class:`Transition`, ``pose``
            as a :class:`PoseTrack`, ``placement`` as :class:`Placement` rows
            (then without ``anchors``, which the rows hold); the file is the
            same as for the maps they stand for.

        Returns
        -------
        Path
            The written file.

        Raises
        ------
        AssetError
            The header is malformed (nothing is written and the writer stays
            open, so a corrected header can be passed), or the file cannot be
            written (the writer is aborted).
        """
        self._check_open()
        n = len(self._index)
        canon = _validate(header, n, stored=False)
        sizes = np.array(self._sizes, dtype=np.int64).reshape(n, 2)
        mismatch = np.flatnonzero((canon["placement"][:, 2:4] != sizes).any(axis=1))
        if mismatch.size:
            i = int(mismatch[0])
            raise _fail(
                "placement",
                f"frame {i} is {sizes[i, 0]}x{sizes[i, 1]} but placement w, h is "
                f"{canon['placement'][i, 2]}x{canon['placement'][i, 3]}",
            )
        from .. import __version__

        index = np.array(self._index, dtype="<u8").reshape(n, 3)
        extra = {
            "frame_count": n,
            "encoding": self.encoding,
            "quality": self.quality,
            "data_size": self._offset,
            "index": _blob(index),
            "writer": f"peopletex {__version__}",
        }
        blob = _pack_header(canon, extra)
        if len(blob) > MAX_HEADER_BYTES:
            raise AssetError(f"header of {len(blob)} bytes is above the {MAX_HEADER_BYTES}-byte limit")
        try:
            self._spool.flush()
            fd, tmp = tempfile.mkstemp(prefix=_temp_prefix(self.path), dir=self.path.parent)
            self._paths.append(tmp)
            os.fchmod(fd, _new_file_mode(self.path))
            out = os.fdopen(fd, "wb")
            self._files.append(out)
            out.write(_PREAMBLE.pack(MAGIC, FORMAT_VERSION, len(blob), zlib.crc32(blob)))
            out.write(blob)
            self._spool.seek(0)
            while buf := self._spool.read(1 << 20):
                out.write(buf)
            out.flush()
            os.fsync(out.fileno())
            out.close()
            os.replace(tmp, self.path)
            self._paths.remove(tmp)
            _fsync_dir(self.path.parent)
        except OSError as exc:
            self.abort()
            raise AssetError(f"cannot write {self.path}: {exc.strerror or exc}") from exc
        except BaseException:
            self.abort()
            raise
        self.abort()  # removes the spool; the target is now in place
        return self.path


def _fsync_dir(d: Path) -> None:
    fd = os.open(d, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
