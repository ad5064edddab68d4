"""The Landscape tab: a gain sweep in the background, its map, and loading a point into the live run.

The sweep runs in a separate process (spawned, so the server's threads are not forked), one chunk
of variants at a time, so that the live run keeps its core and the progress bar moves. A page's
landscape ends with its page: `close` ends the worker process at once (mid-chunk), waits for it, and
refuses a Run that arrives afterwards (a click can be delivered while the page is closing).
"""

from __future__ import annotations

import dataclasses
import logging
import math
import multiprocessing
import tempfile
import threading
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import viser

from smc_core import REGISTRY, ConfigError, RobotModel, SmcError
from smc_core.batch import METRIC_LABELS, METRIC_NAMES
from smc_core.live import MODES as LIVE_MODES
from smc_core.simulation import ControllerName
from smc_core.sweep import PARAMETERS, apply, check_metric, grid, run_sweep, scalar
from smc_core.workers import exit_with_parent

from .choices import SLIDERS
from .controls import Controls
from .part import Part

log = logging.getLogger(__name__)

MAX_POINTS = 12  # per axis: at most 144 variants
DURATION = (2.5, 20.0)  # [s] shortest and longest run of a landscape

# Parameters that have a slider (so that a point can be loaded into the live run), with its range.
CHOICES = {p.name: p for p in SLIDERS if p.name in PARAMETERS}
LABELS = {name: PARAMETERS[name].spec.label for name in CHOICES}
"""What the menus show for each parameter: its symbol and unit ("π₂", "ρ [rad/s²]")."""
BY_LABEL = {label: name for name, label in LABELS.items()}
METRICS = {METRIC_LABELS[m]: m for m in METRIC_NAMES}
_SPAWN = multiprocessing.get_context("spawn")  # (the server's threads are not forked)
MAP_SIZE = (4.6, 3.5)  # [in] at 110 dpi: about the plot panel's width, type at ~14 px


