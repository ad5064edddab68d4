"""Save settings and Load settings: every setting of the run as a JSON file (`smc_core.settings_file`).

Save downloads the settings in force (arm, controllers, every gain per joint, plant, task, dt,
duration, kicks) to the browser that clicked; `smc-sim run --config FILE` runs that file and logs
what the dashboard's run logs. Load reads one, checks it whole (the core's validation, and that
this dashboard can show it: its dt is one of the menu's, its arm is one it serves) and applies it
only then; any problem is one message to that browser, and nothing changes.
"""

from __future__ import annotations

import logging
import math
from typing import TYPE_CHECKING

import viser

from smc_core import ConfigError, SmcError, robots
from smc_core.live import MODES, LiveSettings
from smc_core.run_settings import RUN_SETTINGS
from smc_core.settings_file import RobotChoice, Settings, dumps, loads

from ..part import Part

if TYPE_CHECKING:
    from ..view_api import ViewApi

log = logging.getLogger(__name__)

FILE_NAME = "smc-lab-settings.json"


def mode_for(controllers: tuple[str, ...]) -> str:
    """The Controller menu's mode that runs these controllers (ConfigError if none does)."""
    for mode, names in MODES.items():
        if set(names) == set(controllers):
            return mode
    raise ConfigError(f"settings file: the dashboard cannot run {', '.join(controllers)} together")


def live_settings(settings: Settings) -> LiveSettings:
    """The live run's settings for a file's, if this dashboard can run them (the core's checks,
    and a dt of the menu's); ConfigError otherwise. The arm is the caller's to check."""
    mode = mode_for(settings.controllers)
    config = settings.config
    live = LiveSettings(mode=mode, config=config)  # type: ignore[arg-type]  # the core's checks first
    dts = RUN_SETTINGS["dt"].choices
    if not any(math.isclose(v, config.dt, rel_tol=1e-12) for v, _ in dts):
        raise ConfigError(
            f"settings file: dt = {config.dt * 1e3:g} ms is not one of the dashboard's "
            f"({', '.join(w for _, w in dts)}); smc-sim run --config runs it"
        )
    return live


class SettingsFiles(Part):
    """The Save settings and Load settings buttons (in the Export folder)."""

    def __init__(self, view: ViewApi) -> None:
        self._view = view
        gui = view.server.gui
        self.save = gui.add_button(
            "Save settings",
            icon=viser.Icon.DOWNLOAD,
            hint="every setting as JSON (smc-sim run --config FILE)",
        )
        self.load = gui.add_upload_button(
            "Load settings",
            icon=viser.Icon.UPLOAD,
            mime_type="application/json",
            hint="a saved settings file",
        )
        self.save.on_click(self._save)
        self.load.on_upload(self._load)

    def current(self) -> Settings:
        """The settings in force, as a file holds them."""
        view = self._view
        applied = view.controls.applied
        name = view.robot_name
        model = view.current_model
        robot = RobotChoice(name) if name != "custom" else RobotChoice(name, str(model.path), model.ee_frame)
        return Settings(robot, MODES[applied.mode], applied.config)

    def _save(self, event: viser.GuiEvent) -> None:
        if event.client is None:
            return
        text = dumps(self.current())
        event.client.send_file_download(FILE_NAME, text.encode(), save_immediately=True)

    def _load(self, event: viser.GuiEvent) -> None:
        client = event.client
        uploaded = self.load.value
        try:
            self.apply(loads(uploaded.content))
        except SmcError as exc:
            log.info("settings file %r refused: %s", uploaded.name, exc)
            if client is not None:
                client.add_notification("Settings not loaded", str(exc), color="red", auto_close_seconds=10)
            return
        if client is not None:
            client.add_notification("Settings loaded", uploaded.name, auto_close_seconds=4)

    def apply(self, settings: Settings) -> None:
        """Run these settings (switching the arm if the file is for another); ConfigError, with
        nothing changed, if this dashboard cannot."""
        view = self._view
        mode = live_settings(settings).mode
        config = settings.config
        robot = settings.robot
        if robot.name not in view.robot_names:
            raise ConfigError(f"settings file: the arm {robot.name!r} is not one this dashboard serves")
        if robot.name == "custom" and robot.urdf != str(view.current_model.path):
            raise ConfigError(
                f"settings file: it is for the URDF {robot.urdf}: start the dashboard with --urdf"
            )
        if robot.lock:
            raise ConfigError("settings file: extra locked joints are for smc-sim run --config only")
        if robot.name == view.robot_name:
            n = view.current_model.n
        else:  # the arm it is for, checked before switching: a refused file changes nothing
            try:
                n = robots.resolve(robot.name)[1].n
            except SmcError as exc:
                raise ConfigError(f"settings file: cannot load the arm {robot.name!r}: {exc}") from None
        if len(config.initial_offset) != n:
            raise ConfigError(
                f"settings file: {len(config.initial_offset)} joints, the arm {robot.name!r} has {n}"
            )
        if robot.name != view.robot_name:
            try:
                view.change_robot(robot.name)
            except SmcError as exc:
                raise ConfigError(
                    f"settings file: could not switch to the arm {robot.name!r}: {exc}"
                ) from None
            if len(config.initial_offset) != view.current_model.n:
                raise ConfigError(f"settings file: could not switch to the arm {robot.name!r}")
        view.controls.load_config(config, mode)  # type: ignore[arg-type]
