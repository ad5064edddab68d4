"""LiveRun: the simulation in a background thread, commands in, snapshots out.

The thread owns every Simulation. Other threads never touch them: they `submit` frozen commands,
which the thread applies between two control steps, and read `snapshot()`, the latest frozen state
(latest wins), and `events()`, an ordered list of what happened (never dropped). The thread paces the
simulation to wall-clock time x speed, and keeps running (paused) after a divergence or an exception
in the simulation, so that Reset recovers. Nothing here imports a GUI toolkit.
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import math
import queue
import threading
import time
from collections import deque
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any, ClassVar

import numpy as np

from ..errors import SimulationDiverged, SmcError
from ..external import Push
from ..log import RunLog
from ..metrics import LiveMetrics
from ..model import RobotModel
from ..reference import Reference
from ..simulation import TIME_GRID, SimConfig, Simulation, Snapshot, make_reference
from .commands import (
    MODES,
    Apply,
    ChangeRobot,
    Command,
    Kick,
    LiveSettings,
    Open,
    Pause,
    Pin,
    Play,
    Pull,
    Reset,
    Resume,
    Seek,
    Step,
    Unpin,
)
from .pacing import steps_due
from .snapshots import LiveEvent, LiveSnapshot, Publications, RunView, Status, drained, robot_key
from .windows import PlotWindows, ReachTracker, aligned, detail_window, phase_trail, window_metrics

SHORTEST_SLEEP = 0.001
"""Shortest sleep of the simulation thread between two batches of steps [s] (it wakes once per
publication, `publish_hz` times a second, unless it is behind or a command comes)."""

log = logging.getLogger(__name__)

REFERENCE_CACHE = 8
"""Joint references kept by a LiveRun (each is 9 floats per control step)."""
PHASE_POINTS = 90
"""States in a phase-plane trail."""
EE_TRAIL = (4.0, 100)
"""While scrubbing, the end-effector trail: its length [s] and points."""


class LiveRun:
    """Owns the simulation thread. Thread-safe: `submit`, `snapshot`, `events`, `export_csv`, `stop`."""

    def __init__(
        self,
        settings: LiveSettings | None = None,
        model: RobotModel | None = None,
        *,
        publish_hz: float = 30.0,
        plot_points: int = 150,
        plot_hz: float = 6.0,
        metrics_window: float = 3.0,
        metrics_hz: float = 1.0,
        playing: bool = True,
        publications: Publications | None = None,
    ) -> None:
        """`publications`: announce each snapshot there (the runs of a worker process share one,
        which its sender waits on); by default the run's own."""
        self._model = model if model is not None else RobotModel()
        self._robot_key_of: tuple[RobotModel | None, str] = (None, "")
        self._export_model = self._model.copy()
        self._export_lock = threading.Lock()
        self._settings = settings if settings is not None else LiveSettings()
        self._publish_period = 1.0 / publish_hz
        self._plot_points = plot_points
        self._plot_period = 1.0 / plot_hz
        self._last_windows = -math.inf
        self._windows: dict[str, dict[str, np.ndarray]] = {}
        self._metrics_window = metrics_window
        self._metrics_period = 1.0 / metrics_hz
        self._commands: queue.Queue[Command] = queue.Queue()
        self._nudged = threading.Event()  # (set by submit: a command ends the thread's sleep)
        self._events: deque[LiveEvent] = deque()
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._playing = playing
        self._status: Status = "preparing"
        self._message = "computing the joint reference (inverse kinematics)"
        self._sims: list[Simulation] = []
        self._references: dict[tuple, Reference] = {}  # by reference_key, newest last
        self._building: tuple[tuple, Future] | None = None  # the reference being computed, if any
        self._builder = ThreadPoolExecutor(max_workers=1, thread_name_prefix="smc-reference")
        self._deferred: list[Command] = []  # Step commands that came while preparing
        # Plot buckets of each packed log block, per controller, for one (log, stride).
        self._plot_windows = PlotWindows(plot_points)
        self._path = np.zeros((0, 3))
        self._seq = 0
        self._published_status: Status | None = None
        self._snapshot: LiveSnapshot | None = None
        self._publications = publications if publications is not None else Publications()
        self._metrics: dict[str, LiveMetrics] = {}
        self._last_metrics = -math.inf
        self._rtf_samples: deque[tuple[float, float]] = deque(maxlen=64)
        self._shown: int | None = None
        """While scrubbing, the step shown (its row of every log); None: the live end."""
        self._until: float | None = None
        """Pause when the run reaches this time [s] (Play(until=...)); None: run on."""
        self._pull: Pull | None = None
        self._pinned: dict[str, RunLog] | None = None
        self._pinned_at: float | None = None
        self._pinned_key: tuple | None = None
        """The pinned run's arm, time grid and task (`_reference_key`)."""
        self._pinned_windows: dict[str, dict[str, np.ndarray]] = {}
        self._pinned_metrics: dict[str, LiveMetrics] = {}
        self._phases: dict[str, dict[str, np.ndarray]] = {}
        self._reach = ReachTracker()
        self._thread = threading.Thread(target=self._main, name="smc-live", daemon=True)

    # -- the interface other threads use -------------------------------------------------------

    def start(self) -> LiveRun:
        """Start the simulation thread; returns self."""
        self._thread.start()
        return self

    def stop(self, timeout: float = 5.0) -> None:
        """Ask the thread to end and wait for it."""
        self._stop.set()
        self._commands.put(Pause())
        self._nudged.set()
        if self._thread.is_alive():
            self._thread.join(timeout)
        self._builder.shutdown(wait=False, cancel_futures=True)

    @property
    def alive(self) -> bool:
        """Whether the simulation thread is running."""
        return self._thread.is_alive()

    def submit(self, command: Command) -> None:
        """Queue a command for the simulation thread (never blocks, never raises for a bad value)."""
        self._commands.put(command)
        self._nudged.set()

    def snapshot(self) -> LiveSnapshot | None:
        """The latest published state (None until the first publication)."""
        return self._snapshot

    def wait_published(self, after: int, timeout: float) -> None:
        """Return once a snapshot newer than seq `after` is published, or after `timeout` [s]."""
        self._publications.wait_after(self.snapshot, after, timeout)

    def events(self) -> list[LiveEvent]:
        """Events since the last call, oldest first."""
        return drained(self._events)

    def export_csv(self) -> dict[str, str]:
        """The current run of each controller as CSV text (the columns of `smc-sim run`), by name."""
        logs = self.export_logs()
        out = {}
        with self._export_lock:  # one pinocchio workspace for exports, shared by the callers' threads
            for run_log in logs:
                ee = self._export_model.ee_positions(run_log.array("q"))
                ee_des = self._export_model.ee_positions(run_log.array("q_des"))
                out[run_log.controller] = run_log.to_csv_text(ee, ee_des)
        return out

    def export_logs(self) -> list[RunLog]:
        """A copy of each running controller's log (cheap: the packed blocks are shared), all to the
        same step: the simulations advance one after the other, so a copy taken while they play can
        find one a batch ahead, and it is cut back to the step every one has reached (a recording
        whose CSVs differ in length is refused). Safe from any thread."""
        with self._lock:
            logs = [sim.log.copy() for sim in self._sims]
        common = min((len(x) for x in logs), default=0)
        return [x if len(x) == common else x.head(common) for x in logs]

    def detail_windows(self, t0: float, t1: float, points: int) -> dict[str, dict[str, np.ndarray]]:
        """Each running controller's log between t0 and t1 [s], envelope-decimated to about `points`
        (a drag-zoom's detail), by name. Safe from any thread."""
        logs = self.export_logs()
        dt = self._dt()
        return {x.controller: detail_window(x, t0, t1, dt, points) for x in logs}

    def logs(self) -> dict[str, RunLog]:
        """A copy of each running controller's log, by controller name (safe from any thread)."""
        return {log.controller: log for log in self.export_logs()}

    def configs(self) -> dict[str, SimConfig]:
        """The configuration each running controller's simulation uses now, by controller name."""
        with self._lock:
            return {sim.config.controller: sim.config for sim in self._sims}

    @property
    def pushing(self) -> bool:
        """Whether a push (a Ctrl-drag's spring) acts on the arms now."""
        with self._lock:
            return any(sim.push is not None for sim in self._sims)

    # -- the simulation thread -----------------------------------------------------------------

    def _main(self) -> None:
        try:
            self._rebuild()
        except Exception as exc:  # a bad URDF or task must not kill the thread: report, wait for commands
            self._fail(exc)
        anchor_wall = time.perf_counter()
        anchor_sim = self._t()
        last_publish = -math.inf
        while not self._stop.is_set():
            try:
                changed = self._collect_reference()
                changed = self._drain(block=not self._running()) or changed
                if changed:
                    anchor_wall, anchor_sim = time.perf_counter(), self._t()
                if self._running():
                    anchor_wall, anchor_sim = self._advance(anchor_wall, anchor_sim)
                now = time.perf_counter()
                # Publish when something changed: while paused, the views have nothing new to send.
                moved = self._running() or self._status != self._published_status
                if changed or (moved and now - last_publish >= self._publish_period):
                    self._publish()
                    last_publish = now
                if self._running() and self._settings.speed != math.inf:
                    # Sleep until the next publication (or the next control step, if later, for a
                    # period at most) or a command: the steps due meanwhile are taken together, just
                    # before they are published. A wake costs more than a step: a step in a batch
                    # after a sleep costs two to four times one in a long batch (bench/bench_wake.py:
                    # the core is slow after it slept), and the views draw at 20 Hz at most. The
                    # sleep also yields the GIL.
                    due = anchor_wall + (self._t() + self._dt() - anchor_sim) / self._settings.speed
                    wake = max(due, last_publish + self._publish_period) - time.perf_counter()
                    self._nudged.wait(min(max(wake, SHORTEST_SLEEP), self._publish_period))
                    self._nudged.clear()  # (before the commands are drained: none is missed)
                elif self._running():
                    time.sleep(0.0005)
            except Exception as exc:  # never let the thread die; the page and the log say what happened
                self._fail(exc)

    def _running(self) -> bool:
        return self._playing and self._status == "running"

    def _t(self) -> float:
        return self._sims[0].t if self._sims else 0.0

    def _dt(self) -> float:
        return self._settings.config.dt

    def _drain(self, *, block: bool) -> bool:
        """Apply queued commands; wait up to one publish period for one if `block`. True if any came."""
        got = False
        try:
            cmd = self._commands.get(timeout=self._publish_period) if block else self._commands.get_nowait()
        except queue.Empty:
            return False
        while True:
            got = True
            self._apply(cmd)
            try:
                cmd = self._commands.get_nowait()
            except queue.Empty:
                return got

    def _apply(self, cmd: Command) -> None:
        """Apply one command (the simulation thread, between two control steps): each kind has its
        handler below, listed in `_HANDLERS`; anything else is ignored."""
        handler = self._HANDLERS.get(type(cmd))
        if handler is not None:
            handler(self, cmd)

    def _on_change_robot(self, cmd: ChangeRobot) -> None:
        with self._lock:
            self._sims = []  # they belong to the old arm
            self._model = cmd.model
            self._export_model = cmd.model.copy()
        self._settings = cmd.settings
        self._pull = None
        self._pinned = self._pinned_at = None  # another arm's run compares with nothing here
        self._rebuild()

    def _on_apply(self, cmd: Apply) -> None:
        if len(cmd.settings.config.initial_offset) != self._model.n:
            log.info(
                "ignored settings sized for another arm (%d joints)",
                len(cmd.settings.config.initial_offset),
            )
            return
        old, new = self._settings, cmd.settings
        self._settings = new
        grid = (*TIME_GRID, "initial_offset")  # (a new start is a new run)
        restart = old.mode != new.mode or any(getattr(old.config, f) != getattr(new.config, f) for f in grid)
        # The real arm's first effect on (or its last off) adds (drops) the log's measured columns.
        restart = restart or old.config.arm.ideal != new.config.arm.ideal
        if restart or not self._sims:
            self._rebuild()
        else:
            for sim in self._sims:
                sim.configure(dataclasses.replace(new.config, controller=sim.config.controller))

    def _on_play(self, cmd: Play) -> None:
        self._playing = True
        self._shown = None  # on from the live end
        until = cmd.until
        ok = isinstance(until, (int, float)) and not isinstance(until, bool) and math.isfinite(until)
        self._until = float(until) if ok else None  # type: ignore[arg-type]
        if self._status in ("paused", "finished"):
            if self._status == "finished":
                self._reset()
            self._set_status("running", "")

    def _on_pause(self, cmd: Pause) -> None:
        self._playing = False
        self._until = None
        if self._status == "running":
            self._set_status("paused", "paused")

    def _on_step(self, cmd: Step) -> None:
        if self._status == "preparing" and self._building is not None:
            self._deferred.append(cmd)  # applied once the reference is there
        elif self._shown is not None and not self._running() and self._sims:
            shown = self._shown + max(1, int(cmd.count))  # replaying: forward through the log
            self._shown = shown if shown < len(self._sims[0].log) else None
        elif self._status in ("paused", "finished") and not self._playing:
            if self._status == "finished":
                self._reset()
                self._set_status("paused", "paused")
            self._step_all(min(max(1, int(cmd.count)), self._sims[0].config.steps + 1 if self._sims else 1))

    def _on_kick(self, cmd: Kick) -> None:
        try:
            for sim in self._sims:
                sim.kick(cmd.joint, float(cmd.impulse))
        except (SmcError, TypeError, ValueError) as exc:
            self._events.append(LiveEvent("info", f"kick refused: {exc}"))

    def _on_pull(self, cmd: Pull) -> None:
        try:
            self._set_pull(cmd if cmd.target is not None else None)
        except (SmcError, TypeError, ValueError) as exc:
            self._events.append(LiveEvent("info", f"push refused: {exc}"))

    def _on_seek(self, cmd: Seek) -> None:
        if self._sims and not self._running():
            count = len(self._sims[0].log)
            t = float(cmd.t)
            t = min(max(t, 0.0), count * self._dt()) if math.isfinite(t) else 0.0
            k = min(round(t / self._dt()), count)
            self._shown = k if k < count else None

    def _on_resume(self, cmd: Resume) -> None:
        if self._shown is not None and self._sims:
            for sim in self._sims:
                sim.resume_from(self._shown)  # also clears a divergence after that step
            self._shown = None
            self._clear_views()
            self._playing = True
            self._set_status("running", "")  # from there, whatever the run had come to
        else:
            self._on_play(Play())

    def _on_open(self, cmd: Open) -> None:
        if self._status == "preparing" and self._building is not None:
            self._deferred.append(cmd)  # opened once the reference is there
        else:
            self._open(cmd)

    def _on_pin(self, cmd: Pin) -> None:
        if self._sims:
            self._unpin()
            self._pinned = {sim.config.controller: sim.log.copy() for sim in self._sims}
            self._pinned_at = self._t()
            self._pinned_key = self._reference_key(self._settings.config)

    def _on_unpin(self, cmd: Unpin) -> None:
        self._unpin()

    def _on_reset(self, cmd: Reset) -> None:
        self._shown = None
        if self._status in ("diverged", "error") or not self._sims:
            self._rebuild()
        else:
            self._reset()
            self._set_status("running" if self._playing else "paused", "" if self._playing else "paused")

    _HANDLERS: ClassVar[dict[type, Callable[[LiveRun, Any], None]]] = {
        ChangeRobot: _on_change_robot,
        Apply: _on_apply,
        Play: _on_play,
        Pause: _on_pause,
        Step: _on_step,
        Kick: _on_kick,
        Pull: _on_pull,
        Seek: _on_seek,
        Resume: _on_resume,
        Open: _on_open,
        Pin: _on_pin,
        Unpin: _on_unpin,
        Reset: _on_reset,
    }
    """The handler of each command."""

    def _open(self, cmd: Open) -> None:
        """The recorded logs become the run, paused at their end (see `Open`)."""
        logs = {log.controller: log for log in cmd.logs}
        running = {sim.config.controller for sim in self._sims}
        same = dataclasses.replace(cmd.config, controller="smc") == dataclasses.replace(
            self._settings.config, controller="smc"
        )
        if not self._sims or not same or running != set(logs):
            why = "the settings changed before it loaded"
            self._events.append(LiveEvent("info", f"recording not opened: {why}"))
            return
        try:
            for sim in self._sims:
                sim.adopt(logs[sim.config.controller])
        except SmcError as exc:
            self._events.append(LiveEvent("info", f"recording not opened: {exc}"))
            self._rebuild()
            return
        self._shown = None
        self._playing = False
        self._until = None
        self._clear_views()
        self._rtf_samples.clear()
        where = f" {cmd.source}" if cmd.source else ""
        self._set_status("paused", f"recording{where}: scrub the timeline; Play goes on from its end")

    def _set_status(self, status: Status, message: str) -> None:
        self._status = status
        self._message = message

    def _reference_key(self, config: SimConfig) -> tuple:
        """What a reference depends on: the arm, the task and the time grid."""
        return (self._robot_key(), config.dt, config.duration, config.task, config.posture)

    def _collect_reference(self) -> bool:
        """Take a reference the builder thread finished; True if the run was rebuilt on it."""
        if self._building is None or not self._building[1].done():
            return False
        key, future = self._building
        self._building = None
        try:
            reference = future.result()
        except Exception as exc:  # an unreachable task, say: shown like any error, Reset retries
            if key == self._reference_key(self._settings.config):
                self._fail(exc)
            return True
        self._references[key] = reference
        while len(self._references) > REFERENCE_CACHE:
            self._references.pop(next(iter(self._references)))
        if key == self._reference_key(self._settings.config):
            self._rebuild()
            deferred, self._deferred = self._deferred, []
            for cmd in deferred:
                self._apply(cmd)
        return True

    def _rebuild(self) -> None:
        """New simulations for the current settings.

        A reference this arm, task and grid have not had yet is computed on the builder thread (at
        dt = 0.1 ms it takes seconds): meanwhile the status is "preparing" and commands still apply.
        A computed reference is kept (the last REFERENCE_CACHE of them), so that Reset, a gain or a
        controller change, or coming back to an arm or a dt, never computes it again.
        """
        cfg = self._settings.config
        key = self._reference_key(cfg)
        ref = self._references.get(key)
        if ref is None:
            self._set_status("preparing", f"computing the joint reference for dt = {cfg.dt * 1e3:g} ms")
            with self._lock:
                self._sims = []  # built for another grid or arm: nothing to show meanwhile
            if self._building is None or self._building[0] != key:
                self._building = (key, self._builder.submit(make_reference, self._model.copy(), cfg))
            self._publish()
            return
        self._references[key] = self._references.pop(key)  # the newest, for the cache's order
        sims = [
            Simulation(dataclasses.replace(cfg, controller=name), self._model, ref)
            for name in MODES[self._settings.mode]
        ]
        stride = max(1, len(ref.t) // 400)
        path = self._model.ee_positions(ref.q[::stride])
        with self._lock:
            self._sims = sims
            self._path = path
        self._shown = None
        self._set_pull(self._pull)  # a push in progress goes on on the new arms
        if self._pinned is not None and self._pinned_key != key:
            self._unpin()  # pinned on another time grid or task: nothing to compare step by step
            self._events.append(LiveEvent("info", "the pinned run was dropped: dt, duration or task changed"))
        self._clear_views()
        self._rtf_samples.clear()
        self._set_status("running" if self._playing else "paused", "" if self._playing else "paused")

    def _unpin(self) -> None:
        for name in self._pinned or {}:
            self._plot_windows.forget(f"pinned {name}")
        self._pinned = self._pinned_at = self._pinned_key = None
        self._pinned_windows, self._pinned_metrics = {}, {}

    def _clear_views(self) -> None:
        """Forget what was derived from the logs (they were replaced or cut)."""
        self._metrics, self._windows, self._phases = {}, {}, {}
        self._pinned_windows, self._pinned_metrics = {}, {}

    def _set_pull(self, pull: Pull | None) -> None:
        """Every arm's push: a spring to pull.target (the same in each arm's frame), or none."""
        push = None
        if pull is not None and pull.target is not None:
            x, y, z = (float(c) for c in pull.target)
            push = Push((x, y, z), float(pull.stiffness), self._model.ee_body_mass() or 1.0)
        self._pull = pull
        for sim in self._sims:
            sim.push = push
            if push is None:
                sim.push_force = np.zeros(3)

    def _reset(self) -> None:
        self._shown = None
        for sim in self._sims:
            sim.reset()
        self._clear_views()
        self._rtf_samples.clear()

    def _step_all(self, count: int) -> bool:
        """Step every simulation `count` times, together; False if the run ended or diverged.

        Each simulation takes the steps up to the next stop (the end, a Play(until=...)) in one
        `advance` (a call costs about as much as a step at 1x, where a wake takes a few steps). If
        one diverges meanwhile, the others are brought to the step where it stopped (back, or on),
        as if they had gone step by step beside it."""
        sims = self._sims
        done = 0
        while done < count:
            k = sims[0].k
            if self._until is not None and k >= round(self._until / sims[0].config.dt):
                self._until = None
                self._playing = False
                self._set_status("paused", f"paused at t = {sims[0].t:.3f} s, as asked")
                return False
            if sims[0].done:
                if self._settings.loop:
                    self._reset()
                    k = sims[0].k
                else:
                    self._set_status("finished", f"finished at t = {sims[0].t:.2f} s; Play starts over")
                    return False
            n = min(count - done, sims[0].config.steps - k)
            if self._until is not None:
                n = min(n, round(self._until / sims[0].config.dt) - k)
            try:
                for sim in sims:
                    sim.advance(n)
            except SimulationDiverged as exc:
                self._line_up(min(sim.k for sim in sims if sim.diverged is not None))
                self._set_status("diverged", f"{exc}. Change the settings and press Reset.")
                self._events.append(LiveEvent("diverged", str(exc)))
                log.warning("%s", exc)
                return False
            done += n
        return True

    def _line_up(self, k: int) -> None:
        """After a divergence at step k: every simulation at step k (the ones ahead go back to it,
        the ones behind go on to it, or to their own divergence)."""
        for sim in self._sims:
            if sim.diverged is not None:
                continue
            if sim.k > k:
                sim.resume_from(k)
            else:
                with contextlib.suppress(SimulationDiverged):
                    sim.advance(k - sim.k)

    def _advance(self, anchor_wall: float, anchor_sim: float) -> tuple[float, float]:
        """Step until simulated time catches up with wall time x speed (bounded work per call)."""
        speed = self._settings.speed
        dt = self._dt()
        start = time.perf_counter()
        budget = 0.02  # [s] of wall time per call, so that commands and publications stay responsive
        steps = steps_due(start - anchor_wall, self._t() - anchor_sim, dt, speed)
        if steps < 0:  # cannot keep up: re-anchor, and report the real-time factor actually reached
            anchor_wall, anchor_sim = start, self._t()
            steps = int(budget * speed / dt) + 1
        t0 = self._t()
        done = 0
        while done < steps and time.perf_counter() - start < budget:
            chunk = min(steps - done, 50)
            if not self._step_all(chunk):
                break
            done += chunk
        if self._t() < t0:  # looped back to t = 0
            anchor_wall, anchor_sim = time.perf_counter(), self._t()
        self._rtf_samples.append((time.perf_counter(), done * dt))
        return anchor_wall, anchor_sim

    def _rtf(self) -> float:
        samples = [s for s in self._rtf_samples if s[0] > time.perf_counter() - 1.0]
        if len(samples) < 2:
            return 0.0
        span = samples[-1][0] - samples[0][0]
        return sum(s[1] for s in samples[1:]) / span if span > 0 else 0.0

    def _fail(self, exc: Exception) -> None:
        self._playing = False
        if isinstance(exc, SmcError):
            message = str(exc)
            log.error("%s", message)
        else:
            message = f"internal error in the simulation thread: {type(exc).__name__}: {exc}"
            log.exception("simulation thread")
        self._set_status("error", message + " Press Reset to try again.")
        self._events.append(LiveEvent("error", message))
        try:
            self._publish()
        except Exception:  # the state may be what failed: the status still reaches the views
            log.exception("publishing after an error")
            with self._lock:
                self._sims = []
            self._publish()

    def _end(self) -> int | None:
        """Rows the views cover: up to the shown step (its row included) while scrubbing, else all."""
        return None if self._shown is None else self._shown + 1

    def _publish(self) -> None:
        now = time.perf_counter()
        end, dt = self._end(), self._dt()
        pinned = self._pinned or {}
        if now - self._last_metrics >= self._metrics_period or self._status != "running":
            self._metrics = {}
            for sim in self._sims:
                name = sim.config.controller
                m = window_metrics(sim.log, self._metrics_window, dt, end)
                m["reach_time"] = self._reach.reach_time(name, sim.log, dt, end)
                self._metrics[name] = m
                if name in pinned:
                    pin_end = min(end if end is not None else len(sim.log), len(pinned[name]))
                    self._pinned_metrics[name] = window_metrics(
                        pinned[name], self._metrics_window, dt, pin_end
                    )
            self._last_metrics = now
        if now - self._last_windows >= self._plot_period or self._status != "running":
            self._windows = {sim.config.controller: self._window(sim) for sim in self._sims}
            self._phases = {
                sim.config.controller: phase_trail(
                    sim.log, sim.reference.v, dt, self._settings.plot_window, PHASE_POINTS, end
                )
                for sim in self._sims
            }
            self._pinned_windows = {}
            for sim in self._sims:
                name = sim.config.controller
                if name in pinned:
                    pin_end = min(end if end is not None else len(sim.log), len(pinned[name]))
                    w = self._plot_windows.window(
                        f"pinned {name}", pinned[name], self._settings.plot_window, dt, pin_end
                    )
                    self._pinned_windows[name] = aligned(self._windows[name]["t"], w)
            self._last_windows = now
        runs = tuple(self._view(sim) for sim in self._sims)
        self._seq += 1
        self._published_status = self._status
        t_end = self._t()
        self._snapshot = LiveSnapshot(
            self._seq,
            self._status,
            self._message,
            self._settings,
            self._playing,
            t_end if self._shown is None else self._shown * dt,
            self._rtf() if self._running() else 0.0,
            runs,
            self._path,
            self._robot_key(),
            self._model.joint_names,
            t_end,
            self._shown is not None,
            self._pinned_at if self._pinned is not None else None,
            time.monotonic(),
        )
        self._publications.announce()

    def _robot_key(self) -> str:
        """robot_key of the arm, formatted once per arm rather than at each of 20 publications a second."""
        model, key = self._robot_key_of
        if model is not self._model:
            self._robot_key_of = (self._model, key := robot_key(self._model))
        return key

    def _window(self, sim: Simulation) -> dict[str, np.ndarray]:
        name = sim.config.controller
        return self._plot_windows.window(
            name, sim.log, self._settings.plot_window, sim.config.dt, self._end()
        )

    def _view(self, sim: Simulation) -> RunView:
        name = sim.config.controller
        window = self._windows.get(name)
        if window is None:
            window = self._windows[name] = self._window(sim)
        ee_trail = None
        if self._shown is None:
            state = sim.snapshot()
            tau_ext = tuple(sim.tau_ext.tolist())
            ref_k = min(sim.k, sim.config.steps - 1)
        else:
            k = self._shown
            seconds, points = EE_TRAIL
            first = max(0, k + 1 - round(seconds / sim.config.dt))
            rows = sim.log.rows(first, k + 1)  # the trail's rows, ending with the shown one
            row, c = rows[-1], sim.log.columns
            state = Snapshot(
                k,
                k * sim.config.dt,
                *(tuple(row[c(b)].tolist()) for b in ("q", "v", "q_des", "tau", "delta", "delta_hat", "s")),
            )
            tau_ext = tuple(row[c("tau_ext")].tolist())
            ref_k = k
            every = max(1, len(rows) // points)
            ee_trail = self._model.ee_positions(rows[(len(rows) - 1) % every :: every, c("q")])
        q = np.array(state.q)
        return RunView(
            name,
            state,
            tuple(self._model.ee_position(q).tolist()),
            tuple(self._model.ee_position(sim.reference.q[ref_k]).tolist()),
            window,
            self._metrics.get(name, {}),
            self._phases.get(name, {}),
            tau_ext,
            tuple(sim.push_force.tolist())
            if sim.push is not None and self._shown is None
            else (0.0, 0.0, 0.0),
            self._pinned_windows.get(name),
            self._pinned_metrics.get(name, {}),
            ee_trail,
        )
