"""smc-sim: the letter's comparison from the command line.

    smc-sim run [--controller smc,usosmo,sta|both|all] [--duration 20] [--dt 0.001] [--out DIR] ...
    smc-sim figures [--out DIR] ...

Exit codes: 0 done; 2 bad input (a bad flag, a negative gain, an unusable URDF, an unreachable
task), with one line on stderr and no file written; 3 a controller diverged: every log is written
up to where it stopped, metrics.json records where (time, joint, value), and one line says so;
130 interrupted (Ctrl-C) and 143 terminated (SIGTERM), with one line and the output folder as it
was. The files of a run are replaced together: --out holds the old set or the new one, never a mix.
Nothing here is random and the files hold no timing: the same flags give the same files.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import signal
import sys
import threading
import time
from collections.abc import Sequence
from pathlib import Path

from . import robots
from ._files import staged
from .batch import METRIC_NAMES
from .controllers import REGISTRY, SmcGains
from .errors import ConfigError, SmcError
from .experiment import RunResult, run_controllers
from .metrics import STEADY_STATE_FROM
from .model import RobotModel
from .observer import ObserverGains
from .plant import PlantSettings
from .robots import ROBOTS, RobotSpec
from .simulation import ControllerName, SimConfig
from .sweep import PARAMETERS
from .trajectory import JointTask

_DEF_SIM = SimConfig()
_DEF_SMC = SmcGains()
_DEF_OBS = ObserverGains()
_DEF_PLANT = PlantSettings()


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
    shorthands = {"both": ("smc", "usosmo"), "all": tuple(REGISTRY)}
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
        "--controller",
        type=_controllers,
        default=("smc", "usosmo"),
        metavar="NAME[,NAME...]",
        help=f"which controllers to run, side by side from the same start: {', '.join(REGISTRY)}, "
        "comma-separated, or both (smc,usosmo) or all (default: both)",
    )
    sim.add_argument(
        "--duration", type=_float, default=_DEF_SIM.duration, help="run length [s] (default: 20)"
    )
    sim.add_argument("--dt", type=_float, default=_DEF_SIM.dt, help="control period [s] (default: 0.001)")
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
        "--uncertainty",
        type=_float,
        default=_DEF_PLANT.uncertainty,
        help="model error u: true H, V, G are (1+u) times the URDF's (default: 0.3)",
    )
    plant.add_argument(
        "--disturbance-scale",
        type=_float,
        default=_DEF_PLANT.disturbance_scale,
        help="multiplies the letter's disturbance tau_d (default: 1)",
    )
    plant.add_argument("--no-friction", action="store_true", help="turn the friction f_r off")
    gains = p.add_argument_group(
        "controller and observer gains (defaults: the letter's Table 1, or the arm's; "
        "each takes one value or one per joint, comma-separated)"
    )
    gains.add_argument("--beta", type=_gain, default=None, help="surface slope beta [1/s]")
    gains.add_argument("--gamma", type=_gain, default=None, help="reaching gain Gamma [1/s]")
    gains.add_argument("--rho", type=_gain, default=None, help="switching gain rho [rad/s^2]")
    gains.add_argument(
        "--delta-bound",
        type=_gain,
        default=None,
        help="SMC's uncertainty bound delta [rad/s^2]",
    )
    gains.add_argument(
        "--boundary-layer",
        type=_gain,
        default=None,
        metavar="WIDTH",
        help="replace sign(s) by sat(s/WIDTH) [rad/s] (default: 0, sign)",
    )
    gains.add_argument("--pi1", type=_gain, default=None, help="observer gain pi1")
    gains.add_argument("--pi2", type=_gain, default=None, help="observer gain pi2")
    gains.add_argument("--alpha", type=_gain, default=None, help="observer weight alpha")
    gains.add_argument(
        "--lambda1", type=_gain, default=None, help="super-twisting gain on |s|^1/2 psi(s) (default: 15)"
    )
    gains.add_argument(
        "--lambda2", type=_gain, default=None, help="super-twisting integral gain [rad/s^3] (default: 100)"
    )
    gains.add_argument(
        "--switching",
        choices=("sign", "tanh", "fraction"),
        default=None,
        help="switching function psi(s) of every law: sign (sat with --boundary-layer), "
        "tanh(s/WIDTH) or s/(|s|+WIDTH) (the last two need --boundary-layer)",
    )
    robot = p.add_argument_group("robot and task")
    robot.add_argument(
        "--robot",
        default="arm3",
        choices=tuple(ROBOTS),
        help="a named arm (default: arm3, the letter's); see README for each one's defaults",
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
    robot.add_argument(
        "--task",
        choices=("cartesian", "joint"),
        default="cartesian",
        help="the letter's Cartesian path (IK), or sinusoids per joint (no IK)",
    )


class _Parser(argparse.ArgumentParser):
    """argparse with the one-line error of the rest of smc-sim (and exit code 2)."""

    def error(self, message: str):  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


def parser() -> argparse.ArgumentParser:
    """The smc-sim argument parser."""
    top = _Parser(
        prog="smc-sim",
        description="Conventional SMC against the USOSMO-based SMC on a robot arm (nothing here is random: "
        "the same flags always give the same files).",
    )
    sub = top.add_subparsers(dest="command", required=True, parser_class=_Parser)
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
        description="Parameters: " + ", ".join(PARAMETERS) + ". Metrics: " + ", ".join(METRIC_NAMES) + ".",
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
    sw.add_argument(
        "--workers", type=int, default=os.cpu_count() or 1, help="local processes (default: one per core)"
    )
    sw.add_argument("--chunk", type=int, default=64, help="variants per batch (default: 64)")
    sw.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="run the chunks on a Dask distributed scheduler (needs the 'dask' extra)",
    )
    sw.add_argument("--out", type=_out_dir, default=Path("sweep"), help="output folder (default: ./sweep)")
    return top


def robot_from_args(args: argparse.Namespace) -> tuple[RobotSpec, RobotModel]:
    """The arm the flags name (--robot, or --urdf/--ee), with --lock applied."""
    return robots.resolve(args.robot, urdf=args.urdf, ee_frame=args.ee, lock=args.lock)


def config_from_args(
    args: argparse.Namespace, spec: RobotSpec | None = None, model: RobotModel | None = None
) -> SimConfig:
    """Build (and so validate) the SimConfig that the flags describe, on the arm's defaults."""
    base = robots.robot_config(spec, model) if spec is not None else SimConfig()
    smc_flags = ("beta", "gamma", "rho", "delta_bound", "boundary_layer", "lambda1", "lambda2", "switching")
    smc = {k: getattr(args, k) for k in smc_flags if getattr(args, k) is not None}
    obs = {k: getattr(args, k) for k in ("pi1", "pi2", "alpha") if getattr(args, k) is not None}
    task = base.task
    if args.task == "joint":
        posture = base.posture if base.posture is not None else robots.DEFAULT_SEED
        task = JointTask(center=tuple(posture))
    return dataclasses.replace(
        base,
        controller=args.controller[-1],
        dt=args.dt,
        duration=args.duration,
        substeps=args.substeps,
        initial_offset=args.initial_offset if args.initial_offset is not None else base.initial_offset,
        max_speed=args.max_speed,
        task=task,
        smc=dataclasses.replace(base.smc, **smc),
        observer=dataclasses.replace(base.observer, **obs),
        plant=dataclasses.replace(
            base.plant,
            uncertainty=args.uncertainty,
            disturbance_scale=args.disturbance_scale,
            friction=not args.no_friction,
        ),
    )


