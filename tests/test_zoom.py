"""A page's drag-zoom: what its box may say, and the detail it gets (every step, or bands that fit)."""

from __future__ import annotations

import numpy as np

from app.zoom import DETAIL_POINTS, parse
from smc_core import SimConfig
from smc_core.live.windows import detail_window
from smc_core.simulation import Simulation


def test_a_zoom_box_holds_a_chart_and_a_range_or_nothing():
    """ "tau 6.78 6.8" is a zoom; empty, unknown charts, reversed, negative, non-finite, too long
    or extra words are none (the box is the page's: anything else is ignored, never an error)."""
    assert parse("tau 6.78 6.8") == ("tau", 6.78, 6.8)
    assert parse("s 0 0.02") == ("s", 0.0, 0.02)
    for text in ("", "tau", "pid 1 2", "tau 2 1", "tau -1 2", "tau nan 2", "tau 1 inf", "tau 0 30",
                 "tau 1 2 3", "tau 1e999 2", "tau x y", "x" * 10_000):  # fmt: skip
        assert parse(text) is None, text


def test_the_detail_is_every_control_step_of_the_range_up_to_its_bound(model):
    """20 ms at 1 ms is its 21 rows, equal to the log; 5 s is bands of the power of two of steps
    that keeps it within DETAIL_POINTS rows, each band holding its steps' extremes."""
    sim = Simulation(SimConfig(duration=6.0, dt=1e-3), model)
    sim.advance(6000)
    log, t = sim.log, sim.log.array("t")
    w = detail_window(log, 3.0, 3.02, 1e-3, DETAIL_POINTS)
    rows = (t >= 3.0 - 1e-9) & (t <= 3.02 + 1e-9)
    assert int(w["stride"]) == 1 and np.array_equal(w["t"], t[rows])
    assert np.array_equal(w["tau"], log.array("tau")[rows])
    wide = detail_window(log, 0.5, 5.5, 1e-3, DETAIL_POINTS)
    assert int(wide["stride"]) == 4 and len(wide["t"]) <= DETAIL_POINTS
    assert wide["tau_hi"].max() == log.array("tau")[(t >= 0.5 - 1e-9) & (t <= 5.5 + 1e-9)].max()
