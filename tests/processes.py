"""What a test may ask about this process's children (Linux /proc)."""

from __future__ import annotations

import os


def children() -> set[int]:
    """Pids of this process's live child processes (multiprocessing's resource tracker is not one)."""
    me, out = os.getpid(), set()
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as f:
                    fields = f.read().rsplit(")", 1)[1].split()
                with open(f"/proc/{entry}/cmdline", "rb") as f:
                    cmdline = f.read()
            except OSError:
                continue
            if int(fields[1]) == me and fields[0] != "Z" and b"resource_tracker" not in cmdline:
                out.add(int(entry))
    return out
