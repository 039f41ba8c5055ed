"""Parquet export: a ParquetWriter writing into a sink that hands out the bytes as they come."""

from __future__ import annotations

import io
import json
from collections.abc import Iterator, Mapping, Sequence
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from .window import (
    Array,
    Blocks,
    ExportError,
    StreamStatus,
    Window,
    column_names,
    column_units,
    iter_rows,
    make_window,
)

PARQUET_ROW_GROUP_ROWS = 10_000  # rows buffered per row group (~6 MB at 74 channels)


class ChunkSink(io.RawIOBase):
    """A write-only file that keeps what was written until :meth:`drain` takes it."""

    def __init__(self) -> None:
        super().__init__()
        self._chunks: list[bytes] = []
        self._pos = 0

    def writable(self) -> bool:
        return True

    def write(self, b: Any) -> int:
        data = bytes(b)
        self._chunks.append(data)
        self._pos += len(data)
        return len(data)

    def tell(self) -> int:
        return self._pos

    def drain(self) -> bytes:
        """The bytes written since the last drain."""
        out = b"".join(self._chunks)
        self._chunks.clear()
        return out


def parquet_schema(
    header: Sequence[str],
    *,
    units: Mapping[str, str] | None = None,
    metadata: Mapping[str, Any] | None = None,
) -> pa.Schema:
    """float64 columns with a ``unit`` per field; the run metadata as JSON in the schema."""
    unit = column_units(header, units)
    fields = [pa.field(n, pa.float64(), metadata={"unit": unit[n]}) for n in header]
    meta = {"hexatest.units": json.dumps(unit, ensure_ascii=False)}
    if metadata is not None:
        meta["hexatest.run"] = json.dumps(metadata, ensure_ascii=False, default=str)
    return pa.schema(fields, metadata=meta)


def iter_parquet(
    blocks: Blocks,
    names: Sequence[str],
    *,
    columns: Sequence[str] | None = None,
    t0: float | None = None,
    t1: float | None = None,
    every: int = 1,
    max_rows: int | None = None,
    units: Mapping[str, str] | None = None,
    metadata: Mapping[str, Any] | None = None,
    row_group_rows: int = PARQUET_ROW_GROUP_ROWS,
) -> Iterator[bytes]:
    """Parquet (zstd), one row group per ``row_group_rows`` rows, each yielded once written.

    Every column is float64 with its unit in the field metadata (``unit``); the schema metadata
    holds ``hexatest.units`` and, when given, ``hexatest.run`` (the run metadata as JSON). When
    the row cap cuts the stream, the file metadata has ``hexatest.truncated = "true"``. Other
    arguments as :func:`server.export.iter_csv`.

    Raises:
        ExportError: unknown channel or invalid range, decimation or cap.
    """
    if row_group_rows < 1:
        raise ExportError(f"row_group_rows must be ≥ 1, got {row_group_rows}")
    window = make_window(names, columns=columns, t0=t0, t1=t1, every=every, max_rows=max_rows)
    schema = parquet_schema(column_names(names, window), units=units, metadata=metadata)
    return _parquet(blocks, names, window, schema, row_group_rows)


def _table(rows: Array, schema: pa.Schema) -> pa.Table:
    return pa.Table.from_arrays([pa.array(rows[:, j]) for j in range(rows.shape[1])], schema=schema)


def _parquet(
    blocks: Blocks, names: Sequence[str], window: Window, schema: pa.Schema, group_rows: int
) -> Iterator[bytes]:
    sink = ChunkSink()
    status = StreamStatus()
    pending: list[Array] = []
    pending_rows = 0
    with pq.ParquetWriter(sink, schema, compression="zstd") as writer:
        for rows in iter_rows(blocks, names, window, status):
            pending.append(rows)
            pending_rows += len(rows)
            if pending_rows >= group_rows:
                writer.write_table(_table(np.concatenate(pending), schema))
                pending, pending_rows = [], 0
                yield sink.drain()
        if pending:
            writer.write_table(_table(np.concatenate(pending), schema))
        if status.truncated:
            writer.add_key_value_metadata({"hexatest.truncated": "true"})
    yield sink.drain()
