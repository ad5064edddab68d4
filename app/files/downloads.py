"""The Export folder's files for one view: Download CSV, Export PNG and Record, sent to the page that
clicked, within bounds that hold whatever the pages do.

- CSVs: one download at a time per page, at most MAX_DOWNLOADS on their way over all pages, each on
  a thread of its own (not viser's callback pool); a page that has not taken a download within
  DOWNLOAD_TIMEOUT gets no more (it is not reading). So the server holds at most MAX_DOWNLOADS sets
  of CSVs for downloads.
- PNG and Record: built in the export worker process (`exports`), one at a time per page and
  MAX_BUILDS over all pages and views.
"""

from __future__ import annotations

import collections
import logging
import threading
import time
from typing import TYPE_CHECKING

import viser

from smc_core import REGISTRY, SmcError

from ..part import Part
from . import worker as exports

if TYPE_CHECKING:
    from ..view_api import ViewApi

log = logging.getLogger(__name__)

DOWNLOAD_TIMEOUT = 30.0  # [s] a browser that has not taken a download by then is not reading
MAX_DOWNLOADS = 4  # downloads on their way at once, over all browsers
MAX_BUILDS = 2  # PNGs and recordings built at once, over all pages and views (each takes a core)
_BUILDS = threading.BoundedSemaphore(MAX_BUILDS)


