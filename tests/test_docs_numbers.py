"""The numbers the documentation states about the default runs are the runs' own: the committed
snippets (docs/figures/reaching.md, estimation.md, three.md) are what scripts/docs_numbers.py
computes now, and a page includes each."""

from __future__ import annotations

from pathlib import Path

import pytest
from script_module import load

ROOT = Path(__file__).resolve().parents[1]


def test_the_docs_numbers_are_what_the_runs_measure_now():
    snippets = load("docs_numbers").snippets()
    pages = "\n".join(p.read_text() for p in (ROOT / "docs").glob("*.md"))
    for name, text in snippets.items():
        committed = (ROOT / "docs" / "figures" / name).read_text()
        assert committed == text, f"docs/figures/{name} is stale: run scripts/docs_numbers.py"
        assert f'--8<-- "figures/{name}"' in pages, name


def test_a_span_reads_as_one_number_when_its_ends_agree():
    span = load("docs_numbers").span
    assert span([0.051, 0.077], ".2f") == "0.05–0.08" and span([0.311, 0.309], ".2f") == "0.31"


def test_the_real_arm_table_and_its_findings_are_what_the_runs_give_now():
    """docs/figures/real-arm.md: the table of scripts/real_arm_table.py and the findings it checks."""
    table = load("real_arm_table")
    results = [(label, table.runs(arm, effects)) for label, arm, effects in table.CONDITIONS]
    committed = (ROOT / "docs" / "figures" / "real-arm.md").read_text()
    assert committed == table.table(results) + "\n" + table.findings(results), "run scripts/real_arm_table.py"


def test_the_tune_findings_are_what_the_default_search_finds_now():
    """docs/figures/tune.md: scripts/tune_findings.py's sentences from the default search (2000
    candidates of 5 s runs: about 15 s here), every number and every claim recomputed."""
    findings = load("tune_findings")
    committed = (ROOT / "docs" / "figures" / "tune.md").read_text()
    assert committed == findings.findings(findings.search()), "run scripts/tune_findings.py"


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
