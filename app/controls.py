"""The control panel: sliders and choices built from the core's settings dataclasses, and presets.

GUI callbacks never touch the simulation: each one reads every control, builds a LiveSettings and
submits it (idempotent, so several callbacks at once are harmless).
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import threading
import time
from collections.abc import Callable
from typing import Any, Literal

import viser

from smc_core import (
    CartesianTask,
    ConfigError,
    JointTask,
    SimConfig,
    set_parameters,
)
from smc_core.ik import DEFAULT_SEED
from smc_core.live import MODES as RUNS
from smc_core.live import Apply, Command, LiveRun, LiveSettings, Mode, Pause, Play, Reset, Step

from .choices import (
    _SWITCHING,
    COMPARE,
    DTS,
    MODES,
    PRESETS,
    SLIDERS,
    SPEEDS,
    STEPS,
    SWITCHINGS,
    TAB_TITLES,
    TASKS,
    WINDOWS,
)


class Controls:
    """The shared control panel (every browser sees and drives the same run)."""

    def __init__(
        self, server: viser.ViserServer, live: LiveRun, base: SimConfig, plot_container=None
    ) -> None:
        """`plot_container` (a tab or folder) holds the plot-window choice; the panel itself if None."""
        self._server = server
        self._live = live
        self._base = base
        self._path_task = base.task
        """The arm's Cartesian path (what the Task menu's first choice runs)."""
        self._loading = threading.local()
        self._lock = threading.RLock()
        self._submitted = -math.inf  # when submit() last sent settings [time.monotonic()]
        """Held while the controls are read and submitted or set: viser runs callbacks on a pool, and
        a read interleaved with another callback's writes would submit values no control shows."""
        self._applied: LiveSettings | None = None
        """The settings last accepted by the core (what the run uses)."""
        gui = server.gui
        self.run_buttons = gui.add_button_group("Run", ("Play", "Pause", "Step", "Reset"))
        self.step_size = gui.add_dropdown(
            "Step by", tuple(STEPS), initial_value="1 control step", hint="what Step (and the N key) advances"
        )
        self.mode = gui.add_dropdown("Controller", tuple(MODES), initial_value=COMPARE)
        self.speed = gui.add_dropdown("Speed", tuple(SPEEDS), initial_value="1×")
        self.dt = gui.add_dropdown("dt (control period)", tuple(DTS), initial_value="1 ms")
        self.task = gui.add_dropdown(
            "Task",
            tuple(TASKS),
            initial_value="Cartesian path (IK)",
            hint="the letter's path, or sinusoids per joint",
        )
        self.loop = gui.add_checkbox("Loop the 20 s task", True)
        with plot_container if plot_container is not None else contextlib.nullcontext():
            self.window = gui.add_dropdown(
                "Plot window",
                tuple(WINDOWS),
                initial_value="5 s",
                hint="how many seconds the plots show; longer windows draw each bucket's min and max",
            )
        self.sliders: dict[str, viser.GuiInputHandle] = {}
        self._tabs: dict[str, viser.GuiTabHandle] = {}
        self.per_joint: dict[str, list[viser.GuiSliderHandle[float]]] = {}
        """Per-joint sliders of each gain (key "smc.beta", ...), in each tab's "Per joint" folder."""
        self._per_joint_folders: list[viser.GuiFolderHandle] = []
        self.tabs = tabs = gui.add_tab_group()
        for section, title in TAB_TITLES.items():
            self._tabs[section] = tab = tabs.add_tab(title)
            with tab:
                for par in (p for p in SLIDERS if p.section == section):
                    self.sliders[par.name] = gui.add_slider(
                        par.title,
                        min=par.spec.lo,
                        max=par.spec.hi,
                        step=par.spec.step,
                        initial_value=float(par.default),
                        hint=par.hint,
                    )
                if section == _SWITCHING.section:
                    self.switching = gui.add_dropdown(
                        f"Switching {_SWITCHING.spec.symbol}",
                        tuple(SWITCHINGS),
                        initial_value=next(k for k, v in SWITCHINGS.items() if v == _SWITCHING.default),
                        hint=_SWITCHING.spec.help,
                    )
                if section == "plant":
                    self.friction = gui.add_checkbox(
                        "Friction f_r", True, hint="f_r = f_c sign(φ̇) + f_v φ̇ [N m], off: none"
                    )
        self.lessons_tab = tabs.add_tab("Lessons")
        """The tab of the lessons (app/lessons.py adds them) and of the presets."""
        with self.lessons_tab:
            self.preset = gui.add_dropdown("Preset", tuple(PRESETS), initial_value="Letter, Table 1")
            self.apply_preset = gui.add_button("Apply preset")
            self.defaults = gui.add_button("Reset to defaults")

        inputs: list[viser.GuiInputHandle[Any]] = [
            self.mode,
            self.speed,
            self.dt,
            self.task,
            self.loop,
            self.window,
            self.friction,
            self.switching,
            *self.sliders.values(),
        ]
        for handle in inputs:
            handle.on_update(self._changed)
        self.build_per_joint(len(base.initial_offset))
        self.run_buttons.on_click(self._run_clicked)
        self.apply_preset.on_click(lambda _: self._apply_preset())
        self.defaults.on_click(lambda _: self._reset_defaults())
        # Keyboard shortcuts (viser commands; they do not fire while a text field has focus). Not W,
        # A, S, D, Q, E or the arrows: those move viser's camera.
        hotkeys: tuple[tuple[str, Literal["space", "N", "R"], object, str], ...] = (
            ("Play / pause", "space", None, "run or pause the simulation"),
            ("Step", "N", "step", "advance by the chosen step (when paused)"),
            ("Reset", "R", Reset(), "back to t = 0"),
        )
        for label, key, command, what in hotkeys:
            shortcut = gui.add_command(label, hotkey=key, description=what)
            shortcut.on_trigger(self._hotkey(command))
        self._applied = self.settings()

    @property
    def plant_tab(self) -> viser.GuiTabHandle:
        """The Plant tab (the instruments add their Kick and push folder to it)."""
        return self._tabs["plant"]

    @property
    def applied(self) -> LiveSettings:
        """The settings last accepted by the core (what the run uses)."""
        assert self._applied is not None
        return self._applied

    def _apply_preset(self) -> None:
        self.load(PRESETS[self.preset.value]())

    def _reset_defaults(self) -> None:
        with self._lock:
            self.preset.value = "Letter, Table 1"
            self.load(PRESETS["Letter, Table 1"]())

    def _hotkey(self, command: object) -> Callable[[object], None]:
        """The callback of a hotkey standing for `command`."""
        return lambda _: self._live.submit(self._command(command))

    def _command(self, command: object) -> Command:
        """The command a hotkey stands for now (Play or Pause; a Step of the chosen size)."""
        if command is None:
            snap = self._live.snapshot()
            return Pause() if snap is not None and snap.playing else Play()
        if command == "step":
            return self.step()
        assert isinstance(command, (Play, Pause, Step, Reset))
        return command

    def step(self) -> Step:
        """A Step of the size chosen in "Step by" (at least one control step)."""
        seconds = STEPS[self.step_size.value]
        dt = self._applied.config.dt if self._applied is not None else self._base.dt
        return Step(1 if seconds is None else max(1, round(seconds / dt)))

    def _run_clicked(self, event: viser.GuiEvent) -> None:
        commands: dict[str, Command] = {"Play": Play(), "Pause": Pause(), "Reset": Reset()}
        value = self.run_buttons.value
        self._live.submit(self.step() if value == "Step" else commands[value])

    def build_per_joint(self, n: int) -> None:
        """(Re)make the "Per joint" folders: one slider per joint for each gain, set to the gain's value."""
        gui = self._server.gui
        for folder in self._per_joint_folders:
            folder.remove()
        self._per_joint_folders = []
        self.per_joint = {}
        for section in TAB_TITLES:
            pars = [p for p in SLIDERS if p.section == section and p.spec.per_joint]
            if not pars:
                continue
            with self._tabs[section]:
                folder = gui.add_folder("Per joint", expand_by_default=False)
            self._per_joint_folders.append(folder)
            with folder:
                for par in pars:
                    value = float(self.sliders[par.name].value)
                    spec = par.spec
                    handles = [
                        gui.add_slider(f"{par.title} {j + 1}", min=spec.lo, max=spec.hi, step=spec.step,
                                       initial_value=value, hint=f"{par.hint}, joint {j + 1}")
                        for j in range(n)
                    ]  # fmt: skip
                    for h in handles:
                        h.on_update(self._changed)
                    self.per_joint[par.name] = handles

    def settings(self) -> LiveSettings:
        """The settings the controls show now (raises ConfigError if they are inconsistent)."""
        chosen: dict[str, Any] = {"switching": SWITCHINGS[self.switching.value]}
        for name, handle in self.sliders.items():
            values = [float(h.value) for h in self.per_joint.get(name, [])] or [float(handle.value)]
            chosen[name] = values[0] if len(set(values)) == 1 else tuple(values)
        base = self._base
        task: CartesianTask | JointTask
        if TASKS[self.task.value] == "joint":
            posture = base.posture if base.posture is not None else DEFAULT_SEED
            task = base.task if isinstance(base.task, JointTask) else JointTask(center=tuple(posture))
        else:
            task = base.task if isinstance(base.task, CartesianTask) else self._path_task
        mode = MODES[self.mode.value]
        config = dataclasses.replace(
            base,
            controller=RUNS[mode][-1],  # (each run sets its own; one value, so equal settings compare equal)
            task=task,
            dt=DTS[self.dt.value],
            plant=dataclasses.replace(base.plant, friction=bool(self.friction.value)),
        )
        config = set_parameters(config, chosen)
        return LiveSettings(
            mode=mode,
            config=config,
            speed=SPEEDS[self.speed.value],
            loop=bool(self.loop.value),
            plot_window=WINDOWS[self.window.value],
        )

    def load_config(self, config: SimConfig, mode: Mode) -> None:
        """Show and run a whole configuration (a settings file's): what no control shows (duration,
        initial offset, task shape, disturbance, kicks, plant sizing) is taken as it is; nothing
        is applied if the core refuses it (ConfigError)."""
        with self._lock:
            previous = self._base
            self._base = config
            try:
                LiveSettings(mode=mode, config=config)  # the core's own checks, before any control moves
                self.show(dataclasses.replace(self.applied, mode=mode, config=config))
                if not self.submit():
                    raise ConfigError("the settings were refused")
            except ConfigError:
                self._base = previous
                self.show(self.applied)
                raise

    def use_robot(self, base: SimConfig) -> LiveSettings:
        """Take another arm's defaults (its task, plant sizing and gains); returns the settings to run.

        The controls show the arm's gains afterwards; nothing is submitted (the caller sends them
        with the robot, so that they cannot reach the old arm).
        """
        with self._lock:
            values: dict[str, object] = {p.name: p.get(base) for p in SLIDERS}
            values["friction"] = base.plant.friction
            values["switching"] = base.smc.switching
            self._loading.active = True
            try:
                self._base = base
                self._path_task = base.task
                # The old arm's per-joint sliders go first: an update queued for one of them in the
                # same batch as its removal would reach a control the page no longer has.
                self.build_per_joint(len(base.initial_offset))
                self._set_values(values, {str(v): k for k, v in MODES.items()})
            finally:
                self._loading.active = False
            self._applied = self.settings()
            return self._applied

    def _changed(self, event: viser.GuiEvent) -> None:
        with self._lock:
            if getattr(self._loading, "active", False):
                return  # load() submits once, when every control is set
            key = next((k for k, h in self.sliders.items() if h is event.target), None)
            if key in self.per_joint:  # a gain's main slider sets it on every joint
                self._loading.active = True
                try:
                    for h in self.per_joint[key]:
                        h.value = float(event.target.value)
                finally:
                    self._loading.active = False
            self.submit(event.client)

    def submit(self, client: viser.ClientHandle | None = None) -> bool:
        """Apply what the controls show; if the core refuses it, show the settings in force again.

        The refusal is told once, to the browser that made the change (`client`).
        """
        with self._lock:
            try:
                settings = self.settings()
            except ConfigError as exc:
                if self._applied is not None:
                    self.show(self._applied)
                if client is not None:
                    client.add_notification("Setting refused", str(exc), color="red", auto_close_seconds=8)
                return False
            self._applied = settings
            self._submitted = time.monotonic()
            self._live.submit(Apply(settings))
            return True

    def submitted_within(self, seconds: float) -> bool:
        """Whether these controls submitted settings in the last `seconds`."""
        return time.monotonic() - self._submitted < seconds

    def follow(self, settings: LiveSettings) -> None:
        """Take settings another view applied to the same run as the ones in force: show them and
        keep what no control shows (duration, kicks, ...); nothing is submitted."""
        with self._lock:
            previous = self._base
            self._base = settings.config
            self._loading.active = True
            try:
                self.show(settings)
            except Exception:
                self._base = previous
                raise
            finally:
                self._loading.active = False
            self._applied = settings

    def show(self, settings: LiveSettings) -> None:
        """Set every control to `settings` (nothing is submitted)."""
        with self._lock:
            config = settings.config
            values: dict[str, object] = {p.name: p.get(config) for p in SLIDERS}
            values["friction"] = config.plant.friction
            values["switching"] = config.smc.switching
            values["mode"] = settings.mode
            values["speed"] = next(k for k, v in SPEEDS.items() if v == settings.speed)
            values["dt"] = next((k for k, v in DTS.items() if math.isclose(v, config.dt)), "1 ms")
            joint = isinstance(config.task, JointTask)
            values["task"] = "Joint sinusoids (no IK)" if joint else "Cartesian path (IK)"
            values["loop"] = settings.loop
            values["window"] = next((k for k, v in WINDOWS.items() if v == settings.plot_window), "5 s")
            self._loading.active = True
            try:
                self._set_values(values, {str(v): k for k, v in MODES.items()})
            finally:
                self._loading.active = False

    def load(self, values: dict[str, object]) -> bool:
        """Set the controls to a preset's values, then submit the settings once; False (and the
        settings in force shown again) if the core refused them."""
        with self._lock:
            inverse_modes = {str(v): k for k, v in MODES.items()}
            # Assigning .value runs the callbacks in this thread: hold them back until all are set.
            self._loading.active = True
            try:
                self._set_values(values, inverse_modes)
            finally:
                self._loading.active = False
            return self.submit()

    def values(self) -> dict[str, object]:
        """The settings in force as a preset's values (what `load` takes)."""
        applied = self.applied
        config = applied.config
        out: dict[str, object] = {p.name: p.get(config) for p in SLIDERS}
        out.update(
            mode=applied.mode,
            friction=config.plant.friction,
            switching=config.smc.switching,
            dt=next((k for k, v in DTS.items() if math.isclose(v, config.dt)), "1 ms"),
            task="Joint sinusoids (no IK)" if isinstance(config.task, JointTask) else "Cartesian path (IK)",
            speed=next(k for k, v in SPEEDS.items() if v == applied.speed),
            loop=applied.loop,
            window=next((k for k, v in WINDOWS.items() if v == applied.plot_window), "5 s"),
        )
        return out

    def _set_values(self, values: dict[str, object], inverse_modes: dict[str, str]) -> None:
        with self._server.atomic():
            for key, value in values.items():
                if key == "mode":
                    self.mode.value = inverse_modes[str(value)]
                elif key == "switching":
                    self.switching.value = next(k for k, v in SWITCHINGS.items() if v == value)
                elif key == "friction":
                    self.friction.value = bool(value)
                elif key == "dt":
                    self.dt.value = str(value)
                elif key == "task":
                    self.task.value = str(value)
                elif key == "speed":
                    self.speed.value = str(value)
                elif key == "loop":
                    self.loop.value = bool(value)
                elif key == "window":
                    self.window.value = str(value)
                elif isinstance(value, tuple):  # one value per joint
                    for h, v in zip(self.per_joint.get(key, []), value):
                        h.value = float(v)
                else:
                    self.sliders[key].value = float(value)  # type: ignore[arg-type]
                    for h in self.per_joint.get(key, []):
                        h.value = float(value)  # type: ignore[arg-type]
