"""A drag-zoom's detail: the zoomed range of a chart at every control step, for the page that zoomed.

The shared charts hold at most 128 buckets per window (app/host.py PLOT_POINTS), so drag-zooming
one only enlarges its buckets. The page script (app/page_script.py) reports a page's zoom, as
"chart t0 t1", in that page's own hidden text box; the page then gets a panel of its own, docked
under its controls (it hides neither the arms nor the plots), with that chart over that range:
every control step when the range holds at most DETAIL_POINTS of them (the torque drawn as the
steps it is held for, as a scope draws them), else bands of the power of two of steps that fits.
It follows the run while it plays (the zoomed range moves with the window) and closes when the
page zooms out (double-click) or leaves. Zooming changes nothing for anyone else, so a watching
page may zoom too.
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import math
import threading
from collections.abc import Callable
from typing import Any

import viser

from smc_core.live import LiveSnapshot, Run

from .page_script import ZOOM_LABEL
from .part import Frame, Part
from .plots import CHARTS, Plots, PlotView
from .target import ClientTarget

log = logging.getLogger(__name__)

DETAIL_POINTS = 2000
"""At most this many rows per controller in a page's zoom detail: a range of up to 2000 control
steps (2 s at 1 ms, 0.2 s at 0.1 ms) is every step; a longer one is bands that fit."""
LONGEST = 25.0
"""The longest range a page may ask for [s] (more than the longest plot window)."""


@dataclasses.dataclass
class _Detail:
    panel: Any
    plots: Plots
    request: tuple[str, float, float]
    drawn: tuple | None = None


class Zooms(Part):
    """Each page's zoom box and, while it is zoomed, its detail panel."""

    def __init__(
        self,
        server: Any,
        live: Run,
        open_inputs: set[str],
        view: Callable[[], PlotView],
    ) -> None:
        self._server = server
        self._live = live
        self._open_inputs = open_inputs
        self._view = view
        self._lock = threading.Lock()
        self._boxes: dict[int, viser.GuiInputHandle] = {}
        self._details: dict[int, _Detail] = {}

    def connected(self, client: viser.ClientHandle) -> None:
        """Give the page its (hidden) zoom box."""
        box = client.gui.add_text(ZOOM_LABEL, "", order=1e9, hint="the page script's drag-zoom")
        with self._lock:
            self._boxes[client.client_id] = box
        self._open_inputs.add(box._impl.uuid)  # a zoom is the page's own: watchers may zoom

        def moved(_event: viser.GuiEvent) -> None:
            try:
                self._asked(client, str(box.value))
            except Exception:  # a zoom must never take the page down
                log.exception("zoom detail")

        box.on_update(moved)

    def left(self, client_id: int) -> None:
        with self._lock:
            box = self._boxes.pop(client_id, None)
            detail = self._details.pop(client_id, None)
        if box is not None:
            self._open_inputs.discard(box._impl.uuid)
        if detail is not None:
            with contextlib.suppress(Exception):  # (the page has gone: its handles may be too)
                detail.panel.remove()

    def close(self) -> None:
        for client_id in list(self._boxes):
            self.left(client_id)

    def detail(self, client_id: int) -> Plots | None:
        """The page's detail charts while it is zoomed (for tests)."""
        with self._lock:
            found = self._details.get(client_id)
        return found.plots if found is not None else None

    def _asked(self, client: viser.ClientHandle, text: str) -> None:
        request = parse(text)
        with self._lock:
            detail = self._details.get(client.client_id)
            if request is None:
                if detail is not None:
                    del self._details[client.client_id]
            elif detail is not None:
                detail.request = request
        if request is None:
            if detail is not None:
                detail.panel.remove()
            return
        if detail is None:
            detail = self._open(client, request)
        self._draw(detail, self._live.snapshot(), force=True)

    def _open(self, client: viser.ClientHandle, request: tuple[str, float, float]) -> _Detail:
        gui = client.gui
        panel = gui.add_panel()
        tab = panel.add_tab("Zoom")
        # Under the controls (docked left): it hides neither the arms nor the plots.
        panel.dock_below(self._server.gui.main_panel)
        key = request[0]
        target: Any = ClientTarget(self._server, client)  # viser's server interface, over this page
        plots = Plots(target, tab, self._view_for(key), detail=True)
        plots.width = 360  # (the controls column it is docked in)
        detail = _Detail(panel, plots, request)
        with self._lock:
            if client.client_id in self._boxes:
                self._details[client.client_id] = detail
            else:  # it left meanwhile
                panel.remove()
        return detail

    def _view_for(self, key: str) -> PlotView:
        shared = self._view()
        return PlotView(joint=shared.joint, presenter=shared.presenter, charts=(key,))

    def update(self, snap: LiveSnapshot | None) -> None:
        """Redraw every zoomed page's detail from a new snapshot (the render loop calls this)."""
        with self._lock:
            details = list(self._details.values())
        for detail in details:
            try:
                self._draw(detail, snap)
            except Exception:
                log.exception("zoom detail")

    def _draw(self, detail: _Detail, snap: LiveSnapshot | None, force: bool = False) -> None:
        if snap is None or not snap.runs:
            return
        key, t0, t1 = detail.request
        drawn = (snap.seq, detail.request)
        if drawn == detail.drawn and not force:
            return
        detail.drawn = drawn
        view = self._view_for(key)
        if detail.plots.view != view:
            detail.plots.set_view(**view._asdict())
        windows = self._live.detail_windows(t0, t1, DETAIL_POINTS)
        runs = []
        for run in snap.runs:
            window = windows.get(run.name)
            if window is None:
                return
            runs.append(run._replace(window=window, pinned=None))
        detail.plots.update(dataclasses.replace(snap, runs=tuple(runs)))

    def draw(self, frame: Frame) -> None:
        if frame.plot:
            self.update(frame.snap)

    def client_connected(self, client: viser.ClientHandle) -> None:
        self.connected(client)

    def client_left(self, client_id: int) -> None:
        self.left(client_id)


def parse(text: str) -> tuple[str, float, float] | None:
    """ "tau 6.78 6.80" as (chart, t0, t1); None for "" or anything else (a page zoomed out, or a
    box that does not hold a zoom)."""
    parts = text.split()
    if len(parts) != 3 or parts[0] not in CHARTS:
        return None
    try:
        t0, t1 = float(parts[1]), float(parts[2])
    except ValueError:
        return None
    if not (math.isfinite(t0) and math.isfinite(t1) and 0.0 <= t0 < t1 and t1 - t0 <= LONGEST):
        return None
    return parts[0], t0, t1
