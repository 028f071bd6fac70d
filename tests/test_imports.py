"""The layers of sphcore (docs/design.md#layers): the drawing there is the rule this module checks.

Every import in sphcore/ counts, at the top of a module or inside a function, a module named
to `sphcore.lazy` (imported when first used) too, and a package that imports its submodules by
discovery (pkgutil) imports each of them but its jitted ``*_loops`` modules. The checks: no import
circle; every module in exactly one layer of the drawing, importing only from its own layer or
below; nothing imports the package's facade (``sphcore/__init__.py``).
"""
from __future__ import annotations

import ast
import fnmatch
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "sphcore"
DESIGN = ROOT / "docs" / "design.md"


def modules() -> dict:
    """{dotted name: (path, is a package)} of every module of sphcore."""
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = list(path.relative_to(ROOT).with_suffix("").parts)
        package = parts[-1] == "__init__"
        out[".".join(parts[:-1] if package else parts)] = (path, package)
    return out


def import_graph() -> dict:
    """{module: set of the sphcore modules it imports}."""
    mods = modules()

    def owner(name):  # the module `name` is, or is in (an attribute of a module)
        while name not in mods:
            name = name.rpartition(".")[0]
        return name

    graph = {}
    for name, (path, package) in mods.items():
        here = name.split(".") if package else name.split(".")[:-1]
        source = path.read_text()
        edges = set()
        for node in ast.walk(ast.parse(source)):
            if isinstance(node, ast.Import):
                edges |= {owner(a.name) for a in node.names if a.name.split(".")[0] == "sphcore"}
            elif isinstance(node, ast.ImportFrom):
                base = ".".join(here[:len(here) - node.level + 1] + ([node.module] if node.module else [])) \
                    if node.level else node.module or ""
                if base.split(".")[0] == "sphcore":
                    edges |= {f"{base}.{a.name}" if f"{base}.{a.name}" in mods else owner(base) for a in node.names}
            elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "module"
                  and isinstance(node.func.value, ast.Name) and node.func.value.id == "lazy"):  # lazy.module("sphcore.x")
                edges.add(owner(node.args[0].value))
        if package and "pkgutil.iter_modules(__path__)" in source:  # every submodule but the loops
            edges |= {m for m in mods if m.rpartition(".")[0] == name and not m.endswith("_loops")}
        graph[name] = edges - {name}
    return graph


def circles(graph: dict) -> list:
    """The strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on, found = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in graph:
        if v not in index:
            visit(v)
    return found


def layers() -> dict:
    """{pattern: layer number} from the drawing in docs/design.md: lines 'N name | mod mod ...'."""
    text = DESIGN.read_text()
    block = text[text.index("## Layers"):]
    out = {}
    for number, names in re.findall(r"^\s*(\d+) [^|\n]+\|(.*)$", block, flags=re.M):
        for pattern in names.split():
            out[f"sphcore.{pattern}"] = int(number)
    return out


def layer_of(module: str, drawing: dict) -> int | None:
    """The layer of `module`: its own name in the drawing, else the pattern it matches (schemes.*)."""
    if module in drawing:
        return drawing[module]
    matches = [layer for pattern, layer in drawing.items() if fnmatch.fnmatchcase(module, pattern)]
    return matches[0] if len(matches) == 1 else None


def test_no_import_circle():
    assert circles(import_graph()) == []


def test_a_circle_would_be_found():
    """The check can fail: a planted circle of three modules, beside a chain, is found."""
    assert circles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert circles({"a": {"b"}, "b": set()}) == []


def test_every_module_is_in_one_layer_and_imports_only_downwards():
    drawing = layers()
    graph = import_graph()
    inside = {m for m in graph if m != "sphcore"}
    placed = {m: layer_of(m, drawing) for m in inside}
    assert [m for m, layer in placed.items() if layer is None] == [], "modules missing from docs/design.md#layers"
    upward = [(m, n) for m in inside for n in graph[m] if n != "sphcore" and placed[n] > placed[m]]
    assert upward == [], "imports from a higher layer"


def test_nothing_imports_the_facade():
    assert [m for m, edges in import_graph().items() if "sphcore" in edges] == []


@pytest.mark.parametrize("module, allowed", [
    ("sphcore.errors", set()), ("sphcore.stops", set()), ("sphcore.version", set()), ("sphcore.registry", set()),
    ("sphcore.cost", {"sphcore.errors"}), ("sphcore.result", {"sphcore.stops"}),
    ("sphcore.params", {"sphcore.errors", "sphcore.registry", "sphcore.cost"}),
])
@pytest.mark.slow
def test_the_vocabulary_and_the_record_import_no_physics(module, allowed):
    assert import_graph()[module] <= allowed


def test_every_module_with_a_jitted_loop_imports_jit_before_numba():
    """numba's cache folder is chosen before the first loop is compiled (`sphcore.jit`): in every
    module that imports numba at its top, ``from . import jit`` (or ``..``) comes first; a function
    that only asks numba its thread count imports it inside (driver, cli)."""
    late = []
    for name, (path, _) in modules().items():
        tree = ast.parse(path.read_text())
        tops = [node for node in tree.body if isinstance(node, (ast.Import, ast.ImportFrom))]
        numba_at = [i for i, node in enumerate(tops) if isinstance(node, ast.Import) and
                    any(a.name.split(".")[0] == "numba" for a in node.names) or
                    isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] == "numba"]
        jit_at = [i for i, node in enumerate(tops) if isinstance(node, ast.ImportFrom) and node.level and
                  not node.module and any(a.name == "jit" for a in node.names)]
        if numba_at and not (jit_at and jit_at[0] < numba_at[0]):
            late.append(name)
    assert late == []


@pytest.mark.slow  # a subprocess that imports sphcore and runs
def test_importing_sphcore_for_the_pipeline_and_its_products_imports_no_numba():
    """The registries name their loop modules by `sphcore.lazy`: Snakemake's plan and dry runs, a
    figure, a table, a report and the quotes import no numba (its import and cache hooks were 0.24 s
    of a dry run and 0.58 s of a figure's process in cProfile); a run imports it, with its cache
    folder chosen first."""
    code = ("import sys\nimport sphcore\n"
            "from sphcore import pipeline, products, plots, quotes, io, selection, theory\n"
            "from sphcore.reports import claims, speed\n"
            "print('numba' in sys.modules)\n"
            "sphcore.run(sphcore.RunParams(scheme='eulerian', extension='ASM', h=0.1, hdx=2.0, t_max=1e-3))\n"
            "from numba.core import config\n"
            "from sphcore import cache\n"
            "print('numba' in sys.modules, config.CACHE_DIR == str(cache._state['folder']))\n")
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.split() == ["False", "True", "True"], proc.stdout + proc.stderr[-2000:]
