"""RunLog: the append-only record of a run, one row per control step, and its CSV form."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

from ._files import write_atomic

_BLOCKS = ("q", "q_des", "tau", "delta", "delta_hat", "s")
"""Per-joint column blocks, in the order of a row after t."""


class RunLog:
    """Rows (t, q, q_des, tau, delta, delta_hat, s) appended by the simulation; read as arrays.

    Row k holds the state at t_k = k dt, the torque applied over [t_k, t_k + dt), the true lumped
    uncertainty of that step and the estimate the controller saw. Units: s, rad, rad, N m, rad/s^2,
    rad/s^2, rad/s.
    """

    def __init__(self, n: int, controller: str, *, has_estimate: bool) -> None:
        self.n = n
        """Number of joints."""
        self.controller = controller
        """Short name of the controller that produced it."""
        self.has_estimate = has_estimate
        """Whether delta_hat fed the controller (the CSV leaves it empty otherwise)."""
        self._rows: list[tuple] = []
        self._arrays: dict[str, np.ndarray] | None = None

    def append(self, row: tuple) -> None:
        """Add one row: (t, q, q_des, tau, delta, delta_hat, s), each block a sequence of n floats.

        The log keeps the blocks as given: the caller must not mutate them afterwards.
        """
        self._rows.append(row)
        self._arrays = None

    def copy(self) -> RunLog:
        """A log with the rows appended so far (safe while another thread appends)."""
        out = RunLog(self.n, self.controller, has_estimate=self.has_estimate)
        out._rows = self._rows[:]
        return out

    def __len__(self) -> int:
        return len(self._rows)

    @staticmethod
    def _to_arrays(rows: list[tuple], n: int, blocks: tuple[str, ...] = _BLOCKS) -> dict[str, np.ndarray]:
        out = {"t": np.array([r[0] for r in rows], dtype=float)}
        for name in blocks:
            b = _BLOCKS.index(name) + 1
            out[name] = np.array([r[b] for r in rows], dtype=float).reshape(len(rows), n)
        return out

    def _build(self) -> dict[str, np.ndarray]:
        if self._arrays is None:
            self._arrays = self._to_arrays(self._rows, self.n)
        return self._arrays

    def array(self, name: str) -> np.ndarray:
        """Column block `name` ("t", "q", "q_des", "tau", "delta", "delta_hat", "s") as an array."""
        return self._build()[name]

    def tail(
        self, count: int, *, stride: int = 1, blocks: tuple[str, ...] = _BLOCKS
    ) -> dict[str, np.ndarray]:
        """Every `stride`-th of the last `count` rows (ending with the newest), as arrays by block name.

        Cheap for a short window: only those rows and blocks are converted. Safe to call from another
        thread while the simulation appends (the row list is copied by slicing).
        """
        rows = self._rows[-count:] if count > 0 else []
        if stride > 1:
            rows = rows[(len(rows) - 1) % stride :: stride]
        return self._to_arrays(rows, self.n, blocks)

    def csv_header(self) -> list[str]:
        """CSV column names: t, q1..qn, q_des1.., tau1.., delta1.., delta_hat1.., s1.., x..z_des."""
        cols = ["t"]
        for name in _BLOCKS:
            cols += [f"{name}{j + 1}" for j in range(self.n)]
        return [*cols, "x", "y", "z", "x_des", "y_des", "z_des"]

    def to_csv_text(self, ee: np.ndarray, ee_des: np.ndarray) -> str:
        """The CSV text, given the end-effector positions of q and of q_des, each (N, 3) [m]."""
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow(self.csv_header())
        blank = [""] * self.n
        for (t, *blocks), p, pd in zip(self._rows, ee.tolist(), ee_des.tolist()):
            cells = [repr(t)]
            for b, block in enumerate(blocks):
                cells += blank if (b == 4 and not self.has_estimate) else [repr(x) for x in block]
            writer.writerow(cells + [repr(x) for x in p] + [repr(x) for x in pd])
        return buf.getvalue()

    def write_csv(self, path: str | Path, ee: np.ndarray, ee_des: np.ndarray) -> None:
        """Write the CSV atomically: the file appears whole or not at all."""
        write_atomic(path, self.to_csv_text(ee, ee_des))
