"""Both sliding-mode laws: their arithmetic, and their closed loops on the nominal plant."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from smc_core import (
    ConfigError,
    ConventionalSMC,
    ObserverSMC,
    PlantSettings,
    SimConfig,
    Simulation,
    SmcGains,
    commanded_acceleration,
)


def test_commanded_acceleration_is_eq_12_and_eq_9():
    """a_cmd = a_des - beta e_dot - Gamma s - K sign(s) [- delta_hat], worked by hand for one joint."""
    g = SmcGains(beta=2.0, gamma=3.0, rho=0.5, delta_bound=4.0)
    ref = (np.array([1.0]), np.array([0.5]), np.array([0.25]))
    q, v = np.array([1.25]), np.array([0.0])  # e = 0.25, e_dot = -0.5, s = -0.5 + 2 * 0.25 = 0
    a, s = commanded_acceleration(q, v, ref, None, g, 4.5)
    assert s == pytest.approx([0.0])
    assert a == pytest.approx([0.25 + 1.0])  # sign(0) = 0
    q = np.array([1.5])  # e = 0.5, s = -0.5 + 1.0 = 0.5
    a, s = commanded_acceleration(q, v, ref, np.array([0.75]), g, 0.5)
    assert s == pytest.approx([0.5])
    assert a == pytest.approx([0.25 + 1.0 - 1.5 - 0.5 - 0.75])


def test_boundary_layer_saturates_linearly():
    """With a boundary layer phi_b, sign(s) becomes s / phi_b inside |s| < phi_b."""
    g = SmcGains(beta=1.0, gamma=0.0, rho=1.0, boundary_layer=0.5)
    zero = (np.zeros(1), np.zeros(1), np.zeros(1))
    a_in, _ = commanded_acceleration(np.array([0.1]), np.zeros(1), zero, None, g, 1.0)
    a_out, _ = commanded_acceleration(np.array([2.0]), np.zeros(1), zero, None, g, 1.0)
    assert a_in == pytest.approx([-0.1 * 1.0 / 0.5])
    assert a_out == pytest.approx([-1.0])


def test_torque_is_nominal_inverse_dynamics_of_a_cmd(model):
    """Each law's torque makes the nominal model accelerate exactly as a_cmd (so a_nominal is exact)."""
    q, v = np.array([0.2, 0.7, -0.3]), np.array([0.1, -0.2, 0.3])
    ref = (q + 0.01, v - 0.02, np.array([0.5, -0.5, 0.2]))
    for law in (ConventionalSMC(model, SmcGains()), ObserverSMC(model, SmcGains())):
        out = law(q, v, ref, np.array([1.0, 2.0, 3.0]))
        assert model.aba(q, v, out.tau) == pytest.approx(out.a_nominal, abs=1e-9)


@pytest.mark.parametrize("controller", ["smc", "usosmo", "sta"])
def test_closed_loop_on_the_nominal_plant_converges(model, default_reference, controller):
    """With no model error, friction or disturbance, every law drives e to ~0 (s reaches and stays at 0)."""
    nominal = PlantSettings(uncertainty=0.0, disturbance_scale=0.0, friction=False)
    cfg = SimConfig(controller=controller, duration=4.0, plant=nominal)
    log = Simulation(cfg, model, default_reference).run()
    e = log.array("q") - log.array("q_des")
    t = log.array("t")
    assert np.abs(e[0]).max() == pytest.approx(0.1)
    assert np.abs(e[t >= 3.0]).max() < 1e-4


def test_negative_gain_is_refused_with_its_name():
    """SmcGains refuses a negative reaching gain, a zero slope and a non-numeric rho."""
    with pytest.raises(ConfigError, match=r"SmcGains.gamma must be >= 0, got -1.0"):
        SmcGains(gamma=-1.0)
    with pytest.raises(ConfigError, match=r"SmcGains.beta must be > 0, got 0"):
        SmcGains(beta=0)
    with pytest.raises(ConfigError, match=r"SmcGains.rho must be a number, got '1'"):
        SmcGains(rho="1")
    with pytest.raises(ConfigError, match=r"SmcGains.gamma\[1\] must be >= 0, got -2.0"):
        SmcGains(gamma=(1.0, -2.0, 3.0))
    with pytest.raises(ConfigError, match=r"SmcGains\.beta has 2 values, the arm has 3 joints"):
        SmcGains(beta=(1.0, 2.0)).per_joint(3)
    assert dataclasses.replace(SmcGains(), rho=2.0).rho == 2.0


