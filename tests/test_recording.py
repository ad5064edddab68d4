"""Recordings read back: a `smc-sim run` folder (or its zip) gives the logs it was written from, a
malformed one is refused in one line, and a live run replays one from its end."""

from __future__ import annotations

import dataclasses
import io
import zipfile
from pathlib import Path

import numpy as np
import pytest
from waiting import wait_for

from smc_core import ConfigError, SimConfig, Simulation, make_reference
from smc_core.cli import main
from smc_core.live import Open, Seek, Step
from smc_core.log import CSV_BLOCKS
from smc_core.recording import read_recording

SHORT = SimConfig(duration=3.0)  # the `paused` fixture's run (tests/conftest.py)

CONFIG = SimConfig(duration=0.6)


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("run")
    assert main(["run", "--duration", "0.6", "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def original(model):
    """Each controller's log as the simulation made it (the run the folder holds)."""
    ref = make_reference(model, CONFIG)
    return {
        name: Simulation(dataclasses.replace(CONFIG, controller=name), model, ref).run()
        for name in ("smc", "usosmo")
    }


def _zip(folder: Path, drop: str = "", edit: tuple[str, bytes] | None = None) -> bytes:
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w") as z:
        for path in sorted(folder.iterdir()):
            if path.name == drop:
                continue
            data = edit[1] if edit is not None and edit[0] == path.name else path.read_bytes()
            z.writestr(path.name, data)
    return out.getvalue()


def test_a_run_folder_and_its_zip_read_back_the_logs_it_was_written_from(folder, original):
    for recording in (read_recording(folder), read_recording(_zip(folder), "run.zip")):
        assert recording.settings.config == dataclasses.replace(CONFIG, controller="usosmo")
        assert tuple(recording.logs) == ("smc", "usosmo")
        for name, log in recording.logs.items():
            made = original[name]
            assert len(log) == len(made) == CONFIG.steps
            for block in ("t", *CSV_BLOCKS):
                if block == "delta_hat" and name == "smc":
                    continue  # the CSV leaves it empty where it did not feed the law
                np.testing.assert_array_equal(log.array(block), made.array(block), err_msg=f"{name} {block}")
            np.testing.assert_array_equal(log.array("x2"), made.array("v"))  # not in the CSV: x̂₂ = v


def _cut(lines: list[bytes], line: int) -> list[bytes]:
    """The CSV's lines with one row cut to its first three cells."""
    return [*lines[:line], b",".join(lines[line].split(b",")[:3]), *lines[line + 1 :]]


def _field(text: bytes, line: int, column: int, value: bytes) -> bytes:
    """The CSV text with one cell replaced (line 0 is the header)."""
    lines = text.split(b"\n")
    cells = lines[line].split(b",")
    cells[column] = value
    lines[line] = b",".join(cells)
    return b"\n".join(lines)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        ("no settings", "has no settings.json"),
        ("no csv", "has no usosmo.csv"),
        ("header", "not the columns of smc-sim run"),
        ("time", "t is not the settings' grid"),
        ("nan", "not a finite number"),
        ("text", "usosmo.csv"),
        ("short", "differ in length"),
        ("not a zip", "not a zip"),
        ("cut row", "the number of columns changed"),
    ],
)
def test_a_malformed_recording_is_refused_in_one_line(folder, edit, message):
    csv = (folder / "usosmo.csv").read_bytes()
    data = {
        "no settings": lambda: _zip(folder, drop="settings.json"),
        "no csv": lambda: _zip(folder, drop="usosmo.csv"),
        "header": lambda: _zip(folder, edit=("usosmo.csv", csv.replace(b"q_des1", b"qd1", 1))),
        "time": lambda: _zip(folder, edit=("usosmo.csv", _field(csv, 3, 0, b"0.5"))),
        "nan": lambda: _zip(folder, edit=("usosmo.csv", _field(csv, 2, 4, b"nan"))),
        "text": lambda: _zip(folder, edit=("usosmo.csv", _field(csv, 2, 4, b"ten"))),
        "short": lambda: _zip(folder, edit=("usosmo.csv", csv[: csv.rindex(b"\n", 0, -1) + 1])),
        "not a zip": lambda: b"smc-lab" * 10,
        "cut row": lambda: _zip(folder, edit=("usosmo.csv", b"\n".join(_cut(csv.split(b"\n"), 4)))),
    }[edit]()
    with pytest.raises(ConfigError, match=r"^recording: ") as info:
        read_recording(data)
    said = str(info.value)
    assert message in said and "\n" not in said and "usecols" not in said  # (not numpy's advice)


