"""The phase plane: e against ė per joint, with the sliding line s = 0 and the boundary layer.

Why a uPlot chart: the trail must be live (5 Hz) on every page, beside the other charts, and
uPlot is what viser streams. uPlot wants an ascending x, so the points of all trails are sorted by
e and each series holds its own points with nan elsewhere (drawn as points, never joined): a
scatter. A fading trail is two series per controller (older states fainter), plus the current
state as a large point. The sliding line and the band are series joined across the gaps.

Scales: "symlog" maps e and ė through asinh with a linear core of 1 µrad (ė: β µrad/s), so that the
reaching phase (~0.1 rad) and the sliding regime (~1e-6 rad) show on one chart, every decade
labelled; with the core of ė β times that of e, the sliding line ė = -β e is the diagonal. The
linear scales zoom on one range of e (and β times it of ė).
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
import viser

from smc_core import REGISTRY, RobotModel
from smc_core.live import LiveSnapshot

from ..part import Frame, Part
from ..text.numbers import power
from .styles import FONT_PX, Retiring, rgba, send_data

CORE = 1e-6
"""The linear core of the symlog scale [rad]."""
SCALES = {
    "symlog, 1 µrad to 0.3 rad": ("symlog", 0.3),
    "linear ±0.3 rad (reaching)": ("linear", 0.3),
    "linear ±0.03 rad": ("linear", 0.03),
    "linear ±3 mrad": ("linear", 3e-3),
    "linear ±0.3 mrad": ("linear", 3e-4),
    "linear ±30 µrad (sliding)": ("linear", 3e-5),
}
"""The choices of the Scale menu: the kind and the half-range of e [rad]."""
AGES = (0.2, 0.8)
"""Opacity of the older and the newer half of the trail."""
BAND_POINTS = 24


class Scale(NamedTuple):
    kind: str
    half: float
    """Half-range of e [rad]; ė's is beta times it."""
    beta: float

    def x(self, e: np.ndarray) -> np.ndarray:
        """e [rad] to the chart's x in [-1, 1] (values beyond drawn at the edge)."""
        return self._map(np.asarray(e, dtype=float), CORE, self.half)

    def y(self, e_dot: np.ndarray) -> np.ndarray:
        return self._map(np.asarray(e_dot, dtype=float), CORE * self.beta, self.half * self.beta)

    def _map(self, v: np.ndarray, core: float, half: float) -> np.ndarray:
        out = np.arcsinh(v / core) / math.asinh(half / core) if self.kind == "symlog" else v / half
        return np.clip(out, -1.02, 1.02)

    def ticks(self, unit_scale: float, unit: str) -> tuple[list[float], list[str]]:
        """Tick positions in [-1, 1] and their labels, for e (unit_scale 1) or ė (beta)."""
        half = self.half * unit_scale
        if self.kind == "symlog":
            top = math.floor(math.log10(half))
            # Every other decade down to 10 cores (closer to 0 the labels would overlap).
            decades = sorted(range(top, round(math.log10(10 * CORE * unit_scale)) - 1, -2))
            values = [-(10.0**d) for d in reversed(decades)] + [0.0] + [10.0**d for d in decades]
            pos = [float(self._map(np.array(v), CORE * unit_scale, half)) for v in values]
            labels = [_decade(v) for v in values]
            return pos, labels
        step = half / 2
        values = [-2 * step, -step, 0.0, step, 2 * step]
        return [v / half for v in values], [f"{v:.3g}".replace("-", "−") for v in values]


def _decade(v: float) -> str:
    if v == 0:
        return "0"
    exponent = round(math.log10(abs(v)))
    sign = "−" if v < 0 else ""
    if exponent == 0:
        return f"{sign}1"
    return f"{sign}{power(exponent)}"


