"""One self-contained HTML page of a finished run, for a course website: `smc-sim export-html DIR`.

DIR is an `smc-sim run` output folder. The page holds viser's playback of the arms moving as the
run's CSVs logged them (one arm per controller, side by side as in the dashboard; viser's scene
serializer and its `as_html`, which embeds the viewer itself), followed by the run's plots drawn
with matplotlib. It opens from disk in a browser, without Python or a server.
"""

from __future__ import annotations

import base64
import contextlib
import csv
import html
import io
import json
from pathlib import Path

import numpy as np

from smc_core import REGISTRY, ModelError, RobotModel
from smc_core.errors import ConfigError
from smc_core.log import CSV_BLOCKS, RunLog
from smc_core.user_files import read_text

FPS = 25
"""Frames per second of the arms' playback."""
MAX_JSON_BYTES = 1_000_000
"""Largest metrics.json read [bytes]."""
MAX_CSV_BYTES = 400_000_000
"""Largest run CSV read [bytes] (the longest run, 2·10⁶ steps, writes about this much)."""
PLAYBACK_ASPECT = 1.7
"""The playback frame's width over height, for framing the camera (the page's frame is 100 % of a
page at most 1200 px wide by 70 % of the window's height)."""


def read_run(folder: Path) -> dict[str, dict[str, np.ndarray]]:
    """Each controller's t and q from the folder's CSVs (the controllers metrics.json lists); one
    ConfigError naming the file for anything missing, not a regular file, too large or malformed."""
    try:
        metrics = json.loads(read_text(folder / "metrics.json", MAX_JSON_BYTES, "run folder's"))
    except ValueError as exc:  # (a ConfigError is a ValueError too: said as it is)
        if isinstance(exc, ConfigError):
            raise ConfigError(f"{folder} is not an smc-sim run folder ({exc})") from None
        raise ConfigError(f"{folder} is not an smc-sim run folder (metrics.json: {exc})") from None
    if not isinstance(metrics, dict):
        raise ConfigError(f"{folder}: metrics.json does not list the run's controllers")
    out = {}
    for name in metrics:
        if name not in REGISTRY:
            continue
        header, values = _csv(folder / f"{name}.csv")
        q = [i for i, c in enumerate(header) if c.startswith("q") and c[1:].isdigit()]
        if "t" not in header or not q:
            raise ConfigError(f"{folder / (name + '.csv')}: no t and q columns")
        t = values[:, header.index("t")]
        if len(t) < 2 or not np.all(np.diff(t) > 0):
            raise ConfigError(f"{folder / (name + '.csv')}: needs two or more rows of increasing t")
        out[name] = {"t": t, "q": values[:, q]}
    if not out:
        raise ConfigError(f"{folder}: no controller's CSV to draw")
    return out


def _csv(path: Path) -> tuple[list[str], np.ndarray]:
    """A run CSV's header and its rows as numbers (an empty cell is nan); ConfigError, naming the
    file and the row, for text in a number's place or a row of another length."""
    text = read_text(path, MAX_CSV_BYTES, "run CSV")
    rows = list(csv.reader(io.StringIO(text)))
    if not rows:
        raise ConfigError(f"{path}: empty")
    header, body = rows[0], [r for r in rows[1:] if r]
    values = np.empty((len(body), len(header)))
    for k, row in enumerate(body):
        if len(row) != len(header):
            raise ConfigError(f"{path}: row {k + 2} has {len(row)} cells, the header {len(header)}")
        try:
            values[k] = [float(x) if x else np.nan for x in row]
        except ValueError:
            raise ConfigError(f"{path}: row {k + 2} holds text where numbers go") from None
    return header, values


def scene_recording(runs: dict[str, dict[str, np.ndarray]], model: RobotModel, *, page: bool) -> bytes | str:
    """The arms moving as `runs` ({controller: {"t", "q"}}) logged them, recorded with viser's scene
    serializer at FPS frames per second on a server of its own: the .viser file, or with `page`
    its HTML page (viser's `as_html`; a serializer gives one or the other)."""
    from ..scene.arms import load_urdf

    n = next(iter(runs.values()))["q"].shape[1]
    if n != model.n:
        raise ModelError(f"the run has {n} joints, the arm {model.n}: pass the run's --robot or --urdf")
    drawing = load_urdf(model.path)
    # The server only records (nothing connects): viser's banner and its address would mislead.
    with contextlib.redirect_stdout(io.StringIO()):
        return _record(runs, model, drawing, page=page)


