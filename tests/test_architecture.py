"""The layer order of docs/architecture.md, checked on every module's imports.

Every module of the package is parsed with ``ast``; every import counts, at any
depth (lazy imports inside functions included). A module may import only from
its own layer or those below it, and no two modules may import each other,
directly or through others. ``from pkg import name`` counts as an import of
the submodule ``pkg.name`` when that is a module, else of ``pkg``; the parent
packages Python initialises on the way are not counted (every submodule has
them).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "lava_proprio"

#: Layers, lowest first (docs/architecture.md). A top-level module or subpackage per entry.
LAYERS = [
    {"lava_proprio", "timebase", "atomic", "run_config", "lava_types", "errors", "time_cells"},
    {"encoding", "accel"},
    {"data"},
    {"sensors", "sim"},
    {"models"},
    {"training"},
    {"deploy"},
    {"cli"},
    {"demo", "__main__"},
]
LAYER_OF = {name: i for i, layer in enumerate(LAYERS) for name in layer}


def _modules() -> dict[str, Path]:
    mods = {}
    for path in ROOT.rglob("*.py"):
        parts = list(path.relative_to(ROOT.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        mods[".".join(parts)] = path
    return mods


MODULES = _modules()


def _package(module: str) -> str:
    return module if MODULES[module].name == "__init__.py" else module.rsplit(".", 1)[0]


def _imports(module: str) -> set[str]:
    """The package's modules that ``module`` imports, anywhere in its code."""
    found = set()
    for node in ast.walk(ast.parse(MODULES[module].read_text(), str(MODULES[module]))):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = _package(module).split(".")
                base = base[: len(base) - (node.level - 1)]
                source = ".".join(base + ([node.module] if node.module else []))
            else:
                source = node.module or ""
            names = [f"{source}.{a.name}" if f"{source}.{a.name}" in MODULES else source
                     for a in node.names]
        else:
            continue
        for name in names:
            while name and name not in MODULES:  # `import a.b.c` of a name inside a module
                name = name.rpartition(".")[0]
            if name and name != module:
                found.add(name)
    return found


GRAPH = {m: _imports(m) for m in MODULES}


def _layer(module: str) -> int:
    parts = module.split(".")
    top = parts[1] if len(parts) > 1 else parts[0]
    if top not in LAYER_OF:
        pytest.fail(f"{module}: {top!r} has no layer in tests/test_architecture.py (and docs/architecture.md)")
    return LAYER_OF[top]


def test_the_graph_sees_lazy_and_relative_imports():
    # a lazy import inside a function, an import of a subpackage and of a module in it
    assert "lava_proprio.models.fitting" in GRAPH["lava_proprio.models.base"]
    assert "lava_proprio.deploy.decision" in GRAPH["lava_proprio.deploy.graph"]
    assert "lava_proprio.timebase" in GRAPH["lava_proprio.data.encode"]


def test_no_module_imports_a_higher_layer():
    upward = [f"{m} (layer {_layer(m)}) imports {t} (layer {_layer(t)})"
              for m, targets in sorted(GRAPH.items()) for t in sorted(targets) if _layer(t) > _layer(m)]
    assert not upward, "upward imports:\n" + "\n".join(upward)


def test_the_package_root_imports_nothing_of_the_package():
    assert GRAPH["lava_proprio"] == set()


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan, iterative)."""
    index, low, on_stack, stack, out = {}, {}, set(), [], []
    counter = 0
    for start in graph:
        if start in index:
            continue
        work = [(start, iter(sorted(graph[start])))]
        index[start] = low[start] = counter
        counter += 1
        stack.append(start)
        on_stack.add(start)
        while work:
            v, children = work[-1]
            for w in children:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(graph[w]))))
                    break
                if w in on_stack:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on_stack.discard(w)
                        comp.append(w)
                        if w == v:
                            break
                    if len(comp) > 1:
                        out.append(sorted(comp))
    return out


def test_cycle_finder_finds_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_cycles():
    cycles = _cycles(GRAPH)
    assert not cycles, "import cycles:\n" + "\n".join(" <-> ".join(c) for c in cycles)


def test_every_layer_name_exists():
    tops = {m.split(".")[1] if "." in m else m for m in MODULES}
    assert set(LAYER_OF) <= tops, set(LAYER_OF) - tops
    assert tops <= set(LAYER_OF), tops - set(LAYER_OF)
