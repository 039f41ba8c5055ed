"""The compiled Masing element (engine.fatigue.kernels_masing) behind MasingMaterial: its state
array grows with the reversal memory, and an old checkpoint's element restores."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from engine.fatigue import MasingMaterial, RambergOsgood
from engine.fatigue import kernels_masing as km

CURVE = RambergOsgood(207e9, 1996e6, 0.135)


def _decaying(mat: MasingMaterial, reversals: int) -> list[tuple[float, float]]:
    """Alternating strain peaks of decreasing size: each one is a new reversal (no loop
    closes), so the memory grows by one per peak."""
    out = []
    for k in range(reversals + 1):
        out.append(mat.commit(0.01 * 0.95**k * (1 if k % 2 == 0 else -1)))
    return out


def test_the_memory_grows_past_the_initial_capacity() -> None:
    mat = MasingMaterial(CURVE)
    cap0 = (len(mat.state) - km.REV) // 2
    _decaying(mat, 3 * cap0)
    assert mat.reversal_count == 3 * cap0
    assert (len(mat.state) - km.REV) // 2 >= 3 * cap0
    # a step beyond the first peak wipes the whole memory out: back on the cyclic curve
    sigma, _ = mat.commit(0.012)
    assert mat.reversal_count == 0
    assert sigma == pytest.approx(CURVE.stress(0.012), rel=1e-12)


def test_ensure_capacity_makes_room_without_changing_the_law() -> None:
    a, b = MasingMaterial(CURVE), MasingMaterial(CURVE)
    b.ensure_capacity(100)
    assert (len(b.state) - km.REV) // 2 >= 100
    assert _decaying(a, 40) == _decaying(b, 40)


def test_a_checkpoint_from_before_the_compiled_law_restores() -> None:
    """The pickled attributes of the pure-Python element (session 14 and before)."""
    mat = MasingMaterial(CURVE)
    history = (0.004, -0.003, 0.002, -0.001)
    for e in history:
        mat.commit(e)
    n = mat.reversal_count
    cap = (len(mat.state) - km.REV) // 2
    old = {
        "curve": CURVE,
        "_rev_e": list(mat.state[km.REV : km.REV + n]),
        "_rev_s": list(mat.state[km.REV + cap : km.REV + cap + n]),
        "_dir": int(mat.state[km.DIR]),
        "_e": mat.strain,
        "_s": mat.stress_pa,
        "_tangent": mat.tangent_pa,
        "_memo_x": float(mat.state[km.MEMO_X]),
        "_memo_s": float(mat.state[km.MEMO_S]),
    }
    restored = MasingMaterial.__new__(MasingMaterial)
    restored.__setstate__(old)
    restored = pickle.loads(pickle.dumps(restored))
    assert restored.reversal_count == n == 3
    for e in (0.0015, -0.005, 0.006):
        assert restored.commit(e) == mat.commit(e)
    assert np.array_equal(restored.state[: km.REV], mat.state[: km.REV])
