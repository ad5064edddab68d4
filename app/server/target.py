"""One page as the "server" of a dashboard view: its own GUI and scene (viser's per-client APIs).

The dashboard's parts (controls, plots, scene, instruments, ...) build on an object with viser's
server interface: `gui`, `scene`, `atomic()`, `initial_camera`, `get_clients()`, the connect and
disconnect hooks. `ClientTarget` gives that interface over one connected page, so that the same parts
make a page's private view (--sandbox) without a line of their own changed.
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from typing import Any

import viser


class _InitialCamera:
    """A view's default camera: a page's view frames that page's own camera instead."""

    position: Any = None
    look_at: Any = None


class ClientTarget:
    """viser's server interface, over one page."""

    def __init__(self, server: viser.ViserServer, client: viser.ClientHandle) -> None:
        self._server = server
        self.client = client
        self.gui = client.gui
        self.scene = client.scene
        self.initial_camera = _InitialCamera()
        self._left: list[Callable[[viser.ClientHandle], Any]] = []

    def atomic(self) -> Any:
        return self.client.atomic()

    def get_clients(self) -> dict[int, viser.ClientHandle]:
        """This page, while it is connected."""
        connected = self.client.client_id in self._server.get_clients()
        return {self.client.client_id: self.client} if connected else {}

    def on_client_connect(self, callback: Callable[[viser.ClientHandle], Any]) -> None:
        callback(self.client)  # it is connected already

    def on_client_disconnect(self, callback: Callable[[viser.ClientHandle], Any]) -> None:
        self._left.append(callback)

    def client_left(self) -> None:
        """Run the disconnect hooks (the sandbox calls this when the page leaves)."""
        for callback in self._left:
            callback(self.client)

    def get_host(self) -> str:
        return self._server.get_host()

    def get_port(self) -> int:
        return self._server.get_port()

    def get_event_loop(self) -> asyncio.AbstractEventLoop:
        return self._server.get_event_loop()

    def stop(self) -> None:
        """Take the view off the page (the server goes on serving the others)."""
        if self.client.client_id in self._server.get_clients():
            self.gui.reset()
            self.scene.reset()
