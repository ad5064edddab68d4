"""A recorded run read back: a `smc-sim run` folder or the dashboard's Record zip, as RunLogs.

Both hold `settings.json` (the run's settings, `settings_file`) and one `<controller>.csv` per
controller that ran (`RunLog.write_csv_to`'s columns). `read_recording` checks them whole (the
settings as Load settings does, each CSV's header, that t is the settings' time grid, that every
value is a finite number) and gives the logs to replay. The CSV does not hold the observer's x̂₂ nor
the super-twisting law's ν: the logs read back carry x̂₂ = v and ν = 0, so that a run resumed from a
recording starts those again (it is close to the original, not identical to it).
"""

from __future__ import annotations

import io
import os
import zipfile
from pathlib import Path
from typing import NamedTuple

import numpy as np

from . import settings_file
from .controllers import REGISTRY
from .errors import ConfigError
from .laws import REAL_BLOCKS
from .log import CSV_BLOCKS, RunLog
from .settings_file import Settings
from .user_files import read_bytes

SETTINGS = "settings.json"
MAX_ZIP_BYTES = 200_000_000
"""Largest recording zip read from a path (Record's zip of the longest run is a few MB)."""
MAX_CSV_BYTES = 400_000_000
"""Largest CSV read [bytes] (a 20 s run at 0.1 ms is about 120 MB)."""
CELL_BYTES = 26
"""Most bytes a CSV cell takes (a float's shortest round-trip text, its sign and a comma), to bound
what a CSV of the settings' steps can hold before it is read."""


class Recording(NamedTuple):
    settings: Settings
    logs: dict[str, RunLog]
    """Each controller's log, in the settings' order of controllers."""
    source: str
    """Where it was read from (a file or folder name), to show."""


def read_recording(source: Path | bytes, name: str = "", *, max_steps: int | None = None) -> Recording:
    """A run folder (a Path to a folder), or a zip (a Path to one, or its bytes); ConfigError, one
    line that names the file, for anything missing or malformed. With `max_steps`, settings of a
    longer run are refused before any CSV is read (the settings say how much a CSV may hold)."""
    if isinstance(source, Path) and source.is_dir():
        return _read(_FolderFiles(source), name or source.name, max_steps)
    data = source if isinstance(source, bytes) else read_bytes(source, MAX_ZIP_BYTES, "recording")
    try:
        archive = zipfile.ZipFile(io.BytesIO(data))
    except zipfile.BadZipFile:
        raise ConfigError("recording: not a zip (Record's file) nor a folder of smc-sim run") from None
    with archive:
        where = name or (source.name if isinstance(source, Path) else "recording")
        return _read(_ZipFiles(archive), where, max_steps)


def _read(files: _Files, source: str, max_steps: int | None) -> Recording:
    settings = settings_file.loads(files.read(SETTINGS, settings_file.MAX_BYTES))
    config = settings.config
    if max_steps is not None and config.steps > max_steps:
        raise ConfigError(
            f"recording: its settings run {config.steps} control steps; at most {max_steps} open here"
        )
    n = len(config.initial_offset)
    logs = {}
    real = not config.arm.ideal  # (a run on the real arm: its CSVs hold the measured signals too)
    columns = len(RunLog(n, "smc", has_estimate=True, real=real).csv_header())
    cap = min(MAX_CSV_BYTES, 1000 + (config.steps + 1) * columns * CELL_BYTES)  # (before it is inflated)
    for controller in settings.controllers:
        text = files.read(f"{controller}.csv", cap, max_lines=config.steps + 1)
        logs[controller] = log_from_csv(
            text, controller, n, config.dt, f"{controller}.csv", config.steps, real=real
        )
    lengths = {len(log) for log in logs.values()}
    if len(lengths) != 1:
        raise ConfigError(f"recording: the controllers' CSVs differ in length ({sorted(lengths)} rows)")
    if next(iter(lengths)) > config.steps:
        raise ConfigError(f"recording: more rows than the settings' {config.steps} control steps")
    return Recording(settings, logs, source)


