"""Pool workers started with `exit_with_parent` end when their parent is killed, whatever the signal."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

PARENT = """
import multiprocessing, os, sys, time
from concurrent.futures import ProcessPoolExecutor
from smc_core.workers import exit_with_parent

if __name__ == "__main__":
    ctx = multiprocessing.get_context(sys.argv[1])
    pool = ProcessPoolExecutor(max_workers=1, mp_context=ctx, initializer=exit_with_parent)
    print(pool.submit(os.getpid).result(), flush=True)
    pool.submit(time.sleep, 120)  # a long chunk
    time.sleep(120)
"""


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split()[2] != "Z"
    except FileNotFoundError:
        return False


@pytest.mark.parametrize("context", ["spawn", "fork"])
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_a_worker_ends_soon_after_its_parent_is_killed(context, sig, tmp_path):
    """The worker of a killed parent does not sit reparented: it is gone within a few poll periods."""
    script = tmp_path / "parent.py"
    script.write_text(PARENT)
    parent = subprocess.Popen([sys.executable, str(script), context], stdout=subprocess.PIPE, text=True)
    try:
        worker = int(parent.stdout.readline())
        assert _alive(worker)
        os.kill(parent.pid, sig)
        parent.wait(10)
        deadline = time.monotonic() + 5.0
        while _alive(worker) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not _alive(worker), "the worker outlived its parent"
    finally:
        parent.kill()
        parent.wait()


@pytest.mark.skipif(not hasattr(os, "sched_setaffinity"), reason="no CPU affinity on this system")
def test_a_process_pinned_to_one_core_counts_one_core_and_starts_one_worker():
    """cores() follows the CPU affinity (taskset, a container's cpuset), not the machine's count: a
    server pinned to one core starts one worker process for its private runs and allows 10."""
    code = (
        "import os; os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})\n"
        "from smc_core.workers import cores\n"
        "from smc_core.live.remote import default_processes\n"
        "from app.__main__ import default_sandboxes\n"
        "print(cores(), default_processes(), default_sandboxes(None))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["1", "1", "10"]
