"""smc_core: the letter's sliding-mode controllers, USOSMO observer and 3-DOF arm, headless.

>>> from smc_core import SimConfig, run_controllers
>>> smc, usosmo = run_controllers(SimConfig(duration=5.0))

Names are imported on first use (PEP 562): `import smc_core` costs nothing, so that the console
script's first lines run (and install its signal handlers) before pinocchio and numba load.
"""

from __future__ import annotations

import importlib as _importlib
import typing as _typing

if _typing.TYPE_CHECKING:
    from . import robots as robots
    from .controllers import CONTROLLERS as CONTROLLERS
    from .controllers import REGISTRY as REGISTRY
    from .controllers import ControllerInfo as ControllerInfo
    from .controllers import ConventionalSMC as ConventionalSMC
    from .controllers import ObserverSMC as ObserverSMC
    from .controllers import SmcGains as SmcGains
    from .controllers import commanded_acceleration as commanded_acceleration
    from .errors import ConfigError as ConfigError
    from .errors import ModelError as ModelError
    from .errors import SimulationDiverged as SimulationDiverged
    from .errors import SmcError as SmcError
    from .errors import TaskUnreachable as TaskUnreachable
    from .errors import WorkersLost as WorkersLost
    from .experiment import RunResult as RunResult
    from .experiment import RunSummary as RunSummary
    from .experiment import run_controllers as run_controllers
    from .experiment import write_runs as write_runs
    from .ik import IkResult as IkResult
    from .ik import joint_reference as joint_reference
    from .ik import solve_position_ik as solve_position_ik
    from .log import RunLog as RunLog
    from .model import DEFAULT_URDF as DEFAULT_URDF
    from .model import RobotModel as RobotModel
    from .observer import ObserverGains as ObserverGains
    from .observer import observer_step as observer_step
    from .observer import psi1 as psi1
    from .observer import psi2 as psi2
    from .param import Param as Param
    from .param import param as param
    from .parameters import NUMBERS as NUMBERS
    from .parameters import PARAMETERS as PARAMETERS
    from .parameters import Parameter as Parameter
    from .parameters import set_parameters as set_parameters
    from .plant import Disturbance as Disturbance
    from .plant import PlantSettings as PlantSettings
    from .plant import effective_torque as effective_torque
    from .plant import friction_torque as friction_torque
    from .plant import true_acceleration as true_acceleration
    from .reference import Reference as Reference
    from .simulation import SimConfig as SimConfig
    from .simulation import Simulation as Simulation
    from .simulation import Snapshot as Snapshot
    from .simulation import make_reference as make_reference
    from .sliding import sliding_surface as sliding_surface
    from .trajectory import CartesianTask as CartesianTask
    from .trajectory import JointTask as JointTask

_WHERE = {
    "robots": "",
    "CONTROLLERS": "controllers",
    "REGISTRY": "controllers",
    "ControllerInfo": "controllers",
    "ConventionalSMC": "controllers",
    "ObserverSMC": "controllers",
    "SmcGains": "controllers",
    "commanded_acceleration": "controllers",
    "ConfigError": "errors",
    "ModelError": "errors",
    "SimulationDiverged": "errors",
    "SmcError": "errors",
    "TaskUnreachable": "errors",
    "WorkersLost": "errors",
    "RunResult": "experiment",
    "RunSummary": "experiment",
    "run_controllers": "experiment",
    "write_runs": "experiment",
    "IkResult": "ik",
    "joint_reference": "ik",
    "solve_position_ik": "ik",
    "RunLog": "log",
    "DEFAULT_URDF": "model",
    "RobotModel": "model",
    "ObserverGains": "observer",
    "observer_step": "observer",
    "psi1": "observer",
    "psi2": "observer",
    "Param": "param",
    "param": "param",
    "NUMBERS": "parameters",
    "PARAMETERS": "parameters",
    "Parameter": "parameters",
    "set_parameters": "parameters",
    "Disturbance": "plant",
    "PlantSettings": "plant",
    "effective_torque": "plant",
    "friction_torque": "plant",
    "true_acceleration": "plant",
    "Reference": "reference",
    "SimConfig": "simulation",
    "Simulation": "simulation",
    "Snapshot": "simulation",
    "make_reference": "simulation",
    "sliding_surface": "sliding",
    "CartesianTask": "trajectory",
    "JointTask": "trajectory",
}
"""Each public name's module ("" for a module of the package itself)."""


def __getattr__(name: str) -> _typing.Any:
    where = _WHERE.get(name)
    if where is None:
        raise AttributeError(f"module 'smc_core' has no attribute {name!r}")
    value = _importlib.import_module(f".{where or name}", __name__)
    if where:
        value = getattr(value, name)
    globals()[name] = value  # (looked up once)
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


__all__ = [
    "CONTROLLERS",
    "DEFAULT_URDF",
    "NUMBERS",
    "PARAMETERS",
    "REGISTRY",
    "CartesianTask",
    "ConfigError",
    "ControllerInfo",
    "ConventionalSMC",
    "Disturbance",
    "IkResult",
    "JointTask",
    "ModelError",
    "ObserverGains",
    "ObserverSMC",
    "Param",
    "Parameter",
    "PlantSettings",
    "Reference",
    "RobotModel",
    "RunLog",
    "RunResult",
    "RunSummary",
    "SimConfig",
    "Simulation",
    "SimulationDiverged",
    "SmcError",
    "SmcGains",
    "Snapshot",
    "TaskUnreachable",
    "WorkersLost",
    "commanded_acceleration",
    "effective_torque",
    "friction_torque",
    "joint_reference",
    "make_reference",
    "observer_step",
    "param",
    "psi1",
    "psi2",
    "robots",
    "run_controllers",
    "set_parameters",
    "sliding_surface",
    "solve_position_ik",
    "true_acceleration",
    "write_runs",
]
