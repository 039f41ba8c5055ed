"""Cycle summaries, packed: one ``cycle_blocks`` row per run, channel and run of consecutive cycles.

A fatigue test has up to 10^7 cycles; one table row per cycle was 115 B on SQLite (~1.15 GB).
A block holds up to :data:`BLOCK` consecutive cycles of one channel as little-endian columns
(float64 times, float32 values, byte-shuffled and zlib-compressed: 15.7 B a cycle all-in,
measured in tests/server/test_fatigue_runs.py). The codec is :mod:`.cycle_codec`; the writer
keeps each channel's last block open and rewrites it with each commit (:mod:`.cycle_append`);
readers decode only the blocks that hold the rows asked for (:mod:`.cycle_read`). Import from
here.
"""

from __future__ import annotations

from .cycle_append import Appender
from .cycle_codec import BLOCK, CHAINED, PAIRED, VALUES, Cycle, decode, encode
from .cycle_read import count, last_cycle, read, waveform_count

__all__ = [
    "BLOCK",
    "CHAINED",
    "PAIRED",
    "VALUES",
    "Appender",
    "Cycle",
    "count",
    "decode",
    "encode",
    "last_cycle",
    "read",
    "waveform_count",
]
