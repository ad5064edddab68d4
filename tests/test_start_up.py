"""How `smc-sim run` starts and ends quickly without changing what it computes: numba is imported
only when a law is looked up, warm_up keeps scipy out of numba's start-up, the controllers run in
parallel and write what a serial run writes, and workers send back summaries only."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from smc_core import RunSummary, SimConfig, run_controllers, write_runs
from smc_core.experiment import RunResult


def _python(code: str) -> str:
    done = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    return done.stdout


def test_importing_the_cli_imports_no_numba_until_a_law_is_looked_up():
    out = _python(
        """
        import sys
        import smc_core.cli
        print("numba" in sys.modules)
        from smc_core import laws
        from numba.core.dispatcher import Dispatcher
        print(isinstance(laws.control, Dispatcher), isinstance(laws.psi1, Dispatcher))
        """
    )
    assert out.split() == ["False", "True", "True"]


def test_skip_blas_check_keeps_scipy_out_of_numbas_start_up_and_numba_code_still_finds_blas():
    out = _python(
        """
        import sys
        import numba
        import numpy as np
        from smc_core import jit, laws
        jit.skip_blas_check()
        laws.warm_up()
        print("scipy.linalg" in sys.modules, "scipy.linalg.cython_blas" in sys.modules)
        dot = numba.njit(lambda a, b: np.dot(a, b))
        a = np.arange(4.0).reshape(2, 2)
        print(np.array_equal(dot(a, a), a @ a), "scipy.linalg.cython_blas" in sys.modules)
        """
    )
    assert out.split() == ["False", "False", "True", "True"]


def test_warm_up_alone_leaves_numbas_blas_check_as_numba_makes_it():
    """Only a process that asks for it (the console script) skips the check."""
    out = _python(
        """
        import importlib.util
        from smc_core import jit, laws
        laws.warm_up()
        import numba.np.arraymath
        print(numba.np.arraymath._HAVE_BLAS == (importlib.util.find_spec("scipy") is not None))
        """
    )
    assert out.split() == ["True"]


def test_parallel_runs_write_what_serial_runs_write(model, tmp_path):
    cfg = SimConfig(duration=1.5)
    serial = run_controllers(cfg, model=model, csv_dir=tmp_path, workers=1)
    (tmp_path / "parallel").mkdir()
    parallel = write_runs(cfg, ("smc", "usosmo"), model, tmp_path / "parallel", workers=2)
    assert all(type(s) is RunSummary for s in parallel)
    assert [json.dumps(s.metrics) for s in parallel] == [json.dumps(r.metrics) for r in serial]
    for name in ("smc", "usosmo"):
        assert (tmp_path / "parallel" / f"{name}.csv").read_bytes() == (tmp_path / f"{name}.csv").read_bytes()


def test_parallel_results_hold_the_serial_logs_to_the_bit(model):
    cfg = SimConfig(duration=1.0)
    serial = run_controllers(cfg, model=model, workers=1)
    parallel = run_controllers(cfg, model=model, workers=2)
    assert all(type(r) is RunResult for r in parallel)
    for s, p in zip(serial, parallel, strict=True):
        assert s.name == p.name and np.array_equal(s.log.matrix(), p.log.matrix())


def test_an_unreachable_task_found_by_the_reference_worker_is_the_same_one_line_error(model, tmp_path):
    """The IK runs in a worker when the controllers run in parallel: its error crosses back whole."""
    from smc_core import TaskUnreachable

    with pytest.raises(TaskUnreachable, match="out of reach") as caught:
        write_runs(SimConfig(duration=200.0), ("smc", "usosmo"), model, tmp_path, workers=2)
    assert caught.value.t > 20.0 and len(caught.value.point) == 3
