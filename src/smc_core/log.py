"""RunLog: the append-only record of a run, one row per control step, and its CSV form.

A row is one flat tuple of 1 + 10n floats: t, then n values of each block of `laws.ROW_BLOCKS`
(q, q_des, tau, delta, delta_hat, s, tau_ext, v, x2, nu: the last three with q and delta_hat are
the state the run can resume from). Rows are written into an open float64 buffer, which becomes a
packed block of `CHUNK` rows once it is full, so that a run holds (1 + 10n) x 8 bytes per step
(248 B for three joints) and a reader takes the rows as they are (a row appended as a tuple of
Python floats cost the simulation's hot loop twice as much, and each reader converted it back).
Another thread may read (`tail`, `copy`, `array`) while the simulation appends: the packed blocks,
the open buffer and the number of rows it holds are published together, and a row is written
before it is counted (rows never change once written).
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from pathlib import Path
from typing import IO

import numpy as np
import orjson

from ._files import write_atomic
from .laws import REAL_BLOCKS, ROW_BLOCKS

_BLOCKS = ROW_BLOCKS
"""Per-joint column blocks, in the order of a row after t."""
CSV_BLOCKS = ("q", "q_des", "tau", "delta", "delta_hat", "s", "tau_ext", "v")
"""The blocks a CSV holds (x2 and nu are the observer's and the law's inner state); a run on the
real arm adds REAL_BLOCKS (q_meas, dq_meas, tau_applied) after them."""

CHUNK = 4096
"""Rows per packed block."""
FIRST_OPEN = 256
"""Rows of a new open buffer; it doubles as it fills, up to CHUNK (a short log holds little)."""
CSV_ROWS = 50_000
"""Rows formatted at a time when writing CSV."""


class RunLog:
    """Rows (t, q, q_des, tau, delta, delta_hat, s) appended by the simulation; read as arrays.

    Row k holds the state at t_k = k dt, the torque applied over [t_k, t_k + dt), the true lumped
    uncertainty of that step and the estimate the controller saw. Units: s, rad, rad, N m, rad/s^2,
    rad/s^2, rad/s.
    """

    def __init__(self, n: int, controller: str, *, has_estimate: bool, real: bool = False) -> None:
        self.n = n
        """Number of joints."""
        self.controller = controller
        """Short name of the controller that produced it."""
        self.has_estimate = has_estimate
        """Whether delta_hat fed the controller (the CSV leaves it empty otherwise)."""
        self.real = real
        """Whether the rows add the measured signals and the applied torque (a run on the real arm)."""
        self.blocks = _BLOCKS + (REAL_BLOCKS if real else ())
        """The per-joint blocks of a row after t."""
        self.csv_blocks = CSV_BLOCKS + (REAL_BLOCKS if real else ())
        """The blocks its CSV holds."""
        self.width = 1 + len(self.blocks) * n
        """Floats per row."""
        self._state: tuple[tuple[np.ndarray, ...], np.ndarray, int] = ((), self._buffer(0), 0)
        """(packed blocks, the open buffer, the rows it holds): one assignment publishes all three."""
        self._cache: tuple[int, np.ndarray] | None = None

    def _buffer(self, rows: int, keep: np.ndarray | None = None) -> np.ndarray:
        """An open buffer for at least `rows` rows (doubling from FIRST_OPEN, at most CHUNK), holding
        a copy of the rows `keep` first."""
        size = FIRST_OPEN
        while size < rows and size < CHUNK:
            size = min(2 * size, CHUNK)
        out = np.empty((size, self.width))
        if keep is not None and len(keep):
            out[: len(keep)] = keep
        return out

    def append(self, row: Sequence[float] | np.ndarray) -> None:
        """Add one row: 1 + 10n floats (t, then each block's n values), a sequence or an array (its
        values are copied)."""
        blocks, buffer, count = self._state
        if count == len(buffer):  # (full below CHUNK rows: a larger one, which readers see once counted)
            buffer = self._buffer(count + 1, buffer[:count])
        buffer[count] = row
        count += 1
        if count == CHUNK:
            self._state = ((*blocks, buffer), self._buffer(0), 0)
        else:
            self._state = (blocks, buffer, count)  # (after the row is written: readers see it whole)

    @classmethod
    def from_rows(
        cls, rows: np.ndarray, controller: str, *, has_estimate: bool, real: bool = False
    ) -> RunLog:
        """A log holding these rows, an (N, 1 + 10n) array (1 + 13n if `real`: a recording read back)."""
        rows = np.asarray(rows, dtype=float)
        per = len(_BLOCKS) + (len(REAL_BLOCKS) if real else 0)
        n = (rows.shape[1] - 1) // per
        out = cls(n, controller, has_estimate=has_estimate, real=real)
        if rows.ndim != 2 or rows.shape[1] != out.width:
            raise ValueError(f"rows of {rows.shape[1]} floats are not 1 + {per}n")
        whole = len(rows) // CHUNK * CHUNK
        blocks = tuple(rows[i : i + CHUNK].copy() for i in range(0, whole, CHUNK))
        out._state = (blocks, out._buffer(len(rows) - whole, rows[whole:]), len(rows) - whole)
        return out

    def copy(self) -> RunLog:
        """A log with the rows appended so far (safe while another thread appends)."""
        blocks, buffer, count = self._state
        out = RunLog(self.n, self.controller, has_estimate=self.has_estimate, real=self.real)
        out._state = (blocks, out._buffer(count, buffer[:count]), count)
        return out

    def head(self, count: int) -> RunLog:
        """A log of the first `count` rows (a run resumed from step `count` continues it); it shares
        the packed blocks before that row (they never change) and copies only the one it ends in."""
        blocks = self._state[0]
        count = max(0, min(count, len(self)))
        whole = count // CHUNK
        out = RunLog(self.n, self.controller, has_estimate=self.has_estimate, real=self.real)
        rest = self.rows(whole * CHUNK, count)
        out._state = (tuple(blocks[:whole]), out._buffer(len(rest), rest), len(rest))
        return out

    def __getstate__(self) -> dict:
        """Pickled (a worker's log sent to its parent) without the matrix cached for readers, which
        is as big as the log itself, and with only the open buffer's rows: half the bytes to send."""
        state = self.__dict__.copy()
        state["_cache"] = None
        blocks, buffer, count = self._state
        state["_state"] = (blocks, buffer[:count].copy(), count)
        return state

    def __len__(self) -> int:
        blocks, _, count = self._state
        return len(blocks) * CHUNK + count

    def matrix(self) -> np.ndarray:
        """Every row as one (N, 1 + 10n) float64 array (cached until the next append)."""
        blocks, open_rows = self.pieces()
        count = len(blocks) * CHUNK + len(open_rows)
        if self._cache is None or self._cache[0] != count:
            self._cache = (count, np.concatenate([*blocks, open_rows]).reshape(count, self.width))
        return self._cache[1]

    def rows(self, start: int, stop: int) -> np.ndarray:
        """Rows start .. stop - 1 as a fresh (m, 1 + 10n) array, from the blocks that hold them only
        (no copy of the whole log is made or kept). Safe while another thread appends."""
        blocks, open_rows = self.pieces()
        total = len(blocks) * CHUNK + len(open_rows)
        start, stop = max(0, start), min(stop, total)
        if stop <= start:
            return np.empty((0, self.width))
        parts = []
        for i in range(start // CHUNK, min(len(blocks), -(-stop // CHUNK))):
            lo = i * CHUNK
            parts.append(blocks[i][max(start - lo, 0) : stop - lo])
        first_open = len(blocks) * CHUNK
        if stop > first_open:
            parts.append(open_rows[max(start - first_open, 0) : stop - first_open])
        return np.concatenate(parts) if len(parts) > 1 else parts[0].copy()

    def _columns(self, name: str) -> slice:
        if name == "t":
            return slice(0, 1)
        b = self.blocks.index(name)
        return slice(1 + b * self.n, 1 + (b + 1) * self.n)

    def array(self, name: str) -> np.ndarray:
        """Column block `name` ("t", "q", "q_des", "tau", "delta", "delta_hat", "s") as an array.

        "t" is (N,), the others (N, n).
        """
        cols = self.matrix()[:, self._columns(name)]
        return cols[:, 0] if name == "t" else cols

    def pieces(self) -> tuple[tuple[np.ndarray, ...], np.ndarray]:
        """Every row as (packed blocks, the open rows): block i holds rows i CHUNK .. (i+1) CHUNK - 1.

        Packed blocks never change (a caller may cache what it derives from one); the open rows
        are a read-only view of the open buffer's counted rows, which never change either (no copy
        of up to CHUNK rows at each read). Safe while another thread appends.
        """
        blocks, buffer, count = self._state
        rows = buffer[:count]
        rows.flags.writeable = False  # (a view: the rows are the log's)
        return blocks, rows

    def packed(self) -> tuple[tuple[np.ndarray, ...], int]:
        """The packed blocks (block i holds rows i CHUNK .. (i+1) CHUNK - 1; they never change) and
        the number of rows, read together. Safe while another thread appends."""
        blocks, _, count = self._state
        return blocks, len(blocks) * CHUNK + count

    def take(self, index: np.ndarray) -> np.ndarray:
        """The rows at `index` (ascending row numbers below len(self)) as a fresh (m, 1 + 10n) array,
        gathered from the blocks that hold them (a trail of 90 states out of 50 000 rows copies 90).
        Safe while another thread appends."""
        blocks, open_rows = self.pieces()
        index = np.asarray(index, dtype=np.int64)
        out = np.empty((len(index), self.width))
        first_open = len(blocks) * CHUNK
        block = index // CHUNK
        for i in np.unique(block[index < first_open]):
            at = block == i
            out[at] = blocks[i][index[at] - i * CHUNK]
        at = index >= first_open
        if at.any():
            out[at] = open_rows[index[at] - first_open]
        return out

    def columns(self, name: str) -> slice:
        """Where block `name` ("t", "q", "q_des", ...) sits in a row."""
        return self._columns(name)

    def tail_matrix(self, count: int) -> np.ndarray:
        """The last `count` rows as one (m, 1 + 10n) array, m <= count (only the blocks that hold
        them are touched). Safe while another thread appends."""
        packed, open_rows = self.pieces()
        need = max(0, count - len(open_rows))
        parts = list(packed[max(0, len(packed) - -(-need // CHUNK)) :]) if need else []
        tail = np.concatenate([*parts, open_rows])
        return tail[len(tail) - min(count, len(tail)) :] if count > 0 else tail[:0]

    def tail(
        self, count: int, *, stride: int = 1, blocks: tuple[str, ...] = _BLOCKS
    ) -> dict[str, np.ndarray]:
        """Every `stride`-th of the last `count` rows (ending with the newest), as arrays by block name."""
        tail = self.tail_matrix(count)
        if stride > 1:
            tail = tail[(len(tail) - 1) % stride :: stride]
        out = {"t": tail[:, 0]}
        for name in blocks:
            out[name] = tail[:, self._columns(name)]
        return out

    def csv_header(self) -> list[str]:
        """CSV column names: t, q1..qn, q_des1.., tau1.., delta1.., delta_hat1.., s1.., tau_ext1..,
        v1.., then x, y, z, x_des, y_des, z_des."""
        cols = ["t"]
        for name in self.csv_blocks:
            cols += [f"{name}{j + 1}" for j in range(self.n)]
        return [*cols, "x", "y", "z", "x_des", "y_des", "z_des"]

    def to_csv_text(self, ee: np.ndarray, ee_des: np.ndarray) -> str:
        """The CSV text, given the end-effector positions of q and of q_des, each (N, 3) [m]."""
        buf = io.StringIO()
        self.write_csv_to(buf, ee, ee_des)
        return buf.getvalue()

    def write_csv_to(self, f: IO[str], ee: np.ndarray, ee_des: np.ndarray) -> None:
        """Write the CSV to a text stream, `CSV_ROWS` rows at a time (bounded memory for long runs).

        Every float is written as the shortest text that reads back to the same float (orjson's
        formatter, ~20x quicker than CPython's `repr` on a whole block; a block holding a non-finite
        value, which a run's log never does, falls back to `repr`). delta_hat is left empty when it
        did not feed the controller.
        """
        data = self.matrix()
        ee, ee_des = np.asarray(ee, dtype=float), np.asarray(ee_des, dtype=float)
        keep = np.concatenate(
            [[0], *(np.arange(c.start, c.stop) for c in map(self._columns, self.csv_blocks))]
        )
        hat = self._columns("delta_hat")  # (the CSV blocks lead the row: its columns are the CSV's)
        f.write(",".join(self.csv_header()) + "\n")
        for start in range(0, len(data), CSV_ROWS):
            stop = min(start + CSV_ROWS, len(data))
            block = np.hstack([data[start:stop, keep], ee[start:stop], ee_des[start:stop]])
            f.write(_format_rows(block, None if self.has_estimate else hat))

    def write_csv(self, path: str | Path, ee: np.ndarray, ee_des: np.ndarray) -> None:
        """Write the CSV atomically: the file appears whole or not at all."""
        write_atomic(path, lambda f: self.write_csv_to(f, ee, ee_des))


def _format_rows(block: np.ndarray, blank: slice | None) -> str:
    """CSV lines of a 2-D float block (each ending in a newline), columns `blank` left empty."""
    if not len(block):
        return ""
    if np.isfinite(block).all():
        if blank is not None:
            block = block.copy()
            block[:, blank] = np.nan  # orjson writes NaN as null, removed below
        text = orjson.dumps(np.ascontiguousarray(block), option=orjson.OPT_SERIALIZE_NUMPY)
        text = text[2:-2].replace(b"],[", b"\n")
        if blank is not None:
            text = text.replace(b"null", b"")
        return text.decode("ascii") + "\n"
    cells = ["%r"] * block.shape[1]
    keep = np.arange(block.shape[1])
    if blank is not None:
        keep = np.delete(keep, np.arange(blank.start, blank.stop))
        cells[blank] = [""] * (blank.stop - blank.start)
    return ((",".join(cells) + "\n") * len(block)) % tuple(block[:, keep].ravel().tolist())
