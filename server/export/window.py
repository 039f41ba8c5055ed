"""Which rows and columns an export holds: channel selection, time range, decimation, row cap."""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from engine import channels as ch

Array = NDArray[np.float64]
Blocks = Iterable[Array]


class ExportError(ValueError):
    """A request the exporter cannot serve as asked (an API maps it to 422)."""


class RowLimitExceeded(ExportError):
    """The export would hold more rows than allowed (an API maps it to 413)."""

    def __init__(self, rows: int, max_rows: int) -> None:
        super().__init__(
            f"the export would hold {rows} rows, more than the limit of {max_rows}; "
            "narrow the time range or decimate with 'every'"
        )
        self.rows = rows
        self.max_rows = max_rows


@dataclass(frozen=True)
class Window:
    """Which rows and columns an export holds (column indices into the block)."""

    columns: tuple[int, ...]
    t0: float | None = None
    t1: float | None = None
    every: int = 1
    max_rows: int | None = None


@dataclass
class StreamStatus:
    """Filled while streaming: rows emitted and whether the row cap cut the stream."""

    rows: int = 0
    truncated: bool = False


def select(names: Sequence[str], wanted: Sequence[str] | None) -> list[int]:
    """Column indices of the wanted channels, in the order asked; all channels when None.

    Raises:
        ExportError: an unknown or repeated channel; the message names it and lists valid ones.
    """
    if wanted is None:
        return list(range(len(names)))
    if not wanted:
        raise ExportError("no channels selected")
    index = {n: i for i, n in enumerate(names)}
    unknown = [w for w in wanted if w not in index]
    if unknown:
        raise ExportError(
            f"unknown channel(s): {', '.join(unknown)}; valid channels: {', '.join(names)}"
        )
    repeated = sorted({w for w in wanted if list(wanted).count(w) > 1})
    if repeated:
        raise ExportError(f"channel(s) asked for more than once: {', '.join(repeated)}")
    return [index[w] for w in wanted]


def make_window(
    names: Sequence[str],
    *,
    columns: Sequence[str] | None = None,
    t0: float | None = None,
    t1: float | None = None,
    every: int = 1,
    max_rows: int | None = None,
) -> Window:
    """Validate the export parameters into a :class:`Window`.

    Raises:
        ExportError: unknown channel, ``t0 > t1``, non-finite times, ``every < 1`` or
            ``max_rows < 1``.
    """
    for label, value in (("t0", t0), ("t1", t1)):
        if value is not None and not math.isfinite(value):
            raise ExportError(f"{label} must be a finite number of seconds, got {value}")
    if t0 is not None and t1 is not None and t0 > t1:
        raise ExportError(f"t0 ({t0} s) is after t1 ({t1} s)")
    if every < 1:
        raise ExportError(f"every must be ≥ 1, got {every}")
    if max_rows is not None and max_rows < 1:
        raise ExportError(f"max_rows must be ≥ 1, got {max_rows}")
    if "t" not in names:
        raise ExportError("the samples have no 't' column")
    return Window(tuple(select(names, columns)), t0, t1, every, max_rows)


def planned_rows(
    total_rows: int, period_s: float, *, t0: float | None, t1: float | None, every: int = 1
) -> int:
    """Rows an export of a whole run will hold, counted without reading the samples.

    Row i of a run is at t = i·period (docs/timeseries.md); half a period of tolerance absorbs
    the rounding of the accumulated ``t``, so the count can exceed the streamed one by a row.

    Args:
        total_rows: rows stored for the run.
        period_s: control period [s].
        t0: first time [s], inclusive; None: from the start.
        t1: last time [s], inclusive; None: to the end.
        every: decimation (keep every n-th row).
    """
    first = 0 if t0 is None else max(0, math.ceil(t0 / period_s - 0.5))
    last = total_rows - 1 if t1 is None else min(total_rows - 1, math.floor(t1 / period_s + 0.5))
    selected = max(0, last - first + 1)
    return -(-selected // max(every, 1))


def check_row_cap(rows: int, max_rows: int | None) -> None:
    """Raise :class:`RowLimitExceeded` when ``rows`` exceeds ``max_rows`` (None: no cap)."""
    if max_rows is not None and rows > max_rows:
        raise RowLimitExceeded(rows, max_rows)


def _in_range(t: Array, window: Window) -> NDArray[np.bool_]:
    keep = np.ones(len(t), dtype=bool)
    if window.t0 is not None:
        keep &= t >= window.t0
    if window.t1 is not None:
        keep &= t <= window.t1
    return keep


def iter_rows(
    blocks: Blocks, names: Sequence[str], window: Window, status: StreamStatus
) -> Iterator[Array]:
    """The selected rows and columns, block by block; blocks with nothing selected are skipped.

    Reads ``blocks`` lazily and stops after the first block that ends past ``window.t1`` or,
    with a row cap, at the first selected row beyond it (``status.truncated`` is then set).

    Raises:
        ValueError: a block whose width is not ``len(names)`` (a store bug, not a request error).
    """
    t_col = list(names).index("t")
    seen = 0  # rows inside the time range so far: the decimation phase across blocks
    for block in blocks:
        if block.ndim != 2 or block.shape[1] != len(names):
            raise ValueError(f"block of shape {block.shape} does not match {len(names)} channels")
        if not len(block):
            continue
        t = block[:, t_col]
        if window.t1 is not None and t[0] > window.t1:
            return
        rows = np.flatnonzero(_in_range(t, window))
        first = (-seen) % window.every
        seen += len(rows)
        rows = rows[first :: window.every]
        if window.max_rows is not None and len(rows) > window.max_rows - status.rows:
            # At the cap, one more selected row (here or in a later block) means truncation.
            status.truncated = True
            rows = rows[: window.max_rows - status.rows]
        if len(rows):
            status.rows += len(rows)
            yield block[np.ix_(rows, window.columns)]
        if status.truncated or (window.t1 is not None and t[-1] > window.t1):
            return  # blocks are in time order: nothing later can be selected


def column_names(names: Sequence[str], window: Window) -> list[str]:
    """The names of the exported columns, in export order."""
    return [names[i] for i in window.columns]


def column_units(names: Sequence[str], units: Mapping[str, str] | None) -> dict[str, str]:
    """Unit of each name (default table: engine.channels.UNITS; unknown names: "")."""
    table = ch.UNITS if units is None else units
    return {n: table.get(n, "") for n in names}
