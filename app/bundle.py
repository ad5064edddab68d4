"""Record: the current run as one download, a zip a student can study afterwards.

    settings.json     every setting (Load settings, or smc-sim run --config, reruns it)
    <controller>.csv  each running controller's log, the columns of smc-sim run
    metrics.json      its metrics over the run so far (as smc-sim run writes them)
    arms.viser        viser's recording of the arms as they moved (open it with viser's player)

The bundle is built from copies of the logs, on the caller's thread; nothing touches the run.
"""

from __future__ import annotations

import io
import json
import zipfile
from typing import TYPE_CHECKING

from smc_core.experiment import run_metrics
from smc_core.metrics import STEADY_STATE_FROM
from smc_core.settings_file import dumps

from .export_html import scene_recording

if TYPE_CHECKING:
    from .dashboard import Dashboard


def bundle(dash: Dashboard) -> bytes:
    """The zip of the run the dashboard shows now."""
    logs = dash.live.export_logs()
    if not logs or not all(len(log) for log in logs):
        raise ValueError("no run to record yet")
    model = dash.current_model.copy()  # a workspace of this thread's own
    files: dict[str, bytes] = {"settings.json": dumps(dash.settings_files.current()).encode()}
    metrics = {}
    runs = {}
    for log in logs:
        q = log.array("q")
        ee, ee_des = model.ee_positions(q), model.ee_positions(log.array("q_des"))
        files[f"{log.controller}.csv"] = log.to_csv_text(ee, ee_des).encode()
        metrics[log.controller] = run_metrics(
            log, ee, ee_des, uses_observer=log.has_estimate, metrics_from=STEADY_STATE_FROM
        )
        runs[log.controller] = {"t": log.array("t"), "q": q}
    files["metrics.json"] = (json.dumps(metrics, indent=1) + "\n").encode()
    recording = scene_recording(runs, model, page=False)
    assert isinstance(recording, bytes)
    files["arms.viser"] = recording
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", compression=zipfile.ZIP_DEFLATED) as z:
        for name, data in files.items():
            z.writestr(name, data)
    return out.getvalue()
