"""Uniaxial Masing hysteresis with material memory on the stable Ramberg–Osgood curve.

State: a stack of reversal points ``(ε_k, σ_k)`` above the origin and the current branch
direction d. The first loading follows the cyclic curve itself, σ = σ_RO(ε); every later branch
starts at the last reversal and is the cyclic curve doubled (Masing, Dowling eq. 12.55)::

    σ = σ_k + d · 2 σ_RO(|ε − ε_k| / 2),    dσ/dε = 1 / ε_RO'(|σ − σ_k| / 2)

Memory (Dowling §12.6): when a branch passes the reversal ε_{k−1} from which the previous branch
started, the inner loop ``(k−1, k)`` has closed, both points are dropped and the path continues on
the older branch; the branch from the first reversal ε_1 rejoins the cyclic curve at −ε_1.
So closed loops are exact, a larger excursion wipes out the memory of smaller ones, and the
stress for a given strain history depends only on its reversal points, not on the step size.

``trial`` has no side effects on the law's state (the plant may evaluate several trial states
per step; only the curve inverse's warm start is remembered); ``commit`` accepts the step. The
law runs compiled on a state array (:mod:`.kernels_masing`), the one the plant's compiled
substeps will advance. Rate-independent; the stable curve is used from the first cycle (no
cyclic hardening or softening transient).
"""

from __future__ import annotations

import numpy as np

from . import kernels_masing as km
from .material import RambergOsgood


class MasingMaterial:
    """1-D Masing element: ``trial(ε) → (σ, dσ/dε)``, ``commit(ε)``.

    ``state`` is the element's whole state (layout in :mod:`.kernels_masing`); a compiled caller
    advances it in place and calls :meth:`ensure_capacity` first.
    """

    def __init__(self, curve: RambergOsgood) -> None:
        self.curve = curve
        self._params = (float(curve.e_pa), float(curve.k_pa), float(curve.n))
        self._out = np.empty(2)
        self.reset()

    def reset(self) -> None:
        self.state = km.new_state(self.curve.e_pa)

    def __setstate__(self, state: dict[str, object]) -> None:
        """Unpickled; a checkpoint from before the compiled law (its reversal lists and
        scalars) is converted, so an interrupted run saved then still recovers."""
        if "state" not in state:
            curve = state["curve"]
            assert isinstance(curve, RambergOsgood)
            rev_e, rev_s = state["_rev_e"], state["_rev_s"]
            assert isinstance(rev_e, list) and isinstance(rev_s, list)
            st = km.new_state(curve.e_pa, max(16, len(rev_e)))
            cap = (len(st) - km.REV) // 2
            for key, index in (("_e", km.E), ("_s", km.S), ("_tangent", km.TAN), ("_dir", km.DIR),
                               ("_memo_x", km.MEMO_X), ("_memo_s", km.MEMO_S)):  # fmt: skip
                st[index] = float(state[key])  # type: ignore[arg-type]
            st[km.N_REV] = len(rev_e)
            st[km.REV : km.REV + len(rev_e)] = rev_e
            st[km.REV + cap : km.REV + cap + len(rev_s)] = rev_s
            state = {
                "curve": curve,
                "_params": (float(curve.e_pa), float(curve.k_pa), float(curve.n)),
                "_out": np.empty(2),
                "state": st,
            }
        self.__dict__.update(state)

    # -- committed state ---------------------------------------------------------------------
    @property
    def strain(self) -> float:
        return float(self.state[km.E])

    @property
    def stress_pa(self) -> float:
        return float(self.state[km.S])

    @property
    def tangent_pa(self) -> float:
        """dσ/dε at the committed state."""
        return float(self.state[km.TAN])

    @property
    def reversal_count(self) -> int:
        """Reversal points held in memory (open, not yet closed loops)."""
        return int(self.state[km.N_REV])

    @property
    def params(self) -> tuple[float, float, float]:
        """(E, K', n') of the curve, as the kernels take them."""
        return self._params

    def ensure_capacity(self, spare: int) -> None:
        """Room for ``spare`` more reversals (a compiled caller's steps can each push one)."""
        while (len(self.state) - km.REV) // 2 < int(self.state[km.N_REV]) + spare:
            self.state = km.grown(self.state)

    # -- the law -----------------------------------------------------------------------------
    def trial(self, eps: float) -> tuple[float, float]:
        """(σ, dσ/dε) for a trial strain; no side effects on the law's state."""
        e, k, n = self._params
        return km.trial(self.state, eps, e, k, n)

    def commit(self, eps: float) -> tuple[float, float]:
        """Accept the step to ``eps``; returns (σ, dσ/dε)."""
        e, k, n = self._params
        out = self._out
        while not km.commit(self.state, eps, e, k, n, out):
            self.state = km.grown(self.state)
        return float(out[0]), float(out[1])
