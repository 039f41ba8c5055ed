"""The run-state transition table (engine/states.py).

The table is data, so the tests read it as data: every listed transition lands where the
docstring's diagram says, every unlisted (state, event) pair raises IllegalTransition, and a
hypothesis state machine walks random event sequences checking the invariants that make the
table safe to put in front of an operator.
"""

from __future__ import annotations

import itertools

import pytest
from hypothesis import settings
from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, invariant, rule

from engine.errors import EngineError, IllegalTransition
from engine.states import (
    LATCHED,
    LIVE,
    POSITION_HOLD,
    STATE_CODES,
    TERMINAL,
    TRANSITIONS,
    RunState,
    next_state,
)

S = RunState

# Every event name the table knows, plus names it must refuse everywhere.
EVENTS = sorted({event for _, event in TRANSITIONS})
UNKNOWN_EVENTS = ("", "jump", "START", "restart")

# The expected table, written out independently of engine/states.py (the module docstring's
# diagram: IDLE → ARMED → RUNNING ⇄ PAUSED → STOPPING → FINISHED; ABORTED from a live state;
# FAULT from anywhere; stop legal everywhere; reset only from a terminal state).
EXPECTED: dict[tuple[RunState, str], RunState] = {
    (S.IDLE, "arm"): S.ARMED,
    (S.ARMED, "disarm"): S.IDLE,
    (S.ARMED, "start"): S.RUNNING,
    (S.RUNNING, "pause"): S.PAUSED,
    (S.PAUSED, "resume"): S.RUNNING,
    (S.RUNNING, "complete"): S.STOPPING,
    (S.STOPPING, "unloaded"): S.FINISHED,
    # stop: unload what is loaded, a no-op where nothing moves
    (S.IDLE, "stop"): S.IDLE,
    (S.ARMED, "stop"): S.IDLE,
    (S.RUNNING, "stop"): S.STOPPING,
    (S.PAUSED, "stop"): S.STOPPING,
    (S.STOPPING, "stop"): S.STOPPING,
    (S.FINISHED, "stop"): S.FINISHED,
    (S.ABORTED, "stop"): S.ABORTED,
    (S.FAULT, "stop"): S.FAULT,
    # limit trips: hold from where the force loop runs, stop also from a hold, disable anywhere
    (S.ARMED, "trip_hold"): S.HELD,
    (S.RUNNING, "trip_hold"): S.HELD,
    (S.PAUSED, "trip_hold"): S.HELD,
    (S.STOPPING, "trip_hold"): S.HELD,
    (S.CLEARED, "trip_hold"): S.HELD,
    (S.ARMED, "trip_stop"): S.UNLOADING,
    (S.RUNNING, "trip_stop"): S.UNLOADING,
    (S.PAUSED, "trip_stop"): S.UNLOADING,
    (S.STOPPING, "trip_stop"): S.UNLOADING,
    (S.CLEARED, "trip_stop"): S.UNLOADING,
    (S.HELD, "trip_stop"): S.UNLOADING,
    **{(s, "trip_disable"): S.TRIPPED for s in (S.ARMED, S.RUNNING, S.PAUSED, S.STOPPING)},
    **{(s, "trip_disable"): S.TRIPPED for s in (S.HELD, S.CLEARED, S.UNLOADING)},
    (S.UNLOADING, "unloaded"): S.TRIPPED,
    # the latch: reset clears it, a second command moves
    (S.HELD, "reset"): S.CLEARED,
    (S.CLEARED, "resume"): S.RUNNING,
    (S.CLEARED, "stop"): S.STOPPING,
    (S.HELD, "stop"): S.HELD,
    (S.UNLOADING, "stop"): S.UNLOADING,
    (S.TRIPPED, "stop"): S.TRIPPED,
    # abort from every live state
    (S.ARMED, "abort"): S.ABORTED,
    (S.RUNNING, "abort"): S.ABORTED,
    (S.PAUSED, "abort"): S.ABORTED,
    (S.STOPPING, "abort"): S.ABORTED,
    (S.HELD, "abort"): S.ABORTED,
    (S.CLEARED, "abort"): S.ABORTED,
    (S.UNLOADING, "abort"): S.ABORTED,
    # fault from everywhere
    **{(s, "fault"): S.FAULT for s in RunState},
    # reset only from terminal states (and from HELD: clears the latch only)
    (S.FINISHED, "reset"): S.IDLE,
    (S.ABORTED, "reset"): S.IDLE,
    (S.FAULT, "reset"): S.IDLE,
    (S.TRIPPED, "reset"): S.IDLE,
}
MOVING = {S.RUNNING, S.PAUSED, S.STOPPING}  # where the force loop computes new commands

ILLEGAL = [(s, e) for s, e in itertools.product(RunState, EVENTS) if (s, e) not in EXPECTED]


# -- the table itself ---------------------------------------------------------------------------
def test_table_is_exactly_the_expected_table() -> None:
    assert TRANSITIONS == EXPECTED


def test_state_sets_partition_the_states() -> None:
    assert {S.ARMED, S.RUNNING, S.PAUSED, S.STOPPING, S.HELD, S.CLEARED, S.UNLOADING} == LIVE
    assert {S.FINISHED, S.ABORTED, S.FAULT, S.TRIPPED} == TERMINAL
    assert {S.HELD, S.UNLOADING, S.TRIPPED} == LATCHED
    assert {S.HELD, S.CLEARED} == POSITION_HOLD
    assert not LIVE & TERMINAL
    assert set(RunState) == LIVE | TERMINAL | {S.IDLE}
    # the recorded state codes are distinct small integers, one per state
    assert sorted(STATE_CODES.values()) == list(range(len(RunState)))
    # the codes of stored runs keep their meaning: new states only ever append
    old = ["idle", "armed", "running", "paused", "stopping", "finished", "aborted", "fault"]
    assert [STATE_CODES[RunState(v)] for v in old] == list(range(8))


