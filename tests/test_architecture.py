"""The package's shape (docs/ARCHITECTURE.md): the layers import one way, no
module imports itself round a circle, modules and functions stay small.

Read from the sources (``ast``), so that an import inside a function or under
``TYPE_CHECKING`` counts as much as one at the top: a circle hidden in a
function is still a circle.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "apf_mujoco"
MAX_MODULE_LINES = 900
MAX_FUNCTION_LINES = 80

#: Top-level part of the package -> the parts it may import (besides itself).
#: ``apf_mujoco`` is the package's own ``__init__`` (version, lazy names) and
#: the bundled ``scenarios`` data; ``extras`` and ``output`` are leaf helpers.
LEAVES = {"apf_mujoco", "scenarios", "extras", "output"}
ALLOWED = {
    "planning": LEAVES,
    "maps": LEAVES | {"planning"},
    "map_import": LEAVES | {"planning", "maps"},
    "sim": LEAVES | {"planning"},
    "envs": LEAVES | {"planning", "sim"},
    "bench": LEAVES | {"planning", "sim", "maps", "map_import"},
    "cli": LEAVES | {"planning", "sim", "bench", "maps", "map_import", "envs"},
    "__main__": {"cli"},
}
#: Parts that must run without MuJoCo installed.
MUJOCO_FREE = ("planning", "maps", "map_import")


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


MODULES = {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}
TREES = {name: ast.parse(path.read_text(encoding="utf-8")) for name, path in MODULES.items()}


def _imported(tree: ast.AST) -> list[str]:
    """Every absolute module name imported anywhere in ``tree`` (``from a import b``
    gives ``a.b`` when that is a module of ours, else ``a``)."""
    names = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            for alias in node.names:
                sub = f"{node.module}.{alias.name}"
                names.append(sub if sub in MODULES else node.module)
    return names


def _part(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else parts[0]


def _graph() -> dict[str, set[str]]:
    """Module -> the modules of ours it imports (a package's own ``__init__`` left
    out of its submodules' edges: importing a submodule runs it anyway)."""
    graph = {}
    for name, tree in TREES.items():
        graph[name] = {
            m
            for m in _imported(tree)
            if m in MODULES and m != name and not name.startswith(m + ".")
        }
    return graph


def _circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    circles = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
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
                circles.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return circles


def test_the_checker_sees_a_circle_and_a_clean_chain():
    assert _circles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _circles({"a": {"b"}, "b": {"c"}, "c": set()}) == []


def test_no_import_circle():
    circles = _circles(_graph())
    assert not circles, "modules that import each other round a circle: " + "; ".join(
        " <-> ".join(c) for c in circles
    )


@pytest.mark.parametrize("module", sorted(MODULES))
def test_layers_point_one_way(module):
    part = _part(module)
    if part not in ALLOWED:
        assert part in LEAVES, f"{module}: a new top-level part: add it to ALLOWED"
        allowed = LEAVES
    else:
        allowed = ALLOWED[part]
    wrong = sorted(
        m
        for m in _imported(TREES[module])
        if m.startswith("apf_mujoco") and _part(m) != part and _part(m) not in allowed
    )
    assert not wrong, f"{module} ({part}) imports a layer above it: {wrong}"
    if part in MUJOCO_FREE:
        mujoco = [m for m in _imported(TREES[module]) if m.split(".")[0] == "mujoco"]
        assert not mujoco, f"{module} must stay MuJoCo-free, imports {mujoco}"


@pytest.mark.parametrize("module", sorted(MODULES))
def test_modules_and_functions_stay_small(module):
    lines = len(MODULES[module].read_text(encoding="utf-8").splitlines())
    assert lines <= MAX_MODULE_LINES, f"{module}: {lines} lines (at most {MAX_MODULE_LINES})"
    long = [
        f"{node.name} (line {node.lineno}, {node.end_lineno - node.lineno + 1} lines)"
        for node in ast.walk(TREES[module])
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
        and node.end_lineno - node.lineno + 1 > MAX_FUNCTION_LINES
    ]
    assert not long, f"{module}: functions over {MAX_FUNCTION_LINES} lines: {long}"


def test_every_module_is_on_the_architecture_page():
    page = (PACKAGE.parent / "docs" / "ARCHITECTURE.md").read_text(encoding="utf-8")
    missing = [
        str(path.relative_to(PACKAGE))
        for path in MODULES.values()
        if f"`{path.relative_to(PACKAGE).as_posix()}`" not in page
    ]
    assert not missing, f"docs/ARCHITECTURE.md does not list: {missing}"
