"""smc-sim: the letter's comparison from the command line.

    smc-sim run [--controller smc,usosmo,sta|both|all] [--duration 20] [--dt 0.001] [--out DIR] ...
    smc-sim figures [--out DIR] ...
    smc-sim sweep --vary NAME=LO:HI:N [--vary ...] | --samples N --range NAME=LO:HI ... [--out DIR]
    smc-sim tune [--controller smc,usosmo] [--tune NAME=LO:HI ...] [--budget 2000] [--robust N] ...

Exit codes: 0 done; 2 bad input (a bad flag, a negative gain, an unusable URDF, an unreachable
task), with one line on stderr and no file written; 3 a controller diverged: every log is written
up to where it stopped, metrics.json records where (time, joint, value), and one line says so;
130 interrupted (Ctrl-C) and 143 terminated (SIGTERM), with one line and the output folder as it
was. The files of a run are replaced together: --out holds the old set or the new one, never a mix.
Nothing here is random and the files hold no timing: the same flags give the same files.
"""

from __future__ import annotations

import argparse
import contextlib
import gc
import json
import os
import re
import signal
import sys
import threading
import time
from collections.abc import Iterator, Sequence
from concurrent.futures import Executor
from pathlib import Path
from typing import Any, NoReturn

from . import arguments, jit, parameters, settings_file, sweep
from ._files import staged
from .arguments import config_from_args, parser, robot_from_args, settings_from_args
from .controllers import REGISTRY
from .errors import ConfigError, SmcError
from .experiment import RunSummary, run_controllers, write_runs
from .metrics import METRICS, REACH_THRESHOLD
from .model import RobotModel
from .recording import SETTINGS
from .run_settings import RUN_SETTINGS
from .settings_file import Settings
from .simulation import ControllerName, SimConfig
from .workers import cores


def _table(results: Sequence[RunSummary]) -> str:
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
        values: dict[str, Any] = dict(m)
        for key in ("rms_error_joint", "rms_error_cartesian", "torque_tv_per_s", "rms_estimation_error"):
            if key in values:
                lines.append(f"  {METRICS[key].title:<40} {vec(values[key])}")
        reach = " ".join("      n/a" if x is None else f"{x:9.3f}" for x in m.get("reach_time", []))
        lines.append(
            f"  {METRICS['reach_time'].title:<40} {reach}  (|s| < {REACH_THRESHOLD:g} rad/s from then on)"
        )
        for key in (
            "max_abs_s",
            "switch_rate",
            "chatter_amplitude",
            "chatter_frequency",
            "torque_chatter_amplitude",
        ):
            lines.append(f"  {METRICS[key].title:<40} {vec(values.get(key, []))}")
    return "\n".join(lines)


class _Progress:
    """A one-line progress bar on stderr (a line per update when stderr is not a terminal)."""

    def __init__(self, unit: str = "variants") -> None:
        self.unit = unit
        self.start = time.perf_counter()
        self.tty = sys.stderr.isatty()

    def __call__(self, done: int, total: int) -> None:
        frac = done / total if total else 1.0
        bar = "#" * int(30 * frac) + "-" * (30 - int(30 * frac))
        elapsed = time.perf_counter() - self.start
        eta = elapsed / frac - elapsed if frac > 0 else float("nan")
        line = f"[{bar}] {done}/{total} {self.unit}  {elapsed:5.1f} s  eta {eta:5.1f} s"
        print(("\r" + line) if self.tty else line, end="" if self.tty else "\n", file=sys.stderr, flush=True)
        if self.tty and done == total:
            print(file=sys.stderr)


def _sweep(args: argparse.Namespace, config: SimConfig, model: RobotModel) -> int:
    from . import figures
    from .figures import sweep_figure
    from .sweep import check_metric, run_sweep, variants_from

    check_metric(args.metric)
    if args.workers < 1 or (args.chunk is not None and args.chunk < 1):
        raise ConfigError("--workers and --chunk must be >= 1")
    variants, kind = variants_from(args.vary, args.ranges, args.samples, args.seed)
    _make_folder(args.out)
    with _executor(args.scheduler) as executor:
        result = run_sweep(
            config,
            variants,
            args.out / "sweep.csv",
            model=model,
            executor=executor,
            workers=args.workers,
            chunk_size=args.chunk,
            progress=_Progress(),
            meanwhile=figures.preload,
        )
    if not result.complete:
        print(
            f"smc-sim: interrupted: {len(result.rows)} of {len(variants)} variants are in "
            f"{args.out / 'sweep.partial.csv'}",
            file=sys.stderr,
        )
        return 130
    names = " × ".join(sweep.PARAMETERS[n].spec.symbol for n in variants[0]) if variants else ""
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


