"""Reading a user's files: regular files only, and at most a stated size.

A path a user names (a settings file, a recording folder's members, a lesson, a URDF, an
export-html folder) may be a FIFO, a device or a link to one: reading /dev/zero never ends and a
FIFO blocks for good. `read_bytes` opens without blocking, refuses anything that is not a regular
file, and reads at most `limit` bytes, each refusal one ConfigError that names the file. What is
written for a user (a page, a figure) appears whole or not at all: `write_atomic`.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from ._files import write_atomic as write_atomic
from .errors import ConfigError

__all__ = ["read_bytes", "read_text", "require_regular", "write_atomic"]


def read_bytes(path: str | Path, limit: int, what: str = "file") -> bytes:
    """The bytes of the regular file at `path` (links followed), at most `limit` of them; ConfigError
    for a file that is missing, not a regular file, unreadable or larger."""
    try:
        # O_NONBLOCK: opening a FIFO does not wait for a writer (it is refused just after).
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise ConfigError(f"{what} {path}: no such file") from None
    except OSError as exc:
        raise ConfigError(f"cannot read the {what} {path}: {exc.strerror or exc}") from None
    try:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            kind = "a folder" if stat.S_ISDIR(mode) else "not a regular file (a pipe, a device?)"
            raise ConfigError(f"{what} {path}: {kind}")
        os.set_blocking(fd, True)
        chunks, total = [], 0
        while total <= limit:
            chunk = os.read(fd, min(1 << 20, limit + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
    except OSError as exc:
        raise ConfigError(f"cannot read the {what} {path}: {exc.strerror or exc}") from None
    finally:
        os.close(fd)
    if total > limit:
        raise ConfigError(f"{what} {path}: larger than {_size(limit)}")
    return b"".join(chunks)


def read_text(path: str | Path, limit: int, what: str = "file") -> str:
    """`read_bytes`, decoded as UTF-8 (ConfigError if it is not)."""
    data = read_bytes(path, limit, what)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise ConfigError(f"{what} {path}: not UTF-8 text") from None


def require_regular(path: str | Path, what: str = "file") -> None:
    """ConfigError unless `path` (links followed) is a regular file, for readers that open it
    themselves (pinocchio's URDF parser)."""
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        raise ConfigError(f"{what} {path}: no such file") from None
    except OSError as exc:
        raise ConfigError(f"cannot read the {what} {path}: {exc.strerror or exc}") from None
    if not stat.S_ISREG(mode):
        raise ConfigError(f"{what} {path}: not a regular file")


def _size(n: int) -> str:
    if n >= 1_000_000 and n % 100_000 == 0:
        return f"{n / 1e6:g} MB"
    if n >= 1000 and n % 1000 == 0:
        return f"{n // 1000} kB"
    return f"{n:,} bytes"
