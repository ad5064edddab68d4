"""The live charts' definitions: which charts there are, their colours and line styles, their log
axes on fixed decades, and each chart's data (bands and means, or held steps) as uPlot takes them.
`app.charts.plots.Plots` draws them from snapshots."""

from __future__ import annotations

import dataclasses
import time
from typing import Any, NamedTuple

import numpy as np
from viser import _messages

from smc_core import REGISTRY

from ..server.page_script import page_script_html
from ..text.numbers import power

NAMES = {name: c.short for name, c in REGISTRY.items()}
DASH = {name: list(info.dash) if info.dash else None for name, info in REGISTRY.items()}
"""Line style per controller: SMC dashed, USOSMO-SMC solid, super-twisting dotted."""
SUBSCRIPTS = str.maketrans("0123456789", "₀₁₂₃₄₅₆₇₈₉")
FONT_PX = {False: 14, True: 20}
"""Tick, legend and title size [CSS px], normal and presenter view."""
PANEL_TEXT_PX = 17
"""The panels' text in presenter view [CSS px] (viser's markdown is 13 px)."""
ERROR_DECADES = (-9, 1)
"""The tracking-error axis, log₁₀ [rad]: 1 nrad to 10 rad (values outside are drawn at its edges)."""
ESTIMATE_DECADES = (-6, 3)
"""The observer-error axis, log₁₀ [rad/s²]."""
ASPECTS = (2.2, 2.9, 3.3, 3.6, 4.2, 4.8)
"""A chart's width over height when the panel shows 1, 2, ... 6 charts (presenter view, with more
than two: 2.6/3.6 of it): fewer charts are taller, so that two with a lesson's card above them fill
a 1280 × 720 page."""
S_DECADES = (-8, 1)
"""The sliding variable's axis, log₁₀ |s| [rad/s]: the SMC's band (δ + ρ)·dt ≈ 0.016 and the
USOSMO-SMC's ρ·dt ≈ 1e-4 both sit inside it."""
RETIRE_AFTER = 2.0
"""A replaced chart is removed this long after it was hidden (its last updates have left) [s]."""


class Retiring:
    """Charts taken off the page: hidden at once, removed RETIRE_AFTER later (an update already on
    its way to a chart removed at once makes the page report an error)."""

    def __init__(self) -> None:
        self._charts: list[tuple[float, Any]] = []  # (when hidden, chart)

    def retire(self, chart: Any) -> None:
        """Hide `chart` now; `remove_due` removes it later."""
        chart.visible = False
        self._charts.append((time.monotonic(), chart))

    def remove_due(self) -> None:
        """Remove the charts hidden longer than RETIRE_AFTER."""
        now = time.monotonic()
        while self._charts and now - self._charts[0][0] > RETIRE_AFTER:
            self._charts.pop(0)[1].remove()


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
    card: bool = False
    """A lesson's card stands above the charts: each is as tall as in the plain view (not taller in
    presenter view's wider panel), so that the step's first two stand beside it on the page."""


CHARTS = {
    "delta": "δ̂ against δ",
    "estimate": "observer error |δ − δ̂|",
    "tau": "torques τ",
    "tau_applied": "applied torque (real arm)",
    "error": "tracking error |e|",
    "s": "sliding variable |s|",
    "tau_ext": "external torque τ_ext",
    "velocity_error": "measured velocity's error (real arm)",
}
"""The charts a panel can show (their keys, as lessons name them, and the menu's words)."""


def decade_label(exponent: int) -> str:
    """10⁻⁶ for -6; 1 for 0; 10 for 1."""
    if exponent == 0:
        return "1"
    return "10" if exponent == 1 else power(exponent)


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
        out = np.log10(np.abs(values))
    # (ufuncs in place, not np.clip: its wrapper cost more than the logarithm of a window)
    return np.minimum(np.maximum(out, decades[0], out=out), decades[1], out=out)


ENDS_CHARS = 24
"""A live value with its band's ends, "−0.648 (−82.5…81.3) N m" [characters]."""


def legend_width(series: list[dict], px: int, *, live: bool, value_chars: int = 7) -> float:
    """About how wide a one-row legend of these series is [CSS px]: marker, label, and with live
    values room for `value_chars` characters each, "−123.4" by default (a glyph is ~0.6 em)."""
    per = 1.6 * px + (value_chars * 0.6 * px if live else 0.0)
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


Signal = tuple[Any, Any, Any]
"""One signal of a chart over the window's buckets: (mean, minimum, maximum)."""


def joint_signals(
    window: dict[str, np.ndarray] | None, key: str, joints: list[int], m: int, log10=None
) -> list[Signal]:
    """The signal `key` of each joint in `joints`: (mean, lo, hi) over the window's last `m`
    buckets, as log10 on `log10`'s decades if given; zeros where there is no window (a pinned run
    of a controller that is not running)."""
    if window is None:
        zero = np.zeros(m)
        return [(zero, zero, zero) for _ in joints]
    columns = [window[name][-m:] for name in (key, f"{key}_lo", f"{key}_hi")]  # (m, n) each
    if log10:  # (every joint at once: a logarithm per column cost ten times the arithmetic)
        columns = [log10_clipped(c, log10) for c in columns]
    mean, lo, hi = columns
    return [(mean[:, j], lo[:, j], hi[:, j]) for j in joints]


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
        unit: str = "",
        **style,
    ) -> None:
        line = {"label": label, "stroke": color, "width": width, **style}
        if alpha != 1.0:
            line["alpha"] = alpha
        if log10:  # the page script shows 10^value in this unit at the cursor (app/server/page_script.py)
            line.update(smcLog10=log10[0], smcFloor=log10[1][0], smcCeil=log10[1][1])
        elif unit:  # and a linear value in its unit, three digits, with a true minus sign
            line["smcUnit"] = unit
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


def send_data(handle: Any, data: tuple[np.ndarray, ...]) -> None:
    """`handle.data = data` for a uPlot chart, each array sent in its own dtype. viser's setter casts
    every array to float64 (its type hint) and copies it: that doubled the bytes of the float32
    series `_data` makes (x stays float64: its steps are microseconds apart at 20 s) and was the
    costliest part of an update. The page's uPlot draws a Float32Array as it draws a Float64Array.
    The arrays become the chart's (views are copied); a removed chart is sent nothing, as viser's
    setter refuses it."""
    impl = handle._impl
    if impl.removed:
        return
    data = tuple(a if a.flags.owndata and a.flags.c_contiguous else np.array(a) for a in data)
    impl.props.data = data  # (what the handle reads back, and what a page joining later is sent)
    impl.gui_api._websock_interface.queue_message(_messages.GuiUpdateMessage(impl.uuid, {"data": data}))


def rgba(color: str, alpha: float) -> str:
    """#rrggbb and an opacity as a CSS rgba()."""
    r, g, b = (int(color[i : i + 2], 16) for i in (1, 3, 5))
    return f"rgba({r},{g},{b},{alpha:g})"


def _styles(names: tuple[str, ...]) -> str:
    """The line styles' key for a title, when several controllers share a chart."""
    return f"  ({', '.join(REGISTRY[n].key for n in names)})" if len(names) > 1 else ""


def _padded(columns: list[np.ndarray]) -> tuple[float, float] | None:
    """The y range that shows these series with 5 % of room (None if they are not finite)."""
    lo, hi = float(np.min([c.min() for c in columns])), float(np.max([c.max() for c in columns]))
    if not (np.isfinite(lo) and np.isfinite(hi)):
        return None
    pad = 0.05 * (hi - lo) or 1.0
    return (lo - pad, hi + pad)
