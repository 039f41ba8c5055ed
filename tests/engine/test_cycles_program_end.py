"""The program's end in the cycle count (engine.cycles): a program of whole cycles ends on a
crossing that is never sampled, since that instant is the unload's first row."""

from __future__ import annotations

import numpy as np
import pytest

from engine import channels as ch
from engine.commands import Program, Square, Triangle
from engine.cycles import CycleCounter
from engine.states import STATE_CODES, RunState

DT = 1e-3
RUNNING, STOPPING = STATE_CODES[RunState.RUNNING], STATE_CODES[RunState.STOPPING]
PAUSED = STATE_CODES[RunState.PAUSED]


def _run_rows(program: Program, stop_s: float, unload_s: float = 0.1) -> np.ndarray:
    """Rows as a run records them: the program until ``stop_s`` (RUNNING), then a controlled
    unload from the last command to zero (STOPPING), ending on zero."""
    n_prog = round(stop_s / DT)
    t = np.arange(n_prog) * DT
    cmd = program.sample_many(t)
    n_unload = round(unload_s / DT) + 1
    frac = 1.0 - np.arange(n_unload) / (n_unload - 1)
    last = cmd[-1]
    rows = np.zeros((n_prog + n_unload, ch.N_CHANNELS))
    rows[:, 0] = np.arange(n_prog + n_unload) * DT
    rows[:n_prog, ch.span("cmd")] = cmd
    rows[n_prog:, ch.span("cmd")] = last * frac[:, None]
    rows[:, ch.span("meas")] = rows[:, ch.span("cmd")]
    rows[:, ch.span("disp")] = rows[:, ch.span("cmd")] / 2e8
    rows[:n_prog, ch.INDEX["state"]] = RUNNING
    rows[n_prog:, ch.INDEX["state"]] = STOPPING
    return rows


def _count(program: Program, rows: np.ndarray, block: int = 97) -> list:
    counter = CycleCounter(program)
    out = []
    for k in range(0, rows.shape[0], block):  # the result must not depend on the blocks
        out += counter.feed(rows[k : k + block])
    return [c for c in out if c.channel == "Fz"]


@pytest.mark.parametrize(
    ("segment", "cycles"),
    [
        (Triangle(amplitude=20e3, frequency_hz=2.5), 5),
        (Square(amplitude=20e3, frequency_hz=3.0), 6),
    ],
)
@pytest.mark.parametrize("last_row", [True, False])
def test_a_program_of_whole_cycles_counts_them_all(segment, cycles: int, last_row: bool) -> None:
    """With or without a row for the unload's last instant (the previous state timing records
    none), the last cycle ends at the program's end, and the unload is no cycle."""
    program = Program({"Fz": segment}, duration_s=2.0)
    rows = _run_rows(program, 2.0)
    if not last_row:
        rows = rows[:-1]
    counted = _count(program, rows)
    assert len(counted) == cycles
    assert counted[-1].t_end == pytest.approx(2.0)
    assert counted[-1].valley == pytest.approx(-20e3)  # the program's, not the unload's


def test_a_stop_part_way_through_a_cycle_leaves_it_open() -> None:
    program = Program({"Fz": Triangle(amplitude=20e3, frequency_hz=2.5)}, duration_s=2.0)
    rows = _run_rows(program, 1.9)  # stopped at 3/4 of the fifth cycle, near its valley
    assert len(_count(program, rows)) == 4


def test_a_pause_does_not_make_a_part_cycle_whole() -> None:
    """Paused for 1 s a tenth of a period into the fifth cycle, then stopped: the cycle has run
    0.1 s of its 0.4 s, whatever the wall clock says."""
    program = Program({"Fz": Triangle(amplitude=20e3, frequency_hz=2.5)}, duration_s=2.0)
    rows = _run_rows(program, 1.7)
    n_prog, n_pause = round(1.7 / DT), round(1.0 / DT)
    held = np.repeat(rows[n_prog - 1 : n_prog], n_pause, axis=0)
    held[:, ch.INDEX["state"]] = PAUSED
    rows = np.concatenate([rows[:n_prog], held, rows[n_prog:]])
    rows[:, 0] = np.arange(rows.shape[0]) * DT
    assert len(_count(program, rows)) == 4