def band_line(scale: Scale, offset: float) -> tuple[np.ndarray, np.ndarray]:
    """The line ė = −β e + offset (a side of the boundary layer, s = ±φ_b) as (x, y) on the chart,
    only where it is inside the frame: clipped there, not clamped to run along its edge. Along e
    it enters the frame where ė = β·half and leaves it where ė = −β·half (ė falls as e grows)."""
    half, beta = scale.half, scale.beta
    lo, hi = max(-half, -half + offset / beta), min(half, half + offset / beta)
    if not lo < hi:  # (wider than the frame: nothing of it is in view)
        return np.zeros(0), np.zeros(0)
    ends = scale.x(np.array([lo, hi]))
    u = np.linspace(float(ends[0]), float(ends[1]), BAND_POINTS)  # evenly along the chart's x
    e = CORE * np.sinh(u * math.asinh(half / CORE)) if scale.kind == "symlog" else u * half
    return scale.x(e), scale.y(-beta * e + offset)


def scatter(
    trails: list[tuple[np.ndarray, np.ndarray]], lines: list[tuple[np.ndarray, np.ndarray]]
) -> tuple[np.ndarray, list[np.ndarray]]:
    """One x array for scatter series (`trails`, each (x, y)) and joined lines (`lines`): x sorted
    and strictly ascending, each series its own values at its own points and nan elsewhere."""
    groups = [*trails, *lines]
    xs = np.concatenate([g[0] for g in groups]) if groups else np.zeros(0)
    owner = np.concatenate([np.full(len(g[0]), i) for i, g in enumerate(groups)]) if groups else np.zeros(0)
    ys = np.concatenate([g[1] for g in groups]) if groups else np.zeros(0)
    order = np.argsort(xs, kind="stable")
    x = xs[order] + np.arange(len(xs)) * 1e-9  # ties apart: uPlot needs a strictly ascending x
    series = []
    for i in range(len(groups)):
        column = np.full(len(x), np.nan)
        mine = owner[order] == i
        column[mine] = ys[order][mine]
        series.append(column)
    return x, series


