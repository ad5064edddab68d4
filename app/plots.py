"""Live uPlot charts: δ̂ against δ (the letter's Fig. 2), the observer's error, torques (Fig. 6) and
tracking errors.

One colour per joint and one line style per controller in every chart (SMC dashed, USOSMO-SMC
solid); the two error charts are log-scaled on fixed decades, so that a spike cannot flatten them
and every tick names its decade. The charts are rebuilt when what they show changes (the running
controllers, the arm, the chosen joint, presenter view, a held scale); otherwise only their data
is sent.
"""

from __future__ import annotations

import dataclasses
import threading
import time
from typing import Any, NamedTuple

import numpy as np
import viser

from smc_core import REGISTRY
from smc_core.live import LiveSnapshot

from .page_script import PageCommands, page_script_html

JOINT_COLORS = ("#1f77b4", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#d62728", "#17becf")
NAMES = {name: c.short for name, c in REGISTRY.items()}
DASH = {"smc": [7, 4], "usosmo": None, "sta": [2, 3]}
"""Line style per controller: SMC dashed, USOSMO-SMC solid, super-twisting dotted."""
SUBSCRIPTS = str.maketrans("0123456789", "₀₁₂₃₄₅₆₇₈₉")
SUPERSCRIPTS = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")
FONT_PX = {False: 14, True: 20}
PANEL_TEXT_PX = 17
"""The panels' text in presenter view [CSS px] (viser's markdown is 13 px)."""
"""Tick, legend and title size [CSS px], normal and presenter view."""
ERROR_DECADES = (-9, 1)
"""The tracking-error axis, log₁₀ [rad]: 1 nrad to 10 rad (values outside are drawn at its edges)."""
ESTIMATE_DECADES = (-6, 3)
ASPECTS = (2.2, 2.9, 3.3, 3.6, 4.2, 4.8)
"""A chart's width over height when the panel shows 1, 2, ... 6 charts (presenter view, with more
than two: 2.6/3.6 of it): fewer charts are taller, so that two with a lesson's card above them fill
a 1280 × 720 page."""
S_DECADES = (-8, 1)
"""The sliding variable's axis, log₁₀ |s| [rad/s]: the SMC's band (δ + ρ)·dt ≈ 0.016 and the
USOSMO-SMC's ρ·dt ≈ 1e-4 both sit inside it."""
RETIRE_AFTER = 2.0
"""A replaced chart is removed this long after it was hidden (its last updates have left) [s]."""
"""The observer-error axis, log₁₀ [rad/s²]."""


class PlotView(NamedTuple):
    """How the charts are drawn: the same on every page."""

    joint: int | None = None
    """The joint shown (0-based), or None for all."""
    hold: bool = False
    """Keep the linear charts' y ranges as they were when set (a divergence spike does not rescale them)."""
    presenter: bool = False
    """Larger type and taller charts, for a projector."""
    charts: tuple[str, ...] = ("delta", "estimate", "tau", "error")
    """Which charts the panel shows, of CHARTS, in that order."""


CHARTS = {
    "delta": "δ̂ against δ",
    "estimate": "observer error |δ − δ̂|",
    "tau": "torques τ",
    "error": "tracking error |e|",
    "s": "sliding variable |s|",
    "tau_ext": "external torque τ_ext",
}
"""The charts a panel can show (their keys, as lessons name them, and the menu's words)."""


def decade_label(exponent: int) -> str:
    """10⁻⁶ for -6; 1 for 0; 10 for 1."""
    if exponent == 0:
        return "1"
    if exponent == 1:
        return "10"
    return "10" + str(exponent).translate(SUPERSCRIPTS)


def log_axis(decades: tuple[int, int], font: str, size: int) -> tuple[dict, dict]:
    """A y scale on log₁₀ values over whole decades, and its axis with a label on every decade (or on
    every third one when there are many): uPlot's own log axis prints 1e-6 and 1e-4 as "0"."""
    lo, hi = decades
    every = 1 if hi - lo <= 6 else 3
    ticks = [e for e in range(lo, hi + 1) if e % every == 0]
    scale = {"auto": False, "range": [lo - 0.2, hi + 0.2]}  # the end ticks inside the plot
    axis = {
        "splits": ticks,
        "values": [decade_label(e) for e in ticks],
        "font": font,
        "size": size,
        "ticks": {"size": 4},
    }
    return scale, axis


def log10_clipped(values: np.ndarray, decades: tuple[int, int]) -> np.ndarray:
    """log₁₀ |values|, kept inside the axis's decades (0 and tiny values sit on the bottom edge)."""
    with np.errstate(divide="ignore"):
        return np.clip(np.log10(np.abs(values)), decades[0], decades[1])


def legend_width(series: list[dict], px: int, *, live: bool) -> float:
    """About how wide a one-row legend of these series is [CSS px]: marker, label, and with live
    values room for "−123.4" (a glyph is ~0.6 em)."""
    per = 1.6 * px + (7 * 0.6 * px if live else 0.0)
    return sum(per + 0.6 * px * len(s["label"]) for s in series)


def style_html(presenter: bool) -> str:
    """CSS for the charts' DOM text (titles and legends; the ticks are drawn on the canvas), and in
    presenter view for the panels' text (status, lesson, headline, table), then the page script."""
    px = FONT_PX[presenter]
    css = (
        f".uplot .u-title{{font-size:{px + 1}px !important;line-height:1.25}}"
        f".uplot .u-legend{{font-size:{px}px !important;margin:0 !important}}"
        ".uplot .u-legend .u-series{margin-right:0.45em !important}"
        # The time at the cursor is on the x axis already: the legend keeps its row for the series.
        ".uplot .u-legend.u-live .u-series:first-child{display:none !important}"
    )
    if presenter:
        css += (
            "p.mantine-Text-root,.mantine-ScrollArea-content td,.mantine-ScrollArea-content th,"
            f".mantine-ScrollArea-content li{{font-size:{PANEL_TEXT_PX}px !important;line-height:1.35}}"
        )
    return f"<style>{css}</style>" + page_script_html()


@dataclasses.dataclass(frozen=True)
class _Layout:
    names: tuple[str, ...]
    n: int
    view: PlotView
    held: tuple | None
    width: int
    pinned: tuple[str, ...] = ()
    """The controllers whose pinned run is drawn faintly in the τ and error charts."""


class Plots:
    """Four charts in `container`, drawn from snapshots by the dashboard's render thread."""

    def __init__(
        self, server: viser.ViserServer, container, view: PlotView | None = None, *, detail: bool = False
    ) -> None:
        self._server = server
        self.detail = detail
        """A zoomed chart's detail (app/zoom.py): its own cursor, and not a zoom the page reports."""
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
        self._retired: list[tuple[float, viser.GuiUplotHandle]] = []  # (when hidden, chart)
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
        now = time.monotonic()
        for h in self.handles.values():
            h.visible = False
            self._retired.append((now, h))
        self.handles = {}

    def _remove_retired(self) -> None:
        now = time.monotonic()
        while self._retired and now - self._retired[0][0] > RETIRE_AFTER:
            self._retired.pop(0)[1].remove()

    def _build(self, layout: _Layout) -> None:
        names, n, view = layout.names, layout.n, layout.view
        joints = range(n) if view.joint is None else [view.joint]
        px = FONT_PX[view.presenter]
        font = f"{px}px Inter, system-ui, sans-serif"
        ticks = {"size": 4}
        x_axis = {"font": font, "size": round(2.0 * px), "ticks": ticks}
        y_size = round(4.4 * px)  # room for "−20,000"
        # Linear y axes: a tick label every 15 px at least (uPlot's 30 px left a short chart with
        # two labels, "0, −200"), so that each carries three or more.
        y_axis = {"font": font, "size": y_size, "ticks": ticks, "space": 15}
        observer_run = "usosmo" if "usosmo" in names else names[0]
        passive = "" if observer_run == "usosmo" else ": the observer runs passively, not used by the SMC"

        def sub(j: int) -> str:
            return str(j + 1).translate(SUBSCRIPTS)

        delta, estimate = _Chart(), _Chart()
        for j in joints:
            c = JOINT_COLORS[j % 7]
            delta.signal(f"δ{sub(j)}", c, width=4, alpha=0.35)
            delta.signal(f"δ̂{sub(j)}", c, dash=[6, 3])
            estimate.signal(f"joint {j + 1}", c, log10=("rad/s²", ESTIMATE_DECADES))
        tau, error = _Chart(), _Chart()
        sliding, external = _Chart(), _Chart()
        for name in names:
            for i, j in enumerate(joints):
                # The controller is named once, at the first of its series: "SMC τ₁ τ₂ τ₃ USOSMO τ₁ …".
                who = f"{NAMES[name]} " if i == 0 else ""
                style: dict[str, Any] = {"dash": DASH[name]} if DASH[name] else {}
                tau.signal(f"{who}τ{sub(j)}", JOINT_COLORS[j % 7], **style)
                error.signal(f"{who}e{sub(j)}", JOINT_COLORS[j % 7], log10=("rad", ERROR_DECADES), **style)
                sliding.signal(f"{who}s{sub(j)}", JOINT_COLORS[j % 7], log10=("rad/s", S_DECADES), **style)
                external.signal(f"{who}τ_ext{sub(j)}", JOINT_COLORS[j % 7], **style)
        for name in layout.pinned:  # the pinned run: wide, pale, under the same colours
            for i, j in enumerate(joints):
                who = f"pinned {NAMES[name]} " if i == 0 else ""
                pale: dict[str, Any] = {"width": 5, "alpha": 0.25, "band_alpha": 0.1}
                tau.signal(f"{who}τ{sub(j)}", JOINT_COLORS[j % 7], **pale)
                error.signal(f"{who}e{sub(j)}", JOINT_COLORS[j % 7], log10=("rad", ERROR_DECADES), **pale)
        # One cursor for all the charts (uPlot's cursor sync): the values at one instant, everywhere.
        # Values at the cursor, unless that would wrap the legend: then the legend only names its
        # series (choose a joint for values).
        width = layout.width - 40

        def legend(chart: _Chart) -> dict:
            return {"show": True, "live": legend_width(chart.lines, px, live=True) <= width}

        # Fewer charts, taller ones: four fill the panel at the base aspect, one or two take the height
        # the others would have had (within what keeps a chart readable).
        shown = [key for key in view.charts if key in CHARTS] or list(CHARTS)[:4]
        aspect = ASPECTS[min(len(shown), len(ASPECTS)) - 1] * (
            2.6 / 3.6 if view.presenter and len(shown) > 2 else 1.0
        )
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
        }
        charts: dict[str, dict[str, Any]] = {}
        for key in shown:
            chart, title, yscale, axis = specs[key]
            series = chart.series()
            # The page script reads which chart a drag-zoom was in (app/page_script.py, app/zoom.py).
            series = ({**series[0], "smcChart": key, "smcDetail": self.detail}, *series[1:])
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
        self._remove_retired()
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
            """The signal `key` of each shown joint: (mean, lo, hi) over the last m buckets."""
            out = []
            for j in joints:
                if window is None:
                    zero = np.zeros(m)
                    out.append((zero, zero, zero))
                    continue
                columns = (window[key][-m:, j], window[f"{key}_lo"][-m:, j], window[f"{key}_hi"][-m:, j])
                if log10:
                    columns = (
                        log10_clipped(columns[0], log10),
                        log10_clipped(columns[1], log10),
                        log10_clipped(columns[2], log10),
                    )
                out.append(columns)
            return out

        delta, estimate, tau, err, sliding, external = [], [], [], [], [], []
        w = obs.window
        for a, b in zip(part(w, "delta"), part(w, "delta_hat")):
            delta += [a, b]
        estimate = part(w, "estimation_error", ESTIMATE_DECADES)
        for name in names:
            r = by_name.get(name)
            tau += part(r.window if r else None, "tau")
            err += part(r.window if r else None, "error", ERROR_DECADES)
            sliding += part(r.window if r else None, "abs_s", S_DECADES)
            external += part(r.window if r else None, "tau_ext")
        self._ranges = (_padded([x for s in delta for x in s[1:]]), _padded([x for s in tau for x in s[1:]]))
        for name in layout.pinned:
            pin = by_name[name].pinned
            assert pin is not None
            tau += part(pin, "tau")
            err += part(pin, "error", ERROR_DECADES)
        signals = {"delta": delta, "estimate": estimate, "tau": tau, "error": err, "s": sliding}
        signals["tau_ext"] = external
        with self._server.atomic():
            for key, handle in self.handles.items():
                handle.data = _data(t, signals[key], decimated, stairs=key in ("tau", "tau_ext"))


