"""smc-sim's command line: the flags of each subcommand, and the run's settings they describe.

The settings' flags are made from their declarations (`smc_core.parameters`): one flag per declared
setting, named after its field, with its symbol, unit and default in the help.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import math
from importlib.metadata import entry_points
from pathlib import Path
from types import ModuleType
from typing import Any

from . import parameters, robots, settings_file, sweep
from .batch import METRIC_NAMES
from .controllers import LETTERS_PAIR, REGISTRY
from .errors import ConfigError
from .external import Kick, parse_kick
from .metrics import STEADY_STATE_FROM
from .model import RobotModel
from .parameters import PARAMETERS
from .robots import ROBOTS, RobotSpec
from .run_settings import RUN_SETTINGS
from .simulation import SimConfig
from .trajectory import JointTask
from .user_files import read_bytes
from .workers import cores

_DEF_SIM = SimConfig()


def _float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"not a finite number: {text!r}")
    return value


def _out_dir(text: str) -> Path:
    if not text.strip():
        raise argparse.ArgumentTypeError("--out needs a folder name")
    return Path(text)


def _vector(text: str) -> tuple[float, ...]:
    try:
        return tuple(_float(x) for x in text.split(","))
    except argparse.ArgumentTypeError as exc:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r} ({exc})") from None


def _gain(text: str) -> float | tuple[float, ...]:
    """One number for every joint, or comma-separated values, one per joint."""
    return _vector(text) if "," in text else _float(text)


def _kick(text: str) -> Kick:
    try:
        return parse_kick(text)
    except ConfigError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _locks(text: str) -> dict[str, float]:
    out = {}
    for item in text.split(","):
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise argparse.ArgumentTypeError(f"expected JOINT=VALUE, got {item!r}")
        if name.strip() in out:
            raise argparse.ArgumentTypeError(f"joint {name.strip()!r} is locked twice")
        out[name.strip()] = _float(value)
    return out


def _controllers(text: str) -> tuple[str, ...]:
    """--controller: names from the registry, comma-separated; "both" and "all" as shorthands."""
    shorthands = {"both": LETTERS_PAIR, "all": tuple(REGISTRY)}
    names = shorthands.get(text) or tuple(x.strip() for x in text.split(","))
    unknown = [x for x in names if x not in REGISTRY]
    if unknown or len(set(names)) != len(names):
        raise argparse.ArgumentTypeError(
            f"{text!r}: give controllers from {', '.join(REGISTRY)} (comma-separated, each once), both or all"
        )
    return names


def _one_controller(text: str) -> tuple[str, ...]:
    """A sweep's --controller: one name from the registry."""
    if text not in REGISTRY:
        raise argparse.ArgumentTypeError(f"{text!r}: a sweep runs one of {', '.join(REGISTRY)}")
    return (text,)


