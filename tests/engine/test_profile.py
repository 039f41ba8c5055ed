"""Profiles: validation messages, the built-in files, lookup by name."""

from __future__ import annotations

import copy
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from engine.build import ControllerSettings
from engine.commands import Ramp, Sine, Square
from engine.errors import ConfigError
from engine.profile import (
    Profile,
    available_profiles,
    find_profile,
    load_profile,
    profile_from_dict,
)

PROFILES_DIR = Path(__file__).resolve().parents[2] / "profiles"
NAMES = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")


@pytest.fixture
def minimal() -> dict[str, Any]:
    return {
        "name": "demo",
        "duration_s": 2.0,
        "default_variant": "sine",
        "variants": {
            "sine": {
                "channels": {
                    "Fz": {"waveform": "sine", "amplitude": 20000.0, "frequency_hz": 2.5},
                    "Mx": [
                        {"waveform": "ramp", "to": 100.0, "duration_s": 0.2},
                        {
                            "waveform": "sine",
                            "amplitude": 150.0,
                            "mean": 100.0,
                            "frequency_hz": 2.5,
                        },
                    ],
                }
            }
        },
    }


def error_lines(data: dict[str, Any]) -> list[str]:
    with pytest.raises(ConfigError) as info:
        profile_from_dict(data, "test.yaml")
    lines = str(info.value).splitlines()
    assert lines[0] == "test.yaml: invalid profile file"
    return [line.strip() for line in lines[1:]]


# --- validation --------------------------------------------------------------------------------


def test_minimal_profile_builds_a_program(minimal: dict[str, Any]) -> None:
    prof = profile_from_dict(minimal)
    assert prof.variant_names == ("sine",)
    prog = prof.program()
    assert prog.duration_s == 2.0
    assert prog.active_mask().tolist() == [False, False, True, True, False, False]
    assert prog.segments("Mx") == (
        Ramp(to=100.0, duration_s=0.2),
        Sine(amplitude=150.0, mean=100.0, frequency_hz=2.5),
    )
    assert prog.sample(0.1)[3] == pytest.approx(50.0)
    assert prog.sample(0.2 + 0.1)[3] == pytest.approx(250.0)


def test_single_segment_is_shorthand_for_a_list(minimal: dict[str, Any]) -> None:
    as_list = copy.deepcopy(minimal)
    fz = as_list["variants"]["sine"]["channels"]["Fz"]
    as_list["variants"]["sine"]["channels"]["Fz"] = [fz]
    assert profile_from_dict(as_list) == profile_from_dict(minimal)


def test_bad_channel_name_is_named(minimal: dict[str, Any]) -> None:
    minimal["variants"]["sine"]["channels"]["Fw"] = {"waveform": "hold"}
    (line,) = error_lines(minimal)
    assert line.startswith("variants.sine.channels.Fw.[key]: ")
    assert "'Fx'" in line and "'Mz'" in line


def test_negative_amplitude_is_named(minimal: dict[str, Any]) -> None:
    minimal["variants"]["sine"]["channels"]["Fz"]["amplitude"] = -1.0
    assert error_lines(minimal) == [
        "variants.sine.channels.Fz.0.sine.amplitude: Input should be greater than or equal to 0"
    ]


def test_missing_default_variant_is_named(minimal: dict[str, Any]) -> None:
    minimal["default_variant"] = "triangle"
    assert error_lines(minimal) == [
        "default_variant: 'triangle' is not a variant; variants are sine"
    ]


def test_absent_default_variant_is_named(minimal: dict[str, Any]) -> None:
    del minimal["default_variant"]
    assert error_lines(minimal) == ["default_variant: Field required"]


@pytest.mark.parametrize(
    ("where", "key"),
    [
        ((), "units"),
        (("variants", "sine"), "channel"),
        (("variants", "sine", "channels", "Fz"), "amp"),
    ],
)
def test_unknown_key_is_named(minimal: dict[str, Any], where: tuple[str, ...], key: str) -> None:
    node = minimal
    for part in where:
        node = node[part]
    node[key] = 1.0
    (line,) = error_lines(minimal)
    assert line.endswith(f"{key}: Extra inputs are not permitted")
    assert line.startswith(".".join(where))


