"""Streamed exports: exact round trips, selections, the row cap and lazy reading of blocks."""

from __future__ import annotations

import io
import json
from collections.abc import Iterator

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from engine import channels as ch
from server.export import (
    ExportError,
    RowLimitExceeded,
    check_row_cap,
    iter_csv,
    iter_json,
    iter_jsonl,
    iter_parquet,
    planned_rows,
    select,
)

PERIOD_S = 1e-3
BLOCK_ROWS = 250


def make_samples(rows: int, *, seed: int = 0) -> np.ndarray:
    """A run-shaped array: t on a 1 kHz grid accumulated like the loop does, noisy values."""
    rng = np.random.default_rng(seed)
    data = rng.normal(scale=1e3, size=(rows, ch.N_CHANNELS))
    data[:, 0] = np.cumsum(np.full(rows, PERIOD_S)) - PERIOD_S
    data[:, ch.span("ktrue")] = np.nan  # as on a real machine
    return data


def blocks_of(data: np.ndarray, size: int = BLOCK_ROWS) -> list[np.ndarray]:
    return [data[i : i + size] for i in range(0, len(data), size)]


@pytest.fixture(scope="module")
def samples() -> np.ndarray:
    return make_samples(2_345)


def read_csv(payload: bytes, *, skip: int = 1) -> np.ndarray:
    return np.loadtxt(io.BytesIO(payload), delimiter=",", skiprows=skip, ndmin=2)


def read_parquet(payload: bytes) -> pa.Table:
    return pq.read_table(pa.BufferReader(payload))


def expected(data: np.ndarray, cols: list[str], t0: float, t1: float, every: int) -> np.ndarray:
    t = data[:, 0]
    rows = data[(t >= t0) & (t <= t1)][::every]
    return rows[:, [ch.INDEX[c] for c in cols]]


def test_csv_round_trip_is_exact(samples: np.ndarray) -> None:
    payload = b"".join(iter_csv(blocks_of(samples), ch.NAMES))
    assert payload.split(b"\n", 1)[0].decode() == ",".join(ch.NAMES)
    back = read_csv(payload)
    np.testing.assert_array_equal(back, samples)  # NaN == NaN for assert_array_equal


@pytest.mark.parametrize("every", [1, 7])
def test_csv_selection_and_time_range(samples: np.ndarray, every: int) -> None:
    cols = ["meas_Fz", "t", "ktrue_rz"]
    payload = b"".join(
        iter_csv(
            blocks_of(samples), ch.NAMES, columns=cols, t0=0.3, t1=1.7, every=every, units_row=True
        )
    )
    lines = payload.decode().splitlines()
    assert lines[0] == "meas_Fz,t,ktrue_rz"
    assert lines[1] == "N,s,N·m/rad"
    want = expected(samples, cols, 0.3, 1.7, every)
    np.testing.assert_array_equal(read_csv(payload, skip=2), want)


def test_parquet_round_trip_with_units_and_metadata(samples: np.ndarray) -> None:
    cols = ["t", "cmd_Mx", "disp_z", "ktrue_x"]
    chunks = list(
        iter_parquet(
            blocks_of(samples),
            ch.NAMES,
            columns=cols,
            t0=0.25,
            t1=2.0,
            every=3,
            metadata={"run_id": 17, "profile": "six-component"},
            row_group_rows=500,
        )
    )
    table = read_parquet(b"".join(chunks))
    back = np.column_stack([table[c].to_numpy() for c in cols])
    np.testing.assert_array_equal(back, expected(samples, cols, 0.25, 2.0, 3))
    assert table.schema.field("cmd_Mx").metadata == {b"unit": "N·m".encode()}
    assert json.loads(table.schema.metadata[b"hexatest.run"])["run_id"] == 17
    meta = pq.ParquetFile(pa.BufferReader(b"".join(chunks))).metadata
    sizes = [meta.row_group(i).num_rows for i in range(meta.num_row_groups)]
    assert len(sizes) >= 2 and all(n >= 500 for n in sizes[:-1])
    assert len(chunks) >= len(sizes)  # bytes leave as each row group is written


def test_parquet_whole_run(samples: np.ndarray) -> None:
    table = read_parquet(b"".join(iter_parquet(blocks_of(samples), ch.NAMES)))
    assert table.column_names == ch.NAMES
    back = np.column_stack([c.to_numpy() for c in table.columns])
    np.testing.assert_array_equal(back, samples)


def test_json_and_jsonl_write_nan_as_null(samples: np.ndarray) -> None:
    cols = ["t", "meas_Fz", "ktrue_x"]
    doc = json.loads(b"".join(iter_json(blocks_of(samples), ch.NAMES, columns=cols, t1=0.9)))
    want = expected(samples, cols, 0.0, 0.9, 1)
    assert doc["columns"] == cols
    assert doc["units"] == {"t": "s", "meas_Fz": "N", "ktrue_x": "N/m"}
    assert doc["rows"] == len(want) and doc["truncated"] is False
    data = np.array(doc["data"], dtype=float)  # null → nan
    np.testing.assert_array_equal(data, want)
    lines = b"".join(iter_jsonl(blocks_of(samples), ch.NAMES, columns=cols, t1=0.9)).splitlines()
    rows = [json.loads(line) for line in lines]
    assert len(rows) == len(want)
    assert rows[5]["meas_Fz"] == want[5, 1] and rows[5]["ktrue_x"] is None


