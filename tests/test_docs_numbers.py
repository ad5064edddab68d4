"""The numbers the documentation states about the default runs are the runs' own: the committed
snippets (docs/figures/reaching.md, estimation.md, three.md) are what scripts/docs_numbers.py
computes now, and a page includes each."""

from __future__ import annotations

from pathlib import Path

import pytest
from docs_match import assert_matches, beyond_labels, mismatches
from script_module import load

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.docs_numbers


SLIDING_RUN = 0.01
"""Relative tolerance of a mean over a sliding run of the letter's arm (an RMS, a ratio, a reaching
time): the same on six CPUs' roundings to every digit printed (0.5 % apart at most on other tables'
such numbers); 1 % leaves room for a CPU not seen."""
CHATTERING_RUN = 0.03
"""Relative tolerance of a number of a run whose switching chatters at every step (the real arm's
SMC, its encoder rows): the third digit differs between CPUs (0.000279 against 0.000282, 9.42·10⁴
against 9.46·10⁴), 1.1 % apart at most."""


def test_a_number_further_from_the_docs_than_its_tolerance_fails_and_a_word_always_does():
    """The comparison the tests below make: numbers within the relative tolerance pass, a number
    beyond it or a changed word fails."""
    assert mismatches("RMS 0.000279 rad, 9.42e+04 N m/s", "RMS 0.000282 rad, 9.46e+04 N m/s", 0.02) == []
    assert mismatches("RMS 0.000279 rad", "RMS 0.000282 rad", 0.005)
    assert mismatches("is dominated by points", "lies on its front", 0.5)
    assert mismatches("one line", "one line\nand another", 0.5)
    row = beyond_labels(0.02, {4: 0.3})
    assert mismatches("| 7-DOF | 7 | 1.0 | 2.0 | 3.0 |", "| 7-DOF | 6 | 1.0 | 2.0 | 3.0 |", row)  # a count
    assert mismatches("| 7-DOF | 7 | 1.0 | 2.0 | 3.0 |", "| 6-DOF | 7 | 1.0 | 2.0 | 3.0 |", row)  # a label
    assert not mismatches("| 7-DOF | 7 | 1.0 | 2.0 | 3.0 |", "| 7-DOF | 7 | 1.01 | 2.0 | 3.6 |", row)
    assert mismatches(
        "| z1: Z1 (6-DOF) | 6 | 1.0 | 2.0 | 3.0 |", "| z1: Z1 (6-DOF) | 6 | 1.0 | 2.5 | 3.0 |", row
    )


def test_the_docs_numbers_are_what_the_runs_measure_now():
    """docs/figures/{reaching,estimation,three}.md are what scripts/docs_numbers.py computes now,
    within SLIDING_RUN, and a page includes each."""
    snippets = load("docs_numbers").snippets()
    pages = "\n".join(p.read_text() for p in (ROOT / "docs").glob("*.md"))
    for name, text in snippets.items():
        committed = (ROOT / "docs" / "figures" / name).read_text()
        assert_matches(
            committed, text, SLIDING_RUN, f"docs/figures/{name} is stale: run scripts/docs_numbers.py"
        )
        assert f'--8<-- "figures/{name}"' in pages, name


def test_a_span_reads_as_one_number_when_its_ends_agree():
    span = load("docs_numbers").span
    assert span([0.051, 0.077], ".2f") == "0.05–0.08" and span([0.311, 0.309], ".2f") == "0.31"


def test_the_real_arm_table_and_its_findings_are_what_the_runs_give_now():
    """docs/figures/real-arm.md: the table of scripts/real_arm_table.py and the findings it checks."""
    table = load("real_arm_table")
    results = [(label, table.runs(arm, effects)) for label, arm, effects in table.CONDITIONS]
    committed = (ROOT / "docs" / "figures" / "real-arm.md").read_text()
    fresh = table.table(results) + "\n" + table.findings(results)
    assert_matches(committed, fresh, beyond_labels(CHATTERING_RUN), "run scripts/real_arm_table.py")


def test_the_tune_findings_are_what_the_default_search_finds_now():
    """docs/figures/tune.md: scripts/tune_findings.py's sentences from the default search (2000
    candidates of 5 s runs: about 15 s here), every claim recomputed: the search's settings and
    its dominance shares exactly, the letter's own single runs within SLIDING_RUN, and a front's
    ends within SEARCH_BEST, for they are the best candidates the search happened to draw, and
    which it draws follows the last bits of the runs before (5.8·10⁻⁷ to 6.2·10⁻⁷ rad on four
    CPUs; the counts of points, 22 against 35, are not stated)."""
    findings = load("tune_findings")
    committed = (ROOT / "docs" / "figures" / "tune.md").read_text()

    def tolerance(
        line: str, k: int
    ) -> float:  # "The letter's Table 1 (..., 2 values) ...; the front reaches 2"
        if not line.startswith("The letter's"):
            return 0.0
        return {0: 0.0, 1: SLIDING_RUN, 2: SLIDING_RUN}.get(k, SEARCH_BEST)

    assert_matches(committed, findings.findings(findings.search()), tolerance, "run scripts/tune_findings.py")


SEARCH_BEST = 0.15
"""Relative tolerance of a search's best point: twice the largest spread seen between CPUs' roundings
(7 %)."""


def test_the_dashboard_page_states_the_plot_windows_bucket_count():
    """docs/dashboard.md says how many buckets a plot window holds and how long every sample lasts:
    the dashboard's PLOT_POINTS and that many control steps at the default dt (it said 150 and
    0.15 s while the dashboard drew 128)."""
    import re

    from app.host import PLOT_POINTS
    from smc_core import SimConfig

    text = " ".join((ROOT / "docs" / "dashboard.md").read_text().split())
    found = re.search(r"at most (\d+) buckets, .*?: the first ([\d.]+) s of every run", text)
    assert found, "docs/dashboard.md no longer states the window's buckets"
    assert int(found[1]) == PLOT_POINTS
    assert float(found[2]) == pytest.approx(PLOT_POINTS * SimConfig().dt)
