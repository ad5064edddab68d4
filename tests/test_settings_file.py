"""Settings as files: every setting round-trips through JSON, mistakes are refused in words, and
`smc-sim run --config` logs what the dashboard's run logs."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from waiting import wait_for

from smc_core import ConfigError, JointTask, ObserverGains, PlantSettings, SimConfig, SmcGains
from smc_core.cli import main
from smc_core.external import Kick
from smc_core.live import Pause, Step
from smc_core.settings_file import RobotChoice, Settings, dumps, loads

ODD = SimConfig(
    controller="sta",
    dt=5e-4,
    duration=3.0,
    initial_offset=(0.05, 1 / 3, -0.1),
    smc=SmcGains(beta=(8.0, 10.0, 12.5), rho=0.3, boundary_layer=0.02, switching="tanh", lambda2=90.0),
    observer=ObserverGains(pi1=(10.0, 2 / 3, 8.0), alpha=1e-3),
    plant=PlantSettings(uncertainty=0.5, friction=False, coulomb=0.2, joint_scale=(1.0, 0.5, 2.0)),
    task=JointTask(center=(0.1, 0.2, 0.3), amplitude=0.1),
    kicks=(Kick(1.0, 2, 0.4), Kick(2.0, None, -0.1)),
)


def test_every_setting_round_trips_to_the_bit():
    settings = Settings(RobotChoice("arm3"), ("smc", "sta"), ODD)
    back = loads(dumps(settings))
    assert back == settings


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda d: d["config"]["smc"].update(beta=-1), r"SmcGains\.beta must be > 0"),
        (lambda d: d["config"]["smc"].update(bta=1), r"unknown key config\.smc\.bta"),
        (lambda d: d["config"].update(dt="fast"), r"config\.dt must be a number"),
        (lambda d: d["config"]["task"].update(kind="spiral"), r"config\.task\.kind"),
        (lambda d: d.update(controllers=["lqr"]), r"controllers must be"),
        (lambda d: d["config"]["kicks"].append({"t": 1, "joint": 0, "impulse": 1}), r"Kick\.joint"),
        (lambda d: d["config"]["observer"].update(pi2=[1, "x", 3]), r"config\.observer\.pi2"),
        (lambda d: d.pop("smc_lab_settings"), r"not smc-lab settings"),
        (lambda d: d["config"]["smc"].update(beta=10**4000), r"config\.smc\.beta is too large a number"),
    ],
)
def test_a_mistake_is_one_message_naming_the_key(edit, message):
    data = json.loads(dumps(Settings(RobotChoice("arm3"), ("smc", "usosmo"), ODD)))
    edit(data)
    with pytest.raises(ConfigError, match=message):
        loads(json.dumps(data))


@pytest.mark.parametrize("joint_task", [False, True])
def test_the_dashboard_loads_a_file_whole_and_saves_it_back(dash, joint_task):
    """Every setting of the file is in force afterwards, those without a control too (duration,
    offsets, kicks, plant sizing, a joint task's shape), and Save writes the same settings back."""
    task = ODD.task if joint_task else dash.view.controls.applied.config.task
    cfg = dataclasses.replace(ODD, dt=1e-3, task=task)
    dash.view.settings_files.apply(Settings(RobotChoice("arm3"), ("usosmo", "sta"), cfg))
    saved = dash.view.settings_files.current()
    assert saved.controllers == ("usosmo", "sta")
    assert dataclasses.replace(saved.config, controller="sta") == cfg
    assert loads(dumps(saved)) == saved
    wait_for(lambda: dash.live.snapshot().settings.config == saved.config, 10.0, "the run took it")


def test_a_file_the_dashboard_cannot_show_changes_nothing(dash):
    """Each refused file is one ConfigError and leaves the settings and the arm as they were: a UR5
    file with the 3-joint arm's offsets no longer switches every page to the UR5 first, and a run
    longer than the dashboard's own longest (a 2000 s file took a server to 2.5 GB) is refused."""
    before = dash.view.controls.applied
    six = dataclasses.replace(ODD, initial_offset=(0.1,) * 6, task=JointTask(center=(0.0,) * 6))
    for robot, cfg, message in (
        ("arm3", dataclasses.replace(ODD, dt=3e-4), "not one of the dashboard"),
        ("arm3", six, "6 joints, the arm 'arm3' has 3"),
        ("ur5", ODD, "3 joints, the arm 'ur5' has 6"),
        ("arm3", dataclasses.replace(ODD, duration=200.0), "at most 200,000 control steps"),
        ("kuka", ODD, "not one this dashboard serves"),
    ):
        with pytest.raises(ConfigError, match=message):
            dash.view.settings_files.apply(Settings(RobotChoice(robot), ("smc",), cfg))
        assert dash.view.robot.value == "arm3"
    assert dash.view.controls.applied == before


def test_smc_sim_run_config_logs_what_the_dashboards_run_logs(dash, tmp_path):
    """Save the dashboard's settings, step its run 1.2 s, and run the file headless: the CSVs'
    first 1200 rows are the same text."""
    from app.controls.choices import PRESETS

    dash.view.controls.load(PRESETS["Boundary layer (φ_b = 0.05)"]())
    dash.live.submit(Pause())
    wait_for(lambda: dash.live.snapshot().settings == dash.view.controls.applied, 10.0, "applied")
    path = tmp_path / "s.json"
    path.write_text(dumps(dash.view.settings_files.current()))
    from smc_core.live import Reset

    dash.live.submit(Reset())
    dash.live.submit(Step(1200))
    wait_for(lambda: abs(dash.live.snapshot().t_end - 1.2) < 1e-9, 20.0, "1.2 s from the start")
    live = dash.live.export_csv()
    assert main(["run", "--config", str(path), "--out", str(tmp_path / "out")]) == 0
    for name, text in live.items():
        headless = (tmp_path / "out" / f"{name}.csv").read_text().splitlines()
        rows = text.splitlines()
        assert len(rows) == 1201 and rows == headless[:1201], name
    assert np.isfinite(json.loads((tmp_path / "out" / "metrics.json").read_text())["usosmo"]["steps"])


def test_config_refuses_other_setting_flags(tmp_path, capsys):
    path = tmp_path / "s.json"
    path.write_text(
        dumps(Settings(RobotChoice("arm3"), ("smc",), dataclasses.replace(ODD, controller="smc")))
    )
    assert main(["run", "--config", str(path), "--beta", "3", "--out", str(tmp_path / "o")]) == 2
    assert "drop --beta" in capsys.readouterr().err
    (tmp_path / "bad.json").write_text('{"smc_lab_settings": 1, "config": {"dt": -1}}')
    assert main(["run", "--config", str(tmp_path / "bad.json"), "--out", str(tmp_path / "o2")]) == 2
    assert "dt must be > 0" in capsys.readouterr().err and not (tmp_path / "o2").exists()


def test_export_png_draws_the_plot_window_at_every_step(dash, tmp_path):
    """Export PNG: a picture of the window the pages show, ending at the shown instant."""
    from smc_core.live import Reset, Seek

    dash.live.submit(Reset())
    dash.live.submit(Step(1500))
    wait_for(lambda: abs(dash.live.snapshot().t_end - 1.5) < 1e-9, 20.0, "1.5 s from the start")
    dash.live.submit(Seek(1.0))
    wait_for(lambda: dash.live.snapshot().scrubbing, 10.0, "showing t = 1")
    png = dash.view.downloads.plot_png()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 20_000
    (tmp_path / "plots.png").write_bytes(png)
    from matplotlib.image import imread

    height, width = imread(tmp_path / "plots.png").shape[:2]
    assert width > 1200 and height > 700


def test_record_bundles_settings_logs_metrics_and_the_arms_recording(dash):
    """Record's zip: the settings (they load), a CSV per running controller with every step so far,
    their metrics, and viser's recording of the arms."""
    import io
    import zipfile

    from app.files.record import bundle
    from smc_core.live import Reset

    dash.live.submit(Reset())
    dash.live.submit(Step(600))
    wait_for(lambda: abs(dash.live.snapshot().t_end - 0.6) < 1e-9, 20.0, "0.6 s from the start")
    with zipfile.ZipFile(io.BytesIO(bundle(dash.view))) as z:
        names = set(z.namelist())
        running = [r.name for r in dash.live.snapshot().runs]
        assert names == {"settings.json", "metrics.json", "arms.viser", *(f"{n}.csv" for n in running)}
        in_force = dash.view.controls.applied.config  # (its controller field is the mode's business)
        saved = loads(z.read("settings.json")).config
        assert dataclasses.replace(saved, controller=in_force.controller) == in_force
        for n in running:
            assert len(z.read(f"{n}.csv").decode().splitlines()) == 601
        metrics = json.loads(z.read("metrics.json"))
        assert set(metrics) == set(running) and all(m["steps"] == 600 for m in metrics.values())
        assert len(z.read("arms.viser")) > 10_000
