"""Who imports whom: the packages and the rooms of ``hexapod`` import downwards only, with no cycle.

The graph holds every import the source states: at module level, inside
functions and under ``if TYPE_CHECKING:`` (a type is a dependency too, and an
import deferred into a function is still a cycle, only a hidden one).
Relative imports are resolved, and ``from package import name`` counts as an
import of ``package.name`` when that is a module. Importing ``a.b.c`` counts
as an edge to ``a.b.c`` only, not to the packages ``a`` and ``a.b`` whose
``__init__`` Python also runs: they re-export their modules, so every package
would otherwise form a cycle with each of its modules. What an eager
``__init__`` drags in is checked where it matters, by importing in a fresh
interpreter (:func:`test_loading_a_config_imports_neither_the_twin_nor_the_pipeline`).
"""

from __future__ import annotations

import ast
import subprocess
import sys
from functools import cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("estimation", "kinematics", "hexapod")
#: The package layers: each may import only those listed below it.
FORBIDDEN = {
    "estimation": {"hexapod", "kinematics"},
    "kinematics": {"hexapod"},
}
#: The rooms of ``hexapod`` above its low layer, and the rooms each may import besides the low
#: layer (``io`` and the machine's description: geometry, model, config, ...). A room not listed
#: is in the low layer, which imports none of these.
UPPER_ROOMS: dict[str, set[str]] = {
    "hexapod.pipeline": set(),
    "hexapod.twin": {"hexapod.pipeline"},
    "hexapod.viewer": set(),
    "hexapod.budget": {"hexapod.pipeline", "hexapod.twin"},
    "hexapod.calibration": {"hexapod.budget", "hexapod.twin"},
    "hexapod.fleet": {"hexapod.pipeline"},
    "hexapod.cli": {"hexapod.pipeline", "hexapod.twin", "hexapod.viewer", "hexapod.budget",
                    "hexapod.calibration", "hexapod.fleet"},
    "hexapod.__main__": {"hexapod.cli"},
}
#: ``hexapod.edge_rules`` (a recording's time base and units) sits at the bottom: of ``hexapod``
#: it knows only the errors. ``hexapod.io`` reads and writes tables by those rules.
EDGE = "hexapod.edge_rules"
EDGE_MAY_IMPORT = {EDGE, "hexapod.errors"}
IO_MAY_IMPORT = {"hexapod.io", "hexapod.errors", EDGE}
#: The infrastructure all three packages use (lazy attributes, atomic writes, compiled
#: libraries) sits below everything: of the project it knows only the errors.
INFRA = "estimation._infra"


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


@cache
def _modules() -> dict[str, Path]:
    return {_module_name(path): path
            for package in PACKAGES for path in sorted((ROOT / package).rglob("*.py"))}


def _is_package(name: str) -> bool:
    return _modules()[name].name == "__init__.py"


def _absolute(node: ast.ImportFrom, current: str) -> str:
    """The module ``node`` imports from, its leading dots resolved against ``current``."""
    if not node.level:
        return node.module or ""
    base = current.split(".")
    if not _is_package(current):
        base = base[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join([*base, node.module] if node.module else base)


def _project_module(name: str) -> str | None:
    """The project module ``name`` refers to (itself, or the module defining it), or None."""
    modules = _modules()
    while name and name not in modules:
        name = name.rpartition(".")[0]
    return name or None


@cache
def _graph() -> dict[str, dict[str, int]]:
    """Module -> {imported project module: first line}, every import of the source included."""
    modules = _modules()
    graph: dict[str, dict[str, int]] = {}
    for name, path in modules.items():
        edges = graph.setdefault(name, {})
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), filename=str(path))):
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                source = _absolute(node, name)
                targets = [f"{source}.{alias.name}" if f"{source}.{alias.name}" in modules else source
                           for alias in node.names]
            else:
                continue
            for target in targets:
                module = _project_module(target)
                if module is not None and module != name:
                    edges[module] = min(edges.get(module, node.lineno), node.lineno)
    return graph


def _cycles(graph: dict[str, dict[str, int]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph[child]))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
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
                    found.append(sorted(component))
    return found


def _room(module: str) -> str:
    """The room of a ``hexapod`` module: an upper package or module, or ``hexapod.io``, or low."""
    for room in (*UPPER_ROOMS, "hexapod.io", EDGE):
        if module == room or module.startswith(room + "."):
            return room
    return "low"


