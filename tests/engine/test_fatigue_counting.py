"""Rainflow counting through the ``rainflow`` package, offline and online (E1049-85)."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from engine.fatigue import OnlineRainflow, Reversal, ReversalDetector, count_block

# ASTM E1049-85 (2011) Fig. 6 / Table 4, the rainflow example: peaks and valleys in units.
ASTM_SEQUENCE = [-2, 1, -3, 5, -1, 3, -4, 4, -2]
ASTM_COUNTS = {3: 0.5, 4: 1.5, 6: 0.5, 8: 1.0, 9: 0.5}  # range → cycles


def _by_range(cycles: list[tuple[float, float]]) -> dict[float, float]:
    out: Counter[float] = Counter()
    for rng, count in cycles:
        out[rng] += count
    return dict(out)


def test_block_count_matches_astm_example() -> None:
    assert _by_range([(r, c) for r, _m, c in count_block(ASTM_SEQUENCE)]) == ASTM_COUNTS


def _online(values: list[float]) -> list[tuple[float, float, float]]:
    rf = OnlineRainflow()
    out = []
    for i, v in enumerate(values):
        out += rf.push(Reversal(v, 0.0, float(i)))
    out += rf.flush()
    return [(c.range, c.mean, c.count) for c in out]


def test_online_count_matches_astm_example() -> None:
    assert _by_range([(r, c) for r, _m, c in _online(ASTM_SEQUENCE)]) == ASTM_COUNTS


@given(st.lists(st.integers(-50, 50), min_size=2, max_size=200))
@settings(max_examples=200, deadline=None)
def test_online_equals_block_on_any_history(raw: list[int]) -> None:
    """Reversals fed one by one and flushed give the package's cycles (same range, mean, count)."""
    rev: list[float] = []
    for v in raw:  # make a strictly alternating reversal sequence
        if rev and v == rev[-1]:
            continue
        if len(rev) >= 2 and (rev[-1] - rev[-2]) * (v - rev[-1]) > 0:
            rev[-1] = v
        else:
            rev.append(v)
    if len(rev) < 3:
        return  # the package counts nothing in a two-point history (it drops the last point)
    assert sorted(_online(rev)) == sorted(count_block(rev))


def test_constant_amplitude_gives_one_cycle_per_period() -> None:
    rf = OnlineRainflow()
    total = 0.0
    for i in range(2001):
        total += sum(c.count for c in rf.push(Reversal(1.0 if i % 2 else -1.0, 0.0, i)))
    assert total == pytest.approx(1000.0, abs=0.5)
    assert len(rf.residue) == 2  # the stack stays short: O(1) per reversal


def test_detector_gate_ignores_dither_and_keeps_extremes() -> None:
    det = ReversalDetector(gate=0.1)
    samples = [0.0, 0.5, 1.0, 0.97, 1.0, 0.95, 0.5, -1.0, -0.96, -1.0, 0.0, 1.0]
    found = [r.value for t, v in enumerate(samples) if (r := det.update(t, v, 10 * v))]
    assert found == [0.0, 1.0, -1.0]  # the start point, then the confirmed extremes
    pending = det.pending()
    assert pending is not None and pending.value == 1.0


@pytest.mark.parametrize("seed", range(20))
def test_a_run_of_samples_detects_what_one_sample_at_a_time_does(seed: int) -> None:
    """update_until_reversal (the plant's substeps, 8 a tick) against update: the same
    reversals at the same samples and the same state after, on random walks with plateaus
    (equal values: the first of a tied extreme is the reversal) and runs of every length."""
    rng = np.random.default_rng(seed)
    steps = rng.normal(0.0, 1.0, 400) * (rng.random(400) < 0.8)  # ~20 % repeated values
    values = np.cumsum(steps).tolist()
    times = (np.arange(400) * 1e-3).tolist()
    stresses = (np.array(values) * 7.0).tolist()
    one, run = ReversalDetector(gate=2.0), ReversalDetector(gate=2.0)
    expected = [(i, r) for i, r in enumerate(one.update(t, v, s) for t, v, s in
                zip(times, values, stresses, strict=True)) if r is not None]  # fmt: skip
    got, i, lengths = [], 0, rng.integers(1, 12, 400)
    for length in lengths:  # the samples in runs of random length, as the kernel hands them
        end = min(i + int(length), len(values))
        while i < end:
            rev, i = run.update_until_reversal(times[:end], values[:end], stresses[:end], i)
            if rev is not None:
                got.append((i - 1, rev))
        if i >= len(values):
            break
    assert len(expected) > 20
    assert got == expected
    assert run.gate_values() == one.gate_values()
    assert run.pending() == one.pending()
