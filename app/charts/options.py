"""Plot options (folded above the charts): which joints the charts show, whether the δ and τ scales
are held, and which charts are drawn; each choice is a change of the charts' `PlotView`."""

from __future__ import annotations

from typing import Any

from smc_core import RobotModel

from ..part import Part
from .plots import Plots
from .styles import CHARTS, PlotView

PRESENTER_CHARTS = ("tau", "error")
"""What presenter view shows: the torques and the tracking errors, the letter's comparison."""


class PlotOptions(Part):
    """The Joints menu, Hold y scales and the chart boxes, in `container` of `server`'s GUI."""

    def __init__(self, server: Any, container: Any, plots: Plots, shown: tuple[str, ...]) -> None:
        self._plots = plots
        gui = server.gui
        with container:
            self.joint = gui.add_dropdown(
                "Joints", ("all",), initial_value="all", hint="which joints the plots show"
            )
            self.hold = gui.add_checkbox(
                "Hold y scales", False, hint="keep the δ and τ plots' ranges (a spike does not rescale them)"
            )
            self.chart_boxes = {
                key: gui.add_checkbox(f"Chart: {words}", key in shown, hint="show this chart in the panel")
                for key, words in CHARTS.items()
            }
        self._order = tuple(CHARTS)
        """The panel's order of the charts: a lesson step's own first (`show_charts`), then CHARTS'."""
        self.joint.on_update(lambda _: plots.set_view(joint=self._joint_index()))
        self.hold.on_update(lambda _: plots.set_view(hold=bool(self.hold.value)))
        for box in self.chart_boxes.values():
            box.on_update(lambda _: plots.set_view(charts=self.shown_charts()))

    def robot_changed(self, model: RobotModel) -> None:
        """The joint choices of this arm ("all", then "1 shoulder", ...); a held range is let go
        (it was the old arm's)."""
        self.joint.options = ("all", *(f"{j + 1} {name}" for j, name in enumerate(model.joint_names)))
        self.joint.value = "all"
        self.hold.value = False

    def shown_charts(self) -> tuple[str, ...]:
        """The charts ticked, in the panel's order."""
        return tuple(key for key in self._order if self.chart_boxes[key].value)

    def show_charts(self, keys) -> None:
        """Tick exactly these charts, and draw them in this order (a box ticked later takes its
        place in CHARTS' order after them)."""
        keys = [key for key in keys if key in self.chart_boxes]
        self._order = (*keys, *(key for key in CHARTS if key not in keys))
        for key, box in self.chart_boxes.items():
            box.value = key in keys
        self._plots.set_view(charts=self.shown_charts())  # (the order, where no box changed)

    def show(self, view: dict[str, Any]) -> None:
        """A lesson step's `joint` (0: all; beyond the arm's joints: left as it is), `hold`, `charts`."""
        if "joint" in view and view["joint"] < len(self.joint.options):
            self.joint.value = self.joint.options[view["joint"]]
        if "hold" in view:
            self.hold.value = bool(view["hold"])
        if "charts" in view:
            self.show_charts(view["charts"])

    def _joint_index(self) -> int | None:
        value = self.joint.value
        return None if value == "all" else int(value.split()[0]) - 1

    def set_presenter(self, on: bool) -> None:
        """The two charts that carry the comparison, large; Plot options give back the others. Under a
        lesson's card the step's charts stay: they are the ones its text quotes."""
        if not self._plots.view.card:
            self.show_charts(PRESENTER_CHARTS if on else PlotView().charts)
