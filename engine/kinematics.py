"""Kinematics of the 6-SPS Stewart platform: closed-form IK, Jacobian, Newton–Raphson FK.

Notation follows the paper: A_i are the spherical joints in the platform frame P-x1y1z1, B_i the
Hooke joints in the base frame O-xyz, T (here ``R``) the platform rotation, l_i the leg lengths.
Conventions (pose vector, twist, wrench) are in :mod:`engine.units`.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from . import kernels
from .errors import KinematicsError, WorkspaceViolation
from .machine_config import GeometryConfig
from .records import tick_record

Array = NDArray[np.float64]

FK_TOLERANCE_M = 1e-10  # residual on leg lengths; the pose then agrees to ~1e-10 m
FK_MAX_ITERATIONS = 25
FK_MAX_STEP = 0.3  # a Newton step above 300 mm / 0.3 rad (beyond the workspace) means divergence


@tick_record
class Pose:
    """Platform pose: position of P and rotation matrix, both in the base frame."""

    p: Array
    R: Array

    def vector(self) -> Array:
        """Generalised coordinates θ = [x, y, z, rx, ry, rz] (rotation vector)."""
        out = np.empty(6)
        out[:3] = self.p
        kernels.log3(np.ascontiguousarray(self.R, dtype=np.float64), out, 3)
        return out

    @staticmethod
    def from_vector(theta: Array) -> Pose:
        theta = np.ascontiguousarray(theta, dtype=np.float64)
        rotation = np.empty((3, 3))
        kernels.exp3(theta[3:], rotation)
        return Pose(theta[:3].copy(), rotation)

    def displaced(self, twist_step: Array) -> Pose:
        """Apply a small generalised step [Δp, Δφ] with Δφ in base-frame axes."""
        p, rotation = np.empty(3), np.empty((3, 3))
        kernels.displaced(self.p, self.R, np.asarray(twist_step, dtype=np.float64), p, rotation)
        return Pose(p, rotation)

    def displacement_from(self, ref: Pose) -> Array:
        """[Δp, log(R R_ref^T)]: the specimen's deformation when ``ref`` is the unloaded pose."""
        out = np.empty(6)
        kernels.displacement(self.p, self.R, ref.p, ref.R, out)
        return out


@tick_record
class LegState:
    """Everything eq. (1)–(2) give for one pose."""

    lengths: Array  # (6,) l_i
    units: Array  # (6, 3) e_i, unit vectors from B_i to A_i
    arms: Array  # (6, 3) R A_i, platform joint positions relative to P in base axes
    jacobian: Array  # (6, 6) J_l: l̇ = J_l θ̇, rows [e_i^T, ((R A_i) × e_i)^T]


@tick_record
class FkResult:
    pose: Pose
    iterations: int
    residual_m: float
    state: LegState  # IK at the converged pose (its Jacobian is reused by the estimator)


def _joint_circle(radius: float, centres_deg: tuple[float, ...], half_angle_deg: float) -> Array:
    """Joint positions (6, 3): pairs at centre ∓ half angle on a circle in the z = 0 plane."""
    pts = []
    for c in centres_deg:
        for s in (-1.0, 1.0):
            a = math.radians(c + s * half_angle_deg)
            pts.append((radius * math.cos(a), radius * math.sin(a), 0.0))
    return np.array(pts)