def log_from_csv(
    text: bytes,
    controller: str,
    n: int,
    dt: float,
    where: str,
    max_rows: int | None = None,
    *,
    real: bool = False,
) -> RunLog:
    """The RunLog a CSV of `RunLog.write_csv_to` was written from (x̂₂ = v and ν = 0, see above);
    more than `max_rows` rows are refused before any is parsed. `real`: a run on the real arm,
    whose CSV adds the measured signals and the applied torque."""
    has_estimate = REGISTRY[controller].uses_observer
    log = RunLog(n, controller, has_estimate=has_estimate, real=real)
    header, _, body = text.partition(b"\n")
    if header.decode("ascii", "replace").strip().split(",") != log.csv_header():
        raise ConfigError(f"recording: {where} has not the columns of smc-sim run for {n} joints")
    if max_rows is not None and body.count(b"\n") > max_rows:
        raise ConfigError(f"recording: {where} has more rows than the settings' {max_rows} control steps")
    width = len(log.csv_header())
    lines = body.count(b"\n") + (0 if body.endswith(b"\n") or not body else 1)
    if body.count(b",") > lines * (width - 1):  # (before parsing: one line of 37 M cells took 2 GB)
        raise ConfigError(f"recording: {where} has rows of more than its header's {width} columns")
    if not has_estimate:  # delta_hat left empty: read it as 0
        while b",," in body:
            body = body.replace(b",,", b",0,")
    try:
        table = np.loadtxt(io.BytesIO(body), delimiter=",", dtype=float, ndmin=2)
    except ValueError as exc:  # (numpy's first line, without its advice to its own caller)
        said = str(exc).splitlines()[0].split("; use `usecols`")[0]
        raise ConfigError(f"recording: {where}: {said}") from None
    if table.shape[1] != width or not len(table):
        raise ConfigError(f"recording: {where} has no rows, or rows of the wrong width")
    if not np.isfinite(table).all():
        raise ConfigError(f"recording: {where} holds a value that is not a finite number")
    t = table[:, 0]
    if not np.allclose(t, np.arange(len(t)) * dt, rtol=0.0, atol=dt * 1e-6):
        raise ConfigError(f"recording: {where}: t is not the settings' grid of dt = {dt:g} s from 0")
    rows = np.zeros((len(table), log.width))
    rows[:, : 1 + len(CSV_BLOCKS) * n] = table[:, : 1 + len(CSV_BLOCKS) * n]
    for i, block in enumerate(REAL_BLOCKS if real else ()):  # (after the CSV's blocks, as in a row)
        start = 1 + (len(CSV_BLOCKS) + i) * n
        rows[:, log.columns(block)] = table[:, start : start + n]
    rows[:, log.columns("x2")] = rows[:, log.columns("v")]
    return RunLog.from_rows(rows, controller, has_estimate=has_estimate, real=real)


class _Files:
    def read(self, name: str, cap: int, max_lines: int | None = None) -> bytes:
        raise NotImplementedError


class _FolderFiles(_Files):
    def __init__(self, folder: Path) -> None:
        self.folder = folder

    def read(self, name: str, cap: int, max_lines: int | None = None) -> bytes:
        path = self.folder / name
        if not os.path.lexists(path):
            raise ConfigError(f"recording: {self.folder} has no {name}")
        # A regular file of at most `cap` bytes (a FIFO or a link to a device is refused at once).
        return read_bytes(path, cap, "recording file")


class _ZipFiles(_Files):
    def __init__(self, archive: zipfile.ZipFile) -> None:
        self.archive = archive

    def read(self, name: str, cap: int, max_lines: int | None = None) -> bytes:
        """The member, inflated a megabyte at a time: more than `cap` bytes or `max_lines` lines
        stop it there (a small zip may inflate to gigabytes)."""
        try:
            info = self.archive.getinfo(name)
        except KeyError:
            raise ConfigError(f"recording: the zip has no {name}") from None
        if info.file_size > cap:
            raise ConfigError(f"recording: {name} is larger than its settings allow ({cap:,} bytes)")
        chunks: list[bytes] = []
        size = lines = 0
        try:
            with self.archive.open(info) as f:
                while chunk := f.read(1 << 20):  # (a member may claim less than it holds)
                    chunks.append(chunk)
                    size += len(chunk)
                    lines += chunk.count(b"\n") if max_lines is not None else 0
                    if size > cap:
                        raise ConfigError(
                            f"recording: {name} is larger than its settings allow ({cap:,} bytes)"
                        )
                    if max_lines is not None and lines > max_lines:
                        raise ConfigError(f"recording: {name} has more rows than its settings' steps")
        except ConfigError:
            raise
        except Exception as exc:  # a corrupt member: zipfile, zlib, bz2 or lzma say so their own ways
            why = (str(exc).splitlines() or [type(exc).__name__])[0][:100]
            raise ConfigError(f"recording: {name} in the zip is damaged ({why})") from None
        return b"".join(chunks)
