"""Property tests of the 6-SPS kinematics (eq. 1-3, 5): IK/FK round trips, Jacobian, statics."""

from __future__ import annotations

import itertools
import math
import re

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray

from engine.errors import KinematicsError, WorkspaceViolation
from engine.kinematics import FK_MAX_STEP, FK_TOLERANCE_M, Hexapod, Pose
from engine.machine_config import GeometryConfig, load_machine

Array = NDArray[np.float64]

# Workspace box for the round trips: ±20 mm per axis and ±3° per rotation-vector component.
MAX_DP_M = 0.020
MAX_ROT_RAD = math.radians(3.0)
EXAMPLES = settings(max_examples=80, deadline=None)


def _floats(bound: float) -> st.SearchStrategy[float]:
    return st.floats(-bound, bound, allow_nan=False, allow_infinity=False, allow_subnormal=False)


def _vec(bound: float, n: int = 3) -> st.SearchStrategy[Array]:
    return st.lists(_floats(bound), min_size=n, max_size=n).map(np.array)


# A step from home [Δp, Δφ], Δφ in base-frame axes (the pose is home.displaced(step)).
steps = st.builds(lambda dp, dr: np.concatenate((dp, dr)), _vec(MAX_DP_M), _vec(MAX_ROT_RAD))


def _pose(hexapod: Hexapod, step: Array) -> Pose:
    return hexapod.home.displaced(step)


def _pose_error(a: Pose, b: Pose) -> tuple[float, float]:
    """(max position error in m, rotation error angle in rad)."""
    return (
        float(np.max(np.abs(a.p - b.p))),
        float(np.linalg.norm(pin.log3(a.R @ b.R.T))),
    )


# -- IK -----------------------------------------------------------------------------------------
def test_home_legs_are_equal(hexapod: Hexapod) -> None:
    # Three-fold symmetric, mirror-symmetric layout: six equal legs at home, 513.15 mm.
    lengths = hexapod.leg_lengths(hexapod.home)
    np.testing.assert_allclose(lengths, lengths[0], rtol=1e-14)
    assert lengths[0] == pytest.approx(0.5131488, abs=1e-7)
    assert hexapod.workspace_violations(hexapod.home) == []


@EXAMPLES
@given(step=steps)
def test_ik_has_threefold_symmetry(hexapod: Hexapod, step: Array) -> None:
    # B_{i+2} = Q B_i and A_{i+2} = Q A_i for Q = Rz(120°), so the pose (Q p, Q R Qᵀ) has the
    # same legs shifted by two.
    pose = _pose(hexapod, step)
    q = pin.exp3(np.array([0.0, 0.0, 2 * math.pi / 3]))
    turned = Pose(q @ pose.p, q @ pose.R @ q.T)
    np.testing.assert_allclose(
        hexapod.leg_lengths(turned), np.roll(hexapod.leg_lengths(pose), 2), rtol=0, atol=1e-14
    )


# -- FK round trips -------------------------------------------------------------------------------
@EXAMPLES
@given(step=steps)
def test_fk_inverts_ik_from_home(hexapod: Hexapod, step: Array) -> None:
    truth = _pose(hexapod, step)
    assert hexapod.workspace_violations(truth) == []
    result = hexapod.forward(hexapod.leg_lengths(truth), hexapod.home)
    dp, dr = _pose_error(result.pose, truth)
    assert dp < 1e-9
    assert dr < 5e-9  # the length tolerance's rotation: < 1e-9 m on the 0.125 m platform circle
    assert result.residual_m < FK_TOLERANCE_M
    assert result.iterations <= 5
    np.testing.assert_allclose(result.state.lengths, hexapod.leg_lengths(result.pose), atol=1e-12)


@EXAMPLES
@given(step=steps, nudge=st.builds(lambda a, b: np.concatenate((a, b)), _vec(1e-3), _vec(1e-3)))
def test_fk_warm_start_nearby_converges_in_three(
    hexapod: Hexapod, step: Array, nudge: Array
) -> None:
    # The run loop warm-starts from the last tick: 1 mm / 1 mrad away is 4 ticks at 0.25 m/s.
    truth = _pose(hexapod, step)
    result = hexapod.forward(hexapod.leg_lengths(truth), truth.displaced(nudge))
    assert result.iterations <= 3
    dp, dr = _pose_error(result.pose, truth)
    assert dp < 1e-9
    # The iteration stops on leg lengths (1e-10 m): a rotation error of a few 1e-9 rad moves a
    # point of the 0.125 m platform circle by < 1e-9 m, the round-trip accuracy asked for.
    assert dr < 5e-9


def test_fk_at_the_solution_takes_no_iteration(hexapod: Hexapod) -> None:
    result = hexapod.forward(hexapod.home_lengths, hexapod.home)
    assert result.iterations == 0
    assert result.residual_m == 0.0


