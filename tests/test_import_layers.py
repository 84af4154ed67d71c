"""The package's layers (docs/architecture.md), read statically from every module's imports,
function-level ones included: no import goes across or up a layer, there is no import cycle,
and a function-level import is of an optional or start-up-heavy module, with a comment why."""

import ast
import pathlib

import networkx as nx

import trinodes

ROOT = pathlib.Path(trinodes.__file__).parent
GROUND = {"errors", "threads", "progress", "files", "frames", "names"}
#: layer -> the layers its modules may import
ALLOWED = {
    "ground": {"ground"},
    "color": {"ground", "color"},
    "method": {"ground", "method"},
    "engine": {"ground", "color", "engine"},
    "nodes": {"ground", "color", "method", "engine", "nodes"},
    "top": {"ground", "color", "method", "engine", "nodes", "top"},
}
#: modules a function may import (numba compiles on import of the kernel modules; dask is an
#: optional extra), and the façade's lazy attributes
FUNCTION_LEVEL = {"trinodes.method.fit", "trinodes.method.recolor", "trinodes.method.filter",
                  "trinodes.method.gamut", "trinodes.method.layers", "trinodes.method.distance",
                  "trinodes.method._kernels", "trinodes.method.histogram",
                  "trinodes.sequence.dask"}
#: the commands' modules, each imported by the command table (trinodes.cli) only when that
#: command runs: a render does not pay for the editor's, the drawing code's or the bake's imports
FUNCTION_LEVEL |= {f"trinodes.cli.{name}" for name in (
    "render", "validate", "nodes", "fit", "lights", "plot", "compare", "bake", "edit", "demo",
    "schema")}


def layer(module: str) -> str:
    parts = module.split(".")
    if len(parts) == 1:
        return "facade"
    if parts[1] in GROUND:
        return "ground"
    if parts[1] in ("color", "method", "engine", "nodes"):
        return parts[1]
    if parts[1] == "bake":  # a graph section as a LUT: engine and colour, below the commands
        return "nodes"
    return "top"  # sequence/, viz/, cli/


def modules() -> dict:
    found = {}
    for path in ROOT.rglob("*.py"):
        name = ".".join(("trinodes",) + path.relative_to(ROOT).with_suffix("").parts)
        found[name.removesuffix(".__init__")] = path
    return found


def imports():
    """``(importer, imported, line, in_function, source text)`` for every package import."""
    mods = modules()
    out = []
    for name, path in mods.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        source = path.read_text()
        lines = source.splitlines()
        tree = ast.parse(source)
        functions = [f for f in ast.walk(tree)
                     if isinstance(f, (ast.FunctionDef, ast.AsyncFunctionDef))]
        inner = {id(n) for f in functions for n in ast.walk(f)}
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split(".")[:len(package.split(".")) - node.level + 1]
                    mod = ".".join(base + ([node.module] if node.module else []))
                else:
                    mod = node.module or ""
                targets = [f"{mod}.{a.name}" if f"{mod}.{a.name}" in mods else mod
                           for a in node.names]
            else:
                continue
            for target in targets:
                while target and target not in mods:
                    target = target.rpartition(".")[0]
                if target and target != name and not name.startswith(target + "."):
                    # the import's last line and the line above it (where a comment may say why)
                    text = lines[node.lineno - 2] + "\n" + lines[node.end_lineno - 1]
                    out.append((name, target, node.lineno, id(node) in inner, text))
    return out


IMPORTS = imports()


def test_the_reader_sees_the_imports():
    pairs = {(a, b) for a, b, *_ in IMPORTS}
    assert ("trinodes.engine.cache", "trinodes.files") in pairs
    assert ("trinodes.cli", "trinodes.cli.render") in pairs
    assert any(inner for *_, inner, _ in IMPORTS)


def test_no_import_goes_across_or_up_the_layers():
    wrong = [f"{a}:{line} imports {b} ({layer(a)} -> {layer(b)})"
             for a, b, line, *_ in IMPORTS
             if layer(a) != "facade" and layer(b) not in ALLOWED[layer(a)]]
    assert wrong == []


def test_no_import_cycle():
    graph = nx.DiGraph((a, b) for a, b, *_ in IMPORTS)
    assert list(nx.simple_cycles(graph)) == []


def test_engine_and_method_stand_apart():
    for a, b, line, *_ in IMPORTS:
        assert {layer(a), layer(b)} != {"engine", "method"}, f"{a}:{line} imports {b}"


def test_function_level_imports_are_optional_or_heavy_and_say_why():
    wrong = [f"{a}:{line} imports {b} in a function"
             for a, b, line, inner, text in IMPORTS
             if inner and layer(a) != "facade"
             and (b not in FUNCTION_LEVEL or "#" not in text)]
    assert wrong == []
