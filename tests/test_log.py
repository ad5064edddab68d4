"""The CSV form of a run log: every float reads back to the same bits."""

import csv
import io
import pickle

import numpy as np

from smc_core.log import RunLog

CSV = 1 + 8 * 2
"""A CSV row of a 2-joint log: t and 8 blocks (q .. tau_ext, v; not the inner x2, nu), then ee."""


def _log(rows: np.ndarray, *, has_estimate: bool) -> RunLog:
    log = RunLog(2, "usosmo" if has_estimate else "smc", has_estimate=has_estimate)
    for row in rows:
        log.append(row.tolist())
    return log


def _read(text: str) -> list[list[str]]:
    return list(csv.reader(io.StringIO(text)))


def test_csv_reads_back_every_float_bit_for_bit():
    """Values over 600 decades, subnormals, -0.0 and the largest float survive the text form."""
    rng = np.random.default_rng(1)
    rows = rng.standard_normal((300, 21)) * 10.0 ** rng.integers(-300, 300, (300, 21))
    rows[0, 1:4] = (-0.0, 5e-324, 1.7976931348623157e308)
    ee = rng.standard_normal((300, 3))
    log = _log(rows, has_estimate=True)
    cells = _read(log.to_csv_text(ee, ee))
    assert cells[0] == log.csv_header()
    back = np.array([[float(c) for c in r] for r in cells[1:]])
    assert back.tobytes() == np.hstack([rows[:, :CSV], ee, ee]).tobytes()


def test_an_unused_estimate_is_left_empty_and_the_other_columns_stay_in_place():
    rows = np.arange(5 * 21, dtype=float).reshape(5, 21) / 7
    cells = _read(_log(rows, has_estimate=False).to_csv_text(np.zeros((5, 3)), np.ones((5, 3))))
    hat = [i for i, name in enumerate(cells[0]) if name.startswith("delta_hat")]
    assert hat == [9, 10]
    for r, row in zip(cells[1:], rows, strict=True):
        assert r[9] == r[10] == ""
        kept = [float(c) for i, c in enumerate(r[:CSV]) if i not in hat]
        assert kept == np.delete(row[:CSV], hat).tolist()
        assert r[CSV:] == ["0.0"] * 3 + ["1.0"] * 3


def test_a_non_finite_value_is_written_as_python_writes_it():
    """The fast formatter has no text for inf or nan; such a block keeps them (not as empty)."""
    rows = np.ones((3, 21))
    rows[1, 2], rows[2, 5] = np.inf, np.nan
    cells = _read(_log(rows, has_estimate=True).to_csv_text(np.zeros((3, 3)), np.zeros((3, 3))))
    assert cells[2][2] == "inf" and cells[3][5] == "nan" and cells[1][2] == "1.0"


def test_rows_of_a_stretch_equal_the_whole_logs_rows():
    """rows(start, stop) across packed blocks and the open rows is the same slice of the log."""
    from smc_core.log import CHUNK

    data = np.arange((2 * CHUNK + 300) * 21, dtype=float).reshape(-1, 21)
    log = _log(data, has_estimate=True)
    for start, stop in (
        (0, 5),
        (CHUNK - 3, CHUNK + 4),
        (10, 2 * CHUNK + 300),
        (2 * CHUNK + 10, 10**6),
        (7, 7),
    ):
        assert np.array_equal(log.rows(start, stop), data[start:stop]), (start, stop)


def test_a_pickled_log_has_every_row_and_none_of_the_readers_caches():
    """A worker's log reaches its parent whole, without the matrix cached for readers and without
    the open buffer's unused rows; it goes on taking rows, across a packed block."""
    from smc_core.log import CHUNK

    rows = np.random.default_rng(3).normal(size=(5000, 21))
    log = _log(rows, has_estimate=True)
    log.matrix()  # fills the cache
    data = pickle.dumps(log)
    assert len(data) < 1.1 * rows.nbytes  # (not the matrix again, not a 4096-row open buffer)
    back = pickle.loads(data)
    assert back._cache is None
    assert np.array_equal(back.matrix(), rows)
    for row in rows[: CHUNK - 5000 % CHUNK + 10]:  # (fills the open rows, packs them, opens anew)
        back.append(row)
    assert len(back) == 5000 + CHUNK - 5000 % CHUNK + 10
    assert np.array_equal(back.matrix()[5000:], rows[: CHUNK - 5000 % CHUNK + 10])


def test_rows_read_while_the_log_grows_stay_what_they_were():
    """A reader's rows (a view of the open buffer) keep their values while the writer appends,
    grows the open buffer and packs it (a row, once counted, never changes)."""
    log = RunLog(2, "smc", has_estimate=False)
    rows = np.arange(5000 * 21, dtype=float).reshape(-1, 21)
    seen = []
    for i, row in enumerate(rows):
        log.append(row)
        if i % 97 == 0:
            seen.append((len(log), log.tail_matrix(300), log.copy()))
    for count, tail, copied in seen:
        assert np.array_equal(tail, rows[max(0, count - 300) : count])
        assert len(copied) == count and np.array_equal(copied.matrix(), rows[:count])