def _record(runs, model: RobotModel, drawing, *, page: bool) -> bytes | str:
    import viser
    from viser.extras import ViserUrdf

    from ..scene.arms import SIDES, TITLES, arm_layout, camera_pose

    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        server.scene.set_up_direction("+z")
        server.scene.configure_default_lights(cast_shadow=False)
        t_any = next(iter(runs.values()))["t"]
        path = model.ee_positions(next(iter(runs.values()))["q"][:: max(1, len(t_any) // 400)])
        _, spacing, height = arm_layout(path)
        server.scene.add_grid("/grid", width=4.0, height=4.0, cell_size=0.1, section_size=0.5)
        arms = {}
        for name in runs:
            server.scene.add_frame(f"/{name}", show_axes=False, position=(0.0, SIDES[name] * spacing, 0.0))
            arms[name] = ViserUrdf(server, drawing, root_node_name=f"/{name}")
            server.scene.add_label(f"/{name}/title", TITLES[name], position=(0.0, 0.0, height))
            server.scene.add_spline_catmull_rom(
                f"/{name}/path", points=path, color=(60, 60, 60), thickness=0.006
            )
        # Framed as the dashboard frames its arms, for the page's frame (about 16:9, viser's 75° view).
        position, look_at = camera_pose(path, PLAYBACK_ASPECT, np.radians(75.0), tuple(runs))
        server.initial_camera.position = position
        server.initial_camera.look_at = look_at
        server.initial_camera.up = (0.0, 0.0, 1.0)
        order = arms[next(iter(arms))].get_actuated_joint_names()
        index = [model.joint_names.index(j) if j in model.joint_names else None for j in order]
        locked = [model.lock.get(j, 0.0) for j in order]

        def pose(q: np.ndarray) -> np.ndarray:
            return np.array([q[i] if i is not None else x for i, x in zip(index, locked)])

        serializer = server.get_scene_serializer()
        dt = float(t_any[1] - t_any[0]) if len(t_any) > 1 else 1e-3
        every = max(1, round(1.0 / (FPS * dt)))
        for k in range(0, len(t_any), every):
            for name, run in runs.items():
                arms[name].update_cfg(pose(run["q"][min(k, len(run["q"]) - 1)]))
            serializer.insert_sleep(every * dt)
        return serializer.as_html() if page else serializer.serialize()
    finally:
        server.stop()


def export_html(folder: Path, model: RobotModel) -> str:
    """The page for the run in `folder`, simulated on `model` (the caller writes it)."""
    from smc_core.figures import window_figure

    runs = read_run(folder)
    page = str(scene_recording(runs, model, page=True))
    t_any = next(iter(runs.values()))["t"]
    dt = float(t_any[1] - t_any[0]) if len(t_any) > 1 else 1e-3
    logs = []
    for name in runs:
        logs.append(_log_from_csv(folder / f"{name}.csv", name))
    png = window_figure(logs, float(t_any[0]), float(t_any[-1]), dt, title="the run, every control step")
    names = " and ".join(REGISTRY[x].label for x in runs)
    title = f"smc-lab: {names}, {t_any[-1] + dt:g} s at dt = {dt * 1e3:g} ms"
    picture = base64.b64encode(png).decode()
    # viser's page fills its window: it goes in a frame of its own (srcdoc: still one file).
    out = (
        "<!doctype html><html><head><meta charset='utf-8'>"
        f"<title>{html.escape(title)}</title></head>"
        "<body style='font:16px system-ui,sans-serif;max-width:1200px;margin:1em auto;padding:0 1em'>"
        f"<h2>{html.escape(title)}</h2>"
        "<p>The arms as the run logged them (viser's playback: press play, drag to orbit), then the "
        "run's δ̂ against δ, the observer's error, the torques and the tracking errors at every step.</p>"
        f"<iframe title='the arms' style='width:100%;height:70vh;border:1px solid #ccc' "
        f'srcdoc="{html.escape(page, quote=True)}"></iframe>'
        f"<img alt='the run' style='width:100%;margin-top:1em' src='data:image/png;base64,{picture}'>"
        "</body></html>\n"
    )
    return out


def _log_from_csv(path: Path, name: str) -> RunLog:
    """A RunLog of a CSV's columns (the blocks a CSV holds; the observer's inner state left 0, an
    empty delta_hat as nan, so that it is not drawn)."""
    header, values = _csv(path)
    n = sum(1 for c in header if c.startswith("q") and c[1:].isdigit())
    log = RunLog(n, name, has_estimate=name in REGISTRY and REGISTRY[name].uses_observer)
    data = np.zeros((len(values), log.width))
    data[:, 0] = values[:, header.index("t")]
    for block in CSV_BLOCKS:
        names = [f"{block}{j + 1}" for j in range(n)]
        missing = [c for c in names if c not in header]
        if missing:
            raise ConfigError(f"{path}: no {missing[0]} column")
        data[:, log.columns(block)] = values[:, [header.index(c) for c in names]]
    for row in data.tolist():
        log.append(row)
    return log
