"""The text of a view: the status line, the Live metrics and the equations being simulated, redrawn
at each plot pass from the snapshot (`app.text.markdown` writes them; this part puts them on the page)."""

from __future__ import annotations

from typing import Any

from ..part import Frame, Part
from .markdown import equations_markdown, metrics_markdown, status_markdown

METRICS_WINDOW = 3.0
"""The span the Live metrics are taken over [s]."""


class TextPanels(Part):
    """The status line, the metrics table and the equations, in markdown handles the view placed."""

    def __init__(self, status: Any, metrics: Any, equations: Any) -> None:
        self.status, self.metrics, self.equations = status, metrics, equations
        self._equations_of: object = None  # the config the equations were last written for

    def draw(self, frame: Frame) -> None:
        snap = frame.snap
        if snap is None or not frame.plot:
            return
        self.status.content = status_markdown(snap)
        self.metrics.content = metrics_markdown(snap, METRICS_WINDOW)
        if snap.settings.config != self._equations_of:
            self.equations.content = equations_markdown(snap)
            self._equations_of = snap.settings.config
