"""What a page receives of the charts: x in float64, the series in float32 (viser's own setter sent
every array as float64, twice the bytes), and nothing for a chart that was removed."""

from __future__ import annotations

import numpy as np
from waiting import wait_for
from wsclient import WsClient

from app.charts.styles import ERROR_DECADES, ESTIMATE_DECADES, S_DECADES, PlotView, send_data
from smc_core.live import Pause, Pin, Play, Step, Unpin


def test_a_page_gets_float64_times_and_float32_series_and_a_removed_chart_gets_nothing(dash):
    view = dash.view
    dash.live.submit(Play())
    wait_for(lambda: view.phase.handle is not None and view.plots.handles, 30.0, "the charts")
    c = WsClient(f"ws://127.0.0.1:{dash.server.get_port()}")
    try:
        uuids = {h._impl.uuid: key for key, h in view.plots.handles.items()}
        uuids[view.phase.handle._impl.uuid] = "phase"

        def received() -> dict[str, list[str]]:
            got = {}
            for m in c.messages():
                if m.get("type") == "GuiUpdateMessage" and m.get("uuid") in uuids and "data" in m["updates"]:
                    got[uuids[m["uuid"]]] = [a["dtype"] for a in m["updates"]["data"]]
            return got

        got = wait_for(lambda: (lambda g: g if len(g) == len(uuids) else None)(received()), 20.0, "updates")
        for key, dtypes in got.items():
            assert dtypes[0] == "<f8" and len(dtypes) > 2 and set(dtypes[1:]) == {"<f4"}, (key, dtypes)
        handle = view.plots.handles["delta"]
        data = handle.data  # (the handle reads back what it sent)
        assert data[0].dtype == np.float64 and data[1].dtype == np.float32
    finally:
        c.close()
    gone = dash.server.gui.add_uplot(
        data=(np.arange(3.0), np.zeros(3)), series=({"label": "t"}, {"label": "y"})
    )
    gone.remove()
    send_data(gone, (np.arange(4.0), np.ones(4, dtype=np.float32)))
    assert len(gone._impl.props.data[0]) == 3


def _drawn(values: np.ndarray, decades: tuple[int, int] | None) -> np.ndarray:
    """What a chart draws of these values: themselves, or log10 |x| clipped to the axis's decades."""
    y = values if decades is None else np.clip(np.log10(np.abs(values) + 1e-300), *decades)
    return y.astype(np.float32)


def test_every_chart_draws_its_signals_buckets_as_bands_and_lines(dash):
    """Each chart shown draws, for each controller and joint in turn, its signal's bucket maxima and
    minima (the band) and means (the line), as log10 |x| on the log charts, the pinned runs' τ and
    error after the live ones: the same with every chart shown and with two (only the charts shown
    are computed)."""
    view = dash.view
    dash.live.submit(Pause())
    paused = wait_for(lambda: (s := dash.live.snapshot()).status == "paused" and s, 30.0, "paused")
    k = paused.runs[0].state.step
    dash.live.submit(Step(2500))  # (a decimated window: a bucket holds several steps)
    dash.live.submit(Pin())
    snap = wait_for(
        lambda: (
            (s := dash.live.snapshot()).runs[0].state.step == k + 2500
            and all(r.pinned is not None for r in s.runs)
            and s
        ),
        60.0,
        "2500 steps on, pinned",
    )
    windows = {r.name: r.window for r in snap.runs}
    obs = windows["usosmo"]
    each = list(windows.values())
    pins = [r.pinned for r in snap.runs]
    m = min(len(w["t"]) for w in each)
    n = obs["delta"].shape[1]
    # chart -> its signals, in order: (window, signal, log decades or None)
    expected = {
        "delta": [(obs, name, None) for _ in range(n) for name in ("delta", "delta_hat")],
        "estimate": [(obs, "estimation_error", ESTIMATE_DECADES)] * n,
        "tau": [(w, "tau", None) for w in each + pins for _ in range(n)],
        "error": [(w, "error", ERROR_DECADES) for w in each + pins for _ in range(n)],
        "s": [(w, "abs_s", S_DECADES) for w in each for _ in range(n)],
        "tau_ext": [(w, "tau_ext", None) for w in each for _ in range(n)],
        "tau_applied": [(w, "tau_applied", None) for w in each for _ in range(n)],
        "velocity_error": [(w, "velocity_error", S_DECADES) for w in each for _ in range(n)],
    }
    assert set(expected) == set(view.options.chart_boxes)
    try:
        for shown in (tuple(expected), ("error", "s")):
            view.options.show_charts(shown)
            wait_for(lambda shown=shown: set(view.plots.handles) == set(shown), 30.0, f"the charts {shown}")
            view.plots.update(snap)  # (the run is paused: the render thread draws this snapshot too)
            for key in shown:
                signals = expected[key]
                data = view.plots.handles[key].data
                assert len(data) == 1 + 3 * len(signals), key
                np.testing.assert_array_equal(data[0], obs["t"][-m:])
                bands, lines = data[1 : 1 + 2 * len(signals)], data[1 + 2 * len(signals) :]
                for i, (window, name, decades) in enumerate(signals):
                    j = i // 2 if key == "delta" else i % n
                    for got, column in ((bands[2 * i], "_hi"), (bands[2 * i + 1], "_lo"), (lines[i], "")):
                        want = _drawn(window[name + column][-m:, j], decades)
                        np.testing.assert_allclose(got, want, 1e-6, 1e-6, f"{key} signal {i}{column}")
    finally:
        dash.live.submit(Unpin())
        view.options.show_charts(PlotView().charts)
