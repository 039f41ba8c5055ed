"""Load: the reduced load test of benchmarks/bench_load.py (10 clients, 4 streams, 10 s).

The real console under uvicorn with a paced run live: every request and stream succeeds, and the
load makes the engine miss no more control deadlines than the same run does without it.

The acceptance figure is stricter: no deadline missed during the load (``make bench-load`` exits
1 otherwise). This shared two-core VM misses a few deadlines with no load at all (other jobs,
hypervisor steal), so the test compares with the 5 s quiet window the script measures first.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from benchmarks.bench_load import Load, console, report, run_load

pytestmark = pytest.mark.slow


def test_api_and_live_streams_under_load_leave_the_engine_on_time(tmp_path: Path) -> None:
    # the run goes on to be measured: the deadline watchdog is host-stall tolerant (conftest)
    load = Load(clients=10, streams=4, duration_s=10.0, export_every_s=2.0, quiet_s=5.0)
    with console(tmp_path / "data") as c:
        result = run_load(c, load)
    text = report(result)
    assert result.errors == [], text
    assert result.requests > 10 * 10, text  # ≥ 1 request per client and second
    assert result.exports >= 3, text
    assert result.frames > 4 * 10 * 10, text  # ≥ 10 frames/s per stream (30 Hz nominal)
    noise = 2 * result.missed_while_quiet * load.duration_s / load.quiet_s + 5
    assert result.missed_during_load <= noise, text
