"""What a page receives of the charts: x in float64, the series in float32 (viser's own setter sent
every array as float64, twice the bytes), and nothing for a chart that was removed."""

from __future__ import annotations

import numpy as np
from waiting import wait_for
from wsclient import WsClient

from app.charts import send_data
from smc_core.live import Play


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
