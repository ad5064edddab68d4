"""What a user interface sends a live run: the settings it chose, and the commands (frozen, applied by
the simulation thread between two control steps, in the order submitted)."""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

from ..controllers import REGISTRY
from ..errors import ConfigError
from ..log import RunLog
from ..model import RobotModel
from ..simulation import ControllerName, SimConfig

MAX_PLOT_WINDOW = 20.0
"""Longest plot window [s]."""
MAX_LIVE_STEPS = 200_000
"""Longest live run, in control steps per controller: the dashboard's own longest (20 s at 0.1 ms).
A live run keeps every step (about 1.5 kB each, per controller, and as much again for a pinned run),
so a settings file, a recording or a private run longer than this is refused (a 2000 s file had
taken a server from 0.4 to 2.5 GB)."""

Mode = str
"""A key of MODES."""


def _modes() -> dict[str, tuple[ControllerName, ...]]:
    names = tuple(REGISTRY)
    modes = {"compare": names[:2]}
    modes.update({name: (name,) for name in names})
    modes.update({f"{a}_{b}": (a, b) for a, b in itertools.combinations(names, 2) if (a, b) != names[:2]})
    if len(names) > 2:
        modes["all"] = names
    return modes


MODES: dict[str, tuple[ControllerName, ...]] = _modes()
"""Which controllers run in each mode, from the registry: "compare" the first two registered (the
letter's pair), each alone, every other pair ("usosmo_sta") and "all" of them."""


@dataclass(frozen=True)
class LiveSettings:
    """What the user chose: which controllers run, with what settings, how fast."""

    mode: Mode = "compare"
    """Which controllers run, side by side from the same start (MODES): "compare" the letter's two,
    "all" three, a pair with the super-twisting SMC, or one."""
    config: SimConfig = field(default_factory=SimConfig)
    """Gains, plant, dt and duration (its `controller` field is ignored: `mode` decides)."""
    speed: float = 1.0
    """Simulated seconds per wall second; math.inf runs as fast as the machine allows [-]."""
    loop: bool = True
    """Start over when the run reaches its duration (else pause at the end)."""
    plot_window: float = 5.0
    """How many of the last seconds the plots show [s]."""

    def __post_init__(self) -> None:
        if not isinstance(self.mode, str) or self.mode not in MODES:
            raise ConfigError(f"LiveSettings.mode must be one of {', '.join(MODES)}, got {self.mode!r}")
        if isinstance(self.speed, bool) or not isinstance(self.speed, (int, float)) or not self.speed > 0:
            raise ConfigError(f"LiveSettings.speed must be a number > 0, got {self.speed!r}")
        if isinstance(self.plot_window, bool) or not isinstance(self.plot_window, (int, float)):
            raise ConfigError(f"LiveSettings.plot_window must be a number, got {self.plot_window!r}")
        if not 0.01 <= self.plot_window <= MAX_PLOT_WINDOW:
            raise ConfigError(
                f"LiveSettings.plot_window must be 0.01 to {MAX_PLOT_WINDOW:g} s, got {self.plot_window!r}"
            )
        if not isinstance(self.config, SimConfig):
            raise ConfigError(f"LiveSettings.config must be a SimConfig, got {type(self.config).__name__}")
        if self.config.steps > MAX_LIVE_STEPS:
            raise ConfigError(
                f"a live run keeps every step of its logs in memory: at most {MAX_LIVE_STEPS:,} control "
                f"steps per controller (20 s at 0.1 ms, the dashboard's longest), got {self.config.steps:,} "
                f"({self.config.duration:g} s at dt = {self.config.dt * 1e3:g} ms); smc-sim run takes "
                "longer runs"
            )


# Commands: frozen, applied by the simulation thread in the order submitted.
@dataclass(frozen=True)
class Apply:
    """Take these settings. Gains and plant apply live; a new mode, dt or duration restarts the run."""

    settings: LiveSettings


@dataclass(frozen=True)
class Play:
    """Run (paced); with `until`, pause when the run reaches that time (a lesson's "run to 2 s")."""

    until: float | None = None
    """[s] of simulated time, or None to run on."""


@dataclass(frozen=True)
class Pause:
    """Stop stepping; the state and plots stay."""


@dataclass(frozen=True)
class Step:
    """While paused: advance `count` control steps."""

    count: int = 1


@dataclass(frozen=True)
class Reset:
    """Back to t = 0 with the current settings (also clears a divergence); keeps playing if it was."""


@dataclass(frozen=True)
class ChangeRobot:
    """Simulate another arm from now on, with these settings (sized for it); restarts the run.

    The submitting thread hands `model` over and must not use it afterwards.
    """

    model: RobotModel
    settings: LiveSettings


@dataclass(frozen=True)
class Kick:
    """A torque impulse on every arm's true plant over its next control step (`external.Kick`)."""

    joint: int | None = None
    """Which joint, from 1; None for all."""
    impulse: float = 0.5
    """[N m s]"""


@dataclass(frozen=True)
class Pull:
    """Pull every arm's end effector towards `target` with a spring (`external.Push`), or let go
    (target None). Every arm is pulled alike: `target` is in each arm's own base frame."""

    target: tuple[float, float, float] | None
    """[m], or None to let go."""
    stiffness: float = 100.0
    """k [N/m]; the damping is critical for the end effector's link's mass (1 kg if it has none)."""


@dataclass(frozen=True)
class Seek:
    """While paused: show the run at time t (the arms, plots and readouts of that step). Play goes
    on from the live end; `Resume` goes on from the shown instant."""

    t: float
    """[s], clamped to the run so far."""


@dataclass(frozen=True)
class Resume:
    """Branch: forget the steps after the shown instant and run on from it (with the settings now)."""


@dataclass(frozen=True)
class Pin:
    """Keep the current run's logs as a reference: the plots draw it faintly, the metrics compare."""


@dataclass(frozen=True)
class Unpin:
    """Drop the pinned run."""


@dataclass(frozen=True, eq=False)
class Open:
    """Replay recorded logs (`smc_core.recording`): they become the run, paused at their end, for
    the timeline to scrub; Play or Resume go on from there. Refused (an info event) unless the
    settings in force are `config` and the controllers running are the logs'."""

    config: SimConfig
    """The recording's settings (submitted with Apply before this)."""
    logs: tuple[RunLog, ...]
    source: str = ""
    """Where it came from, for the status line."""


Command = Apply | Play | Pause | Step | Reset | ChangeRobot | Kick | Pull | Seek | Resume | Pin | Unpin | Open
