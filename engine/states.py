"""Run states as data: the transition table of one test run.

    IDLE → ARMED → RUNNING ⇄ PAUSED → STOPPING → FINISHED
    ABORTED from any live state (drives off at once), FAULT from anywhere (drives off).

Limit trips (:mod:`engine.limits`; internal events, never operator commands):

    trip_hold     ARMED/RUNNING/PAUSED/STOPPING/CLEARED → HELD   position hold, latched
    trip_stop     … and HELD                             → UNLOADING → (unloaded) → TRIPPED
    trip_disable  any live state                         → TRIPPED   drives off at once

    HELD  --reset-->  CLEARED  --resume--> RUNNING    (the program goes on where it was frozen)
                               --stop-->   STOPPING   (controlled unload from the measured load)
    TRIPPED --reset--> IDLE, as every terminal state.

HELD, UNLOADING and TRIPPED are *latched*: nothing but the trip's own action moves the machine
until an operator's ``reset``. In HELD and CLEARED the loop computes no command at all: it writes
the frozen leg set-points. ``reset`` only clears the latch (HELD → CLEARED, still holding); motion
needs a second, explicit command (resume or stop). ``reset`` is refused while UNLOADING: the
unload finishes first, into TRIPPED.

An illegal transition raises :class:`IllegalTransition`; it is never ignored. ``stop`` is legal in
every state (a no-op where nothing may move: IDLE, HELD, UNLOADING, terminal states), so an
operator's Stop can never be refused; ``abort`` (drives off) is legal in every live state.
New states are appended to the enum, so the recorded state codes of older runs keep their meaning.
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
    HELD = "held"  # a trip froze the command: position hold, latched until reset
    CLEARED = "cleared"  # reset after a hold: still holding position, resume or stop next
    UNLOADING = "unloading"  # a trip's controlled unload, latched, ends in TRIPPED
    TRIPPED = "tripped"  # a trip ended the run (after its unload, or drives disabled)


S = RunState
LIVE = frozenset({S.ARMED, S.RUNNING, S.PAUSED, S.STOPPING, S.HELD, S.CLEARED, S.UNLOADING})
TERMINAL = frozenset({S.FINISHED, S.ABORTED, S.FAULT, S.TRIPPED})
LATCHED = frozenset({S.HELD, S.UNLOADING, S.TRIPPED})
POSITION_HOLD = frozenset({S.HELD, S.CLEARED})  # the loop writes the frozen set-points
STATE_CODES = {s: i for i, s in enumerate(RunState)}
# The action rank a state already stands for (engine.limits.RANK): a trip only ever escalates.
ACTION_RANK = {s: {S.HELD: 1, S.UNLOADING: 2}.get(s, 3 if s in TERMINAL else 0) for s in RunState}
TRIP_EVENTS = {"hold": "trip_hold", "stop": "trip_stop", "disable": "trip_disable"}

_HOLDABLE = (S.ARMED, S.RUNNING, S.PAUSED, S.STOPPING, S.CLEARED)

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
    # limit trips and the latch
    **{(s, "trip_hold"): S.HELD for s in _HOLDABLE},
    **{(s, "trip_stop"): S.UNLOADING for s in (*_HOLDABLE, S.HELD)},
    **{(s, "trip_disable"): S.TRIPPED for s in LIVE},
    (S.UNLOADING, "unloaded"): S.TRIPPED,
    (S.HELD, "reset"): S.CLEARED,
    (S.CLEARED, "resume"): S.RUNNING,
    (S.CLEARED, "stop"): S.STOPPING,
    (S.HELD, "stop"): S.HELD,  # latched: nothing moves; reset, then stop unloads
    (S.UNLOADING, "stop"): S.UNLOADING,  # already unloading
    (S.TRIPPED, "stop"): S.TRIPPED,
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