class PhasePlane(Part):
    """The Phase plane tab: a joint, a scale and the chart, drawn from snapshots."""

    def __init__(self, server: viser.ViserServer, container, presenter: bool = False) -> None:
        self._server = server
        self._container = container
        gui = server.gui
        with container:
            self.joint = gui.add_dropdown("Phase joint", ("1",), initial_value="1", hint="whose e, ė to draw")
            self.scale = gui.add_dropdown(
                "Phase scale",
                tuple(SCALES),
                initial_value=next(iter(SCALES)),
                hint="symlog shows reaching and sliding at once; the linear ones zoom in",
            )
            self.note = gui.add_markdown("_the phase plane appears once the run starts_")
            self.key = gui.add_html("")
        self.handle: viser.GuiUplotHandle | None = None
        self._retired = Retiring()
        self._layout: tuple | None = None
        self.presenter = presenter
        self.stale = True
        self.joint.on_update(lambda _: self._mark())
        self.scale.on_update(lambda _: self._mark())

    def _mark(self) -> None:
        self.stale = True

    def set_joints(self, n: int) -> None:
        self.joint.options = tuple(str(j + 1) for j in range(n))
        self.joint.value = "1"

    def _build(self, layout: tuple) -> None:
        names, scale, band, presenter, joint = layout
        px = FONT_PX[presenter]
        font = f"{px}px Inter, system-ui, sans-serif"
        series: list[dict] = [{"label": "e"}]
        for name in names:
            color = REGISTRY[name].color
            for i, alpha in enumerate(AGES):
                series.append(
                    {
                        "label": f"{REGISTRY[name].short}" if i == len(AGES) - 1 else "",
                        "stroke": "rgba(0,0,0,0)",
                        "points": {"show": True, "size": 4 + 2 * i, "stroke": rgba(color, alpha),
                                   "fill": rgba(color, alpha), "width": 0.5},
                    }
                )  # fmt: skip
            series.append(
                {
                    "label": "",
                    "stroke": "rgba(0,0,0,0)",
                    "points": {"show": True, "size": 14, "stroke": "#111", "fill": color, "width": 2},
                }
            )
        series.append(
            {"label": "s = 0", "stroke": "#333", "width": 2, "spanGaps": True, "points": {"show": False}}
        )
        if band:
            for _ in (1, -1):
                series.append(
                    {"label": "", "stroke": "#888", "width": 1.5, "dash": [5, 4], "spanGaps": True,
                     "points": {"show": False}}
                )  # fmt: skip
        xs, xl = scale.ticks(1.0, "rad")
        ys, yl = scale.ticks(scale.beta, "rad/s")
        size = round(4.4 * px)
        axes = (
            {"label": "e = φ − φ_d [rad]", "splits": xs, "values": xl, "font": font, "labelFont": font,
             "size": round(2.2 * px), "labelSize": round(1.6 * px)},
            {"label": "ė [rad/s]", "splits": ys, "values": yl, "font": font, "labelFont": font,
             "size": size, "labelSize": round(1.6 * px)},
        )  # fmt: skip
        title = f"Phase plane of joint {joint + 1}: e, ė and the sliding line s = 0" + (
            " (dashed: s = ±φ_b)" if band else ""
        )
        dots = " ".join(
            f"<span style='color:{REGISTRY[n].color}'>●</span>&nbsp;{REGISTRY[n].label}" for n in names
        )
        self.key.content = (
            f"<div style='font-size:{px}px;line-height:1.4'>{dots} · the large dot is now, fainter dots "
            "are older (the plot window); the line is s = ė + β e = 0</div>"
        )
        options: dict[str, Any] = dict(
            data=(np.zeros(2),) * len(series),
            series=tuple(series),
            title=title,
            scales={
                "x": {"time": False, "auto": False, "range": [-1.05, 1.05]},
                "y": {"auto": False, "range": [-1.05, 1.05]},
            },
            axes=axes,
            legend={"show": False},
            cursor={"show": False},
            aspect=1.3,  # (with a lesson's card above it, the e axis stays on a 1280 × 720 page)
            padding=(px // 2 + 2, 16, 0, 0),
        )
        if self.handle is not None:  # (hidden now, removed a moment later)
            self._retired.retire(self.handle)
        with self._server.atomic(), self._container:
            self.handle = self._server.gui.add_uplot(**options)

    def update(self, snap: LiveSnapshot) -> None:
        """Draw the snapshot's trails for the chosen joint."""
        self._retired.remove_due()
        runs = [r for r in snap.runs if len(r.phase.get("t", ())) >= 1]
        if not runs:  # (nothing to draw yet: the next snapshot brings a plot pass anyway)
            self.stale = False
            return
        n = runs[0].phase["e"].shape[1]
        if len(self.joint.options) != n:
            self.set_joints(n)
        j = min(int(self.joint.value) - 1, n - 1)
        kind, half = SCALES[self.scale.value]
        g = snap.settings.config.smc
        beta = float(np.broadcast_to(np.asarray(g.beta, dtype=float), (n,))[j])
        width = float(np.broadcast_to(np.asarray(g.boundary_layer, dtype=float), (n,))[j])
        scale = Scale(kind, half, beta)
        names = tuple(r.name for r in runs)
        layout = (names, scale, width > 0, self.presenter, j)
        if layout != self._layout:
            self._build(layout)
            self._layout = layout
            self.note.visible = False
        self.stale = False
        trails = []
        for r in runs:
            x, y = scale.x(r.phase["e"][:, j]), scale.y(r.phase["e_dot"][:, j])
            cuts = np.array_split(np.arange(len(x)), len(AGES))
            trails += [(x[c], y[c]) for c in cuts]
            trails.append((x[-1:], y[-1:]))
        edge = np.array([-half, half])
        lines = [(scale.x(edge), scale.y(-beta * edge))]
        if width > 0:
            lines += [band_line(scale, width), band_line(scale, -width)]
        x, series = scatter(trails, lines)
        assert self.handle is not None
        # (x stays float64: its ties are 1e-9 apart; the values are sent as float32, half the bytes)
        send_data(self.handle, (x, *(np.asarray(y, dtype=np.float32) for y in series)))

    def draw(self, frame: Frame) -> None:
        if frame.snap is not None and frame.plot:
            self.update(frame.snap)

    def robot_changed(self, model: RobotModel) -> None:
        self.set_joints(model.n)

    def set_presenter(self, on: bool) -> None:
        self.presenter, self.stale = on, True
