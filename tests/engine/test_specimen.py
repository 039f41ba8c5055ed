"""Specimen models: eq. (6) F_e = K_e δ, schedules (paper §5.2), plasticity, fracture, files."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from engine.errors import ConfigError
from engine.specimens import (
    ElastoPlasticSpecimen,
    FractureCriterion,
    LinearSpecimen,
    Specimen,
    StiffnessSchedule,
    available_specimens,
    build_specimen,
    find_specimen,
    load_specimen,
    specimen_from_dict,
)

SPECIMEN_DIR = Path(__file__).resolve().parents[2] / "profiles" / "specimens"
PAPER_K = np.array([2e8, 2e8, 2e8, 2e4, 2e4, 2e4])
ZERO = np.zeros(6)
BUILT_INS = sorted(p.stem for p in SPECIMEN_DIR.glob("*.yaml"))


def _fd_tangent(spec: Specimen, t: float, delta: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """Central differences of evaluate()'s force in δ, column by column."""
    cols = []
    for i in range(6):
        e = np.zeros(6)
        e[i] = steps[i]
        f_plus, _ = spec.evaluate(t, delta + e, ZERO)
        f_minus, _ = spec.evaluate(t, delta - e, ZERO)
        cols.append((f_plus - f_minus) / (2 * steps[i]))
    return np.column_stack(cols)


def _spd(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(6, 6))
    scale = np.diag(np.sqrt(PAPER_K))
    return scale @ (a @ a.T + 6 * np.eye(6)) @ scale


@pytest.fixture
def coupled_matrix() -> np.ndarray:
    return load_specimen(SPECIMEN_DIR / "coupled-example.yaml").stiffness_matrix


@pytest.fixture
def plastic_z() -> ElastoPlasticSpecimen:
    """kz = 2e8 N/m, yield 25 kN on z (δy = 0.125 mm), 5 % hardening; other DOFs elastic."""
    fy = np.full(6, np.inf)
    fy[2] = 25e3
    return ElastoPlasticSpecimen(PAPER_K, fy, 0.05, damping_s=0.0)


def _base_dict(**extra: Any) -> dict[str, Any]:
    return {"name": "t", "stiffness": PAPER_K.tolist(), **extra}


# -- linear ----------------------------------------------------------------------------------


def test_linear_force_is_k_delta_plus_damping() -> None:
    spec = LinearSpecimen(PAPER_K, damping_s=2e-5)
    delta = np.array([1e-5, -2e-5, 1e-4, 1e-3, -2e-3, 5e-4])
    delta_dot = np.array([1e-3, 0.0, -2e-3, 0.0, 1e-2, 0.0])
    force, tangent = spec.evaluate(0.0, delta, ZERO)
    np.testing.assert_allclose(force, PAPER_K * delta, rtol=1e-14)
    assert force[2] == pytest.approx(2e4)  # 0.1 mm on z → 20 kN tension
    np.testing.assert_array_equal(tangent, np.diag(PAPER_K))
    force_d, _ = spec.evaluate(0.0, delta, delta_dot)
    np.testing.assert_allclose(force_d - force, 2e-5 * PAPER_K * delta_dot, rtol=1e-9)
    np.testing.assert_allclose(spec.damping(0.0), 2e-5 * np.diag(PAPER_K))