def _common(p: argparse.ArgumentParser) -> None:
    sim = p.add_argument_group("run")
    sim.add_argument(
        "--config",
        type=Path,
        default=None,
        metavar="FILE",
        help="run the settings of this file (the dashboard's Save settings): arm, controllers and "
        "every setting; no other setting flag may be given with it",
    )
    sim.add_argument(
        "--controller",
        type=_controllers,
        default=LETTERS_PAIR,
        metavar="NAME[,NAME...]",
        help=f"which controllers to run, side by side from the same start: {', '.join(REGISTRY)}, "
        "comma-separated, or both (smc,usosmo) or all (default: both)",
    )
    for name in ("duration", "dt"):  # (declared with the run's other settings: smc_core.run_settings)
        s = RUN_SETTINGS[name]
        sim.add_argument(
            f"--{name}", type=_float, default=s.default, help=f"{s.hint} (default: {s.default:g})"
        )
    sim.add_argument(
        "--substeps",
        type=int,
        default=_DEF_SIM.substeps,
        help="plant integration sub-steps per control period (default: 1)",
    )
    sim.add_argument(
        "--initial-offset",
        type=_vector,
        default=None,
        metavar="Q1,Q2,..",
        help="q(0) - q_des(0) [rad] (default: 0.1,-0.1,0.1,... alternating)",
    )
    sim.add_argument(
        "--metrics-from",
        type=_float,
        default=STEADY_STATE_FROM,
        metavar="T",
        help=f"steady-state metrics use t >= T [s] (default: {STEADY_STATE_FROM:g})",
    )
    sim.add_argument(
        "--max-speed",
        type=_float,
        default=_DEF_SIM.max_speed,
        help="a joint speed beyond this counts as divergence [rad/s] (default: 100)",
    )
    plant = p.add_argument_group("plant")
    plant.add_argument(
        "--no-friction",
        action="store_true",
        help=f"turn the friction off (default: on; {RUN_SETTINGS['friction'].help})",
    )
    plant.add_argument(
        "--kick",
        type=_kick,
        action="append",
        default=[],
        metavar="T:JOINT:IMPULSE",
        help="a torque impulse [N m s] on the true plant at T [s], on JOINT (from 1) or all, "
        "over one control step; repeatable (e.g. --kick 5:2:0.5 --kick 8:all:-0.2)",
    )
    gains = p.add_argument_group(
        "controller and observer gains (defaults: the letter's Table 1, or the arm's; "
        "each takes one value or one per joint, comma-separated)"
    )
    real = p.add_argument_group(
        "the real arm (each effect off by default: the letter's ideal loop; docs: The real arm)"
    )
    for par in PARAMETERS.values():  # every declared setting (smc_core.parameters), one flag each
        group = {"plant": plant, "arm": real}.get(par.section, gains)
        spec = par.spec
        if spec.choices:
            values = [v for v, _ in spec.choices]
            shown = "; ".join(f"{v}: {label}" for v, label in spec.choices)
            group.add_argument(
                par.flag, choices=values, default=None, help=f"{spec.symbol}: {spec.help} ({shown})"
            )
        else:
            unit = f" [{spec.unit}]" if spec.unit else ""
            group.add_argument(
                par.flag,
                type=_gain if spec.per_joint else _float,
                default=None,
                metavar="X[,X...]" if spec.per_joint else "X",
                help=f"{spec.symbol}{unit}: {spec.help} (default: {par.default:.6g})",
            )
    robot = p.add_argument_group("robot and task")
    robot.add_argument(
        "--robot",
        default="arm3",
        choices=tuple(ROBOTS),
        help="a named arm (default: arm3, the letter's); docs/arms.md gives each one's gains and task",
    )
    robot.add_argument("--urdf", type=Path, default=None, help="any URDF instead of a named arm")
    robot.add_argument("--ee", default=None, help="end-effector frame of --urdf (default: ee)")
    robot.add_argument(
        "--lock",
        type=_locks,
        default=None,
        metavar="JOINT=VALUE,...",
        help="hold these joints fixed, e.g. wrist_1_joint=0,wrist_2_joint=0",
    )
    task = RUN_SETTINGS["task"]
    robot.add_argument(
        "--task",
        choices=tuple(v for v, _ in task.choices),
        default=task.default,
        help=f"{task.help}: "
        + "; ".join(f"{v}, {w}" for v, w in task.choices)
        + f" (default: {task.default})",
    )


class OneLineParser(argparse.ArgumentParser):
    """argparse with the one-line error of the rest of smc-sim (and exit code 2)."""

    def error(self, message: str):  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


PLUGIN_GROUP = "smc_core.commands"
"""Entry-point group of the subcommands other packages add to smc-sim: each entry point names a
module with `HELP` (one line), `add_arguments(parser)` and `run(args) -> int` (raising SmcError or
OSError for bad input, as the core's own subcommands do). The dashboard's package adds
`export-html` so; the core imports nothing of it."""


@functools.cache
def plugins() -> dict[str, ModuleType]:
    """The added subcommands by name (a package whose module cannot be imported adds none)."""
    found = {}
    for entry in sorted(entry_points(group=PLUGIN_GROUP), key=lambda e: e.name):
        try:
            found[entry.name] = entry.load()
        except ImportError:
            continue
    return found


