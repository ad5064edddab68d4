"""The host: what exists once per server, and the views it serves.

It owns the viser server, the message guard, the classroom roles, the presenter's run and (with
--sandbox) each page's view. Without --sandbox it builds one shared view, drawn for every page
(`Host.view`); with it, each page gets a view of its own when it connects (`Sandbox`), of the
presenter's run or of a private run.
"""

from __future__ import annotations

import threading
import warnings
from pathlib import Path
from typing import Any

import viser

from smc_core import DEFAULT_URDF, ConfigError, RobotModel, robots
from smc_core.live import Apply, ChangeRobot, LiveRun, LiveSettings, Open, Run, RunWorkers
from smc_core.recording import Recording
from smc_core.robots import RobotSpec

from .access.classroom import Classroom
from .access.guard import GuardLimits, MessageGuard
from .files import worker as exports
from .files.settings import live_settings
from .sandbox import Sandbox
from .server.sending import send_at_once
from .server.target import ClientTarget
from .view import METRICS_WINDOW, PLOT_HZ, SCENE_HZ, Surroundings, View

PLOT_POINTS = 128
"""Buckets per plot window, each drawn as its band's two edges and its mean (a 0.1 s window at 1 ms
is every sample): the four charts at PLOT_HZ send a page that shows them about 110 KiB/s of plot
data (float32 values, before viser's compression)."""


