"""The Tune tab: each running controller's trade-off front, searched in the background, and loading
a front point's gains into the live run.

The search is `smc_core.tune.run_tune` (NSGA-II over beta, Gamma and rho, `tune.DEFAULT_RANGES`) at
the live run's other settings, on a worker process that ends with the page (`BackgroundJob`). The
picture of the fronts is redrawn after each generation, so that the fronts are seen to grow.
"""

from __future__ import annotations

import io
import logging
from typing import Any

import numpy as np
import viser

from smc_core import REGISTRY, ConfigError, RobotModel, SmcError
from smc_core.batch import METRIC_BY_LABEL, METRIC_LABELS
from smc_core.live import MODES as LIVE_MODES
from smc_core.metrics import METRICS as METRIC_INFO
from smc_core.sweep import PARAMETERS

from ..controls.panel import Controls
from ..text.numbers import readable
from .background import SearchTab

log = logging.getLogger(__name__)

BUDGET = (100, 2000)
"""Fewest and most candidates of a search from the page."""
DURATION = (2.5, 10.0)
"""Shortest and longest run of a candidate [s]."""
FIGURE_SIZE = (4.6, 3.9)  # [in] at 110 dpi: about the plot panel's width


class TuneTab(SearchTab):
    """Widgets of the Tune tab and its background search."""

    def __init__(self, server: viser.ViserServer, controls: Controls, model: RobotModel) -> None:
        from smc_core import tune

        super().__init__(server, controls, model, "tune")
        self._ranges = tune.ranges_from(tune.DEFAULT_RANGES)
        gui = server.gui
        tuned = ", ".join(f"{PARAMETERS[n].spec.symbol} {lo:g}–{hi:g}" for n, lo, hi in self._ranges)
        gui.add_markdown(
            f"_Searches {tuned} of the running controllers for the best trade-offs (NSGA-II); the "
            "plant, dt and the other gains are the live run's._"
        )
        labels = tuple(METRIC_BY_LABEL)
        self.x = gui.add_dropdown("Minimise (x)", labels, initial_value=METRIC_LABELS[tune.OBJECTIVES[0]])
        self.y = gui.add_dropdown("and (y)", labels, initial_value=METRIC_LABELS[tune.OBJECTIVES[1]])
        self.budget = gui.add_slider("Candidates", min=BUDGET[0], max=BUDGET[1], step=100, initial_value=400)
        self.duration = gui.add_number("Run length [s]", 4.0, min=DURATION[0], max=DURATION[1], step=0.5)
        self.run = gui.add_button("Run search", icon=viser.Icon.PLAYER_PLAY)
        self.cancel = gui.add_button("Cancel search", icon=viser.Icon.PLAYER_STOP, disabled=True)
        self.progress = gui.add_progress_bar(0.0, animated=False)
        self.image = gui.add_image(np.full((8, 8, 3), 255, dtype=np.uint8), visible=False)
        self.status = gui.add_markdown("_the star is each controller's point at the letter's gains_")
        self._report = ""
        """What the last finished search found (a loaded point's line stands above it)."""
        self._left_out: tuple[str, ...] = ()
        """The running laws a search leaves out (they use none of its gains)."""
        self._effects = ""
        """The real arm's effects in the searched plant, in words (the picture's title says them)."""
        self.point = gui.add_dropdown("Front point", ("–",), disabled=True)
        self.load = gui.add_button("Load front point into the live run", disabled=True)
        self.run.on_click(lambda _: self._run_clicked())
        self.cancel.on_click(lambda _: self._jobs.cancel.set())
        self.load.on_click(lambda _: self._load())

    def _run_clicked(self) -> None:
        self.start()

    def start(self) -> bool:
        """Start a search with the current widgets; False if one runs (or the widgets are refused)."""
        return self._jobs.start(self._prepare, self._work)

    def _prepare(self) -> tuple | None:
        import dataclasses

        from smc_core import tune

        try:
            duration, budget = float(self.duration.value), int(self.budget.value)
            if not DURATION[0] <= duration <= DURATION[1]:
                raise ConfigError(f"a candidate's run is {DURATION[0]:g} to {DURATION[1]:g} s")
            if not BUDGET[0] <= budget <= BUDGET[1]:
                raise ConfigError(f"a search from the page scores {BUDGET[0]} to {BUDGET[1]} candidates")
            objectives = (METRIC_BY_LABEL[self.x.value], METRIC_BY_LABEL[self.y.value])
            settings = self._controls.settings()
            # The computed-torque PD uses none of the searched gains (its own are ω_n and ζ): its
            # trials would all be one point, and its menu that point a hundred times.
            running = tuple(LIVE_MODES[settings.mode])
            controllers = tuple(c for c in running if not REGISTRY[c].law.computed_torque)
            if not controllers:
                raise ConfigError("the computed-torque PD uses none of β, Γ and ρ: pick a sliding-mode law")
            self._left_out = tuple(c for c in running if c not in controllers)
            self._effects = settings.config.arm.in_words()
            spec = tune.TuneSpec(
                controllers=controllers, ranges=self._ranges, objectives=objectives, budget=budget
            )
            base = dataclasses.replace(settings.config, duration=duration)
        except (SmcError, KeyError) as exc:
            text = str(exc) if isinstance(exc, SmcError) else "choose a metric from the menu"
            self.status.content = f"<span style='color:#c0392b'>⚠ {text}</span>"
            return None
        self.run.disabled = True
        self.cancel.disabled = False
        self.progress.value = 0.0
        names = " and ".join(REGISTRY[c].label for c in controllers)
        self.status.content = f"searching the {names} runs: {budget} candidates…"
        return base, spec

    def _work(self, base: Any, spec: Any, stop: Any) -> None:
        from smc_core.tune import run_tune

        result = None
        try:
            with self._jobs.pool(stop) as pool:
                result = run_tune(
                    base,
                    spec,
                    model=self.model,
                    executor=pool,
                    on_generation=lambda r, done, budget: self._show(r, done, budget, final=False),
                    cancel=self._jobs.cancel,
                )
            self._show(result, len(result.trials), spec.budget, final=True)
        except Exception as exc:  # report in the page; the server goes on
            if self._jobs.closed:  # its worker was ended with the page: nobody to tell
                return
            log.exception("tune")
            self.status.content = f"<span style='color:#c0392b'>⚠ the search failed: {exc}</span>"
        finally:
            if not self._jobs.closed:  # (a closed page's widgets are gone)
                self.run.disabled = False
                self.cancel.disabled = True

    def _show(self, result: Any, done: int, budget: int, *, final: bool) -> None:
        """The fronts so far: the picture, the menu of front points, the progress and the status."""
        from matplotlib.image import imread

        from smc_core.figures import front_figure
        from smc_core.tune_files import describe

        if self._jobs.closed:
            return
        png = front_figure(result, size=FIGURE_SIZE, effects=self._effects)
        image = (imread(io.BytesIO(png))[..., :3] * 255).astype(np.uint8)
        labels: dict[str, dict[str, float]] = {}
        spec = result.spec
        ux, uy = (METRIC_INFO[name].unit for name in spec.objectives)
        for c, front in result.fronts().items():
            for t in front:
                x, y = t.objective(spec)
                gains = ", ".join(f"{PARAMETERS[k].spec.symbol} {v:.3g}" for k, v in t.values.items())
                # (each score in its unit, as the chart's axes: the worst joint's)
                labels[f"{REGISTRY[c].label}: {readable(x)} {ux}, {readable(y)} {uy} ← {gains}"] = t.values
        self._points = labels
        with self._server.atomic():
            self.image.image = image
            self.image.visible = True
            self.progress.value = 100.0 * done / budget
            if labels:
                keep = self.point.value if self.point.value in labels else next(iter(labels))
                self.point.options = tuple(labels)
                self.point.value = keep
                self.point.disabled = self.load.disabled = False
            if final and not result.complete:
                self.status.content = (
                    f"cancelled after {done} of {budget} candidates; the fronts found so far"
                )
            elif final:
                self._report = "\n\n".join(_lead(describe(result)) + self._left_out_words())
                self.status.content = self._report
            else:
                self.status.content = f"{done} of {budget} candidates scored; the fronts so far"

    def _left_out_words(self) -> list[str]:
        return [f"{REGISTRY[c].label}: not searched (it uses none of β, Γ and ρ)" for c in self._left_out]


def _lead(lines: list[str]) -> list[str]:
    """The search's sentences with the one that matters first: how much of the SMC's front the
    USOSMO-SMC's dominates, then the other dominance shares, then each front."""
    first = [x for x in lines if x.startswith(f"{REGISTRY['usosmo'].label}'s front dominates")]
    shares = [x for x in lines if "front dominates" in x and x not in first]
    return first + shares + [x for x in lines if "front dominates" not in x]
