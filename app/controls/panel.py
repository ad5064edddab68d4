"""The control panel: the run's own settings (`smc_core.run_settings`), the gains' tabs, the Run
buttons and the presets, all built from the core's declarations.

GUI callbacks never touch the simulation: each one reads every control, builds a LiveSettings and
submits it (idempotent, so several callbacks at once are harmless). Values go in and out as plain
dicts by name (a preset's, a lesson's: `dt = 0.001`, never a menu's words).
"""

from __future__ import annotations

import contextlib
import dataclasses
import threading
import time
from typing import Any

import viser

from smc_core import ConfigError, SimConfig, set_parameters
from smc_core.live import Apply, LiveSettings, Mode, Pin, Play, Reset, Run, Step
from smc_core.run_settings import RUN_SETTINGS, SHOWN, run_values, with_run_values

from ..part import Frame, Part
from .choices import MENUS, PRESETS, SLIDERS
from .gains import GainSliders
from .run_buttons import RunButtons

FOLLOW_GRACE = 1.0
"""A view's own submission is this long on its way before it follows another view's [s]."""
COMPARE_AGAIN = 2.0
"""A load within this long [s] of the last, while its run is on its way, is a second click: it keeps
the last one's pin and instant."""
COMPARE_FROM = 0.5
"""A run shorter than this [s] is not pinned before a loaded point replaces it: too little to compare."""
LETTER = "Letter, Table 1"
"""The preset of the letter's settings (what "Reset to defaults" gives)."""


class Controls(Part):
    """One view's control panel over `live` (the shared view's: every browser drives the same run)."""

    def __init__(
        self,
        server: viser.ViserServer,
        live: Run,
        base: SimConfig,
        plot_container=None,
        *,
        follows: bool = False,
    ) -> None:
        """`plot_container` (a tab or folder) holds the plot-window choice; the panel itself if None.
        `follows`: the run is shared with other views, whose settings these controls then show."""
        self._server = server
        self._follows = follows
        self._live = live
        self._base = base
        self._path_task = base.task
        """The arm's Cartesian path (what the Task menu's first choice runs)."""
        self._loading = threading.local()
        self._lock = threading.RLock()
        """Held while the controls are read and submitted or set: viser runs callbacks on a pool, and
        a read interleaved with another callback's writes would submit values no control shows."""
        self._submitted = -float("inf")  # when submit() last sent settings [time.monotonic()]
        self._applied: LiveSettings | None = None
        """The settings last accepted by the core (what the run uses)."""
        gui = server.gui
        self.run = RunButtons(server, live, lambda: self.applied.config.dt if self._applied else base.dt)
        self.menus: dict[str, viser.GuiInputHandle[Any]] = {}
        """The control of each shown run setting, by its name ("dt")."""
        for name in ("mode", "speed", "dt", "task", "loop"):
            self.menus[name] = _control(gui, name)
        with plot_container if plot_container is not None else contextlib.nullcontext():
            self.menus["window"] = _control(gui, "window")
        self.tabs = gui.add_tab_group()
        self.gains = GainSliders(server, self.tabs, self._changed)
        with self.gains.tabs["plant"]:
            self.menus["friction"] = _control(gui, "friction")
        self.gains.add_folders()  # (the real arm's folder, below the plant's own)
        self.lessons_tab = self.tabs.add_tab("Lessons")
        """The tab of the lessons (app/lessons/tab.py adds them) and of the presets."""
        with self.lessons_tab:
            self.preset = gui.add_dropdown("Preset", tuple(PRESETS), initial_value=LETTER)
            self.apply_preset = gui.add_button("Apply preset")
            self.defaults = gui.add_button("Reset to defaults")
        for handle in self.menus.values():
            handle.on_update(self._changed)
        self.gains.build_per_joint(len(base.initial_offset))
        self.apply_preset.on_click(lambda _: self._apply_preset())
        self.defaults.on_click(lambda _: self._reset_defaults())
        self._applied = self.settings()

    # The controls a test or a script drives by hand.
    mode = property(lambda self: self.menus["mode"])
    speed = property(lambda self: self.menus["speed"])
    dt = property(lambda self: self.menus["dt"])
    task = property(lambda self: self.menus["task"])
    loop = property(lambda self: self.menus["loop"])
    window = property(lambda self: self.menus["window"])
    friction = property(lambda self: self.menus["friction"])
    sliders = property(lambda self: self.gains.sliders, doc="The main slider of each gain, by name.")
    per_joint = property(lambda self: self.gains.per_joint, doc="Each per-joint gain's sliders.")
    step_size = property(lambda self: self.run.step_size)
    run_buttons = property(lambda self: self.run.buttons)

    @property
    def plant_tab(self) -> viser.GuiTabHandle:
        """The Plant tab (the instruments add their Kick and push folder to it)."""
        return self.gains.tabs["plant"]

    live = property(lambda self: self._live, doc="The run these controls drive.")
    comparing: tuple[float, float] | None = None
    """The instant [s] a loaded point's run is on its way to, beside its pin, and when it was sent
    (time.monotonic) (`load_point_compared`)."""

    @property
    def applied(self) -> LiveSettings:
        """The settings last accepted by the core (what the run uses)."""
        assert self._applied is not None
        return self._applied

    def step(self) -> Step:
        """A Step of the size chosen in "Step by" (at least one control step)."""
        return self.run.step()

    def _apply_preset(self) -> None:
        self.load(PRESETS[self.preset.value]())

    def _reset_defaults(self) -> None:
        with self._lock:
            self.preset.value = LETTER
            self.load(PRESETS[LETTER]())

    def settings(self) -> LiveSettings:
        """The settings the controls show now (raises ConfigError if they are inconsistent)."""
        shown = {name: _read(name, self.menus[name]) for name in SHOWN}
        live = with_run_values(self._base, shown, self._path_task)  # type: ignore[arg-type]
        return dataclasses.replace(live, config=set_parameters(live.config, self.gains.values()))

    def values(self) -> dict[str, object]:
        """The settings in force as a preset's values (what `load` takes)."""
        applied = self.applied
        out: dict[str, object] = {p.name: p.get(applied.config) for p in SLIDERS}
        out.update({p.name: p.get(applied.config) for p in MENUS})
        return out | run_values(applied)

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
            values.update({p.name: p.get(base) for p in MENUS})
            with self._held():
                self._base = base
                self._path_task = base.task
                # The old arm's per-joint sliders go first: an update queued for one of them in the
                # same batch as its removal would reach a control the page no longer has.
                self.gains.build_per_joint(len(base.initial_offset))
                self._set_values(values)
            self._applied = self.settings()
            return self._applied

    def _changed(self, event: viser.GuiEvent) -> None:
        with self._lock:
            if getattr(self._loading, "active", False):
                return  # load() submits once, when every control is set
            key = self.gains.name_of(event.target)
            if key is not None:  # a gain's main slider sets it on every joint
                with self._held():
                    self.gains.spread(key, float(event.target.value))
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
            try:
                self.show(settings)
            except Exception:
                self._base = previous
                raise
            self._applied = settings

    def draw(self, frame: Frame) -> None:
        """Show the settings another view applied to a shared run (not this view's own, still on
        its way, and only for the same arm): else a change made here would send stale ones back."""
        snap = frame.snap
        if (
            self._follows
            and snap is not None
            and snap.settings != self.applied
            and not self.submitted_within(FOLLOW_GRACE)
            and len(snap.settings.config.initial_offset) == len(self._base.initial_offset)
        ):
            self.follow(snap.settings)

    def show(self, settings: LiveSettings) -> None:
        """Set every control to `settings` (nothing is submitted)."""
        with self._lock:
            config = settings.config
            values: dict[str, object] = {p.name: p.get(config) for p in SLIDERS}
            values.update({p.name: p.get(config) for p in MENUS})
            with self._held():
                self._set_values(values | run_values(settings))

    def load(self, values: dict[str, object]) -> bool:
        """Set the controls to a preset's values, then submit the settings once; False (and the
        settings in force shown again) if the core refused them."""
        with self._lock:
            try:
                with self._held():  # (assigning .value runs the callbacks in this thread)
                    self._set_values(values)
            except ConfigError:  # a run setting's value no control offers
                self.show(self.applied)
                return False
            return self.submit()

    def load_point(self, point: dict[str, float]) -> bool:
        """Set these sliders (each value within its slider's range, which shows it) and keep every
        other control; one submission (a landscape's or a front's point)."""
        specs = {p.name: p.spec for p in SLIDERS}
        values = self.values()
        for name, value in point.items():
            spec = specs[name]
            values[name] = float(min(max(value, spec.lo), spec.hi))
        return self.load(values)

    @contextlib.contextmanager
    def _held(self):
        """Hold the controls' callbacks back while values are set (one submission, afterwards)."""
        self._loading.active = True
        try:
            yield
        finally:
            self._loading.active = False

    def _set_values(self, values: dict[str, object]) -> None:
        with self._server.atomic():
            for key, value in values.items():
                if key in RUN_SETTINGS:
                    _write(key, self.menus[key], value)
                else:
                    self.gains.show(key, value)