def test_coupled_force_and_fd_tangent(coupled_matrix: np.ndarray) -> None:
    spec = LinearSpecimen(coupled_matrix)
    delta = np.array([1e-5, 2e-5, 1e-5, 1e-4, -3e-4, 2e-4])
    force, tangent = spec.evaluate(0.0, delta, ZERO)
    np.testing.assert_allclose(force, coupled_matrix @ delta, rtol=1e-12)
    assert force[4] == pytest.approx(-9.425e5 * 1e-5 + 6.283e4 * -3e-4)  # My couples with x
    fd = _fd_tangent(spec, 0.0, delta, np.array([1e-6] * 3 + [1e-5] * 3))
    np.testing.assert_allclose(fd, tangent, rtol=1e-7, atol=1e-6 * np.abs(tangent).max())


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), scale=st.floats(-1e-3, 1e-3), t=st.floats(0.0, 2.0))
def test_linear_superposition_property(seed: int, scale: float, t: float) -> None:
    k = _spd(seed)
    spec = LinearSpecimen(k, schedule=StiffnessSchedule([(0.7, 0.8, 0.1)]))
    rng = np.random.default_rng(seed + 1)
    a, b = rng.normal(size=6) * 1e-4, rng.normal(size=6) * 1e-4
    fa, _ = spec.evaluate(t, a, ZERO)
    fb, _ = spec.evaluate(t, b, ZERO)
    fab, tangent = spec.evaluate(t, a + scale * b, ZERO)
    np.testing.assert_allclose(fab, fa + scale * fb, rtol=1e-9, atol=1e-9 * np.abs(fa).max())
    np.testing.assert_allclose(tangent, spec.true_stiffness(t))


def test_returned_matrices_are_read_only() -> None:
    spec = LinearSpecimen(PAPER_K)
    _, tangent = spec.evaluate(0.0, ZERO, ZERO)
    with pytest.raises(ValueError, match="read-only"):
        tangent[0, 0] = 1.0
    assert isinstance(spec, Specimen)


# -- schedule ---------------------------------------------------------------------------------


def test_paper_schedule_midpoint_and_end() -> None:
    spec = build_specimen(load_specimen(SPECIMEN_DIR / "paper-softening.yaml"))
    k0 = np.diag(PAPER_K)
    np.testing.assert_allclose(spec.true_stiffness(0.69), k0)
    np.testing.assert_allclose(spec.true_stiffness(0.75), 0.55 * k0, rtol=1e-12)
    np.testing.assert_allclose(spec.true_stiffness(0.80), 0.1 * k0, rtol=1e-12)
    np.testing.assert_allclose(spec.true_stiffness(1.5), 0.1 * k0, rtol=1e-12)
    delta = np.full(6, 1e-4)
    force, tangent = spec.evaluate(0.75, delta, ZERO)
    np.testing.assert_allclose(force, 0.55 * PAPER_K * delta, rtol=1e-12)
    np.testing.assert_allclose(tangent, 0.55 * k0, rtol=1e-12)
    np.testing.assert_allclose(spec.damping(0.9), 2e-5 * 0.1 * k0, rtol=1e-12)
    fd = _fd_tangent(spec, 0.75, delta, np.full(6, 1e-7))
    np.testing.assert_allclose(fd, tangent, rtol=1e-6, atol=1e-3)


def test_schedule_entries_compose_in_time_order() -> None:
    s = StiffnessSchedule([(0.1, 0.2, 0.5), (0.3, 0.5, 0.2)])
    assert s.factor(0.0) == 1.0
    assert s.factor(0.15) == pytest.approx(0.75)
    assert s.factor(0.25) == pytest.approx(0.5)
    assert s.factor(0.4) == pytest.approx(0.5 * 0.6)  # halfway from 0.5 to 0.5·0.2
    assert s.factor(9.0) == pytest.approx(0.1)


@pytest.mark.parametrize(
    ("schedule", "needle"),
    [
        ([{"start_s": 0.8, "end_s": 0.7, "factor": 0.1}], "schedule.0.end_s: end_s=0.7 must be"),
        (
            [
                {"start_s": 0.1, "end_s": 0.5, "factor": 0.5},
                {"start_s": 0.4, "end_s": 0.6, "factor": 0.5},
            ],
            "schedule: entry 1 starts at 0.4 s before entry 0 ends",
        ),
        ([{"start_s": 0.1, "end_s": 0.2, "factor": 0.0}], "schedule.0.factor: Input should be"),
    ],
)
def test_bad_schedule_rejected(schedule: list[dict[str, float]], needle: str) -> None:
    with pytest.raises(ConfigError, match="invalid specimen file") as exc:
        specimen_from_dict(_base_dict(schedule=schedule))
    assert needle in str(exc.value)


