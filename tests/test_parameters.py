"""Each setting is declared once (its dataclass field) and every interface derives from it."""

import dataclasses

import pytest

from app.controls.choices import PRESETS, SWITCHINGS
from smc_core import NUMBERS, PARAMETERS, ConfigError, SimConfig, laws, set_parameters
from smc_core.arguments import config_from_args, parser
from smc_core.param import declared, param, validate
from smc_core.sweep import PARAMETERS as SWEEP_PARAMETERS
from smc_core.sweep import apply


def _other(p) -> float:
    """A valid value that differs from the default, inside the slider's range (whole, if it must be)."""
    value = p.spec.lo + 0.37 * (p.spec.hi - p.spec.lo)
    return float(round(value)) if p.spec.integer else value


@pytest.mark.parametrize("name", list(PARAMETERS))
def test_each_declared_setting_has_a_flag_that_sets_it(name):
    p = PARAMETERS[name]
    value = p.spec.choices[-1][0] if p.spec.choices else _other(p)
    extra = ["--boundary-layer", "0.1"] if p.spec.choices else []
    args = parser().parse_args(["run", p.flag, str(value), *extra])
    assert p.get(config_from_args(args)) == value
    assert p.spec.symbol in parser()._subparsers._group_actions[0].choices["run"].format_help()


@pytest.fixture(scope="module")
def controls():
    """The dashboard's control panel on a server of its own (no page, no simulation thread)."""
    import viser

    from app.controls.panel import Controls
    from smc_core.live import LiveRun, LiveSettings

    server = viser.ViserServer(port=0, verbose=False)
    live = LiveRun(LiveSettings())
    try:
        yield Controls(server, live, SimConfig())
    finally:
        live.stop()
        server.stop()


@pytest.mark.parametrize("name", list(NUMBERS))
def test_each_numeric_setting_is_a_sweep_parameter_and_a_slider(name, controls):
    """The sweep varies it; the panel's slider has its symbol, range, step, hint and default, in
    its section's tab, with one slider per joint in the "Per joint" folder when it may differ."""
    p = NUMBERS[name]
    assert p.get(apply(SimConfig(), {name: _other(p)})) == pytest.approx(_other(p))
    assert name in SWEEP_PARAMETERS
    slider = controls.sliders[name]
    assert (slider.label, slider.min, slider.max, slider.step) == (p.title, p.spec.lo, p.spec.hi, p.spec.step)
    assert slider.value == pytest.approx(p.default) and slider.hint == p.hint
    assert len(controls.per_joint.get(name, [])) == (3 if p.spec.per_joint else 0)


@pytest.mark.parametrize("name", list(NUMBERS))
def test_each_numeric_setting_refuses_what_its_bound_forbids(name):
    p = NUMBERS[name]
    bads = {"positive": (0.0,), "non_negative": (-1.0,), "fraction": (0.0, 1.0, 2.0)}[p.spec.bound]
    section = getattr(SimConfig(), p.section)
    for bad in bads:
        with pytest.raises(ConfigError, match=rf"{type(section).__name__}\.{name}"):
            dataclasses.replace(section, **{name: bad})
    with pytest.raises(ConfigError, match=name):
        dataclasses.replace(section, **{name: float("nan")})


def test_the_switching_choices_are_the_laws_and_the_menus():
    choices = [v for v, _ in PARAMETERS["switching"].spec.choices]
    assert set(choices) == set(laws.SWITCHINGS) == set(SWITCHINGS.values())


def test_presets_name_declared_settings_and_hold_valid_values():
    for name, build in PRESETS.items():
        values = build()
        config = SimConfig()
        numbers = {k: v for k, v in values.items() if k in NUMBERS}
        assert numbers.keys() == NUMBERS.keys(), name
        set_parameters(config, numbers)  # raises if a value is refused


def test_a_new_declared_field_is_validated_and_listed():
    """What a researcher adds: a field declared with param() is found and checked by its bound."""

    @dataclasses.dataclass(frozen=True)
    class Extra:
        kappa: float = dataclasses.field(
            default=2.0, metadata=param("κ", "1/s", "a new gain", bound="positive")
        )
        share: float | tuple = dataclasses.field(
            default=0.5, metadata=param("η", "", "an exponent per joint", bound="fraction", per_joint=True)
        )
        plain: int = 3

        def __post_init__(self):
            validate(self)

    assert [(n, p.symbol, d) for n, p, d in declared(Extra)] == [("kappa", "κ", 2.0), ("share", "η", 0.5)]
    with pytest.raises(ConfigError, match=r"Extra\.kappa must be > 0"):
        Extra(kappa=-1.0)
    assert Extra(share=(0.2, 0.9)).share == (0.2, 0.9)
    with pytest.raises(ConfigError, match=r"Extra\.share\[1\] must be between 0 and 1"):
        Extra(share=(0.2, 1.5))
    with pytest.raises(ConfigError, match=r"Extra\.share must be between 0 and 1"):
        Extra(share=1.0)
