"""Load: the reduced load test of benchmarks/bench_load.py (10 clients, 4 streams, 10 s).

The real console under uvicorn with a paced run live: every request and stream succeeds, and the
load makes the engine miss no more control deadlines than the same run does without it.

The acceptance figure is stricter: no deadline missed during the load (``make bench-load`` exits
1 otherwise). This shared two-core VM misses a few deadlines with no load at all (other jobs,
hypervisor steal), so the test compares with the 5 s quiet window the script measures first.
A host stall is sporadic and the quiet window may not see it (CI stop 19: 11 missed in the
load's 10 s, 0 in the quiet 5 s; 0 and 0 in each of six idle reruns), while a console that
starves the engine does so every time: a measurement over its bound is repeated once, and the
test fails only if the second one is over too.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from benchmarks.bench_load import Load, Result, console, report, run_load

pytestmark = pytest.mark.slow

LOAD = Load(clients=10, streams=4, duration_s=10.0, export_every_s=2.0, quiet_s=5.0)


def _noise_bound(result: Result) -> float:
    """The misses the host alone explains: twice the quiet window's rate over the load, plus 5."""
    return 2 * result.missed_while_quiet * LOAD.duration_s / LOAD.quiet_s + 5


def test_api_and_live_streams_under_load_leave_the_engine_on_time(tmp_path: Path) -> None:
    # the run goes on to be measured: the deadline watchdog is host-stall tolerant (conftest)
    texts: list[str] = []
    with console(tmp_path / "data") as c:
        for _ in range(2):
            result = run_load(c, LOAD)
            text = report(result)
            texts.append(text)
            assert result.errors == [], text
            assert result.requests > 10 * 10, text  # ≥ 1 request per client and second
            assert result.exports >= 3, text
            assert result.frames > 4 * 10 * 10, text  # ≥ 10 frames/s per stream (30 Hz nominal)
            if result.missed_during_load <= _noise_bound(result):
                break
    assert result.missed_during_load <= _noise_bound(result), "\n".join(texts)
