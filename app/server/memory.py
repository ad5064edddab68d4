"""The server process's allocator, set for a long session of many threads.

glibc gives each thread that allocates its own malloc arena (up to 8 per core) and rarely hands a
fragmented arena's memory back. The dashboard's threads (viser's pool, each view's render thread,
the run's, the downloads') made the server's RSS creep from about 765 to 860 MB over ten minutes
of Record, Open recording, Export PNG, robot switches and pages joining and leaving
(`bench/bench_soak.py`); with two arenas it stays at 570-660 MB for 25 minutes, flat. `python -m app`
sets that before its first thread (as `MALLOC_ARENA_MAX=2` would); elsewhere it does nothing.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import sys

ARENAS = 2
"""malloc arenas the server process uses (glibc only)."""
_M_ARENA_MAX = -8  # glibc's mallopt parameter for it (malloc.h)


def limit_malloc_arenas(arenas: int = ARENAS) -> bool:
    """Cap glibc's malloc arenas for this process (call before the threads start); False where
    there is no glibc, or the environment sets MALLOC_ARENA_MAX already (it wins)."""
    if not sys.platform.startswith("linux") or "MALLOC_ARENA_MAX" in os.environ:
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        return bool(libc.mallopt(_M_ARENA_MAX, arenas))
    except (OSError, AttributeError):  # not glibc (musl, say): its allocator is left as it is
        return False
