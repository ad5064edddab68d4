"""Repository invariants: what the package exports, what it imports, what the repository ships."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import smc_core

ROOT = Path(__file__).resolve().parents[1]


def test_every_name_in_all_resolves():
    """Each name in smc_core.__all__ exists, and every public re-export is listed."""
    for name in smc_core.__all__:
        assert hasattr(smc_core, name), name
    exported = {
        n for n in vars(smc_core) if (not n.startswith("_") and n[0].isupper()) or n in smc_core.__all__
    }
    modules = {n for n, v in vars(smc_core).items() if type(v).__name__ == "module"}
    assert exported - modules <= set(smc_core.__all__)


def test_core_does_not_import_the_dashboard_stack():
    """`import smc_core` (and running a step) loads neither viser nor matplotlib."""
    code = (
        "import sys, smc_core\n"
        "smc_core.Simulation(smc_core.SimConfig(duration=0.01, dt=0.001)).step()\n"
        "print(sorted(m for m in ('viser', 'matplotlib', 'app') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_only_model_imports_pinocchio():
    """pinocchio is imported by smc_core/model.py and nowhere else in the core."""
    importers = [
        p.name
        for p in (ROOT / "src" / "smc_core").rglob("*.py")
        if re.search(r"^\s*(import pinocchio|from pinocchio)", p.read_text(), re.M)
    ]
    assert importers == ["model.py"]


def test_default_urdf_is_package_data_and_in_assets():
    """The core loads the default arm from its package data; assets/urdf/arm3.urdf is that file."""
    assert smc_core.DEFAULT_URDF.is_file()
    assert smc_core.DEFAULT_URDF.parent == Path(smc_core.__file__).resolve().parent / "data"
    assert (ROOT / "assets" / "urdf" / "arm3.urdf").samefile(smc_core.DEFAULT_URDF)


def test_the_dashboard_uses_only_public_names_of_the_core():
    """app/ imports no private module or name of smc_core (the core's internals may change)."""
    import ast

    private = []
    for path in (ROOT / "app").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("smc_core"):
                parts = (node.module or "").split(".") + [a.name for a in node.names]
                private += [f"{path.name}: {node.module}" for p in parts if p.startswith("_")]
            elif isinstance(node, ast.Import):
                private += [
                    f"{path.name}: {a.name}"
                    for a in node.names
                    if a.name.startswith("smc_core") and any(p.startswith("_") for p in a.name.split("."))
                ]
    assert private == []


def test_the_core_imports_nothing_of_the_dashboard():
    """No module of smc_core (subpackages included) imports app: the dashboard's export-html joins
    smc-sim through the core's plugin entry point, and smc-sim lists it."""
    import ast

    from smc_core.arguments import parser, plugins

    reaching = []
    for path in (ROOT / "src" / "smc_core").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else []
            if isinstance(node, ast.ImportFrom) and node.level == 0:
                names = [node.module or ""]
            reaching += [f"{path.name}: {n}" for n in names if n == "app" or n.startswith("app.")]
    assert reaching == []
    assert "export-html" in plugins() and "export-html" in parser().format_help()


def test_a_built_wheel_runs_the_letter_outside_the_repository(tmp_path):
    """`pip wheel .` gives a wheel with the URDF, py.typed and both commands; installed on its own
    (dependencies from this environment), its `smc-sim run --duration 3` writes the run's files
    from a directory outside the repository."""
    import json
    import os
    import zipfile

    wheels = tmp_path / "wheels"
    had_build = (ROOT / "build").exists()
    try:
        subprocess.run(
            [sys.executable, "-m", "pip", "wheel", str(ROOT), "--no-deps", "-q", "-w", str(wheels)],
            check=True,
            capture_output=True,
        )
    finally:
        if not had_build:  # setuptools builds in the source tree: leave it as it was
            shutil.rmtree(ROOT / "build", ignore_errors=True)
    (wheel,) = wheels.glob("smc_lab-*.whl")
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
        entry_points = next(z.read(n).decode() for n in names if n.endswith("entry_points.txt"))
    assert {"smc_core/data/arm3.urdf", "smc_core/py.typed"} <= names
    assert "smc-sim = smc_core.start:script" in entry_points
    assert "smc-lab = smc_lab.__main__:run" in entry_points
    assert "smc_lab/__main__.py" in names and "smc_lab/lessons/1-smc-chatter.toml" in names
    shipped = {f"smc_lab/{p.relative_to(ROOT / 'app').as_posix()}" for p in (ROOT / "app").rglob("*.py")}
    assert shipped <= names, sorted(shipped - names)  # every module of every room of the dashboard
    assert not [n for n in names if n.startswith("app/")]  # no top-level "app" (another project's name)
    site = tmp_path / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(site), str(wheel)],
        check=True,
        capture_output=True,
    )
    env = {**os.environ, "PYTHONPATH": str(site)}
    where = subprocess.run(
        [sys.executable, "-c", "import smc_core; print(smc_core.DEFAULT_URDF)"],
        cwd=tmp_path, env=env, capture_output=True, text=True, check=True,
    )  # fmt: skip
    assert where.stdout.strip().startswith(str(site))  # the wheel's copy, not the repository's
    run = subprocess.run(
        [str(site / "bin" / "smc-sim"), "run", "--duration", "3", "--out", "out"],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert set(metrics) == {"smc", "usosmo"} and len(metrics["usosmo"]["rms_error_joint"]) == 3
    dashboard = subprocess.run(
        [sys.executable, "-m", "smc_lab", "--help"], cwd=tmp_path, env=env, capture_output=True, text=True
    )
    assert dashboard.returncode == 0 and "live dashboard" in dashboard.stdout, dashboard.stderr


def test_readme_opens_with_the_two_commands():
    """README.md names `make run` and `make test`, and .ci/run calls `make test`."""
    readme = (ROOT / "README.md").read_text()
    assert "make run" in readme and "make test" in readme
    assert "make test" in (ROOT / ".ci" / "run").read_text()


def test_readme_images_exist():
    """Every image the README shows is in the repository."""
    readme = (ROOT / "README.md").read_text()
    for path in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", readme):
        assert (ROOT / path).is_file(), path


HEADLINE = "joint error is 50–200× smaller and its torque varies 125–150× less"


@pytest.mark.docs_numbers
def test_the_readme_is_a_front_door_whose_result_the_code_measures():
    """README.md stays short (the manual is docs/); its result table is docs/figures/metrics.md,
    which is what `smc-sim figures` computes at the defaults now; the headline's ratios hold for
    every joint, and the docs' home page says the same."""
    from docs_match import assert_matches

    from smc_core import SimConfig, run_controllers
    from smc_core.figures import metrics_table

    readme = (ROOT / "README.md").read_text()
    assert len(readme.splitlines()) <= 200
    table = (ROOT / "docs" / "figures" / "metrics.md").read_text()
    smc, usosmo = run_controllers(SimConfig())
    # Means and maxima over 18 s of sliding runs: the same on six CPUs' roundings to every digit
    # printed; 1 % leaves room for a CPU not seen (tests/docs_match.py says why not exactly).
    assert_matches(table, metrics_table([smc, usosmo]), 0.01, "run smc-sim figures --out docs/figures")
    assert table.strip() in readme and HEADLINE in readme
    index = (ROOT / "docs" / "index.md").read_text()
    assert HEADLINE in index and '--8<-- "figures/metrics.md"' in index

    def ratios(key: str) -> list[float]:
        return [a / b for a, b in zip(smc.metrics[key], usosmo.metrics[key], strict=True)]

    error, tv = ratios("rms_error_joint"), ratios("torque_tv_per_s")
    assert all(50 <= r <= 200 for r in error) and all(125 <= r <= 150 for r in tv), (error, tv)


def test_every_docs_page_is_in_the_site_navigation():
    """mkdocs.yml lists every page of docs/ (the strict build in CI refuses one left out, and a
    broken link), and the README links only to pages that exist."""
    nav = (ROOT / "mkdocs.yml").read_text()
    for page in (ROOT / "docs").glob("*.md"):
        assert f" {page.name}" in nav, page.name
    readme = (ROOT / "README.md").read_text()
    for link in re.findall(r"\]\((docs/[^)#]+)", readme):
        assert (ROOT / link).is_file(), link