def test_the_registry_names_and_draws_every_controller_once():
    """Each registered controller runs as SimConfig.controller, has a #rrggbb colour and distinct
    names; the figures, the scene, the plots and the dashboard's menu take theirs from it."""
    import re

    from app.charts.styles import NAMES
    from app.controls.choices import MODES
    from app.scene.arms import TITLES, TRAIL_COLORS
    from smc_core import REGISTRY, SimConfig
    from smc_core.figures import COLORS, LABELS

    for name, info in REGISTRY.items():
        assert SimConfig(controller=name).controller == name
        assert re.fullmatch(r"#[0-9a-f]{6}", info.color)
        assert info.uses_observer == (name == "usosmo")
        assert COLORS[name] == info.color and LABELS[name] == TITLES[name] == info.title
        assert "#{:02x}{:02x}{:02x}".format(*TRAIL_COLORS[name]) == info.color
        assert NAMES[name] == info.short and MODES[info.title] == name
    assert (
        len({i.color for i in REGISTRY.values()})
        == len({i.label for i in REGISTRY.values()})
        == len(REGISTRY)
    )


def test_super_twisting_rejects_a_constant_uncertainty_without_chattering(model):
    """Holding a posture against a 30 % heavier arm (a constant lumped uncertainty, from gravity),
    the super-twisting SMC's integral term takes it over: e goes to ~0 without an observer, and its
    torque varies a hundred times less than the conventional SMC's, which switches every step."""
    from smc_core import JointTask, SimConfig, Simulation
    from smc_core.metrics import total_variation_per_second

    hold = JointTask(center=(0.3, 0.6, -0.4), amplitude=0.0)
    plant = PlantSettings(uncertainty=0.3, disturbance_scale=0.0, friction=False)
    runs = {}
    for name in ("smc", "sta"):
        log = Simulation(SimConfig(controller=name, duration=4.0, task=hold, plant=plant), model).run()
        late = log.array("t") >= 2.0
        e = (log.array("q") - log.array("q_des"))[late]
        runs[name] = (
            np.abs(e).max(),
            total_variation_per_second(log.array("tau")[late], log.array("t")[late]),
        )
    assert runs["sta"][0] < 1e-5
    assert np.all(runs["sta"][1] * 100 < runs["smc"][1]), runs


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"lambda1": -1.0}, r"SmcGains.lambda1 must be >= 0, got -1.0"),
        ({"lambda2": float("nan")}, r"SmcGains.lambda2"),
        ({"switching": "cubic"}, r"SmcGains.switching must be one of sign, tanh, fraction, got 'cubic'"),
        ({"switching": "tanh"}, r"needs boundary_layer > 0"),
    ],
)
def test_super_twisting_gains_and_the_switching_function_are_checked(kwargs, message):
    """A negative or non-finite lambda, an unknown switching function, or a smooth one without a
    width are refused with the field's name."""
    with pytest.raises(ConfigError, match=message):
        SmcGains(**kwargs)


def test_smooth_switching_functions_are_the_stated_curves():
    """psi(s) = tanh(s / w) and s / (|s| + w) where chosen; sign(s) and sat(s / w) otherwise."""
    from smc_core import laws

    s, w = 0.3, 0.5
    assert laws.switch(s, w, laws.SWITCHINGS["tanh"]) == pytest.approx(np.tanh(s / w))
    assert laws.switch(-s, w, laws.SWITCHINGS["fraction"]) == pytest.approx(-s / (s + w))
    assert laws.switch(s, 0.0) == 1.0 and laws.switch(s, w) == pytest.approx(s / w)


def test_one_call_of_the_super_twisting_law_has_its_root_term(model):
    """SuperTwistingSMC on one state (nu = 0): a_cmd = a_des - beta e_dot - Gamma s - lambda1 |s|^1/2
    sign(s), and tau is the nominal inverse dynamics of it (no K sign(s), no delta_hat)."""
    from smc_core.controllers import SuperTwistingSMC

    gains = SmcGains(beta=2.0, gamma=3.0, lambda1=4.0)
    q, v = np.array([0.2, -0.1, 0.3]), np.array([0.5, 0.0, -0.2])
    ref = (np.zeros(3), np.zeros(3), np.array([1.0, 0.0, 0.0]))
    out = SuperTwistingSMC(model, gains)(q, v, ref, np.full(3, 9.0))
    s = v + 2.0 * q
    expected = ref[2] - 2.0 * v - 3.0 * s - 4.0 * np.sqrt(np.abs(s)) * np.sign(s)
    assert out.a_nominal == pytest.approx(expected, rel=1e-12)
    assert out.tau == pytest.approx(model.rnea(q, v, expected), rel=1e-12)


def test_each_controller_is_drawn_from_its_registry_entry_alone():
    """Every controller's line style, side of the scene and drawing order are in its REGISTRY entry
    (distinct for each); the modules that draw (charts, plots, scene, exported pages, figures, the
    landscape) hold no controller's name."""
    import ast
    from pathlib import Path

    from smc_core import REGISTRY

    infos = list(REGISTRY.values())
    assert len({i.dash for i in infos}) == len(infos) and len({i.side for i in infos}) == len(infos)
    assert len({i.key for i in infos}) == len(infos) and [i.below for i in infos].count(True) == 1
    root = Path(__file__).resolve().parents[1]
    drawing = [
        "app/charts/styles.py",
        "app/charts/plots.py",
        "app/scene/arms.py",
        "app/files/export_html.py",
        "app/search/landscape.py",
    ]
    for name in [*drawing, "src/smc_core/figures.py"]:
        tree = ast.parse((root / name).read_text())
        named = [n.value for n in ast.walk(tree) if isinstance(n, ast.Constant) and n.value in REGISTRY]
        assert named == [], (name, named)


