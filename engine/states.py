"""Run states as data: the transition table of one test run.

    IDLE → ARMED → RUNNING ⇄ PAUSED → STOPPING → FINISHED
    ABORTED from any live state (drives off at once), FAULT from anywhere (drives off).

An illegal transition raises :class:`IllegalTransition`; it is never ignored. ``stop`` is legal in
every state (a no-op where nothing moves), so an operator's Stop can never be refused.
"""

from __future__ import annotations

from enum import StrEnum

from .errors import IllegalTransition


class RunState(StrEnum):
    IDLE = "idle"
    ARMED = "armed"
    RUNNING = "running"
    PAUSED = "paused"
    STOPPING = "stopping"
    FINISHED = "finished"
    ABORTED = "aborted"
    FAULT = "fault"


S = RunState
LIVE = frozenset({S.ARMED, S.RUNNING, S.PAUSED, S.STOPPING})
TERMINAL = frozenset({S.FINISHED, S.ABORTED, S.FAULT})
STATE_CODES = {s: i for i, s in enumerate(RunState)}

TRANSITIONS: dict[tuple[RunState, str], RunState] = {
    (S.IDLE, "arm"): S.ARMED,
    (S.ARMED, "disarm"): S.IDLE,
    (S.ARMED, "start"): S.RUNNING,
    (S.RUNNING, "pause"): S.PAUSED,
    (S.PAUSED, "resume"): S.RUNNING,
    (S.RUNNING, "complete"): S.STOPPING,  # program done: unload under control
    (S.RUNNING, "stop"): S.STOPPING,
    (S.PAUSED, "stop"): S.STOPPING,
    (S.ARMED, "stop"): S.IDLE,
    (S.STOPPING, "stop"): S.STOPPING,
    (S.STOPPING, "unloaded"): S.FINISHED,
    (S.IDLE, "stop"): S.IDLE,
    (S.FINISHED, "stop"): S.FINISHED,
    (S.ABORTED, "stop"): S.ABORTED,
    (S.FAULT, "stop"): S.FAULT,
    **{(s, "abort"): S.ABORTED for s in LIVE},
    **{(s, "fault"): S.FAULT for s in RunState},
    **{(s, "reset"): S.IDLE for s in TERMINAL},
}


def next_state(state: RunState, event: str) -> RunState:
    """The state after ``event``; raises IllegalTransition when the table has no entry."""
    try:
        return TRANSITIONS[(state, event)]
    except KeyError:
        raise IllegalTransition(f"'{event}' is not allowed in state '{state}'") from None