def parser() -> argparse.ArgumentParser:
    """The smc-sim argument parser."""
    top = OneLineParser(
        prog="smc-sim",
        description="Conventional SMC against the USOSMO-based SMC on a robot arm (nothing here is random: "
        "the same flags always give the same files).",
    )
    sub = top.add_subparsers(dest="command", required=True, parser_class=OneLineParser)
    run = sub.add_parser("run", help="simulate and write <controller>.csv and metrics.json")
    _common(run)
    run.add_argument("--out", type=_out_dir, default=Path("out"), help="output folder (default: ./out)")
    fig = sub.add_parser("figures", help="draw the letter's Figures 2-6 and a metrics table")
    _common(fig)
    fig.add_argument(
        "--out", type=_out_dir, default=Path("figures"), help="output folder (default: ./figures)"
    )
    sw = sub.add_parser(
        "sweep",
        help="many variants at once: a grid over one or two parameters, or a Monte Carlo",
        description=f"Parameters: {', '.join(sweep.PARAMETERS)}. Metrics: {', '.join(METRIC_NAMES)}.",
    )
    _common(sw)
    for action in sw._actions:  # a sweep runs one controller
        if action.dest == "controller":
            action.type, action.default = _one_controller, ("usosmo",)
            action.metavar = "NAME"
            action.help = f"which controller the variants run: {', '.join(REGISTRY)} (default: usosmo)"
    sw.add_argument(
        "--vary",
        action="append",
        default=[],
        metavar="NAME=LO:HI:N",
        help="grid over this parameter (give once or twice)",
    )
    sw.add_argument("--samples", type=int, default=None, help="Monte Carlo: this many variants")
    sw.add_argument(
        "--range",
        action="append",
        default=[],
        metavar="NAME=LO:HI",
        dest="ranges",
        help="Monte Carlo: draw this parameter uniformly in [LO, HI] (repeatable)",
    )
    sw.add_argument("--seed", type=int, default=0, help="Monte Carlo random seed (default: 0)")
    sw.add_argument(
        "--metric", default="rms_error_joint", help="what sweep.png shows (default: rms_error_joint)"
    )
    _where_to_run(sw, "the chunks")
    sw.add_argument(
        "--chunk",
        type=int,
        default=None,
        help=f"variants per batch (default: shared evenly between the workers, at most {sweep.MAX_CHUNK})",
    )
    sw.add_argument("--out", type=_out_dir, default=Path("sweep"), help="output folder (default: ./sweep)")
    _tune_parser(sub)
    for name, command in plugins().items():  # what other packages add (the dashboard's export-html)
        command.add_arguments(sub.add_parser(name, help=command.HELP))
    return top


def _where_to_run(p: argparse.ArgumentParser, what: str) -> None:
    """--workers and --scheduler: local processes or a Dask cluster."""
    p.add_argument("--workers", type=int, default=cores(), help="local processes (default: one per core)")
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help=f"run {what} on a Dask distributed scheduler (needs the 'dask' extra)",
    )


def _tune_parser(sub: Any) -> None:
    from . import tune

    tu = sub.add_parser(
        "tune",
        help="each controller's trade-off front of two metrics (NSGA-II), optionally over a family of plants",
        description=f"Settings: {', '.join(sweep.PARAMETERS)}. Metrics: {', '.join(METRIC_NAMES)}. "
        "Writes trials.csv, front.csv, front.png, summary.json and points/ (a settings file per front "
        "point: smc-sim run --config points/FILE reruns it).",
    )
    _common(tu)
    tu.set_defaults(duration=5.0)
    for action in tu._actions:
        if action.dest == "duration":
            action.help = "each candidate's run [s] (default: 5)"
    tu.add_argument(
        "--tune",
        action="append",
        default=[],
        metavar="NAME=LO:HI",
        help=f"settings to search, each in [LO, HI] (repeatable, or comma-separated: rho=0:5,pi1=1:50; "
        f"default: {','.join(tune.DEFAULT_RANGES)})",
    )
    tu.add_argument(
        "--objectives",
        default=",".join(tune.OBJECTIVES),
        metavar="A,B",
        help=f"the two metrics minimised (default: {','.join(tune.OBJECTIVES)})",
    )
    tu.add_argument("--budget", type=int, default=2000, help="candidates scored in all (default: 2000)")
    tu.add_argument(
        "--population", type=int, default=50, help="candidates per generation and controller (default: 50)"
    )
    tu.add_argument(
        "--robust",
        type=int,
        default=0,
        metavar="N",
        help="score each candidate over N plants drawn from --family (default: 0, the base plant)",
    )
    tu.add_argument(
        "--family",
        action="append",
        default=[],
        metavar="NAME=LO:HI",
        help=f"a plant setting the robust mode draws (repeatable; default: {' '.join(tune.DEFAULT_FAMILY)})",
    )
    tu.add_argument("--score", choices=tune.SCORES, default="mean", help="robust score over the plants")
    tu.add_argument("--seed", type=int, default=0, help="seeds the search and the plants (default: 0)")
    _where_to_run(tu, "each generation's batches")
    tu.add_argument("--out", type=_out_dir, default=Path("tune"), help="output folder (default: ./tune)")


