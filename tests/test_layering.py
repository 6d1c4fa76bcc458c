"""The package's layering, read from the source: who may import whom.

``bake/`` never imports the renderer or anything of ``runtime/``; ``runtime/``
never imports ``bake/``; ``asset_format/`` imports neither; no shipping module
imports the test suite's tools; no package reaches into another package's
underscore names; and no shipping function is over 80 lines.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SHIPPING = ("asset_format", "bake", "cli", "demos", "runtime", "sample_footage", "shaders")
TEST_TOOLS = {"pytest", "hypothesis", "_pytest"}


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(["peopletex", *parts])


def _package_of(path: Path) -> str:
    """The package a file's relative imports start from: itself for an ``__init__.py``."""
    name = _module_name(path)
    return name if path.name == "__init__.py" else name.rpartition(".")[0]


def _imports(path: Path) -> list[tuple[str, list[str], int]]:
    """(absolute module, names imported from it, line) for every import in ``path``."""
    tree = ast.parse(path.read_text(), filename=str(path))
    package = _package_of(path)
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(a.name, [], node.lineno) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            out.append((mod, [a.name for a in node.names], node.lineno))
    return out


def _files(*folders: str) -> list[Path]:
    return sorted(p for f in folders for p in (ROOT / f).rglob("*.py"))


def _forbidden(folder: str, prefixes: tuple[str, ...]) -> list[str]:
    bad = []
    for path in _files(folder):
        for mod, names, line in _imports(path):
            targets = [mod] + [f"{mod}.{n}" for n in names]
            if any(t == p or t.startswith(p + ".") for t in targets for p in prefixes):
                bad.append(f"{path.relative_to(ROOT)}:{line} imports {mod}")
    return bad


def test_the_parser_sees_relative_imports():
    # The checks below are only as good as the import reader: it must resolve a
    # relative import to the module it names.
    got = _imports(ROOT / "bake" / "pipeline.py")
    assert any(mod == "peopletex.asset_format" and "Action" in names for mod, names, _ in got)
    assert any(mod == "peopletex.bake.transitions" for mod, _, _ in got)


def test_bake_never_imports_the_runtime():
    assert _forbidden("bake", ("peopletex.runtime", "moderngl", "glfw")) == []


def test_the_runtime_never_imports_the_baker():
    assert _forbidden("runtime", ("peopletex.bake", "peopletex.sample_footage")) == []


def test_the_asset_format_imports_neither_half():
    assert _forbidden("asset_format", ("peopletex.bake", "peopletex.runtime", "moderngl")) == []


@pytest.mark.parametrize("folder", SHIPPING)
def test_shipping_code_holds_no_test_tools(folder):
    bad = [f"{p.relative_to(ROOT)}:{line} imports {mod}"
           for p in _files(folder) for mod, _, line in _imports(p) if mod.split(".")[0] in TEST_TOOLS]
    assert bad == []


def test_no_package_reaches_into_another_packages_private_names():
    # Modules of one package (the asset format's schema, writer and reader) may
    # share their underscore names; another package takes only public ones.
    bad = []
    for path in [*_files(*SHIPPING), *sorted(ROOT.glob("*.py"))]:
        own = _package_of(path)
        for mod, names, line in _imports(path):
            if mod.startswith("peopletex") and mod.rpartition(".")[0] != own and mod != own:
                bad += [f"{path.relative_to(ROOT)}:{line} takes {mod}.{n}"
                        for n in names if n.startswith("_") and not n.startswith("__")]
    assert bad == []


def test_the_demos_never_import_the_command_line():
    # cli/ imports demos/ for `peopletex demo`; the other way round would be a cycle.
    assert _forbidden("demos", ("peopletex.cli",)) == []


def _package_graph() -> dict[str, set[str]]:
    """Which of the package's parts (top-level packages and modules) import which, lazy imports included."""
    packages = [p for p in ROOT.iterdir() if (p / "__init__.py").is_file() and p.name not in ("tests", "bench")]
    parts = {p.name for p in packages} | {p.stem for p in ROOT.glob("*.py")}
    parts -= {"__init__", "__main__"}
    graph: dict[str, set[str]] = {}
    for part in sorted(parts):
        files = _files(part) if (ROOT / part).is_dir() else [ROOT / f"{part}.py"]
        for path in files:
            for mod, names, _ in _imports(path):
                targets = [mod] + [f"{mod}.{n}" for n in names]
                for t in targets:
                    bits = t.split(".")
                    if bits[0] == "peopletex" and len(bits) > 1 and bits[1] in parts and bits[1] != part:
                        graph.setdefault(part, set()).add(bits[1])
    return graph


def test_the_package_graph_has_no_cycle():
    graph = _package_graph()
    assert {"cli", "demos", "runtime", "bake"} <= set(graph)  # the reader sees the imports at all
    assert "demos" in graph["cli"]
    done: set[str] = set()

    def walk(node: str, path: list[str]) -> None:
        if node in path:
            raise AssertionError("import cycle: " + " -> ".join(path[path.index(node):] + [node]))
        if node in done:
            return
        for nxt in sorted(graph.get(node, ())):
            walk(nxt, path + [node])
        done.add(node)

    for node in sorted(graph):
        walk(node, [])


MAX_FUNCTION_LINES = 80  # a longer function is cut into named steps


def _shipping_functions():
    """(``path:qualified name``, lines from ``def`` to the last line) of every function and method
    of the package outside ``tests/`` and ``bench/``."""
    out = []
    for path in sorted(ROOT.rglob("*.py")):
        rel = path.relative_to(ROOT)
        if rel.parts[0] in ("tests", "bench") or rel.parts[0].startswith("."):
            continue

        def visit(node, prefix):
            for child in ast.iter_child_nodes(node):
                if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    name = prefix + child.name
                    out.append((f"{rel.as_posix()}:{name}", child.end_lineno - child.lineno + 1))
                    visit(child, name + ".")
                elif isinstance(child, ast.ClassDef):
                    visit(child, prefix + child.name + ".")
                else:
                    visit(child, prefix)

        visit(ast.parse(path.read_text(), filename=str(path)), "")
    return out


def test_the_function_reader_measures_functions():
    found = dict(_shipping_functions())
    assert found["runtime/offline.py:render"] > 20
    assert "runtime/offline.py:RenderResult.summary" in found
    assert not any(name.startswith(("tests/", "bench/")) for name in found)


def test_no_shipping_function_is_over_80_lines():
    over = {name: n for name, n in _shipping_functions() if n > MAX_FUNCTION_LINES}
    assert over == {}, "cut these into named steps of at most 80 lines each"