# -- stiffness validation ----------------------------------------------------------------------


def test_non_symmetric_coupled_rejected(coupled_matrix: np.ndarray) -> None:
    k = coupled_matrix.copy()
    k[0, 4] *= 1.001
    with pytest.raises(ConfigError) as exc:
        specimen_from_dict({"name": "t", "stiffness": k.tolist()}, "bad.yaml")
    msg = str(exc.value)
    assert msg.startswith("bad.yaml: invalid specimen file")
    assert "  stiffness: the 6×6 matrix is not symmetric: K[0][4]" in msg
    assert "> 1e-09" in msg


def test_symmetry_tolerance_is_relative(coupled_matrix: np.ndarray) -> None:
    k = coupled_matrix.copy()
    k[0, 4] *= 1 + 1e-12  # 1e-12 of 9.4e5 ≪ 1e-9 of max|K| = 6.3e8
    assert specimen_from_dict({"name": "t", "stiffness": k.tolist()}).is_coupled


def test_non_positive_definite_rejected(coupled_matrix: np.ndarray) -> None:
    k = coupled_matrix.copy()
    k[0, 4] = k[4, 0] = -2e6  # (2e6)² > kx·kry = 1.18e12
    with pytest.raises(ConfigError, match=r"stiffness: the 6×6 matrix is not positive definite"):
        specimen_from_dict({"name": "t", "stiffness": k.tolist()})


@pytest.mark.parametrize(
    ("stiffness", "needle"),
    [
        ([2e8, 2e8, -2e8, 2e4, 2e4, 2e4], "stiffness: diagonal stiffnesses must be > 0: z=-2e+08"),
        ([2e8, 2e8, 2e8], "stiffness: 6 numbers [kx, ky, kz, krx, kry, krz] or a 6×6 matrix"),
        ([[1.0] * 6] * 5, "stiffness: a coupled stiffness must be 6 rows of 6 numbers"),
    ],
)
def test_bad_stiffness_shape_rejected(stiffness: list[Any], needle: str) -> None:
    with pytest.raises(ConfigError) as exc:
        specimen_from_dict({"name": "t", "stiffness": stiffness})
    assert needle in str(exc.value)


def test_plastic_with_coupled_matrix_rejected(coupled_matrix: np.ndarray) -> None:
    data = {
        "name": "t",
        "stiffness": coupled_matrix.tolist(),
        "plastic": {"yield": [None, None, 25e3, None, None, None]},
    }
    with pytest.raises(ConfigError, match=r"plastic: per-DOF plasticity needs a diagonal"):
        specimen_from_dict(data)


def test_plastic_with_diagonal_matrix_accepted() -> None:
    data = _base_dict(plastic={"yield": [None, None, 25e3, None, None, None]})
    data["stiffness"] = np.diag(PAPER_K).tolist()
    assert isinstance(build_specimen(specimen_from_dict(data)), ElastoPlasticSpecimen)


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        ({"plastic": {"yield": [None] * 6}}, "plastic.yield: at least one DOF needs a yield"),
        (
            {"plastic": {"yield": [None, None, 1e3, None, None, None], "hardening_ratio": 1.0}},
            "plastic.hardening_ratio: Input should be less than 1",
        ),
        (
            {"fracture": {"plastic_strain_limit": [None, None, 1e-3, None, None, None]}},
            "fracture: plastic_strain_limit needs a `plastic` section",
        ),
        (
            {
                "plastic": {"yield": [None, None, 1e3, None, None, None]},
                "fracture": {"plastic_strain_limit": [1e-3, None, None, None, None, None]},
            },
            "fracture: plastic_strain_limit on x but plastic.yield on x is null",
        ),
        ({"fracture": {"residual_factor": 0.1}}, "fracture: needs a criterion"),
        ({"damping_s": -1.0}, "damping_s: Input should be greater than or equal to 0"),
        ({"colour": "blue"}, "colour: Extra inputs are not permitted"),
    ],
)
def test_bad_plastic_and_fracture_rejected(extra: dict[str, Any], needle: str) -> None:
    with pytest.raises(ConfigError) as exc:
        specimen_from_dict(_base_dict(**extra))
    assert needle in str(exc.value)


