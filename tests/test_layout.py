"""The package's architecture, checked: layers, no import cycles, no hidden imports.

Every module of bumpkit belongs to a layer; a module imports only modules of its own
package or of a lower layer, so a file's folder tells what it may import. Imports
inside functions are for deferring heavy third-party libraries only (moderngl,
trimesh, xatlas, scipy, ...): an import of bumpkit's own code inside a function is
how cycles hide, so there is none.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "bumpkit"

#: bottom to top; a module may import its own package and anything listed before it
LAYERS = [
    {"bumpkit.errors", "bumpkit.conventions", "bumpkit.progress"},
    {"bumpkit._native"},
    {"bumpkit.mesh", "bumpkit.maps"},
    {"bumpkit.io"},
    {"bumpkit.pack"},
    {"bumpkit.render"},
    {"bumpkit.bake"},
    {"bumpkit.verify"},
    {"bumpkit.demo"},
    {"bumpkit.batch"},
    {"bumpkit.cli"},
    {"bumpkit.__main__"},
]


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


MODULES = _modules()


def _resolve(module: str, path: Path, node: ast.ImportFrom) -> list[str]:
    """The bumpkit modules an import statement loads (its module, and names that are modules)."""
    if node.level:
        base = module.split(".") if path.name == "__init__.py" else module.split(".")[:-1]
        base = base[: len(base) - (node.level - 1)]
        target = ".".join(base + ([node.module] if node.module else []))
    else:
        target = node.module or ""
    if not target.startswith("bumpkit"):
        return []
    found = [target]
    for alias in node.names:
        if f"{target}.{alias.name}" in MODULES:
            found.append(f"{target}.{alias.name}")
    return found


def _imports() -> dict[str, list[tuple[str, int, bool]]]:
    """module -> [(imported bumpkit module, line, inside a function)]"""
    graph = {}
    for module, path in MODULES.items():
        tree = ast.parse(path.read_text(), str(path))
        inner = set()
        for fn in ast.walk(tree):
            if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
                inner.update(id(n) for n in ast.walk(fn) if n is not fn)
        edges = []
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                for target in _resolve(module, path, node):
                    edges.append((target, node.lineno, id(node) in inner))
            elif isinstance(node, ast.Import):
                for alias in node.names:
                    if alias.name.startswith("bumpkit"):
                        edges.append((alias.name, node.lineno, id(node) in inner))
        graph[module] = edges
    return graph


GRAPH = _imports()


def _layer(module: str) -> int:
    if module.rpartition(".")[2].startswith("_") and module.rpartition(".")[2] != "__main__":
        return 1  # a compiled extension module
    for rank, packages in enumerate(LAYERS):
        if any(module == p or module.startswith(p + ".") for p in packages):
            return rank
    raise AssertionError(f"{module} belongs to no layer: add its package to LAYERS")


def _package(module: str) -> str:
    return ".".join(module.split(".")[:2])


def test_every_module_has_a_layer():
    for module in MODULES:
        if module != "bumpkit":
            _layer(module)


def test_imports_point_down_the_layers():
    wrong = []
    for module, edges in GRAPH.items():
        if module == "bumpkit":
            continue
        for target, line, _ in edges:
            if target == "bumpkit" or _package(target) == _package(module):
                continue
            if _layer(target) >= _layer(module):
                wrong.append(f"{MODULES[module].relative_to(PACKAGE.parent)}:{line}: {module} imports {target}")
    assert not wrong, "imports against the layers:\n" + "\n".join(wrong)


def test_no_bumpkit_imports_inside_functions():
    hidden = [f"{MODULES[m].relative_to(PACKAGE.parent)}:{line}: {t}"
              for m, edges in GRAPH.items() for t, line, inner in edges if inner]
    assert not hidden, "imports of bumpkit modules inside functions:\n" + "\n".join(hidden)


def test_no_import_cycles():
    """Tarjan's strongly connected components over the module graph: all of size one."""
    index, low, stack, on, cycles = {}, {}, [], set(), []
    counter = [0]
    # a module's own parent packages are imported before it anyway: not an edge of a cycle
    edges = {m: sorted({t for t, _, _ in e if t in MODULES and t != m and not m.startswith(t + ".")})
             for m, e in GRAPH.items()}

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in edges[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                cycles.append(sorted(comp))

    for v in edges:
        if v not in index:
            visit(v)
    assert not cycles, f"import cycles: {cycles}"


@pytest.mark.parametrize("module", ["bumpkit.mesh.model", "bumpkit.errors", "bumpkit.conventions"])
def test_the_bottom_imports_nothing_above_it(module):
    targets = {t for t, _, _ in GRAPH[module]}
    assert targets <= {"bumpkit.errors"}, targets


def test_no_module_outgrows_one_head():
    """One module per concept: none past 600 lines."""
    long = {m: n for m, p in MODULES.items() if (n := len(p.read_text().splitlines())) > 600}
    assert not long, long