def test_fk_cold_start_to_five_degree_tilt(hexapod: Hexapod) -> None:
    """A cold start from home (power-up) reaches a reachable 5° tilt: the divergence guard
    (FK_MAX_STEP) sits beyond the workspace, not inside it."""
    truth = _pose(hexapod, np.array([0.0, 0.0, 0.0, math.radians(5.0), 0.0, 0.0]))
    assert hexapod.workspace_violations(truth) == []
    assert math.radians(5.0) < FK_MAX_STEP
    result = hexapod.forward(hexapod.leg_lengths(truth), hexapod.home)
    assert np.max(np.abs(result.pose.displacement_from(truth))) < 1e-9


# -- FK failure modes -----------------------------------------------------------------------------
def test_fk_far_guess_raises_divergence(hexapod: Hexapod) -> None:
    lengths = hexapod.leg_lengths(_pose(hexapod, np.array([0.01, 0.0, 0.005, 0.0, 0.01, 0.0])))
    far = hexapod.home.displaced(np.array([1.0, 0.0, 0.0, 0.0, 0.0, 0.0]))
    with pytest.raises(KinematicsError, match="diverging"):
        hexapod.forward(lengths, far)
    turned = hexapod.home.displaced(np.array([0.0, 0.0, 0.0, 0.0, 0.0, 1.0]))
    with pytest.raises(KinematicsError, match="diverging"):
        hexapod.forward(lengths, turned)


def test_fk_unreachable_lengths_raise(hexapod: Hexapod) -> None:
    # 0.2 m legs cannot span the ~0.32 m horizontal offset between the joint circles.
    with pytest.raises(KinematicsError):
        hexapod.forward(np.full(6, 0.2), hexapod.home)


def test_fk_iteration_cap(hexapod: Hexapod) -> None:
    lengths = hexapod.leg_lengths(_pose(hexapod, np.array([0.02, -0.01, 0.015, 0.02, 0.0, -0.03])))
    with pytest.raises(KinematicsError, match=r"did not converge in 1 iterations"):
        hexapod.forward(lengths, hexapod.home, max_iterations=1)
    assert hexapod.forward(lengths, hexapod.home, max_iterations=5).iterations <= 5


# -- Jacobian (eq. 2) and statics (eq. 5) ---------------------------------------------------------
@EXAMPLES
@given(step=steps)
def test_jacobian_matches_central_differences(hexapod: Hexapod, step: Array) -> None:
    pose = _pose(hexapod, step)
    h = 1e-6
    fd = np.empty((6, 6))
    for k in range(6):
        e = np.zeros(6)
        e[k] = h
        # displaced() rotates by exp(Δφ) on the left: Δφ is a base-frame rotation, so the
        # rotational columns are sensitivities to the base-frame angular velocity ω.
        fd[:, k] = hexapod.leg_lengths(pose.displaced(e)) - hexapod.leg_lengths(pose.displaced(-e))
        fd[:, k] /= 2 * h
    jac = hexapod.jacobian(pose)
    assert np.max(np.abs(jac - fd)) < 1e-6 * np.max(np.abs(jac))


@EXAMPLES
@given(step=steps, forces=_vec(30e3, 6), twist=_vec(0.1, 6))
def test_transpose_jacobian_is_the_wrench_of_the_leg_forces(
    hexapod: Hexapod, step: Array, forces: Array, twist: Array
) -> None:
    pose = _pose(hexapod, step)
    state = hexapod.legs(pose)
    wrench = state.jacobian.T @ forces
    # eq. (5) written out: force Σ f_i e_i, moment about P Σ (R A_i) × f_i e_i.
    leg_forces = forces[:, None] * state.units
    direct_force = leg_forces.sum(axis=0)
    direct_moment = np.cross(hexapod.A @ pose.R.T, leg_forces).sum(axis=0)
    np.testing.assert_allclose(wrench[:3], direct_force, rtol=0, atol=1e-9)
    np.testing.assert_allclose(wrench[3:], direct_moment, rtol=0, atol=1e-9)
    # Virtual power: legs' f·l̇ (l̇ by central differences, independent of J) equals the wrench's.
    h = 1e-6
    l_dot = (
        hexapod.leg_lengths(pose.displaced(h * twist))
        - hexapod.leg_lengths(pose.displaced(-h * twist))
    ) / (2 * h)
    power_legs = float(forces @ l_dot)
    power_wrench = float(direct_force @ twist[:3] + direct_moment @ twist[3:])
    scale = float(np.abs(forces).sum() * np.abs(twist).sum())
    # Floor: the differences' rounding, ~1e-16·l/h ≈ 1e-10 m/s per leg, times the forces.
    floor = 1e-9 * float(np.abs(forces).sum())
    assert abs(power_legs - power_wrench) <= 1e-6 * scale + floor
    assert float(forces @ (state.jacobian @ twist)) == pytest.approx(
        float(wrench @ twist), rel=1e-12, abs=1e-9
    )


# -- conditioning -------------------------------------------------------------------------------
def test_condition_number_at_home(hexapod: Hexapod) -> None:
    cond = hexapod.condition_number(hexapod.home)
    assert math.isfinite(cond)
    assert 1.0 < cond < 10.0
    assert cond == pytest.approx(3.3226, abs=1e-4)


