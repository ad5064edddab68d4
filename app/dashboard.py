"""The dashboard: a viser server, the control panel, the scene and the plots over one LiveRun.

Threads: viser's (callbacks only enqueue commands), the LiveRun's (simulates and publishes snapshots)
and one render thread here, which reads the latest snapshot and draws it: the arms at ~20 Hz; the
plots, trails and text at ~5 Hz (each plot update resends its whole window). Nothing a control can
do stops the server: a divergence or an error in the simulation is shown on every page, and Reset
recovers.
"""

from __future__ import annotations

import collections
import contextlib
import dataclasses
import logging
import threading
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import viser

from smc_core import DEFAULT_URDF, REGISTRY, ConfigError, RobotModel, SmcError, robots
from smc_core.live import MODES, Apply, ChangeRobot, LiveRun, LiveSettings, LiveSnapshot, Open, robot_key
from smc_core.recording import Recording

from . import exports
from .classroom import Classroom
from .controls import Controls
from .guard import GuardLimits, MessageGuard
from .instruments import Instruments
from .landscape import Landscape
from .lessons import Lessons
from .panels import equations_markdown, metrics_markdown, status_markdown
from .persist import LastSettings
from .phase import PhasePlane
from .plots import CHARTS, Plots, PlotView
from .recordings import Recordings
from .sandbox import Sandbox
from .scene import Drawing, Scene, camera_pose, load_urdf
from .settings_io import SettingsFiles, live_settings
from .target import ClientTarget
from .zoom import Zooms

PRESENTER_CHARTS = ("tau", "error")
"""What presenter view shows: the torques and the tracking errors, the letter's comparison."""

log = logging.getLogger(__name__)

PLOT_PANEL_WIDTH = {False: 500, True: 660}  # [CSS px], normal and presenter view (the user can drag its edge)
SCENE_HZ = 20.0
PLOT_HZ = 5.0
PLOT_POINTS = 128
"""Points per plotted series (64 min/max buckets; a 0.1 s window at 1 ms is every sample): with four
charts at PLOT_HZ, about 130 KiB/s of plot data per browser."""
METRICS_WINDOW = 3.0  # [s]
DOWNLOAD_TIMEOUT = 30.0  # [s] a browser that has not taken a download by then is not reading
MAX_DOWNLOADS = 4  # downloads on their way at once, over all browsers
FOLLOW_GRACE = 1.0  # [s] a view's own submission is this long on its way before it follows others'
MAX_BUILDS = 2  # PNGs and recordings built at once, over all pages and views (each takes a core)
_BUILDS = threading.BoundedSemaphore(MAX_BUILDS)


