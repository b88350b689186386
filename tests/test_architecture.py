"""docs/ARCHITECTURE.md's package dependency graph is the one the imports make."""

from __future__ import annotations

import ast
import re
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "heatfleet"


def _imported() -> dict[str, set[str]]:
    """Top-level unit (package or module of heatfleet) -> the other units it imports."""
    graph: dict[str, set[str]] = defaultdict(set)
    for path in PACKAGE.rglob("*.py"):
        rel = path.relative_to(PACKAGE)
        if rel.parts[0] == "conf":
            continue
        unit = rel.parts[0].removesuffix(".py")
        for node in ast.walk(ast.parse(path.read_text())):
            names = (
                [node.module or ""]
                if isinstance(node, ast.ImportFrom)
                else [a.name for a in node.names]
                if isinstance(node, ast.Import)
                else []
            )
            for name in names:
                parts = name.split(".")
                if parts[0] == "heatfleet" and len(parts) > 1 and parts[1] != unit:
                    graph[unit].add(parts[1])
    return dict(graph)


def _documented() -> dict[str, set[str]]:
    text = (ROOT / "docs" / "ARCHITECTURE.md").read_text()
    block = re.search(r"### Package dependencies.*?```text\n(.*?)```", text, re.S)
    assert block, "docs/ARCHITECTURE.md lost its package dependency block"
    graph = {}
    for line in block.group(1).strip().splitlines():
        unit, _, deps = line.partition("->")
        graph[unit.strip()] = {d.strip() for d in deps.split(",") if d.strip()}
    return graph


def test_documented_graph_is_the_imported_one() -> None:
    assert _documented() == _imported()


def test_no_package_cycles_and_no_stage_imports_below_tasks() -> None:
    graph = _imported()
    for unit in graph:
        assert "tasks" not in graph[unit] or unit in ("sweep",), f"{unit} imports heatfleet.tasks"
    seen: set[str] = set()

    def visit(unit: str, stack: tuple[str, ...]) -> None:
        assert unit not in stack, f"import cycle: {' -> '.join((*stack, unit))}"
        if unit in seen:
            return
        for dep in graph.get(unit, ()):
            visit(dep, (*stack, unit))
        seen.add(unit)

    for unit in graph:
        visit(unit, ())
