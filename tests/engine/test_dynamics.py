"""Platform dynamics (eq. 4) against an independent Newton–Euler computation in numpy.

The reference treats the platform plus the six lumped upper leg masses as one rigid body about P,
everything in base-frame axes:

    M    = [[m I, −m[c]×], [m[c]×, I_P]]
    bias = [m ω×(ω×c) + m g ẑ;  ω×(I_P ω) + c×(m g ẑ)]

with c = R·com the COM offset from P and I_P the inertia about P (parallel-axis theorem). Signs:
the force on the body is F − m g ẑ = m a_G with a_G = v̇_P + ω̇×c + ω×(ω×c); the moment about the
body point P is M_P + c×(−m g ẑ) = I_P ω̇ + ω×(I_P ω) + m c×v̇_P.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray

from engine.dynamics import PlatformDynamics
from engine.kinematics import Hexapod, Pose
from engine.machine_config import InertiaConfig, load_machine
from engine.units import GRAVITY_M_S2

Array = NDArray[np.float64]
Z = np.array([0.0, 0.0, 1.0])
REL = 1e-9

# An asymmetric assembly, so that every coupling term of M and the bias is non-zero.
OFFSET_INERTIA = InertiaConfig(
    platform_mass_kg=45.0,
    platform_com_m=(0.012, -0.020, 0.035),
    platform_inertia_kg_m2=(0.40, 0.55, 0.80),
    leg_upper_mass_kg=3.0,
)


def skew(v: Array) -> Array:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


class Reference:
    """Mass properties of the moving assembly and Newton–Euler terms, written out in numpy."""

    def __init__(self, inertia: InertiaConfig, hexapod: Hexapod) -> None:
        # (mass, COM in platform frame, inertia about own COM in platform frame)
        self.parts = [
            (
                inertia.platform_mass_kg,
                np.array(inertia.platform_com_m),
                np.diag(inertia.platform_inertia_kg_m2),
            )
        ]
        self.parts += [(inertia.leg_upper_mass_kg, a.copy(), np.zeros((3, 3))) for a in hexapod.A]
        self.mass = sum(p[0] for p in self.parts)

    def com(self, R: Array) -> Array:
        """c = R·com: COM offset from P in base axes."""
        return sum(m * (R @ c) for m, c, _ in self.parts) / self.mass

    def inertia_about_p(self, R: Array) -> Array:
        out = np.zeros((3, 3))
        for m, c, i_c in self.parts:
            r = R @ c
            out += R @ i_c @ R.T + m * (r @ r * np.eye(3) - np.outer(r, r))
        return out

    def inertia_about_com(self, R: Array) -> Array:
        c = self.com(R)
        return self.inertia_about_p(R) - self.mass * (c @ c * np.eye(3) - np.outer(c, c))

    def mass_matrix(self, R: Array) -> Array:
        m, c = self.mass, self.com(R)
        return np.block([[m * np.eye(3), -m * skew(c)], [m * skew(c), self.inertia_about_p(R)]])

    def velocity_terms(self, R: Array, twist: Array) -> Array:
        """C(θ, θ̇) θ̇ alone."""
        m, c, i_p = self.mass, self.com(R), self.inertia_about_p(R)
        w = twist[3:]
        return np.concatenate((m * np.cross(w, np.cross(w, c)), np.cross(w, i_p @ w)))

    def gravity(self, R: Array) -> Array:
        m, c = self.mass, self.com(R)
        weight = m * GRAVITY_M_S2 * Z
        return np.concatenate((weight, np.cross(c, weight)))


def assert_rel(actual: Array, expected: Array, rel: float, floor: float = 0.0) -> None:
    """max |actual − expected| ≤ rel·max|expected| + floor."""
    err = float(np.max(np.abs(actual - expected)))
    scale = float(np.max(np.abs(expected)))
    assert err <= rel * scale + floor, f"error {err:.3g} vs scale {scale:.3g}"


@pytest.fixture(scope="module", params=["default", "offset"])
def inertia(request: pytest.FixtureRequest) -> InertiaConfig:
    return load_machine().inertia if request.param == "default" else OFFSET_INERTIA


@pytest.fixture(scope="module")
def dynamics(inertia: InertiaConfig, hexapod: Hexapod) -> PlatformDynamics:
    return PlatformDynamics(inertia, hexapod)


@pytest.fixture(scope="module")
def reference(inertia: InertiaConfig, hexapod: Hexapod) -> Reference:
    return Reference(inertia, hexapod)


def _floats(bound: float) -> st.SearchStrategy[float]:
    return st.floats(-bound, bound, allow_nan=False, allow_infinity=False, allow_subnormal=False)


def _vec3(bound: float) -> st.SearchStrategy[Array]:
    return st.tuples(_floats(bound), _floats(bound), _floats(bound)).map(np.array)


# Dynamics hold for any pose: large rotations (up to ~200°) test the frame conversions properly.
poses = st.builds(
    lambda dp, rv: Pose(np.array([0.0, 0.0, 0.4]) + dp, pin.exp3(rv)), _vec3(0.2), _vec3(2.0)
)
twists = st.builds(lambda v, w: np.concatenate((v, w)), _vec3(2.0), _vec3(10.0))
EXAMPLES = settings(max_examples=60, deadline=None)


# -- cross-check against Newton–Euler --------------------------------------------------------
@EXAMPLES
@given(pose=poses)
def test_mass_matrix_matches_newton_euler(
    dynamics: PlatformDynamics, reference: Reference, pose: Pose
) -> None:
    got, ref = dynamics.mass_matrix(pose), reference.mass_matrix(pose.R)
    # Block by block so the small angular block is not judged against the 63 kg diagonal.
    for rows in (slice(0, 3), slice(3, 6)):
        for cols in (slice(0, 3), slice(3, 6)):
            assert_rel(got[rows, cols], ref[rows, cols], REL, floor=1e-14)


@EXAMPLES
@given(pose=poses, twist=twists)
def test_bias_matches_newton_euler(
    dynamics: PlatformDynamics, reference: Reference, pose: Pose, twist: Array
) -> None:
    bias = dynamics.bias(pose, twist)
    gravity = dynamics.gravity(pose)
    ref_g = reference.gravity(pose.R)
    ref_c = reference.velocity_terms(pose.R, twist)
    floor = 1e-12 * reference.mass * GRAVITY_M_S2
    assert_rel(gravity[:3], ref_g[:3], REL)
    assert_rel(gravity[3:], ref_g[3:], REL, floor)
    # The velocity terms on their own: this is where a missing Ẋθ̇ term (an error m ω × v_P,
    # up to ~1.3 kN here) or a frame slip would show, far above gravity's rounding.
    assert_rel((bias - gravity)[:3], ref_c[:3], REL, floor)
    assert_rel((bias - gravity)[3:], ref_c[3:], REL, floor)


@EXAMPLES
@given(pose=poses, twist=twists)
def test_closed_form_terms_equal_pinocchios_rnea(
    dynamics: PlatformDynamics, reference: Reference, pose: Pose, twist: Array
) -> None:
    """The run loop's closed-form terms against Pinocchio's RNEA on the model (measured: the
    same M bit for bit, the bias within ~1.3e-15 of its largest entry over 2,000 random states),
    and RNEA's path against the numpy Newton–Euler above."""
    mass, bias = dynamics.terms(pose, twist)
    mass_pin, bias_pin = dynamics.terms_rnea(pose, twist)
    np.testing.assert_array_equal(mass, mass_pin)
    assert_rel(bias, bias_pin, 1e-12)
    expected = reference.gravity(pose.R) + reference.velocity_terms(pose.R, twist)
    assert_rel(bias_pin, expected, REL, 1e-12 * reference.mass * GRAVITY_M_S2)


