"""Atomic file writes (smc_core._files): a signal at the worst moment leaves no temporary file."""

from __future__ import annotations

import os
import subprocess
import sys

SIGNAL_INSIDE = """
import os, signal, sys, tempfile

made = getattr(tempfile, {maker!r})

def signalled(*args, **kwargs):  # a SIGTERM the moment the temporary file or folder exists
    out = made(*args, **kwargs)
    os.kill(os.getpid(), signal.SIGTERM)
    return out

setattr(tempfile, {maker!r}, signalled)
{then}
"""


def _run(maker: str, then: str, folder) -> subprocess.CompletedProcess:
    """A Python process that runs `then` (with sys.argv[1] = folder), tempfile's `maker` sending it
    SIGTERM the moment it has made its file or folder."""
    code = SIGNAL_INSIDE.format(maker=maker, then=then)
    return subprocess.run(
        [sys.executable, "-c", code, str(folder)], capture_output=True, text=True, timeout=120
    )


def test_a_signal_the_moment_the_temporary_file_is_made_leaves_nothing(tmp_path):
    """write_atomic interrupted by SIGTERM just after its temporary file is made: neither the file
    nor its temporary one is left in the folder."""
    proc = _run(
        "mkstemp",
        "signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))\n"
        "from smc_core._files import write_atomic\n"
        'write_atomic(os.path.join(sys.argv[1], "trials.csv"), "a,b\\n1,2\\n")',
        tmp_path,
    )
    assert proc.returncode == 143, proc.stderr
    assert list(tmp_path.iterdir()) == []


def test_a_signal_the_moment_the_staging_folder_is_made_leaves_no_temporary_folder(tmp_path):
    """smc-sim run interrupted by SIGTERM just after its staging folder is made (before the files
    are written into it): it ends with its one line and code 143, and --out holds nothing of it."""
    proc = _run(
        "mkdtemp",
        "from smc_core.cli import main\n"
        'sys.exit(main(["run", "--out", sys.argv[1], "--duration", "1", "--controller", "smc"]))',
        tmp_path,
    )
    assert proc.returncode == 143 and proc.stderr.count("\n") == 1, proc.stderr
    assert list(tmp_path.iterdir()) == []


def test_a_staged_folder_replaces_its_namesake_whole(tmp_path):
    """A folder written into the stage (a search's points/) replaces the old one: none of the old
    folder's files is left, and the new one has the usual permissions."""
    from smc_core._files import staged

    (tmp_path / "points").mkdir()
    (tmp_path / "points" / "smc-07.json").write_text("old")
    with staged(tmp_path) as stage:
        (stage / "points").mkdir()
        (stage / "points" / "smc-00.json").write_text("new")
        (stage / "front.csv").write_text("point\npoints/smc-00.json\n")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["front.csv", "points"]
    assert [p.name for p in (tmp_path / "points").iterdir()] == ["smc-00.json"]
    mask = os.umask(0)
    os.umask(mask)
    assert (tmp_path / "points").stat().st_mode & 0o777 == 0o777 & ~mask


def test_the_folder_is_locked_while_a_staged_set_is_renamed_in(tmp_path, monkeypatch):
    """While one writer renames its set into the folder, another cannot take the folder's lock
    (so two writers at once cannot interleave their files' renames)."""
    import fcntl

    from smc_core._files import staged

    replace, seen = os.replace, []

    def replace_and_try_the_lock(src, dst):
        fd = os.open(tmp_path, os.O_RDONLY)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            seen.append("free")
        except BlockingIOError:
            seen.append("locked")
        finally:
            os.close(fd)
        replace(src, dst)

    monkeypatch.setattr(os, "replace", replace_and_try_the_lock)
    with staged(tmp_path) as stage:
        (stage / "a.csv").write_text("a")
        (stage / "b.csv").write_text("b")
    assert seen == ["locked", "locked"]