Signal = tuple[Any, Any, Any]
"""One signal of a chart over the window's buckets: (mean, minimum, maximum)."""


class _Chart:
    """The series of one chart: for each signal its line and its band (two series, min and max, with
    uPlot's band fill between them; at full rate both are the line, and the band has no width). Every
    band comes before every line, so that uPlot draws the lines on top of all the bands (one
    controller's band never hides another's line). The series are the same whatever the window's
    stride, so that a run's first steps (at full rate) do not rebuild the charts."""

    def __init__(self) -> None:
        self.lines: list[dict] = []
        self._fills: list[str] = []

    def signal(
        self,
        label: str,
        color: str,
        *,
        width: float = 1.5,
        alpha: float = 1.0,
        band_alpha: float = 0.28,
        log10: tuple[str, tuple[int, int]] | None = None,
        **style,
    ) -> None:
        line = {"label": label, "stroke": color, "width": width, **style}
        if alpha != 1.0:
            line["alpha"] = alpha
        if log10:  # the page script shows 10^value in this unit at the cursor (app/page_script.py)
            line.update(smcLog10=log10[0], smcFloor=log10[1][0], smcCeil=log10[1][1])
        self.lines.append(line)
        self._fills.append(rgba(color, band_alpha))

    def series(self) -> tuple[dict, ...]:
        out: list[dict] = [{"label": "t [s]"}]
        for fill in self._fills:
            # The page script hides a band's edges from the legend (it names only the lines).
            edge = {"label": "band", "stroke": fill, "width": 0.5, "points": {"show": False}}
            edge["smcBand"] = True
            out += [dict(edge), dict(edge)]  # the bucket's max, then its min
        return (*out, *self.lines)

    def bands(self) -> list[dict]:
        """uPlot bands: fill between series 2k+1 (max) and 2k+2 (min)."""
        return [{"series": [2 * k + 1, 2 * k + 2], "fill": fill} for k, fill in enumerate(self._fills)]