@pytest.mark.parametrize(("state", "event"), sorted(EXPECTED), ids=str)
def test_listed_transition(state: RunState, event: str) -> None:
    assert next_state(state, event) is EXPECTED[(state, event)]


@pytest.mark.parametrize(("state", "event"), ILLEGAL, ids=str)
def test_unlisted_transition_raises(state: RunState, event: str) -> None:
    with pytest.raises(IllegalTransition, match=f"'{event}' is not allowed in state '{state}'"):
        next_state(state, event)


def test_typical_illegal_examples() -> None:
    for state, event in [
        (S.IDLE, "start"),  # must arm first
        (S.RUNNING, "resume"),  # not paused
        (S.PAUSED, "pause"),
        (S.RUNNING, "start"),
        (S.IDLE, "abort"),  # nothing live to abort
        (S.RUNNING, "reset"),  # reset only from a terminal state
        (S.FINISHED, "start"),
    ]:
        with pytest.raises(IllegalTransition):
            next_state(state, event)


def test_illegal_transition_is_an_engine_error() -> None:
    # the edge maps EngineError subclasses to 4xx; an illegal command must never be a 500
    with pytest.raises(EngineError):
        next_state(S.IDLE, "start")


@pytest.mark.parametrize("event", UNKNOWN_EVENTS)
@pytest.mark.parametrize("state", list(RunState))
def test_unknown_event_raises_in_every_state(state: RunState, event: str) -> None:
    with pytest.raises(IllegalTransition):
        next_state(state, event)


@pytest.mark.parametrize("state", list(RunState))
def test_stop_is_legal_in_every_state(state: RunState) -> None:
    after = next_state(state, "stop")
    # stop never starts anything, never leaves a terminal state and never clears a latch
    assert after in {S.IDLE, S.STOPPING} | TERMINAL | LATCHED
    if state in TERMINAL or state in LATCHED or state is S.IDLE:
        assert after is state


@pytest.mark.parametrize("state", list(RunState))
def test_fault_from_every_state(state: RunState) -> None:
    assert next_state(state, "fault") is S.FAULT


@pytest.mark.parametrize("state", sorted(LIVE))
def test_abort_from_every_live_state(state: RunState) -> None:
    assert next_state(state, "abort") is S.ABORTED


@pytest.mark.parametrize("state", list(RunState))
def test_reset_only_from_terminal_states(state: RunState) -> None:
    if state in TERMINAL:
        assert next_state(state, "reset") is S.IDLE
    elif state is S.HELD:
        assert next_state(state, "reset") is S.CLEARED  # clears the latch, still holding
    else:
        with pytest.raises(IllegalTransition):
            next_state(state, "reset")


def test_nominal_run_sequence() -> None:
    state = S.IDLE
    path = [state]
    for event in ["arm", "start", "pause", "resume", "complete", "unloaded", "reset"]:
        state = next_state(state, event)
        path.append(state)
    assert path == [
        S.IDLE, S.ARMED, S.RUNNING, S.PAUSED, S.RUNNING, S.STOPPING, S.FINISHED, S.IDLE,
    ]  # fmt: skip


# -- random event sequences ---------------------------------------------------------------------
ALL_EVENTS = st.sampled_from([*EVENTS, *UNKNOWN_EVENTS])


class RunStateMachine(RuleBasedStateMachine):
    """Random event sequences against the table; illegal events leave the state unchanged."""

    def __init__(self) -> None:
        super().__init__()
        self.state = S.IDLE
        self.visited: set[RunState] = {S.IDLE}
        self.latched = False  # a trip happened and no reset since

    @rule(event=ALL_EVENTS)
    def apply(self, event: str) -> None:
        before = self.state
        try:
            after = next_state(before, event)
        except IllegalTransition:
            assert (before, event) not in EXPECTED
            return
        assert after is EXPECTED[(before, event)]
        if before in TERMINAL and event not in ("reset", "stop", "fault"):
            raise AssertionError(f"{event!r} changed terminal state {before} to {after}")
        if before in TERMINAL and event == "stop":
            assert after is before
        if after in LATCHED:
            self.latched = True
        if event == "reset":
            self.latched = False
        # after any trip nothing moves until reset: no path to where commands are computed
        if self.latched:
            assert after not in MOVING, f"{event!r} moved {before} to {after} before a reset"
        if event.startswith("trip_"):
            assert after in LATCHED
        self.state = after
        self.visited.add(after)

    @rule(event=st.sampled_from(sorted(set(EVENTS) - {"reset", "stop", "fault"})))
    def terminal_is_sticky(self, event: str) -> None:
        """From a terminal state, everything but reset/stop/fault is refused."""
        if self.state in TERMINAL:
            with pytest.raises(IllegalTransition):
                next_state(self.state, event)

    @invariant()
    def fault_reachable(self) -> None:
        assert next_state(self.state, "fault") is S.FAULT

    @invariant()
    def stop_never_refused(self) -> None:
        next_state(self.state, "stop")

    @invariant()
    def terminal_states_reset_to_idle(self) -> None:
        if self.state in TERMINAL:
            assert next_state(self.state, "reset") is S.IDLE


RunStateMachine.TestCase.settings = settings(
    max_examples=200, stateful_step_count=40, deadline=None
)
TestRunStateMachine = RunStateMachine.TestCase
