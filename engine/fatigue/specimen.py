"""The fatigue specimen: Masing hysteresis, rainflow–Miner damage, softening and fracture on
one translational axis, linear elastic on the other five DOFs.

Loaded axis a (``x``, ``y`` or ``z``), gauge length L and cross-section A (from the specimen
file: A = k_a·L/E, so the file's elastic stiffness k_a holds exactly; the file is checked to
have A within 2 % of πd²/4): strain ε = δ_a/L, effective stress σ_eff from
:class:`.masing.MasingMaterial`, force F_a = m(t)·A·σ_eff with m(t) = s(D)·(schedule)·(fracture
ramp), the whole-response multiplier of :mod:`engine.specimens.base` times the damage softening
s(D) of :mod:`.damage`. The tangent on
the axis is m·A·(dσ/dε)/L; the other DOFs have m·k_i. Damping stays D = β·m·K0 on the elastic K0.

Each committed step feeds ε to a gated :class:`.counting.ReversalDetector`; each reversal goes to
:class:`.counting.OnlineRainflow`, and each cycle it closes adds count/N_f to the Miner damage D
(:class:`.damage.MinerDamage`, life from :class:`.life.LifeModel` on the cycle's strain
amplitude and effective stresses). D ≥ D0 starts the softening; D ≥ 1 cracks the section (the
base class's ramp to ``residual_factor``). All of it is O(1) amortized per step and
deterministic: the same δ history gives the same forces, cycles and fracture tick.

Torsion is not part of the fatigue law (the rotational DOFs stay elastic): an axial–torsional
(ASTM E2207) law would count an equivalent strain such as von Mises' √(ε² + γ²/3), which is left
for later.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..specimens.base import Array, ArrayIn, FractureCriterion, SpecimenBase, _frozen
from ..specimens.schedule import StiffnessSchedule
from ..units import DOF_NAMES, N_DOF
from .config import FatigueConfig
from .counting import G_COUNTING, G_REV, G_WIDTH, N_GATE, OnlineRainflow, Reversal, ReversalDetector
from .damage import CycleDamage, MinerDamage, Softening
from .life import LifeModel
from .masing import MasingMaterial
from .material import FatigueMaterial

_NO_POINT = (0.0, 0.0, 0.0)  # the detector's start or extreme before it has one


class FatigueSpecimen(SpecimenBase):
    """A diagonal specimen whose loaded axis fatigues (see the module docstring)."""

    _curve_params: Array | None = None  # (E, K', n') as an array, for the compiled substeps

    def __init__(
        self,
        stiffness: Array,
        *,
        axis: int,
        gauge_length_m: float,
        area_m2: float,
        material: FatigueMaterial,
        life: LifeModel,
        softening: Softening | None = None,
        gate_strain: float,
        damping_s: float = 2e-5,
        schedule: StiffnessSchedule | None = None,
        fracture: FractureCriterion | None = None,
    ) -> None:
        """A fatigue specimen.

        Args:
            stiffness: (6,) diagonal stiffness; the loaded axis's entry must be E·A/L.
            axis: loaded translational DOF (0, 1 or 2).
            gauge_length_m: L, strain = δ/L.
            area_m2: A, stress = F/A.
            material: cyclic and strain–life constants.
            life: how a counted cycle's life is computed.
            softening: the end-of-life stiffness loss (default :class:`.damage.Softening`).
            gate_strain: reversal gate; smaller excursions are not counted.
            damping_s: β of D = β·m·K0.
            schedule: optional time ramps of the whole response.
            fracture: residual factor and ramp duration after the crack (and an optional
                ``max_force``); ``plastic_limit`` does not apply.
        """
        k = np.array(stiffness, dtype=np.float64)
        if k.shape != (N_DOF,) or not np.all(k > 0) or not np.all(np.isfinite(k)):
            raise ValueError(f"stiffness must be 6 finite numbers > 0, got {k}")
        if axis not in (0, 1, 2):
            raise ValueError(f"axis={axis} must be a translational DOF (0, 1, 2)")
        if not (gauge_length_m > 0 and area_m2 > 0):
            raise ValueError("gauge_length_m and area_m2 must be > 0")
        if fracture is not None and fracture.plastic_limit is not None:
            raise ValueError("a fatigue specimen breaks by damage: plastic_limit does not apply")
        k_material = material.youngs_modulus_pa * area_m2 / gauge_length_m
        if abs(k[axis] - k_material) > 1e-9 * k_material:
            raise ValueError(
                f"stiffness on {DOF_NAMES[axis]} {k[axis]:.9g} N/m must equal E·A/L = "
                f"{k_material:.9g} N/m"
            )
        self._axis = axis
        self._length = float(gauge_length_m)
        self._area = float(area_m2)
        super().__init__(
            np.diag(k),
            damping_s=damping_s,
            schedule=schedule,
            fracture=fracture or FractureCriterion(),
        )
        self.material = material
        self.life = life
        self.softening = softening or Softening()
        self._kd = _frozen(k)
        self._bk = _frozen(self._beta * k)
        self._ea_l = self._area / self._length  # A/L: tangent = m·(A/L)·dσ/dε
        self._watch_force = fracture is not None and fracture.max_force is not None
        self._masing = MasingMaterial(material.curve())
        self._detector = ReversalDetector(gate_strain)
        self._rainflow = OnlineRainflow()
        self._miner = MinerDamage(life)
        self._reset_state()

    @classmethod
    def from_config(
        cls,
        cfg: FatigueConfig,
        stiffness: Array,
        *,
        gauge_length_m: float,
        diameter_m: float,
        damping_s: float,
        schedule: StiffnessSchedule | None,
        fracture: FractureCriterion | None,
    ) -> FatigueSpecimen:
        """From the file: the file's stiffness wins, so the stress area is A = k·L/E (the
        loader has checked it is within ``stiffness_rtol`` of πd²/4)."""
        material = cfg.material.build()
        k_axis = float(stiffness[cfg.axis_index])
        area = k_axis * gauge_length_m / material.youngs_modulus_pa
        if abs(area - math.pi * diameter_m**2 / 4.0) > cfg.stiffness_rtol * area:
            raise ValueError("the stiffness on the fatigue axis does not match E·πd²/(4L)")
        return cls(
            stiffness,
            axis=cfg.axis_index,
            gauge_length_m=gauge_length_m,
            area_m2=area,
            material=material,
            life=LifeModel(material, cfg.life_model, cfg.mean_stress),
            softening=cfg.softening.build(),
            gate_strain=cfg.gate_strain(),
            damping_s=damping_s,
            schedule=schedule,
            fracture=fracture,
        )

    def _reset_state(self) -> None:
        self._masing.reset()
        self._detector.reset()
        self._rainflow.reset()
        self._miner.reset()
        self._soft = 1.0
        self._softening_started = False

    # -- state for telemetry, reports and tests ------------------------------------------------
    @property
    def axis(self) -> int:
        return self._axis

    @property
    def damage(self) -> float:
        """Miner damage D (≥ 1 once fractured)."""
        return self._miner.damage

    @property
    def cycles(self) -> float:
        """Rainflow cycles counted so far (half cycles as 0.5)."""
        return self._miner.cycles

    @property
    def damage_factor(self) -> float:
        """s(D), the softening multiplier (1 until D0)."""
        return self._soft

    @property
    def last_cycle(self) -> CycleDamage | None:
        return self._miner.last

    @property
    def strain(self) -> float:
        return self._masing.strain

    @property
    def stress_pa(self) -> float:
        """Effective (undamaged-section) stress at the committed step."""
        return self._masing.stress_pa

    def stress_strain(self, force_n: float, displacement_m: float) -> tuple[float, float]:
        """Nominal (σ, ε) for an axial force and displacement: σ = F/A, ε = δ/L."""
        return force_n / self._area, displacement_m / self._length

    # -- the Specimen protocol -----------------------------------------------------------------
    def stiffness_factor(self, t: float) -> float:
        """m(t) = s(D)·schedule·fracture ramp."""
        return self._soft * super().stiffness_factor(t)

    def _tangent(self, axis_modulus_pa: float, m: float) -> Array:
        k = self._kd.copy()
        k[self._axis] = self._ea_l * axis_modulus_pa
        k *= m
        out = np.zeros((6, 6))
        out.ravel()[::7] = k  # the diagonal: np.diag(k) without its Python
        return out

    def evaluate(self, t: float, delta: ArrayIn, delta_dot: ArrayIn) -> tuple[Array, Array]:
        """F_e = m(K δ with the axis on the Masing law + βK0δ̇) and its tangent."""
        m = self.stiffness_factor(t)
        a = self._axis
        sigma, et = self._masing.trial(float(delta[a]) / self._length)
        force = self._kd * delta
        force[a] = self._area * sigma
        force += self._bk * delta_dot
        if m != 1.0:
            force *= m
        if et == self.material.youngs_modulus_pa:
            return force, self._scaled(m)[0]
        return force, self._tangent(et, m)

    def commit(self, t: float, delta: ArrayIn, delta_dot: ArrayIn) -> None:
        """Accept δ: Masing state, reversal → rainflow → Miner damage, softening, fracture."""
        a = self._axis
        eps = float(delta[a]) / self._length
        sigma, _ = self._masing.commit(eps)
        if self._t_fracture is None:
            self._book(t, eps, sigma)
        if self._watch_force and self._t_fracture is None:
            m = self.stiffness_factor(t)
            force = self._kd * delta
            force[a] = self._area * sigma
            self._check_max_force(t, m * force)

    def _book(self, t: float, eps: float, sigma: float) -> None:
        rev = self._detector.update(t, eps, sigma)
        if rev is not None:
            self._damage(rev, t)

    def _damage(self, rev: Reversal, t: float) -> None:
        """A reversal confirmed at ``t``: rainflow → Miner damage → softening, fracture."""
        for cycle in self._rainflow.push(rev):
            self._miner.add(cycle)
        self._after_damage(t)

    # -- the plant's compiled substeps (engine.kernels_plant_fatigue) --------------------------
    @property
    def compiles(self) -> bool:
        """The plant may run this specimen's substeps compiled: no max-force criterion armed
        (its check needs every substep's force in Python)."""
        return not (self._watch_force and self._t_fracture is None)

    def axial_law(self) -> tuple[Array, Array, float, int, float, float, float, Array, Array]:
        """(K_d, βK_d, β, axis, A, L, A/L, (E, K', n'), the Masing state) for the kernel, which
        advances the Masing state in place (:meth:`prepare_substeps` first)."""
        if self._curve_params is None:  # a class default: checkpoints from before it restore
            self._curve_params = np.array(self._masing.params)
        return (
            self._kd, self._bk, self._beta, self._axis, self._area, self._length, self._ea_l,
            self._curve_params, self._masing.state,
        )  # fmt: skip

    def prepare_substeps(self, n: int) -> Array:
        """Before a compiled run of ``n`` substeps: room for n reversals in the Masing memory,
        and the reversal detector's state as the kernel runs it (engine.fatigue.counting, G_*)."""
        self._masing.ensure_capacity(n)
        start, ext, direction = self._detector.state()
        s = _NO_POINT if start is None else (start.value, start.stress_pa, start.t)
        e = _NO_POINT if ext is None else (ext.value, ext.stress_pa, ext.t)
        gate = np.empty(N_GATE)
        gate[:] = (
            float(start is not None), *s, float(direction), *e, self._detector.gate,
            float(self._t_fracture is None), math.nan, math.nan, math.nan,
        )  # fmt: skip
        return gate

    def book_substeps(self, gate: Array, t_reversal: float | None) -> None:
        """After a compiled run: what :meth:`commit` does besides the Masing step (already
        taken). The kernel ran the detector (:meth:`.counting.ReversalDetector.update`, rule
        for rule) on each substep while the specimen counts: its state goes back to the
        detector, and the reversal it confirmed at ``t_reversal`` (None: none) is booked."""
        if gate[G_COUNTING] == 0.0:  # a crack: the detector was not fed
            return
        started, sv, ss, st, d, ev, es, et = gate[:G_WIDTH].tolist()
        start, ext, _ = self._detector.state()
        if start is None and started:  # the start is set once, on the first sample
            start = Reversal(sv, ss, st)
        if d == 0.0:
            ext = None
        elif ext is None or ext.t != et or ext.value != ev:
            ext = Reversal(ev, es, et)
        self._detector.restore(start, ext, int(d))
        if t_reversal is not None:
            rv, rs, rt = gate[G_REV:].tolist()
            self._damage(Reversal(rv, rs, rt), t_reversal)

    def stiffness_factors_at(self, times: Sequence[float], out: Array) -> None:
        """``out[k] = stiffness_factor(times[k])``, in one fill where m cannot depend on t (no
        schedule, no crack: m = s(D)·1, the damage changing only at a reversal)."""
        if self._schedule is None and self._t_fracture is None:
            out[:] = self._soft * 1.0  # stiffness_factor's product, exactly
            return
        for k, t in enumerate(times):
            out[k] = self.stiffness_factor(float(t))

    def _after_damage(self, t: float) -> None:
        d = self._miner.damage
        self._soft = self.softening.factor(d)
        if not self._softening_started and d > self.softening.onset_damage:
            self._softening_started = True
            self._events.append(
                f"fatigue damage D={d:.3f} > {self.softening.onset_damage:g} at t={t:.6f} s "
                f"after {self._miner.cycles:g} cycles: stiffness starts to fall"
            )
        if d >= 1.0:
            last = self._miner.last
            detail = (
                ""
                if last is None
                else f"; last cycle ε_a={last.strain_amplitude:.4g}, σ_a="
                f"{last.stress_amplitude_pa / 1e6:.4g} MPa, N_f={last.cycles_to_failure:.4g}"
            )
            self._crack(
                t,
                f"fatigue on {DOF_NAMES[self._axis]}: Miner damage reached 1 after "
                f"{self._miner.cycles:g} cycles{detail}",
            )

    def true_stiffness(self, t: float) -> Array:
        """m(t) × the committed tangent (axis: A·dσ/dε/L)."""
        m = self.stiffness_factor(t)
        et = self._masing.tangent_pa
        if et == self.material.youngs_modulus_pa:
            return self._scaled(m)[0]
        return self._tangent(et, m)