@pytest.mark.parametrize(
    ("segment", "expected"),
    [
        (
            {"waveform": "sine", "amplitude": 1.0, "frequency_hz": 150.0},
            "Fz.0.sine.frequency_hz: Input should be less than or equal to 100",
        ),
        (
            {"waveform": "triangle", "amplitude": 1.0, "frequency_hz": 0.0},
            "Fz.0.triangle.frequency_hz: Input should be greater than 0",
        ),
        (
            {"waveform": "ramp", "to": 1.0, "duration_s": -0.2},
            "Fz.0.ramp.duration_s: Input should be greater than 0",
        ),
        (
            {"waveform": "sine", "amplitude": 1.0, "frequency_hz": 1.0, "cycles": 0},
            "Fz.0.sine.cycles: Input should be greater than 0",
        ),
        (
            {
                "waveform": "sine",
                "amplitude": 1.0,
                "frequency_hz": 1.0,
                "cycles": 2,
                "duration_s": 2,
            },
            "Fz.0.sine: Value error, give duration_s or cycles, not both",
        ),
        (
            {"waveform": "square", "amplitude": 1.0, "frequency_hz": 3.0, "rise_time_s": 0.5},
            "Fz.0.square: Value error, rise_time_s=0.5 exceeds half a period",
        ),
        ({"waveform": "ramp", "duration_s": 1.0}, "Fz.0.ramp.to: Field required"),
        ({"waveform": "sawtooth"}, "Fz.0: Input tag 'sawtooth' found using 'waveform' does not"),
        (
            {"waveform": "sine", "amplitude": "nan", "frequency_hz": 1.0},
            "Fz.0.sine.amplitude: Input should be a finite number",
        ),
    ],
)
def test_segment_errors_are_named(
    minimal: dict[str, Any], segment: dict[str, Any], expected: str
) -> None:
    minimal["variants"]["sine"]["channels"]["Fz"] = segment
    (line,) = error_lines(minimal)
    assert line.startswith(f"variants.sine.channels.{expected}")


@pytest.mark.parametrize(
    ("segments", "expected"),
    [
        (
            [{"waveform": "hold"}, {"waveform": "hold"}],
            "variants.sine.channels.Fz.0: hold needs duration_s: only the last segment is open",
        ),
        (
            [{"waveform": "sine", "amplitude": 1.0, "frequency_hz": 1.0}, {"waveform": "hold"}],
            "variants.sine.channels.Fz.0: sine needs duration_s or cycles",
        ),
        (
            [{"waveform": "ramp", "to": 1.0, "duration_s": 1.5}],
            "variants.sine.channels.Fz.0: the last segment ends at 1.5 s, leaving a gap",
        ),
        (
            [
                {"waveform": "sine", "amplitude": 1.0, "frequency_hz": 2.5, "cycles": 4},
                {"waveform": "hold", "duration_s": 0.5},
            ],
            "variants.sine.channels.Fz.1: hold ends at 2.1 s, after the end of the program (2 s)",
        ),
    ],
)
def test_timing_errors_are_named(
    minimal: dict[str, Any], segments: list[dict[str, Any]], expected: str
) -> None:
    minimal["variants"]["sine"]["channels"]["Fz"] = segments
    (line,) = error_lines(minimal)
    assert line.startswith(expected)


def test_every_cross_field_error_is_listed(minimal: dict[str, Any]) -> None:
    minimal["default_variant"] = "nope"
    minimal["variants"]["sine"]["channels"]["Fy"] = {"waveform": "hold", "duration_s": 1.0}
    minimal["variants"]["other"] = {
        "channels": {"Mz": {"waveform": "ramp", "to": 1, "duration_s": 3}}
    }
    lines = error_lines(minimal)
    assert len(lines) == 3
    assert lines[0].startswith("default_variant:")
    assert lines[1].startswith("variants.sine.channels.Fy.0: the last segment ends at 1 s")
    assert lines[2].startswith("variants.other.channels.Mz.0: ramp ends at 3 s")


@pytest.mark.parametrize(
    ("field", "value", "expected"),
    [
        ("name", "Six Component", "name: String should match pattern"),
        ("duration_s", 0, "duration_s: Input should be greater than 0"),
        ("variants", {}, "variants: Dictionary should have at least 1 item"),
    ],
)
def test_top_level_errors_are_named(
    minimal: dict[str, Any], field: str, value: object, expected: str
) -> None:
    minimal[field] = value
    assert error_lines(minimal)[0].startswith(expected)


def test_unknown_variant_lists_the_available_ones(minimal: dict[str, Any]) -> None:
    prof = profile_from_dict(minimal)
    with pytest.raises(ConfigError, match=r"unknown variant 'square'; available: sine"):
        prof.program("square")


