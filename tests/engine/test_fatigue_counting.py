"""Rainflow counting through the ``rainflow`` package, offline and online (E1049-85)."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from engine import kernels_plant_fatigue as kpf
from engine.fatigue import OnlineRainflow, Reversal, ReversalDetector, count_block
from engine.fatigue import counting as fc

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


def _walk(seed: int, n: int = 400) -> tuple[list[float], list[float], list[float]]:
    """A random walk with plateaus (~20 % repeated values: the first of a tied extreme is the
    reversal): times, values, stresses. Odd seeds step by whole numbers, so that excursions of
    exactly the gate's width (2.0) occur too."""
    rng = np.random.default_rng(seed)
    if seed % 2:
        steps = rng.integers(-2, 3, n).astype(float)
    else:
        steps = rng.normal(0.0, 1.0, n) * (rng.random(n) < 0.8)
    values = np.cumsum(steps).tolist()
    return (np.arange(n) * 1e-3).tolist(), values, (np.array(values) * 7.0).tolist()


@pytest.mark.parametrize("seed", range(20))
def test_the_compiled_gate_detects_what_the_detector_does(seed: int) -> None:
    """gate_update (the plant's compiled fatigue substeps) against ReversalDetector.update: the
    same reversals (value, stress, time) at the same samples and the same state after each."""
    times, values, stresses = _walk(seed)
    det = ReversalDetector(gate=2.0)
    gate = np.zeros(fc.N_GATE)
    gate[fc.G_WIDTH], gate[fc.G_COUNTING] = 2.0, 1.0
    found = 0
    for t, v, s in zip(times, values, stresses, strict=True):
        rev = det.update(t, v, s)
        confirmed = kpf.gate_update(gate, v, s, t)
        assert confirmed == (rev is not None)
        if rev is not None:
            found += 1
            assert (gate[fc.G_REV], gate[fc.G_REV_STRESS], gate[fc.G_REV_T]) == (
                rev.value,
                rev.stress_pa,
                rev.t,
            )
        start, ext, direction = det.state()
        assert start is not None
        assert (gate[fc.G_START], gate[fc.G_START_STRESS], gate[fc.G_START_T]) == (
            start.value,
            start.stress_pa,
            start.t,
        )
        assert gate[fc.G_DIR] == direction
        if ext is not None:
            assert (gate[fc.G_EXT], gate[fc.G_EXT_STRESS], gate[fc.G_EXT_T]) == (
                ext.value,
                ext.stress_pa,
                ext.t,
            )
    assert found > 20