class Landscape(Part):
    """Widgets of the Landscape tab and its background job."""

    def __init__(self, server: viser.ViserServer, controls: Controls, model: RobotModel) -> None:
        self._server = server
        self._controls = controls
        self.model = model
        """The arm the sweep runs on (the dashboard replaces it when the robot changes)."""
        self._lock = threading.Lock()
        self._job: threading.Thread | None = None
        self._cancel = threading.Event()
        self._closed = False
        self._stop_workers: Any = None  # the running job's multiprocessing Event: its workers end
        self._points: dict[str, dict[str, float]] = {}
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
            "Metric", tuple(METRICS), initial_value=METRIC_LABELS["rms_error_joint"]
        )
        self.duration = gui.add_number("Run length [s]", 6.0, min=DURATION[0], max=DURATION[1], step=0.5)
        self.run = gui.add_button("Run landscape", icon=viser.Icon.PLAYER_PLAY)
        self.cancel = gui.add_button("Cancel landscape", icon=viser.Icon.PLAYER_STOP, disabled=True)
        self.progress = gui.add_progress_bar(0.0, animated=False)
        self.status = gui.add_markdown(
            "_gains, plant and dt are the live run's; the map shows the worst joint_"
        )
        self.image = gui.add_image(np.full((8, 8, 3), 255, dtype=np.uint8), visible=False)
        self.point = gui.add_dropdown("Point (best first)", ("–",), disabled=True)
        self.load = gui.add_button("Load point into the live run", disabled=True)
        self.x.on_update(lambda _: self._default_range(self.x, self.x_lo, self.x_hi))
        self.y.on_update(lambda _: self._y_changed())
        self.run.on_click(self._run_clicked)
        self.cancel.on_click(lambda _: self._cancel.set())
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
        with self._lock:
            if self._closed or (self._job is not None and self._job.is_alive()):
                return False
            try:
                counts = (int(self.x_n.value), int(self.y_n.value))
                duration = float(self.duration.value)
                if not all(2 <= n <= MAX_POINTS for n in counts):
                    raise ConfigError(f"a landscape has 2 to {MAX_POINTS} points per axis")
                if not DURATION[0] <= duration <= DURATION[1]:
                    raise ConfigError(f"a landscape's run length is {DURATION[0]:g} to {DURATION[1]:g} s")
                metric = METRICS.get(self.metric.value, self.metric.value)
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
                controller: ControllerName = next(
                    (n for n in running if REGISTRY[n].uses_observer), running[-1]
                )
                base = dataclasses.replace(settings.config, controller=controller, duration=duration)
                for corner in (variants[0], variants[-1]):
                    apply(base, corner)  # a bad range (say a negative gain) is refused here, in words
            except SmcError as exc:
                self.status.content = f"<span style='color:#c0392b'>⚠ {exc}</span>"
                return False
            self.run.disabled = True
            self.cancel.disabled = False
            self._cancel.clear()
            self.progress.value = 0.0
            self._controller = REGISTRY[controller].label
            self._stop_workers = _SPAWN.Event()
            self.status.content = f"running {len(variants)} variants of the {self._controller} run…"
            self._job = threading.Thread(
                target=self._work,
                args=(base, variants, metric, self._stop_workers),
                name="landscape",
                daemon=True,
            )
            self._job.start()
            return True

    def close(self) -> None:
        """End a running landscape, its worker process at once, and wait for it (the page or the
        dashboard is closing); no landscape starts afterwards."""
        with self._lock:
            self._closed = True
            self._cancel.set()
            if self._stop_workers is not None:
                self._stop_workers.set()
        self.wait(10.0)

    def wait(self, timeout: float | None = None) -> None:
        """Block until the current sweep (if any) ends."""
        job = self._job
        if job is not None:
            job.join(timeout)

    def _progress(self, started: float, done: int, total: int) -> None:
        """Move the bar and say how long the rest will take (from the pace so far)."""
        self.progress.value = 100.0 * done / total
        if 0 < done < total:
            left = (time.monotonic() - started) / done * (total - done)
            self.status.content = (
                f"{done} of {total} variants of the {self._controller} run · about {left:.0f} s left"
            )

    def _work(self, base, variants: list[dict[str, float]], metric: str, stop: Any) -> None:
        started = time.monotonic()
        try:
            with (
                tempfile.TemporaryDirectory() as tmp,
                ProcessPoolExecutor(
                    max_workers=1, mp_context=_SPAWN, initializer=exit_with_parent, initargs=(stop,)
                ) as pool,
            ):
                chunk = max(1, math.ceil(len(variants) / 24))  # a cancel waits for one chunk at most
                result = run_sweep(
                    base,
                    variants,
                    Path(tmp) / "sweep.csv",
                    model=self.model,
                    executor=pool,
                    chunk_size=chunk,
                    progress=lambda done, total: self._progress(started, done, total),
                    cancel=self._cancel,
                )
                if not result.complete:
                    self.status.content = f"cancelled after {len(result.rows)} of {len(variants)} variants"
                    return
                from matplotlib.image import imread

                from smc_core.figures import sweep_figure

                png = Path(tmp) / "sweep.png"
                mark = {k: PARAMETERS[k].get(base) for k in variants[0]}
                sweep_figure(
                    result,
                    "grid",
                    metric,
                    png,
                    mark=mark,
                    mark_label="the live run's point",
                    title=f"{self._controller}, {base.duration:g} s runs",
                    size=MAP_SIZE,
                )
                image = (imread(png)[..., :3] * 255).astype(np.uint8)
            scored = sorted(
                ((scalar(r, metric), {k: r[k] for k in variants[0]}) for r in result.rows),
                key=lambda p: (math.isnan(p[0]), p[0]),
            )
            labels = {}
            for value, point in scored:
                text = ", ".join(f"{PARAMETERS[k].spec.symbol} = {v:.4g}" for k, v in point.items())
                labels[f"{text} → {'diverged' if math.isnan(value) else f'{value:.3g}'}"] = point
            self._points = labels
            diverged = sum(1 for r in result.rows if r["diverged"])
            with self._server.atomic():
                self.image.image = image
                self.image.visible = True
                self.point.options = tuple(labels)
                self.point.value = next(iter(labels))
                self.point.disabled = False
                self.load.disabled = False
                self.status.content = (
                    f"{self._controller} runs: {len(result.rows)} variants, {diverged} diverged; the star is "
                    "the live run's point. Pick a point and load it."
                )
        except Exception as exc:  # report in the page; the server goes on
            if self._closed:  # its worker was ended with the page (a broken pool): nobody to tell
                return
            log.exception("landscape")
            self.status.content = f"<span style='color:#c0392b'>⚠ landscape failed: {exc}</span>"
        finally:
            if not self._closed:  # (a closed page's widgets are gone)
                self.progress.value = 100.0
                self.run.disabled = False
                self.cancel.disabled = True

    def _load(self) -> None:
        point = self._points.get(self.point.value)
        if point is None:
            return
        values = self._controls.values()
        for name, value in point.items():  # (within the sliders' ranges, which show it)
            spec = CHOICES[name].spec
            values[name] = float(min(max(value, spec.lo), spec.hi))
        self._controls.load(values)  # one submission of both gains, as a preset's

    def robot_changed(self, model: RobotModel) -> None:
        self.model = model.copy()
