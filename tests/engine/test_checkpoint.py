"""Checkpoints (engine/checkpoint.py): a run restored from a snapshot goes on tick for tick.

The LCF profile on the simulated machine (strain control, Masing specimen with rainflow and
Miner damage, end-of-test monitor): a snapshot after 2.6 s (cycle 3, plastic loops under way) is
restored into a loop built afresh from the same description, and the next 3,400 recorded rows
are bit for bit those of the uninterrupted run — plant, specimen, sensor noise, estimator,
controller, limits and monitor all came back. The state arrays that are views of one buffer stay
views. What cannot be saved (a machine with a bus) or read (a corrupt or foreign blob) is refused
with a CheckpointError, never half-restored.
"""

from __future__ import annotations

import base64
import pickle
import threading
from pathlib import Path

import numpy as np
import pytest

from engine.build import ControllerSettings, EstimatorSettings, build_machine, build_run
from engine.checkpoint import FORMAT, Checkpointer, CheckpointError, snapshot
from engine.kinematics import Pose
from engine.machine import Reading
from engine.machine_config import load_machine
from engine.profile import load_profile
from engine.runloop import RunLoop
from engine.specimens import load_specimen
from engine.states import RunState

REPO = Path(__file__).resolve().parents[2]
SPLIT, END = 2600, 6000  # ticks


def _loop() -> RunLoop:
    profile = load_profile(REPO / "profiles" / "lcf.yaml")
    variant = profile.default_variant
    specimen = load_specimen(REPO / "profiles" / "specimens" / "smooth-steel-4340.yaml")
    machine = build_machine("sim", load_machine(), specimen=specimen, seed=0)
    return build_run(
        machine,
        profile.program(variant),
        ControllerSettings(kind="adaptive"),
        compensation=profile.compensation(variant),
        end_of_test=profile.end_of_test(variant),
        gauge_length_m=specimen.geometry.gauge_length_m,
    )


def _steps(loop: RunLoop, first: int, last: int) -> np.ndarray:
    for tick in range(first, last):
        assert loop.step(tick)
    loop.recorder.flush()
    return np.concatenate(loop.recorder.drain())


@pytest.fixture(scope="module")
def split() -> tuple[bytes, np.ndarray]:
    """The snapshot at SPLIT and the rows the uninterrupted run records after it."""
    loop = _loop()
    loop.begin()
    loop.submit("start")
    _steps(loop, 0, SPLIT)
    blob = snapshot(loop)
    return blob, _steps(loop, SPLIT, END)


def test_a_restored_run_goes_on_bit_for_bit(split: tuple[bytes, np.ndarray]) -> None:
    blob, expected = split
    loop = _loop()  # never begun: no enable, no tare
    loop.restore(blob)
    assert loop.state is RunState.RUNNING
    assert loop.ticks == SPLIT
    rows = _steps(loop, SPLIT, END)
    assert rows.shape == expected.shape == (END - SPLIT, expected.shape[1])
    np.testing.assert_array_equal(rows, expected)  # NaN columns equal as NaN
    assert loop.ticks == END


def test_views_stay_views_of_their_buffer(split: tuple[bytes, np.ndarray]) -> None:
    loop = _loop()
    loop.restore(split[0])
    rls = loop.stiffness.estimator
    assert np.shares_memory(rls._theta, rls._state)
    assert np.shares_memory(rls._p11, rls._state)
    rls._state[0] += 1.0  # THETA row: the view sees it
    assert rls._theta[0] == rls._state[0, 0]


UNLOADING = ControllerSettings(kind="adaptive", estimator=EstimatorSettings(adaptation="unloading"))


@pytest.mark.parametrize(
    ("profile", "variant", "specimen", "controller"),
    [
        ("hcf", None, "smooth-steel-4340", ControllerSettings(kind="pid")),
        ("hcf-blocks", "two-level", "smooth-steel-4340", ControllerSettings(kind="pid")),
        ("hcf", None, "smooth-steel-4340", UNLOADING),
    ],
    ids=["hcf-pid", "blocks-pid", "hcf-adaptive-unloading"],
)
def test_classic_pid_and_block_runs_restore_bit_for_bit(
    profile: str, variant: str | None, specimen: str, controller: ControllerSettings
) -> None:
    """The HCF profiles run the classic PID (its fixed compliance must pickle) with peak/valley
    compensation; the block program repeats one stored pass; the adaptive controller with the
    unloading adaptation carries its reversal detector's state."""

    def make() -> RunLoop:
        p = load_profile(REPO / "profiles" / f"{profile}.yaml")
        v = variant or p.default_variant
        spec = load_specimen(REPO / "profiles" / "specimens" / f"{specimen}.yaml")
        machine = build_machine("sim", load_machine(), specimen=spec, seed=0)
        return build_run(machine, p.program(v), controller,
                         compensation=p.compensation(v), end_of_test=p.end_of_test(v))  # fmt: skip

    loop = make()
    loop.begin()
    loop.submit("start")
    _steps(loop, 0, 1500)
    blob = snapshot(loop)
    expected = _steps(loop, 1500, 3000)
    again = make()
    again.restore(blob)
    np.testing.assert_array_equal(_steps(again, 1500, 3000), expected)