def test_condition_number_grows_toward_singularity(hexapod: Hexapod) -> None:
    # Turning the platform about z by 90° makes the 6-6 layout singular (legs lose the stiffness
    # against the twist); lowering it into the base plane makes every leg horizontal.
    twists_deg = [0.0, 30.0, 60.0, 75.0, 85.0, 88.0, 89.5]
    conds = [
        hexapod.condition_number(
            Pose(hexapod.home.p, pin.exp3(np.array([0.0, 0.0, math.radians(a)])))
        )
        for a in twists_deg
    ]
    assert all(b > a for a, b in itertools.pairwise(conds))
    assert conds[-1] > 100 * conds[0]
    heights = [0.2, 0.1, 0.05, 0.02, 0.01]
    conds = [hexapod.condition_number(Pose(np.array([0.0, 0.0, z]), np.eye(3))) for z in heights]
    assert all(b > a for a, b in itertools.pairwise(conds))
    assert conds[-1] > 10 * conds[0]


@EXAMPLES
@given(step=steps)
def test_condition_number_is_unit_independent(hexapod: Hexapod, step: Array) -> None:
    # The same machine in millimetres: lengths ×1000, angles unchanged.
    g = hexapod.geometry
    scaled = Hexapod(
        g.model_copy(
            update={
                "platform_radius_m": g.platform_radius_m * 1e3,
                "base_radius_m": g.base_radius_m * 1e3,
                "home_height_m": g.home_height_m * 1e3,
            }
        ),
        hexapod.stroke_m * 1e3,
    )
    pose = _pose(hexapod, step)
    pose_mm = Pose(pose.p * 1e3, pose.R)
    cond, cond_mm = hexapod.condition_number(pose), scaled.condition_number(pose_mm)
    assert cond_mm == pytest.approx(cond, rel=1e-9)
    # Without the column scaling the number would depend on the unit of length.
    raw, raw_mm = np.linalg.cond(hexapod.jacobian(pose)), np.linalg.cond(scaled.jacobian(pose_mm))
    assert raw_mm > 10 * raw


# -- workspace ------------------------------------------------------------------------------------
def test_stroke_violation_names_the_leg(hexapod: Hexapod) -> None:
    # Move 70 mm along leg 1's home direction: leg 1 extends ~70 mm, beyond its ±60 mm stroke.
    along = np.concatenate((0.070 * hexapod.home_units[0], np.zeros(3)))
    problems = hexapod.workspace_violations(hexapod.home.displaced(along))
    leg1 = [s for s in problems if s.startswith("leg 1 stroke")]
    assert len(leg1) == 1
    found = re.search(r"stroke ([+-][\d.]+) mm", leg1[0])
    assert found is not None
    ext_mm = float(found.group(1))
    assert ext_mm == pytest.approx(70.0, abs=0.5)
    assert "±60.0 mm" in leg1[0]
    assert not any(s.startswith(("leg 4 ", "leg 5 ")) for s in problems)

    retract = hexapod.workspace_violations(hexapod.home.displaced(-along))
    assert any(s.startswith("leg 1 stroke -") for s in retract)


def test_check_workspace_raises_naming_the_leg(hexapod: Hexapod) -> None:
    along = np.concatenate((0.070 * hexapod.home_units[0], np.zeros(3)))
    with pytest.raises(WorkspaceViolation, match="leg 1 stroke") as info:
        hexapod.check_workspace(hexapod.home.displaced(along))
    assert isinstance(info.value, KinematicsError)
    state = hexapod.check_workspace(hexapod.home)
    np.testing.assert_allclose(state.lengths, hexapod.home_lengths, rtol=1e-15)


def test_joint_cone_violations_are_reported() -> None:
    m = load_machine()
    tight = GeometryConfig(spherical_cone_max_deg=1.0, hooke_cone_max_deg=1.0)
    hexa = Hexapod(tight, m.actuator.stroke_m)
    # Tilting 2° turns the spherical joint axes with the platform while the legs barely move.
    tilted = hexa.workspace_violations(hexa.home.displaced(np.array([0, 0, 0, 0.035, 0, 0])))
    assert any("spherical joint" in s for s in tilted)
    # A 20 mm side shift swings the legs about their Hooke joints by ~1.5–2.5°.
    shifted = hexa.workspace_violations(hexa.home.displaced(np.array([0.02, 0, 0, 0, 0, 0])))
    assert any("Hooke joint" in s for s in shifted)
    assert all("stroke" not in s for s in shifted)


# -- Pose helpers ---------------------------------------------------------------------------------
@EXAMPLES
@given(step=steps)
def test_pose_vector_round_trip(hexapod: Hexapod, step: Array) -> None:
    pose = _pose(hexapod, step)
    back = Pose.from_vector(pose.vector())
    dp, dr = _pose_error(back, pose)
    assert dp == 0.0
    assert dr < 1e-14
    np.testing.assert_allclose(pose.displacement_from(hexapod.home), step, rtol=0, atol=1e-12)
