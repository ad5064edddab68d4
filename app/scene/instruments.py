"""The instruments: push and kick the arm, scrub back through the run and resume, pin and compare.

Every control here only submits a command to the live run (`smc_core.live`): Kick, Pull, Seek,
Resume, Pin, Unpin. The timeline follows the run (set by the render thread); moving it pauses the
run and shows that instant. A push is a Ctrl/Cmd-drag on the grey ball at an end effector (the scene
reports the drag); it pulls every arm alike, in its own frame.
"""

from __future__ import annotations

import math
import threading
import time

import viser

from smc_core import RobotModel
from smc_core.live import Kick, LiveSnapshot, Pause, Pin, Pull, Resume, Run, Seek, Unpin

from ..controls.panel import Controls
from ..part import Frame, Part
from .arms import Scene

KICK_JOINT_ALL = "all joints"


TYPING_GRACE = 0.6
"""How long after a page moved the timeline the render thread does not set it [s]."""


class Instruments(Part):
    """The Replay and Compare rows under the Run buttons, and Kick and push in the Plant tab."""

    def __init__(self, server: viser.ViserServer, live: Run, controls: Controls, scene: Scene) -> None:
        self._server = server
        self._live = live
        self._controls = controls
        self._lock = threading.Lock()
        gui = server.gui
        after = controls.step_size.order
        self.timeline = gui.add_slider(
            "Timeline t [s]",
            min=0.0,
            max=float(controls.applied.config.duration),
            step=0.001,
            initial_value=0.0,
            order=after + 0.01,
            hint="drag to pause and show that instant of the run",
        )
        self.replay = gui.add_button_group(
            "Replay",
            ("◀ Back", "Forward ▶", "Resume from here"),
            order=after + 0.02,
            hint="while replaying, Play goes on from the live end; Resume from here branches the run "
            "at the instant shown",
        )
        self.compare = gui.add_button_group("Compare", ("Pin this run", "Unpin"), order=after + 0.03)
        with controls.plant_tab, gui.add_folder("Kick and push", expand_by_default=True):
            self.kick_joint = gui.add_dropdown(
                "Kick joint",
                (KICK_JOINT_ALL, "1", "2", "3"),
                initial_value="2",
                hint="which joint the kick hits",
            )
            self.kick_size = gui.add_slider(
                "Kick impulse [N m s]",
                min=-2.0,
                max=2.0,
                step=0.05,
                initial_value=0.5,
                hint="a torque impulse over one control step, on the true plant only",
            )
            self.kick = gui.add_button("Kick", hint="kick every arm alike (key K)")
            self.stiffness = gui.add_slider(
                "Push stiffness k [N/m]",
                min=10.0,
                max=1000.0,
                step=10.0,
                initial_value=100.0,
                hint="the spring of a Ctrl/Cmd-drag on an end effector's grey ball",
            )
            gui.add_markdown(
                "Ctrl/Cmd-drag the grey ball at an end effector: a spring pulls it (every arm "
                "alike), drawn as a black arrow; δ sees it, δ̂ must catch it."
            )
        self.timeline.on_update(self._timeline_moved)
        self.replay.on_click(self._replay_clicked)
        self.compare.on_click(self._compare_clicked)
        self.kick.on_click(lambda _: self._kick())
        gui.add_command(
            "Kick", hotkey="K", description="kick the arm (Plant tab: joint and size)"
        ).on_trigger(lambda _: self._kick())
        scene.on_pull = self._pulled
        self._puller: int | None = None
        """The page whose drag pulls the arms now."""
        self._shown_t = 0.0
        self._moved_at = -math.inf
        """When a page last moved the timeline (time.monotonic()): the render thread leaves it alone
        for TYPING_GRACE, so that a value being typed is not overwritten under the cursor."""

    def set_joints(self, n: int) -> None:
        """The kick's joint choices for an arm of n joints."""
        self.kick_joint.options = (KICK_JOINT_ALL, *(str(j + 1) for j in range(n)))
        self.kick_joint.value = "1" if n < 2 else "2"

    def _kick(self) -> None:
        joint = None if self.kick_joint.value == KICK_JOINT_ALL else int(self.kick_joint.value)
        self._live.submit(Kick(joint, float(self.kick_size.value)))

    def _pulled(self, name: str, target: tuple[float, float, float] | None, client_id: int) -> None:
        with self._lock:
            if target is None and self._puller not in (None, client_id):
                return  # another page's drag ended: this one still pulls
            self._puller = None if target is None else client_id
        self._live.submit(Pull(target, float(self.stiffness.value)))

    def client_left(self, client_id: int) -> None:
        """A page that left mid-drag sends no end: let go for it."""
        with self._lock:
            if self._puller != client_id:
                return
            self._puller = None
        self._live.submit(Pull(None))

    def _timeline_moved(self, event: viser.GuiEvent) -> None:
        if event.client is None:  # the render thread following the run
            return
        t = float(self.timeline.value)
        with self._lock:
            # What the page shows now: the seek it asks for will not be pushed back to it (the box
            # showed "2" after "2.5" was typed: the push of "2" arrived, and "2.5", equal to the
            # value already held, was never sent again).
            self._shown_t, self._moved_at = t, time.monotonic()
        snap = self._live.snapshot()
        if snap is not None and snap.playing:
            self._live.submit(Pause())
        self._live.submit(Seek(t))

    def _replay_clicked(self, event: viser.GuiEvent) -> None:
        choice = self.replay.value
        snap = self._live.snapshot()
        if choice == "Resume from here":
            self._live.submit(Resume())
            return
        if snap is None:
            return
        if snap.playing:
            self._live.submit(Pause())
        seconds = self._controls.run.step_seconds()
        step = snap.settings.config.dt if seconds is None else seconds
        if choice == "◀ Back":
            self._live.submit(Seek(max(0.0, snap.t - step)))
        else:
            self._live.submit(self._controls.step())

    def _compare_clicked(self, event: viser.GuiEvent) -> None:
        self._live.submit(Pin() if self.compare.value == "Pin this run" else Unpin())

    def update(self, snap: LiveSnapshot) -> None:
        """Follow the run on the timeline (from the render thread, at every frame: paused too)."""
        duration = float(snap.settings.config.duration)
        with self._server.atomic():
            if self.timeline.max != duration:
                self.timeline.max = duration
            t = round(min(snap.t, duration), 3)
            if time.monotonic() - self._moved_at < TYPING_GRACE:
                return
            if self._moved_at > -math.inf:
                # A page typed an instant: its box may show an echo of a partial entry ("2" of
                # "2.5") that viser will not correct, since the value held (2.5) has not changed.
                # Send a value that differs now and the value in force at the next update (viser
                # sends only changes, the latest of each batch).
                self._moved_at = -math.inf
                self._shown_t = math.nan
                self.timeline.value = t + 10.0 ** -(self.timeline.precision + 2)
            elif not math.isclose(t, self._shown_t):
                self._shown_t = t
                self.timeline.value = t

    def draw(self, frame: Frame) -> None:
        if frame.snap is not None and (frame.plot or frame.snap.status != "running"):
            self.update(frame.snap)  # (paused: a typed instant is re-sent)

    def robot_changed(self, model: RobotModel) -> None:
        self.set_joints(model.n)