def test_closed_form_bias_would_show_a_slip() -> None:
    """The comparison above can fail: the bias without its ω×(I_P ω) term, or with gravity's
    moment on the wrong side, is off by far more than 1e-12 (the terms here are N and N·m)."""
    from engine import kernels_dynamics as kd

    R = pin.exp3(np.array([0.3, -0.2, 0.5]))
    twist = np.array([0.0, 0.0, 0.0, 1.0, -2.0, 3.0])
    lever, inertia = np.array([0.01, 0.02, 0.03]), np.diag([0.4, 0.55, 0.8])
    matrix, bias = np.empty((6, 6)), np.empty(6)
    kd.platform_terms(R, twist, 60.0, lever, inertia, GRAVITY_M_S2, matrix, bias)
    w = twist[3:]
    gyro = np.cross(w, matrix[3:, 3:] @ w)
    c = R @ lever
    assert np.abs(gyro).max() > 1.0
    np.testing.assert_allclose(bias[3:] - gyro, np.cross(c, [0.0, 0.0, 60.0 * GRAVITY_M_S2]))
    np.testing.assert_allclose(bias[:3], 60.0 * (np.cross(w, np.cross(w, c)) + GRAVITY_M_S2 * Z))


@EXAMPLES
@given(pose=poses, twist=twists)
def test_bias_does_not_depend_on_translational_velocity(
    dynamics: PlatformDynamics, pose: Pose, twist: Array
) -> None:
    # A rigid body translating without rotating needs no force beyond its weight; Pinocchio's
    # local-frame bias alone contains ω_l × (m v_l) terms that only the Ẋθ̇ correction cancels.
    rot_only = np.concatenate((np.zeros(3), twist[3:]))
    assert_rel(dynamics.bias(pose, twist), dynamics.bias(pose, rot_only), REL, 1e-12)