def _control(gui: Any, name: str) -> viser.GuiInputHandle[Any]:
    """The control of a run setting: a checkbox for a yes or no, else a menu of its choices' words."""
    s = RUN_SETTINGS[name]
    if not s.choices:
        return gui.add_checkbox(s.label, s.default, hint=s.hint)
    return gui.add_dropdown(
        s.label, tuple(w for _, w in s.choices), initial_value=s.words(s.default), hint=s.hint
    )


def _read(name: str, handle: viser.GuiInputHandle[Any]) -> object:
    s = RUN_SETTINGS[name]
    return s.value(handle.value) if s.choices else bool(handle.value)


def _write(name: str, handle: viser.GuiInputHandle[Any], value: object) -> None:
    s = RUN_SETTINGS[name]
    handle.value = s.words(s.check(value)) if s.choices else s.check(value)


def load_point_compared(controls: Controls, point: dict[str, float]) -> str:
    """A one-click before and after: pin the run as it is, load `point` (`Controls.load_point`),
    and run again from t = 0 to the instant it had reached, so that the charts draw the old gains
    pale beside the new ones over the same seconds. What it did, in words ("" if refused)."""
    live = controls.live
    snap = live.snapshot()
    t = snap.t_end if snap is not None and snap.runs else 0.0
    # A load while the last one's run is still on its way to its instant (a double click, or the
    # next point picked at once) keeps that pin and that instant: it would pin the new gains' own
    # first seconds, or run on past the pin.
    pending, since = controls.comparing or (0.0, -float("inf"))
    again = snap is not None and snap.playing and t < pending and time.monotonic() - since < COMPARE_AGAIN
    t = pending if again else t
    if t >= COMPARE_FROM and not again:
        live.submit(Pin())
    if not controls.load_point(point):
        return ""
    live.submit(Reset())
    if t < COMPARE_FROM:
        controls.comparing = None
        live.submit(Play())
        return "loaded; the run starts again from t = 0"
    controls.comparing = (t, time.monotonic())
    live.submit(Play(until=t))
    return f"loaded: the run so far is pinned (pale), and the new gains run again from 0 to t = {t:.3g} s"
