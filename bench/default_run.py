"""The dashboard's default run, as the benchmarks of the live run's pieces build it: the arm3, its
settings, its joint reference, and a simulation per controller of its mode (compare: SMC and
USOSMO-SMC)."""

from __future__ import annotations

import dataclasses

from smc_core import RobotModel, robots
from smc_core.live import MODES, LiveSettings
from smc_core.reference import Reference
from smc_core.simulation import Simulation, make_reference


def default_run() -> tuple[LiveSettings, RobotModel, Reference]:
    """The default arm's live settings, model and joint reference."""
    spec = robots.get("arm3")
    model = robots.load_model(spec)
    settings = LiveSettings(config=robots.robot_config(spec, model))
    return settings, model, make_reference(model, settings.config)


def simulations(settings: LiveSettings, model: RobotModel, ref: Reference) -> list[Simulation]:
    """A fresh simulation of each controller the settings' mode runs."""
    return [
        Simulation(dataclasses.replace(settings.config, controller=n), model, ref)
        for n in MODES[settings.mode]
    ]
