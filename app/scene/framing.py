"""Each page's camera, framed on the arms for its own 3-D canvas (the space the docked panels leave:
a narrow one gets a camera further back), again whenever the canvas changes shape."""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any

import numpy as np
import viser

from smc_core import RobotModel
from smc_core.live import MODES, LiveSettings

from ..part import Frame, Part
from .arms import camera_pose

log = logging.getLogger(__name__)


class CameraFraming(Part):
    """The cameras of the pages of `server` (the viser server, or one page's `ClientTarget`)."""

    def __init__(self, server: Any, applied: Callable[[], LiveSettings]) -> None:
        """`applied()`: the settings in force (the arms to frame)."""
        self.server, self._applied = server, applied
        self._framed_mode: str | None = None
        self._aspect: dict[int, float] = {}  # per page: the canvas aspect its camera was framed for

    def frame(self, config, names: tuple[str, ...], clients=None) -> None:
        """Point the cameras at the arms of the controllers `names` following `config`'s task."""
        path = config.task.position(config.times()[::50]) if hasattr(config.task, "position") else None
        if path is None:  # a joint-space task: frame the arm's reach
            path = np.array([[0.9, 0.0, 0.7]])
        position, look_at = camera_pose(path, 1.4, np.radians(50.0), names)
        self.server.initial_camera.position = position
        self.server.initial_camera.look_at = look_at
        for client in (self.server.get_clients() if clients is None else clients).values():
            if client.client_id not in self.server.get_clients():
                continue  # it left (or the guard closed it) before its camera could be framed
            try:
                camera = client.camera
                aspect = camera.aspect if camera.image_width > 0 else 1.4
                position, look_at = camera_pose(path, aspect, camera.fov, names)
                self._aspect[client.client_id] = aspect
                with self.server.atomic():
                    camera.position = position
                    camera.look_at = look_at
            except Exception:  # one browser's odd camera (or one that just left) must not stop the rest
                log.warning("could not frame the camera of client %d", client.client_id)

    def watch(self, client: viser.ClientHandle, applied: Callable[[], LiveSettings]) -> None:
        """Frame a new page's camera for its canvas, and again whenever the canvas changes shape (the
        page is resized, a panel is docked or dragged): the camera messages tell its size."""

        def reframe(camera: viser.CameraHandle) -> None:
            framed = self._aspect.get(client.client_id)
            if camera.image_width > 0 and (framed is None or abs(camera.aspect / framed - 1.0) > 0.05):
                settings = applied()
                self.frame(settings.config, MODES[settings.mode], {client.client_id: client})

        client.camera.on_update(reframe)
        reframe(client.camera)

    def forget(self, client_id: int) -> None:
        """The page left."""
        self._aspect.pop(client_id, None)

    def draw(self, frame: Frame) -> None:
        """Frame the cameras again when the run's controllers change (their arms stand elsewhere)."""
        if frame.snap is not None and frame.snap.settings.mode != self._framed_mode:
            self._framed_mode = frame.snap.settings.mode
            self.frame_applied(frame.snap.settings)

    def frame_applied(self, settings: LiveSettings | None = None, clients=None) -> None:
        """Point the cameras at the arms of `settings` (the settings in force if None)."""
        settings = settings or self._applied()
        self.frame(settings.config, MODES[settings.mode], clients)

    def robot_changed(self, model: RobotModel) -> None:
        self.frame_applied()

    def set_presenter(self, on: bool) -> None:
        self.frame_applied()

    def client_connected(self, client: viser.ClientHandle) -> None:
        self.watch(client, self._applied)

    def client_left(self, client_id: int) -> None:
        self.forget(client_id)