class Host:
    """Serve the lab on host:port until `close()`."""

    def __init__(
        self,
        *,
        host: str = "127.0.0.1",
        port: int = 8080,
        urdf: Path = DEFAULT_URDF,
        ee_frame: str = "ee",
        playing: bool = True,
        verbose: bool = True,
        limits: GuardLimits | None = None,
        presenter: bool = False,
        classroom: bool = False,
        local_drives: bool = True,
        sandbox: int = 0,
        sandbox_workers: int | None = None,
    ) -> None:
        # A page that leaves may still be drawn once (its camera framed, its view's last frame) before
        # the server hears it left: viser warns of each message so queued, which is harmless here.
        warnings.filterwarnings("ignore", r"Queued a \w+ on a closed connection", UserWarning)
        default = Path(urdf) == DEFAULT_URDF and ee_frame == "ee"
        spec, model = (
            robots.resolve("arm3") if default else robots.resolve(urdf=Path(urdf), ee_frame=ee_frame)
        )
        self._specs = {**robots.ROBOTS, spec.name: spec}
        self._spec, self._start_model, self._presenter_at_start = spec, model, presenter
        self._shared_arm = (spec, model)
        """The arm the presenter's run simulates now (--sandbox: for the views built on it)."""
        self._shared_robot_lock = threading.RLock()
        """Held by a view of the presenter's run while it changes the arm (one change at a time)."""
        self.workers: RunWorkers | None = None
        """With `sandbox`: the worker processes every run simulates in (None: in this one)."""
        if sandbox and sandbox_workers != 0:
            self.workers = RunWorkers(sandbox_workers)  # started now: ready for the first student
        live = self._new_live(robots.robot_config(spec, model), model, playing)
        server = viser.ViserServer(host=host, port=port, label="smc-lab", verbose=verbose)
        try:
            self.guard = MessageGuard.install(server, limits)
        except RuntimeError:
            server.stop()
            live.stop()
            if self.workers is not None:
                self.workers.close()
            raise
        send_at_once(server)
        self.server, self.live = server, live
        self.classroom = (
            Classroom(server, self.guard, local_drives=local_drives, sandbox=bool(sandbox))
            if classroom or sandbox
            else None
        )
        """Classroom roles (a presenter drives, the other pages watch), or None: every page drives.
        With `local_drives`, a page on this machine drives without the key."""
        self.sandbox: Sandbox | None = None
        """With `sandbox`: each page's own view (the presenter's run, or a private one)."""
        self.view: View | None = None
        """Without `sandbox`: the view every page shares."""
        if sandbox:
            # No shared panel: every page gets a view of its own, the presenter's of this run, a
            # student's of a private run.
            server.gui.configure_theme(
                control_width="medium", dark_mode=False, show_logo=False, show_share_button=False
            )
            live.start()
            self.sandbox = Sandbox(self, sandbox)
        else:
            around = Surroundings(self.guard, self._specs, classroom=self.classroom)
            self.view = View(
                server, live, spec, model, around, presenter=presenter, owns_live=False
            )  # (the run is the host's)

    @property
    def url(self) -> str:
        """Where the page is served."""
        host = self.server.get_host()
        shown = "localhost" if host in ("127.0.0.1", "localhost") else host
        return f"http://{shown}:{self.server.get_port()}"

    def open(self, recording: Recording) -> None:
        """--open: the recording becomes the presenter's run, paused at its end (through the shared
        view, as Open recording does; with --sandbox, `open_shared`). ConfigError, nothing
        changed, for a recording this dashboard cannot show."""
        if self.view is not None:
            self.view.recordings.open(recording)
        else:
            self.open_shared(recording)

    def open_shared(self, recording: Recording) -> None:
        """--sandbox --open: the recording becomes the presenter's run (there is no shared panel
        to load it through); the presenter pages' views follow its settings and arm. ConfigError,
        nothing changed, for a recording this dashboard cannot show."""
        settings = recording.settings
        live = live_settings(settings)
        robot = settings.robot
        if robot.urdf is not None or robot.lock or robot.name not in robots.ROBOTS:
            raise ConfigError("with --sandbox, --open takes a recording of one of the named arms")
        if robot.name != self._shared_arm[0].name:
            spec, model = robots.resolve(robot.name)
            with self._shared_robot_lock:
                self._shared_arm = (spec, model.copy())
                self.live.submit(ChangeRobot(model, live))
        else:
            self.live.submit(Apply(live))
        self.live.submit(Open(settings.config, tuple(recording.logs.values()), recording.source))

    def view_for(self, client: viser.ClientHandle, *, private: bool) -> View:
        """A view of its own for one page (--sandbox): the panel, scene and plots in that page's
        GUI and scene, over the presenter's run or, if `private`, a new run of its own."""
        spec, model = (self._spec, self._start_model) if private else self._shared_arm
        model = model.copy()
        if private:
            live = self._new_live(robots.robot_config(spec, model), model, True)
            around = Surroundings(self.guard, self._specs)
        else:  # two presenter pages changing the arm at once take turns
            live = self.live
            around = Surroundings(
                self.guard, self._specs, robot_lock=self._shared_robot_lock, arm_changed=self._arm_changed
            )
        view = View(
            ClientTarget(self.server, client),
            live,
            spec,
            model,
            around,
            presenter=self._presenter_at_start,
            owns_live=private,
            private=private,
            follows=not private,
        )
        snap = live.snapshot()
        if not private and snap is not None:
            view.controls.follow(snap.settings)  # the presenter's run as it is now, not its defaults
        return view

    def close(self) -> None:
        """Stop every view, the presenter's run, the export worker and the server."""
        if self.sandbox is not None:
            self.sandbox.close()
        if self.view is not None:
            self.view.close()
        self.live.stop()
        if self.workers is not None:
            self.workers.close()
        exports.shutdown()
        self.server.stop()

    def _arm_changed(self, view: View, spec: RobotSpec, model: RobotModel) -> None:
        """A page's view changed the arm of the presenter's run: the others get a view of it."""
        self._shared_arm = (spec, model.copy())
        if self.sandbox is not None:
            self.sandbox.rebuild_shared(but=view)

    def _new_live(self, base, model: RobotModel, playing: bool) -> Run:
        """A run (not started): in a worker process when there are workers (--sandbox)."""
        options: dict[str, Any] = {
            "publish_hz": SCENE_HZ,  # (the views draw the arms at SCENE_HZ: a snapshot more is never seen)
            "metrics_window": METRICS_WINDOW,
            "plot_hz": PLOT_HZ,
            "plot_points": PLOT_POINTS,
            "playing": playing,
        }
        if self.workers is not None:
            return self.workers.run(LiveSettings(config=base), model, **options)
        return LiveRun(LiveSettings(config=base), model, **options)
