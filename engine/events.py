"""What a run puts out besides samples: its events and its summary (re-exported by the loop)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from .states import RunState

# What an operator may ask for; 'complete', 'unloaded', 'fault' and the trips belong to the loop.
OPERATOR_COMMANDS = frozenset({"start", "pause", "resume", "stop", "abort", "reset"})


@dataclass(frozen=True, slots=True)
class Event:
    """Something the operator or the record must know: a state change, a fault, a trip.

    Kinds: ``state``, ``rejected``, ``fault``, ``limit`` (data: limit, channel, value,
    threshold, action), ``latched`` (a Stop that a latched state takes as a no-op).
    """

    t: float
    kind: str
    message: str
    data: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True, slots=True)
class RunSummary:
    end_state: RunState
    end_reason: str
    ticks: int
    rows: int
    dropped_blocks: int
    missed_deadlines: int
    duration_s: float
