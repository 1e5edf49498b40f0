"""The one design's import rules (docs/DESIGN.md), read from the source with `ast`:

- model/ imports neither daq/ nor campaign/;
- daq/ imports model/ only from daq/sim/ (the simulated rig), but for the shared words
  of model/vocabulary.py, which import nothing else (and model/__init__ loads nothing
  until asked, so that import stays light);
- nothing outside campaign/cli/ imports it;
- no import cycles between modules, TYPE_CHECKING and function-level imports included.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("model", "daq", "campaign")


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path) -> set[str]:
    """Every project module `path` imports, anywhere in the file."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module)
            found.update(f"{node.module}.{alias.name}" for alias in node.names)
    return {name for name in found if name.split(".")[0] in PACKAGES}


def _graph() -> dict[str, set[str]]:
    modules = {_module_name(p): p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py")}
    return {name: {m for m in _imports(path) if m in modules and m != name} for name, path in modules.items()}


GRAPH = _graph()


def test_the_graph_is_read():
    assert len(GRAPH) > 100
    assert "campaign.planning.runs" in GRAPH["campaign.planning.plan"]  # an edge the source has


def test_model_imports_neither_daq_nor_campaign():
    offending = {m: sorted(d for d in deps if not d.startswith("model")) for m, deps in GRAPH.items()
                 if m.startswith("model")}
    assert {m: d for m, d in offending.items() if d} == {}


VOCABULARY = "model.vocabulary"


def test_daq_reaches_model_only_from_its_simulated_rig_or_for_the_vocabulary():
    offending = {m: sorted(d for d in deps if d.startswith(("model", "campaign")) and d != VOCABULARY)
                 for m, deps in GRAPH.items() if m.startswith("daq") and not m.startswith("daq.sim")}
    assert {m: d for m, d in offending.items() if d} == {}
    assert not any(d.startswith("campaign") for m, deps in GRAPH.items() if m.startswith("daq.sim") for d in deps)


def test_the_vocabulary_imports_only_the_run_kinds_and_the_model_package_nothing_eagerly():
    assert GRAPH[VOCABULARY] == {"model.run_kinds"} and GRAPH["model.run_kinds"] == set()
    assert _eager_imports(ROOT / "model" / "__init__.py") == set()


def _eager_imports(path: Path) -> set[str]:
    """The project modules a module imports when it is imported (not under TYPE_CHECKING)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    guarded = {id(n) for node in ast.walk(tree) if isinstance(node, ast.If) and ast.unparse(node.test) == "TYPE_CHECKING"
               for n in ast.walk(node)}
    eager = [n for n in ast.walk(tree) if isinstance(n, ast.Import | ast.ImportFrom) and id(n) not in guarded]
    names = {a.name for n in eager if isinstance(n, ast.Import) for a in n.names}
    names |= {n.module for n in eager if isinstance(n, ast.ImportFrom) and n.module}
    return {name for name in names if name.split(".")[0] in PACKAGES}


def test_nothing_outside_the_cli_imports_it():
    offending = {m: sorted(d for d in deps if d.startswith("campaign.cli")) for m, deps in GRAPH.items()
                 if not m.startswith("campaign.cli")}
    assert {m: d for m, d in offending.items() if d} == {}


def test_no_import_cycles():
    """A package's __init__ re-exporting its own modules is not a cycle of the design; every
    other strongly connected component of more than one module is."""
    edges = {m: {d for d in deps if not (m.rsplit(".", 1)[0] == d.rsplit(".", 1)[0] and _is_package(d))
                 and not (_is_package(m) and d.startswith(m + "."))}
             for m, deps in GRAPH.items()}
    cycles = [c for c in _components(edges) if len(c) > 1]
    assert cycles == []


def _is_package(name: str) -> bool:
    return (ROOT / Path(*name.split(".")) / "__init__.py").exists()


def _components(edges: dict[str, set[str]]) -> list[list[str]]:
    """Tarjan's strongly connected components."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in edges.get(v, ()):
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
            out.append(sorted(component))

    for v in edges:
        if v not in index:
            visit(v)
    return out
