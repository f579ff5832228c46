"""The house stands: no import cycle among the modules of src/, no rclpy in a pure core,
no two rooms of rob1a_bringup that import each other, and the CLI edge where it belongs.

Read from the code with ``ast`` (imports inside functions count, as they do at run time);
nothing is imported or run."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"

PURE_CORES = ("rob1a_sim", "rob1a_filters", "rob1a_control", "rob1a_mapping", "rob1a_interfaces")
"""Packages whose modules never import rclpy, but for their thin ROS wrappers (below)."""
ROS_WRAPPERS = ("node.py", "ros")
"""A package's ``node.py`` and ``ros/`` folder: where rclpy may be imported."""
CLI_ONLY_CALLS = ("print", "argparse", "sys.exit")


def _module(path: Path) -> str:
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


MODULES = {_module(p): p for p in sorted(SRC.rglob("*.py"))}


def _imports(name: str) -> set[str]:
    """The modules of src/ that module ``name`` imports, anywhere in its code."""
    path = MODULES[name]
    base = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        targets: list[str] = []
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                parts = base.split(".")
                parts = parts[: len(parts) - (node.level - 1)] if node.level > 1 else parts
                module = ".".join(parts + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            targets = [module, *(f"{module}.{a.name}" for a in node.names)]
        for target in targets:
            while target and target not in MODULES:   # a name imported from a module: the module
                target = target.rpartition(".")[0]
            if target and target != name:
                found.add(target)
    return found


GRAPH = {name: _imports(name) for name in MODULES}


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one node (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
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
                    work.append((child, iter(sorted(graph.get(child, ())))))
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


def test_the_checker_finds_a_cycle_and_a_clean_graph_has_none():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_cycle_among_the_modules_of_src():
    cycles = _cycles(GRAPH)
    assert not cycles, "import cycles: " + "; ".join(" -> ".join(c) for c in cycles)


def _imports_rclpy(path: Path) -> bool:
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                 else [node.module or ""] if isinstance(node, ast.ImportFrom) and not node.level else [])
        if any(n == "rclpy" or n.startswith("rclpy.") for n in names):
            return True
    return False


@pytest.mark.parametrize("package", PURE_CORES)
def test_pure_cores_import_no_rclpy(package):
    offenders = [str(p.relative_to(SRC)) for p in sorted((SRC / package).rglob("*.py"))
                 if not any(part in ROS_WRAPPERS for part in p.relative_to(SRC / package).parts)
                 and _imports_rclpy(p)]
    assert not offenders, f"rclpy in a pure core of {package}: {offenders}"


def _room(name: str) -> str | None:
    parts = name.split(".")
    if parts[0] != "rob1a_bringup" or len(parts) < 3:
        return None   # the package itself or one of its top modules (api)
    return parts[1] if (SRC / "rob1a_bringup" / parts[1]).is_dir() else None


def test_no_two_rooms_of_bringup_import_each_other():
    uses: dict[str, set[str]] = {}
    for name, targets in GRAPH.items():
        room = _room(name)
        if room is None:
            continue
        for target in targets:
            other = _room(target)
            if other is not None and other != room:
                uses.setdefault(room, set()).add(other)
    mutual = sorted({tuple(sorted((a, b))) for a, others in uses.items() for b in others
                     if a in uses.get(b, set())})
    assert not mutual, f"rooms of rob1a_bringup that import each other: {mutual}"
    assert not _cycles(uses), f"a cycle among the rooms of rob1a_bringup: {_cycles(uses)}"


def test_bringup_has_at_most_twelve_modules_at_its_top():
    top = [p.name for p in (SRC / "rob1a_bringup").iterdir()
           if p.suffix == ".py" or (p.is_dir() and (p / "__init__.py").exists())]
    assert len(top) <= 12, sorted(top)


def _edge_calls(path: Path) -> list[str]:
    """print(...), argparse and sys.exit in a module: the CLI's business."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "print":
            found.append(f"print at line {node.lineno}")
        elif isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) \
                and f"{node.value.id}.{node.attr}" == "sys.exit":
            found.append(f"sys.exit at line {node.lineno}")
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module or ""]
            if "argparse" in names:
                found.append(f"import argparse at line {node.lineno}")
    return found


def test_argparse_print_and_exit_only_in_the_cli_room_of_bringup():
    offenders = {str(p.relative_to(SRC)): calls for p in sorted((SRC / "rob1a_bringup").rglob("*.py"))
                 if "cli" not in p.relative_to(SRC / "rob1a_bringup").parts and (calls := _edge_calls(p))}
    assert not offenders, f"CLI work outside rob1a_bringup/cli: {offenders}"


def test_no_function_in_src_is_longer_than_80_lines():
    long = [f"{p.relative_to(SRC)}:{n.lineno} {n.name} ({n.end_lineno - n.lineno + 1} lines)"
            for p in MODULES.values() for n in ast.walk(ast.parse(p.read_text(), str(p)))
            if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)) and n.end_lineno is not None
            and n.end_lineno - n.lineno + 1 > 80]
    assert not long, long