class Downloads(Part):
    """The Export folder's three buttons of one view."""

    def __init__(self, view: ViewApi, stop: threading.Event) -> None:
        self._view, self._stop = view, stop
        gui = view.server.gui
        self.download = gui.add_button(
            "Download CSV", icon=viser.Icon.DOWNLOAD, hint="same columns as smc-sim run"
        )
        self.png = gui.add_button(
            "Export PNG", icon=viser.Icon.PHOTO, hint="the plot window at every step, for a slide"
        )
        self.record = gui.add_button(
            "Record", icon=viser.Icon.PACKAGE, hint="a zip: settings, CSVs, metrics and the arms' recording"
        )
        self.download.on_click(self._download)
        self.png.on_click(lambda event: self._send_built(event, "smc-lab-plots.png", self.plot_png))
        self.record.on_click(lambda event: self._send_built(event, "smc-lab-session.zip", self.bundle))
        self.counts: collections.Counter[str] = collections.Counter()
        """Downloads "sent" and "refused" (a click while that browser's previous one was on its way)."""
        self._sending: set[int] = set()  # clients whose download is on its way
        self._stalled: set[int] = set()  # clients that did not take a download in time
        self._lock = threading.Lock()
        self._cache_lock = threading.Lock()
        self._cache: tuple[int, dict[str, bytes]] | None = None

    @property
    def buttons(self) -> tuple[viser.GuiButtonHandle, ...]:
        """The three buttons (a watching page may use them: they change nothing on the server)."""
        return (self.download, self.png, self.record)

    def plot_png(self) -> bytes:
        """The plot window the pages show (ending at the shown instant), drawn with matplotlib
        from the logs at every step, as PNG bytes."""
        live = self._view.live
        snap = live.snapshot()
        if snap is None or not snap.runs:
            raise SmcError("no run to draw yet")
        logs = live.export_logs()
        t1 = snap.t
        t0 = max(0.0, t1 - snap.settings.plot_window)
        names = " and ".join(REGISTRY[r.name].label for r in snap.runs)
        title = f"{names}, t = {t0:.2f} to {t1:.2f} s, dt = {snap.settings.config.dt * 1e3:g} ms"
        return exports.window_png(logs, t0, t1, snap.settings.config.dt, title)  # (in a worker process)

    def bundle(self) -> bytes:
        """Record's zip of the run the view shows now."""
        from .record import bundle

        return bundle(self._view)

    def _download(self, event: viser.GuiEvent) -> None:
        """Send the CSVs to the browser that clicked (see the module's docstring for the bounds)."""
        client = event.client
        if client is None:
            return
        with self._lock:
            if client.client_id in self._stalled:
                busy = "Your browser has not taken the last download; reload the page."
            elif client.client_id in self._sending:
                busy = "The previous download has not arrived yet."
            elif len(self._sending) >= MAX_DOWNLOADS:
                busy = f"{MAX_DOWNLOADS} downloads are on their way to other browsers; try again shortly."
            else:
                busy = None
                self._sending.add(client.client_id)
            self.counts["refused" if busy else "sent"] += 1
        if busy:
            client.add_notification("Download in progress", busy, auto_close_seconds=5)
            return
        threading.Thread(target=self._send_download, args=(client,), name="smc-download", daemon=True).start()

    def _send_built(self, event: viser.GuiEvent, name: str, build) -> None:
        """Build a file on a thread of its own (in the export worker), then send it to the page that
        asked; one at a time per page."""
        client = event.client
        if client is None:
            return
        with self._lock:
            if client.client_id in self._sending:
                client.add_notification(
                    "Export in progress", "the last file is on its way", auto_close_seconds=4
                )
                return
            if not _BUILDS.acquire(blocking=False):
                client.add_notification(
                    "Exports busy",
                    f"{MAX_BUILDS} files are being built for other pages; try again in a moment",
                    auto_close_seconds=5,
                )
                return
            self._sending.add(client.client_id)

        def send() -> None:
            try:
                data = build()
                if client.client_id in self._view.server.get_clients():
                    client.send_file_download(name, data, save_immediately=True)
            except Exception as exc:  # a page that left, or nothing to draw yet
                log.warning("%s: %s", name, exc)
            finally:
                _BUILDS.release()
                with self._lock:
                    self._sending.discard(client.client_id)

        threading.Thread(target=send, name="smc-export", daemon=True).start()

    def _csv_files(self) -> dict[str, bytes]:
        """The current run's CSVs, built once per published snapshot (paused clicks share them)."""
        live = self._view.live
        with self._cache_lock:
            snap = live.snapshot()
            seq = snap.seq if snap is not None else -1
            if self._cache is None or self._cache[0] != seq:
                self._cache = None  # let the old copy go before the new one is built
                files = {f"{name}.csv": text.encode() for name, text in live.export_csv().items()}
                self._cache = (seq, files)
            return self._cache[1]

    def _send_download(self, client: viser.ClientHandle) -> None:
        try:
            files = self._csv_files()
            for name, data in files.items():
                if client.client_id not in self._view.server.get_clients():
                    return  # it left while the files were built
                client.send_file_download(name, data, save_immediately=True)
            names = " and ".join(files)
            del files
            if not self._wait_sent(client, lambda m: isinstance(m, viser._messages.FileTransferPart)):
                return
            # Queued after the parts left the buffer, this leaves it only once they have been sent.
            done = client.add_notification("Download sent", names, auto_close_seconds=4)
            uuid = done._impl.uuid
            self._wait_sent(client, lambda m: getattr(m, "uuid", None) == uuid)
        except Exception:  # a client that left mid-way, say: the dashboard goes on
            log.warning("download to client %d failed", client.client_id, exc_info=False)
        finally:
            with self._lock:
                self._sending.discard(client.client_id)

    def _wait_sent(self, client: viser.ClientHandle, pending) -> bool:
        """Wait until no message matching `pending` is left in the client's outgoing buffer.

        False if the client left, the view is closing or DOWNLOAD_TIMEOUT passed first.
        """
        deadline = time.monotonic() + DOWNLOAD_TIMEOUT
        while _queued(client, pending):
            if client.client_id not in self._view.server.get_clients() or self._stop.is_set():
                return False
            if time.monotonic() > deadline:
                with self._lock:
                    self._stalled.add(client.client_id)
                return False
            time.sleep(0.1)
        return True


def _queued(client: viser.ClientHandle, pending) -> list:
    """Messages matching `pending` still waiting in this client's outgoing buffer (viser 1.1)."""
    buffer = client._websock_connection._state.message_buffer
    with buffer.buffer_lock:
        return [m for m in buffer.message_from_id.values() if pending(m)]


def queued_download_bytes(client: viser.ClientHandle) -> int:
    """Bytes of file downloads still waiting in this client's outgoing buffer."""
    parts = _queued(client, lambda m: isinstance(m, viser._messages.FileTransferPart))
    return sum(len(m.content) for m in parts)