def test_uncorrected_pinocchio_bias_would_fail(
    dynamics: PlatformDynamics, reference: Reference
) -> None:
    """The test above is sensitive: Xᵀ·nle(q, Xθ̇) without the Ẋθ̇ term is off by m ω × v_P."""
    pose = Pose(np.array([0.01, -0.02, 0.42]), pin.exp3(np.array([0.3, -0.2, 0.5])))
    twist = np.array([1.0, 0.0, 0.0, 0.0, 0.0, 5.0])
    q = pin.SE3ToXYZQUAT(pin.SE3(pose.R, pose.p))
    x = np.kron(np.eye(2), pose.R.T)
    model = dynamics.pin_model
    naive = x.T @ pin.nonLinearEffects(model, model.createData(), q, x @ twist)
    expected = reference.gravity(pose.R) + reference.velocity_terms(pose.R, twist)
    missing = reference.mass * np.cross(twist[3:], twist[:3])  # m ω × v_P = [0, 315, 0] N
    np.testing.assert_allclose(naive[:3] - expected[:3], missing, atol=1e-9)
    assert abs(missing[1]) > 300.0
    assert_rel(dynamics.bias(pose, twist), expected, REL, 1e-12)


@EXAMPLES
@given(pose=poses)
def test_mass_matrix_is_crba_conjugated(dynamics: PlatformDynamics, pose: Pose) -> None:
    # The implementation transports the spatial inertia; CRBA with M = Xᵀ M_pin X must agree.
    model = dynamics.pin_model
    q = pin.SE3ToXYZQUAT(pin.SE3(pose.R, pose.p))
    x = np.kron(np.eye(2), pose.R.T)
    via_crba = x.T @ pin.crba(model, model.createData(), q) @ x
    assert_rel(dynamics.mass_matrix(pose), via_crba, 1e-12, 1e-14)


@EXAMPLES
@given(pose=poses, twist=twists)
def test_terms_is_mass_matrix_and_bias(
    dynamics: PlatformDynamics, pose: Pose, twist: Array
) -> None:
    mass, bias = dynamics.terms(pose, twist)
    np.testing.assert_array_equal(mass, dynamics.mass_matrix(pose))
    np.testing.assert_array_equal(bias, dynamics.bias(pose, twist))
    assert_rel(dynamics.bias(pose, np.zeros(6)), dynamics.gravity(pose), REL, 1e-12)


# -- structure of M and G --------------------------------------------------------------------
@EXAMPLES
@given(pose=poses)
def test_mass_matrix_symmetric_positive_definite(dynamics: PlatformDynamics, pose: Pose) -> None:
    mass = dynamics.mass_matrix(pose)
    assert_rel(mass, mass.T, 1e-14)
    eig = np.linalg.eigvalsh(mass)
    # Smallest eigenvalue ~ the smallest rotational inertia about the COM (~0.4 kg·m²).
    assert eig.min() > 0.3
    assert eig.max() < 70.0


def test_total_mass_and_gravity_at_home_default(hexapod: Hexapod) -> None:
    dyn = PlatformDynamics(load_machine().inertia, hexapod)
    assert dyn.total_mass_kg == pytest.approx(45.0 + 6 * 3.0, rel=1e-15)
    g = dyn.gravity(hexapod.home)
    # COM on the axis (the joint circle is symmetric), so no moment: [0, 0, 63 g, 0, 0, 0].
    np.testing.assert_allclose(g, [0.0, 0.0, 617.81895, 0.0, 0.0, 0.0], rtol=1e-9, atol=1e-9)
    # The six upper-leg masses sit in the joint plane: COM height 45·0.03/63 = 21.43 mm.
    assert dyn.com_platform_m[2] == pytest.approx(45.0 * 0.03 / 63.0, rel=1e-12)


