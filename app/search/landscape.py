"""The Landscape tab: a gain sweep in the background, its map, and loading a point into the live run.

The sweep runs in a worker process (`background.BackgroundJob`: it ends with the page), one chunk
of variants at a time, so that the live run keeps its core and the progress bar moves. The map is
progressive: a coarse grid first (three points per axis: the ends and the middle), simulated in the
server's own process (its laws are loaded: no worker to wait for) while the worker starts, and drawn
as soon as it is done, its cells spanning the range; then the worker runs the other points, and the
full map replaces it.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import viser

from smc_core import REGISTRY, ConfigError, RobotModel, SmcError
from smc_core.batch import METRIC_BY_LABEL, METRIC_LABELS
from smc_core.live import MODES as LIVE_MODES
from smc_core.simulation import ControllerName
from smc_core.sweep import PARAMETERS, Sweep, apply, check_metric, grid, run_sweep, scalar

from ..controls.choices import SLIDERS
from ..controls.panel import Controls
from ..text.numbers import readable
from .background import SearchTab

log = logging.getLogger(__name__)

MAX_POINTS = 12  # per axis: at most 144 variants
DURATION = (2.5, 20.0)  # [s] shortest and longest run of a landscape

# Parameters that have a slider (so that a point can be loaded into the live run), with its range.
CHOICES = {p.name: p for p in SLIDERS if p.name in PARAMETERS}
LABELS = {name: PARAMETERS[name].spec.label for name in CHOICES}
"""What the menus show for each parameter: its symbol and unit ("π₂", "ρ [rad/s²]")."""
BY_LABEL = {label: name for name, label in LABELS.items()}
COARSE = 3
"""Points per axis of the first, coarse map."""
MAP_SIZE = (4.6, 3.5)  # [in] at 110 dpi: about the plot panel's width, type at ~14 px


class Landscape(SearchTab):
    """Widgets of the Landscape tab and its background job."""

    def __init__(self, server: viser.ViserServer, controls: Controls, model: RobotModel) -> None:
        super().__init__(server, controls, model, "landscape")
        gui = server.gui
        names = tuple(LABELS.values())
        self.x = gui.add_dropdown("x parameter", names, initial_value=LABELS["pi2"])
        self.x_lo = gui.add_number("x from", 10.0)
        self.x_hi = gui.add_number("x to", 300.0)
        self.x_n = gui.add_slider("x points", min=2, max=MAX_POINTS, step=1, initial_value=6)
        self.y = gui.add_dropdown("y parameter", ("none", *names), initial_value=LABELS["pi1"])
        self.y_lo = gui.add_number("y from", 2.0)
        self.y_hi = gui.add_number("y to", 40.0)
        self.y_n = gui.add_slider("y points", min=2, max=MAX_POINTS, step=1, initial_value=6)
        self.metric = gui.add_dropdown(
            "Metric", tuple(METRIC_BY_LABEL), initial_value=METRIC_LABELS["rms_error_joint"]
        )
        self.duration = gui.add_number("Run length [s]", 6.0, min=DURATION[0], max=DURATION[1], step=0.5)
        self.run = gui.add_button("Run landscape", icon=viser.Icon.PLAYER_PLAY)
        self.cancel = gui.add_button("Cancel landscape", icon=viser.Icon.PLAYER_STOP, disabled=True)
        self.progress = gui.add_progress_bar(0.0, animated=False)
        self._report = ""
        """What the last finished landscape showed (a loaded point's line stands above it)."""
        self.status = gui.add_markdown(
            "_gains, plant and dt are the live run's; the map shows the worst joint_"
        )
        # The map, its points and their button stand above the form once drawn (at 1280 x 720 the
        # map was below the fold, and scrolling to it hid the lesson's card).
        self.image = gui.add_image(np.full((8, 8, 3), 255, dtype=np.uint8), visible=False, order=-50.0)
        self.point = gui.add_dropdown("Point (best first)", ("–",), disabled=True, order=-49.0)
        self.load = gui.add_button("Load point into the live run", disabled=True, order=-48.0)
        self.x.on_update(lambda _: self._default_range(self.x, self.x_lo, self.x_hi))
        self.y.on_update(lambda _: self._y_changed())
        self.run.on_click(self._run_clicked)
        self.cancel.on_click(lambda _: self._jobs.cancel.set())
        self.load.on_click(lambda _: self._load())

    def _run_clicked(self, _: viser.GuiEvent) -> None:
        self.start()

    def _y_changed(self) -> None:
        """With y = none the y range means nothing: its inputs are disabled."""
        off = self.y.value == "none"
        for handle in (self.y_lo, self.y_hi, self.y_n):
            handle.disabled = off
        self._default_range(self.y, self.y_lo, self.y_hi)

    def _default_range(self, which, lo, hi) -> None:
        par = CHOICES.get(BY_LABEL.get(which.value, ""))
        if par is not None:
            lo.value, hi.value = max(par.spec.lo, par.spec.step), par.spec.hi

    def start(self) -> bool:
        """Start a sweep with the current widgets; False if one is already running."""
        return self._jobs.start(self._prepare, self._work)

    def _prepare(self) -> tuple | None:
        """The sweep the widgets ask for (base, variants, metric), or None (said in the status)."""
        try:
            counts = (int(self.x_n.value), int(self.y_n.value))
            duration = float(self.duration.value)
            if not all(2 <= n <= MAX_POINTS for n in counts):
                raise ConfigError(f"a landscape has 2 to {MAX_POINTS} points per axis")
            if not DURATION[0] <= duration <= DURATION[1]:
                raise ConfigError(f"a landscape's run length is {DURATION[0]:g} to {DURATION[1]:g} s")
            metric = METRIC_BY_LABEL.get(self.metric.value, self.metric.value)
            check_metric(metric)
            x, y = BY_LABEL[self.x.value], BY_LABEL.get(self.y.value)
            ranges = [(x, float(self.x_lo.value), float(self.x_hi.value), int(self.x_n.value))]
            if y is not None:
                if y == x:
                    raise SmcError("choose two different parameters (or y = none)")
                ranges.insert(0, (y, float(self.y_lo.value), float(self.y_hi.value), int(self.y_n.value)))
            variants = grid(ranges)
            settings = self._controls.settings()
            running = LIVE_MODES[settings.mode]  # the live run's controllers: the observer's if any
            controller: ControllerName = next((n for n in running if REGISTRY[n].uses_observer), running[-1])
            base = dataclasses.replace(settings.config, controller=controller, duration=duration)
            for corner in (variants[0], variants[-1]):
                apply(base, corner)  # a bad range (say a negative gain) is refused here, in words
        except SmcError as exc:
            self.status.content = f"<span style='color:#c0392b'>⚠ {exc}</span>"
            return None
        self.run.disabled = True
        self.cancel.disabled = False
        self.progress.value = 0.0
        self._controller = REGISTRY[controller].label
        self.status.content = f"running {len(variants)} variants of the {self._controller} run…"
        return base, variants, metric, ranges

    def _progress(self, started: float, done: int, total: int) -> None:
        """Move the bar and say how long the rest will take (from the pace so far)."""
        self.progress.value = 100.0 * done / total
        if 0 < done < total:
            left = (time.monotonic() - started) / done * (total - done)
            self.status.content = (
                f"{done} of {total} variants of the {self._controller} run · about {left:.0f} s left"
            )

    def _work(self, base, variants: list[dict[str, float]], metric: str, ranges: list, stop: Any) -> None:
        started = time.monotonic()
        coarse = _coarse(variants, ranges)
        rest = [v for v in variants if v not in coarse]
        rows: list[dict] = []
        try:
            with tempfile.TemporaryDirectory() as tmp, self._jobs.pool(stop) as pool:
                for phase, todo in enumerate((coarse, rest)):
                    if not todo:  # (a grid of at most 3 x 3 is its coarse grid)
                        continue
                    first = len(rows)

                    def tick(done: int, total: int, first: int = first) -> None:
                        self._progress(started, first + done, len(variants))

                    result = run_sweep(
                        base,
                        todo,
                        Path(tmp) / f"sweep{phase}.csv",
                        model=self.model,
                        executor=pool if phase else None,
                        # (one chunk for the coarse map; then chunks such that a cancel waits for one)
                        chunk_size=len(todo) if phase == 0 else max(1, math.ceil(len(todo) / 24)),
                        progress=tick,
                        cancel=self._jobs.cancel,
                    )
                    rows += result.rows
                    if not result.complete:
                        shown = " (the map shows the coarse grid)" if phase else ""
                        self.status.content = (
                            f"cancelled after {len(rows)} of {len(variants)} variants" + shown
                        )
                        return
                    so_far = Sweep(variants if phase else todo, rows, True)
                    self._draw(base, so_far, metric, tmp, done=len(rows), total=len(variants))
        except Exception as exc:  # report in the page; the server goes on
            if self._jobs.closed:  # its worker was ended with the page (a broken pool): nobody to tell
                return
            log.exception("landscape")
            self.status.content = f"<span style='color:#c0392b'>⚠ landscape failed: {exc}</span>"
        finally:
            if not self._jobs.closed:  # (a closed page's widgets are gone)
                self.progress.value = 100.0 * len(rows) / max(1, len(variants))
                self.run.disabled = False
                self.cancel.disabled = True

    def _draw(self, base, result: Sweep, metric: str, tmp: str, *, done: int, total: int) -> None:
        """The map of the rows so far, the points best first in the menu, and the status."""
        from matplotlib.image import imread

        from smc_core.figures import sweep_figure

        png = Path(tmp) / "sweep.png"
        names = list(result.variants[0])
        mark = {k: PARAMETERS[k].get(base) for k in names}
        final = done == total
        sweep_figure(
            result,
            "grid",
            metric,
            png,
            mark=mark,
            mark_label="the live run's point",
            title=f"{self._controller}, {base.duration:g} s runs"
            + ("" if final else f": coarse, {done} of {total} points"),
            size=MAP_SIZE,
        )
        image = (imread(png)[..., :3] * 255).astype(np.uint8)
        scored = sorted(
            ((scalar(r, metric), {k: r[k] for k in names}) for r in result.rows),
            key=lambda p: (math.isnan(p[0]), p[0]),
        )
        labels = {}
        for value, point in scored:
            text = ", ".join(f"{PARAMETERS[k].spec.symbol} = {v:.4g}" for k, v in point.items())
            labels[f"{text} → {'diverged' if math.isnan(value) else readable(value)}"] = point
        self._points = labels
        diverged = sum(1 for r in result.rows if r["diverged"])
        with self._server.atomic():
            self.image.image = image
            self.image.visible = True
            self.point.options = tuple(labels)
            self.point.value = next(iter(labels))
            self.point.disabled = False
            self.load.disabled = False
            if final:
                self.status.content = self._report = (
                    f"{self._controller} runs: {len(result.rows)} variants, {diverged} diverged; the star is "
                    "the live run's point. Pick a point and load it: the run so far is pinned and the "
                    "point's gains run again to the same instant, for a before and after."
                )
            else:
                self.status.content = (
                    f"coarse map ({done} of {total} variants, each cell spans its neighbours'); refining…"
                )


def _coarse(variants: list[dict[str, float]], ranges: list) -> list[dict[str, float]]:
    """The variants of the coarse grid: on each axis its ends and its middle point."""
    keep = []
    for name, _, _, n in ranges:
        values = sorted({v[name] for v in variants})
        keep.append({values[i] for i in sorted({0, (n - 1) // 2, n - 1})[:COARSE]})
    return [v for v in variants if all(v[r[0]] in k for r, k in zip(ranges, keep))]
