"""Live uPlot charts: δ̂ against δ (the letter's Fig. 2), the observer's error, torques (Fig. 6) and
tracking errors.

One colour per joint and one line style per controller in every chart (SMC dashed, USOSMO-SMC
solid); the two error charts are log-scaled on fixed decades, so that a spike cannot flatten them
and every tick names its decade. The charts are rebuilt when what they show changes (the running
controllers, the arm, the chosen joint, presenter view, a held scale); otherwise only their data
is sent.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

import numpy as np
import viser

from smc_core import REGISTRY
from smc_core.figures import JOINT_COLORS
from smc_core.live import LiveSnapshot

from ..part import Frame, Part
from ..server.page_script import PageCommands
from .styles import (
    ASPECTS,
    CHARTS,
    DASH,
    ENDS_CHARS,
    ERROR_DECADES,
    ESTIMATE_DECADES,
    FONT_PX,
    NAMES,
    S_DECADES,
    SUBSCRIPTS,
    PlotView,
    Retiring,
    Signal,
    _Chart,
    _data,
    _Layout,
    _padded,
    _styles,
    joint_signals,
    legend_width,
    log_axis,
    send_data,
    style_html,
)

PANEL_WIDTH = {False: 500, True: 660}
"""The plot panel's width [CSS px], normal and presenter view (the user can drag its edge)."""


