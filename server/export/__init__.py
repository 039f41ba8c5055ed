"""Streamed exports of a run's samples: CSV, JSON lines, JSON and Parquet.

Input is an iterable of sample blocks (rows × channels, float64, SI units, in time order), as the
store yields them one at a time, plus the channel names of their columns. Every exporter is a
generator of ``bytes`` chunks that reads a block only when it needs the next chunk, so a run is
never held in memory whole; reading stops after the first block that ends past ``t1``.

Filters, applied in this order: the time range ``t0 <= t <= t1`` (seconds, on column ``t``),
decimation (keep every ``every``-th selected row, counted across blocks), the row cap. A cycle
range is a time range: the caller maps cycles to times with the run's cycle table.

Errors: every public ``iter_*`` validates when called, before returning its lazy iterator, and
raises :class:`ExportError` (a ``ValueError``; an API answers 422) naming the bad parameter, e.g.
the unknown channels with the list of valid ones.

Row cap (``max_rows``), in two layers:

1. Before streaming, the caller computes the row count with :func:`planned_rows` (from the run's
   row count and control period: ``t`` advances by exactly one period per row) and calls
   :func:`check_row_cap`, which raises :class:`RowLimitExceeded`. An API maps it to 413 before
   any byte is sent, so a client never gets a silently short file.
2. As a safety net the exporters stop after ``max_rows`` rows and mark the output as truncated:
   CSV ends with a ``# truncated …`` comment line, JSON lines with a final
   ``{"truncated": true, ...}`` object, JSON always carries ``"rows"`` and ``"truncated"`` after
   ``"data"``, Parquet has ``hexatest.truncated = "true"`` in its file metadata.
"""

from .parquet import PARQUET_ROW_GROUP_ROWS, ChunkSink, iter_parquet, parquet_schema
from .text import iter_csv, iter_json, iter_jsonl
from .window import (
    ExportError,
    RowLimitExceeded,
    StreamStatus,
    Window,
    check_row_cap,
    iter_rows,
    make_window,
    planned_rows,
    select,
)

__all__ = [
    "PARQUET_ROW_GROUP_ROWS",
    "ChunkSink",
    "ExportError",
    "RowLimitExceeded",
    "StreamStatus",
    "Window",
    "check_row_cap",
    "iter_csv",
    "iter_json",
    "iter_jsonl",
    "iter_parquet",
    "iter_rows",
    "make_window",
    "parquet_schema",
    "planned_rows",
    "select",
]