@contextlib.contextmanager
def _executor(scheduler: str | None) -> Iterator[Executor | None]:
    """--scheduler ADDRESS: a Dask client's executor for the block (None without an address)."""
    if not scheduler:
        yield None
        return
    try:
        from distributed import Client
    except ImportError:
        raise ConfigError("--scheduler needs Dask: pip install 'smc-lab[dask]'") from None
    # A scheduler that dies mid-run: distributed's client logs each cancelled future and failed
    # reconnection, tracebacks and all (66 lines), where the one line of WorkersLost says it.
    with _silenced("distributed"):
        try:
            client = Client(scheduler, timeout=10)
        except Exception as exc:  # Dask raises ValueError, OSError, TimeoutError... for a bad address
            raise ConfigError(f"cannot use the Dask scheduler {scheduler!r}: {exc}") from None
        try:
            yield client.get_executor()
        finally:
            client.close()


@contextlib.contextmanager
def _silenced(package: str) -> Iterator[None]:
    """The loggers of `package` (say "distributed") and of its modules log nothing in the block;
    their levels are restored after it. A module's logger made in the block has no level of its
    own and takes the package's."""
    import logging

    names = [n for n, log in logging.root.manager.loggerDict.items() if isinstance(log, logging.Logger)]
    mine = [logging.getLogger(n) for n in {package, *(n for n in names if n.startswith(package + "."))}]
    levels = [(log, log.level) for log in mine]
    for log in mine:
        log.setLevel(logging.CRITICAL + 1)
    try:
        yield
    finally:
        for log, level in levels:
            log.setLevel(level)


def _tune(args: argparse.Namespace, config: SimConfig, model: RobotModel) -> int:
    """smc-sim tune: trials.csv (after each generation), then front.csv, points/, summary.json, front.png."""
    from . import figures, tune, tune_files

    if args.workers < 1:
        raise ConfigError("--workers must be >= 1")
    robust = args.robust > 0
    spec = tune.TuneSpec(
        controllers=tuple(args.controller),
        ranges=tune.ranges_from(args.tune or tune.DEFAULT_RANGES),
        objectives=tuple(args.objectives.split(",")),  # type: ignore[arg-type]  # (checked: two)
        budget=args.budget,
        population=args.population,
        seed=args.seed,
        family=tune.ranges_from(args.family or tune.DEFAULT_FAMILY) if robust else (),
        family_size=args.robust,
        score=args.score,
    )
    if args.family and not robust:
        raise ConfigError("--family draws the plants of the robust mode: give --robust N too")
    _make_folder(args.out)
    progress = _Progress("candidates")

    def generation_done(result: tune.TuneResult, done: int, budget: int) -> None:
        tune_files.write_trials(result, args.out)  # (an interrupted search keeps these)
        progress(done, budget)

    try:
        with _executor(args.scheduler) as executor:
            result = tune.run_tune(
                config,
                spec,
                model=model,
                executor=executor,
                workers=args.workers,
                on_generation=generation_done,
            )
    except _Terminated:  # (the folder is not as it was: trials.csv holds the generations done)
        print(
            f"smc-sim: terminated: the generations scored are in {args.out / 'trials.csv'}", file=sys.stderr
        )
        return 143
    png = figures.front_figure(result, effects=config.arm.in_words())
    tune_files.write_search(result, args.out, config, args.robot_choice, png=png)  # (the set whole)
    for line in tune_files.describe(result):
        print(line)
    if not result.complete:
        print(
            f"smc-sim: interrupted: {len(result.trials)} of {spec.budget} candidates are in "
            f"{args.out / 'trials.csv'} (front.csv and front.png show them)",
            file=sys.stderr,
        )
        return 130
    print(f"wrote trials.csv, front.csv, front.png, summary.json and points/ in {args.out}")
    return 0


def _letter_point() -> dict[str, float]:
    """The letter's Table 1, by sweep parameter name (for marking it on a landscape)."""
    return {name: p.default for name, p in parameters.NUMBERS.items()}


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


_FIELD = re.compile(r"^(?P<owner>[A-Z]\w*)\.(?P<name>[a-z_]\w*)(?P<index>\[\d+\])? ")


