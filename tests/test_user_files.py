"""A user's files: regular files only, at most a stated size; every other case one ConfigError."""

from __future__ import annotations

import os
import threading

import pytest

from smc_core import ConfigError
from smc_core.user_files import read_bytes, read_text


def test_a_regular_file_is_read_whole_up_to_its_limit(tmp_path):
    """Up to the limit the bytes come back; one byte more is refused, naming the file and the size."""
    path = tmp_path / "a.json"
    path.write_bytes(b"x" * 1000)
    assert read_bytes(path, 1000) == b"x" * 1000
    with pytest.raises(ConfigError, match=r"a\.json: larger than 999 bytes"):
        read_bytes(path, 999, "settings file")


@pytest.mark.parametrize("target", ["/dev/zero", "/dev/urandom"])
def test_a_link_to_a_device_is_refused_at_once(tmp_path, target):
    """A settings file linked to /dev/zero or /dev/urandom is not read (it reached 2.6 GB)."""
    link = tmp_path / "settings.json"
    link.symlink_to(target)
    with pytest.raises(ConfigError, match="not a regular file"):
        read_bytes(link, 1 << 20, "settings file")


def test_a_fifo_is_refused_without_waiting_for_a_writer(tmp_path):
    """A FIFO in a file's place is refused at once (it hung the reader for good); the check runs in
    a thread so that a regression fails here instead of hanging the suite."""
    fifo = tmp_path / "lesson.toml"
    os.mkfifo(fifo)
    result: list[BaseException | None] = []

    def read() -> None:
        try:
            read_text(fifo, 1 << 20, "lesson")
            result.append(None)
        except ConfigError as exc:
            result.append(exc)

    thread = threading.Thread(target=read, daemon=True)
    thread.start()
    thread.join(5.0)
    if thread.is_alive():  # unblock it before failing
        with open(fifo, "wb"):
            pass
        pytest.fail("reading a FIFO blocked")
    assert isinstance(result[0], ConfigError) and "not a regular file" in str(result[0])


def test_a_folder_or_a_missing_file_is_one_line(tmp_path):
    with pytest.raises(ConfigError, match="a folder"):
        read_bytes(tmp_path, 10)
    with pytest.raises(ConfigError, match="no such file"):
        read_bytes(tmp_path / "none.csv", 10)
