"""The dashboard's text panels, as pure functions of a snapshot: headline, table and equations."""

from __future__ import annotations

import dataclasses
import re
import time

import pytest

from app.text.markdown import equations_markdown, metrics_markdown, status_markdown
from smc_core import SimConfig
from smc_core.live import LiveRun, LiveSettings, Pause, Step


@pytest.fixture(scope="module")
def compare_snapshot(model):
    """A compare-mode run paused after 6 s: the last 3 s are past the reaching phase."""
    run = LiveRun(LiveSettings(config=SimConfig(duration=7.0)), model.copy(), playing=False).start()
    try:
        deadline = time.monotonic() + 30
        while (run.snapshot() is None or run.snapshot().status != "paused") and time.monotonic() < deadline:
            time.sleep(0.02)
        run.submit(Step(6000))
        while time.monotonic() < deadline:
            snap = run.snapshot()
            if snap.runs and snap.runs[0].state.step == 6000 and all(r.metrics for r in snap.runs):
                return snap
            time.sleep(0.02)
        pytest.fail("no snapshot after 6000 steps")
    finally:
        run.submit(Pause())
        run.stop()


def test_the_headline_says_how_much_better_the_observer_fed_controller_is(compare_snapshot):
    """Both controllers: "USOSMO-SMC: joint error N× lower, torque variation M× lower", N, M >= 10."""
    text = metrics_markdown(compare_snapshot, 3.0)
    m = re.search(r"USOSMO-SMC: joint error (\d+)× lower, torque variation (\d+)× lower", text)
    assert m and int(m.group(1)) >= 10 and int(m.group(2)) >= 10, text


def test_the_headline_is_the_ratio_a_lesson_quotes_and_the_table_divides(compare_snapshot):
    """The headline's factors are the worst joints' ratios, the ones a lesson's card quotes
    (smc.rms_error / usosmo.rms_error) and the table's cells give (V2: the card said 187× where
    the headline, a norm over joints, said 155×)."""
    from app.lessons.claims import measure
    from app.text.markdown import compared, headline

    v = measure(compare_snapshot)
    text = headline(compare_snapshot) or ""
    for what, name in (("joint error", "rms_error"), ("torque variation", "torque_tv")):
        ratio = v[f"smc.{name}"] / v[f"usosmo.{name}"]
        assert f"{what} {compared(ratio, 'lower', 'higher')}" in text, (text, ratio)


def test_no_headline_until_both_runs_have_measured(compare_snapshot):
    """A run whose metrics are still zero (a preset's run just started) gives no headline, never
    "∞× lower" (V11)."""
    from app.text.markdown import headline

    runs = [
        r._replace(metrics={**r.metrics, "rms_error_joint": [0.0] * 3}) if r.name == "usosmo" else r
        for r in compare_snapshot.runs
    ]
    assert headline(dataclasses.replace(compare_snapshot, runs=tuple(runs))) is None
    assert "∞" not in metrics_markdown(dataclasses.replace(compare_snapshot, runs=tuple(runs)), 3.0)


def test_the_table_has_one_value_per_cell(compare_snapshot):
    """Each cell holds one number (the worst joint's), not three wrapped values, and a power of ten
    reads as one (1.52·10⁵, not 1.52e+05)."""
    rows = [
        r
        for r in metrics_markdown(compare_snapshot, 3.0).splitlines()
        if r.startswith("| ") and "---" not in r
    ]
    for row in rows[1:]:
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", row.strip("|"))][1:]  # \| is a pipe in a cell
        assert all(re.fullmatch(r"-?[0-9.]+(·10[⁻⁰¹²³⁴⁵⁶⁷⁸⁹]+)?|–|not yet", c) for c in cells), row


def test_the_observer_error_is_given_only_for_the_law_that_estimate_feeds(compare_snapshot):
    """The SMC's observer runs beside its loop without feeding it: its error reads –, with a note
    saying why (as the README's table and the CLI's metrics), and the USOSMO-SMC's is a number."""
    text = metrics_markdown(compare_snapshot, 3.0)
    row = next(r for r in text.splitlines() if r.startswith("| observer RMS"))
    smc, usosmo = (c.strip() for c in re.split(r"(?<!\\)\|", row.strip("|"))[1:])
    assert smc == "–" and float(usosmo) > 0, row
    assert "δ̂ does not feed this law" in text


def test_the_equations_break_lines_and_keep_the_gains_digits(compare_snapshot):
    """One law per line (two trailing spaces), no literal ^½, α = 2√30 shown as 10.954 (not 11)."""
    text = equations_markdown(compare_snapshot)
    assert "α = 10.954" in text and "^" not in text
    laws = [line for line in text.split("\n") if line]
    assert len(laws) >= 12 and all(line.endswith("  ") for line in laws)


def test_the_status_says_paused_once(compare_snapshot):
    """A paused run's status line says "paused" once."""
    assert status_markdown(compare_snapshot).count("paused") == 1


