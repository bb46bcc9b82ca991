"""The import graph of ``cadforge/`` and ``services/``: no cycle, and every import runs down the layers.

The graph is read from the source (AST), so it holds every import, module-level or inside a
function (a lazy import still ties the two modules together); only ``if TYPE_CHECKING:`` blocks
are left out, since they never run. Layers, lowest first::

    foundation (cadforge, errors, fsio, crashpoint, console) <- cad <- geometry <- templates
    <- text <- release <- evaluation <- cli <- services

A module may import its own layer or any layer below it; the library never imports ``services``.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("cadforge", "services")
FOUNDATION = ("cadforge", "cadforge.errors", "cadforge.fsio", "cadforge.crashpoint", "cadforge.console",
              "cadforge._deferred_vtk")
LAYERS = ("foundation", "cadforge.cad", "cadforge.geometry", "cadforge.templates", "cadforge.text",
          "cadforge.release", "cadforge.data", "cadforge.evaluation", "cadforge.cli", "services")


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _modules() -> dict[str, Path]:
    found: dict[str, Path] = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            found[_module_name(path)] = path
    return found


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _import_nodes(tree: ast.AST) -> list[ast.Import | ast.ImportFrom]:
    """Every import statement of a module, at any depth, outside ``if TYPE_CHECKING:`` bodies."""
    found: list[ast.Import | ast.ImportFrom] = []
    pending: list[ast.AST] = [tree]
    while pending:
        node = pending.pop()
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            found.append(node)
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            pending.extend(node.orelse)
            continue
        pending.extend(ast.iter_child_nodes(node))
    return found


def _imported(module: str, path: Path, node: ast.Import | ast.ImportFrom, known: dict[str, Path]) -> list[str]:
    """The project modules one import statement loads (``from pkg import sub`` names ``pkg.sub``)."""
    if isinstance(node, ast.Import):
        return [alias.name for alias in node.names]
    base = node.module or ""
    if node.level:
        package = module.split(".") if path.name == "__init__.py" else module.split(".")[:-1]
        anchor = package[: len(package) - node.level + 1]
        base = ".".join(anchor + ([base] if base else []))
    return [f"{base}.{alias.name}" if f"{base}.{alias.name}" in known else base for alias in node.names]


def import_graph() -> dict[str, set[str]]:
    """``{module: project modules it imports}`` for every module of ``cadforge`` and ``services``."""
    known = _modules()
    graph: dict[str, set[str]] = {}
    for module, path in known.items():
        targets: set[str] = set()
        for node in _import_nodes(ast.parse(path.read_text(), str(path))):
            for name in _imported(module, path, node, known):
                while name and name not in known:  # `import a.b.c` of a package attribute: its module
                    name = name.rpartition(".")[0]
                if name and name != module:
                    targets.add(name)
        graph[module] = targets
    return graph


def layer_of(module: str) -> int:
    """Index of a module's layer in :data:`LAYERS`."""
    if module in FOUNDATION:
        return 0
    for index, prefix in enumerate(LAYERS):
        if module == prefix or module.startswith(prefix + "."):
            return index
    raise AssertionError(f"module {module} belongs to no layer; add it to tests/test_layering.py LAYERS")


def find_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """One cycle (as a closed path of modules) per strongly connected component larger than one module."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[list[str]] = []

    def visit(start: str) -> None:
        work = [(start, iter(sorted(graph[start])))]
        index[start] = low[start] = len(index)
        stack.append(start)
        on_stack.add(start)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is None:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    component = []
                    while True:
                        member = stack.pop()
                        on_stack.discard(member)
                        component.append(member)
                        if member == node:
                            break
                    if len(component) > 1:
                        components.append(sorted(component))
            elif child not in index:
                index[child] = low[child] = len(index)
                stack.append(child)
                on_stack.add(child)
                work.append((child, iter(sorted(graph[child]))))
            elif child in on_stack:
                low[node] = min(low[node], index[child])

    for module in sorted(graph):
        if module not in index:
            visit(module)
    return [_cycle_in(graph, set(component)) for component in components]


def _cycle_in(graph: dict[str, set[str]], members: set[str]) -> list[str]:
    """A closed path through a strongly connected component, from its first module back to it."""
    start = min(members)
    parents: dict[str, str] = {}
    frontier = [start]
    while frontier:
        following = []
        for node in frontier:
            for child in sorted(graph[node] & members):
                if child == start:
                    path = [node]
                    while path[-1] != start:
                        path.append(parents[path[-1]])
                    return [start] + path[::-1][1:] + [start] if node != start else [start, start]
                if child not in parents:
                    parents[child] = node
                    following.append(child)
        frontier = following
    raise AssertionError(f"no cycle through {sorted(members)}")


def test_graph_sees_lazy_imports_and_skips_type_checking() -> None:
    source = ("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    import hidden\n"
              "def f():\n    import lazy\n    from . import sibling\n")
    names = sorted(alias.name for node in _import_nodes(ast.parse(source)) for alias in node.names)
    assert names == ["TYPE_CHECKING", "lazy", "sibling"]
    assert find_cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c", "a"]]
    assert find_cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_cycle() -> None:
    cycles = find_cycles(import_graph())
    assert not cycles, "import cycles:\n" + "\n".join(" -> ".join(cycle) for cycle in cycles)


def test_imports_follow_the_layers() -> None:
    graph = import_graph()
    against = sorted(f"{module} ({LAYERS[layer_of(module)]}) imports {target} ({LAYERS[layer_of(target)]})"
                     for module, targets in graph.items() for target in targets
                     if layer_of(target) > layer_of(module))
    assert not against, "imports against the layer order:\n" + "\n".join(against)


def test_library_never_imports_services() -> None:
    graph = import_graph()
    leaks = sorted(f"{module} imports {target}" for module, targets in graph.items() if module.startswith("cadforge")
                   for target in targets if target.startswith("services"))
    assert not leaks, "the library imports services:\n" + "\n".join(leaks)
