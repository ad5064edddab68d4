"""How to open the dashboard in Debian's headless Chromium (for the browser tests and screenshots).

Software WebGL (SwiftShader) draws the scene; the background-networking flags keep Chromium from
calling out of a machine that has no network but the package registries.
"""

from __future__ import annotations

from pathlib import Path

CHROMIUM = Path("/usr/bin/chromium")
"""Debian's chromium (playwright's own browser download is not used)."""

CHROMIUM_ARGS = (
    "--headless=new",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
)
"""Command-line flags for a headless run."""
