"""The shader loader: files from the package, #version, #define and #line, errors naming file and line."""

from __future__ import annotations

import re

import pytest

import peopletex
from peopletex.runtime import shader_loader as sl
from peopletex.runtime.shader_loader import ShaderSource

VERT = ShaderSource("quad.vert", "#version 330 core\nin vec2 p;\nout vec2 q;\nvoid main() { q = p; gl_Position = vec4(p, 0.0, 1.0); }\n")

BROKEN_FRAG = ShaderSource(
    "broken.frag",
    "#version 330 core\n"            # 1
    "in vec2 q;\n"                   # 2
    "out vec4 colour;\n"             # 3
    "void main() {\n"                # 4
    "    colour = vec4(q, 0.0 1.0);\n"  # 5: missing comma
    "}\n",
)


def names_line(message: str, name: str, line: int) -> bool:
    return re.search(rf"\b{re.escape(name)}:{line}\b", message) is not None


def test_every_package_shader_compiles_and_links(gl):
    from peopletex.runtime.renderer import flat_line_limit

    most = flat_line_limit(gl.info)  # the most pairs a morph reads as flat inputs on this driver
    assert most >= 1  # llvmpipe and every desktop driver hold at least one pair
    cache = sl.ProgramCache(gl)
    try:
        variants = [("blit.vert", "blit.frag", None)]
        for defines in (
            {"FLAT_PAIRS": 0, "STILLS_ONLY": 1},                   # a run of still frames
            {"FLAT_PAIRS": 0, "STILLS_ONLY": 1, "MORPH_SQUARE": 1},
            {"FLAT_PAIRS": 0},                                      # morphs read every pair from the texture
            {"FLAT_PAIRS": 0, "MORPH_SQUARE": 1},
            {"FLAT_PAIRS": 1, "MORPH_SQUARE": 1},
            {"FLAT_PAIRS": most},                                   # the renderer's flat inputs
            {"FLAT_PAIRS": most, "MORPH_SQUARE": 1},
            {"FLAT_PAIRS": 0, "FLOWS": 1, "MORPH_SQUARE": 1},       # morphs with baked flows
            {"FLAT_PAIRS": most, "FLOWS": 1},
        ):
            variants.append(("batch.vert", "batch.frag", defines))
        programs = []
        for vert, frag, defines in variants:
            prog = cache.get(vert, frag, defines)
            assert cache.get(vert, frag, defines) is prog  # cached
            programs.append(prog)
        assert len({id(p) for p in programs}) == len(variants)  # each define set its own program
        # the variants are what their defines say: the stills-only program reads no lines
        stills = cache.get("batch.vert", "batch.frag", {"FLAT_PAIRS": 0, "STILLS_ONLY": 1})
        morphs = cache.get("batch.vert", "batch.frag", {"FLAT_PAIRS": 0})
        flows = cache.get("batch.vert", "batch.frag", {"FLAT_PAIRS": 0, "FLOWS": 1, "MORPH_SQUARE": 1})
        assert stills.get("u_weights", None) is None and morphs.get("u_weights", None) is not None
        assert flows.get("u_flows", None) is not None and morphs.get("u_flows", None) is None
    finally:
        cache.release()


def test_files_are_read_from_the_package():
    src = sl.read_shader("batch.frag")
    assert src.name == "batch.frag" and src.text.startswith("#version 330 core")
    assert sl.read_shader("batch.frag") is src
    with pytest.raises(peopletex.ShaderError, match="nosuch.frag: no such shader file"):
        sl.read_shader("nosuch.frag")


def test_preprocess_keeps_version_first_injects_defines_and_line():
    text, files = sl.preprocess(ShaderSource("x.frag", "#version 330 core\nvoid main() {}\n"), {"MAX_LINES": 8, "FLAG": True, "OFF": False})
    lines = text.splitlines()
    assert lines[0] == "#version 330 core"
    assert lines[1:4] == ["#define MAX_LINES 8", "#define FLAG", "#line 2 0"]
    assert "OFF" not in text
    assert files == ("x.frag",)


def test_includes_get_their_own_source_numbers():
    text, files = sl.preprocess("batch.frag")
    assert files == ("batch.frag", "bilinear.glsl")
    assert "#line 1 1" in text and "vec4 sample_bilinear(" in text
    assert '#include' not in text


