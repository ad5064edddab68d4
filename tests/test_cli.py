"""smc-sim: files written whole and valid, and one clean error line for bad input."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys

import pytest

from smc_core.cli import main
from smc_core.settings_file import loads


def test_run_writes_csv_and_metrics(tmp_path, capsys):
    """`smc-sim run` writes <controller>.csv with the documented columns, metrics.json, and the
    settings.json that reruns it."""
    out = tmp_path / "out"
    code = main(["run", "--duration", "2.5", "--dt", "0.002", "--out", str(out)])
    assert code == 0
    names = ["metrics.json", "settings.json", "smc.csv", "usosmo.csv"]
    assert sorted(p.name for p in out.iterdir()) == names
    settings = loads((out / "settings.json").read_text())
    assert settings.robot.name == "arm3" and settings.controllers == ("smc", "usosmo")
    assert (settings.config.dt, settings.config.duration) == (0.002, 2.5)
    with open(out / "usosmo.csv") as f:
        rows = list(csv.reader(f))
    header = rows[0]
    assert header[:4] == ["t", "q1", "q2", "q3"] and header[-6:] == ["x", "y", "z", "x_des", "y_des", "z_des"]
    assert "delta_hat3" in header and "s1" in header
    assert len(rows) == 1 + 1250
    assert all(len(r) == len(header) for r in rows)
    with open(out / "smc.csv") as f:
        smc_rows = list(csv.reader(f))
    i = header.index("delta_hat1")
    assert smc_rows[5][i] == "" and rows[5][i] != ""  # delta_hat is empty for SMC
    metrics = json.loads((out / "metrics.json").read_text())
    assert set(metrics) == {"smc", "usosmo"}
    assert len(metrics["usosmo"]["rms_error_joint"]) == 3
    assert "rms_estimation_error" in metrics["usosmo"] and "rms_estimation_error" not in metrics["smc"]
    assert metrics["smc"]["steps"] == 1250
    assert "real time" in capsys.readouterr().out  # timing is printed, not written


def test_single_controller_run(tmp_path):
    """--controller smc writes only smc.csv and an smc entry."""
    assert main(["run", "--controller", "smc", "--duration", "2.2", "--out", str(tmp_path)]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["metrics.json", "settings.json", "smc.csv"]
    assert set(json.loads((tmp_path / "metrics.json").read_text())) == {"smc"}


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--gamma", "-3"], "smc-sim: error: --gamma must be >= 0, got -3.0 (SmcGains.gamma)"),
        (["--beta", "10,-1,10"], "smc-sim: error: --beta (joint 2) must be > 0, got -1.0 (SmcGains.beta)"),
        (["--dt", "0"], "smc-sim: error: --dt must be > 0, got 0.0 (SimConfig.dt)"),
        (["--urdf", "missing.urdf"], "smc-sim: error: URDF file not found: missing.urdf"),
        (["--initial-offset", "0.1,0.2"], "smc-sim: error: SimConfig.initial_offset has 2 entries"),
        (["--metrics-from", "-1"], "smc-sim: error: --metrics-from must be >= 0"),
    ],
)
def test_bad_input_is_one_line_exit_2_and_no_files(tmp_path, capsys, args, message):
    """Bad input: exit code 2, one line on stderr, and nothing written."""
    out = tmp_path / "out"
    code = main(["run", "--out", str(out), *args])
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith(message)
    assert err.count("\n") == 1
    assert not out.exists() or not any(out.iterdir())


def test_a_diverging_run_keeps_every_log_and_exits_3(tmp_path, capsys):
    """One controller blows up (pi1 = 100 at 5 ms): both CSVs are written (the diverged one up to where
    it stopped), metrics.json says when, on which joint and with what speed; one line, exit code 3."""
    out = tmp_path / "o"
    code = main(["run", "--out", str(out), "--duration", "3", "--pi1", "100", "--dt", "0.005"])
    err = capsys.readouterr().err
    assert code == 3
    assert err.count("\n") == 1 and "USOSMO-SMC diverged at t =" in err and "joint" in err
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["smc"]["diverged"] is None and metrics["smc"]["steps"] == 600
    d = metrics["usosmo"]["diverged"]
    assert 0 < d["t"] < 3 and d["joint"] in (1, 2, 3) and abs(d["value"]) > 100
    with open(out / "usosmo.csv") as f:
        rows = list(csv.reader(f))
    assert len(rows) - 1 == metrics["usosmo"]["steps"] and float(rows[-1][0]) < d["t"]
    assert (out / "smc.csv").stat().st_size > 0


def test_a_short_run_writes_its_files_and_says_the_metrics_are_empty(tmp_path):
    """--duration 1 (shorter than the 2 s where steady state starts) writes the CSVs; metrics are
    empty with a note, and --metrics-from 0.5 gives them."""
    out = tmp_path / "o"
    assert main(["run", "--out", str(out), "--duration", "1"]) == 0
    m = json.loads((out / "metrics.json").read_text())["usosmo"]
    assert m["rms_error_joint"] == [] and "before 2 s" in m["note"] and m["steps"] == 1000
    assert main(["run", "--out", str(out), "--duration", "1", "--metrics-from", "0.5"]) == 0
    m = json.loads((out / "metrics.json").read_text())["usosmo"]
    assert len(m["rms_error_joint"]) == 3 and "note" not in m and m["metrics_from_s"] == 0.5


def test_the_same_flags_give_the_same_files(tmp_path):
    """No timing in the result files: two runs with the same flags on one machine write byte-identical
    files (another CPU may round their last bits otherwise: tests/docs_match.py)."""
    for name in ("a", "b"):
        assert main(["run", "--out", str(tmp_path / name), "--duration", "2.5"]) == 0
    for f in ("smc.csv", "usosmo.csv", "metrics.json", "settings.json"):
        assert (tmp_path / "a" / f).read_bytes() == (tmp_path / "b" / f).read_bytes(), f


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--dt", "fast"], "not a number: 'fast'"),
        (["--controller", "pid"], "'pid': give controllers from smc, usosmo, sta"),
        (["--urdf", "{bad}"], "not well-formed XML"),
        (["--urdf", "{noee}"], "joint 'j' names child link 'ee', which is not defined"),
    ],
)
def test_errors_are_one_line_on_stderr_in_a_real_process(tmp_path, args, message):
    """Through the console script (so C++ output would show too): exit 2 and exactly one stderr line."""
    (tmp_path / "bad.urdf").write_text("<robot name='x'><link name='a'></robot")
    (tmp_path / "noee.urdf").write_text(
        "<robot name='x'><link name='base'/><joint name='j' type='revolute'><parent link='base'/>"
        "<child link='ee'/><axis xyz='0 0 1'/><limit lower='-1' upper='1' effort='1' velocity='1'/>"
        "</joint></robot>"
    )
    args = [a.format(bad=tmp_path / "bad.urdf", noee=tmp_path / "noee.urdf") for a in args]
    proc = subprocess.run(
        [sys.executable, "-m", "smc_core.cli", "run", "--out", str(tmp_path / "o"), *args],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2
    assert message in proc.stderr
    assert proc.stderr.count("\n") == 1, proc.stderr
    assert not (tmp_path / "o").exists()


def test_figures_are_drawn(tmp_path):
    """`smc-sim figures` writes the letter's Figures 2-6 as PNGs and a Markdown metrics table."""
    out = tmp_path / "fig"
    assert main(["figures", "--duration", "2.5", "--dt", "0.002", "--out", str(out)]) == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == [
        "fig2_estimation.png",
        "fig3_path.png",
        "fig4_cartesian_errors.png",
        "fig5_joint_errors.png",
        "fig6_torques.png",
        "metrics.md",
    ]
    for p in out.glob("*.png"):
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 10_000
    table = (out / "metrics.md").read_text()
    assert table.startswith("| metric (t >= 2 s) | SMC (eq. 12) | USOSMO-SMC (eq. 9) |")