# -- elastic–plastic ---------------------------------------------------------------------------


def _drive(spec: Specimen, path_z: np.ndarray, dt: float = 1e-3) -> np.ndarray:
    """Commit each δz of the path in turn; return the committed Fz."""
    out = np.empty_like(path_z)
    for n, z in enumerate(path_z):
        delta = np.zeros(6)
        delta[2] = z
        force, _ = spec.evaluate(n * dt, delta, ZERO)
        spec.commit(n * dt, delta, ZERO)
        out[n] = force[2]
    return out


def test_monotonic_yield_and_hardening_slope(plastic_z: ElastoPlasticSpecimen) -> None:
    kz, fy, r = 2e8, 25e3, 0.05
    dy = fy / kz
    z = np.linspace(0.0, 4 * dy, 401)
    fz = _drive(plastic_z, z)
    elastic = z <= dy
    np.testing.assert_allclose(fz[elastic], kz * z[elastic], rtol=1e-12)
    np.testing.assert_allclose(fz[~elastic], fy + r * kz * (z[~elastic] - dy), rtol=1e-12)
    assert fz[-1] == pytest.approx(25e3 + 0.05 * 2e8 * 3 * 0.125e-3)  # 28.75 kN
    assert plastic_z.plastic_deformation[2] == pytest.approx((1 - r) * 3 * dy)  # δp = (1−r)(δ−δy)
    np.testing.assert_allclose(plastic_z.true_stiffness(1.0)[2, 2], r * kz)
    events = plastic_z.pop_events()
    assert len(events) == 1 and events[0].startswith("yield on z at t=0.101000 s")
    assert plastic_z.pop_events() == []


def test_elastic_unloading_slope(plastic_z: ElastoPlasticSpecimen) -> None:
    dy = 0.125e-3
    _drive(plastic_z, np.linspace(0.0, 3 * dy, 301))
    delta = np.zeros(6)
    delta[2] = 2.5 * dy  # unloading, well inside the elastic range (2 F_y wide)
    force, tangent = plastic_z.evaluate(1.0, delta, ZERO)
    assert tangent[2, 2] == pytest.approx(2e8)
    f_peak = 25e3 + 0.05 * 2e8 * 2 * dy
    assert force[2] == pytest.approx(f_peak - 2e8 * 0.5 * dy)


def test_plastic_tangent_matches_finite_differences(plastic_z: ElastoPlasticSpecimen) -> None:
    dy = 0.125e-3
    _drive(plastic_z, np.linspace(0.0, 2 * dy, 201))
    steps = np.array([1e-7] * 3 + [1e-6] * 3)
    for z, expected_kzz in [(2.5 * dy, 0.05 * 2e8), (1.5 * dy, 2e8)]:  # loading, unloading
        delta = np.array([1e-5, 0.0, z, 1e-3, 0.0, 0.0])
        before = plastic_z.plastic_deformation
        _, tangent = plastic_z.evaluate(0.5, delta, ZERO)
        fd = _fd_tangent(plastic_z, 0.5, delta, steps)
        np.testing.assert_allclose(fd, tangent, rtol=1e-6, atol=1e-6)
        assert tangent[2, 2] == pytest.approx(expected_kzz)
        np.testing.assert_array_equal(plastic_z.plastic_deformation, before)  # no side effects