def test_bulky_rebuildable_state_pickles_as_its_recipe(split: tuple[bytes, np.ndarray]) -> None:
    """Pinocchio's model and work data are rebuilt, the noise block drawn again: a snapshot is
    tens of kB (a naive pickle of the loop is ~630 kB)."""
    blob = split[0]
    assert len(blob) < 100_000, len(blob)
    loop = _loop()
    loop.restore(blob)
    fresh = _loop()
    pose = loop.estimator.hexapod.home
    np.testing.assert_array_equal(
        loop.estimator.dynamics.mass_matrix(pose), fresh.estimator.dynamics.mass_matrix(pose)
    )
    assert loop.machine.plant.dynamics is not fresh.machine.plant.dynamics


def test_a_corrupt_or_foreign_blob_is_refused(split: tuple[bytes, np.ndarray]) -> None:
    loop = _loop()
    with pytest.raises(CheckpointError, match="cannot be read"):
        loop.restore(split[0][: len(split[0]) // 2])
    with pytest.raises(CheckpointError, match=f"reads format {FORMAT}"):
        loop.restore(pickle.dumps((FORMAT + 1, {})))
    with pytest.raises(CheckpointError, match="lacks"):
        loop.restore(pickle.dumps((FORMAT, {"state": RunState.RUNNING})))
    assert loop.state is RunState.IDLE  # nothing half-restored


class _Clock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def test_checkpoints_come_on_state_changes_and_every_interval() -> None:
    clock = _Clock()
    loop = _loop()
    loop.checkpointer = ckpt = Checkpointer(5.0, clock)
    loop.begin()
    loop.submit("start")
    assert loop.step(0)  # armed → running: one
    taken = ckpt.out.get_nowait()
    assert taken.state == "running" and taken.blob is not None
    assert taken.rows == loop.recorder.rows_written  # flushed: it covers every row so far
    for tick in range(1, 20):
        assert loop.step(tick)
    assert ckpt.out.empty()  # no change, interval not over
    clock.now += 5.0
    assert loop.step(20)
    assert ckpt.out.get_nowait().program_time_s == pytest.approx(loop.program_time_s)
    loop.submit("pause")
    assert loop.step(21)
    assert ckpt.out.get_nowait().state == "paused"
    assert ckpt.taken == 3


def test_a_machine_that_cannot_be_saved_ends_checkpointing_with_one_event() -> None:
    loop = _loop()
    loop.machine.bus_lock = threading.Lock()  # type: ignore[attr-defined]  # as a CAN bus has
    loop.checkpointer = ckpt = Checkpointer(0.001)
    loop.begin()
    loop.submit("start")
    for tick in range(30):
        assert loop.step(tick)
    first = ckpt.out.get_nowait()
    assert first.blob is None and "cannot be saved" in first.error
    assert ckpt.out.empty()  # once
    events = []
    while not loop.events.empty():
        events.append(loop.events.get_nowait())
    notes = [e for e in events if e.kind == "checkpoint"]
    assert len(notes) == 1 and "cannot be resumed" in notes[0].message
    assert loop.state is RunState.RUNNING  # the run itself goes on


# A Pose and a Reading pickled by 9ce41a0, when the per-tick records were frozen dataclasses
# (engine.records): Pose([0, 0, 0.5], I) and Reading(t=1.5, forces 0…5 N, nuts at 0.7 m).
_FROZEN_RECORDS = (
    "gAWVJAIAAAAAAACMEWVuZ2luZS5raW5lbWF0aWNzlIwEUG9zZZSTlCmBlF2UKIwTbnVtcHkuX2NvcmUubnVtZXJpY5SM"
    "C19mcm9tYnVmZmVylJOUKJYYAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAADgP5SMBW51bXB5lIwFZHR5cGWUk5SM"
    "AmY4lImIh5RSlChLA4wBPJROTk5K/////0r/////SwB0lGJLA4WUjAFDlHSUUpRoByiWSAAAAAAAAAAAAAAAAADwPwAA"
    "AAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAPA/AAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAA8D+UaA5LA0sD"
    "hpRoEnSUUpRlYowOZW5naW5lLm1hY2hpbmWUjAdSZWFkaW5nlJOUKYGUXZQoRz/4AAAAAAAAaAcoljAAAAAAAAAAAAAA"
    "AAAAAAAAAAAAAADwPwAAAAAAAABAAAAAAAAACEAAAAAAAAAQQAAAAAAAABRAlGgOSwaFlGgSdJRSlGgHKJYwAAAAAAAA"
    "AGZmZmZmZuY/ZmZmZmZm5j9mZmZmZmbmP2ZmZmZmZuY/ZmZmZmZm5j9mZmZmZmbmP5RoDksGhZRoEnSUUpRoByiWMAAA"
    "AAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAACUaA5LBoWUaBJ0lFKUiE5O"
    "Tk5lYoaULg=="
)


def test_records_pickled_while_frozen_still_restore() -> None:
    pose, reading = pickle.loads(base64.b64decode(_FROZEN_RECORDS))
    assert isinstance(pose, Pose) and isinstance(reading, Reading)
    np.testing.assert_array_equal(pose.p, [0.0, 0.0, 0.5])
    np.testing.assert_array_equal(pose.R, np.eye(3))
    assert reading.t == 1.5 and reading.enabled and reading.fault is None
    np.testing.assert_array_equal(reading.leg_force_n, np.arange(6.0))
    np.testing.assert_array_equal(reading.nut_position_m, np.full(6, 0.7))
    assert reading.leg_force_oversampled_n is None
    # and they pickle as they did: the same bytes as then
    assert pickle.dumps((pose, reading), protocol=5) == base64.b64decode(_FROZEN_RECORDS)