def test_paused_the_status_shows_time_to_the_control_step(compare_snapshot):
    """Paused after 6000 steps of 1 ms, t is printed to the millisecond, so that one Step shows."""
    assert "t = 6.000 s" in status_markdown(compare_snapshot)
    fine = compare_snapshot.settings.config.__class__(dt=1e-4)
    finer = dataclasses.replace(
        compare_snapshot, settings=dataclasses.replace(compare_snapshot.settings, config=fine), t=0.0123
    )
    assert "t = 0.0123 s" in status_markdown(finer)
    assert "real time" not in status_markdown(compare_snapshot)  # (a paused run has no pace)
    going = dataclasses.replace(compare_snapshot, status="running", rtf=0.98)
    assert "0.98× real time" in status_markdown(going)


def test_every_controller_choice_has_a_status_line(compare_snapshot):
    """Each Controller choice (one law, two, or all of them) is named on the status line."""
    from smc_core.live import MODES

    for mode in MODES:
        snap = dataclasses.replace(
            compare_snapshot, settings=dataclasses.replace(compare_snapshot.settings, mode=mode)
        )
        assert snap.settings.mode == mode and " · dt = " in status_markdown(snap)
    every = dataclasses.replace(
        compare_snapshot, settings=dataclasses.replace(compare_snapshot.settings, mode="all")
    )
    pair = dataclasses.replace(every, settings=dataclasses.replace(every.settings, mode="usosmo_sta"))
    assert "all four controllers" in status_markdown(every)  # (SMC, USOSMO-SMC, STA-SMC, CTC-PD)
    assert "USOSMO-SMC and STA-SMC" in status_markdown(pair)


def test_ratios_read_as_factors_of_at_least_one():
    """1.3 is "1.3× higher" (not "×1 higher"), 1/3000 is "3000× lower" (not "×0.00033"), 2100 is
    "2100×" (not "×2.1e+03"), and a ratio within 5 % of one is "about the same"."""
    from app.text.markdown import compared

    assert compared(1.3, "higher", "lower") == "1.3× higher"
    assert compared(1 / 3000, "higher", "lower") == "3000× lower"
    assert compared(2100.0, "lower", "higher") == "2100× lower"
    assert compared(146.4, "lower", "higher") == "146× lower"
    assert compared(1.2e5, "lower", "higher") == "1.2·10⁵× lower"
    assert compared(1.02, "lower", "higher") == "about the same"


def test_a_power_of_ten_reads_as_one():
    """The page writes 1.52·10⁵ and 4.3·10⁻⁵, as a class reads them, where Python's format writes
    1.52e+05 and 4.3e-05; numbers without an exponent, inf and nan stay as format writes them."""
    from app.text.numbers import readable

    assert readable(152_000.0) == "1.52·10⁵"
    assert readable(4.3e-5, ".2g") == "4.3·10⁻⁵"
    assert readable(-2e-6, ".1e") == "-2.0·10⁻⁶"
    assert readable(0.00043, ".2g") == "0.00043" and readable(152.0) == "152"
    assert readable(float("inf")) == "inf" and readable(float("nan")) == "nan"


def test_the_table_says_why_a_reaching_time_cannot_come(compare_snapshot):
    """A boundary layer wider than the reaching band, or a law's switching step K·dt wider than it
    (K = δ + ρ for the SMC, ρ for the USOSMO-SMC: each law's own), is named under the table (the
    readout read "not yet" or "6" with no reason); the letter's setting has no such note."""
    assert "Reaching time:" not in metrics_markdown(compare_snapshot, 3.0)
    config = compare_snapshot.settings.config
    wide = dataclasses.replace(config, smc=dataclasses.replace(config.smc, boundary_layer=0.5))
    snap = dataclasses.replace(
        compare_snapshot, settings=dataclasses.replace(compare_snapshot.settings, config=wide)
    )
    assert "the layer φ_b = 0.5 rad/s is wider than the band" in metrics_markdown(snap, 3.0)
    big = dataclasses.replace(config, smc=dataclasses.replace(config.smc, delta_bound=60.0))
    snap = dataclasses.replace(
        compare_snapshot, settings=dataclasses.replace(compare_snapshot.settings, config=big)
    )
    text = metrics_markdown(snap, 3.0)
    assert "the SMC's switching throws s by about K·dt = 0.06 rad/s" in text and "USOSMO-SMC's" not in text
    big = dataclasses.replace(config, smc=dataclasses.replace(config.smc, rho=40.0))  # K = ρ for USOSMO
    snap = dataclasses.replace(
        compare_snapshot, settings=dataclasses.replace(compare_snapshot.settings, config=big)
    )
    assert "the USOSMO-SMC's switching throws s by about K·dt = 0.04 rad/s" in metrics_markdown(snap, 3.0)


def test_the_status_line_does_not_grow_while_scrubbing(compare_snapshot):
    """Replaying a past instant changes the status line's words, not its number of paragraphs (two
    more lines had moved the panel under a dragged timeline)."""
    live = status_markdown(compare_snapshot)
    replay = status_markdown(dataclasses.replace(compare_snapshot, scrubbing=True, t=2.5))
    assert "replay; the run is at" in replay and replay.count("\n") == live.count("\n")