def test_hysteresis_loop_area_matches_bilinear(plastic_z: ElastoPlasticSpecimen) -> None:
    kz, fy, r = 2e8, 25e3, 0.05
    dy, da = fy / kz, 4 * fy / kz
    n = 4000  # commits per cycle
    phase = np.linspace(0.0, 2 * np.pi * 3, 3 * n + 1)
    z = da * np.sin(phase)
    fz = _drive(plastic_z, z)
    # Second cycle, from +δa to +δa: ∮ F dδ by trapezoids.
    lo, hi = n + n // 4, 2 * n + n // 4
    energy = float(np.sum(0.5 * (fz[lo + 1 : hi + 1] + fz[lo:hi]) * np.diff(z[lo : hi + 1])))
    analytic = 4 * fy * (1 - r) * (da - dy)  # parallelogram of kinematic hardening
    assert energy > 0
    assert energy == pytest.approx(analytic, rel=0.01)
    f_max = fy + r * kz * (da - dy)
    assert fz.max() == pytest.approx(f_max, rel=1e-6)
    assert fz.min() == pytest.approx(-f_max, rel=1e-6)
    assert len(plastic_z.events) == 1  # only the first yield on z is an event


@settings(max_examples=40, deadline=None)
@given(path=st.lists(st.floats(-1e-3, 1e-3), min_size=1, max_size=40))
def test_force_never_leaves_the_yield_surface(path: list[float]) -> None:
    fy = np.full(6, np.inf)
    fy[2] = 25e3
    spec = ElastoPlasticSpecimen(PAPER_K, fy, 0.05, damping_s=0.0)
    for n, z in enumerate(path):
        delta = np.array([0.0, 0.0, z, 0.0, 0.0, 0.0])
        spec.commit(n * 1e-3, delta, ZERO)
        force, _ = spec.evaluate(n * 1e-3, delta, ZERO)
        assert abs(force[2] - spec.back_force[2]) <= 25e3 * (1 + 1e-12)


def test_reset_restores_virgin_state(plastic_z: ElastoPlasticSpecimen) -> None:
    _drive(plastic_z, np.linspace(0.0, 1e-3, 50))
    plastic_z.reset()
    np.testing.assert_array_equal(plastic_z.plastic_deformation, ZERO)
    assert plastic_z.events == [] and not plastic_z.broken
    delta = np.array([0.0, 0.0, 1e-4, 0.0, 0.0, 0.0])
    assert plastic_z.evaluate(0.0, delta, ZERO)[0][2] == pytest.approx(2e4)


# -- fracture ----------------------------------------------------------------------------------


def test_fracture_on_plastic_limit() -> None:
    fy = np.full(6, np.inf)
    fy[2] = 25e3
    fracture = FractureCriterion(
        plastic_limit=np.array([np.inf, np.inf, 1e-3, np.inf, np.inf, np.inf]),
        residual_factor=1e-4,
        duration_s=0.002,
    )
    spec = ElastoPlasticSpecimen(PAPER_K, fy, 0.05, damping_s=0.0, fracture=fracture)
    dt, dy = 1e-3, 0.125e-3
    # Plastic deformation 0.95·(δ − δy) passes 1 mm at δ = 1.178 mm; ramp 0.01 mm per tick.
    z = np.arange(0.0, 2e-3, 1e-5)
    broke_at = None
    for n, zn in enumerate(z):
        delta = np.array([0.0, 0.0, zn, 0.0, 0.0, 0.0])
        spec.commit(n * dt, delta, ZERO)
        if spec.broken and broke_at is None:
            broke_at = n
    assert broke_at is not None
    assert 0.95 * (z[broke_at] - dy) > 1e-3 >= 0.95 * (z[broke_at - 1] - dy)
    t_f = broke_at * dt
    fractures = [e for e in spec.pop_events() if e.startswith("fracture")]
    assert len(fractures) == 1 and f"t={t_f:.6f} s" in fractures[0]
    assert spec.stiffness_factor(t_f - 0.001) == 1.0
    assert spec.stiffness_factor(t_f + 0.001) == pytest.approx(0.5 + 0.5e-4)  # mid-ramp
    assert spec.stiffness_factor(t_f + 0.002) == pytest.approx(1e-4)
    tangent = PAPER_K.copy()
    tangent[2] *= 0.05  # the last committed step on z was yielding
    np.testing.assert_allclose(spec.true_stiffness(t_f + 0.01), 1e-4 * np.diag(tangent))
    force, _ = spec.evaluate(t_f + 0.01, np.array([1e-4, 0, z[-1], 0, 0, 0]), ZERO)
    assert abs(force[0]) == pytest.approx(1e-4 * 2e4)  # 2 N left of 20 kN on x
    assert force[2] < 1e-3 * 25e3


