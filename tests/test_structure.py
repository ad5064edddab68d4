"""The dashboard's structure: no import circle (type-only imports included), small modules, and a
host, views and parts that meet through narrow interfaces."""

from __future__ import annotations

import ast
from pathlib import Path

APP = Path(__file__).resolve().parents[1] / "app"

MAX_MODULE_LINES = 400
MAX_CLASS_LINES = 250
LARGE_MODULES = {"controls.py"}
"""The modules still over MAX_MODULE_LINES (the next structural step splits them): none may join."""
LARGE_CLASSES = {"Controls", "MessageGuard", "View"}  # (376, 330, 270 lines)
"""The classes still over MAX_CLASS_LINES: none may join."""


def _imports() -> dict[str, set[str]]:
    """Each module of app/ and the modules of app/ it imports, at run time or for types only."""
    graph: dict[str, set[str]] = {}
    names = {p.stem for p in APP.glob("*.py")}
    for path in APP.glob("*.py"):
        found = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                module = node.module or ""
                if node.level == 1 and module:
                    found.add(module.split(".")[0])
                elif node.level == 1:  # from . import a, b
                    found |= {a.name for a in node.names}
                elif module.startswith("app."):
                    found.add(module.split(".")[1])
        graph[path.stem] = (found & names) - {path.stem}
    return graph


def _circle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import circle, if there is one."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                return [*stack[stack.index(nxt) :], nxt]
            if nxt not in state and (found := visit(nxt)):
                return found
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (found := visit(node)):
            return found
    return None


def test_no_module_of_the_dashboard_imports_itself_back():
    """No import circle in app/, type-only imports included: a part depends on the narrow
    interfaces in app/parts.py, never on the view or the host that builds it."""
    graph = _imports()
    assert "parts" in graph["lessons"] and "view" not in graph["lessons"]
    assert _circle(graph) is None, " -> ".join(_circle(graph) or [])


def test_the_dashboards_modules_and_classes_stay_small():
    """No module of app/ over 400 lines, no class over 250, but those named (none may join)."""
    lines = {p.name: len(p.read_text().splitlines()) for p in APP.glob("*.py")}
    assert {name for name, n in lines.items() if n > MAX_MODULE_LINES} <= LARGE_MODULES
    long_classes = set()
    for path in APP.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ClassDef) and (node.end_lineno or 0) - node.lineno + 1 > MAX_CLASS_LINES:
                long_classes.add(node.name)
    assert long_classes <= LARGE_CLASSES, long_classes - LARGE_CLASSES


def test_no_view_is_built_by_hand_and_no_part_writes_the_robot_menu():
    """Views are made by their constructor (no `__new__`), and the arm changes through
    `View.change_robot` only: no module but the view writes the Robot menu's value."""
    for path in APP.glob("*.py"):
        text = path.read_text()
        assert "__new__(" not in text, path.name
        if path.name != "view.py":
            assert "robot.value =" not in text, path.name
