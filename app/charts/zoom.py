"""A drag-zoom's detail: the zoomed range of a chart at every control step, for the page that zoomed.

The shared charts hold at most 128 buckets per window (app/host.py PLOT_POINTS), so drag-zooming
one only enlarges its buckets. The page script (app/server/page_script.py) reports a page's zoom, as
"chart t0 t1", in that page's own hidden text box; the page then gets a panel of its own, floating
beside the plot panel (where the eye is), with that chart over that range:
every control step when the range holds at most DETAIL_POINTS of them (the torque drawn as the
steps it is held for, as a scope draws them), else bands of the power of two of steps that fits.
It follows the run while it plays (the zoomed range moves with the window) and closes when the
page zooms out (double-click) or leaves. Zooming changes nothing for anyone else, so a watching
page may zoom too.

A page's zooms are coalesced and paced, so that no page can slow the run for the others (a page
sending 50 zooms a second, each on another chart, held the shared run at 0.0-0.5x real time while
each was drawn in viser's callback threads; bench/bench_zoom_flood.py): the box's callback only
marks the page as asked, and the render loop (`draw`) answers it, reading the box then, so that
the newest ask is the one drawn and the ones between are never computed. A page's draws (an
answer, or following the run) come at most every PAGE_GAP, and after a draw that cost d seconds
of CPU no sooner than d / PAGE_SHARE (a page's zooms take at most that share of a core: a chart
switch, which rebuilds the chart, waits longer); a pass of the render loop draws the pages
waiting longest first, until PASS_BUDGET is spent. One thread draws them all, so a page has at
most one zoom in work at a time, and each reads at most LONGEST of the log and sends at most
DETAIL_POINTS rows per controller.
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import math
import threading
import time
from collections.abc import Callable
from typing import Any

import viser

from smc_core import SmcError
from smc_core.live import LiveSnapshot, Run

from ..part import Frame, Part
from ..server.page_script import ZOOM_LABEL
from ..server.target import ClientTarget
from .plots import CHARTS, Plots, PlotView

log = logging.getLogger(__name__)

DETAIL_POINTS = 2000
"""At most this many rows per controller in a page's zoom detail: a range of up to 2000 control
steps (2 s at 1 ms, 0.2 s at 0.1 ms) is every step; a longer one is bands that fit."""
ZOOM_SIZE = {False: (380.0, 318.0), True: (240.0, 300.0)}
"""A page's zoom panel, floating beside the plot panel [CSS px], in the plain and the presenter
view: it fits the 3-D view's width beside the controls and the plots at 1280 × 720 (410 px, and
250 px beside presenter view's wider plots) with its chart's legend; it covers the arms' bases
(a floating panel can be moved or folded)."""
LONGEST = 25.0
"""The longest range a page may ask for [s] (more than the longest plot window)."""
PAGE_GAP = 0.2
"""The shortest time from one of a page's zoom draws to its next [s] (the plots' period, PLOT_HZ):
a page that asks more often gets its newest ask drawn then, and the ones between never."""
PAGE_SHARE = 0.1
"""At most this share of a core goes to one page's zooms: after a draw that cost d seconds of the
render thread's CPU, the page's next comes no sooner than d / PAGE_SHARE (10 ms: PAGE_GAP; a chart
rebuilt in 40 ms: 0.4 s)."""
PASS_BUDGET = 0.02
"""[s] A pass of the render loop draws the waiting pages' zooms, the longest-waiting first, until
their draws have taken this long (one at least); the others wait for the next pass."""


@dataclasses.dataclass
class _Detail:
    panel: Any
    plots: Plots
    request: tuple[str, float, float]
    drawn: tuple | None = None
    """(snapshot seq, request) of its last draw."""
    drawn_at: float = 0.0
    """When it was last drawn [s, time.perf_counter()]."""


@dataclasses.dataclass
class _Page:
    client: viser.ClientHandle
    box: viser.GuiInputHandle
    asked: float | None = None
    """When the box changed first since the render loop last read it [s, perf_counter]; None: read."""
    next_at: float = 0.0
    """The earliest its next zoom draw may come [s, perf_counter] (PAGE_GAP, PAGE_SHARE)."""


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
        self._pages: dict[int, _Page] = {}
        self._details: dict[int, _Detail] = {}

    def connected(self, client: viser.ClientHandle) -> None:
        """Give the page its (hidden) zoom box."""
        box = client.gui.add_text(ZOOM_LABEL, "", order=1e9, hint="the page script's drag-zoom")
        page = _Page(client, box)
        with self._lock:
            self._pages[client.client_id] = page
        self._open_inputs.add(box._impl.uuid)  # a zoom is the page's own: watchers may zoom

        def moved(_event: viser.GuiEvent) -> None:
            # (viser's callback threads: only mark the page; the render loop reads its box, `draw`)
            with self._lock:
                if page.asked is None:
                    page.asked = time.perf_counter()

        box.on_update(moved)

    def left(self, client_id: int) -> None:
        with self._lock:
            page = self._pages.pop(client_id, None)
            detail = self._details.pop(client_id, None)
        if page is not None:
            self._open_inputs.discard(page.box._impl.uuid)
        if detail is not None:
            with contextlib.suppress(Exception):  # (the page has gone: its handles may be too)
                detail.panel.remove()

    def close(self) -> None:
        for client_id in list(self._pages):
            self.left(client_id)

    def detail(self, client_id: int) -> Plots | None:
        """The page's detail charts while it is zoomed (for tests)."""
        with self._lock:
            found = self._details.get(client_id)
        return found.plots if found is not None else None

    def draw(self, frame: Frame) -> None:
        """Answer the pages whose zoom box changed, and redraw the zoomed pages' details from a newer
        snapshot, each page when its pace allows (PAGE_GAP, PAGE_SHARE), the longest-waiting first,
        within PASS_BUDGET (the render loop calls this at every pass)."""
        snap = frame.snap
        now = time.perf_counter()
        due: list[tuple[float, int]] = []  # (waiting since, page)
        with self._lock:
            for client_id, page in self._pages.items():
                detail = self._details.get(client_id)
                if page.next_at > now:
                    continue
                if page.asked is not None:
                    due.append((page.asked, client_id))
                elif (
                    detail is not None
                    and snap is not None
                    and (detail.drawn is None or detail.drawn[0] != snap.seq)
                ):
                    due.append((detail.drawn_at, client_id))  # (it follows the run)
        spent = 0.0
        for _, client_id in sorted(due):
            if spent >= PASS_BUDGET:
                break
            start, cpu = time.perf_counter(), time.thread_time()
            try:
                self._serve(client_id, snap)
            except SmcError as exc:  # its run's worker was lost (the page is told by the run)
                log.warning("zoom detail: %s", exc)
            except Exception:  # a zoom must never take the page (or the render loop) down
                log.exception("zoom detail")
            took = time.thread_time() - cpu  # (what it cost: not the time it waited for the GIL)
            spent += time.perf_counter() - start
            with self._lock:
                served = self._pages.get(client_id)
                if served is not None:
                    served.next_at = start + max(PAGE_GAP, took / PAGE_SHARE)

    def _serve(self, client_id: int, snap: LiveSnapshot | None) -> None:
        """One draw of a page's zoom: its box's newest value if it changed, else the newer snapshot."""
        with self._lock:
            page = self._pages.get(client_id)
            asked = page is not None and page.asked is not None
            if page is not None:
                page.asked = None  # (before the box is read: a change after this marks it again)
            detail = self._details.get(client_id)
        if page is None:
            return
        if asked:
            self._asked(page.client, str(page.box.value))
        elif detail is not None:
            self._draw(detail, snap)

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
        # Beside the charts it zooms, where the eye is: floating at the 3-D view's bottom right
        # corner, next to the plot panel (docked under the controls, across the screen, it pushed
        # the lesson's text out of view; a page's own panel may dock only beside the controls).
        # (presenter view's wider plot panel leaves the 3-D view some 250 px at 1280 x 720)
        width, height = ZOOM_SIZE[self._view().presenter]
        panel.float(x=-8.0, y=-8.0, width=width, height=height)
        key = request[0]
        target: Any = ClientTarget(self._server, client)  # viser's server interface, over this page
        plots = Plots(target, tab, self._view_for(key), detail=True)
        plots.width = int(width) - 16  # (the floating panel's width, less its margins)
        detail = _Detail(panel, plots, request)
        with self._lock:
            if client.client_id in self._pages:
                self._details[client.client_id] = detail
            else:  # it left meanwhile
                panel.remove()
        return detail

    def _view_for(self, key: str) -> PlotView:
        shared = self._view()
        return PlotView(joint=shared.joint, presenter=shared.presenter, charts=(key,))

    def _draw(self, detail: _Detail, snap: LiveSnapshot | None, force: bool = False) -> None:
        if snap is None or not snap.runs:
            return
        key, t0, t1 = detail.request
        drawn = (snap.seq, detail.request)
        if drawn == detail.drawn and not force:
            return
        detail.drawn, detail.drawn_at = drawn, time.perf_counter()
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
