"""The package's dependency direction: each stage imports only the stages below it, no cycles.

Every import counts — at module level or inside a function, absolute or relative, and through
a package's ``__init__`` — so a lazy import cannot hide an upward dependency.
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "ifrecon"

# lowest first; a module may import its own layer and the layers before it
LAYERS = [
    ("ifrecon.exceptions", "ifrecon.version"),
    ("ifrecon.core", "ifrecon.examples", "ifrecon.data"),
    ("ifrecon.io",),
    ("ifrecon.robot", "ifrecon.robot_data", "ifrecon.urdf_data"),
    ("ifrecon.ik",),
    ("ifrecon.feasibility",),
    ("ifrecon.lift",),
    ("ifrecon.compare",),
    ("ifrecon.sim",),
    ("ifrecon.learn",),
    ("ifrecon.viz",),
    ("ifrecon.service", "ifrecon.client"),
    ("ifrecon.cli",),
]
FACADE = "ifrecon"  # the package root re-exports the public API and is imported by no module


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module_name(p): p for p in ROOT.rglob("*.py")}


def _resolve(name: str) -> str:
    """The module an imported name refers to: itself, or the module that defines it."""
    while name not in MODULES and "." in name:
        name = name.rsplit(".", 1)[0]
    return name


def _imports(module: str) -> set[str]:
    path = MODULES[module]
    package = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out |= {_resolve(a.name) for a in node.names if a.name.split(".")[0] == "ifrecon"}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")
                anchor = anchor[:len(anchor) - node.level + 1]
                base = ".".join([*anchor, base] if base else anchor)
            if base.split(".")[0] != "ifrecon":
                continue
            for a in node.names:
                out.add(_resolve(f"{base}.{a.name}") if f"{base}.{a.name}" in MODULES
                        else _resolve(base))
    out.discard(module)
    return out


GRAPH = {m: _imports(m) for m in MODULES}


def _layer(module: str) -> int:
    for k, prefixes in enumerate(LAYERS):
        if any(module == p or module.startswith(p + ".") for p in prefixes):
            return k
    raise AssertionError(f"{module} is in no layer: add it to LAYERS")


def test_every_module_has_a_layer():
    for m in MODULES:
        if m != FACADE:
            _layer(m)


def test_no_module_imports_a_stage_above_its_own():
    upward = [(m, d) for m in MODULES if m != FACADE for d in GRAPH[m]
              if d != FACADE and _layer(d) > _layer(m)]
    assert upward == []


def test_no_module_imports_the_package_facade():
    assert [m for m in MODULES if m != FACADE and FACADE in GRAPH[m]] == []


def test_there_is_no_import_cycle():
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    cycles: list[list[str]] = []

    def visit(v: str) -> None:  # Tarjan's strongly connected components
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in GRAPH[v]:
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

    for v in GRAPH:
        if v not in index:
            visit(v)
    assert cycles == []


@pytest.mark.parametrize("module", ["ifrecon.lift.reconstruction", "ifrecon.cli.check"])
def test_the_checker_sees_lazy_imports(module):
    # both import a lower stage inside a function only; the graph must still hold the edge
    lazy = {"ifrecon.lift.reconstruction": "ifrecon.lift.kinematic_lift",
            "ifrecon.cli.check": "ifrecon.feasibility.check"}[module]
    assert lazy in GRAPH[module]