def _table(results: list[RunResult]) -> str:
    def vec(values: list[float]) -> str:
        return " ".join(f"{v:9.2e}" for v in values) if values else "–"

    lines = []
    for r in results:
        m = r.metrics
        wall = max(r.wall_time_s, 1e-9)
        t_end = m["steps"] * r.config.dt
        lines.append(f"{r.name}: {m['steps']} steps in {wall:.2f} s ({t_end / wall:.0f}x real time)")
        if m.get("note"):
            lines.append(f"  {m['note']}")
        lines.append(f"  RMS joint error [rad]      {vec(m['rms_error_joint'])}")
        lines.append(f"  RMS Cartesian error [m]    {vec(m['rms_error_cartesian'])}")
        lines.append(f"  torque variation [N m/s]   {vec(m['torque_tv_per_s'])}")
        if "rms_estimation_error" in m:
            lines.append(f"  RMS delta error [rad/s^2]  {vec(m['rms_estimation_error'])}")
    return "\n".join(lines)


class _Progress:
    """A one-line progress bar on stderr (a line per update when stderr is not a terminal)."""

    def __init__(self) -> None:
        self.start = time.perf_counter()
        self.tty = sys.stderr.isatty()

    def __call__(self, done: int, total: int) -> None:
        frac = done / total if total else 1.0
        bar = "#" * int(30 * frac) + "-" * (30 - int(30 * frac))
        elapsed = time.perf_counter() - self.start
        eta = elapsed / frac - elapsed if frac > 0 else float("nan")
        line = f"[{bar}] {done}/{total} variants  {elapsed:5.1f} s  eta {eta:5.1f} s"
        print(("\r" + line) if self.tty else line, end="" if self.tty else "\n", file=sys.stderr, flush=True)
        if self.tty and done == total:
            print(file=sys.stderr)


