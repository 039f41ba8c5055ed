"""Rigid-body dynamics of the moving platform (paper eq. 4/17) with Pinocchio.

The equation of motion in the project's coordinates (:mod:`engine.units`) is

    M(θ) θ̈ + C(θ, θ̇) θ̇ + G(θ) = J_lᵀ f − F_e

with θ̇ = [v_P; ω] the twist of the platform reference point P in base-frame axes and the
generalised force the wrench [F; M about P] in base-frame axes. This module provides M, the bias
C θ̇ + G and G; the leg forces f (through J_l, :mod:`engine.kinematics`) and the specimen wrench
F_e are applied by the caller.

Model. One Pinocchio free-flyer body for the platform (with grip): mass, COM and principal inertia
from :class:`~engine.machine_config.InertiaConfig`, the principal axes taken parallel to the
platform frame. The upper leg parts (piston tube and load cell) are lumped as point masses at the
spherical joints A_i, so they move rigidly with the platform. Their COM really sits d_u =
``leg_upper_com_from_platform_joint_m`` down the leg and swings with it, so across the leg the
lump overstates their effective mass by m_u (1 − (1 − d_u/l)²): ~1.2 kg per leg at home (3 kg,
0.12 m, l = 0.513 m); along the leg it is exact.

The legs are force elements, not bodies. The lower leg parts (motor and housing) are pinned at the
Hooke joints in the base: they do not move along the leg, so the base carries their weight, and
they only swing with the leg. Across the leg that swing adds an effective mass of about
m_l (d_l/l)² ≈ 0.8 kg per leg (9 kg at 0.15 m), against the 63 kg of the platform and upper parts,
and partly offsets the upper lump's excess. Their velocity terms scale with the square of the swing
rate, which is slow at test-machine speeds. The inertia that does matter along each leg, the
reflected motor inertia J_m (2π/lead)² (~200 kg per leg), is axial and belongs to the actuator
model, not here. This is the paper's eq. (4): the platform only.

Frames. Pinocchio's free-flyer velocity is the body twist in the LOCAL frame, v_pin = X θ̇ with
X = blockdiag(Rᵀ, Rᵀ), and its generalised force is the local wrench τ_pin with power
τ_pinᵀ v_pin = wrenchᵀ θ̇, so wrench = Xᵀ τ_pin. Differentiating v_pin = X θ̇ gives
v̇_pin = X θ̈ + Ẋ θ̇ with Ẋ = blockdiag(Ṙᵀ, Ṙᵀ) and Ṙᵀ = −Rᵀ [ω]×, hence

    Ẋ θ̇ = [−Rᵀ (ω × v_P); −Rᵀ (ω × ω)] = [v_l × ω_l; 0]      (v_l = Rᵀ v_P, ω_l = Rᵀ ω)

Substituting into M_pin v̇_pin + b_pin(q, v_pin) = τ_pin and premultiplying by Xᵀ:

    M = Xᵀ M_pin X,    bias = Xᵀ (M_pin Ẋ θ̇ + b_pin) = Xᵀ rnea(q, X θ̇, Ẋ θ̇).

The Ẋ θ̇ term cancels the ω_l × v_l terms of Pinocchio's local-frame bias: for a single rigid body
the world-axes bias does not depend on v_P (tests check this and the whole result against an
independent Newton–Euler computation).

For a single free-flyer, M_pin (what CRBA returns) is the body's spatial inertia Y in its own
frame, the same for every q. Xᵀ M_pin X is then Y turned by the pure rotation (R, 0),
blockdiag(R, R) Y blockdiag(R, R)ᵀ, which ``pin.SE3(R, 0).act(Y)`` computes by Y's parts (mass,
lever, rotational inertia); the compiled kernel does the same (tests check it against CRBA).

The run loop's fast path, ``terms`` (the plant's and the estimator's, once a tick each), is RNEA
written out for this one body: Newton–Euler about P in base axes,

    bias = [m ω×(ω×c) + m g ẑ;  ω×(I_P ω) + c×(m g ẑ)]      (c = R·lever, I_P about P)

in one compiled call (:func:`engine.kernels_dynamics.platform_terms`): 0.8 µs, where
``pin.rnea`` with its frame conversions (``terms_rnea``, two compiled calls around the binding)
takes 2.7 µs, most of it the binding's argument conversions. Pinocchio stays the model and the
reference: the body's inertia is its composition of the parts, ``gravity`` and ``terms_rnea``
are its algorithms, and tests hold ``terms`` to ``terms_rnea`` and CRBA within 1e-12 relative
over random poses and twists (tests/engine/test_dynamics.py).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from . import kernels_dynamics as kd
from .kinematics import Hexapod, Pose
from .machine_config import InertiaConfig
from .units import GRAVITY_M_S2, N_DOF

Array = NDArray[np.float64]


class PlatformDynamics:
    """Mass matrix, bias and gravity wrench of the platform in base-frame twist coordinates.

    RNEA and generalised gravity each have their own ``pin.Data``: mixing algorithms on one
    ``Data`` has given wrong results in this project (engineering notes). Instances hold a scratch
    buffer and are not thread-safe; the returned arrays are fresh.

    Args:
        inertia: Platform and leg masses from the machine file.
        hexapod: Joint geometry; the upper leg masses sit at its spherical joints ``A``.
    """

    def __init__(self, inertia: InertiaConfig, hexapod: Hexapod) -> None:
        self._args = (inertia, hexapod)
        body = pin.Inertia(
            inertia.platform_mass_kg,
            np.asarray(inertia.platform_com_m, dtype=float),
            np.diag(np.asarray(inertia.platform_inertia_kg_m2, dtype=float)),
        )
        if inertia.leg_upper_mass_kg > 0:
            zero = np.zeros((3, 3))
            for a in hexapod.A:
                body = body + pin.Inertia(inertia.leg_upper_mass_kg, np.array(a, dtype=float), zero)
        self._body = body

        model = pin.Model()
        model.gravity = pin.Motion(np.array([0.0, 0.0, -GRAVITY_M_S2]), np.zeros(3))
        joint = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "platform")
        model.appendBodyToJoint(joint, body, pin.SE3.Identity())
        self._model = model
        self._data_rnea = model.createData()
        self._data_gravity = model.createData()

        self._zero3 = np.zeros(3)
        self._zero6 = np.zeros(N_DOF)
        # Y = M_pin, the same for every q, by its parts (engine.kernels_dynamics.free_flyer_terms)
        self._mass = float(body.mass)
        self._lever = np.array(body.lever, dtype=np.float64)
        self._inertia_c = np.ascontiguousarray(body.inertia, dtype=np.float64)
        self._q = np.zeros(7)  # RNEA's arguments (engine.kernels_dynamics.free_flyer_input)
        self._v = np.zeros(N_DOF)
        self._xdot_v = np.zeros(N_DOF)

    def __reduce__(self) -> tuple[type[PlatformDynamics], tuple[InertiaConfig, Hexapod]]:
        """Pickled as what it is built from (a run's checkpoint): Pinocchio's model and work
        data are rebuilt on unpickling, in well under a millisecond, instead of 200 kB copied."""
        return PlatformDynamics, self._args

    @property
    def body(self) -> tuple[float, Array, Array, float]:
        """(mass, COM lever, rotational inertia about the COM, g): the arguments of
        :func:`engine.kernels_dynamics.platform_terms` after R and θ̇, for a kernel that computes
        :meth:`terms` inside its own call (the estimator's)."""
        return self._mass, self._lever, self._inertia_c, GRAVITY_M_S2

    @property
    def total_mass_kg(self) -> float:
        """Platform plus the six lumped upper leg parts."""
        return float(self._body.mass)

    @property
    def com_platform_m(self) -> Array:
        """Centre of mass of the moving assembly in the platform frame."""
        return np.array(self._body.lever, dtype=float)

    @property
    def pin_model(self) -> pin.Model:
        """The Pinocchio model (one free-flyer joint at P), for cross-checks; do not modify."""
        return self._model

    def mass_matrix(self, pose: Pose) -> Array:
        """Mass matrix M(θ) in base-frame twist coordinates.

        Args:
            pose: Platform pose.

        Returns:
            (6, 6) symmetric positive-definite matrix [[m I, −m[c]×], [m[c]×, I_P]] with c the
            COM offset from P and I_P the inertia about P, both in base-frame axes.
        """
        # Xᵀ M_pin X: the spatial inertia transported by the pure rotation (module docstring),
        # as terms computes it (tests check both against CRBA and an independent computation).
        matrix = np.empty((N_DOF, N_DOF))
        kd.free_flyer_terms(
            pose.R, self._mass, self._lever, self._inertia_c, self._zero6, matrix, np.empty(N_DOF)
        )
        return matrix

    def bias(self, pose: Pose, twist: Array) -> Array:
        """Bias wrench C(θ, θ̇) θ̇ + G(θ): the wrench about P that gives θ̈ = 0.

        Args:
            pose: Platform pose.
            twist: (6,) [v_P, ω] in base-frame axes.

        Returns:
            (6,) wrench [F, M about P] in base-frame axes.
        """
        return self.terms(pose, twist)[1]

    def gravity(self, pose: Pose) -> Array:
        """Gravity wrench G(θ): the wrench about P needed to hold the platform still.

        Args:
            pose: Platform pose.

        Returns:
            (6,) wrench [F, M about P] in base-frame axes; F = [0, 0, m g].
        """
        q = pin.SE3ToXYZQUAT(pin.SE3(pose.R, pose.p))  # [p, quaternion (x, y, z, w)]
        g_pin = pin.computeGeneralizedGravity(self._model, self._data_gravity, q)
        wrench: Array = pin.SE3(pose.R, self._zero3).toActionMatrix().dot(g_pin)
        return wrench

    def terms(self, pose: Pose, twist: Array) -> tuple[Array, Array]:
        """Mass matrix and bias in one pass (the run loop's fast path).

        For the one free-flyer body RNEA reduces to Newton–Euler about P in closed form: one
        compiled call (:func:`engine.kernels_dynamics.platform_terms`, 0.8 µs against 2.7 µs
        for :meth:`terms_rnea`, whose result it equals to ~1e-15 relative; tests check it).

        Args:
            pose: Platform pose.
            twist: (6,) [v_P, ω] in base-frame axes.

        Returns:
            ``(M, bias)``: (6, 6) mass matrix as from :meth:`mass_matrix` and (6,) bias wrench
            C θ̇ + G about P in base-frame axes.
        """
        matrix, bias = np.empty((N_DOF, N_DOF)), np.empty(N_DOF)
        kd.platform_terms(
            pose.R, twist, self._mass, self._lever, self._inertia_c, GRAVITY_M_S2, matrix, bias
        )
        return matrix, bias

    def terms_rnea(self, pose: Pose, twist: Array) -> tuple[Array, Array]:
        """:meth:`terms` by Pinocchio's RNEA on the model (the reference it is checked against).

        Args:
            pose: Platform pose.
            twist: (6,) [v_P, ω] in base-frame axes.

        Returns:
            ``(M, bias)`` as :meth:`terms`.
        """
        R = pose.R
        q, v_pin, a = self._q, self._v, self._xdot_v
        kd.free_flyer_input(R, pose.p, twist, q, v_pin, a)  # q, X θ̇ and Ẋ θ̇ = [v_l × ω_l; 0]
        tau = pin.rnea(self._model, self._data_rnea, q, v_pin, a)  # M_pin Ẋθ̇ + b_pin
        matrix, bias = np.empty((N_DOF, N_DOF)), np.empty(N_DOF)
        # Xᵀ Y X and Xᵀ τ
        kd.free_flyer_terms(R, self._mass, self._lever, self._inertia_c, tau, matrix, bias)
        return matrix, bias
