"""The packages' layers, from their imports (every import statement, those inside functions
included, read with ``ast``): no import cycle in floatover_fmu and orchestrator, hydro does
not import models, the FMI master imports no physics and nothing above it, and the
scenario layer nothing of the study layer or the command line."""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("floatover_fmu", "orchestrator")


def _modules():
    out = {}
    for package in PACKAGES:
        for path in (ROOT / package).rglob("*.py"):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = path
    return out


MODULES = _modules()


def _imports(path):
    """The project modules a file imports (a ``from a import b`` of a module ``a.b``
    counts as ``a.b``)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            names = [
                f"{node.module}.{a.name}" if f"{node.module}.{a.name}" in MODULES else node.module
                for a in node.names
            ]
        else:
            continue
        found.update(n for n in names if n in MODULES)
    return found


GRAPH = {name: _imports(path) - {name} for name, path in MODULES.items()}


def _cycles(graph):
    """Strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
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
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_no_import_cycle():
    assert _cycles(GRAPH) == []


def _arrows(source_prefix, target_prefixes):
    return sorted(
        (a, b)
        for a, targets in GRAPH.items()
        if a == source_prefix or a.startswith(source_prefix + ".")
        for b in targets
        if any(b == t or b.startswith(t + ".") for t in target_prefixes)
    )


@pytest.mark.parametrize(
    "layer, forbidden",
    [
        ("floatover_fmu.hydro", ("floatover_fmu.models", "floatover_fmu.slaves")),
        ("floatover_fmu.models", ("floatover_fmu.slaves", "orchestrator")),
        (
            "orchestrator.master",
            (
                "floatover_fmu.models",
                "floatover_fmu.hydro",
                "floatover_fmu.slaves",
                "orchestrator.scenario",
                "orchestrator.study",
                "orchestrator.cli",
            ),
        ),
        ("orchestrator.scenario", ("orchestrator.study", "orchestrator.cli")),
        ("orchestrator.study", ("orchestrator.cli",)),
    ],
)
def test_layers_import_downwards_only(layer, forbidden):
    assert _arrows(layer, forbidden) == []


def test_the_walk_sees_imports_inside_functions():
    """A check that cannot pass vacuously: the command line's imports (made inside its
    sub-commands) are found."""
    assert "orchestrator.study.batch" in GRAPH["orchestrator.cli"]
    assert "orchestrator.scenario.run" in GRAPH["orchestrator.cli"]
