"""A part of a view, and the frame of the render loop it draws.

A view (`app.view.View`) is one audience's panel, scene and plots over one LiveRun, made of parts
(controls, plots, phase plane, scene, instruments, landscape, lessons, files, recordings,
persistence, ...). Every part is a `Part`: the view drives them all through the same hooks, so
that the render loop, a robot switch, presenter view, a page joining or leaving and the teardown
are each one loop over the view's parts. A part overrides the hooks it needs. What a part may use
of the view is in `app.view_api`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from smc_core import RobotModel
    from smc_core.live import LiveSnapshot


@dataclass(frozen=True)
class Frame:
    """One pass of a view's render loop (about 20 a second), as each part is given it."""

    snap: LiveSnapshot | None
    """The run's latest snapshot (None before the first)."""
    now: float
    """When the pass began [s, time.perf_counter()]."""
    new: bool = False
    """Whether `snap` is newer than the last pass's (the arms move)."""
    plot: bool = False
    """Whether this pass draws the charts, trails and text (about 5 a second, at once after a
    change of settings or when a part is `stale`)."""


class Part:
    """A piece of a view. Each hook does nothing unless the part overrides it; the view calls them
    from its render thread (`draw`) or from the thread of the change (the others)."""

    stale: bool = False
    """True when the part wants a plot pass at the next frame (its view or its data changed)."""

    def draw(self, frame: Frame) -> None:
        """Draw what this pass of the render loop shows of the part."""

    def robot_changed(self, model: RobotModel) -> None:
        """The run switched to this arm (its joints, its drawing)."""

    def set_presenter(self, on: bool) -> None:
        """Presenter view went on or off (larger type, fewer and taller charts)."""

    def client_connected(self, client: Any) -> None:
        """A page joined the view."""

    def client_left(self, client_id: int) -> None:
        """A page left the view."""

    def close(self) -> None:
        """The view closes: stop threads, workers and anything the part holds."""
