"""Limits, interlocks and the watchdog (engine/limits) in the run loop on the simulated machine.

The trip tests run each case twice: once without limits (the reference) and once with one limit.
The limits never change the control path, so both runs are bit-identical up to the trip; the
reference's probe says at which tick the measured value first crosses, and the limited run must
trip at exactly that tick, with the configured action, the frozen command written in that same
tick and a ``limit`` event naming the limit, the channel, the value and the threshold.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray

from engine.commands import Program, Ramp
from engine.errors import ConfigError
from engine.limits import (
    MACHINE_OFF,
    RunLimits,
    limits_from_dict,
    load_limits,
)
from engine.limits.config import LIMITS_FILE_ENV
from engine.machine_config import MachineConfig
from engine.profile import load_profile
from engine.specimens import SpecimenConfig, specimen_from_dict
from engine.states import RunState
from tests.engine.conftest import PROFILES
from tests.engine.limits_harness import (
    FZ_RAMP,
    HALF_STROKE,
    Probe,
    S,
    _six,
    limit_events,
    make,
)

Array = NDArray[np.float64]


# -- the configuration --------------------------------------------------------------------------
def test_default_limits_load_and_are_enabled() -> None:
    lim = load_limits()
    for name in ("wrench", "displacement", "leg_stroke", "leg_force", "following_error"):
        assert getattr(lim, name).enabled, name
    assert lim.break_detect.enabled and lim.break_detect.action == "hold"
    assert lim.specimen_protect.enabled
    assert lim.watchdog.stale.enabled and lim.watchdog.deadlines.enabled


@pytest.mark.parametrize(
    ("section", "message"),
    [
        ({"wrench": {"enabled": True}}, "needs a threshold"),
        (
            {"wrench": {"lower": [1, None, None, None, None, None], "upper": [0, *[None] * 5]}},
            "below",
        ),
        ({"leg_force": {"action": "explode"}}, "leg_force.action"),
        ({"following_error": {"abs": [1, 2, 3]}}, "following_error.abs"),
        ({"watchdog": {"stale": {"action": "disable"}}}, "watchdog.stale.action"),
        ({"break_detect": {"collapse": 0.6, "follow": 0.5}}, "collapse"),
        ({"nonsense": {}}, "nonsense"),
    ],
)
def test_invalid_limits_name_the_field(section: dict[str, Any], message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        limits_from_dict({"limits": section}, "test.yaml")


# -- each limit type trips in the tick of the crossing -------------------------------------------
@dataclass(frozen=True)
class Case:
    name: str  # the limit, without the layer
    section: dict[str, Any]
    channel: str
    value: Any  # (probe, tick, home nut positions) → the value the limit sees
    threshold: float
    persistence: int = 1
    protect: bool = False  # ARMED only: the program never starts


CASES = [
    Case("wrench", {"wrench": {"enabled": True, "upper": _six(2, 8e3), "action": "hold"}},
         "Fz", lambda p, k, home: p.states[k].wrench[2], 8e3),
    Case("displacement", {"displacement": {"enabled": True, "abs": _six(2, 5e-5),
                                           "action": "stop"}},
         "z", lambda p, k, home: abs(p.states[k].deformation[2]), 5e-5),
    Case("leg_stroke", {"leg_stroke": {"enabled": True, "margin_m": HALF_STROKE - 2e-5,
                                       "action": "disable"}},
         "leg_1", lambda p, k, home: abs(p.states[k].nut_position_m[0] - home[0]), 2e-5),
    Case("leg_force", {"leg_force": {"enabled": True, "abs": _six(0, 2e3), "action": "hold"}},
         "leg_1", lambda p, k, home: abs(p.states[k].leg_force_n[0]), 2e3),
    Case("following_error", {"following_error": {"enabled": True, "abs": _six(2, 150.0),
                                                 "persistence_ticks": 3, "action": "stop"}},
         "Fz", lambda p, k, home: abs(p.commands[k][2] - p.states[k].wrench[2]), 150.0,
         persistence=3),
    Case("specimen_protect", {"specimen_protect": {"enabled": True, "abs": _six(2, 60.0)}},
         "Fz", lambda p, k, home: abs(p.states[k].wrench[2]), 60.0, protect=True),
]  # fmt: skip
ACTION_STATE = {"hold": S.HELD, "stop": S.UNLOADING, "disable": S.TRIPPED}


@pytest.mark.parametrize("case", CASES, ids=lambda c: c.name)
def test_limit_trips_within_the_tick_of_the_crossing(
    machine_config: MachineConfig, paper_steel: SpecimenConfig, case: Case
) -> None:
    # ARMED holds zero load: a 500 N disturbance on one load cell from tick 50 (someone leans on
    # the grip) must trip the specimen-protect window
    disturb = {50: "spike=500"} if case.protect else {}
    ref_loop, _, ref = make(machine_config, paper_steel, FZ_RAMP, start=not case.protect,
                            script={**disturb, 150: "stop"} if case.protect else {})  # fmt: skip
    home = ref_loop.limits._home
    ref_loop.run()

    def value(p: Probe, k: int) -> float:
        return float(case.value(p, k, home))

    bad = [value(ref, k) > case.threshold for k in range(len(ref.states))]
    run, k_star = 0, -1
    for k, b in enumerate(bad):
        run = run + 1 if b else 0
        if run == case.persistence:
            k_star = k
            break
    assert k_star >= 0, f"the reference never crosses {case.name}"
    assert k_star >= 3, "the crossing must come after some ticks inside"
    assert limit_events(ref) == []

    limits = RunLimits.model_validate(case.section)
    script = {**disturb, k_star + 200: "abort"}
    loop, spy, probe = make(machine_config, paper_steel, FZ_RAMP, limits=limits,
                            start=not case.protect, script=script)  # fmt: skip
    loop.run()
    trips = limit_events(probe)
    action = limits.model_dump(by_alias=True)[case.name]["action"]
    tick, event = trips[0]
    assert tick == k_star, f"tripped at tick {tick}, the crossing is at {k_star}"
    assert event.data == {
        "limit": f"run.{case.name}",
        "channel": case.channel,
        "value": pytest.approx(value(ref, k_star), rel=1e-12),
        "threshold": pytest.approx(case.threshold),
        "action": action,
    }
    # identical to the reference before the trip (limits never touch the control path)
    for k in range(k_star):
        np.testing.assert_array_equal(probe.states[k].wrench, ref.states[k].wrench)
    assert probe.run_states[k_star] is ACTION_STATE[action]
    before = spy.writes[k_star - 1][1]
    if action == "disable":
        assert len(spy.writes) == k_star, "no write in or after the disabling tick"
        assert not spy.inner.plant.actuators.enabled
        assert loop.state is S.TRIPPED
        return
    # the trip's tick writes the frozen set-point: same positions, zero velocity
    _, pos, vel = spy.writes[k_star]
    np.testing.assert_array_equal(pos, before)
    np.testing.assert_array_equal(vel, 0.0)
    if action == "hold":
        for state, pos, vel in spy.writes[k_star:]:
            assert state is S.HELD
            np.testing.assert_array_equal(pos, before)
            np.testing.assert_array_equal(vel, 0.0)
        assert loop.state is S.ABORTED  # the script's abort, the only way out without reset
    else:  # stop: a controlled unload into TRIPPED, never back to the program
        assert loop.state is S.TRIPPED
        assert {s for s, _, _ in spy.writes[k_star:]} <= {S.UNLOADING, S.TRIPPED}


def test_indicate_only_records(machine_config: MachineConfig, paper_steel: SpecimenConfig) -> None:
    ref_loop, _, _ = make(machine_config, paper_steel, FZ_RAMP)
    ref_loop.run()
    ref_rows = np.concatenate(ref_loop.recorder.drain())
    limits = RunLimits.model_validate({"wrench": {"enabled": True, "upper": _six(2, 8e3),
                                                  "action": "indicate"}})  # fmt: skip
    loop, _, probe = make(machine_config, paper_steel, FZ_RAMP, limits=limits)
    summary = loop.run()
    trips = limit_events(probe)
    assert len(trips) == 1  # once per crossing, not every tick above
    assert trips[0][1].data["action"] == "indicate"
    assert summary.end_state is S.FINISHED
    np.testing.assert_array_equal(np.concatenate(loop.recorder.drain()), ref_rows)


def test_default_limits_leave_a_shipped_profile_bit_identical(
    machine_config: MachineConfig, paper_steel: SpecimenConfig
) -> None:
    program = load_profile(PROFILES / "six-component.yaml").program("rectangular")
    rows = []
    for lim in (MACHINE_OFF, load_limits()):
        loop, _, probe = make(machine_config, paper_steel, program, machine_limits=lim)
        assert loop.run().end_state is S.FINISHED
        assert limit_events(probe) == []
        rows.append(np.concatenate(loop.recorder.drain()))
    np.testing.assert_array_equal(rows[0], rows[1])


# -- specimen break in force control ------------------------------------------------------------
BRITTLE = {
    "name": "brittle",
    "stiffness": [2.0e8, 2.0e8, 2.0e8, 2.0e4, 2.0e4, 2.0e4],
    "fracture": {"max_force": [None, None, 15000.0, None, None, None]},
}
PULL = Program(
    {"Fz": [Ramp(to=20e3, duration_s=0.1), Ramp(to=20e3, duration_s=0.9)]}, duration_s=1.0
)


@pytest.mark.parametrize("detect", [True, False], ids=["detected", "undetected"])
def test_break_in_force_control_holds_displacement(
    machine_config: MachineConfig, detect: bool
) -> None:
    """The simulated specimen cracks at 15 kN on the way to 20 kN. Only measured signals feed the
    detector (the simulator's fracture time is read here, by the test, to check it)."""
    specimen = specimen_from_dict(BRITTLE, "test")
    lim = load_limits() if detect else MACHINE_OFF
    loop, spy, probe = make(machine_config, specimen, PULL, machine_limits=lim,
                            script={900: "abort"})  # fmt: skip
    loop.run()
    t_break = spy.inner.plant.specimen.fracture_time_s
    assert t_break is not None and 0.07 < t_break < 0.08  # 15 kN of the 20 kN ramp
    k_break = round(t_break / loop.dt_s)
    z = np.array([s.deformation[2] for s in probe.states])
    if not detect:
        # the force loop keeps pushing a specimen that no longer resists: a runaway
        assert limit_events(probe) == []
        assert abs(z[850]) > 5e-3 and abs(z[850]) > 20 * abs(z[k_break])
        return
    (tick, event), *_ = limit_events(probe)
    assert event.data["limit"] == "machine.break_detect"
    assert event.data["channel"] == "Fz" and event.data["action"] == "hold"
    assert 0 < tick - k_break <= 25  # persistence 20 ticks after the collapse
    assert loop.state is S.ABORTED  # held until the script's abort
    assert {s for s, _, _ in spy.writes[tick:]} == {S.HELD}
    positions = np.array([p for _, p, _ in spy.writes[tick:]])
    np.testing.assert_array_equal(positions, np.broadcast_to(positions[0], positions.shape))
    # bounded: the displacement after the break stays within 0.1 mm of where the hold began
    assert np.max(np.abs(z[tick:] - z[tick])) < 1e-4
    assert np.max(np.abs(z[k_break:])) < 0.5e-3


# -- the watchdog --------------------------------------------------------------------------------
def test_non_finite_reading_holds_and_computes_nothing(
    machine_config: MachineConfig, paper_steel: SpecimenConfig
) -> None:
    """A NaN load cell from tick 100 to 110: nothing is estimated or computed from it (the probe
    asserts every controller call is finite); the command freezes; after the values are back
    the run stays latched until reset, then resumes the program where it stopped."""
    lim = load_limits()
    loop, spy, probe = make(machine_config, paper_steel, FZ_RAMP, machine_limits=lim,
                            script={150: "resume", 160: "reset", 170: "resume"})  # fmt: skip
    ticks: list[int] = []

    def corrupt(tick: int, state: RunState) -> None:
        spy.nan = 99 <= tick < 109  # reads of ticks 100 … 109
        ticks.append(tick)
        hook(tick, state)

    hook, loop.on_tick = loop.on_tick, corrupt
    summary = loop.run()
    trips = limit_events(probe)
    assert [(k, e.data["limit"], e.data["action"]) for k, e in trips] == [
        (100, "watchdog.non_finite", "hold")
    ]
    frozen = spy.writes[99][1]
    for state, pos, vel in spy.writes[100:170]:
        assert state in (S.HELD, S.CLEARED)
        np.testing.assert_array_equal(pos, frozen)
        np.testing.assert_array_equal(vel, 0.0)
    rejected = [(k, e.data["command"]) for k, e in probe.events if e.kind == "rejected"]
    assert rejected == [(151, "resume")]  # resume refused while latched
    assert summary.end_state is S.FINISHED
    assert summary.duration_s == pytest.approx(FZ_RAMP.duration_s, abs=1e-9)


def test_stale_readings_trip_after_count(
    machine_config: MachineConfig, paper_steel: SpecimenConfig
) -> None:
    lim = load_limits()
    n = lim.watchdog.stale.count
    loop, spy, probe = make(machine_config, paper_steel, FZ_RAMP, machine_limits=lim,
                            script={200: "abort"})  # fmt: skip

    def freeze(tick: int, state: RunState) -> None:
        spy.freeze_t = tick >= 49  # reads from tick 50 on repeat tick 50's
        hook(tick, state)

    hook, loop.on_tick = loop.on_tick, freeze
    loop.run()
    (tick, event), *_ = limit_events(probe)
    assert event.data["limit"] == "watchdog.stale" and event.data["action"] == "hold"
    assert tick == 50 + n  # tick 50 is the last fresh one; n ticks later it trips
    assert probe.run_states[tick] is S.HELD


class LatePacer:
    """Simulated time that reports ticks in ``late`` as two periods late."""

    missed = 0

    def __init__(self, late: range, dt_s: float) -> None:
        self.late, self.dt_s = late, dt_s

    def start(self) -> None:
        return None

    def wait(self, tick: int) -> float:
        return 2 * self.dt_s if tick in self.late else 0.0


@pytest.mark.parametrize("late", [range(100, 149), range(100, 150)], ids=["49", "50"])
def test_missed_deadlines_in_a_row_stop(
    machine_config: MachineConfig, paper_steel: SpecimenConfig, late: range
) -> None:
    lim = load_limits()
    n = lim.watchdog.deadlines.count
    loop, _, probe = make(machine_config, paper_steel, FZ_RAMP, machine_limits=lim)
    loop.pacer = LatePacer(late, loop.dt_s)
    summary = loop.run()
    trips = limit_events(probe)
    if len(late) < n:
        assert trips == [] and summary.end_state is S.FINISHED
        return
    assert [(k, e.data["limit"], e.data["action"]) for k, e in trips] == [
        (100 + n - 1, "watchdog.deadlines", "stop")
    ]
    assert summary.end_state is S.TRIPPED
    assert "watchdog.deadlines" in summary.end_reason


# -- reset rules ---------------------------------------------------------------------------------
def test_reset_with_the_condition_standing_allows_only_the_unload(
    machine_config: MachineConfig, paper_steel: SpecimenConfig
) -> None:
    limits = RunLimits.model_validate(
        {"wrench": {"enabled": True, "upper": _six(2, 8e3), "action": "hold"}}
    )
    script = {150: "stop", 160: "reset", 165: "resume", 175: "stop"}
    loop, spy, probe = make(machine_config, paper_steel, FZ_RAMP, limits=limits, script=script)
    summary = loop.run()
    trips = [k for k, _ in limit_events(probe)]
    # the held load stands at the threshold: after the reset it neither re-trips on noise nor
    # lets the program resume; stop unloads it under control
    assert len(trips) == 1
    latched = [(k, e.message) for k, e in probe.events if e.kind == "latched"]
    assert [k for k, _ in latched] == [151]  # stop in HELD: accepted, nothing moves
    refused = [e.message for _, e in probe.events if e.kind == "rejected"]
    assert any("resume refused" in m and "run.wrench" in m for m in refused)
    assert summary.end_state is S.FINISHED
    frozen = spy.writes[trips[0] - 1][1]
    for _, pos, _ in spy.writes[trips[0] : 176]:  # held until the stop, resume or not
        np.testing.assert_array_equal(pos, frozen)
    assert abs(spy.writes[-1][1] - frozen).max() > 0  # then it unloaded


def test_the_site_limits_file_replaces_the_shipped_one(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """``HEXATEST_LIMITS_FILE`` names the machine limits the console and every run load."""
    monkeypatch.delenv(LIMITS_FILE_ENV, raising=False)  # a test console's file (tests/support)
    shipped = load_limits()
    site = tmp_path / "site.yaml"
    site.write_text("limits:\n  watchdog:\n    deadlines: {enabled: true, count: 200}\n")
    monkeypatch.setenv(LIMITS_FILE_ENV, str(site))
    assert load_limits().watchdog.deadlines.count == 200
    assert shipped.watchdog.deadlines.count == 50
    site.write_text("limits: {watchdog: {deadlines: {count: -1}}}\n")
    with pytest.raises(ConfigError, match="count"):
        load_limits()