@pytest.mark.parametrize("source, fragment", [
    (ShaderSource("nover.frag", "void main() {}\n"), "nover.frag:1: the first line must be a #version"),
    (ShaderSource("old.frag", "#version 120\nvoid main() {}\n"), "old.frag:1: unsupported '#version 120'"),
    (ShaderSource("es.frag", "#version 300 es\nvoid main() {}\n"), "es.frag:1: unsupported"),
])
def test_version_is_checked(source, fragment):
    with pytest.raises(peopletex.ShaderError, match=re.escape(fragment)):
        sl.preprocess(source)


def test_a_compile_error_names_the_file_and_line(gl):
    with pytest.raises(peopletex.ShaderError) as info:
        sl.create_program(gl, VERT, BROKEN_FRAG)
    msg = str(info.value)
    assert msg.startswith("broken.frag: fragment shader failed to compile")
    assert names_line(msg, "broken.frag", 5), msg
    assert gl.error == "GL_NO_ERROR"


def test_line_numbers_survive_injected_defines(gl):
    with pytest.raises(peopletex.ShaderError) as info:
        sl.create_program(gl, VERT, BROKEN_FRAG, defines={"A": 1, "B": 2, "C": 3})
    assert names_line(str(info.value), "broken.frag", 5), str(info.value)


def test_an_error_in_an_included_file_names_that_file(gl):
    lib = ShaderSource("lib.glsl", "float twice(float x) {\n    return 2.0 * x\n}\n")  # line 3: missing ;
    frag = ShaderSource(
        "user.frag",
        '#version 330 core\n#include "lib.glsl"\nout vec4 c;\nvoid main() { c = vec4(twice(1.0)); }\nint oops = ;\n',
    )
    sources = {"lib.glsl": lib}
    with pytest.raises(peopletex.ShaderError) as info:
        sl.create_program(gl, VERT, frag, include=sources.__getitem__)
    msg = str(info.value)
    assert names_line(msg, "lib.glsl", 3), msg
    # after the include, lines are the including file's own again
    fixed = ShaderSource("lib.glsl", lib.text.replace("* x\n", "* x;\n"))
    with pytest.raises(peopletex.ShaderError) as info:
        sl.create_program(gl, VERT, frag, include={"lib.glsl": fixed}.__getitem__)
    assert names_line(str(info.value), "user.frag", 5), str(info.value)


def test_a_vertex_error_names_the_vertex_file(gl):
    bad = ShaderSource("bad.vert", "#version 330 core\nin vec2 p;\nvoid main() {\n    gl_Position = p;\n}\n")
    with pytest.raises(peopletex.ShaderError) as info:
        sl.create_program(gl, bad, "blit.frag")
    msg = str(info.value)
    assert msg.startswith("bad.vert: vertex shader failed to compile") and names_line(msg, "bad.vert", 4), msg


def test_a_link_error_names_both_files(gl):
    frag = ShaderSource("mismatch.frag", "#version 330 core\nin vec3 q;\nout vec4 c;\nvoid main() { c = vec4(q, 1.0); }\n")
    with pytest.raises(peopletex.ShaderError) as info:
        sl.create_program(gl, VERT, frag)
    msg = str(info.value)
    assert "quad.vert + mismatch.frag: program failed to link" in msg and "q" in msg, msg


def test_circular_and_repeated_includes():
    a = ShaderSource("a.glsl", '#include "b.glsl"\n')
    b = ShaderSource("b.glsl", '#include "a.glsl"\n')
    top = ShaderSource("top.frag", '#version 330 core\n#include "a.glsl"\nvoid main() {}\n')
    with pytest.raises(peopletex.ShaderError, match="circular #include"):
        sl.preprocess(top, include={"a.glsl": a, "b.glsl": b}.__getitem__)
    twice = ShaderSource("twice.frag", '#version 330 core\n#include "bilinear.glsl"\n#include "bilinear.glsl"\nvoid main() {}\n')
    text, files = sl.preprocess(twice)
    assert text.count("vec4 sample_bilinear(") == 1 and files == ("twice.frag", "bilinear.glsl")


@pytest.mark.parametrize("log", [
    "0:5(20): error: syntax error, unexpected FLOATCONSTANT",  # Mesa
    "0(5) : error C0000: syntax error, unexpected floating point constant",  # NVIDIA
    "ERROR: 0:5: ',' : syntax error",  # AMD / Intel on Windows
])
def test_driver_log_formats(log):
    (msg,) = sl._parse_log(log, ("broken.frag",), "broken.frag")
    assert msg.startswith("broken.frag:5: ") and "syntax error" in msg
