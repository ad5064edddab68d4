"""Write the dashboard's and the core's rooms, as the architecture page includes them.

    .venv/bin/python scripts/rooms.py          # writes docs/figures/rooms.md

Read from the code: every module of app/ and src/smc_core/ with the first line of its docstring,
grouped by its folder (a room), and for each room the rooms its modules import. The rooms are
listed top down: a room imports only rooms listed below it. tests/test_structure.py recomputes the
page and fails when the committed one differs, or when a room imports one above it.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "figures" / "rooms.md"
TREES = {"app": ROOT / "app", "smc_core": ROOT / "src" / "smc_core"}
"""Each package and its folder."""


def modules(package: str) -> dict[str, Path]:
    """Each module of the package by its dotted name inside it ("charts.zoom"; "view")."""
    folder = TREES[package]
    out = {}
    for path in sorted(folder.rglob("*.py")):
        parts = path.relative_to(folder).with_suffix("").parts
        if parts[-1] == "__init__" and len(parts) == 1:
            continue
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


def room(name: str) -> str:
    """A module's room: its folder, or the module itself beside the package's __init__ (the
    spine: host, view, part, ...)."""
    return name.split(".")[0]


def imports(package: str) -> dict[str, set[str]]:
    """Each module and the package's modules it imports, at run time or for types only."""
    found_modules = modules(package)
    graph: dict[str, set[str]] = {}
    for name, path in found_modules.items():
        here = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
        found: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if not isinstance(node, ast.ImportFrom):
                continue
            if node.level:
                base = here[: len(here) - (node.level - 1)] if node.level > 1 else list(here)
                target = [*base, *(node.module.split(".") if node.module else [])]
            elif node.module and node.module.split(".")[0] in (package, "smc_lab"):
                target = node.module.split(".")[1:]
            else:
                continue
            for alias in node.names:  # (from . import a, from .room import module)
                for candidate in (".".join([*target, alias.name]), ".".join(target)):
                    if candidate in found_modules:
                        found.add(candidate)
                        break
        graph[name] = found - {name}
    return graph


def room_graph(package: str) -> dict[str, set[str]]:
    """Each room and the rooms its modules import."""
    graph: dict[str, set[str]] = {}
    for name, targets in imports(package).items():
        graph.setdefault(room(name), set()).update(room(t) for t in targets)
    return {r: t - {r} for r, t in graph.items()}


def floors(graph: dict[str, set[str]]) -> list[str]:
    """The rooms top down (each imports only rooms after it); ValueError on a circle."""
    order: list[str] = []
    left = dict(graph)
    while left:
        ground = sorted(r for r, t in left.items() if not (t & set(left)))
        if not ground:
            raise ValueError(f"rooms in a circle: {sorted(left)}")
        order[:0] = ground
        for r in ground:
            del left[r]
    return order


def summary(path: Path) -> str:
    """The first line of a module's docstring."""
    doc = ast.get_docstring(ast.parse(path.read_text())) or ""
    first = re.split(r"\.\s+(?=[A-Z`])", doc.split("\n\n")[0].replace("\n", " "))[0]
    return first.rstrip(".").replace("|", "\\|").replace("[", "\\[")  # (a table's cell, no link)


def page() -> str:
    """The snippet: per package, its rooms top down, with their modules and what they import."""
    out = []
    for package in TREES:
        graph = room_graph(package)
        found = modules(package)
        out += [f"**`{package}`**, top down (a room imports only rooms below it):", ""]
        out += ["| room | imports | module: what it is for |", "|---|---|---|"]
        for r in floors(graph):
            names = [n for n in found if room(n) == r and n != r]
            what = "<br>".join(f"`{n.split('.')[-1]}`: {summary(found[n])}" for n in names)
            if found[r].name == "__init__.py":  # a folder: what the room is for, then its modules
                what = f"_{summary(found[r])}_<br>" + what
            else:
                what = summary(found[r])
            uses = ", ".join(f"`{t}`" for t in sorted(graph[r])) or "–"
            name = f"`{r}/`" if found[r].name == "__init__.py" else f"`{r}`"
            out.append(f"| {name} | {uses} | {what} |")
        out.append("")
    return "\n".join(out)


def main() -> None:
    OUT.write_text(page())


if __name__ == "__main__":
    main()