def test_specimen_override_per_variant(minimal: dict[str, Any]) -> None:
    minimal["specimen"] = "paper-steel"
    minimal["variants"]["soft"] = copy.deepcopy(minimal["variants"]["sine"])
    minimal["variants"]["soft"]["specimen"] = "paper-softening"
    prof = profile_from_dict(minimal)
    assert prof.specimen_for() == "paper-steel"
    assert prof.specimen_for("soft") == "paper-softening"


def test_a_profile_recommends_its_controller(minimal: dict[str, Any]) -> None:
    assert "controller" not in profile_from_dict(minimal).model_dump(mode="json")
    assert profile_from_dict(minimal).controller_settings() == ControllerSettings()
    minimal["controller"] = {"kind": "adaptive", "estimator": {"adaptation": "unloading"}}
    settings = profile_from_dict(minimal).controller_settings()
    assert (settings.kind, settings.estimator.adaptation) == ("adaptive", "unloading")
    assert settings.gains == ControllerSettings().gains  # the rest: the defaults
    # the HCF profiles name the fixed-gain PID (the RLS adaptation chatters on their bar)
    for name in ("hcf", "hcf-blocks"):
        assert load_profile(PROFILES_DIR / f"{name}.yaml").controller_settings().kind == "pid"
    assert load_profile(PROFILES_DIR / "lcf.yaml").controller is None


@pytest.mark.parametrize(
    ("controller", "named"),
    [
        ({"kind": "fuzzy"}, "controller.kind: Input should be 'pid' or 'adaptive'"),
        ({"gains": {"kp": 11}}, "controller.gains.kp: Input should be less than or equal to 10"),
        ({"estimator": {"adaptation": "x"}}, "controller.estimator.adaptation: Input should be"),
        ({"kinds": "pid"}, "controller.kinds: Extra inputs are not permitted"),
    ],
)
def test_bad_profile_controllers_are_named(
    minimal: dict[str, Any], controller: dict[str, Any], named: str
) -> None:
    minimal["controller"] = controller
    with pytest.raises(ConfigError, match=re.escape(named)):
        profile_from_dict(minimal)


def test_profiles_are_frozen(minimal: dict[str, Any]) -> None:
    prof = profile_from_dict(minimal)
    with pytest.raises(ValueError, match="frozen"):
        prof.duration_s = 3.0  # type: ignore[misc]


def test_json_schema_describes_variants() -> None:
    schema = Profile.json_schema()
    assert isinstance(schema, dict)
    assert {"variants", "duration_s", "default_variant"} <= set(schema["properties"])
    assert schema["additionalProperties"] is False
    assert {"SineSpec", "SquareSpec", "RampSpec", "HoldSpec", "VariantSpec"} <= set(schema["$defs"])
    channels = schema["$defs"]["VariantSpec"]["properties"]["channels"]
    assert channels["propertyNames"]["enum"] == list(NAMES)
    one, many = channels["additionalProperties"]["anyOf"]  # a lone segment or a list
    assert one["discriminator"]["propertyName"] == "waveform"
    assert many["type"] == "array"


# --- the built-in files ----------------------------------------------------------------------


def test_built_in_profiles_are_listed() -> None:
    assert available_profiles([PROFILES_DIR]) == [
        "hcf",
        "hcf-blocks",
        "lcf",
        "six-component",
        "tension-bending-torsion",
    ]


@pytest.mark.parametrize("name", ["six-component", "tension-bending-torsion"])
def test_built_in_names_match_files(name: str) -> None:
    prof = load_profile(find_profile(name, [PROFILES_DIR]))
    assert prof.name == name
    assert prof.duration_s == 2.0
    assert prof.reference.startswith("Wang, Fan & Chen (2014), section 5.")


@pytest.mark.parametrize(
    ("variant", "kind", "freq"), [("square", "square", 3.0), ("triangle", "triangle", 2.5)]
)
def test_tension_bending_torsion(variant: str, kind: str, freq: float) -> None:
    prof = load_profile(PROFILES_DIR / "tension-bending-torsion.yaml")
    assert prof.variant_names == ("square", "triangle")
    assert prof.default_variant == "triangle"
    assert prof.specimen_for(variant) == "paper-steel"
    prog = prof.program(variant)
    assert prog.active_mask().tolist() == [False, False, True, True, False, True]
    info = {c.name: c for c in prog.channel_info()}
    assert {n: info[n].amplitude for n in info} == {"Fz": 20e3, "Mx": 150.0, "Mz": 150.0}
    assert all(
        c.kinds == (kind,) and c.frequency_hz == freq and c.mean == 0.0 for c in info.values()
    )
    # in step: all three peak together a quarter period in
    w = prog.sample(0.25 / freq)
    np.testing.assert_allclose(w, [0, 0, 20e3, 150.0, 0, 150.0], atol=1e-6)


