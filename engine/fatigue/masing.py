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

``trial`` has no side effects (the plant may evaluate several trial states per step);
``commit`` accepts the step. Rate-independent; the stable curve is used from the first cycle
(no cyclic hardening or softening transient).
"""

from __future__ import annotations

from .material import RambergOsgood


class MasingMaterial:
    """1-D Masing element: ``trial(ε) → (σ, dσ/dε)``, ``commit(ε)``."""

    def __init__(self, curve: RambergOsgood) -> None:
        self.curve = curve
        self.reset()

    def reset(self) -> None:
        self._rev_e: list[float] = []  # reversal strains, oldest first (the origin is implied)
        self._rev_s: list[float] = []
        self._dir = 0  # +1 loading, −1 unloading, 0 before the first step
        self._e = 0.0
        self._s = 0.0
        self._tangent = self.curve.e_pa
        self._memo_x = 0.0  # last |strain| solved on the curve, and its |stress|
        self._memo_s = 0.0

    # -- committed state ---------------------------------------------------------------------
    @property
    def strain(self) -> float:
        return self._e

    @property
    def stress_pa(self) -> float:
        return self._s

    @property
    def tangent_pa(self) -> float:
        """dσ/dε at the committed state."""
        return self._tangent

    @property
    def reversal_count(self) -> int:
        """Reversal points held in memory (open, not yet closed loops)."""
        return len(self._rev_e)

    # -- the law -----------------------------------------------------------------------------
    def _resolve(self, eps: float) -> tuple[list[float], list[float], int]:
        """The reversal stack and direction after a step to ``eps`` (the committed lists when
        nothing changes, else fresh ones)."""
        de = eps - self._e
        if de == 0.0:
            return self._rev_e, self._rev_s, self._dir
        d = 1 if de > 0 else -1
        re, rs = self._rev_e, self._rev_s
        if self._dir not in (0, d):  # the committed point is a reversal
            re, rs = [*re, self._e], [*rs, self._s]
        copied = re is not self._rev_e
        while re:
            n = len(re)
            # the strain at which the current branch closes its loop
            closes_at = re[n - 2] if n >= 2 else -re[0]
            if (eps - closes_at) * d < 0:
                break
            if not copied:
                re, rs, copied = list(re), list(rs), True
            del re[max(n - 2, 0) :]
            del rs[max(n - 2, 0) :]
        return re, rs, d

    def _curve_stress(self, strain: float) -> float:
        """|σ_RO| at |strain|, warm-started from (and remembered for) the previous call."""
        x = abs(strain)
        if x == self._memo_x:
            return self._memo_s
        s = self.curve.stress(x, self._memo_s if self._memo_s > 0 else None)
        self._memo_x, self._memo_s = x, s
        return s

    def _stress(self, eps: float, re: list[float], rs: list[float], d: int) -> tuple[float, float]:
        c = self.curve
        if not re:  # on the cyclic curve itself
            s = self._curve_stress(eps)
            return (s if eps >= 0 else -s), 1.0 / c.compliance(s)
        ds_half = self._curve_stress(0.5 * (eps - re[-1]))
        return rs[-1] + d * 2.0 * ds_half, 1.0 / c.compliance(ds_half)

    def trial(self, eps: float) -> tuple[float, float]:
        """(σ, dσ/dε) for a trial strain; no side effects."""
        if eps == self._e:
            return self._s, self._tangent
        re, rs, d = self._resolve(eps)
        return self._stress(eps, re, rs, d)

    def commit(self, eps: float) -> tuple[float, float]:
        """Accept the step to ``eps``; returns (σ, dσ/dε)."""
        if eps == self._e:
            return self._s, self._tangent
        re, rs, d = self._resolve(eps)
        s, t = self._stress(eps, re, rs, d)
        self._rev_e, self._rev_s, self._dir = re, rs, d
        self._e, self._s, self._tangent = eps, s, t
        return s, t