class Dashboard:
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
        self._shared_robot_lock = threading.Lock()
        """Held by a view of the presenter's run while it changes the arm (one change at a time)."""
        self._owner: Dashboard | None = None
        """A page's view (--sandbox): the dashboard that serves it."""
        self.private_view = False
        """Whether this is a page's view of a private run of its own (--sandbox)."""
        base = robots.robot_config(spec, model)
        live = self._new_live(base, model, playing)
        server = viser.ViserServer(host=host, port=port, label="smc-lab", verbose=verbose)
        try:
            self.guard = MessageGuard.install(server, limits)
        except RuntimeError:
            server.stop()
            live.stop()
            raise
        self.classroom = (
            Classroom(server, self.guard, local_drives=local_drives, sandbox=bool(sandbox))
            if classroom or sandbox
            else None
        )
        """Classroom roles (a presenter drives, the other pages watch), or None: every page drives.
        With `local_drives`, a page on this machine drives without the key."""
        self.sandbox: Sandbox | None = None
        """With `sandbox`: each page's own view (the presenter's run, or a private one)."""
        self._owns_live = True
        if sandbox:
            # No shared panel: every page gets a view of its own (`Sandbox`), the presenter's of
            # this run, a student's of a private run.
            self.server, self.live = server, live
            self._stop = threading.Event()
            server.gui.configure_theme(
                control_width="medium", dark_mode=False, show_logo=False, show_share_button=False
            )
            self.live.start()
            self.sandbox = Sandbox(self, sandbox)
            return
        self._build(server, live, spec, model, presenter)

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

    def _new_live(self, base, model: RobotModel, playing: bool) -> LiveRun:
        return LiveRun(
            LiveSettings(config=base),
            model,
            metrics_window=METRICS_WINDOW,
            plot_hz=PLOT_HZ,
            plot_points=PLOT_POINTS,
            playing=playing,
        )

    def view_for(self, client: viser.ClientHandle, *, private: bool) -> Dashboard:
        """A view of its own for one page (--sandbox): the panel, scene and plots in that page's
        GUI and scene, over this run (the presenter's) or, if `private`, a new run of its own."""
        view = Dashboard.__new__(Dashboard)
        view._specs, view.guard, view.classroom, view.sandbox = self._specs, self.guard, None, None
        view._owner, view.private_view = self, private
        spec, model = (self._spec, self._start_model) if private else self._shared_arm
        model = model.copy()
        live = self._new_live(robots.robot_config(spec, model), model, True) if private else self.live
        view._owns_live = private
        view._build(ClientTarget(self.server, client), live, spec, model, self._presenter_at_start)
        if not private:  # two presenter pages changing the arm at once take turns
            view._robot_lock = self._shared_robot_lock
        snap = live.snapshot()
        if not private and snap is not None:
            view.controls.follow(snap.settings)  # the presenter's run as it is now, not its defaults
        return view

    def _build(self, server: Any, live: LiveRun, spec, model: RobotModel, presenter: bool) -> None:
        """The panel, the scene and the plots over `live`, in `server`'s GUI and scene (the server's,
        for every page; or one page's, a `ClientTarget`), and the render thread."""
        self.server, self.live = server, live
        drawing = load_urdf(model.path)
        base = robots.robot_config(spec, model)
        self.server.gui.configure_theme(
            control_width="medium", dark_mode=False, show_logo=False, show_share_button=False
        )
        gui = self.server.gui
        self.status = gui.add_markdown(status_markdown(None))
        choices = tuple(robots.ROBOTS) if spec.name != "custom" else ("custom", *robots.ROBOTS)
        self.robot = gui.add_dropdown(
            "Robot", choices, initial_value=spec.name, hint="rebuilds the scene and plots"
        )
        self.presenter = gui.add_checkbox(
            "Presenter view", presenter, hint="larger plots and type for a projector (every page)"
        )
        self._model = model
        self._robot_lock = threading.Lock()
        # The plots live in a panel of their own, docked right of the 3-D view (the controls dock
        # left): on a projector the arms and the plot under discussion are on screen together.
        gui.main_panel.dock_left()
        self.plot_panel = gui.add_panel()
        self.plots_tab = self.plot_panel.add_tab("Live plots")
        phase_tab = self.plot_panel.add_tab("Phase plane")
        landscape_tab = self.plot_panel.add_tab("Landscape")
        self.plot_panel.dock_right()
        self.plot_panel.set_width(PLOT_PANEL_WIDTH[presenter])
        with self.plots_tab:
            options = gui.add_folder("Plot options", expand_by_default=False)
        self.controls = Controls(self.server, self.live, base, plot_container=options)
        with options:
            self.joint = gui.add_dropdown(
                "Joints", ("all",), initial_value="all", hint="which joints the plots show"
            )
            self.hold = gui.add_checkbox(
                "Hold y scales", False, hint="keep the δ and τ plots' ranges (a spike does not rescale them)"
            )
            shown = PRESENTER_CHARTS if presenter else PlotView().charts
            self.chart_boxes = {
                key: gui.add_checkbox(f"Chart: {words}", key in shown, hint="show this chart in the panel")
                for key, words in CHARTS.items()
            }
        self.plots = Plots(self.server, self.plots_tab, PlotView(presenter=presenter, charts=shown))
        self.plots.width = PLOT_PANEL_WIDTH[presenter]
        self.zooms = Zooms(self.server, self.live, self.guard.open_inputs, lambda: self.plots.view)
        self._joint_options(model)
        self.joint.on_update(lambda _: self.plots.set_view(joint=self._joint_index()))
        self.hold.on_update(lambda _: self.plots.set_view(hold=bool(self.hold.value)))
        for box in self.chart_boxes.values():
            box.on_update(lambda _: self.plots.set_view(charts=self.shown_charts()))
        self.presenter.on_update(lambda _: self._set_presenter(bool(self.presenter.value)))
        self.phase = PhasePlane(self.server, phase_tab, presenter)
        self.phase.set_joints(model.n)
        with landscape_tab:
            self.landscape = Landscape(self.server, self.controls, model.copy())
        with gui.add_folder("Live metrics"):
            self.metrics = gui.add_markdown(metrics_markdown(None, METRICS_WINDOW))
        with gui.add_folder("Equations being simulated", expand_by_default=False):
            self.equations = gui.add_markdown("")
        with gui.add_folder("Export"):
            self.download = gui.add_button(
                "Download CSV", icon=viser.Icon.DOWNLOAD, hint="same columns as smc-sim run"
            )
            self.png = gui.add_button(
                "Export PNG", icon=viser.Icon.PHOTO, hint="the plot window at every step, for a slide"
            )
            self.record = gui.add_button(
                "Record",
                icon=viser.Icon.PACKAGE,
                hint="a zip: settings, CSVs, metrics and the arms' recording",
            )
            self.settings_files = SettingsFiles(self)
            self.recordings = Recordings(self)
        self.download.on_click(self._download)
        self.png.on_click(lambda event: self._send_built(event, "smc-lab-plots.png", self.plot_png))
        self.record.on_click(lambda event: self._send_built(event, "smc-lab-session.zip", self._bundle))
        # A watching page may still take the run home: the downloads change nothing on the server.
        self._open_inputs = [
            b._impl.uuid for b in (self.download, self.png, self.record, self.settings_files.save)
        ]
        self.guard.open_inputs.update(self._open_inputs)
        self.scene = Scene(self.server)
        self.scene.drawings[robot_key(model)] = Drawing(drawing, model.joint_names, model.lock)
        self.instruments = Instruments(self.server, self.live, self.controls, self.scene)
        self.instruments.set_joints(model.n)
        self.lessons = Lessons(self)
        self.last_settings = LastSettings(self)
        self.robot.on_update(self._robot_changed)
        self._framed_aspect: dict[int, float] = {}  # per client: the canvas aspect its camera was framed for
        self._frame_camera(base)
        self.server.on_client_connect(self._client_connected)
        self.server.on_client_disconnect(self._client_left)
        self._sending: set[int] = set()  # clients whose download is on its way
        self.downloads: collections.Counter[str] = collections.Counter()
        """Downloads "sent" and "refused" (a click while that browser's previous one was on its way)."""
        self._download_lock = threading.Lock()
        self._export_lock = threading.Lock()
        self._export_cache: tuple[int, dict[str, bytes]] | None = None
        self._stalled: set[int] = set()  # clients that did not take a download in time
        self._alerts: list = []  # divergence notices on screen, taken down once the run recovers
        self._alerts_shown = False
        self._stop = threading.Event()
        self._render_thread = threading.Thread(target=self._render, name="smc-render", daemon=True)
        if not self.live.alive:  # (a second view of the presenter's run finds it started)
            self.live.start()
        self._render_thread.start()

    @property
    def current_model(self) -> RobotModel:
        """The arm the run simulates now (a copy for this thread's use)."""
        return self._model

    @property
    def url(self) -> str:
        """Where the page is served."""
        host = self.server.get_host()
        shown = "localhost" if host in ("127.0.0.1", "localhost") else host
        return f"http://{shown}:{self.server.get_port()}"

    def close(self) -> None:
        """Stop the render thread, the simulation thread and the server (a page's view: its own
        threads, and its run if it is private)."""
        if self.sandbox is not None:
            self.sandbox.close()
        self._stop.set()
        if hasattr(self, "_render_thread"):
            self._render_thread.join(5.0)
            self.landscape.close()
            self.guard.open_inputs.difference_update(self._open_inputs)
            self.guard.upload_caps.pop(self.recordings.button._impl.uuid, None)
        if self._owns_live:
            self.live.stop()
        if self._owner is None:  # the server's own dashboard: its export worker goes with it
            exports.shutdown()
        self.server.stop()

    def _joint_options(self, model: RobotModel) -> None:
        """The joint choices of this arm ("all", then "1 shoulder", ...)."""
        options = ("all", *(f"{j + 1} {name}" for j, name in enumerate(model.joint_names)))
        self.joint.options = options
        self.joint.value = "all"

    def shown_charts(self) -> tuple[str, ...]:
        """The charts ticked in Plot options, in the panel's order."""
        return tuple(key for key, box in self.chart_boxes.items() if box.value)

    def show_charts(self, keys) -> None:
        """Tick exactly these charts (a lesson step's view)."""
        for key, box in self.chart_boxes.items():
            box.value = key in keys

    def _joint_index(self) -> int | None:
        value = self.joint.value
        return None if value == "all" else int(value.split()[0]) - 1

    def _set_presenter(self, on: bool) -> None:
        """Presenter view on every page: a wider plot panel, larger type, taller charts."""
        self.plot_panel.set_width(PLOT_PANEL_WIDTH[on])
        self.plots.width = PLOT_PANEL_WIDTH[on]
        self.plots.set_view(presenter=on)
        # The two charts that carry the comparison, large; Plot options give back the others.
        self.show_charts(PRESENTER_CHARTS if on else PlotView().charts)
        self.phase.presenter = on
        self.phase.stale = True
        self._frame_camera(self.controls.applied.config)

    def _robot_changed(self, event: viser.GuiEvent) -> None:
        """Load the chosen arm here (a pool thread), then hand it to the simulation thread."""
        with self._robot_lock:
            name = self.robot.value  # read under the lock: another change may be on its way
            try:
                spec = self._specs.get(name)
                if spec is None:  # the guard lets only the dropdown's options through
                    raise SmcError(f"unknown robot {name!r}")
                spec, model = robots.resolve(name) if name != "custom" else (spec, robots.load_model(spec))
                base = dataclasses.replace(
                    robots.robot_config(spec, model), dt=self.controls.settings().config.dt
                )
                self.scene.drawings[robot_key(model)] = Drawing(
                    load_urdf(model.path), model.joint_names, model.lock
                )
            except SmcError as exc:
                log.error("%s", exc)
                if event.client is not None:
                    event.client.add_notification("Cannot load that robot", str(exc), color="red")
                return
            self._model = model.copy()
            self.landscape.model = self._model
            self.live.submit(ChangeRobot(model, self.controls.use_robot(base)))
            self._joint_options(model)
            self.instruments.set_joints(model.n)
            self.phase.set_joints(model.n)
            self.hold.value = False  # a range held for the old arm means nothing for this one
            self._frame_camera(base)
            owner = self._owner
            if owner is not None and not self.private_view and owner.sandbox is not None:
                owner._shared_arm = (spec, model.copy())
                owner.sandbox.rebuild_shared(but=self)  # the other presenter pages: this arm too
        # The gains, plant sizing and task are the new arm's: say so, since the sliders just moved.
        for client in self.server.get_clients().values():
            with contextlib.suppress(Exception):  # a browser that just left
                client.add_notification(
                    f"Robot: {spec.title}",
                    "Gains, disturbance sizing and task are now this arm's defaults.",
                    auto_close_seconds=6,
                )

    def _client_connected(self, client: viser.ClientHandle) -> None:
        """Frame a new page's camera for its canvas, and again whenever the canvas changes shape (the
        page is resized, a panel is docked or dragged): the camera messages tell its size."""

        def reframe(camera: viser.CameraHandle) -> None:
            framed = self._framed_aspect.get(client.client_id)
            if camera.image_width > 0 and (framed is None or abs(camera.aspect / framed - 1.0) > 0.05):
                self._frame_camera(self.controls.applied.config, {client.client_id: client})

        client.camera.on_update(reframe)
        reframe(client.camera)
        self.last_settings.connected(client)
        self.zooms.connected(client)

    def _client_left(self, client: viser.ClientHandle) -> None:
        self._framed_aspect.pop(client.client_id, None)
        self.instruments.client_left(client.client_id)
        self.last_settings.left(client.client_id)
        self.zooms.left(client.client_id)

    def _frame_camera(self, config, clients=None) -> None:
        """Point the cameras at both arms, framed for each browser's 3-D canvas (the space the docked
        panels leave: a narrow one gets a camera further back)."""
        path = config.task.position(config.times()[::50]) if hasattr(config.task, "position") else None
        if path is None:  # a joint-space task: frame the arm's reach
            path = np.array([[0.9, 0.0, 0.7]])
        self._framed_path = path
        names = MODES[self.controls.applied.mode]
        position, look_at = camera_pose(path, 1.4, np.radians(50.0), names)
        self.server.initial_camera.position = position
        self.server.initial_camera.look_at = look_at
        for client in (self.server.get_clients() if clients is None else clients).values():
            if client.client_id not in self.server.get_clients():
                continue  # it left (or the guard closed it) before its camera could be framed
            try:
                camera = client.camera
                aspect = camera.aspect if camera.image_width > 0 else 1.4
                position, look_at = camera_pose(path, aspect, camera.fov, names)
                self._framed_aspect[client.client_id] = aspect
                with self.server.atomic():
                    camera.position = position
                    camera.look_at = look_at
            except Exception:  # one browser's odd camera (or one that just left) must not stop the rest
                log.warning("could not frame the camera of client %d", client.client_id)

    def _download(self, event: viser.GuiEvent) -> None:
        """Send the CSVs to the browser that clicked: one download at a time per browser, at most
        MAX_DOWNLOADS on their way in all, each on a thread of its own (not viser's callback pool).

        A click while that browser's previous download is on its way, or while MAX_DOWNLOADS are,
        is refused; a browser that has not taken a download within DOWNLOAD_TIMEOUT gets no more
        (it is not reading). So the server holds at most MAX_DOWNLOADS sets of CSVs for downloads.
        """
        client = event.client
        if client is None:
            return
        with self._download_lock:
            if client.client_id in self._stalled:
                busy = "Your browser has not taken the last download; reload the page."
            elif client.client_id in self._sending:
                busy = "The previous download has not arrived yet."
            elif len(self._sending) >= MAX_DOWNLOADS:
                busy = f"{MAX_DOWNLOADS} downloads are on their way to other browsers; try again shortly."
            else:
                busy = None
                self._sending.add(client.client_id)
            self.downloads["refused" if busy else "sent"] += 1
        if busy:
            client.add_notification("Download in progress", busy, auto_close_seconds=5)
            return
        threading.Thread(target=self._send_download, args=(client,), name="smc-download", daemon=True).start()

    def plot_png(self) -> bytes:
        """The plot window the pages show (ending at the shown instant), drawn with matplotlib
        from the logs at every step, as PNG bytes."""
        snap = self.live.snapshot()
        if snap is None or not snap.runs:
            raise SmcError("no run to draw yet")
        logs = self.live.export_logs()
        t1 = snap.t
        t0 = max(0.0, t1 - snap.settings.plot_window)
        names = " and ".join(REGISTRY[r.name].label for r in snap.runs)
        title = f"{names}, t = {t0:.2f} to {t1:.2f} s, dt = {snap.settings.config.dt * 1e3:g} ms"
        return exports.window_png(logs, t0, t1, snap.settings.config.dt, title)  # (in a worker process)

    def _bundle(self) -> bytes:
        from .bundle import bundle

        return bundle(self)

    def _send_built(self, event: viser.GuiEvent, name: str, build) -> None:
        """Build a file on a thread of its own (matplotlib or the recording take a second or two),
        then send it to the page that asked; one at a time per page."""
        client = event.client
        if client is None:
            return
        with self._download_lock:
            if client.client_id in self._sending:
                client.add_notification(
                    "Export in progress", "the last file is on its way", auto_close_seconds=4
                )
                return
            if not _BUILDS.acquire(blocking=False):
                client.add_notification(
                    "Exports busy",
                    f"{MAX_BUILDS} files are being built for other pages; try again in a moment",
                    auto_close_seconds=5,
                )
                return
            self._sending.add(client.client_id)

        def send() -> None:
            try:
                data = build()
                if client.client_id in self.server.get_clients():
                    client.send_file_download(name, data, save_immediately=True)
            except Exception as exc:  # a page that left, or nothing to draw yet
                log.warning("%s: %s", name, exc)
            finally:
                _BUILDS.release()
                with self._download_lock:
                    self._sending.discard(client.client_id)

        threading.Thread(target=send, name="smc-export", daemon=True).start()

    def _csv_files(self) -> dict[str, bytes]:
        """The current run's CSVs, built once per published snapshot (paused clicks share them)."""
        with self._export_lock:
            snap = self.live.snapshot()
            seq = snap.seq if snap is not None else -1
            if self._export_cache is None or self._export_cache[0] != seq:
                self._export_cache = None  # let the old copy go before the new one is built
                files = {f"{name}.csv": text.encode() for name, text in self.live.export_csv().items()}
                self._export_cache = (seq, files)
            return self._export_cache[1]

    def _send_download(self, client: viser.ClientHandle) -> None:
        try:
            files = self._csv_files()
            for name, data in files.items():
                if client.client_id not in self.server.get_clients():
                    return  # it left while the files were built
                client.send_file_download(name, data, save_immediately=True)
            names = " and ".join(files)
            del files
            if not self._wait_sent(client, lambda m: isinstance(m, viser._messages.FileTransferPart)):
                return
            # Queued after the parts left the buffer, this leaves it only once they have been sent.
            done = client.add_notification("Download sent", names, auto_close_seconds=4)
            uuid = done._impl.uuid
            self._wait_sent(client, lambda m: getattr(m, "uuid", None) == uuid)
        except Exception:  # a client that left mid-way, say: the dashboard goes on
            log.warning("download to client %d failed", client.client_id, exc_info=False)
        finally:
            with self._download_lock:
                self._sending.discard(client.client_id)

    def _wait_sent(self, client: viser.ClientHandle, pending) -> bool:
        """Wait until no message matching `pending` is left in the client's outgoing buffer.

        False if the client left, the server is closing or DOWNLOAD_TIMEOUT passed first.
        """
        deadline = time.monotonic() + DOWNLOAD_TIMEOUT
        while _queued(client, pending):
            if client.client_id not in self.server.get_clients() or self._stop.is_set():
                return False
            if time.monotonic() > deadline:
                with self._download_lock:
                    self._stalled.add(client.client_id)
                return False
            time.sleep(0.1)
        return True

    def _notify(self, snap: LiveSnapshot | None) -> None:
        """Tell every browser about a divergence or an error; take the notice down once recovered."""
        for ev in self.live.events():
            text = ev.message.rstrip(".")  # (the core names each controller by its label)
            stopped = ev.kind in ("diverged", "error")
            if stopped:
                both = snap is not None and len(snap.runs) > 1
                paused = "Both controllers are paused" if both else "The run is paused"
                text += f". {paused}: press Reset."
            for client in self.server.get_clients().values():
                try:
                    if stopped:
                        title = "Simulation diverged" if ev.kind == "diverged" else "Simulation error"
                        self._alerts.append(
                            client.add_notification(title, text, color="red", with_close_button=True)
                        )
                    else:  # a command the run could not take (a kick, a push, a recording)
                        client.add_notification("smc-lab", text + ".", auto_close_seconds=8)
                except Exception:  # a browser that just left
                    log.debug("notification to a closed client")
        if not self._alerts or snap is None:
            return
        if snap.status in ("diverged", "error"):
            self._alerts_shown = True  # the views now show the stop the notices are about
        elif self._alerts_shown and snap.status in ("running", "paused"):
            for alert in self._alerts:
                with contextlib.suppress(Exception):
                    alert.remove()
            self._alerts, self._alerts_shown = [], False

    def _render(self) -> None:
        last_seq = -1  # newest snapshot drawn in the scene
        drawn_seq = -1  # newest snapshot drawn in the plots and text
        last_plot = 0.0
        last_equations = None
        framed_mode = None
        last_grey = 0.0
        follows = self._owner is not None and not self.private_view  # (a view of the presenter's run)
        while not self._stop.is_set():
            start = time.perf_counter()
            if isinstance(self.server, ClientTarget) and not self.server.get_clients():
                break  # its page left (the sandbox closes the view too)
            try:
                if self.classroom is not None and start - last_grey >= 1.0:
                    last_grey = start
                    self.classroom.refresh()  # grey out, on watching pages, controls made since
                self.last_settings.tick(start)
                snap = self.live.snapshot()
                if (
                    follows
                    and snap is not None
                    and snap.settings != self.controls.applied
                    and not self.controls.submitted_within(FOLLOW_GRACE)
                    and len(snap.settings.config.initial_offset) == self._model.n
                ):
                    # Another presenter page applied settings (not this page's own, still on its
                    # way): show them here, else a change made here would send stale ones back.
                    self.controls.follow(snap.settings)
                self._notify(snap)
                self.lessons.update(snap)
                if snap is not None and snap.settings.mode != framed_mode:
                    framed_mode = snap.settings.mode
                    self._frame_camera(snap.settings.config)  # the arms of these controllers
                if snap is not None:
                    # A snapshot that arrives between two plot slots is drawn at the next slot: the
                    # last one before a pause or a divergence must not be skipped.
                    # A new setting is drawn at once, so that a slider answers without waiting a slot.
                    plot_now = (
                        self.plots.stale
                        or self.phase.stale
                        or (
                            snap.seq != drawn_seq
                            and (start - last_plot >= 1.0 / PLOT_HZ or snap.settings.config != last_equations)
                        )
                    )
                    if snap.seq != last_seq:
                        last_seq = snap.seq
                        self.scene.update(snap, send_trails=plot_now)
                    if plot_now or snap.status != "running":  # (paused: a typed instant is re-sent)
                        self.instruments.update(snap)
                    if plot_now:
                        last_plot = start
                        drawn_seq = snap.seq
                        self.plots.update(snap)
                        self.zooms.update(snap)
                        self.phase.update(snap)
                        self.status.content = status_markdown(snap)
                        self.metrics.content = metrics_markdown(snap, METRICS_WINDOW)
                        if snap.settings.config != last_equations:
                            self.equations.content = equations_markdown(snap)
                            last_equations = snap.settings.config
            except Exception:  # keep drawing: one bad frame must not end the dashboard
                log.exception("render loop")
            self._stop.wait(max(0.0, 1.0 / SCENE_HZ - (time.perf_counter() - start)))


def _queued(client: viser.ClientHandle, pending) -> list:
    """Messages matching `pending` still waiting in this client's outgoing buffer (viser 1.1)."""
    buffer = client._websock_connection._state.message_buffer
    with buffer.buffer_lock:
        return [m for m in buffer.message_from_id.values() if pending(m)]


def queued_download_bytes(client: viser.ClientHandle) -> int:
    """Bytes of file downloads still waiting in this client's outgoing buffer."""
    parts = _queued(client, lambda m: isinstance(m, viser._messages.FileTransferPart))
    return sum(len(m.content) for m in parts)