SIX_AMPLITUDES = {"Fx": 5e3, "Fy": 5e3, "Fz": 20e3, "Mx": 100.0, "My": 100.0, "Mz": 100.0}


@pytest.mark.parametrize(
    ("variant", "kind"), [("sine", "sine"), ("triangle", "triangle"), ("rectangular", "square")]
)
def test_six_component(variant: str, kind: str) -> None:
    prof = load_profile(PROFILES_DIR / "six-component.yaml")
    assert prof.variant_names == ("sine", "triangle", "rectangular")
    assert prof.default_variant == "sine"
    assert prof.specimen_for(variant) == "paper-softening"
    prog = prof.program(variant)
    assert prog.active_mask().all()
    info = prog.channel_info()
    assert [c.name for c in info] == list(NAMES)
    assert {c.name: c.amplitude for c in info} == SIX_AMPLITUDES
    assert all(c.kinds == (kind,) and c.frequency_hz == 2.5 and c.mean == 0.0 for c in info)
    phases = [c.phase_deg for c in info]
    assert phases == [0.0, 60.0, 120.0, 180.0, 240.0, 300.0]
    w = prog.sample_many(np.arange(0.0, 2.0, 1e-4))
    # the 1 ms grid misses triangle corners by up to 0.5 ms; 0.1 ms keeps that below 0.1 %
    np.testing.assert_allclose(np.abs(w).max(axis=0), list(SIX_AMPLITUDES.values()), rtol=1e-3)
    # six-component: the wrench direction changes through the cycle. Channels 60° apart change
    # sign at different times, so one 0.4 s period passes through six sign patterns.
    patterns = {tuple(row) for row in np.sign(w[:4000]) if 0.0 not in row}
    assert len(patterns) == 6
    if kind != "square":  # a square wave has no single peak time
        peak_times = np.argmax(w[:4000], axis=0) * 1e-4  # within the first period
        assert len(set(np.round(peak_times, 4))) == 6


def test_six_component_rectangular_is_ideal_steps() -> None:
    prog = load_profile(PROFILES_DIR / "six-component.yaml").program("rectangular")
    seg = prog.segments("Fz")[0]
    assert isinstance(seg, Square)
    assert seg.rise_time_s == 0.0
    levels = np.unique(prog.sample_many(np.arange(0.0, 2.0, 1e-3))[:, 2])
    assert levels.tolist() == [-20e3, 20e3]


# --- lookup and loading ----------------------------------------------------------------------


def test_find_profile_by_name_and_by_path(tmp_path: Path) -> None:
    assert (
        find_profile("six-component", [tmp_path, PROFILES_DIR])
        == PROFILES_DIR / "six-component.yaml"
    )
    path = PROFILES_DIR / "tension-bending-torsion.yaml"
    assert find_profile(path, []) == path
    assert find_profile(str(path), []) == path
    (tmp_path / "six-component.yaml").write_text("name: mine\n")
    assert (
        find_profile("six-component", [tmp_path, PROFILES_DIR]) == tmp_path / "six-component.yaml"
    )


def test_find_profile_unknown_name_lists_available(tmp_path: Path) -> None:
    with pytest.raises(ConfigError) as info:
        find_profile("six-componnet", [PROFILES_DIR, tmp_path / "missing"])
    msg = str(info.value)
    assert "unknown profile 'six-componnet'" in msg
    assert "available: hcf, hcf-blocks, lcf, six-component, tension-bending-torsion" in msg


def test_find_profile_missing_path(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="not found"):
        find_profile(tmp_path / "nope.yaml", [PROFILES_DIR])


@pytest.mark.parametrize(
    ("text", "match"),
    [("- a\n- b\n", "is a mapping"), ("name: [unclosed\n", "not valid YAML"), ("", "is a mapping")],
)
def test_load_profile_bad_files(tmp_path: Path, text: str, match: str) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=match):
        load_profile(path)


def test_load_profile_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="cannot read"):
        load_profile(tmp_path / "absent.yaml")