def _sweep(args: argparse.Namespace, config: SimConfig, model: RobotModel) -> int:
    from .figures import sweep_figure
    from .sweep import check_metric, run_sweep, variants_from

    check_metric(args.metric)
    if args.workers < 1 or args.chunk < 1:
        raise ConfigError("--workers and --chunk must be >= 1")
    variants, kind = variants_from(args.vary, args.ranges, args.samples, args.seed)
    _make_folder(args.out)
    executor = client = None
    if args.scheduler:
        try:
            from distributed import Client
        except ImportError:
            raise ConfigError("--scheduler needs Dask: pip install 'smc-lab[dask]'") from None
        try:
            client = Client(args.scheduler, timeout=10)
        except Exception as exc:  # Dask raises ValueError, OSError, TimeoutError... for a bad address
            raise ConfigError(f"cannot use the Dask scheduler {args.scheduler!r}: {exc}") from None
        executor = client.get_executor()
    try:
        result = run_sweep(
            config,
            variants,
            args.out / "sweep.csv",
            model=model,
            executor=executor,
            workers=args.workers,
            chunk_size=args.chunk,
            progress=_Progress(),
        )
    finally:
        if client is not None:
            client.close()
    if not result.complete:
        print(
            f"smc-sim: interrupted: {len(result.rows)} of {len(variants)} variants are in "
            f"{args.out / 'sweep.partial.csv'}",
            file=sys.stderr,
        )
        return 130
    names = " × ".join(PARAMETERS[n].label.split(" [")[0] for n in variants[0]) if variants else ""
    sweep_figure(
        result,
        kind,
        args.metric,
        args.out / "sweep.png",
        mark=_letter_point(),
        title=f"{config.controller}: {names}, {config.duration:g} s at dt = {config.dt * 1e3:g} ms",
    )
    diverged = sum(1 for r in result.rows if r["diverged"])
    print(f"{len(result.rows)} variants ({diverged} diverged); wrote sweep.csv, sweep.png in {args.out}")
    return 0


def _letter_point() -> dict[str, float]:
    """The letter's Table 1, by sweep parameter name (for marking it on a landscape)."""
    from .sweep import PARAMETERS

    sections = {"smc": _DEF_SMC, "observer": _DEF_OBS, "plant": _DEF_PLANT}
    return {
        name: getattr(sections[p.section], p.field) for name, p in PARAMETERS.items() if p.section in sections
    }


class _Terminated(BaseException):
    """SIGTERM, raised in the main thread so that every `finally` runs (temporary files removed)."""


_working = threading.Event()  # set while main() has work that a SIGTERM should interrupt


