"""The package's layers, enforced: a module imports only from its own layer or the layers its
layer is declared to build on (`LAYERS`), and no two modules import each other, directly or
round a loop. Imports inside functions count too (a lazy import is still a dependency); one
that is there for start-up speed says so with a `# lazy:` comment on its line.

CONTRIBUTING.md draws the same picture. A new top-level module or package is a front end
unless it is added to `LAYERS`.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "facelsys"

# layer -> the layers it may import (besides itself), bottom to top.
LAYERS: dict[str, set[str]] = {
    "base": set(),
    "core": {"base"},
    "io": {"base", "core"},
    "lang": {"base"},
    "ops": {"base", "core", "lang"},
    "schemes": {"base", "core", "lang", "ops"},
    "compiler": {"base", "lang"},
    "catalogue": {"base", "core", "io", "ops", "schemes", "lang"},
    "runtime": {"base", "core", "io", "ops", "schemes", "lang", "compiler", "catalogue"},
    "driver": {"base", "core", "io", "ops", "schemes", "lang", "compiler", "catalogue", "runtime"},
}
FRONT_END = "front end"  # every other module: cli, watch, viewer, render, fuzz, the API


def _layer(module: str) -> str:
    parts = module.split(".")
    top = parts[1] if len(parts) > 1 else ""
    return top if top in LAYERS else FRONT_END


def _allowed(layer: str) -> set[str]:
    if layer == FRONT_END:
        return set(LAYERS) | {FRONT_END}
    return LAYERS[layer] | {layer}


def _modules() -> dict[str, Path]:
    found = {}
    for path in PACKAGE.rglob("*.py"):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        found[name] = path
    return found


MODULES = _modules()


def _target(name: str) -> str:
    while name not in MODULES:
        name = name.rsplit(".", 1)[0]
    return name


def _imports(module: str) -> list[tuple[str, int, bool, str]]:
    """(imported module, line, inside a function, the line's text) for each facelsys import."""
    path = MODULES[module]
    source = path.read_text()
    lines = source.splitlines()
    tree = ast.parse(source)
    found = []

    def visit(node: ast.AST, in_function: bool) -> None:
        for child in ast.iter_child_nodes(node):
            nested = in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef))
            if isinstance(child, ast.Import):
                names = [a.name for a in child.names]
            elif isinstance(child, ast.ImportFrom) and child.level == 0 and child.module:
                names = [f"{child.module}.{a.name}" for a in child.names]
            else:
                visit(child, nested)
                continue
            for name in names:
                if name == "facelsys" or name.startswith("facelsys."):
                    target = _target(name)
                    if target != module:
                        found.append((target, child.lineno, in_function, lines[child.lineno - 1]))

    visit(tree, False)
    return found


GRAPH = {m: _imports(m) for m in MODULES}


def test_no_module_imports_a_layer_above_its_own() -> None:
    upward = {
        f"{module} -> {target}"
        for module, edges in GRAPH.items()
        for target, line, _, _ in edges
        if _layer(target) not in _allowed(_layer(module)) and target != "facelsys"
    }
    assert not upward, "\n".join(sorted(upward))


def test_front_ends_reach_the_package_root_only_through_its_public_api() -> None:
    """`facelsys/__init__.py` is the API (a front end): no lower layer imports it."""
    offenders = [
        module
        for module, edges in GRAPH.items()
        if _layer(module) != FRONT_END and any(t == "facelsys" for t, *_ in edges)
    ]
    assert not offenders


def test_no_import_cycles() -> None:
    graph = {m: {t for t, *_ in edges} for m, edges in GRAPH.items()}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    cycles: list[list[str]] = []

    def connect(v: str) -> None:  # Tarjan's strongly connected components
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                connect(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                cycles.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            connect(v)
    assert not cycles, cycles


def test_imports_inside_functions_say_they_are_lazy() -> None:
    """An import inside a function is there for start-up speed, and says so."""
    unmarked = {
        f"{m}: {text.strip()}"
        for m, edges in GRAPH.items()
        for _, line, inside, text in edges
        if inside and "# lazy:" not in text
    }
    assert not unmarked, "\n".join(sorted(unmarked))


@pytest.mark.parametrize(
    ("module", "target", "expected"),
    [
        ("facelsys.compiler.check", "facelsys.ops.registry", False),
        ("facelsys.core.mesh", "facelsys.io", False),
        ("facelsys.io.ply", "facelsys.core.mesh", True),
        ("facelsys.cli", "facelsys.driver", True),
    ],
)
def test_the_rule_itself(module: str, target: str, expected: bool) -> None:
    """The layer rule says what it should about known pairs (so the test above can fail)."""
    assert (_layer(target) in _allowed(_layer(module))) is expected
