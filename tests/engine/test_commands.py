"""Command generation: waveform values, sequences, composition and speed."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from engine.commands import (
    EDGE_TOLERANCE,
    Hold,
    Program,
    Ramp,
    Sine,
    Square,
    Triangle,
    timing_problems,
)
from engine.units import WRENCH_NAMES

A, F, MEAN = 20e3, 2.5, 1e3  # amplitude N, frequency Hz, mean N
T = 1.0 / F
TOL = 1e-9 * A

amplitudes = st.floats(0.0, 5e4)
frequencies = st.floats(0.05, 100.0)
phases = st.floats(-720.0, 720.0)
means = st.floats(-1e4, 1e4)
times = st.floats(0.0, 10.0)


def one_channel(seg: Sine | Triangle | Square | Ramp | Hold, duration_s: float = 10.0) -> Program:
    return Program({"Fz": [seg]}, duration_s=duration_s)


# --- single waveforms ------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("t", "expected"),
    [(0.0, MEAN), (T / 4, MEAN + A), (T / 2, MEAN), (3 * T / 4, MEAN - A), (T, MEAN)],
)
def test_sine_peaks_and_zero_crossings(t: float, expected: float) -> None:
    seg = Sine(amplitude=A, mean=MEAN, frequency_hz=F)
    assert seg.at(t) == pytest.approx(expected, abs=TOL)


def test_sine_phase_shifts_like_the_argument() -> None:
    seg = Sine(amplitude=A, frequency_hz=F, phase_deg=90.0)  # a cosine
    assert seg.at(0.0) == pytest.approx(A, abs=TOL)
    assert seg.at(T / 4) == pytest.approx(0.0, abs=TOL)


@pytest.mark.parametrize(
    ("t", "expected"),
    [
        (0.0, MEAN),
        (T / 8, MEAN + A / 2),
        (T / 4, MEAN + A),  # corner
        (3 * T / 8, MEAN + A / 2),
        (T / 2, MEAN),
        (3 * T / 4, MEAN - A),  # corner
        (7 * T / 8, MEAN - A / 2),
        (T, MEAN),
    ],
)
def test_triangle_values(t: float, expected: float) -> None:
    seg = Triangle(amplitude=A, mean=MEAN, frequency_hz=F)
    assert seg.at(t) == pytest.approx(expected, abs=TOL)


def test_triangle_is_piecewise_linear_with_sharp_corners() -> None:
    seg = Triangle(amplitude=A, frequency_hz=F)
    slope = 4 * A * F  # N/s on every flank
    h = 1e-6
    assert (seg.at(T / 4) - seg.at(T / 4 - h)) / h == pytest.approx(slope, rel=1e-6)
    assert (seg.at(T / 4 + h) - seg.at(T / 4)) / h == pytest.approx(-slope, rel=1e-6)
    assert (seg.at(0.1 * T) - seg.at(0.05 * T)) / (0.05 * T) == pytest.approx(slope, rel=1e-9)


@given(amplitudes, frequencies, phases, times)
def test_triangle_matches_arcsin_of_sine(a: float, f: float, phi: float, t: float) -> None:
    tri = Triangle(amplitude=a, frequency_hz=f, phase_deg=phi).at(t)
    theta = 2 * math.pi * f * t + math.radians(phi)
    assert tri == pytest.approx(a * 2 / math.pi * math.asin(math.sin(theta)), abs=1e-6 * a + 1e-9)


def test_square_levels_and_edges_are_right_continuous() -> None:
    seg = Square(amplitude=A, mean=MEAN, frequency_hz=F)
    assert seg.at(0.0) == MEAN + A  # +A on the first half period
    assert seg.at(T / 4) == MEAN + A
    assert seg.at(T / 2 - 1e-6) == MEAN + A
    assert seg.at(T / 2) == MEAN - A  # exactly at an edge: the half period that starts there
    assert seg.at(3 * T / 4) == MEAN - A
    assert seg.at(T - 1e-6) == MEAN - A
    assert seg.at(T) == MEAN + A


def test_square_edge_is_deterministic_for_accumulated_ticks() -> None:
    # 200 ticks of 1 ms summed in floating point miss 0.2 s by round-off; still on the edge.
    seg = Square(amplitude=A, frequency_hz=F)
    t = 0.0
    for _ in range(200):
        t += 1e-3
    assert t != 0.2
    assert abs(2 * F * t - 1.0) < EDGE_TOLERANCE
    assert seg.at(t) == -A
    assert one_channel(seg).sample_many(np.array([t, 0.2]))[:, 2].tolist() == [-A, -A]


def test_square_edges_agree_for_accumulated_and_exact_ticks() -> None:
    prog = Program(
        {"Fz": Square(amplitude=A, frequency_hz=F), "Mz": Square(amplitude=1.0, frequency_hz=3.0)},
        duration_s=2.0,
    )
    t, differ = 0.0, 0
    for k in range(2000):
        differ += not np.array_equal(prog.sample(t), prog.sample(k / 1000))
        t += 1e-3
    assert differ == 0


@given(amplitudes, frequencies, phases, times)
def test_square_is_sign_of_sine_away_from_edges(a: float, f: float, phi: float, t: float) -> None:
    theta = 2 * math.pi * f * t + math.radians(phi)
    s = math.sin(theta)
    if abs(s) < 1e-6:
        return  # at an edge the convention is tested above
    assert Square(amplitude=a, frequency_hz=f, phase_deg=phi).at(t) == math.copysign(a, s)


def test_square_rise_time_gives_linear_edges_centred_on_the_ideal_edge() -> None:
    rise = 0.02
    seg = Square(amplitude=A, frequency_hz=F, rise_time_s=rise)
    assert seg.at(0.0) == pytest.approx(0.0, abs=TOL)  # mid-edge at t = 0: starts at the mean
    assert seg.at(rise / 4) == pytest.approx(A / 2, abs=TOL)
    assert seg.at(rise / 2) == pytest.approx(A, abs=TOL)
    assert seg.at(T / 4) == A
    assert seg.at(T / 2 - rise / 4) == pytest.approx(A / 2, abs=TOL)
    assert seg.at(T / 2) == pytest.approx(0.0, abs=TOL)
    assert seg.at(T / 2 + rise / 2) == pytest.approx(-A, abs=TOL)
    assert seg.at(T - rise / 4) == pytest.approx(-A / 2, abs=TOL)


def test_square_rise_time_may_not_exceed_half_a_period() -> None:
    Square(amplitude=A, frequency_hz=F, rise_time_s=T / 2)  # a triangle: allowed
    with pytest.raises(ValueError, match="rise_time_s"):
        Square(amplitude=A, frequency_hz=F, rise_time_s=T / 2 + 1e-6)


@pytest.mark.parametrize("cls", [Sine, Triangle, Square])
@given(a=amplitudes, f=frequencies, phi=phases, mean=means, t=times, n=st.integers(1, 5))
def test_periodic_waveforms_repeat_and_stay_in_band(
    cls: type[Sine], a: float, f: float, phi: float, mean: float, t: float, n: int
) -> None:
    seg = cls(amplitude=a, frequency_hz=f, phase_deg=phi, mean=mean)
    v = seg.at(t)
    assert abs(v - mean) <= a * (1 + 1e-9) + 1e-9 * abs(mean)
    period = 1.0 / f
    u = 2 * (f * t + phi / 360)
    if cls is Square and abs(u - round(u)) < 1e-6:
        return  # on an edge round-off of t + n T may pick either side
    assert seg.at(t + n * period) == pytest.approx(v, abs=1e-6 * (a + abs(mean)) + 1e-9)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"amplitude": -1.0, "frequency_hz": 1.0}, "amplitude"),
        ({"amplitude": 1.0, "frequency_hz": 0.0}, "frequency_hz"),
        ({"amplitude": 1.0, "frequency_hz": 1.0, "duration_s": 1.0, "cycles": 2.0}, "not both"),
        ({"amplitude": 1.0, "frequency_hz": 1.0, "cycles": -1.0}, "cycles"),
        ({"amplitude": 1.0, "frequency_hz": 1.0, "duration_s": math.inf}, "duration_s"),
    ],
)
def test_invalid_periodic_segments_raise(kwargs: dict[str, float], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        Sine(**kwargs)


def test_length_from_cycles() -> None:
    assert Sine(amplitude=1.0, frequency_hz=2.5, cycles=3).length_s == pytest.approx(1.2)
    assert Triangle(amplitude=1.0, frequency_hz=2.5, duration_s=0.7).length_s == 0.7
    assert Sine(amplitude=1.0, frequency_hz=2.5).length_s is None


# --- sequences -------------------------------------------------------------------------------


def test_ramp_hold_sine_sequence_is_continuous() -> None:
    prog = Program(
        {
            "Mx": [
                Ramp(to=100.0, duration_s=0.2),
                Hold(duration_s=0.3),
                Sine(amplitude=150.0, mean=100.0, frequency_hz=2.5),
            ]
        },
        duration_s=2.0,
    )

    def mx(t: float) -> float:
        return float(prog.sample(t)[3])

    assert mx(0.0) == 0.0
    assert mx(0.1) == pytest.approx(50.0)
    assert mx(0.2 - 1e-9) == pytest.approx(100.0, abs=1e-5)
    assert mx(0.2) == 100.0
    assert mx(0.35) == 100.0  # the hold keeps the ramp's end value
    assert mx(0.5) == pytest.approx(100.0)  # the sine starts at its mean
    assert mx(0.5 + 0.1) == pytest.approx(250.0)  # quarter period into the sine
    # no jump anywhere: the largest step between 0.1 ms samples is the sine's slope × dt
    t = np.arange(0.0, 2.0, 1e-4)
    steps = np.abs(np.diff(prog.sample_many(t)[:, 3]))
    assert steps.max() <= 2 * math.pi * 2.5 * 150.0 * 1e-4 * 1.001


def test_ramp_from_a_periodic_end_value_and_explicit_start() -> None:
    prog = Program(
        {
            "Fz": [
                Sine(amplitude=A, frequency_hz=F, cycles=1.25),  # ends at the peak, +A
                Ramp(to=0.0, duration_s=0.5),
                Ramp(start=-5e3, to=5e3, duration_s=0.5),
                Hold(value=1e3),
            ]
        },
        duration_s=2.0,
    )
    t_end = 1.25 / F
    assert prog.sample(t_end)[2] == pytest.approx(A)
    assert prog.sample(t_end + 0.25)[2] == pytest.approx(A / 2)
    assert prog.sample(t_end + 0.5)[2] == -5e3  # explicit start overrides the previous end
    assert prog.sample(t_end + 0.75)[2] == pytest.approx(0.0, abs=1e-9)
    assert prog.sample(1.9)[2] == 1e3


def test_segment_after_a_square_starts_from_its_last_commanded_value() -> None:
    # One whole cycle ends exactly on a rising edge: the square last commanded -A.
    prog = Program({"Fz": [Square(amplitude=A, frequency_hz=F, cycles=1), Hold()]}, duration_s=1.0)
    assert prog.sample(T - 1e-6)[2] == -A
    assert prog.sample(T)[2] == -A
    assert prog.sample(0.9)[2] == -A


def test_phase_is_per_segment() -> None:
    # Each segment's waveform restarts at its own τ = 0 with its own phase.
    prog = Program(
        {
            "Fx": [
                Sine(amplitude=1.0, frequency_hz=1.0, duration_s=0.3),
                Sine(amplitude=1.0, frequency_hz=1.0),
            ]
        },
        duration_s=1.0,
    )
    assert prog.sample(0.3 - 1e-12)[0] == pytest.approx(math.sin(2 * math.pi * 0.3))
    assert prog.sample(0.3)[0] == pytest.approx(0.0, abs=1e-12)
    assert prog.sample(0.55)[0] == pytest.approx(1.0)


def test_before_start_and_after_a_finite_end() -> None:
    prog = Program({"Fz": [Ramp(start=1.0, to=3.0, duration_s=1.0)]}, duration_s=1.0)
    assert prog.sample(-0.5)[2] == 1.0
    assert prog.sample(1.0)[2] == 3.0
    assert prog.sample(5.0)[2] == 3.0
    open_ended = one_channel(Sine(amplitude=A, frequency_hz=F), duration_s=1.0)
    assert open_ended.sample(3 * T + T / 4)[2] == pytest.approx(A)  # runs on past the end


@pytest.mark.parametrize(
    ("segments", "duration", "index", "match"),
    [
        ([Sine(amplitude=1, frequency_hz=1), Hold()], 2.0, 0, "only the last segment"),
        ([Hold(), Hold()], 2.0, 0, "only the last segment"),
        ([Ramp(to=1, duration_s=1.0)], 2.0, 0, "gap"),
        ([Ramp(to=1, duration_s=1.5), Hold(duration_s=1.0)], 2.0, 1, "after the end"),
        ([Ramp(to=1, duration_s=2.0), Hold()], 2.0, 1, "at or after the end"),
        ([], 2.0, 0, "at least one"),
    ],
)
def test_timing_problems(segments: list[Ramp], duration: float, index: int, match: str) -> None:
    problems = timing_problems(segments, duration)
    assert len(problems) == 1
    assert problems[0][0] == index
    assert match in problems[0][1]
    with pytest.raises(ValueError, match=match):
        Program({"My": segments}, duration_s=duration)


def test_timing_exact_cover_is_fine() -> None:
    segs = [Sine(amplitude=1, frequency_hz=3.0, cycles=3), Ramp(to=0, duration_s=1.0)]
    assert timing_problems(segs, 2.0) == []


# --- composition -----------------------------------------------------------------------------


@pytest.fixture
def six_program() -> Program:
    return Program(
        {
            name: Sine(amplitude=10.0 * (i + 1), frequency_hz=F, phase_deg=60.0 * i)
            for i, name in enumerate(WRENCH_NAMES)
        },
        duration_s=2.0,
    )


def test_six_component_composition(six_program: Program) -> None:
    t = 0.37
    expected = [
        10.0 * (i + 1) * math.sin(2 * math.pi * F * t + math.radians(60.0 * i)) for i in range(6)
    ]
    np.testing.assert_allclose(six_program.sample(t), expected, rtol=1e-12, atol=1e-12)
    assert six_program.active_mask().tolist() == [True] * 6


def test_unlisted_channels_are_zero_and_inactive() -> None:
    prog = Program({2: Sine(amplitude=A, frequency_hz=F), 5: Hold(value=7.0)}, duration_s=2.0)
    w = prog.sample(T / 4)
    assert w.shape == (6,)
    assert w.tolist() == [0.0, 0.0, pytest.approx(A), 0.0, 0.0, 7.0]
    assert prog.active_mask().tolist() == [False, False, True, False, False, True]
    assert prog.segments("Mz") == (Hold(value=7.0),)
    assert prog.segments("Fx") == ()


@pytest.mark.parametrize(
    ("channels", "match"),
    [
        ({"Fw": Hold()}, "unknown channel"),
        ({6: Hold()}, "outside"),
        ({"Fz": Hold(), 2: Hold()}, "twice"),
    ],
)
def test_bad_channels_raise(channels: dict[str | int, Hold], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        Program(channels, duration_s=1.0)  # type: ignore[arg-type]


def test_duration_must_be_positive() -> None:
    with pytest.raises(ValueError, match="duration_s"):
        Program({}, duration_s=0.0)


def _mixed_program() -> Program:
    return Program(
        {
            "Fx": [
                Ramp(to=5e3, duration_s=0.25),
                Hold(duration_s=0.25),
                Sine(amplitude=5e3, mean=5e3, frequency_hz=2.5),
            ],
            "Fz": [
                Square(amplitude=A, frequency_hz=3.0, cycles=3),
                Triangle(amplitude=A, frequency_hz=2.5, phase_deg=33.0),
            ],
            "Mx": Square(amplitude=150.0, frequency_hz=3.0, rise_time_s=0.01, phase_deg=45.0),
            "Mz": [
                Triangle(amplitude=150.0, frequency_hz=2.5, duration_s=1.1),
                Hold(duration_s=0.9),
            ],
        },
        duration_s=2.0,
    )


@given(st.lists(st.floats(-0.5, 3.0), min_size=1, max_size=50))
def test_sample_many_agrees_with_sample(ts: list[float]) -> None:
    prog = _mixed_program()
    many = prog.sample_many(np.array(ts))
    assert many.shape == (len(ts), 6)
    one = np.array([prog.sample(t) for t in ts])
    np.testing.assert_allclose(many, one, rtol=1e-12, atol=1e-9)


def test_sample_many_on_the_tick_grid_including_edges() -> None:
    prog = _mixed_program()
    t = np.arange(2001) * 1e-3
    np.testing.assert_array_equal(
        prog.sample_many(t)[:, [2]] == A, np.array([prog.sample(x)[[2]] == A for x in t])
    )
    np.testing.assert_allclose(prog.sample_many(t), [prog.sample(x) for x in t], atol=1e-9)


def test_channel_info() -> None:
    info = {c.name: c for c in _mixed_program().channel_info()}
    assert list(info) == ["Fx", "Fz", "Mx", "Mz"]
    fx = info["Fx"]
    assert (fx.dof_index, fx.unit, fx.kinds) == (0, "N", ("ramp", "hold", "sine"))
    assert (fx.amplitude, fx.mean, fx.frequency_hz, fx.peak_abs) == (5e3, 5e3, 2.5, 10e3)
    fz = info["Fz"]
    assert fz.kinds == ("square", "triangle")
    # the first segment wins the amplitude tie
    assert (fz.amplitude, fz.frequency_hz, fz.phase_deg) == (A, 3.0, 0.0)
    assert (info["Mx"].dof_index, info["Mx"].unit, info["Mx"].amplitude) == (3, "N·m", 150.0)
    assert info["Mz"].kinds == ("triangle", "hold")


def test_channel_info_without_periodic_segments() -> None:
    prog = Program({"Fy": [Ramp(to=-300.0, duration_s=1.0), Hold()]}, duration_s=2.0)
    (info,) = prog.channel_info()
    assert (info.amplitude, info.mean, info.frequency_hz, info.peak_abs) == (
        0.0,
        -300.0,
        None,
        300.0,
    )