def test_unknown_channel_is_named_before_any_byte() -> None:
    with pytest.raises(ExportError, match=r"unknown channel\(s\): meas_Fw, bogus; valid") as err:
        iter_csv(iter([]), ch.NAMES, columns=["t", "meas_Fw", "bogus"])
    assert "meas_Fz" in str(err.value)  # the valid names are listed
    assert isinstance(err.value, ValueError)
    with pytest.raises(ExportError, match="more than once: t"):
        select(ch.NAMES, ["t", "t"])


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"t0": 2.0, "t1": 1.0}, "after t1"),
        ({"every": 0}, "every must be"),
        ({"max_rows": 0}, "max_rows must be"),
        ({"t0": float("nan")}, "finite"),
        ({"columns": []}, "no channels"),
    ],
)
def test_bad_parameters_raise_at_call(kwargs: dict, message: str) -> None:
    for export in (iter_csv, iter_json, iter_jsonl, iter_parquet):
        with pytest.raises(ExportError, match=message):
            export(iter([]), ch.NAMES, **kwargs)


def test_row_cap_marks_each_format(samples: np.ndarray) -> None:
    cols = ["t", "meas_Fz"]
    csv = b"".join(iter_csv(blocks_of(samples), ch.NAMES, columns=cols, max_rows=300))
    assert csv.decode().splitlines()[-1] == "# truncated at max_rows=300"
    assert len(np.loadtxt(io.BytesIO(csv), delimiter=",", skiprows=1, comments="#")) == 300
    doc = json.loads(b"".join(iter_json(blocks_of(samples), ch.NAMES, columns=cols, max_rows=300)))
    assert doc["rows"] == 300 and doc["truncated"] is True and len(doc["data"]) == 300
    lines = b"".join(iter_jsonl(blocks_of(samples), ch.NAMES, columns=cols, max_rows=300))
    assert json.loads(lines.splitlines()[-1]) == {"truncated": True, "rows": 300, "max_rows": 300}
    pq_bytes = b"".join(iter_parquet(blocks_of(samples), ch.NAMES, columns=cols, max_rows=300))
    parquet = pq.ParquetFile(pa.BufferReader(pq_bytes))
    assert parquet.metadata.num_rows == 300
    assert parquet.metadata.metadata[b"hexatest.truncated"] == b"true"


def test_row_cap_exactly_met_is_not_truncation(samples: np.ndarray) -> None:
    n = len(samples)
    doc = json.loads(b"".join(iter_json(blocks_of(samples), ch.NAMES, columns=["t"], max_rows=n)))
    assert doc["rows"] == n and doc["truncated"] is False
    at_block_edge = BLOCK_ROWS * 2  # the cap falls on a block boundary, more rows follow
    doc = json.loads(
        b"".join(iter_json(blocks_of(samples), ch.NAMES, columns=["t"], max_rows=at_block_edge))
    )
    assert doc["rows"] == at_block_edge and doc["truncated"] is True


@pytest.mark.parametrize(
    ("t0", "t1", "every"), [(None, None, 1), (0.3, 1.7, 1), (0.3, 1.7, 7), (2.0, None, 4)]
)
def test_planned_rows_matches_the_stream(
    samples: np.ndarray, t0: float | None, t1: float | None, every: int
) -> None:
    kwargs = {"t0": t0, "t1": t1, "every": every}
    doc = json.loads(b"".join(iter_json(blocks_of(samples), ch.NAMES, columns=["t"], **kwargs)))
    planned = planned_rows(len(samples), PERIOD_S, **kwargs)
    assert doc["rows"] <= planned <= doc["rows"] + 1
    with pytest.raises(RowLimitExceeded, match=f"{planned} rows") as err:
        check_row_cap(planned, planned - 1)
    assert err.value.rows == planned and err.value.max_rows == planned - 1
    check_row_cap(planned, planned)


class CountingBlocks:
    """200 blocks of 1,000 rows, made on demand; counts how many were taken."""

    def __init__(self, blocks: int = 200, rows: int = 1_000) -> None:
        self.blocks, self.rows, self.taken = blocks, rows, 0

    def __iter__(self) -> Iterator[np.ndarray]:
        for b in range(self.blocks):
            self.taken += 1
            block = np.zeros((self.rows, ch.N_CHANNELS))
            block[:, 0] = (b * self.rows + np.arange(self.rows)) * PERIOD_S
            yield block


@pytest.mark.parametrize("export", [iter_csv, iter_jsonl, iter_json, iter_parquet])
def test_streams_read_blocks_lazily(export) -> None:
    source = CountingBlocks()
    stream = export(source, ch.NAMES, columns=["t", "meas_Fz"])
    assert source.taken == 0  # nothing read at call time
    size = 0
    for chunk in stream:
        size += len(chunk)
        if source.taken:
            break
    # The first data chunk left after at most one Parquet row group of blocks, not the run.
    assert 1 <= source.taken <= 10
    rest = sum(len(c) for c in stream)
    assert source.taken == source.blocks and size + rest > 0


def test_reading_stops_after_t1() -> None:
    source = CountingBlocks()
    rows = b"".join(iter_csv(source, ch.NAMES, columns=["t"], t1=5.0)).splitlines()
    assert len(rows) == 1 + 5_001
    assert source.taken == 6  # block 5 holds t = 5 s and ends past t1: no block after it is read
