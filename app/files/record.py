"""Record: the current run as one download, a zip a student can study afterwards.

    settings.json     every setting (Load settings, or smc-sim run --config, reruns it)
    <controller>.csv  each running controller's log, the columns of smc-sim run
    metrics.json      its metrics over the run so far (as smc-sim run writes them)
    arms.viser        viser's recording of the arms as they moved (open it with viser's player)

The bundle is built from copies of the logs in the export worker process (`exports`): its CSV text,
metrics and the arms' recording (a viser server and the arm's meshes of its own) take a second or
two of CPU and some 100 MB, which stay out of the server's interpreter and memory.
"""

from __future__ import annotations

import io
import json
import zipfile
from typing import TYPE_CHECKING

from smc_core import RobotModel, RunLog
from smc_core.experiment import run_metrics
from smc_core.metrics import STEADY_STATE_FROM
from smc_core.settings_file import dumps

from . import worker as exports

if TYPE_CHECKING:
    from ..view_api import ViewApi


def bundle(view: ViewApi) -> bytes:
    """The zip of the run the view shows now (built in the export worker)."""
    logs = view.live.export_logs()
    if not logs or not all(len(log) for log in logs):
        raise ValueError("no run to record yet")
    model = view.current_model
    arm = (str(model.path), model.ee_frame, dict(model.lock))
    return exports.build(build, dumps(view.settings_files.current()), logs, arm)


def build(settings: str, logs: list[RunLog], arm: tuple[str, str, dict[str, float]]) -> bytes:
    """The zip of these logs, run with `settings` (its text) on `arm` (URDF path, end-effector
    frame, locked joints)."""
    from .export_html import scene_recording

    path, ee_frame, lock = arm
    model = RobotModel(path, ee_frame=ee_frame, lock=lock)
    files: dict[str, bytes] = {"settings.json": settings.encode()}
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
