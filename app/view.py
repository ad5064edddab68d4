"""A view: what one audience sees, the control panel, the scene and the plots over one run.

The shared view draws into the viser server (every page sees it); with --sandbox each page gets a
view of its own, drawn into that page's GUI and scene (`ClientTarget`), over the presenter's run or
a private one. The host (`app.host`) makes the views; a view knows nothing of the host but what it
is given: the guard, the classroom roles, the arms it may switch to, and whom to tell when it
changes the arm of the presenter's run.

Threads: viser's (callbacks only enqueue commands), the run's (a LiveRun's thread, or the reader of
a RemoteRun's worker process: it simulates and publishes snapshots) and one render thread per view,
which reads the latest snapshot and draws it: the arms at ~20 Hz; the plots, trails and text at
~5 Hz (the charts of a tab of the plot panel only while a page shows that tab: app/charts/shown_tabs.py).
Nothing a control can do stops the server: a divergence or an error in the simulation is shown on
every page, and Reset recovers.
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

import viser

from smc_core import RobotModel, SmcError, robots
from smc_core.live import ChangeRobot, Run, robot_key
from smc_core.robots import RobotSpec

from .access.classroom import Classroom
from .access.guard import MessageGuard
from .charts.options import PRESENTER_CHARTS, PlotOptions
from .charts.phase import PhasePlane
from .charts.plots import PANEL_WIDTH, Plots, PlotView
from .charts.shown_tabs import ShownTabs
from .charts.zoom import Zooms
from .controls.panel import Controls
from .files.downloads import Downloads
from .files.last_settings import LastSettings
from .files.recordings import Recordings
from .files.settings import SettingsFiles
from .lessons.tab import Lessons
from .part import Frame, Part
from .scene.arms import Drawing, Scene, load_urdf
from .scene.framing import CameraFraming
from .scene.instruments import Instruments
from .search.landscape import Landscape
from .search.tune import TuneTab
from .server.target import ClientTarget
from .text.markdown import metrics_markdown, status_markdown
from .text.notices import Notices
from .text.panels import METRICS_WINDOW, TextPanels

log = logging.getLogger(__name__)

OPTIONS_TITLE = "Plot options · drag across a chart to zoom"
"""The plot options' folder, above the charts."""
SCOPE_KEY = (
    "_Shaded: each bucket's lowest to highest value over its control steps; the line: their mean. "
    "A drag across a chart opens the Zoom panel beside the plots with every control step of that "
    "range (a double-click closes it)._"
)
"""The key to the charts, at the top of the plot options."""

SCENE_HZ = 20.0
"""Passes of the render loop per second while a run plays: it draws each snapshot the run publishes,
SCENE_HZ a second (the arms move at each)."""
MIN_GAP = 0.75 / SCENE_HZ
"""The shortest time from one render pass to the next [s]: a run that publishes more often (at each
command of a dragged slider) is drawn at most 1 / MIN_GAP times a second."""
IDLE_GAP = 2.0 / SCENE_HZ
"""The longest [s]: a run that publishes nothing (paused) is still drawn this often, for a part that
is stale or a tab a page has just opened (a playing run's next snapshot comes well before: its
publications are 1 / SCENE_HZ apart, a few ms late at times)."""
PLOT_HZ = 5.0
"""Plot passes per second (charts, trails, text), and at once after a change of settings."""
PLOT_TABS = ("Live plots", "Phase plane", "Landscape", "Tune")
"""The plot panel's tabs, in order."""


@dataclasses.dataclass(frozen=True)
class Surroundings:
    """What a view is given by its host."""

    guard: MessageGuard
    """The server's message guard."""
    specs: dict[str, RobotSpec]
    """The arms the view may switch to, by name."""
    classroom: Classroom | None = None
    """The classroom roles whose greying this view refreshes (the shared view's), or None."""
    robot_lock: Any = None
    """Held while the view changes the arm (an RLock; the views of the presenter's run share one)."""
    arm_changed: Callable[[View, RobotSpec, RobotModel], None] | None = None
    """Told after this view changed the arm of the presenter's run (the other views follow)."""


