"""Live uPlot charts: δ̂ against δ (the letter's Fig. 2), torques (Fig. 6) and tracking errors."""

from __future__ import annotations

import numpy as np
import viser

from smc_core.live import LiveSnapshot

JOINT_COLORS = ("#1f77b4", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf")
SMC_COLORS = ("#d62728", "#ff9896", "#bcbd22", "#e7969c", "#ad494a", "#843c39", "#7f7f7f")
NAMES = {"smc": "SMC", "usosmo": "USOSMO"}
ERROR_FLOOR = 1e-9
"""|e| is drawn as log10 |e|; smaller values are drawn at this floor [rad]."""
ERROR_TITLE = "Tracking error log₁₀|φ − φ_d| (−6 = 1e-6 rad)"


def _color(name: str, j: int) -> str:
    return (SMC_COLORS if name == "smc" else JOINT_COLORS)[j % 7]


class Plots:
    """Three charts; rebuilt when the set of running controllers or the joint count changes."""

    def __init__(self, server: viser.ViserServer, folder: viser.GuiFolderHandle) -> None:
        self._server = server
        self._folder = folder
        self._layout: tuple | None = None
        self.handles: dict[str, viser.GuiUplotHandle] = {}

    def _build(self, names: tuple[str, ...], n: int) -> None:
        for h in self.handles.values():
            h.remove()
        gui = self._server.gui
        x = np.zeros(2)
        observer_run = "usosmo" if "usosmo" in names else names[0]
        delta_series = [{"label": "t [s]"}]
        for j in range(n):
            delta_series.append(
                {"label": f"δ{j + 1}", "stroke": JOINT_COLORS[j % 7], "width": 3, "alpha": 0.35}
            )
            delta_series.append(
                {"label": f"δ̂{j + 1}", "stroke": JOINT_COLORS[j % 7], "width": 1.5, "dash": [6, 3]}
            )
        torque_series = [{"label": "t [s]"}]
        error_series = [{"label": "t [s]"}]
        for name in names:
            for j in range(n):
                torque_series.append(
                    {"label": f"{NAMES[name]} τ{j + 1}", "stroke": _color(name, j), "width": 1}
                )
                error_series.append(
                    {"label": f"{NAMES[name]} log₁₀|e{j + 1}|", "stroke": _color(name, j), "width": 1.5}
                )
        # One cursor for all three charts (uPlot's cursor sync): the values at one instant, everywhere.
        # Wide and short: three charts stack in the plot panel's height on a 720 px projector.
        common = {"aspect": 2.9, "legend": {"show": True}, "cursor": {"sync": {"key": "smc-lab"}}}
        xscale = {"x": {"time": False, "auto": True}}
        with self._folder:
            self.handles = {
                "delta": gui.add_uplot(
                    data=(x,) + (x,) * (2 * n),
                    series=tuple(delta_series),
                    title=(
                        f"δ̂ (dashed) against true δ [rad/s²], {NAMES[observer_run]} run"
                        if observer_run == "usosmo"
                        else "δ̂ (dashed) against true δ [rad/s²]: the observer runs beside the SMC, unused"
                    ),
                    scales={**xscale, "y": {"auto": True}},
                    **common,
                ),
                "tau": gui.add_uplot(
                    data=(x,) + (x,) * (len(names) * n),
                    series=tuple(torque_series),
                    title="Torques τ [N m]",
                    scales={**xscale, "y": {"auto": True}},
                    **common,
                ),
                # uPlot's own log axis labels 1e-6 and 1e-4 both "0" (its number format keeps three
                # decimals, and viser passes no formatter function): the chart plots the exponent
                # instead, so each tick names its decade (-6 is 1e-6 rad).
                "error": gui.add_uplot(
                    data=(x,) + (np.zeros(2),) * (len(names) * n),
                    series=tuple(error_series),
                    title=ERROR_TITLE,
                    scales={**xscale, "y": {"auto": True}},
                    axes=({}, {"incrs": [1, 2, 3]}),  # ticks on whole decades
                    **common,
                ),
            }
        self._observer_run = observer_run

    def update(self, snap: LiveSnapshot) -> None:
        runs = [r for r in snap.runs if len(r.window["t"]) >= 2]
        if not runs:
            return
        names = tuple(r.name for r in snap.runs)
        n = runs[0].window["delta"].shape[1]
        if self._layout != (names, n):
            self._build(names, n)
            self._layout = (names, n)
        by_name = {r.name: r for r in runs}
        obs = by_name.get(self._observer_run, runs[0])
        # All charts share the time axis of the shortest window, so their series have one length.
        m = min(len(r.window["t"]) for r in runs)
        t = obs.window["t"][-m:]
        delta = []
        for j in range(n):
            delta += [obs.window["delta"][-m:, j], obs.window["delta_hat"][-m:, j]]
        tau, err = [], []
        for name in names:
            r = by_name.get(name)
            for j in range(n):
                tau.append(r.window["tau"][-m:, j] if r else np.zeros(m))
                err.append(
                    np.log10(np.maximum(np.abs(r.window["error"][-m:, j]), ERROR_FLOOR)) if r else np.zeros(m)
                )
        with self._server.atomic():
            self.handles["delta"].data = (t, *delta)
            self.handles["tau"].data = (t, *tau)
            self.handles["error"].data = (t, *err)
