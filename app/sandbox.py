"""--sandbox: each student's page gets a private run of its own; the presenter's run is untouched.

In sandbox mode nothing is shared on the page: every page gets a view of its own (viser's per-page
GUI and scene, through `ClientTarget`), built when it connects. The presenter's pages (on the
server's machine, or any page once it has entered the presenter key) view the presenter's run; every
other page views a private run of its own, which starts from the arm's defaults and which only that
page drives; it simulates in one of the host's worker processes (`smc_core.live.RunWorkers`). A page
that enters the key gives up its private run for the presenter's. At most `limit` private runs go
at once (how many keep real time: docs/performance.md; a run that cannot says so on its page); a
page beyond that is told so and watches the presenter's run (a view whose controls are greyed and
refused, `MessageGuard.read_only`) until it enters the key, or reloads once a place is free.

Each page's view is built, traded for the presenter's and closed under that page's own lock, so
that a key entered while the view is being built, or a page leaving meanwhile, waits its turn. A
page's view is built, and closed when it leaves, on a thread of its own that ends with the job (at
most BUILDS views are built at once), not on viser's callback pool: that pool keeps every thread it
ever started, and a class arriving at once left it as many threads as views were built together.
"""

from __future__ import annotations

import contextlib
import logging
import threading
from typing import TYPE_CHECKING

import viser

from .access.classroom import send_to_page

if TYPE_CHECKING:
    from .view import View
    from .view_api import SandboxHost

log = logging.getLogger(__name__)

BUILDS = 2
"""Views built at once (each holds the interpreter for a fraction of a second: more at once would
only share it); a page beyond waits its turn."""
FULL = (
    "**No private run is free** (this server runs {limit} at most): this page watches the "
    "presenter's run. Reload it once a student has left, or enter the presenter key to drive."
)


