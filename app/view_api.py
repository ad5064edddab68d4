"""What a part of a view may use of the view: the narrow interfaces it gets instead of the view.

The parts that act on the view (settings files, recordings, lessons, the browser's last settings,
Record's zip) receive it typed as `ViewApi`: the run to send commands to, the controls, the GUI
target to draw into, and the one way to change the arm (the hooks through which the view drives
every part are `app.part.Part`). They never write a widget's value to make
something happen, and they import nothing of `view.py` (no import circle).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Protocol

if TYPE_CHECKING:
    from smc_core import RobotModel
    from smc_core.live import Run
    from smc_core.settings_file import Settings

    from .access.guard import MessageGuard
    from .controls.panel import Controls


class SettingsApi(Protocol):
    """Save and Load settings, as the other parts use them."""

    def current(self) -> Settings:
        """The settings in force, as a file holds them."""
        ...

    def apply(self, settings: Settings) -> None:
        """Run these settings (switching the arm if they are for another); ConfigError, nothing
        changed, if the view cannot."""
        ...


class ViewApi(Protocol):
    """A view, as its parts see it."""

    server: Any
    """Where the part draws: the viser server (every page) or one page's `ClientTarget`."""
    live: Run
    """The run the view shows: parts send it commands (`live.submit`) and read its snapshots."""
    controls: Controls
    """The run's controls (what is applied, and loading values into them)."""
    guard: MessageGuard
    """The server's message guard (upload caps, the inputs a watching page may still use)."""
    private_view: bool
    """Whether this view is one page's private run (--sandbox)."""

    @property
    def settings_files(self) -> SettingsApi:
        """Save and Load settings: the settings in force as a file, and applying one."""
        ...

    @property
    def current_model(self) -> RobotModel:
        """The arm the run simulates now."""
        ...

    @property
    def robot_name(self) -> str:
        """The name of the arm the run simulates now ("custom" for a URDF of the user's)."""
        ...

    @property
    def robot_names(self) -> tuple[str, ...]:
        """The arms this view can switch to."""
        ...

    def change_robot(self, name: str) -> None:
        """Switch the run to that arm with its defaults (what the Robot menu does); SmcError, and
        nothing changed, if it cannot be loaded."""
        ...


class LessonsView(ViewApi, Protocol):
    """A view, as its lessons see it: also where the step's card goes and how its view is shown."""

    plot_tabs: dict[str, Any]
    """The plot panel's tabs, by name (a lesson's card stands at the top of those a step may open)."""

    def show_plot_view(self, view: dict[str, Any]) -> None:
        """Show a lesson step's view: `joint` (0: all), `hold`, `charts`, `phase_joint`,
        `phase_scale`, `tab` (opened on every page), and `card` (whether the step's card stands above
        the charts); joints beyond the arm's are left as they are."""
        ...


class SandboxHost(Protocol):
    """The host, as the sandbox sees it: the server, the roles, and a view for a page."""

    server: Any
    guard: MessageGuard
    classroom: Any

    def view_for(self, client: Any, *, private: bool) -> Any:
        """A view of its own for one page (an `app.view.View`)."""
        ...