FREE_WITH_CONFIG = {"command", "config", "out", "metrics_from", "workers", "chunk", "scheduler"} | {
    "vary", "samples", "ranges", "seed", "metric"
} | {"tune", "objectives", "budget", "population", "robust", "family", "score"}  # fmt: skip
"""Flags that may go with --config: where and how to run, and a sweep's own (what it varies)."""


def settings_from_args(args: argparse.Namespace) -> tuple[RobotSpec, RobotModel, SimConfig] | None:
    """With --config FILE: the file's arm and settings (its controllers go into args.controller);
    ConfigError if another setting flag was given too. None without --config."""
    if args.config is None:
        return None
    defaults = parser().parse_args([args.command])
    given = [
        k for k, v in vars(args).items() if k not in FREE_WITH_CONFIG and getattr(defaults, k, None) != v
    ]
    if given:
        flag = "--" + given[0].replace("_", "-")
        raise ConfigError(f"--config runs the file's settings as they are: drop {flag} (or edit the file)")
    text = read_bytes(args.config, settings_file.MAX_BYTES, "--config")  # a regular file, bounded
    settings = settings_file.loads(text)
    robot = settings.robot
    if robot.urdf is not None:
        spec, model = robots.resolve(urdf=Path(robot.urdf), ee_frame=robot.ee_frame, lock=dict(robot.lock))
    else:
        spec, model = robots.resolve(robot.name, lock=dict(robot.lock) or None)
    args.robot_choice = robot  # (smc-sim run writes it into the folder's settings.json)
    # A sweep runs one controller: the file's last.
    args.controller = settings.controllers if args.command != "sweep" else settings.controllers[-1:]
    return spec, model, dataclasses.replace(settings.config, controller=args.controller[-1])


def robot_from_args(args: argparse.Namespace) -> tuple[RobotSpec, RobotModel]:
    """The arm the flags name (--robot, or --urdf/--ee), with --lock applied."""
    spec, model = robots.resolve(args.robot, urdf=args.urdf, ee_frame=args.ee, lock=args.lock)
    urdf = str(Path(args.urdf).resolve()) if args.urdf is not None else None
    ee = (args.ee or "ee") if args.urdf is not None else None
    lock = tuple(sorted((args.lock or {}).items()))
    args.robot_choice = settings_file.RobotChoice(spec.name, urdf, ee, lock)
    return spec, model


def config_from_args(
    args: argparse.Namespace, spec: RobotSpec | None = None, model: RobotModel | None = None
) -> SimConfig:
    """Build (and so validate) the SimConfig that the flags describe, on the arm's defaults."""
    base = robots.robot_config(spec, model) if spec is not None else SimConfig()
    given = {name: getattr(args, name) for name in PARAMETERS if getattr(args, name) is not None}
    task = base.task
    if args.task == "joint":
        posture = base.posture if base.posture is not None else robots.DEFAULT_SEED
        task = JointTask(center=tuple(posture))
    config = dataclasses.replace(
        base,
        controller=args.controller[-1],
        dt=args.dt,
        duration=args.duration,
        substeps=args.substeps,
        initial_offset=args.initial_offset if args.initial_offset is not None else base.initial_offset,
        kicks=tuple(args.kick),
        max_speed=args.max_speed,
        task=task,
        plant=dataclasses.replace(base.plant, friction=not args.no_friction),
    )
    return parameters.set_parameters(config, given)
