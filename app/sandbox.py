"""--sandbox: each student's page gets a private run of its own; the presenter's run is untouched.

In sandbox mode nothing is shared on the page: every page gets a view of its own (viser's per-page
GUI and scene, through `ClientTarget`), built when it connects. The presenter's pages (on the
server's machine, or any page once it has entered the presenter key) view the presenter's run; every
other page views a private run, a LiveRun of its own that starts from the arm's defaults, which
only that page drives. A page that enters the key gives up its private run for the presenter's.
At most `limit` private runs go at once (each takes about a fifth of a core at 1× real time, and
in one server process about four keep real time); a page beyond that is told so and may enter the
key, or reload once a place is free.
"""

from __future__ import annotations

import logging
import threading
from typing import TYPE_CHECKING

import viser

if TYPE_CHECKING:
    from .dashboard import Dashboard

log = logging.getLogger(__name__)

FULL = (
    "**No private run is free** (this server runs {limit} at most). Reload this page once a student "
    "has left, or enter the presenter key to view the presenter's run."
)


class Sandbox:
    """The views of a sandbox dashboard, by page."""

    def __init__(self, owner: Dashboard, limit: int) -> None:
        assert owner.classroom is not None
        self._owner = owner
        self.limit = limit
        self._lock = threading.Lock()
        self.views: dict[int, Dashboard] = {}
        """Each page's view (by client id)."""
        self.private: set[int] = set()
        """The pages whose view is a private run."""
        owner.classroom.on_driver.append(self._promoted)
        owner.server.on_client_connect(self._connected)
        owner.server.on_client_disconnect(self._left)

    def _connected(self, client: viser.ClientHandle) -> None:
        classroom = self._owner.classroom
        assert classroom is not None
        presenter = classroom.may_drive(client.client_id)
        with self._lock:
            full = not presenter and len(self.private) >= self.limit
            if not presenter and not full:
                self.private.add(client.client_id)  # (held while the view builds)
        classroom.admit(client, FULL.format(limit=self.limit) if full else None)
        if not full:
            self._open(client, private=not presenter)

    def _open(self, client: viser.ClientHandle, *, private: bool) -> None:
        try:
            view = self._owner.view_for(client, private=private)
        except Exception:  # a page that left while its view was built, say
            log.warning("could not build the view of client %d", client.client_id, exc_info=True)
            with self._lock:
                self.private.discard(client.client_id)
            return
        with self._lock:
            self.views[client.client_id] = view
        if client.client_id not in self._owner.server.get_clients():
            self._left(client)  # it left meanwhile

    def _promoted(self, client: viser.ClientHandle) -> None:
        """The page entered the presenter key: its private run gives way to the presenter's."""
        with self._lock:
            view = self.views.pop(client.client_id, None)
            self.private.discard(client.client_id)
        if view is not None:
            view.close()
        self._open(client, private=False)

    def _left(self, client: viser.ClientHandle) -> None:
        with self._lock:
            view = self.views.pop(client.client_id, None)
            self.private.discard(client.client_id)
        if view is not None:
            view.server.client_left()  # type: ignore[attr-defined]
            view.close()

    def close(self) -> None:
        with self._lock:
            views, self.views = list(self.views.values()), {}
        for view in views:
            view.close()