def _file_set(folder) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


@pytest.mark.parametrize(
    ("sig", "after", "code"), [("TERM", 0.0, 143), ("TERM", 0.3, 143), ("INT", 0.1, 130)]
)
def test_a_signal_leaves_the_old_set_or_the_new_one_and_no_temporary_file(tmp_path, sig, after, code):
    """SIGTERM or Ctrl-C while a run simulates or writes its files: --out holds the previous files
    or the whole new set (never a mix, never a temporary file); the process says so in one line."""
    import signal as signals
    import time

    out = tmp_path / "o"
    assert main(["run", "--out", str(out), "--duration", "2.1", "--controller", "smc"]) == 0
    old = _file_set(out)
    proc = subprocess.Popen(
        [sys.executable, "-m", "smc_core.cli", "run", "--out", str(out), "--duration", "6"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 30.0  # the staging folder appears once the reference is computed
    while not list(out.glob(".smc-partial-*")) and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.005)
    time.sleep(after)
    proc.send_signal(getattr(signals, f"SIG{sig}"))
    _, err = proc.communicate(timeout=60)
    now = _file_set(out)
    assert now == old or set(now) == {"smc.csv", "usosmo.csv", "metrics.json", "settings.json"}, sorted(now)
    if proc.returncode == -signals.SIGTERM:  # it came after the work, as the process exited
        assert (
            set(now) == {"smc.csv", "usosmo.csv", "metrics.json", "settings.json"} and "Traceback" not in err
        )
    elif proc.returncode != 0:  # it came before the end
        assert proc.returncode == code and err.count("\n") == 1 and now == old, err


SIGNAL_DURING_IMPORT = """
import os, signal, sys

MODULE, SIG = sys.argv[1], getattr(signal, "SIG" + sys.argv[2])

class Hook:  # raises the signal the moment the module starts to import
    def find_spec(self, name, path=None, target=None):
        if name == MODULE:
            os.kill(os.getpid(), SIG)
        return None

sys.meta_path.insert(0, Hook())
sys.argv = ["smc-sim", "run", "--out", sys.argv[3], "--duration", "1"]
from smc_core.start import script  # what the installed smc-sim runs
script()
"""


@pytest.mark.parametrize("module", ["numpy", "pinocchio", "numba"])
@pytest.mark.parametrize(("sig", "code"), [("TERM", 143), ("INT", 130)])
def test_a_signal_while_the_modules_import_gives_the_contract(tmp_path, module, sig, code):
    """SIGTERM or Ctrl-C in the first half second of smc-sim, while numpy, pinocchio or numba
    import: 143 or 130 and one line, no file written (not a traceback, not death by the signal)."""
    out = tmp_path / "o"
    proc = subprocess.run(
        [sys.executable, "-c", SIGNAL_DURING_IMPORT, module, sig, str(out)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert (proc.returncode, proc.stderr.count("\n")) == (code, 1), proc.stderr
    assert "the output folder is as it was" in proc.stderr
    assert not out.exists() or not any(out.iterdir())  # (numba loads once the folder is made)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["sweep", "--samples", "3", "--range", "pi1=1:2", "--seed", "-1"], "--seed must be >= 0"),
        (["sweep", "--samples", "3", "--range", "pi1=1:2", "--seed", str(2**70)], "below 2**32"),
        (["sweep", "--vary", "pi1=1:2:3", "--scheduler", "not a url"], "cannot use the Dask scheduler"),
        (["sweep", "--vary", "pi1=1:2:1000000000"], "at most 100000 are allowed"),
        (["sweep", "--samples", "1000000000", "--range", "pi1=1:2"], "variants; at most 100000 are allowed"),
        (["sweep", "--vary", "pi1=1:2:3", "--range", "pi2=1:2"], "--range is for a Monte Carlo"),
        (["sweep", "--samples", "3", "--range", "pi1=4:2"], "LO must not be above HI"),
        (  # (a value no flag gave keeps the setting's own name: there is no --reaching-power to blame)
            ["sweep", "--vary", "reaching_power=0.5:2:4", "--duration", "3"],
            "SmcGains.reaching_power must be between 0 and 1",
        ),
        (["run", "--lock", "j=0,j=1"], "locked twice"),
        (["run", "--out", ""], "--out needs a folder name"),
        (["run", "--duration", "1e9"], "control steps; at most 2e+06"),
    ],
)
def test_what_a_tester_found_is_one_line_and_exit_2(tmp_path, capsys, args, message):
    """Cases that ended in a traceback, a MemoryError or a silent choice: one line and code 2."""
    argv = [*args, "--out", str(tmp_path / "o")] if "--out" not in args else args
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1, err


def test_export_html_refuses_a_folder_that_is_not_a_run(tmp_path, capsys):
    assert main(["export-html", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "is not an smc-sim run folder" in err and err.count("\n") == 1


def test_export_html_takes_the_arm_from_the_runs_settings(tmp_path, capsys):
    """A UR5 run's folder exports without --robot: its settings.json names the arm (arm3's model
    would not fit the 6-joint CSVs); it prints one line, no server banner (nothing is served)."""
    out = tmp_path / "ur5"
    assert (
        main(["run", "--robot", "ur5", "--duration", "0.3", "--controller", "usosmo", "--out", str(out)]) == 0
    )
    capsys.readouterr()
    assert main(["export-html", str(out)]) == 0
    printed = capsys.readouterr()
    assert "http://" not in printed.out + printed.err and printed.out.count("\n") == 1, printed
    page = (out / "smc-lab.html").read_text()
    assert "<iframe" in page and "USOSMO" in page


def _damaged(folder, how):
    """Damage a copy of a run folder as the tester did."""
    csv = folder / "smc.csv"
    lines = csv.read_text().splitlines()
    header = lines[0].split(",")
    if how == "header only":
        csv.write_text(lines[0] + "\n")
    elif how == "equal times":
        csv.write_text("\n".join([lines[0], lines[1], lines[1]]) + "\n")
    elif how == "text in a number":
        cells = lines[2].split(",")
        cells[header.index("tau1")] = "ten"
        csv.write_text("\n".join([lines[0], lines[1], ",".join(cells), *lines[3:]]) + "\n")
    elif how == "no tau1":
        keep = [i for i, c in enumerate(header) if c != "tau1"]
        csv.write_text("\n".join(",".join(r.split(",")[i] for i in keep) for r in lines) + "\n")
    elif how == "ragged row":
        csv.write_text("\n".join([*lines[:3], lines[3] + ",1", *lines[4:]]) + "\n")
    elif how == "metrics.json is /dev/zero":
        (folder / "metrics.json").unlink()
        (folder / "metrics.json").symlink_to("/dev/zero")
    elif how == "settings.json is a FIFO":
        (folder / "settings.json").unlink()
        os.mkfifo(folder / "settings.json")


@pytest.mark.parametrize(
    "how",
    ["header only", "equal times", "text in a number", "no tau1", "ragged row",
     "metrics.json is /dev/zero", "settings.json is a FIFO"],
)  # fmt: skip
def test_export_html_of_a_damaged_folder_is_one_line_and_writes_nothing(tmp_path_factory, capsys, how):
    """Each damage the tester made (IndexError, ZeroDivisionError, ValueError tracebacks; a device or
    a FIFO read without end) is one line, exit 2, and no page is left."""
    import shutil

    base = tmp_path_factory.getbasetemp() / "export-base"
    if not base.exists():
        assert main(["run", "--duration", "0.2", "--out", str(base)]) == 0
    folder = tmp_path_factory.mktemp("damaged") / "run"
    shutil.copytree(base, folder)
    _damaged(folder, how)
    capsys.readouterr()
    assert main(["export-html", str(folder)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("smc-sim: error:"), err
    assert not (folder / "smc-lab.html").exists()


@pytest.mark.parametrize(
    "task",
    [
        {"radius": 1e308},  # (the tester's: four numpy RuntimeWarnings, then the line)
        {"omega": 1e200},  # (an OverflowError's traceback, exit 1)
        {"center": (0.85, 0.2, 1e308), "radius": 1e308},
    ],
)
def test_a_task_far_beyond_the_arms_reach_is_one_line_in_a_real_process(tmp_path, task):
    """`smc-sim run --config` of a Cartesian task of absurd size: exit 2 and exactly one stderr line."""
    import dataclasses

    from smc_core import CartesianTask, SimConfig
    from smc_core.settings_file import RobotChoice, Settings, dumps

    config = dataclasses.replace(SimConfig(duration=0.5), task=CartesianTask(**task))
    far = tmp_path / "far.json"
    far.write_text(dumps(Settings(RobotChoice("arm3"), ("smc",), config)))
    proc = subprocess.run(
        [sys.executable, "-m", "smc_core.cli", "run", "--config", str(far), "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    assert proc.stderr.startswith("smc-sim: error: task point ") and "out of reach" in proc.stderr