class Plots(Part):
    """Four charts in `container`, drawn from snapshots by the dashboard's render thread."""

    def __init__(
        self, server: viser.ViserServer, container, view: PlotView | None = None, *, detail: bool = False
    ) -> None:
        self._server = server
        self.detail = detail
        """A zoomed chart's detail (app/charts/zoom.py): its own cursor, and not a zoom the page reports."""
        self._container = container
        self._lock = threading.Lock()
        self._view = view = view or PlotView()
        self._layout: _Layout | None = None
        self._held: tuple | None = None
        self._ranges: tuple | None = None  # the linear charts' y ranges as last drawn
        self._robot: str | None = None
        self.stale = True
        """True when the view changed and the charts must be drawn again (even while paused)."""
        self.width = 500
        """The plot panel's width [CSS px], for fitting legends (the dashboard sets it)."""
        self.handles: dict[str, viser.GuiUplotHandle] = {}
        self._retired = Retiring()
        with container:
            self.style = server.gui.add_html(style_html(view.presenter))
            self.note = server.gui.add_markdown("_the plots appear once the run starts_")
            self.page = PageCommands(server.gui)
            """Asks of every page (open a tab): the page script carries them out."""

    @property
    def view(self) -> PlotView:
        return self._view

    def set_view(self, **changes) -> None:
        """Change what the charts show (from any thread); the next update redraws them."""
        with self._lock:
            self._view = self._view._replace(**changes)
            if not self._view.hold:
                self._held = None
            self.stale = True
        if "presenter" in changes:
            self.style.content = style_html(self._view.presenter)

    def clear(self, message: str) -> None:
        """Take the charts down and say why (say, while another arm loads)."""
        self._retire_charts()
        self._layout = None
        self.note.content = message
        self.note.visible = True

    def _retire_charts(self) -> None:
        """Hide the current charts, to be removed RETIRE_AFTER later."""
        for h in self.handles.values():
            self._retired.retire(h)
        self.handles = {}

    def _build(self, layout: _Layout) -> None:
        names, n, view = layout.names, layout.n, layout.view
        joints = range(n) if view.joint is None else [view.joint]
        px = FONT_PX[view.presenter]
        font = f"{px}px Inter, system-ui, sans-serif"
        ticks = {"size": 4}
        x_axis = {"font": font, "size": round(2.0 * px), "ticks": ticks}
        y_size = round(4.4 * px)  # room for "−20,000"
        # Linear y axes: a tick label every 15 px at least (uPlot's 30 px left a short chart with
        # two labels, "0, −200"); in presenter view's type, a label's height and more (they touched).
        space = round(1.3 * px) if view.presenter else 15
        y_axis = {"font": font, "size": y_size, "ticks": ticks, "space": space}
        observer_run = next((n for n in names if REGISTRY[n].uses_observer), names[0])
        run = REGISTRY[observer_run]
        passive = "" if run.uses_observer else f": the observer runs passively, not used by the {run.label}"

        delta, estimate = _Chart(), _Chart()
        for j in joints:
            c = JOINT_COLORS[j % 7]
            delta.signal(f"δ{_sub(j)}", c, width=4, alpha=0.35, unit="rad/s²")
            delta.signal(f"δ̂{_sub(j)}", c, dash=[6, 3], unit="rad/s²")
            estimate.signal(f"joint {j + 1}", c, log10=("rad/s²", ESTIMATE_DECADES))
        tau, error, sliding, external, applied, measured = _controller_charts(names, joints, layout.pinned)
        # One cursor for all the charts (uPlot's cursor sync): the values at one instant, everywhere.
        # Values at the cursor, unless that would wrap the legend: then the legend only names its
        # series (choose a joint for values).
        width = layout.width - 40

        def legend(chart: _Chart) -> dict:
            return {"show": True, "live": legend_width(chart.lines, px, live=True) <= width}

        # Fewer charts, taller ones: four fill the panel at the base aspect, one or two take the height
        # the others would have had (within what keeps a chart readable).
        shown = [key for key in view.charts if key in CHARTS] or list(PlotView().charts)
        aspect = ASPECTS[min(len(shown), len(ASPECTS)) - 1]
        if view.card:  # (as tall as the plain view's in a wider panel)
            aspect *= PANEL_WIDTH[view.presenter] / PANEL_WIDTH[False]
        elif view.presenter and len(shown) > 2:
            aspect *= 2.6 / 3.6
        common = {
            "aspect": aspect,
            "cursor": {"sync": {"key": "smc-lab-detail" if self.detail else "smc-lab"}},
            # [top, right, bottom, left] CSS px: the top tick's label stays clear of the title.
            "padding": (px // 2 + 2, 16, 0, 0),
        }
        xscale = {"x": {"time": False, "auto": True}}
        held = layout.held or (None, None)

        def linear(i):
            if held[i] is None:
                return {"auto": True}
            return {"auto": False, "range": list(held[i])}

        est_scale, est_axis = log_axis(ESTIMATE_DECADES, font, y_size)
        err_scale, err_axis = log_axis(ERROR_DECADES, font, y_size)
        s_scale, s_axis = log_axis(S_DECADES, font, y_size)
        pinned_note = "; pale: the pinned run" if layout.pinned else ""
        specs = {
            "delta": (
                delta,
                f"δ̂ (dashed) against true δ [rad/s²]{passive or ', USOSMO-SMC run'}",
                linear(0),
                y_axis,
            ),
            "estimate": (
                estimate,
                f"Observer error |δ − δ̂| [rad/s²], log scale{passive}",
                est_scale,
                est_axis,
            ),
            "tau": (tau, "Torques τ [N m]" + _styles(names) + pinned_note, linear(1), y_axis),
            "error": (error, "Tracking error |φ − φ_d| [rad], log scale" + pinned_note, err_scale, err_axis),
            "s": (sliding, "Sliding variable |s| = |ė + β e| [rad/s], log scale", s_scale, s_axis),
            "tau_ext": (external, "External torque τ_ext (kick, push) [N m]", {"auto": True}, y_axis),
            "velocity_error": (
                measured,
                "Measured velocity's error |φ̇_meas − φ̇| [rad/s], log scale (real arm)",
                s_scale,
                s_axis,
            ),
            "tau_applied": (
                applied,
                "Applied torque [N m], after the real arm's motor, limit and delay" + _styles(names),
                {"auto": True},
                y_axis,
            ),
        }
        charts: dict[str, dict[str, Any]] = {}
        for key in shown:
            chart, title, yscale, axis = specs[key]
            series = chart.series()
            # The page script reads which chart a drag-zoom was in (server/page_script.py, zoom.py),
            # and whether its legend holds the bands' ends at the cursor in one row (else it wraps).
            ends = legend_width(chart.lines, px, live=True, value_chars=ENDS_CHARS) <= width
            series = ({**series[0], "smcChart": key, "smcDetail": self.detail, "smcEnds": ends}, *series[1:])
            charts[key] = dict(
                data=(np.zeros(2),) * len(series),
                series=series,
                bands=chart.bands() or None,
                title=title,
                scales={**xscale, "y": yscale},
                axes=(x_axis, axis),
                legend=legend(chart),
                **common,
            )
        # New charts replace the old ones, which are hidden now and removed a moment later: a chart
        # removed at once can still be sent an update already on its way (the page reports an
        # error), and one reshaped in place keeps the old one's x range (viser's client).
        self._retire_charts()
        gui = self._server.gui
        with self._server.atomic(), self._container:
            self.handles = {key: gui.add_uplot(**options) for key, options in charts.items()}
        self._observer_run = observer_run

    def update(self, snap: LiveSnapshot) -> None:
        """Draw the snapshot's windows (rebuilding the charts first if their layout changed)."""
        self._retired.remove_due()
        runs = [r for r in snap.runs if len(r.window["t"]) >= 2]
        if snap.robot != self._robot:
            self._robot = snap.robot
            self._ranges = self._held = None
            if self._layout is not None:
                self.clear("_loading the arm…_")
        if not runs:
            if snap.status == "preparing" and self._layout is None:
                self.note.content = f"_{snap.message or 'preparing'}…_"
            self.stale = False
            return
        names = tuple(r.name for r in snap.runs)
        n = runs[0].window["delta"].shape[1]
        decimated = any(int(r.window["stride"]) > 1 for r in runs)
        with self._lock:
            view = self._view
            if view.joint is not None and view.joint >= n:
                view = self._view = view._replace(joint=None)
            if view.hold and self._held is None:
                self._held = self._ranges
            pinned = tuple(r.name for r in runs if r.pinned is not None)
            layout = _Layout(names, n, view, self._held if view.hold else None, self.width, pinned)
            self.stale = False
        if self._layout != layout:
            self._build(layout)
            self._layout = layout
            self.note.visible = False
        joints = list(range(n) if view.joint is None else [view.joint])
        by_name = {r.name: r for r in runs}
        obs = by_name.get(self._observer_run, runs[0])
        # All charts share the time axis of the shortest window, so their series have one length.
        m = min(len(r.window["t"]) for r in runs)
        t = obs.window["t"][-m:]

        def part(window: dict[str, np.ndarray] | None, key: str, log10=None) -> list[Signal]:
            return joint_signals(window, key, joints, m, log10)

        def each(key: str, log10=None) -> list[Signal]:  # every controller's, in the charts' order
            windows = [by_name[name].window if name in by_name else None for name in names]
            return [x for window in windows for x in part(window, key, log10)]

        def pins(key: str, log10=None) -> list[Signal]:  # the pinned runs', drawn after
            return [x for name in layout.pinned for x in part(by_name[name].pinned, key, log10)]

        w = obs.window
        delta = [x for a, b in zip(part(w, "delta"), part(w, "delta_hat")) for x in (a, b)]
        tau = each("tau")
        # (The y ranges that Hold keeps, from the linear charts, whether they are shown or not.)
        self._ranges = (_padded([x for s in delta for x in s[1:]]), _padded([x for s in tau for x in s[1:]]))
        signals: dict[str, Callable[[], list[Signal]]] = {  # (only the charts shown are computed)
            "delta": lambda: delta,
            "estimate": lambda: part(w, "estimation_error", ESTIMATE_DECADES),
            "tau": lambda: tau + pins("tau"),
            "error": lambda: each("error", ERROR_DECADES) + pins("error", ERROR_DECADES),
            "s": lambda: each("abs_s", S_DECADES),
            "tau_ext": lambda: each("tau_ext"),
            "tau_applied": lambda: each("tau_applied"),
            "velocity_error": lambda: each("velocity_error", S_DECADES),
        }
        with self._server.atomic():
            for key, handle in self.handles.items():
                stairs = key in ("tau", "tau_ext", "tau_applied")
                send_data(handle, _data(t, signals[key](), decimated, stairs=stairs))

    def draw(self, frame: Frame) -> None:
        if frame.snap is not None and frame.plot:
            self.update(frame.snap)

    def set_presenter(self, on: bool) -> None:
        self.width = PANEL_WIDTH[on]
        self.set_view(presenter=on)


def _sub(j: int) -> str:
    return str(j + 1).translate(SUBSCRIPTS)


def _controller_charts(names, joints, pinned) -> tuple[_Chart, ...]:
    """The charts with a series per controller and joint: τ, the error, |s|, τ_ext and the applied
    torque; the pinned run's τ and error wide, pale, under the same colours."""
    tau, error, sliding, external, applied, measured = (_Chart() for _ in range(6))
    for name in names:
        for i, j in enumerate(joints):
            # The controller is named once, at the first of its series: "SMC τ₁ τ₂ τ₃ USOSMO τ₁ …".
            who, color = (f"{NAMES[name]} " if i == 0 else ""), JOINT_COLORS[j % 7]
            style: dict[str, Any] = {"dash": DASH[name]} if DASH[name] else {}
            tau.signal(f"{who}τ{_sub(j)}", color, unit="N m", **style)
            error.signal(f"{who}e{_sub(j)}", color, log10=("rad", ERROR_DECADES), **style)
            sliding.signal(f"{who}s{_sub(j)}", color, log10=("rad/s", S_DECADES), **style)
            external.signal(f"{who}τ_ext{_sub(j)}", color, unit="N m", **style)
            applied.signal(f"{who}τ{_sub(j)}", color, unit="N m", **style)
            measured.signal(f"{who}φ̇{_sub(j)}", color, log10=("rad/s", S_DECADES), **style)
    for name in pinned:
        for i, j in enumerate(joints):
            who, color = (f"pinned {NAMES[name]} " if i == 0 else ""), JOINT_COLORS[j % 7]
            pale: dict[str, Any] = {"width": 5, "alpha": 0.25, "band_alpha": 0.1}
            tau.signal(f"{who}τ{_sub(j)}", color, unit="N m", **pale)
            error.signal(f"{who}e{_sub(j)}", color, log10=("rad", ERROR_DECADES), **pale)
    return tau, error, sliding, external, applied, measured
