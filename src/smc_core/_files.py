"""Atomic file writes (private): a file, or a set of files, appears whole or not at all."""

from __future__ import annotations

import contextlib
import io
import os
import shutil
import signal
import sys
import tempfile
import threading
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import IO, Any

if sys.platform != "win32":
    import fcntl


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_UMASK = _umask()


Content = str | bytes | Callable[[IO[str]], None]
"""What to write: text, bytes, or a function that writes text to an open file."""


def _write(f: IO[bytes], content: Content) -> None:
    if callable(content):
        text = io.TextIOWrapper(f, encoding="utf-8", newline="")
        content(text)
        text.flush()
        text.detach()  # leave `f` open: its owner closes it
    else:
        f.write(content.encode() if isinstance(content, str) else content)


def write_atomic(path: str | Path, content: Content) -> None:
    """Write `content` to a temporary file beside `path`, then rename it over `path`."""
    path = Path(path)
    f: IO[bytes] | None = None
    tmp: str | None = None
    try:
        # Made with the signals held: one delivered between the file's making and this `try`
        # would leave it behind.
        with _signals_held():
            fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".part")
            f = os.fdopen(fd, "wb")
        with f:
            _write(f, content)
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600; give the file the usual permissions
        os.replace(tmp, path)
    except BaseException:
        if f is not None:
            f.close()  # (again, if the `with` closed it: harmless)
        if tmp is not None:
            Path(tmp).unlink(missing_ok=True)
        raise


@contextlib.contextmanager
def _signals_held() -> Iterator[None]:
    """Hold SIGINT and SIGTERM for the block (in the main thread): one that comes meanwhile is
    delivered after it.

    A signal sent to the process may reach any of its threads (a process pool's, say), and Python
    then runs its handler in the main thread at once: masking the main thread alone does not hold
    it. So the block runs with handlers that only note a signal, and a noted one is raised again
    once the handlers are back.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pending: list[int] = []
    previous: dict[int, Any] = {}
    try:
        for held in (signal.SIGINT, signal.SIGTERM):
            previous[held] = signal.signal(held, lambda signum, _frame: pending.append(signum))
        yield
    finally:
        for number, handler in previous.items():
            signal.signal(number, handler if handler is not None else signal.SIG_DFL)
        for number in dict.fromkeys(pending):
            signal.raise_signal(number)


@contextlib.contextmanager
def _locked(folder: Path) -> Iterator[None]:
    """An exclusive lock on `folder` for the block: another writer's block waits for this one's end.

    The lock is taken on the folder itself (flock on its descriptor; closing it lets go), so it
    leaves no lock file behind. Windows has no flock: there the block is not locked.
    """
    if sys.platform == "win32":
        yield
        return
    fd = os.open(folder, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)


@contextlib.contextmanager
def staged(folder: str | Path, remove: Iterable[str] = ()) -> Iterator[Path]:
    """A temporary folder inside `folder` whose files replace their namesakes in `folder` together.

    Write the new set of files into the folder this yields; a folder written there (a search's
    points/) replaces its namesake whole. When the block ends normally, with SIGINT and SIGTERM
    held and `folder` locked against another writer doing the same (`_locked`), each file is
    renamed into `folder` and the files named in `remove` are deleted: `folder` holds the old set
    or the new one, never a mix, even when two writers end at once (the later one's set is left).
    When the block raises (a full disk, a signal, an error), nothing in `folder` changes. The
    temporary folder is removed either way, and with it any folder that was replaced.
    """
    folder = Path(folder)
    tmp: Path | None = None
    try:
        # Made with the signals held: one delivered between the folder's making and this `try`
        # (a SIGTERM the moment the folder appears) would leave it behind.
        with _signals_held():
            tmp = Path(tempfile.mkdtemp(dir=folder, prefix=".smc-partial-"))
        yield tmp
        names = sorted(p.name for p in tmp.iterdir())
        for name in names:
            mode = 0o777 if (tmp / name).is_dir() else 0o666
            os.chmod(tmp / name, mode & ~_UMASK)
        replaced = Path(tempfile.mkdtemp(dir=tmp, prefix=".replaced-"))  # (the old folders, until the end)
        with _signals_held(), _locked(folder):
            for name in names:
                if (tmp / name).is_dir() and os.path.lexists(folder / name):
                    os.rename(folder / name, replaced / name)  # (a folder cannot be renamed over another)
                os.replace(tmp / name, folder / name)
            for name in remove:
                if name not in names:
                    (folder / name).unlink(missing_ok=True)
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