def test_fracture_on_max_force_linear_triggers_once() -> None:
    fracture = FractureCriterion(max_force=np.array([np.inf, np.inf, 30e3, np.inf, np.inf, 500.0]))
    spec = LinearSpecimen(PAPER_K, fracture=fracture)
    z = np.linspace(0.0, 0.3e-3, 31)  # 30 kN at 0.15 mm, reached at sample 15
    for n, zn in enumerate(z):
        spec.commit(n * 1e-3, np.array([0.0, 0.0, zn, 0.0, 0.0, 0.0]), ZERO)
    assert spec.broken
    assert spec.fracture_time_s == pytest.approx(0.016)  # 32 kN > 30 kN
    events = spec.pop_events()
    assert len(events) == 1
    assert events[0] == "fracture at t=0.016000 s (|F| on z 32000 > max_force 30000)"
    np.testing.assert_allclose(spec.true_stiffness(1.0), 1e-4 * np.diag(PAPER_K), rtol=1e-12)
    np.testing.assert_allclose(spec.damping(1.0), 2e-5 * 1e-4 * np.diag(PAPER_K), rtol=1e-12)
    np.testing.assert_allclose(spec.true_stiffness(0.015), np.diag(PAPER_K))  # before the crack
    spec.reset()
    assert not spec.broken
    np.testing.assert_allclose(spec.true_stiffness(1.0), np.diag(PAPER_K))


# -- files ------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", BUILT_INS)
def test_every_builtin_loads_and_builds(name: str) -> None:
    cfg = load_specimen(find_specimen(name, [SPECIMEN_DIR]))
    assert cfg.name == name
    spec = build_specimen(cfg)
    assert isinstance(spec, Specimen)
    np.testing.assert_allclose(spec.true_stiffness(0.0), cfg.stiffness_matrix)
    force, tangent = spec.evaluate(0.0, np.full(6, 1e-6), ZERO)
    np.testing.assert_allclose(force, cfg.stiffness_matrix @ np.full(6, 1e-6), rtol=1e-12)
    assert np.all(np.linalg.eigvalsh(tangent) > 0)


def test_builtin_set_and_paper_values() -> None:
    assert set(BUILT_INS) >= {
        "paper-steel",
        "paper-softening",
        "paper-steel-5x-stiffer",
        "paper-steel-5x-softer",
        "coupled-example",
        "steel-elastic-plastic",
    }
    k = {n: np.diag(load_specimen(SPECIMEN_DIR / f"{n}.yaml").stiffness_matrix) for n in BUILT_INS}
    np.testing.assert_array_equal(k["paper-steel"], PAPER_K)
    np.testing.assert_allclose(k["paper-steel-5x-stiffer"], 5 * PAPER_K)
    np.testing.assert_allclose(k["paper-steel-5x-softer"], 0.2 * PAPER_K)
    ep = load_specimen(SPECIMEN_DIR / "steel-elastic-plastic.yaml")
    assert ep.plastic is not None and ep.plastic.yield_[2] == 25e3


def test_find_specimen_unknown_lists_names(tmp_path: Path) -> None:
    assert find_specimen("paper-steel.yaml", [tmp_path, SPECIMEN_DIR]).parent == SPECIMEN_DIR
    own = tmp_path / "mine.yaml"
    own.write_text("name: mine\nstiffness: [1, 1, 1, 1, 1, 1]\n")
    assert find_specimen(str(own), [SPECIMEN_DIR]) == own
    assert "mine" in available_specimens([tmp_path, SPECIMEN_DIR])
    with pytest.raises(ConfigError, match=r"'nope' is neither a file nor a built-in") as exc:
        find_specimen("nope", [SPECIMEN_DIR])
    listed = "available: coupled-example, paper-softening, paper-softening-5x-softer,"
    assert listed in str(exc.value)