def test_the_graph_sees_every_kind_of_import():
    # Guards the guard: each kind of import below is in the source today.
    graph = _graph()
    assert "hexapod.io.safe_write" in graph["hexapod.model_file"]  # inside a function
    assert "hexapod.pipeline.state" in graph["hexapod.pipeline.streaming"]  # under TYPE_CHECKING
    assert "kinematics.compiled_scan" in graph["hexapod.pipeline.kernels.scan"]  # from package import module
    assert "kinematics" in graph["hexapod.pipeline.kernels.context"]  # from package import name
    assert "hexapod.cli.main" in graph["hexapod.__main__"]
    # No module imports relatively today; the resolution is checked on statements instead.
    for statement, current, expected in [
        ("from . import tables", "hexapod.io.recording", "hexapod.io"),
        ("from .tables import read_table", "hexapod.io", "hexapod.io.tables"),
        ("from ..pipeline import settings", "hexapod.io.recording", "hexapod.pipeline"),
        ("from ..settings import ACCEL_UNITS", "hexapod.pipeline.kernels.scan", "hexapod.pipeline.settings"),
        ("from ...io import tables", "hexapod.pipeline.kernels", "hexapod.io"),  # from a package
    ]:
        node = ast.parse(statement).body[0]
        assert isinstance(node, ast.ImportFrom)
        assert _absolute(node, current) == expected, statement
    # And the cycle finder on a small graph: a three-cycle, a two-cycle, a chain.
    graph_ = {"a": {"b": 1}, "b": {"c": 1}, "c": {"a": 1, "d": 1}, "d": {"e": 1}, "e": {"d": 1},
              "f": {"a": 1}}
    assert sorted(_cycles(graph_)) == [["a", "b", "c"], ["d", "e"]]


def test_no_import_cycle_between_any_two_modules():
    graph = _graph()
    report = []
    for component in _cycles(graph):
        members = set(component)
        edges = [f"  {a}:{line} imports {b}" for a in component
                 for b, line in sorted(graph[a].items()) if b in members]
        report.append(f"cycle of {len(component)} modules:\n" + "\n".join(edges))
    assert not report, "\n".join(report)


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_package_does_not_import_layers_above(package):
    offenders = [f"{_modules()[a].relative_to(ROOT)}:{line} imports {b}"
                 for a, edges in sorted(_graph().items()) if a.split(".")[0] == package
                 for b, line in sorted(edges.items()) if b.split(".")[0] in FORBIDDEN[package]]
    assert not offenders, "\n".join(offenders)


def test_infrastructure_imports_only_the_errors():
    offenders = [f"{a}:{line} imports {b}" for a, edges in sorted(_graph().items())
                 if a == INFRA or a.startswith(INFRA + ".")
                 for b, line in sorted(edges.items())
                 if b != "estimation.errors" and not b.startswith(INFRA)]
    assert not offenders, "\n".join(offenders)


def _may_import(a: str, b: str) -> bool:
    """Whether ``hexapod`` module ``a`` may import ``hexapod`` module ``b``: io < low < upper rooms."""
    room, other = _room(a), _room(b)
    if room == EDGE:
        return other == room or b in EDGE_MAY_IMPORT
    if room == "hexapod.io":
        return other in (room, EDGE) or b in IO_MAY_IMPORT
    return other in (room, "hexapod.io", EDGE, "low") or other in UPPER_ROOMS.get(room, set())


def test_hexapod_rooms_import_downwards_only():
    offenders = [f"{a}:{line} imports {b} ({_room(a)} may not import {_room(b)})"
                 for a, edges in sorted(_graph().items()) if a.split(".")[0] == "hexapod"
                 for b, line in sorted(edges.items())
                 if b.split(".")[0] == "hexapod" and not _may_import(a, b)]
    assert not offenders, "\n".join(offenders)


def test_loading_a_config_imports_neither_the_twin_nor_the_pipeline():
    # What a module imports at run time, eager package __init__ files included.
    probe = ("import sys; from hexapod.config import load_config; load_config(); "
             "print('\\n'.join(sorted(sys.modules)))")
    result = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                            check=False, cwd=ROOT)
    assert result.returncode == 0, result.stderr
    loaded = [name for name in result.stdout.split() if _project_module(name)
              and _room(name) in UPPER_ROOMS]
    assert not loaded, f"loading a config imported {loaded}"
