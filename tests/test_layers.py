"""The package's layers, read from the source (every import, function-level ones included): no import cycle among
the product's modules; the library core imports neither the FMU (``fmu``) nor the recorders (``viewers``); the
recorders never import the FMU (the FMU may record through them); only the command line sits above all three."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("blade_sim", "fmu", "viewers")
TOP = {"blade_sim.cli", "blade_sim.__main__"}  # the application layer: registers the commands of all packages


def _module(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _graph() -> dict[str, set[str]]:
    mods = {_module(p): p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py")}
    graph = {m: set() for m in mods}
    for m, p in mods.items():
        pkg = m if p.name == "__init__.py" else m.rpartition(".")[0]
        for node in ast.walk(ast.parse(p.read_text(encoding="utf-8"))):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    up = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                    base = ".".join(up + ([base] if base else []))
                names = [base] + [f"{base}.{a.name}" for a in node.names]
            for n in names:
                while n and n not in mods:  # the longest prefix that is one of our modules
                    n = n.rpartition(".")[0]
                if n and n != m:
                    graph[m].add(n)
    return graph


def test_no_import_cycle():
    graph = _graph()
    state: dict[str, int] = {}

    def visit(m, stack):
        state[m] = 1
        for n in sorted(graph[m]):
            if n.startswith(m + "."):  # a package importing its own submodules is not a cycle
                continue
            if state.get(n) == 1 and not m.startswith(n + "."):
                raise AssertionError("import cycle: " + " -> ".join(stack[stack.index(n):] + [n]))
            if n not in state:
                visit(n, stack + [n])
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])


def test_layers():
    graph = _graph()
    bad = []
    for m, deps in graph.items():
        for n in deps:
            top = n.split(".")[0]
            if m.startswith("blade_sim") and m not in TOP and top in ("fmu", "viewers"):
                bad.append((m, n))
            if m.startswith("viewers") and top == "fmu":
                bad.append((m, n))
            if n in TOP and m not in TOP:
                bad.append((m, n))
    assert not bad, bad


def test_the_graph_sees_function_level_imports():
    """The check is not vacuous: the FMU's slave imports the library, the command line both layers."""
    graph = _graph()
    assert "blade_sim.simulate" in graph["fmu.blade_sim_fmu"] or "blade_sim.model" in graph["fmu.blade_sim_fmu"]
    assert {"fmu", "viewers"} & {n.split(".")[0] for n in graph["blade_sim.cli"]}
