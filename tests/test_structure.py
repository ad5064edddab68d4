"""The dashboard's structure: no import circle (type-only imports included), small modules, and a
host, views and parts that meet through narrow interfaces."""

from __future__ import annotations

import ast
from pathlib import Path

APP = Path(__file__).resolve().parents[1] / "app"

MAX_MODULE_LINES = 400
MAX_CLASS_LINES = 250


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
    """No module of app/ over 400 lines, no class over 250."""
    lines = {p.name: len(p.read_text().splitlines()) for p in APP.glob("*.py")}
    assert {name: n for name, n in lines.items() if n > MAX_MODULE_LINES} == {}
    long_classes = {}
    for path in APP.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if (
                isinstance(node, ast.ClassDef)
                and (n := (node.end_lineno or 0) - node.lineno + 1) > MAX_CLASS_LINES
            ):
                long_classes[node.name] = n
    assert long_classes == {}


def test_no_view_is_built_by_hand_and_no_part_writes_the_robot_menu():
    """Views are made by their constructor (no `__new__`), and the arm changes through
    `View.change_robot` only: no module but the view writes the Robot menu's value."""
    for path in APP.glob("*.py"):
        text = path.read_text()
        assert "__new__(" not in text, path.name
        if path.name != "view.py":
            assert "robot.value =" not in text, path.name


def test_the_view_drives_every_part_through_the_same_hooks():
    """Each part the view builds is a Part, listed once in view.parts, and the view calls no
    part's own method to draw, switch the arm, go presenter, greet a page or close: those are
    loops over the parts (`_each`)."""
    import app.view as view_module
    from app.part import Part

    source = Path(view_module.__file__).read_text()
    tree = ast.parse(source)
    render = next(n for n in ast.walk(tree) if isinstance(n, ast.FunctionDef) and n.name == "_render")
    calls = {
        ast.unparse(c.func)
        for c in ast.walk(render)
        if isinstance(c, ast.Call) and isinstance(c.func, ast.Attribute)
    }
    assert not {c for c in calls if c.startswith("self.") and c.split(".")[1] in _PARTS}, calls
    hooks = [name for name, value in vars(Part).items() if callable(value) and not name.startswith("_")]
    assert set(hooks) == {
        "draw",
        "robot_changed",
        "set_presenter",
        "client_connected",
        "client_left",
        "close",
    }
    for hook in hooks:
        assert f'self._each("{hook}"' in source, hook


_PARTS = {
    "controls", "plots", "options", "zooms", "phase", "landscape", "text", "downloads", "settings_files",
    "recordings", "scene", "instruments", "lessons", "last_settings", "framing", "notices",
}  # fmt: skip