def test_a_live_run_replays_a_recording_from_its_end(paused, model, original):
    """Open puts the recorded logs on the timeline: paused at their end, scrubbable, and Play goes
    on from there close to the original run (the CSV has no x̂₂, which restarts from v)."""
    config = SHORT
    ref = make_reference(model, config)
    sims = [
        Simulation(dataclasses.replace(config, controller=name), model, ref) for name in ("smc", "usosmo")
    ]
    for sim in sims:
        sim.advance(400)
    logs = tuple(sim.log.copy() for sim in sims)
    paused.submit(Open(config, logs, "test.zip"))
    snap = wait_for(
        lambda: (s := paused.snapshot()) and s.message.startswith("recording") and s, 10.0, "opened"
    )
    assert snap.status == "paused" and "test.zip" in snap.message
    assert snap.t_end == pytest.approx(399 * config.dt)  # on from its last row
    for log, made in zip(paused.export_logs(), logs):
        np.testing.assert_array_equal(log.matrix(), made.matrix()[:399])

    paused.submit(Step(101))
    wait_for(lambda: len(paused.export_logs()[0]) == 500, 10.0, "stepped on")
    for sim, log in zip(sims, paused.export_logs()):
        sim.advance(100)
        assert np.abs(log.array("q") - sim.log.array("q")).max() < 1e-6  # x̂₂ restarted from v

    paused.submit(Seek(0.1))
    wait_for(lambda: paused.snapshot().scrubbing and abs(paused.snapshot().t - 0.1) < 1e-9, 10.0, "scrubbed")


def test_a_recording_for_other_settings_is_not_opened(paused, model):
    other = dataclasses.replace(SHORT, dt=2e-3)
    sim = Simulation(dataclasses.replace(other, controller="smc"), model, make_reference(model, other))
    sim.advance(10)
    before = paused.export_logs()
    paused.submit(Open(other, (sim.log,)))
    event = wait_for(
        lambda: next((e for e in paused.events() if "recording" in e.message), None), 10.0, "refused"
    )
    assert "not opened" in event.message
    assert [len(log) for log in paused.export_logs()] == [len(log) for log in before]


def test_the_dashboard_opens_a_run_folder_and_refuses_a_missing_one(dash, folder, capsys):
    """`python -m app --open PATH`: a missing path is one line and exit 2 before anything serves;
    a run folder becomes the dashboard's run, paused at its end, on the folder's settings."""
    from app.__main__ import main as serve

    assert serve(["--open", str(folder / "missing"), "--port", "0"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("smc-lab: error: --open: ") and err.count("\n") == 1

    dash.view.recordings.open(read_recording(folder))
    snap = wait_for(
        lambda: (s := dash.live.snapshot()) and s.message.startswith("recording") and s, 30.0, "opened"
    )
    assert snap.settings.config.duration == 0.6 and snap.t_end == pytest.approx(0.6 - 0.001)
    assert {run.name for run in snap.runs} == {"smc", "usosmo"}


def test_a_recording_too_big_for_its_settings_or_corrupt_is_refused_before_it_is_parsed(folder):
    """A small zip may inflate to a huge CSV: one longer than its settings' steps can be is refused
    before a row is parsed; a corrupt member and a settings file nested too deep are one line too."""
    settings = (folder / "settings.json").read_bytes()
    header = (folder / "usosmo.csv").read_bytes().split(b"\n", 1)[0]
    row = b"0.0" + b",0.0" * (header.count(b",")) + b"\n"
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", compression=zipfile.ZIP_DEFLATED) as z:
        z.writestr("settings.json", settings)
        for name in ("smc", "usosmo"):
            # 600 steps allowed; a parser that read it all would stop at the last line's text.
            z.writestr(f"{name}.csv", header + b"\n" + row * 200_000 + b"not a number\n")
    assert len(out.getvalue()) < 1_000_000
    with pytest.raises(ConfigError, match=r"larger than|more rows than"):
        read_recording(out.getvalue())

    good = io.BytesIO()
    with zipfile.ZipFile(good, "w", compression=zipfile.ZIP_DEFLATED) as z:
        for path in sorted(folder.iterdir()):
            z.write(path, path.name)
    good = good.getvalue()
    with zipfile.ZipFile(io.BytesIO(good)) as z:
        info = z.getinfo("usosmo.csv")
    corrupt = bytearray(good)
    at = info.header_offset + 30 + len(info.filename) + 200  # inside the member's data
    corrupt[at : at + 64] = bytes(64)
    with pytest.raises(ConfigError, match=r"^recording: ") as caught:
        read_recording(bytes(corrupt))
    assert "\n" not in str(caught.value)

    nested = _zip(folder, edit=("settings.json", b"[" * 100_000 + b"]" * 100_000))
    with pytest.raises(ConfigError, match="settings file"):
        read_recording(nested)


def test_the_dashboard_opens_no_recording_longer_than_its_own_runs(folder):
    """A recording's settings say how much its CSVs may hold: with `max_steps` (the dashboard's
    200 000), settings of a longer run are refused before a CSV is read."""
    with pytest.raises(ConfigError, match="at most 100 open here"):
        read_recording(_zip(folder), max_steps=100)
    assert len(read_recording(_zip(folder), max_steps=CONFIG.steps).logs["smc"]) == CONFIG.steps


def test_a_csv_of_one_huge_line_is_refused_before_it_is_parsed(folder):
    """A member whose rows hold far more cells than its header (the tester's one 150 MB line parsed
    into 2 GB before its width was checked) is refused by counting, before numpy reads a cell."""
    header = (folder / "smc.csv").read_bytes().split(b"\n", 1)[0]
    steps = len((folder / "smc.csv").read_bytes().splitlines()) - 1
    cells = 3 * steps * (header.count(b",") + 1)  # within the size the settings allow, on one line
    line = b"0.0" + b",0.0" * cells + b"\n"
    huge = _zip(folder, edit=("smc.csv", header + b"\n" + line))
    with pytest.raises(ConfigError, match="rows of more than its header's"):
        read_recording(huge)