def test_load_specimen_reports_yaml_and_missing_files(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: [unclosed\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_specimen(bad)
    with pytest.raises(ConfigError, match="cannot read specimen file"):
        load_specimen(tmp_path / "missing.yaml")
    bad.write_text("- 1\n- 2\n")
    with pytest.raises(ConfigError, match="a specimen file is a mapping"):
        load_specimen(bad)


@pytest.mark.parametrize("start", [0.6995, 0.7, 0.7502, 0.7996, 0.95])
def test_stiffness_factors_over_a_period_match_the_pointwise_ones(start: float) -> None:
    """The compiled plant's per-substep multipliers (engine.plant): from the period's ends where
    m(t) is linear, pointwise where a ramp starts or ends inside the period."""
    spec = LinearSpecimen(np.full(6, 2e7), schedule=StiffnessSchedule([(0.7, 0.8, 0.1)]))
    h, n = 1.25e-4, 8
    pointwise = [spec.stiffness_factor(start + j * h) for j in range(n)]
    np.testing.assert_allclose(spec.stiffness_factors(start, h, n), pointwise, rtol=1e-12)
    assert spec.stiffness_factors(0.6995, h, n)[0] == 1.0  # before the ramp: exactly 1


def _searched(spec: LinearSpecimen, t: float) -> float:
    """m(t) by the schedule's search, neither remembered stretch nor value used."""
    spec._flat_span, spec._m_memo = None, None
    return spec.stiffness_factor(t)


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.floats(-0.5, 2.5), min_size=1, max_size=40),
    st.integers(0, 40),
    st.floats(1e-4, 0.05),
)
def test_the_remembered_flat_stretch_gives_the_searched_factor(
    times: list[float], crack_at: int, period: float
) -> None:
    """stiffness_factor answers a t in the flat stretch its last search found without searching,
    and stiffness_factors a period inside it: over any order of times, across ramps that meet
    and a fracture part way (which turns the shortcut off), both give what the search gives,
    bit for bit."""
    schedule = StiffnessSchedule([(0.2, 0.4, 0.5), (0.4, 0.9, 0.4), (1.5, 2.0, 0.5)])
    fracture = FractureCriterion(max_force=np.array([np.inf, np.inf, 30e3, np.inf, np.inf, np.inf]))
    spec = LinearSpecimen(PAPER_K, schedule=schedule, fracture=fracture)
    twin = LinearSpecimen(PAPER_K, schedule=schedule, fracture=fracture)
    for i, t in enumerate(times):
        if i == crack_at:  # ≥ 40 kN on z at any m: both crack at t
            for s in (spec, twin):
                s.commit(t, np.array([0.0, 0.0, 2e-3, 0.0, 0.0, 0.0]), ZERO)
            assert spec.broken
        assert spec.stiffness_factor(t) == _searched(twin, t)
        n = 8
        h = period / n
        got = spec.stiffness_factors(t, h, n)
        expected = [_searched(twin, t + j * h) for j in range(n)]
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=0)
        if spec._flat_schedule(t, t + n * h) is not None:  # the shortcut: exactly m(t)
            assert (got == _searched(twin, t)).all()


def test_the_schedules_flat_stretches_and_their_values() -> None:
    schedule = StiffnessSchedule([(0.2, 0.4, 0.5), (0.4, 0.9, 0.4)])
    assert schedule.flat_span(0.1) == (-np.inf, 0.2, 1.0)
    assert schedule.flat_span(0.2) is None  # a ramp's start is inside it
    assert schedule.flat_span(0.5) is None
    assert schedule.flat_span(0.9) == (0.9, np.inf, 0.2)  # from a ramp's end on
    for t in np.linspace(-1.0, 3.0, 401):
        span = schedule.flat_span(float(t))
        if span is not None:
            a, b, s = span
            assert a <= t < b
            assert schedule.factor(float(t)) == s
