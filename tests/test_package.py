"""Repository invariants: what the package exports, what it imports, what the repository ships."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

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
        for p in (ROOT / "src" / "smc_core").glob("*.py")
        if re.search(r"^\s*(import pinocchio|from pinocchio)", p.read_text(), re.M)
    ]
    assert importers == ["model.py"]


def test_default_urdf_ships_in_assets():
    """The default arm's URDF is in assets/urdf and is the one the core loads."""
    assert smc_core.DEFAULT_URDF == ROOT / "assets" / "urdf" / "arm3.urdf"
    assert smc_core.DEFAULT_URDF.is_file()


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
