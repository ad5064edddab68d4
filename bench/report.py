"""What a benchmark prints, also written as Markdown for the docs to include (`--markdown FILE`):
the tables in the documentation are the benchmarks' own output, never typed in by hand."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any


class Report:
    """Call it as `print`; `save` writes what went to stdout (a "# " title becomes a caption)."""

    def __init__(self) -> None:
        self.lines: list[str] = []

    def __call__(self, *parts: Any, **kwargs: Any) -> None:
        text = " ".join(str(p) for p in parts)
        print(text, **kwargs)
        if kwargs.get("file") in (None, sys.stdout):
            self.lines.append(text)

    def save(self, path: Path | None) -> None:
        """Write the report to `path` (nothing without one)."""
        if path is None:
            return
        lines = []
        for line in "\n".join(self.lines).splitlines():
            if line.startswith("# "):  # a title: a caption, set off from the table below it
                lines += [f"*{line[2:].strip()}*", ""]
            else:
                lines.append(line)
        lines = [x for i, x in enumerate(lines) if x.strip() or (i and lines[i - 1].strip())]
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text("\n".join(lines).strip() + "\n")


def print_and_write(lines: list[str], path: Path | None) -> None:
    """Print a finished report, and write it to `path` as well (nothing more without one)."""
    report = Report()
    report("\n".join(lines))
    report.save(path)


def markdown_option(parser: argparse.ArgumentParser) -> None:
    """The `--markdown FILE` option."""
    parser.add_argument(
        "--markdown", type=Path, default=None, help="also write the report there (for the docs)"
    )
