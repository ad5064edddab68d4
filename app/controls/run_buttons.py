"""Play, Pause, Step and Reset: the Run buttons, the "Step by" menu and their keyboard shortcuts."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Literal

import viser

from smc_core.live import Command, Pause, Play, Reset, Run, Step

STEPS = {"1 control step": None, "10 ms": 0.01, "100 ms": 0.1}
"""What Step advances: one control step, or this many seconds of simulation [s]."""


class RunButtons:
    """The Run buttons and "Step by" (drawn where the panel is), sending their commands to `live`;
    `dt()` is the control period in force [s]."""

    def __init__(self, server: Any, live: Run, dt: Callable[[], float]) -> None:
        self._live, self._dt = live, dt
        gui = server.gui
        self.buttons = gui.add_button_group("Run", ("Play", "Pause", "Step", "Reset"))
        self.step_size = gui.add_dropdown(
            "Step by", tuple(STEPS), initial_value="1 control step", hint="what Step (and the N key) advances"
        )
        self.buttons.on_click(self._clicked)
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

    def step_seconds(self) -> float | None:
        """What "Step by" advances [s], or None for one control step."""
        return STEPS[self.step_size.value]

    def step(self) -> Step:
        """A Step of the size chosen in "Step by" (at least one control step)."""
        seconds = self.step_seconds()
        return Step(1 if seconds is None else max(1, round(seconds / self._dt())))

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

    def _clicked(self, event: viser.GuiEvent) -> None:
        commands: dict[str, Command] = {"Play": Play(), "Pause": Pause(), "Reset": Reset()}
        value = self.buttons.value
        self._live.submit(self.step() if value == "Step" else commands[value])