def test_load_profile_errors_name_the_file(tmp_path: Path) -> None:
    path = tmp_path / "p.yaml"
    path.write_text(
        "name: p\nduration_s: 1\ndefault_variant: a\nvariants:\n  a:\n    channels:\n"
        "      Fz: {waveform: hold, value: -1e3}\n      Fx: {waveform: sinus}\n"
    )
    with pytest.raises(ConfigError) as info:
        load_profile(path)
    assert str(info.value).startswith(f"{path}: invalid profile file\n  variants.a.channels.Fx.0:")


def test_yaml_exponent_without_dot_is_a_number(tmp_path: Path) -> None:
    # YAML 1.1 reads `20e3` as a string; pydantic's lax float parsing accepts it anyway.
    path = tmp_path / "p.yaml"
    path.write_text(
        "name: p\nduration_s: 1\ndefault_variant: a\nvariants:\n  a:\n    channels:\n"
        "      Fz: {waveform: sine, amplitude: 20e3, frequency_hz: 2.5}\n"
    )
    assert load_profile(path).program().channel_info()[0].amplitude == 20e3
    assert load_profile(path).program().segments("Fz") == (Sine(amplitude=20e3, frequency_hz=2.5),)


def test_feasibility_sees_the_peaks_of_a_long_fatigue_program() -> None:
    """A ~10^6 s program spread over 40,000 samples is sampled every 25 s or so; when that is a
    whole number of cycles (here exactly 500 at 20 Hz) every sample has the same phase. The
    check samples each segment's first cycles densely as well."""
    from engine.build import build_hexapod
    from engine.commands import Program, Sine
    from engine.feasibility import check_program
    from engine.machine_config import load_machine
    from engine.specimens import load_specimen

    machine = load_machine(None)
    hexapod, _ = build_hexapod(machine)
    specimen = load_specimen(PROFILES_DIR / "specimens" / "paper-steel.yaml")
    # 200 kN: far beyond the 30 kN legs; the long program's spread samples all land near zero
    duration = 39_999 * 25.0  # linspace(0, duration, 40_000): a sample every 25 s
    program = Program({"Fz": [Sine(amplitude=200e3, frequency_hz=20.0)]}, duration_s=duration)
    violations = check_program(machine, hexapod, program, specimen)
    assert any(v.field == "channels.Fz" and "force" in v.message for v in violations), violations


# --- control modes ------------------------------------------------------------------------------


def test_control_modes_reach_the_program(minimal: dict[str, Any]) -> None:
    variant = next(iter(minimal["variants"].values()))
    variant["control"] = {"Fz": "strain", "Mx": "displacement"}
    prog = profile_from_dict(minimal).program()
    assert prog.control == ("force", "force", "strain", "displacement", "force", "force")
    units = {i.name: i.unit for i in prog.channel_info()}
    assert units.get("Fz", "1") == "1" and units.get("Mx", "rad") == "rad"
    # left out of dumps when empty, so existing documents keep their form
    assert (
        "control"
        not in profile_from_dict(
            {
                **minimal,
                "variants": {"a": {"channels": variant["channels"]}},
                "default_variant": "a",
            }
        ).model_dump()["variants"]["a"]
    )


@pytest.mark.parametrize(
    ("control", "match"),
    [
        ({"Fz": "stress"}, "variants.{v}.control.Fz: Input should be 'force', 'displacement'"),
        (
            {"Mz": "strain"},
            "variants.{v}.control: Value error, control.Mz: strain control is axial",
        ),
        ({"Tz": "force"}, "variants.{v}.control.Tz.[key]: Input should be 'Fx'"),
    ],
)
def test_bad_control_modes_are_named(
    minimal: dict[str, Any], control: dict[str, str], match: str
) -> None:
    vname, variant = next(iter(minimal["variants"].items()))
    variant["control"] = control
    with pytest.raises(ConfigError) as err:
        profile_from_dict(minimal)
    assert match.format(v=vname) in str(err.value)


def test_lcf_profile_is_strain_controlled() -> None:
    prof = load_profile(PROFILES_DIR / "lcf.yaml")
    assert prof.fatigue is not None and prof.fatigue.control == "strain"
    for v in prof.variant_names:
        prog = prof.program(v)
        assert prog.control[2] == "strain"
        (info,) = prog.channel_info()
        assert info.kinds == ("triangle",) and info.mean == 0.0  # R_ε = −1, sharp reversals
