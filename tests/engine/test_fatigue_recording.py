"""The fatigue run's recording filter: waveforms of the logged cycles, a summary of every cycle.

Synthetic rows of the hcf profile's program (preload ramp, then Fz sine at 20 Hz sampled at
1 kHz; the measured load is the command and the displacement load/k), fed in blocks of varying
size: what is kept does not depend on how the rows are cut into blocks.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from engine import channels as ch
from engine.fatigue import LogSchedule, WaveformLog, WaveformLogSpec
from engine.profile import profile_from_dict
from engine.states import STATE_CODES, RunState

PROFILES = Path(__file__).resolve().parents[2] / "profiles"
DT = 1e-3
F_HZ = 20.0
K = 2.0e8  # N/m


def program(**log: object):
    doc = yaml.safe_load((PROFILES / "hcf.yaml").read_text())
    doc["duration_s"] = 40.0
    doc["fatigue"].update(runout_cycles=300, log=log or {"waveforms": "1-2-5"})
    return profile_from_dict(doc)


def rows(duration_s: float, stop_at_s: float | None = None) -> np.ndarray:
    prof = program()
    t = np.arange(round(duration_s / DT)) * DT
    out = np.zeros((t.size, ch.N_CHANNELS))
    cmd = prof.program("sine").sample_many(t)
    out[:, 0] = t
    out[:, ch.span("cmd")] = cmd
    out[:, ch.span("meas")] = cmd
    out[:, ch.span("disp")] = cmd / K
    out[:, ch.INDEX["state"]] = STATE_CODES[RunState.RUNNING]
    if stop_at_s is not None:
        out[t >= stop_at_s, ch.INDEX["state"]] = STATE_CODES[RunState.STOPPING]
    return out


def feed(log: WaveformLog, data: np.ndarray, sizes: list[int]) -> tuple[np.ndarray, list]:
    kept, cycles, i, k = [], [], 0, 0
    while i < data.shape[0]:
        n = sizes[k % len(sizes)]
        out, cs = log.feed(data[i : i + n])
        kept.append(out)
        cycles += cs
        i, k = i + n, k + 1
    kept.append(log.finish())
    return np.concatenate(kept), cycles


def stored(t: np.ndarray, cycles: list, n: int) -> float:
    """The fraction of cycle n's rows (its summary's [t_start, t_end)) that were kept."""
    c = next(c for c in cycles if c.channel == "Fz" and c.cycle == n)
    assert abs(c.t_start - (1.0 + (n - 1) / F_HZ)) < 1.5 * DT  # cycle 1 follows the ramp
    inside = np.count_nonzero((t >= c.t_start) & (t < c.t_end))
    return inside / round((c.t_end - c.t_start) / DT)


@pytest.mark.parametrize("sizes", [[10], [250], [7, 333, 1, 50], [100_000]])
def test_keeps_logged_cycles_the_preload_and_the_end(sizes: list[int]) -> None:
    stop = 1.0 + 230 / F_HZ  # the run leaves RUNNING after 230 cycles
    data = rows(stop + 0.2, stop_at_s=stop)
    prof = program()
    log = prof.waveform_log("sine")
    assert log is not None
    kept, cycles = feed(log, data, sizes)
    t = kept[:, 0]
    assert np.all(np.diff(t) > 0)
    fz = [c for c in cycles if c.channel == "Fz"]
    assert [c.cycle for c in fz] == list(range(1, len(fz) + 1))
    assert len(fz) >= 229  # every complete cycle (the one cut by the stop stays open)
    # 50 samples a cycle: the sampled peak is within 0.2 % of the range of mean + amplitude
    assert all(abs(c.peak - (34405.6 + 28150.0)) < 0.002 * 56300.0 for c in fz)
    assert all(abs(c.stiffness - K) < 1e-6 * K for c in fz)
    for n in LogSchedule().logged_up_to(229):
        assert stored(t, fz, n) == 1.0, n
    for n in (3, 4, 6, 30, 99, 101, 226):
        assert stored(t, fz, n) == 0.0, n
    for n in (227, 228, 229, 230):  # three before the one the stop ended (230)
        assert stored(t, fz, n) == 1.0, n
    assert np.count_nonzero(t < 1.0) == 1000  # the preload ramp
    assert np.count_nonzero(t >= stop) == 200  # the stopping rows
    assert log.rows_kept == kept.shape[0] and log.rows_seen == data.shape[0]
    assert log.take_released() == [227, 228, 229, 230]


def test_schedule_from_the_profile() -> None:
    log = program(waveforms="1-3", final_cycles=0).waveform_log("sine")
    assert log is not None
    kept, cycles = feed(log, rows(1.0 + 41 / F_HZ), [64])
    t = kept[:, 0]
    for n, share in ((1, 1), (2, 0), (3, 1), (10, 1), (30, 1), (31, 0), (39, 0)):
        assert stored(t, cycles, n) == share, n


@pytest.mark.parametrize("bad", ["1-2-2", "5-2", "0-1", "1,2,5", "1-10", ""])
def test_bad_schedules_are_refused(bad: str) -> None:
    with pytest.raises(ValueError, match="waveforms"):
        WaveformLogSpec(waveforms=bad)