def _on_sigterm(signum, frame):
    if _working.is_set():  # after the work is done, a late SIGTERM changes nothing: ignore it
        _working.clear()
        raise _Terminated


def _error(message: str) -> int:
    print(f"smc-sim: error: {message}", file=sys.stderr)
    return 2


def _os_error(exc: OSError) -> str:
    """One line for an OSError: what failed, and on which file."""
    what = exc.strerror or str(exc)
    where = exc.filename if exc.filename is not None else None
    return f"{what}: {where}" if where else what


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the smc-sim console script; returns the exit code (see the module docstring)."""
    try:
        args = parser().parse_args(argv)
    except SystemExit as exc:  # --help (0), or a usage error already printed in one line (2)
        return exc.code if isinstance(exc.code, int) else 2
    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM, _on_sigterm)
    _working.set()
    try:
        code = _dispatch(args)
        _working.clear()
        return code
    except SmcError as exc:
        return _error(str(exc))
    except OSError as exc:
        return _error(_os_error(exc))
    except MemoryError:
        return _error("out of memory: try a shorter run or a longer --dt")
    except KeyboardInterrupt:
        print("smc-sim: interrupted; the output folder is as it was", file=sys.stderr)
        return 130
    except _Terminated:
        print("smc-sim: terminated; the output folder is as it was", file=sys.stderr)
        return 143
    finally:
        _working.clear()
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _dispatch(args: argparse.Namespace) -> int:
    """Build the arm and the config the flags give, then run the subcommand's handler."""
    spec, model = robot_from_args(args)
    config = config_from_args(args, spec, model)
    return HANDLERS[args.command](args, config, model)


def _outputs(args: argparse.Namespace) -> tuple[tuple[ControllerName, ...], Path]:
    """run and figures: the controllers and the output folder (made, or refused in words)."""
    if args.metrics_from < 0:
        raise ConfigError(f"--metrics-from must be >= 0, got {args.metrics_from:g}")
    _make_folder(args.out)
    return args.controller, args.out


def _run(args: argparse.Namespace, config: SimConfig, model: RobotModel) -> int:
    """smc-sim run: <controller>.csv and metrics.json, written together or not at all."""
    names, out = _outputs(args)
    # metrics.json no longer describes another controller's CSV: do not leave it looking current.
    stale = [f"{n}.csv" for n in REGISTRY if n not in names]
    with staged(out, remove=stale) as stage:
        results = run_controllers(
            config, names, model, metrics_from=args.metrics_from, csv_dir=stage, workers=os.cpu_count() or 1
        )
        metrics = {r.name: r.metrics for r in results}
        (stage / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    return _report(results, [f"{n}.csv" for n in names] + ["metrics.json"], out)


def _figures(args: argparse.Namespace, config: SimConfig, model: RobotModel) -> int:
    """smc-sim figures: the letter's Figures 2-6 and metrics.md."""
    from .figures import write_figures

    names, out = _outputs(args)
    results = run_controllers(config, names, model, metrics_from=args.metrics_from)
    return _report(results, [p.name for p in write_figures(results, out)], out)


def _report(results: list, written: list[str], out: Path) -> int:
    """The metrics table and what was written; exit 3 (with one line each) if a run diverged."""
    print(_table(results))
    print(f"wrote {', '.join(written)} in {out}")
    diverged = [r.diverged for r in results if r.diverged is not None]
    for d in diverged:
        print(f"smc-sim: {d}; its log ends there", file=sys.stderr)
    return 3 if diverged else 0


HANDLERS = {
    "run": _run,
    "figures": _figures,
    "sweep": lambda args, config, model: _sweep(args, config, model),
}
"""One handler per subcommand (main wraps them all in one error handler)."""


def _make_folder(out: Path) -> None:
    try:
        out.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise ConfigError(f"--out {out} exists and is not a folder") from None
    except OSError as exc:
        raise ConfigError(f"cannot create the output folder {out}: {exc.strerror or exc}") from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise ConfigError(f"cannot write to the output folder {out}: permission denied")


if __name__ == "__main__":
    raise SystemExit(main())