class View:
    """One audience's panel, scene and plots over `live`, drawn into `server` (the viser server, or
    one page's `ClientTarget`), until `close()`."""

    def __init__(
        self,
        server: Any,
        live: Run,
        spec: RobotSpec,
        model: RobotModel,
        around: Surroundings,
        *,
        presenter: bool = False,
        owns_live: bool = False,
        private: bool = False,
        follows: bool = False,
    ) -> None:
        """`owns_live`: the view stops the run when it closes; `private`: the run is one page's own
        (--sandbox); `follows`: one page's view of the presenter's run, which shows the settings
        another presenter page applies."""
        self.server, self.live, self.guard = server, live, around.guard
        self.private_view = private
        self._around, self._owns_live, self._follows = around, owns_live, follows
        self._spec, self._model = spec, model
        self._robot_lock = around.robot_lock if around.robot_lock is not None else threading.RLock()
        drawing = load_urdf(model.path)
        base = robots.robot_config(spec, model)
        server.gui.configure_theme(
            control_width="medium", dark_mode=False, show_logo=False, show_share_button=False
        )
        gui = server.gui
        self.status = gui.add_markdown(status_markdown(None))
        choices = tuple(robots.ROBOTS) if spec.name != "custom" else ("custom", *robots.ROBOTS)
        self.robot = gui.add_dropdown(
            "Robot", choices, initial_value=spec.name, hint="rebuilds the scene and plots"
        )
        self.presenter = gui.add_checkbox(
            "Presenter view", presenter, hint="larger plots and type for a projector (every page)"
        )
        # The plots live in a panel of their own, docked right of the 3-D view (the controls dock
        # left): on a projector the arms and the plot under discussion are on screen together.
        gui.main_panel.dock_left()
        self.plot_panel = gui.add_panel()
        self.plot_tabs = {name: self.plot_panel.add_tab(name) for name in PLOT_TABS}
        plots_tab, phase_tab, landscape_tab, tune_tab = self.plot_tabs.values()
        self.plot_panel.dock_right()
        self.plot_panel.set_width(PANEL_WIDTH[presenter])
        with plots_tab:
            # The folder's title says that a drag zooms, and its first line what the band is (the
            # page said neither); a line of its own above the charts pushed the third below the fold.
            options = gui.add_folder(OPTIONS_TITLE, expand_by_default=False)
            with options:
                gui.add_markdown(SCOPE_KEY)
        self.controls = Controls(server, live, base, plot_container=options, follows=follows)
        shown = PRESENTER_CHARTS if presenter else PlotView().charts
        self.plots = Plots(server, plots_tab, PlotView(presenter=presenter, charts=shown))
        self.plots.width = PANEL_WIDTH[presenter]
        self.options = PlotOptions(server, options, self.plots, shown)
        self.zooms = Zooms(server, live, self.guard.open_inputs, lambda: self.plots.view)
        self.presenter.on_update(lambda _: self._set_presenter(bool(self.presenter.value)))
        self.phase = PhasePlane(server, phase_tab, presenter)
        with landscape_tab:
            self.landscape = Landscape(server, self.controls, model.copy())
        with tune_tab:
            self.tune = TuneTab(server, self.controls, model.copy())
        with gui.add_folder("Live metrics"):
            metrics = gui.add_markdown(metrics_markdown(None, METRICS_WINDOW))
        with gui.add_folder("Equations being simulated", expand_by_default=False):
            self.text = TextPanels(self.status, metrics, gui.add_markdown(""))
        self._stop = threading.Event()
        with gui.add_folder("Export"):
            self.downloads = Downloads(self, self._stop)
            self.settings_files = SettingsFiles(self)
            self.recordings = Recordings(self)
        # A watching page may still take the run home: the downloads change nothing on the server.
        self._open_inputs = [b._impl.uuid for b in (*self.downloads.buttons, self.settings_files.save)]
        self.guard.open_inputs.update(self._open_inputs)
        self.scene = Scene(server)
        self.scene.drawings[robot_key(model)] = Drawing.of(model, drawing)
        self.instruments = Instruments(server, live, self.controls, self.scene)
        self.lessons = Lessons(self)
        self.last_settings = LastSettings(self)
        self.robot.on_update(self._robot_picked)
        self.framing = CameraFraming(server, lambda: self.controls.applied)
        self.notices = Notices(server, live)
        self.shown_tabs = ShownTabs(PLOT_TABS, self.guard.open_inputs)
        self.parts: list[Part] = [
            *([around.classroom] if around.classroom is not None else []),
            self.last_settings, self.controls, self.notices, self.lessons, self.framing, self.scene,
            self.instruments, self.plots, self.zooms, self.phase, self.text, self.options,
            self.landscape, self.tune, self.downloads, self.settings_files, self.recordings,
            self.shown_tabs,
        ]  # fmt: skip
        """Every part of the view, in the order each pass of the render loop draws them."""
        self._in_tabs: list[tuple[Part, str]] = [(self.plots, PLOT_TABS[0]), (self.phase, PLOT_TABS[1])]
        """The parts that a tab of the plot panel holds: drawn only while a page shows it."""
        self._each("robot_changed", model)  # (its joints in the menus, its cameras)
        server.on_client_connect(lambda client: self._each("client_connected", client))
        server.on_client_disconnect(lambda client: self._each("client_left", client.client_id))
        self._render_thread = threading.Thread(target=self._render, name="smc-render", daemon=True)
        if not live.alive:  # (a second view of the presenter's run finds it started)
            live.start()
        self._render_thread.start()

    @property
    def current_model(self) -> RobotModel:
        """The arm the run simulates now (a copy for this thread's use)."""
        return self._model

    @property
    def robot_name(self) -> str:
        """The name of the arm the run simulates now ("custom" for the URDF it was started on)."""
        return self._spec.name

    @property
    def robot_names(self) -> tuple[str, ...]:
        """The arms the Robot menu offers."""
        return tuple(self.robot.options)

    def close(self) -> None:
        """Stop the render thread, the landscape, the run if the view owns it, and take the view off
        its target (one page's view: that page; the shared view: the server is the host's to stop)."""
        self._stop.set()
        self._render_thread.join(5.0)
        self._each("close")
        self.guard.open_inputs.difference_update(self._open_inputs)
        if self._owns_live:
            self.live.stop()
        if isinstance(self.server, ClientTarget):
            self.server.stop()

    def change_robot(self, name: str) -> None:
        """Load that arm here (the caller's thread), hand it to the simulation thread with its
        defaults (gains, plant sizing, task), and show it in the Robot menu; SmcError, nothing
        changed, if it cannot be loaded. The one way the arm changes (the menu calls it too)."""
        with self._robot_lock:
            if name == self._spec.name:
                return
            spec = self._around.specs.get(name)
            if spec is None:  # the guard lets only the menu's options through
                raise SmcError(f"unknown robot {name!r}")
            spec, model = robots.resolve(name) if name != "custom" else (spec, robots.load_model(spec))
            base = dataclasses.replace(
                robots.robot_config(spec, model), dt=self.controls.settings().config.dt
            )
            self.scene.robot_changed(model)  # (its drawing, before the run switches to it)
            self._spec, self._model = spec, model.copy()
            self.live.submit(ChangeRobot(model, self.controls.use_robot(base)))
            self.robot.value = name  # (its callback finds the arm in place)
            self._each("robot_changed", model)
            if self._follows and self._around.arm_changed is not None:
                self._around.arm_changed(self, spec, model)  # the other presenter pages: this arm too
        # The gains, plant sizing and task are the new arm's: say so, since the sliders just moved.
        for client in self.server.get_clients().values():
            with contextlib.suppress(Exception):  # a browser that just left
                client.add_notification(
                    f"Robot: {spec.title}",
                    "Gains, disturbance sizing and task are now this arm's defaults.",
                    auto_close_seconds=6,
                )

    def _robot_picked(self, event: viser.GuiEvent) -> None:
        """The Robot menu (a pool thread): its value, read under the lock (another change may be
        on its way), becomes the arm."""
        with self._robot_lock:
            name = self.robot.value
            try:
                self.change_robot(name)
            except SmcError as exc:
                log.error("%s", exc)
                self.robot.value = self._spec.name  # the menu shows the arm that runs
                if event.client is not None:
                    event.client.add_notification("Cannot load that robot", str(exc), color="red")

    def show_plot_view(self, view: dict[str, Any]) -> None:
        """Show a lesson step's view: `joint` (0: all), `hold`, `charts`, `phase_joint`,
        `phase_scale`, `tab` (opened on every page), and `card` (whether the step's card stands above
        the charts); joints beyond the arm's are left as they are."""
        if "card" in view:
            self.plots.set_view(card=bool(view["card"]))
        self.options.show(view)
        if "phase_joint" in view and str(view["phase_joint"]) in self.phase.joint.options:
            self.phase.joint.value = str(view["phase_joint"])
        if "phase_scale" in view:
            self.phase.scale.value = view["phase_scale"]
        if "tab" in view:
            self.plots.page.open_tab(view["tab"])

    def _set_presenter(self, on: bool) -> None:
        """Presenter view on every page: a wider plot panel, larger type, taller charts."""
        self.plot_panel.set_width(PANEL_WIDTH[on])
        self._each("set_presenter", on)

    def _each(self, hook: str, *args: Any, skip: Sequence[Part] = ()) -> None:
        """Call one hook of every part but `skip`; a part that fails is logged and the others still run."""
        for part in self.parts:
            if part in skip:
                continue
            try:
                getattr(part, hook)(*args)
            except Exception:
                log.exception("%s.%s", type(part).__name__, hook)

    def _render(self) -> None:
        """A pass over every part at each snapshot the run publishes (SCENE_HZ a second; every IDLE_GAP
        while it is paused): the arms at each new snapshot; the charts,
        trails and text at a plot pass (PLOT_HZ, at once after a change of settings or when a part
        is stale; a snapshot between two slots is drawn at the next, so the last one before a
        pause or a divergence is never skipped)."""
        last_seq = drawn_seq = -1  # newest snapshot drawn in the scene; in the plots and text
        last_plot = 0.0
        drawn_config = None
        hidden: list[Part] = []
        while not self._stop.is_set():
            start = time.perf_counter()
            if isinstance(self.server, ClientTarget) and not self.server.get_clients():
                break  # its page left (the sandbox closes the view too)
            # The parts in tabs that no page shows are not drawn; one whose tab a page has just
            # opened is drawn at once.
            was_hidden, hidden = hidden, [p for p, tab in self._in_tabs if not self.shown_tabs.shows(tab)]
            for part in was_hidden:
                if part not in hidden:
                    part.stale = True
            snap = self.live.snapshot()
            plot = snap is not None and (
                any(part.stale for part in self.parts if part not in hidden)
                or (
                    snap.seq != drawn_seq
                    and (start - last_plot >= 1.0 / PLOT_HZ or snap.settings.config != drawn_config)
                )
            )
            frame = Frame(snap, start, new=snap is not None and snap.seq != last_seq, plot=plot)
            if snap is not None:
                last_seq = snap.seq
                if plot:
                    last_plot, drawn_seq, drawn_config = start, snap.seq, snap.settings.config
            with self.server.atomic():  # (one pass's messages together: the page applies them at once)
                self._each("draw", frame, skip=hidden)  # (one bad part's frame must not end the dashboard)
            # The next pass comes with the run's next snapshot, so that each is drawn as it comes
            # (on a clock of its own, the loop skipped a snapshot in forty, and the arms stood still
            # for two frames), after MIN_GAP at least and IDLE_GAP at most (paused, a page's newly
            # opened tab or a stale part is drawn then). The snapshot is waited for first: a playing
            # run's comes after MIN_GAP, so the thread sleeps once a pass, not twice (each wake costs:
            # sending.py).
            self.live.wait_published(last_seq, max(0.0, IDLE_GAP - (time.perf_counter() - start)))
            self._stop.wait(max(0.0, MIN_GAP - (time.perf_counter() - start)))
