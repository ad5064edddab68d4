"""Which tabs of the plot panel the pages of a view show, so that the view draws only those.

The page script (app/server/page_script.py) writes the titles of the dock tabs its page shows, as a JSON
list ('["Live plots"]'), into the page's own hidden text box (`TABS_LABEL`) each time they change.
The view's render loop then skips the parts in a tab that none of its pages shows (the live
charts while the page looks at the phase plane; the phase plane, as many bytes as the largest
time chart, while it looks at the live charts) and draws a part at once when a page opens its tab.

Nothing is skipped on a guess: a page that has not reported (its script has not run yet, a script
of its own), or whose report names none of the plot panel's tabs (a panel that one of viser's
releases draws otherwise), counts as showing every tab.
"""

from __future__ import annotations

import json
import threading
from typing import Any

import viser

from ..part import Part
from ..server.page_script import TABS_LABEL

LONGEST_REPORT = 1000
"""A report longer than this [characters] is not one (the page's has a few titles)."""


def parse(text: str, known: frozenset[str]) -> frozenset[str] | None:
    """A page's report as the tabs it shows, of `known` (the plot panel's); None (every tab) for
    anything that is not a JSON list of titles naming at least one of them."""
    if len(text) > LONGEST_REPORT:
        return None
    try:
        titles = json.loads(text)
    except ValueError:
        return None
    if not isinstance(titles, list) or not all(isinstance(t, str) for t in titles):
        return None
    shown = frozenset(titles) & known
    return shown or None


class ShownTabs(Part):
    """Each page's hidden tabs box, and which of `tabs` any page of the view shows."""

    def __init__(self, tabs: tuple[str, ...], open_inputs: set[str]) -> None:
        self.tabs = frozenset(tabs)
        self._open_inputs = open_inputs
        self._lock = threading.Lock()
        self._boxes: dict[int, viser.GuiInputHandle] = {}
        self._shown: dict[int, frozenset[str] | None] = {}  # by page; None: not known, every tab

    def shows(self, tab: str) -> bool:
        """Whether a page of the view may see `tab` (True while the view has no page: nothing is
        known, and a page joining gets the charts as they were last drawn)."""
        with self._lock:
            pages = list(self._shown.values())
        return not pages or any(shown is None or tab in shown for shown in pages)

    def page(self, client_id: int) -> frozenset[str] | None:
        """The tabs this page reported it shows (None: not known; for tests)."""
        with self._lock:
            return self._shown.get(client_id)

    def client_connected(self, client: Any) -> None:
        box = client.gui.add_text(TABS_LABEL, "", order=1e9, hint="the page script's shown tabs")
        with self._lock:
            self._boxes[client.client_id] = box
            self._shown[client.client_id] = None
        self._open_inputs.add(box._impl.uuid)  # (a watching page says what it looks at, too)

        def reported(_event: viser.GuiEvent) -> None:
            shown = parse(str(box.value), self.tabs)
            with self._lock:
                if client.client_id in self._boxes:
                    self._shown[client.client_id] = shown

        box.on_update(reported)

    def client_left(self, client_id: int) -> None:
        with self._lock:
            box = self._boxes.pop(client_id, None)
            self._shown.pop(client_id, None)
        if box is not None:
            self._open_inputs.discard(box._impl.uuid)

    def close(self) -> None:
        for client_id in list(self._boxes):
            self.client_left(client_id)
