"""Load the GLSL files of ``peopletex.shaders`` and build moderngl programs from them.

Shaders are files (``shaders/*.vert``, ``*.frag``, ``*.glsl``), read with
:mod:`importlib.resources` and cached. Before compiling, each stage is
preprocessed:

- the first line must be a ``#version`` directive of a version this loader
  knows (330 core or later core); it stays the first line;
- ``#define NAME VALUE`` lines are injected after it, then a ``#line``
  directive so the driver's line numbers are the file's own;
- ``#include "name.glsl"`` lines are replaced by that file (once per stage;
  nested includes are allowed), each with its own ``#line L N`` so the
  driver reports the included file's own lines under source-string number N.

A compile or link failure raises :class:`peopletex.ShaderError` whose message
names the file and line (``batch.frag:12: error: ...``), from the driver's
log in any of the usual formats (Mesa ``0:12(5):``, NVIDIA ``0(12) :``,
AMD/Intel ``ERROR: 0:12:``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources

from ..errors import ShaderError

#: ``#version`` values accepted (GLSL core profiles from 3.30 on).
SUPPORTED_VERSIONS = (330, 400, 410, 420, 430, 440, 450, 460)

_VERSION_RE = re.compile(r"^\s*#\s*version\s+(\d+)(?:\s+(\w+))?\s*$")
_INCLUDE_RE = re.compile(r'^\s*#\s*include\s+"([^"]+)"\s*$')
_DEFINE_NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
# One log line -> (source string number, line number, message).
_LOG_PATTERNS = (
    re.compile(r"^\s*(\d+):(\d+)\(\d+\):\s*(.*)$"),  # Mesa: 0:12(5): error: ...
    re.compile(r"^\s*(\d+)\((\d+)\)\s*:\s*(.*)$"),  # NVIDIA: 0(12) : error C0000: ...
    re.compile(r"^\s*(?:ERROR|WARNING):\s*(\d+):(\d+):\s*(.*)$"),  # AMD, Intel (Windows)
)


@dataclass(frozen=True, slots=True)
class ShaderSource:
    """One shader file's text and the name used for it in error messages."""

    name: str
    text: str


@lru_cache(maxsize=None)
def read_shader(name: str) -> ShaderSource:
    """The text of ``shaders/<name>``, read once with importlib.resources.

    Raises
    ------
    ShaderError
        No such file in the package.
    """
    try:
        text = resources.files("peopletex.shaders").joinpath(name).read_text(encoding="utf-8")
    except (FileNotFoundError, IsADirectoryError, NotADirectoryError):
        raise ShaderError(
            f"{name}: no such shader file in peopletex/shaders; "
            "check the name or reinstall the package (shaders ship as package data)"
        ) from None
    return ShaderSource(name, text)


def _resolve(source) -> ShaderSource:
    return source if isinstance(source, ShaderSource) else read_shader(source)


def _format_define(name: str, value) -> str:
    if not _DEFINE_NAME_RE.match(str(name)):
        raise ShaderError(f"#define name {name!r} is not a GLSL identifier")
    if value is True or value is None:
        return f"#define {name}"
    if value is False:
        return ""
    text = repr(value) if isinstance(value, float) else str(value)
    if "\n" in text:
        raise ShaderError(f"#define {name}: the value must be on one line")
    return f"#define {name} {text}"


def preprocess(source, defines=None, include=None) -> tuple[str, tuple[str, ...]]:
    """Prepare one stage for the driver.

    Parameters
    ----------
    source : str or ShaderSource
        A file name in ``peopletex.shaders`` or a source with its own name
        (tests pass deliberately broken ones this way).
    defines : mapping, optional
        ``{name: value}`` injected as ``#define name value`` after
        ``#version`` (True or None: ``#define name``; False: left out).
    include : callable, optional
        ``name -> ShaderSource`` for ``#include``; :func:`read_shader` by default.

    Returns
    -------
    text : str
        The source to hand to the driver.
    files : tuple of str
        File name of each source-string number used in ``#line``
        directives (0 is ``source`` itself).

    Raises
    ------
    ShaderError
        Missing or unsupported ``#version``, bad define, unknown or
        circular include.
    """
    src = _resolve(source)
    include = include or read_shader
    lines = src.text.splitlines()
    first = 0
    while first < len(lines) and not lines[first].strip():
        first += 1
    match = _VERSION_RE.match(lines[first]) if first < len(lines) else None
    if match is None:
        raise ShaderError(
            f"{src.name}:{first + 1}: the first line must be a #version directive, "
            f"e.g. '#version 330 core'"
        )
    version, profile = int(match.group(1)), match.group(2)
    if version not in SUPPORTED_VERSIONS or (profile not in (None, "core")):
        raise ShaderError(
            f"{src.name}:{first + 1}: unsupported '{lines[first].strip()}'; "
            f"use one of {', '.join(str(v) for v in SUPPORTED_VERSIONS)} with the core profile"
        )
    files = [src.name]
    out = [lines[first].strip()]
    for name, value in (defines or {}).items():
        line = _format_define(name, value)
        if line:
            out.append(line)
    out.append(f"#line {first + 2} 0")

    def expand(body, start_line, number, stack):
        for offset, line in enumerate(body):
            inc = _INCLUDE_RE.match(line)
            if inc is None:
                out.append(line)
                continue
            target = inc.group(1)
            here = f"{files[number]}:{start_line + offset}"
            if target in stack:
                raise ShaderError(f"{here}: circular #include of {target!r}")
            if target in files:  # included once per stage
                out.append("")
                continue
            inc_src = include(target)
            files.append(inc_src.name)
            inc_number = len(files) - 1
            inc_lines = inc_src.text.splitlines()
            if inc_lines and _VERSION_RE.match(inc_lines[0]):
                raise ShaderError(f"{inc_src.name}:1: an included file must not have a #version line")
            out.append(f"#line 1 {inc_number}")
            expand(inc_lines, 1, inc_number, stack | {target})
            out.append(f"#line {start_line + offset + 1} {number}")

    expand(lines[first + 1:], first + 2, 0, frozenset({src.name}))
    return "\n".join(out) + "\n", tuple(files)


