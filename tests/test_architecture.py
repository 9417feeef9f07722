"""The structure of ``src/graspsmith``: no import cycle, no import against the layer order
of ``docs/architecture.md``, no source file over 550 lines.

The import graph is built with ``ast`` from every ``import`` statement of every module:
module level, inside functions, and under ``if TYPE_CHECKING`` alike. Each test computes
every violation and fails listing all of them.
"""

from __future__ import annotations

import ast
from pathlib import Path

import graspsmith

SRC = Path(graspsmith.__file__).parent
MAX_LINES = 550

#: The layers, lowest first (docs/architecture.md, "Layers"). A module may import its own
#: layer and the layers below it, never one above. Keys are top-level names under
#: ``graspsmith`` (``"graspsmith"`` is the package's own ``__init__``); a new top-level
#: module or package must be given a layer here.
LAYERS: tuple[tuple[str, ...], ...] = (
    ("graspsmith", "errors", "validation", "tolerances", "tensor_cfg", "ops", "backend", "stats", "process",
     "grasp_types"),
    ("geometry",),
    ("objects",),
    ("data",),
    ("hands",),
    ("rigid", "cloth"),
    ("scale",),
    ("cli", "__main__"),
)
#: Packages of one layer that must not import each other (the two pipelines).
PEERS_APART = (frozenset({"rigid", "cloth"}),)


def module_names() -> dict[str, Path]:
    """Dotted module name -> file, for every module of the package."""
    out = {}
    for path in sorted(SRC.rglob("*.py")):
        parts = list(path.relative_to(SRC.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _resolve(name: str, modules: dict[str, Path]) -> str | None:
    """The module that ``name`` (a module, or a name inside one) lives in."""
    while name and name not in modules:
        name = name.rpartition(".")[0]
    return name or None


def import_graph() -> dict[str, set[str]]:
    """Module -> the package modules it imports (anywhere in its body)."""
    modules = module_names()
    graph: dict[str, set[str]] = {}
    for mod, path in modules.items():
        package = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
        targets: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    up = package.split(".")[: len(package.split(".")) - node.level + 1]
                    base = ".".join(up + ([base] if base else []))
                # ``from pkg import sub`` imports the module ``pkg.sub`` when there is one
                names = [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base
                         for a in node.names]
            else:
                continue
            for name in names:
                if name == "graspsmith" or name.startswith("graspsmith."):
                    target = _resolve(name, modules)
                    if target is not None and target != mod:
                        targets.add(target)
        graph[mod] = targets
    return graph


def top_level(mod: str) -> str:
    """``graspsmith.rigid.energy.qp`` -> ``rigid``; ``graspsmith`` -> ``graspsmith``."""
    parts = mod.split(".")
    return parts[1] if len(parts) > 1 else parts[0]


def layer_of(mod: str) -> int | None:
    top = top_level(mod)
    for i, names in enumerate(LAYERS):
        if top in names:
            return i
    return None


def import_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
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

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(out)


def layer_violations(graph: dict[str, set[str]]) -> list[str]:
    """Every import against :data:`LAYERS` / :data:`PEERS_APART`, and every module without a layer."""
    out = []
    for mod in sorted(graph):
        if layer_of(mod) is None:
            out.append(f"{mod}: its top-level name {top_level(mod)!r} has no layer in LAYERS")
    for mod in sorted(graph):
        lm = layer_of(mod)
        for target in sorted(graph[mod]):
            lt = layer_of(target)
            if lm is None or lt is None:
                continue
            a, b = top_level(mod), top_level(target)
            if lt > lm:
                out.append(f"{mod} imports {target}: upward ({b!r} is above {a!r})")
            elif any({a, b} == pair for pair in PEERS_APART) and a != b:
                out.append(f"{mod} imports {target}: {a!r} and {b!r} must not import each other")
    return out


def long_files() -> list[str]:
    out = []
    for path in sorted(SRC.rglob("*.py")):
        n = len(path.read_text(encoding="utf-8").splitlines())
        if n > MAX_LINES:
            out.append(f"{path.relative_to(SRC.parent)}: {n} lines")
    return out


def _report(what: str, problems: list[str]) -> None:
    print(f"{len(problems)} {what}:", *problems, sep="\n  ")
    assert not problems, f"{len(problems)} {what}:\n  " + "\n  ".join(problems)


def test_the_import_graph_is_read():
    graph = import_graph()
    # a few edges that exist: the graph is not empty by a parsing mistake
    assert "graspsmith.errors" in graph["graspsmith.validation"]
    assert "graspsmith.backend" in graph["graspsmith.geometry.grid_sdf"]
    assert "graspsmith.ops.registry" in graph["graspsmith.backend"]
    assert len(graph) > 100


def test_no_import_cycles():
    cycles = import_cycles(import_graph())
    _report("import cycles", [" <-> ".join(c) for c in cycles])


def test_no_upward_imports():
    _report("imports against the layer order", layer_violations(import_graph()))


def test_no_source_file_over_550_lines():
    _report(f"source files over {MAX_LINES} lines", long_files())


def test_the_checks_catch_what_they_are_for():
    graph = {"graspsmith.geometry.a": {"graspsmith.rigid.b"}, "graspsmith.rigid.b": {"graspsmith.geometry.a"},
             "graspsmith.cloth.c": {"graspsmith.rigid.b"}, "graspsmith.newpkg": set()}
    assert import_cycles(graph) == [["graspsmith.geometry.a", "graspsmith.rigid.b"]]
    v = layer_violations(graph)
    assert any("newpkg" in x and "no layer" in x for x in v)
    assert any(x.startswith("graspsmith.geometry.a imports graspsmith.rigid.b: upward") for x in v)
    assert any("'cloth' and 'rigid' must not import each other" in x for x in v)
