"""TickSampler: the program at the loop's ticks, a chunk at a time, as Program.sample gives it."""

from __future__ import annotations

import numpy as np
import pytest

from engine.tick_sampler import TickSampler

from .test_commands import _mixed_program

DT = 1e-3


def _loop_times(t0: float, n: int) -> list[float]:
    """The times a running loop asks for: t0, then += dt each tick (its float sums)."""
    times, t = [], t0
    for _ in range(n):
        times.append(t)
        t += DT
    return times


def test_the_ticks_of_a_run_are_the_programs_samples_across_chunk_boundaries() -> None:
    prog = _mixed_program()
    sampler = TickSampler(prog, DT, chunk=64)  # 2,101 ticks: 33 chunks, each edge crossed
    times = _loop_times(0.0, 2101)
    got = np.array([sampler.sample(t) for t in times])
    want = np.array([prog.sample(t) for t in times])
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-9)
    # the square's edges fall on the same ticks (a one-tick shift would be a 2A difference)
    np.testing.assert_array_equal(np.sign(got[:, 3]), np.sign(want[:, 3]))


def test_a_time_off_the_chunk_starts_a_new_one_there() -> None:
    """A pause holds the program time, a resumed checkpoint starts anywhere: the sampler
    follows whatever time it is asked for."""
    prog = _mixed_program()
    sampler = TickSampler(prog, DT, chunk=16)
    asked = [*_loop_times(0.0, 5), 0.004, 0.004, *_loop_times(1.2345, 40), *_loop_times(0.1, 3)]
    for t in asked:
        np.testing.assert_allclose(sampler.sample(t), prog.sample(t), rtol=1e-12, atol=1e-9)


def test_each_sample_is_a_new_array() -> None:
    sampler = TickSampler(_mixed_program(), DT)
    a = sampler.sample(0.0)
    a[:] = 1e9  # the caller's to keep or change
    np.testing.assert_allclose(sampler.sample(DT), _mixed_program().sample(DT), atol=1e-9)


def test_a_chunk_is_at_least_one_tick() -> None:
    with pytest.raises(ValueError, match="chunk"):
        TickSampler(_mixed_program(), DT, chunk=0)
