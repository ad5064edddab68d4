"""The dashboard's structure: no import circle (type-only imports included), small modules, and a
host, views and parts that meet through narrow interfaces."""

from __future__ import annotations

import ast
from pathlib import Path

from script_module import load

APP = Path(__file__).resolve().parents[1] / "app"

MAX_MODULE_LINES = 400
MAX_CLASS_LINES = 250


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
    """No import circle in app/, its folders included, type-only imports too: a part depends on
    the narrow interfaces in app/view_api.py, never on the view or the host that builds it."""
    graph = load("rooms").imports("app")
    assert "view_api" in graph["lessons.tab"] and "view" not in graph["lessons.tab"]
    assert _circle(graph) is None, " -> ".join(_circle(graph) or [])


def test_no_room_imports_a_room_above_it_and_the_docs_draw_them_as_they_are():
    """The rooms of app/ (its folders, and the spine's modules) stand on floors, each importing only
    rooms below it, no room holds more than 15 modules, and docs/figures/rooms.md, which the
    architecture page includes, is the house the code builds now (every module listed)."""
    rooms = load("rooms")
    for package in rooms.TREES:
        rooms.floors(rooms.room_graph(package))  # (ValueError on a circle of rooms)
    counts: dict[str, int] = {}
    for name in rooms.modules("app"):
        counts[rooms.room(name)] = counts.get(rooms.room(name), 0) + 1
    assert max(counts.values()) <= 15 and len(counts) <= 16, counts
    committed = (APP.parent / "docs" / "figures" / "rooms.md").read_text()
    assert committed == rooms.page(), "run scripts/rooms.py"
    for name in rooms.modules("app"):
        assert f"`{name.split('.')[-1]}`" in committed, name
    assert '--8<-- "figures/rooms.md"' in (APP.parent / "docs" / "architecture.md").read_text()


def test_the_dashboards_modules_and_classes_stay_small():
    """No module of app/ (its folders included) over 400 lines, no class over 250."""
    paths = sorted(APP.rglob("*.py"))
    lines = {str(p.relative_to(APP)): len(p.read_text().splitlines()) for p in paths}
    assert {name: n for name, n in lines.items() if n > MAX_MODULE_LINES} == {}
    long_classes = {}
    for path in paths:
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
    for path in APP.rglob("*.py"):
        text = path.read_text()
        assert "__new__(" not in text, path.name
        if path != APP / "view.py":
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