FOURTH_LAW = r'''
import json, sys
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

from smc_core.controllers import REGISTRY, ControllerInfo, ObserverSMC


@dataclass
class DummySMC(ObserverSMC):
    """One law more: the observer-fed one under another name."""

    name: ClassVar[str] = "dummy"


# Its registry entry, as the source would list it: the one place a law is registered.
REGISTRY_BEFORE = tuple(REGISTRY)
REGISTRY["dummy"] = ControllerInfo(
    DummySMC, "DUMMY", "Dummy-SMC", "Dummy SMC", "#9467bd", (1.0, 2.0), "dash-dotted", 2.0
)

from smc_core.cli import main

out = Path(sys.argv[1])
assert main(["run", "--controller", "smc,dummy", "--duration", "2.5", "--out", str(out / "run")]) == 0
header = (out / "run" / "dummy.csv").read_text().splitlines()[0].split(",")
metrics = json.loads((out / "run" / "metrics.json").read_text())
assert "delta_hat1" in header and len(metrics["dummy"]["rms_error_joint"]) == 3
assert main(["figures", "--controller", "dummy", "--duration", "2.5", "--out", str(out / "fig")]) == 0
assert (out / "fig" / "fig2_estimation.png").is_file()  # (Fig. 2: it uses the observer)
sweep = ["sweep", "--controller", "dummy", "--vary", "rho=0.1:1:2", "--duration", "2.5", "--workers", "1"]
assert main([*sweep, "--out", str(out / "sweep")]) == 0 and (out / "sweep" / "sweep.csv").is_file()

from smc_core.live import MODES, LiveSettings
from app.charts.styles import DASH
from app.controls.choices import MODES as MENU
from app.scene.arms import SIDES

assert MODES["all"] == (*REGISTRY_BEFORE, "dummy") and LiveSettings(mode="usosmo_dummy")
assert "Dummy SMC" in MENU and "SMC and Dummy-SMC" in MENU
assert DASH["dummy"] == [1.0, 2.0] and SIDES["dummy"] == 2.0

# Registered after everything is imported: still a law of the core (CONTROLLERS reads REGISTRY).
from smc_core import SimConfig
from smc_core.controllers import CONTROLLERS, switching_gain
REGISTRY["late"] = REGISTRY["dummy"]._replace(label="Late")
assert CONTROLLERS["late"] is DummySMC and "late" in CONTROLLERS and SimConfig(controller="late")
assert switching_gain("late", SimConfig().smc) == SimConfig().smc.rho  # (its law: rho)
print("ok")
'''


def test_one_more_law_is_its_law_and_its_registry_entry(tmp_path):
    """Registering a fourth law (a subclass and one REGISTRY entry, before the rest is imported) is
    all it takes: smc-sim run writes its CSV and metrics, figures draws it, a sweep varies it, and
    the dashboard's modes, Controller menu, line style and scene place include it."""
    import subprocess
    import sys

    root = Path(__file__).resolve().parents[1]
    done = subprocess.run(
        [sys.executable, "-c", FOURTH_LAW, str(tmp_path)],
        cwd=root,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0 and done.stdout.strip().endswith("ok"), done.stderr[-2000:]


def test_the_reaching_law_is_a_choice_and_the_letters_stays_the_default(model):
    """Exponential reaching (Γ s + K ψ(s)) is the default and the letter's run; the constant rate
    drops Γ s (the SMC reaches later), the power rate takes K |s|^a ψ(s) (its s chatters less);
    the super-twisting SMC keeps its own terms whatever the choice."""
    import dataclasses

    from smc_core import SimConfig, Simulation, make_reference
    from smc_core.metrics import chatter, reach_time

    config = SimConfig(duration=3.0, controller="smc")
    ref = make_reference(model, config)

    def run(controller="smc", **smc):
        cfg = dataclasses.replace(config, controller=controller, smc=dataclasses.replace(config.smc, **smc))
        return Simulation(cfg, model, ref).run()

    letter = run()
    assert np.array_equal(run(reaching="exponential").matrix(), letter.matrix())
    t = letter.array("t")
    reached = lambda log: max(reach_time(t, log.array("s")))  # noqa: E731
    assert reached(run(reaching="constant")) > reached(letter)
    steady = t >= 1.0
    fast = lambda log: chatter(t[steady], log.array("s")[steady])[0].max()  # noqa: E731
    assert fast(run(reaching="power", reaching_power=0.5)) < 0.1 * fast(letter)
    sta = run("sta")
    assert np.array_equal(run("sta", reaching="power").matrix(), sta.matrix())