def _parse_log(log: str, files: tuple[str, ...], stage_file: str) -> list[str]:
    """Driver log -> ``file:line: message`` lines (lines that match no format kept as they are)."""
    messages = []
    for raw in log.splitlines():
        raw = raw.strip()
        if not raw or set(raw) <= {"="}:
            continue
        for pattern in _LOG_PATTERNS:
            m = pattern.match(raw)
            if m:
                number, line, text = int(m.group(1)), int(m.group(2)), m.group(3).strip()
                name = files[number] if 0 <= number < len(files) else stage_file
                messages.append(f"{name}:{line}: {text}")
                break
        else:
            messages.append(raw)
    return messages


_STAGES = (
    ("vertex_shader", "vertex shader"),
    ("fragment_shader", "fragment shader"),
    ("geometry_shader", "geometry shader"),
)


def create_program(ctx, vertex, fragment, defines=None, geometry=None, include=None):
    """Compile and link a program from shader files (or named sources).

    Parameters
    ----------
    ctx : moderngl.Context
    vertex, fragment : str or ShaderSource
        File names in ``peopletex.shaders``, or sources with a name.
    defines : mapping, optional
        Injected into every stage (see :func:`preprocess`).
    geometry : str or ShaderSource, optional
    include : callable, optional
        Resolver for ``#include`` (see :func:`preprocess`).

    Returns
    -------
    moderngl.Program

    Raises
    ------
    ShaderError
        A stage did not preprocess, compile or link; the message names the
        file and line of each error the driver reported.
    """
    import moderngl

    stages = {"vertex_shader": vertex, "fragment_shader": fragment}
    if geometry is not None:
        stages["geometry_shader"] = geometry
    prepared = {}
    for key, source in stages.items():
        src = _resolve(source)
        prepared[key] = (src.name,) + preprocess(src, defines, include)
    try:
        return ctx.program(**{key: text for key, (_, text, _) in prepared.items()})
    except moderngl.Error as exc:
        raise _shader_error(str(exc), prepared) from None


def _shader_error(msg: str, prepared: dict) -> ShaderError:
    """moderngl's error text -> a ShaderError naming file and line.

    moderngl's text is ``GLSL Compiler failed`` (or ``Linker``), a blank
    line, the stage key (``fragment_shader``) or ``Program`` underlined with
    ``=``, then the driver's log.
    """
    head, _, rest = msg.partition("\n")
    body = [line for line in rest.splitlines() if line.strip()]
    stage = body[0].strip() if body else ""
    log = "\n".join(line for line in body[1:] if not set(line.strip()) <= {"="})
    if "Compiler" in head and stage in prepared:
        name, _, files = prepared[stage]
        label = dict(_STAGES)[stage]
        details = _parse_log(log, files, name) or [log.strip() or head]
        return ShaderError(f"{name}: {label} failed to compile:\n  " + "\n  ".join(details))
    names = " + ".join(name for name, _, _ in prepared.values())
    details = [line.strip() for line in log.splitlines() if line.strip()] or [msg.strip()]
    return ShaderError(f"{names}: program failed to link:\n  " + "\n  ".join(details))


class ProgramCache:
    """Programs of one context, built on first use and kept by (files, defines).

    Programs are never compiled eagerly or into a global context: each
    :class:`~peopletex.runtime.renderer.Renderer` owns one cache for its
    context and releases it with itself.
    """

    def __init__(self, ctx):
        self.ctx = ctx
        self._programs = {}

    def get(self, vertex: str, fragment: str, defines=None):
        """The linked program for these files and defines (see :func:`create_program`)."""
        key = (vertex, fragment, tuple(sorted((defines or {}).items())))
        prog = self._programs.get(key)
        if prog is None:
            prog = create_program(self.ctx, vertex, fragment, defines)
            self._programs[key] = prog
        return prog

    def release(self) -> None:
        for prog in self._programs.values():
            prog.release()
        self._programs.clear()