class Sandbox:
    """The views of a sandbox dashboard, by page."""

    def __init__(self, owner: SandboxHost, limit: int) -> None:
        assert owner.classroom is not None
        self._owner = owner
        self.limit = limit
        self._lock = threading.Lock()  # guards the maps below (held briefly)
        self._page_locks: dict[int, threading.Lock] = {}  # one per page: its view's life
        self.views: dict[int, View] = {}
        """Each page's view (by client id)."""
        self.private: set[int] = set()
        """The pages whose view is a private run."""
        self._gone: set[int] = set()
        """The pages that have left (a view still being built for one is closed once built)."""
        self._closed = False
        self._builds = threading.BoundedSemaphore(BUILDS)
        owner.classroom.on_driver.append(self._promoted)
        owner.server.on_client_connect(self._connected)
        owner.server.on_client_disconnect(self._left)

    def _page_lock(self, client_id: int) -> threading.Lock:
        with self._lock:
            return self._page_locks.setdefault(client_id, threading.Lock())

    def _connected(self, client: viser.ClientHandle) -> None:
        """(viser's pool) Take the page's lock at once, so that a key entered meanwhile waits for
        the view, and build the view on a thread of its own, which releases the lock (a Lock may
        be released by another thread than the one that took it)."""
        lock = self._page_lock(client.client_id)
        lock.acquire()
        try:
            threading.Thread(
                target=self._build, args=(client, lock), name="smc-sandbox-build", daemon=True
            ).start()
        except BaseException:
            lock.release()
            raise

    def _build(self, client: viser.ClientHandle, lock: threading.Lock) -> None:
        """The page's view, a private run's or the presenter's (its page lock held, released here)."""
        classroom = self._owner.classroom
        assert classroom is not None
        try:
            presenter = classroom.may_drive(client.client_id)
            with self._lock:
                full = not presenter and len(self.private) >= self.limit
                if not presenter and not full:
                    self.private.add(client.client_id)  # (held while the view builds)
            classroom.admit(client, FULL.format(limit=self.limit) if full else None)
            if full:  # it watches the presenter's run: its view's own controls change nothing
                self._owner.guard.read_only.add(client.client_id)
            self._open(client, private=not presenter and not full, read_only=full)
        finally:
            lock.release()

    def _open(self, client: viser.ClientHandle, *, private: bool, read_only: bool = False) -> None:
        """Build the page's view (its page lock held); `read_only`: its controls greyed before it is
        published."""
        with self._lock:
            if client.client_id in self._gone:
                self.private.discard(client.client_id)
                return
        try:
            with self._builds:
                view = self._owner.view_for(client, private=private)
        except Exception:  # a page that left while its view was built, say
            log.warning("could not build the view of client %d", client.client_id, exc_info=True)
            with self._lock:
                self.private.discard(client.client_id)
            return
        if read_only:
            _grey(client, self._owner.guard.open_inputs)
        with self._lock:
            gone = client.client_id in self._gone or self._closed
            if not gone:
                self.views[client.client_id] = view
            if not private or gone:
                self.private.discard(client.client_id)
        if gone:  # it left while its view was built (its leaving found no view to close)
            view.close()

    def _promoted(self, client: viser.ClientHandle) -> None:
        """The page entered the presenter key: its private run gives way to the presenter's."""
        self._owner.guard.read_only.discard(client.client_id)
        with self._page_lock(client.client_id):
            with self._lock:
                view = self.views.pop(client.client_id, None)
                self.private.discard(client.client_id)
            if view is not None:
                view.close()
            self._open(client, private=False)

    def rebuild_shared(self, *, but: View) -> None:
        """The presenter's run changed its arm from one page: the other pages that view it get a
        view of the new arm (on a thread of their own, one after another)."""
        with self._lock:
            pages = [cid for cid, view in self.views.items() if not view.private_view and view is not but]
        clients = self._owner.server.get_clients()

        def rebuild() -> None:
            for cid in pages:
                client = clients.get(cid)
                if client is None:
                    continue
                with self._page_lock(cid):
                    with self._lock:
                        view = self.views.pop(cid, None)
                    if view is None or view.private_view:
                        continue
                    view.close()
                    self._open(client, private=False)

        threading.Thread(target=rebuild, name="smc-sandbox-rebuild", daemon=True).start()

    def _left(self, client: viser.ClientHandle) -> None:
        """(viser's pool) The page left: its view is closed on a thread of its own (once a build
        under way is done)."""
        with self._lock:
            self._gone.add(client.client_id)
        threading.Thread(
            target=self._close_page, args=(client,), name="smc-sandbox-close", daemon=True
        ).start()

    def _close_page(self, client: viser.ClientHandle) -> None:
        with self._page_lock(client.client_id):
            with self._lock:
                view = self.views.pop(client.client_id, None)
                self.private.discard(client.client_id)
                self._page_locks.pop(client.client_id, None)  # (ids are not reused: it stays gone)
            if view is not None:
                view.server.client_left()
                view.close()
        self._owner.guard.read_only.discard(client.client_id)

    def close(self) -> None:
        with self._lock:
            self._closed = True  # (a view being built now is closed once built)
            views, self.views = list(self.views.values()), {}
        for view in views:
            view.close()


def _grey(client: viser.ClientHandle, open_inputs: set[str]) -> None:
    """Grey out a watching page's own controls (they are refused anyway), but for the boxes it may
    still use (the presenter key, its zoom) and `open_inputs` (the downloads: a watcher may take the
    run home, as a classroom's watchers do)."""
    from .server.page_script import ZOOM_LABEL

    for uuid, handle in list(client.gui._gui_input_handle_from_uuid.items()):
        label = getattr(handle, "label", "")
        if label in ("Presenter key", ZOOM_LABEL) or uuid in open_inputs or getattr(handle, "disabled", True):
            continue
        if isinstance(handle, viser.GuiButtonGroupHandle):  # (its setter refuses: the page does not)
            send_to_page(client, uuid, {"disabled": True})
        else:
            with contextlib.suppress(Exception):
                handle.disabled = True