class Hexapod:
    """Geometry of the machine and its kinematic maps.

    Leg i joins base joint B_i to platform joint A_i. Base pairs are centred at 0°, 120°, 240°
    (layout angle γ_b between the two joints of a pair), platform pairs at 60°, 180°, 300°
    (layout angle γ_a); each base joint connects to the nearest platform joint of the
    neighbouring pair, the classic 6-6 arrangement of the paper's Figure 2(b).
    """

    def __init__(self, geometry: GeometryConfig, stroke_m: float) -> None:
        g = geometry
        self.geometry = g
        hb, ha = g.base_layout_angle_deg / 2, g.platform_layout_angle_deg / 2
        base = _joint_circle(g.base_radius_m, (0.0, 120.0, 240.0), hb)
        # Base joint at 120k ∓ γ_b/2 → platform joint at 120k ∓ (60 − γ_a/2).
        plat = []
        for k in range(3):
            for s in (-1.0, 1.0):
                a = math.radians(120.0 * k + s * (60.0 - ha))
                plat.append(
                    (g.platform_radius_m * math.cos(a), g.platform_radius_m * math.sin(a), 0)
                )
        self.B: Array = base  # (6, 3) base frame
        self.A: Array = np.array(plat, dtype=float)  # (6, 3) platform frame
        self.B.setflags(write=False)
        # Writable C-contiguous copies for the compiled kernels (a read-only array would be
        # another signature to compile).
        self._A: Array = np.array(self.A, dtype=np.float64, order="C")
        self._B: Array = np.array(self.B, dtype=np.float64, order="C")
        self.home = Pose(np.array([0.0, 0.0, g.home_height_m]), np.eye(3))
        home_state = self.legs(self.home)
        self.home_lengths: Array = home_state.lengths
        self.home_units: Array = home_state.units
        self.home_units_platform: Array = home_state.units  # R = I at home
        self.stroke_m = stroke_m
        self._cos_sph = math.cos(math.radians(g.spherical_cone_max_deg))
        self._cos_hooke = math.cos(math.radians(g.hooke_cone_max_deg))

    # eq. (1): l_i = p + T A_i − B_i ---------------------------------------------------------
    def legs(self, pose: Pose) -> LegState:
        """Closed-form inverse kinematics (eq. 1) and the Jacobian (eq. 2) at ``pose``.

        One compiled call (:func:`engine.kernels.leg_state`, a loop over the six legs) into
        fresh arrays: ~2 µs against ~8 µs for the same arithmetic on Python floats.
        """
        lengths, units, arms = np.empty(6), np.empty((6, 3)), np.empty((6, 3))
        jac = np.empty((6, 6))
        kernels.leg_state(self._A, self._B, pose.p, pose.R, lengths, units, arms, jac)
        return LegState(lengths, units, arms, jac)

    @property
    def joint_arrays(self) -> tuple[Array, Array]:
        """(A, B) as the compiled kernels take them: C-contiguous float64 (6, 3)."""
        return self._A, self._B

    def leg_lengths(self, pose: Pose) -> Array:
        return self.legs(pose).lengths

    def jacobian(self, pose: Pose) -> Array:
        return self.legs(pose).jacobian

    # eq. (3): θ_{j+1} = θ_j + J_l^{-1} (l_des − l_j) ------------------------------------------
    def forward(
        self,
        lengths: Array,
        guess: Pose,
        *,
        tol_m: float = FK_TOLERANCE_M,
        max_iterations: int = FK_MAX_ITERATIONS,
        guess_state: LegState | None = None,
    ) -> FkResult:
        """Newton–Raphson forward kinematics (eq. 3), warm-started from ``guess``.

        Args:
            lengths: (6,) leg lengths l_i to solve for.
            guess: starting pose (the previous solution when tracking).
            tol_m: convergence tolerance on the largest leg-length residual.
            max_iterations: Newton steps allowed.
            guess_state: ``self.legs(guess)`` if the caller already has it, e.g. the
                :attr:`FkResult.state` of the previous solution; returned as the state when
                the guess is already the solution (the compiled iteration recomputes it anyway).

        Raises:
            KinematicsError: no convergence within ``max_iterations``, a step larger than
                FK_MAX_STEP (divergence guard), or a residual that grows three times running.
        """
        # The whole iteration is one compiled call (engine.kernels.forward_kinematics); it
        # recomputes the IK at the guess, which costs less there than passing guess_state in.
        p = np.array(guess.p, dtype=np.float64)
        rotation = np.array(guess.R, dtype=np.float64, order="C")
        lengths_, units, arms = np.empty(6), np.empty((6, 3)), np.empty((6, 3))
        jac, info = np.empty((6, 6)), np.empty(3)
        status = kernels.forward_kinematics(
            self._A,
            self._B,
            np.ascontiguousarray(lengths, dtype=np.float64),
            p,
            rotation,
            tol_m,
            max_iterations,
            FK_MAX_STEP,
            lengths_,
            units,
            arms,
            jac,
            info,
        )
        return fk_result(
            status,
            info,
            guess,
            guess_state,
            p,
            rotation,
            (lengths_, units, arms, jac),
            max_iterations,
        )

    # Singularity measure and workspace --------------------------------------------------------
    def condition_number(self, pose: Pose) -> float:
        """Condition number of J_l with rotational columns scaled by the platform radius.

        Scaling makes the columns commensurate (metres per metre), so the number is a unit-free
        distance-to-singularity measure rather than an artefact of choosing metres and radians.
        """
        jac = self.legs(pose).jacobian.copy()
        jac[:, 3:] /= self.geometry.platform_radius_m
        return float(np.linalg.cond(jac))

    def workspace_violations(self, pose: Pose, state: LegState | None = None) -> list[str]:
        """Human-readable list of stroke and joint-cone violations at ``pose`` (empty if none)."""
        st = state or self.legs(pose)
        out: list[str] = []
        half = self.stroke_m / 2
        ext = st.lengths - self.home_lengths
        for i in np.flatnonzero(np.abs(ext) > half):
            out.append(f"leg {i + 1} stroke {ext[i] * 1e3:+.2f} mm outside ±{half * 1e3:.1f} mm")
        # Hooke joints: leg direction against its home direction, in the base frame.
        cos_h = np.einsum("ij,ij->i", st.units, self.home_units)
        for i in np.flatnonzero(cos_h < self._cos_hooke):
            ang = math.degrees(math.acos(min(1.0, float(cos_h[i]))))
            out.append(f"leg {i + 1} Hooke joint at {ang:.1f}° beyond its cone")
        # Spherical joints: leg direction against the joint axis, which moves with the platform.
        axes = self.home_units_platform @ pose.R.T
        cos_s = np.einsum("ij,ij->i", st.units, axes)
        for i in np.flatnonzero(cos_s < self._cos_sph):
            ang = math.degrees(math.acos(min(1.0, float(cos_s[i]))))
            out.append(f"leg {i + 1} spherical joint at {ang:.1f}° beyond its cone")
        return out

    def check_workspace(self, pose: Pose) -> LegState:
        """IK at ``pose``; raises WorkspaceViolation naming every violated leg and joint."""
        state = self.legs(pose)
        problems = self.workspace_violations(pose, state)
        if problems:
            raise WorkspaceViolation("; ".join(problems))
        return state


