"""Text exports: CSV, JSON lines and one JSON document, streamed block by block.

Each public function validates its parameters when called (raising ExportError at once, before
a response has started) and returns a lazy iterator of ``bytes`` chunks, one per block.
"""

from __future__ import annotations

import json
from collections.abc import Iterator, Mapping, Sequence
from typing import Any

import numpy as np

from .window import (
    Array,
    Blocks,
    StreamStatus,
    Window,
    column_names,
    column_units,
    iter_rows,
    make_window,
)


def _csv_lines(rows: Array) -> bytes:
    # repr() is the shortest string that reads back to the same float64: exact and compact.
    return "".join(",".join(map(repr, r)) + "\n" for r in rows.tolist()).encode()


def _json_rows(rows: Array) -> list[list[Any]]:
    if np.isfinite(rows).all():
        return rows.tolist()
    # JSON has no NaN or infinity: write null.
    return np.where(np.isfinite(rows), rows, None).tolist()


def iter_csv(
    blocks: Blocks,
    names: Sequence[str],
    *,
    columns: Sequence[str] | None = None,
    t0: float | None = None,
    t1: float | None = None,
    every: int = 1,
    max_rows: int | None = None,
    units_row: bool = False,
    units: Mapping[str, str] | None = None,
) -> Iterator[bytes]:
    """CSV: a header of channel names, optionally a second header of units, one line per row.

    Values are SI and exact (shortest round-trip repr of each float64); NaN is ``nan``. When the
    row cap cuts the stream, the last line is ``# truncated at max_rows=N``.

    Args:
        blocks: sample blocks (rows × len(names)) in time order, read one at a time.
        names: the channel name of every block column.
        columns: channels to export, in this order; None: all.
        t0: first time to export [s], inclusive; None: from the start.
        t1: last time to export [s], inclusive; None: to the end.
        every: keep every n-th row of the time range.
        max_rows: stop after this many rows (see the package docstring).
        units_row: write a second header line with the units.
        units: channel → unit; default engine.channels.UNITS.

    Raises:
        ExportError: unknown channel or invalid range, decimation or cap.
    """
    window = make_window(names, columns=columns, t0=t0, t1=t1, every=every, max_rows=max_rows)
    return _csv(blocks, names, window, units_row=units_row, units=units)


def _csv(
    blocks: Blocks,
    names: Sequence[str],
    window: Window,
    *,
    units_row: bool,
    units: Mapping[str, str] | None,
) -> Iterator[bytes]:
    header = column_names(names, window)
    yield (",".join(header) + "\n").encode()
    if units_row:
        yield (",".join(column_units(header, units).values()) + "\n").encode()
    status = StreamStatus()
    for rows in iter_rows(blocks, names, window, status):
        yield _csv_lines(rows)
    if status.truncated:
        yield f"# truncated at max_rows={window.max_rows}\n".encode()


def iter_jsonl(
    blocks: Blocks,
    names: Sequence[str],
    *,
    columns: Sequence[str] | None = None,
    t0: float | None = None,
    t1: float | None = None,
    every: int = 1,
    max_rows: int | None = None,
) -> Iterator[bytes]:
    """JSON lines: one object ``{channel: value}`` per row, NaN as null.

    When the row cap cuts the stream, a last line ``{"truncated": true, "rows", "max_rows"}``
    follows. Arguments as :func:`iter_csv`.

    Raises:
        ExportError: unknown channel or invalid range, decimation or cap.
    """
    window = make_window(names, columns=columns, t0=t0, t1=t1, every=every, max_rows=max_rows)
    return _jsonl(blocks, names, window)


def _jsonl(blocks: Blocks, names: Sequence[str], window: Window) -> Iterator[bytes]:
    header = column_names(names, window)
    status = StreamStatus()
    for rows in iter_rows(blocks, names, window, status):
        lines = (json.dumps(dict(zip(header, r, strict=True))) for r in _json_rows(rows))
        yield ("\n".join(lines) + "\n").encode()
    if status.truncated:
        trailer = {"truncated": True, "rows": status.rows, "max_rows": window.max_rows}
        yield (json.dumps(trailer) + "\n").encode()


def iter_json(
    blocks: Blocks,
    names: Sequence[str],
    *,
    columns: Sequence[str] | None = None,
    t0: float | None = None,
    t1: float | None = None,
    every: int = 1,
    max_rows: int | None = None,
    units: Mapping[str, str] | None = None,
) -> Iterator[bytes]:
    """One JSON object ``{"columns", "units", "data": [[row], ...], "rows", "truncated"}``.

    NaN is null. Arguments as :func:`iter_csv`.

    Raises:
        ExportError: unknown channel or invalid range, decimation or cap.
    """
    window = make_window(names, columns=columns, t0=t0, t1=t1, every=every, max_rows=max_rows)
    return _json(blocks, names, window, units)


def _json(
    blocks: Blocks, names: Sequence[str], window: Window, units: Mapping[str, str] | None
) -> Iterator[bytes]:
    header = column_names(names, window)
    unit = json.dumps(column_units(header, units), ensure_ascii=False)
    yield f'{{"columns": {json.dumps(header)}, "units": {unit}, "data": ['.encode()
    status = StreamStatus()
    separator = ""
    for rows in iter_rows(blocks, names, window, status):
        yield (separator + json.dumps(_json_rows(rows))[1:-1]).encode()
        separator = ", "
    yield f'], "rows": {status.rows}, "truncated": {json.dumps(status.truncated)}}}\n'.encode()
