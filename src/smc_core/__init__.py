"""smc_core: the letter's sliding-mode controllers, USOSMO observer and 3-DOF arm, headless.

>>> from smc_core import SimConfig, run_controllers
>>> smc, usosmo = run_controllers(SimConfig(duration=5.0))
"""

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