def _as_flag(message: str, argv: Sequence[str]) -> str:
    """A refused setting said as the flag that set it: "--rho must be >= 0, got -1.0 (SmcGains.rho)"
    for "SmcGains.rho must be ...", where `argv` has --rho (a value from a --config file, a sweep's
    --vary or a search's --tune keeps the message as it is, as does anything else)."""
    match = _FIELD.match(message)
    name = match["name"] if match else ""
    flag = "--" + name.replace("_", "-")  # (as Parameter.flag and the run settings' flags)
    known = name in parameters.PARAMETERS or name in RUN_SETTINGS
    if match is None or not known or not any(a == flag or a.startswith(flag + "=") for a in argv):
        return message
    index = f" (joint {int(match['index'][1:-1]) + 1})" if match["index"] else ""
    return f"{flag}{index} {message[match.end() :]} ({match['owner']}.{name})"


def _os_error(exc: OSError) -> str:
    """One line for an OSError: what failed, and on which file."""
    what = exc.strerror or str(exc)
    where = exc.filename if exc.filename is not None else None
    return f"{what}: {where}" if where else what


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the smc-sim console script; returns the exit code (see the module docstring)."""
    previous: dict[int, Any] = {}
    _working.set()
    try:
        if threading.current_thread() is threading.main_thread():
            previous[signal.SIGINT] = signal.signal(signal.SIGINT, signal.default_int_handler)
            previous[signal.SIGTERM] = signal.signal(signal.SIGTERM, _on_sigterm)
        try:
            args = parser().parse_args(argv)
        except SystemExit as exc:  # --help (0), or a usage error already printed in one line (2)
            return exc.code if isinstance(exc.code, int) else 2
        code = _dispatch(args)
        _working.clear()
        return code
    except SmcError as exc:
        return _error(_as_flag(str(exc), sys.argv[1:] if argv is None else list(argv)))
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
        for sig, handler in previous.items():
            # The console script's work is done (its files in place or untouched): a late signal
            # would only turn the exit code into death by the signal, with no message.
            signal.signal(sig, signal.SIG_IGN if _script else handler)


def _dispatch(args: argparse.Namespace) -> int:
    """Build the arm and the config the flags (or --config FILE) give, then run the subcommand."""
    added = arguments.plugins().get(args.command)
    if added is not None:
        return int(added.run(args))
    from_file = settings_from_args(args)
    if from_file is not None:
        _, model, config = from_file
    else:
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
        results = write_runs(config, names, model, stage, metrics_from=args.metrics_from, workers=cores())
        metrics = {r.name: r.metrics for r in results}
        (stage / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
        # What reruns the folder (smc-sim run --config) and replays it (the dashboard's --open).
        settings = Settings(args.robot_choice, tuple(names), config)
        (stage / SETTINGS).write_text(settings_file.dumps(settings))
    return _report(results, [f"{n}.csv" for n in names] + ["metrics.json", SETTINGS], out)


def _figures(args: argparse.Namespace, config: SimConfig, model: RobotModel) -> int:
    """smc-sim figures: the letter's Figures 2-6 and metrics.md."""
    from .figures import write_figures

    names, out = _outputs(args)
    results = run_controllers(config, names, model, metrics_from=args.metrics_from)
    written = [p.name for p in write_figures(results, out)]
    return _report([r.summary() for r in results], written, out)


def _report(results: Sequence[RunSummary], written: list[str], out: Path) -> int:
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
    "tune": lambda args, config, model: _tune(args, config, model),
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


_script = False  # set by script(): main() is the process's last work, and ignores late signals


def script() -> NoReturn:
    """The console script: main() in a process that is smc-sim's alone, which it sets up for a
    quick start and end (tests call main(), which changes neither):

    - numba's start-up skips its BLAS check (`jit.skip_blas_check`);
    - the interpreter exits without its last garbage collection, which walks every object numba
      and pinocchio made (a tenth of a whole run: bench/bench_startup.py) only to free memory the
      exit frees anyway: gc.freeze() takes them out of its sight. The files are written and closed by
      then, and the shutdown otherwise runs as usual (atexit, flushing the streams);
    - a SIGINT or SIGTERM once main() is done is ignored (it could only lose the exit code).

    `smc_core.start.script` (the installed `smc-sim`) holds the signals during the imports first.
    """
    global _script
    _script = True
    jit.skip_blas_check()
    code = main()
    gc.freeze()
    sys.exit(code)


if __name__ == "__main__":
    script()
