"""``hexatest simulate`` on a fatigue profile (the CLI, as an engineer runs it).

The rows go through the profile's waveform log as in the console: timeseries.csv holds the
logged cycles only (not the 180,000 ticks of the LCF test), cycles.csv the summary of every
cycle, numbered without a gap; the test ends by its load-drop criterion near the preset's
Coffin–Manson life (192 cycles at ε_a = 2 %) with exit status 0, and the plots are written.
"""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow
REPO = Path(__file__).resolve().parents[2]
COFFIN_MANSON_CYCLES = 192


def test_simulate_lcf_keeps_the_logged_cycles_and_every_summary(tmp_path: Path) -> None:
    out = tmp_path / "lcf"
    cmd = [sys.executable, "-m", "server.cli", "simulate", "lcf", "--out", str(out)]
    done = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=600, check=False)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "load amplitude dropped" in done.stdout
    summary = json.loads((out / "summary.json").read_text())
    fatigue = summary["fatigue"]
    n = fatigue["cycles_done"]
    assert 0.8 * COFFIN_MANSON_CYCLES < n < 1.2 * COFFIN_MANSON_CYCLES, n
    with (out / "cycles.csv").open() as f:
        numbers = [int(r["cycle"]) for r in csv.DictReader(f) if r["channel"] == "Fz"]
    assert numbers == list(range(1, len(numbers) + 1)) and len(numbers) >= n - 1
    with (out / "timeseries.csv").open() as f:
        rows = sum(1 for _ in f) - 1
    assert rows == fatigue["rows_kept"] and rows < fatigue["ticks"] / 10
    assert fatigue["ticks"] >= 1000 * n  # 1 kHz, 1 Hz cycles: every tick ran, few were kept
    for png in ("cycles.png", "loops.png"):
        assert (out / png).stat().st_size > 10_000