def test_gravity_at_home_offset_com(hexapod: Hexapod) -> None:
    dyn = PlatformDynamics(OFFSET_INERTIA, hexapod)
    g = dyn.gravity(hexapod.home)
    # Moment c × (m g ẑ) = m g (c_y, −c_x, 0); the leg masses sum to zero moment (Σ A_i = 0):
    # Mx = 45·(−0.020)·g = −8.8260 N·m, My = −45·0.012·g = −5.2956 N·m.
    expected = [
        0.0,
        0.0,
        63.0 * GRAVITY_M_S2,
        45.0 * -0.020 * GRAVITY_M_S2,
        -45.0 * 0.012 * GRAVITY_M_S2,
        0.0,
    ]
    np.testing.assert_allclose(g, expected, rtol=1e-12, atol=1e-12)
    assert g[3] == pytest.approx(-8.82599, abs=1e-5)
    assert g[4] == pytest.approx(-5.29559, abs=1e-5)


def test_no_leg_mass(hexapod: Hexapod) -> None:
    cfg = InertiaConfig(leg_upper_mass_kg=0.0)
    dyn = PlatformDynamics(cfg, hexapod)
    assert dyn.total_mass_kg == pytest.approx(45.0, rel=1e-15)
    assert dyn.gravity(hexapod.home)[2] == pytest.approx(45.0 * GRAVITY_M_S2, rel=1e-12)


# -- energy and momentum: the equation of motion is consistent over time ---------------------
def _mass_matrix_rate(dyn: PlatformDynamics, pose: Pose, twist: Array, h: float) -> Array:
    """Ṁ along the motion, by central differences (Pose.displaced takes ω in base axes)."""
    ahead = dyn.mass_matrix(pose.displaced(h * twist))
    behind = dyn.mass_matrix(pose.displaced(-h * twist))
    return (ahead - behind) / (2 * h)


@EXAMPLES
@given(pose=poses, twist=twists)
def test_power_of_velocity_terms(dynamics: PlatformDynamics, pose: Pose, twist: Array) -> None:
    # d/dt(½θ̇ᵀMθ̇) = θ̇ᵀ(τ − G) for any applied τ, i.e. θ̇ᵀ C θ̇ = ½ θ̇ᵀ Ṁ θ̇.
    mass, bias = dynamics.terms(pose, twist)
    lhs = twist @ (bias - dynamics.gravity(pose))
    rhs = 0.5 * twist @ _mass_matrix_rate(dynamics, pose, twist, 1e-6) @ twist
    kinetic = 0.5 * twist @ mass @ twist
    omega = float(np.linalg.norm(twist[3:]))
    assert abs(lhs - rhs) <= 1e-6 * omega * kinetic + 1e-9


@EXAMPLES
@given(
    pose=poses,
    twist=twists,
    wrench=st.builds(lambda f, m: np.concatenate((f, m)), _vec3(2e3), _vec3(200.0)),
)
def test_momentum_rates_obey_newton_and_euler(
    dynamics: PlatformDynamics, reference: Reference, pose: Pose, twist: Array, wrench: Array
) -> None:
    """Solve θ̈ = M⁻¹(τ − bias), step ±h and compare momentum rates with the applied forces."""
    mass, bias = dynamics.terms(pose, twist)
    accel = np.linalg.solve(mass, wrench - bias)
    m = reference.mass

    def momenta(p: Pose, v: Array) -> tuple[Array, Array]:
        c = reference.com(p.R)
        linear = m * (v[:3] + np.cross(v[3:], c))  # m v_G
        angular = np.cross(p.p + c, linear) + reference.inertia_about_com(p.R) @ v[3:]  # about O
        return linear, angular

    h = 1e-6
    lin_a, ang_a = momenta(pose.displaced(h * twist), twist + h * accel)
    lin_b, ang_b = momenta(pose.displaced(-h * twist), twist - h * accel)
    weight = -m * GRAVITY_M_S2 * Z
    p_g = pose.p + reference.com(pose.R)
    force = wrench[:3] + weight
    moment_o = wrench[3:] + np.cross(pose.p, wrench[:3]) + np.cross(p_g, weight)
    assert_rel((lin_a - lin_b) / (2 * h), force, 1e-6, 1e-6)
    assert_rel((ang_a - ang_b) / (2 * h), moment_o, 1e-6, 1e-6)