def _data(t: np.ndarray, signals: list[Signal], decimated: bool, *, stairs: bool) -> tuple[np.ndarray, ...]:
    """A chart's data tuple in `_Chart.series` order (each band's max and min, then the lines). At
    full rate (not decimated) a chart of held values (the torque is held over each control period)
    is drawn as stairs: each sample twice, at its instant and just before the next, so that zooming
    in shows the steps a scope shows."""
    columns = [c for s in signals for c in (s[2], s[1])] + [s[0] for s in signals]
    if stairs and not decimated and len(t) >= 2:
        before_next = t[1:] - 1e-3 * np.diff(t)
        t = np.r_[np.column_stack([t[:-1], before_next]).ravel(), t[-1]]
        columns = [np.r_[np.repeat(c[:-1], 2), c[-1]] for c in columns]
    return (t, *(np.asarray(c).astype(np.float32) for c in columns))


def rgba(color: str, alpha: float) -> str:
    """#rrggbb and an opacity as a CSS rgba()."""
    r, g, b = (int(color[i : i + 2], 16) for i in (1, 3, 5))
    return f"rgba({r},{g},{b},{alpha:g})"


def _styles(names: tuple[str, ...]) -> str:
    """The line styles' key for a title, when several controllers share a chart."""
    words = {"smc": "SMC dashed", "usosmo": "USOSMO-SMC solid", "sta": "STA dotted"}
    return f"  ({', '.join(words[n] for n in names)})" if len(names) > 1 else ""


def _padded(columns: list[np.ndarray]) -> tuple[float, float] | None:
    """The y range that shows these series with 5 % of room (None if they are not finite)."""
    lo, hi = float(np.min([c.min() for c in columns])), float(np.max([c.max() for c in columns]))
    if not (np.isfinite(lo) and np.isfinite(hi)):
        return None
    pad = 0.05 * (hi - lo) or 1.0
    return (lo - pad, hi + pad)