def fk_result(  # noqa: PLR0917 - the outputs of the compiled FK, as it leaves them
    status: int,
    info: Array,
    guess: Pose,
    guess_state: LegState | None,
    p: Array,
    rotation: Array,
    ik: tuple[Array, Array, Array, Array],
    max_iterations: int,
) -> FkResult:
    """The result of a compiled FK (:func:`engine.kernels.forward_kinematics`, which left its
    last iterate in (``p``, ``rotation``), that iterate's IK in ``ik`` = (lengths, units, arms,
    jacobian) and [iterations, residual, largest step] in ``info``), or its failure raised:
    what :meth:`Hexapod.forward` returns or raises. A guess that is already the solution comes
    back unchanged, with ``guess_state`` if given."""
    iterations, res_norm, step_max = int(info[0]), float(info[1]), float(info[2])
    if status == kernels.FK_CONVERGED:
        state = LegState(*ik)
        if iterations == 0:  # the guess is the solution: hand it back unchanged
            return FkResult(guess, 0, res_norm, guess_state or state)
        return FkResult(Pose(p, rotation), iterations, res_norm, state)
    if status == kernels.FK_STEP_TOO_LARGE:
        raise KinematicsError(
            f"forward kinematics diverging: Newton step {step_max:.3g} "
            f"exceeds {FK_MAX_STEP} (guess too far from the solution)"
        )
    if status == kernels.FK_RESIDUAL_GROWING:
        raise KinematicsError("forward kinematics diverging: residual grew 3 times")
    if status == kernels.FK_SINGULAR:
        raise np.linalg.LinAlgError("Singular matrix")
    raise KinematicsError(
        f"forward kinematics did not converge in {max_iterations} iterations "
        f"(residual {res_norm:.3g} m)"
    )
