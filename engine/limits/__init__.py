"""Limits and interlocks: their own component, between the estimate and the command.

Every limit has an action on a ladder, ``indicate < hold < stop < disable``:

- **indicate**: an Event(kind="limit") only; nothing changes.
- **hold**: freeze the command where it is. The force controller is not called again; the loop
  writes the last leg set-points it wrote (zero velocity), i.e. displacement hold. State HELD.
- **stop**: a controlled unload (the STOPPING ramp, from the *measured* wrench, so a broken
  specimen is not loaded again), then the terminal state TRIPPED. State UNLOADING.
- **disable**: drives off at once (``machine.disable()``), state TRIPPED.

A trip only ever escalates: a hold while already unloading does nothing more. Every trip above
indicate latches: nothing moves again until the operator's reset (see :mod:`engine.states`).
"""

from __future__ import annotations

from .config import (
    ACTIONS,
    MACHINE_OFF,
    RANK,
    Action,
    Bounds,
    BreakDetect,
    DeadlineWatch,
    FollowingError,
    LimitSet,
    LimitsFile,
    MachineLimits,
    NonFiniteWatch,
    RunLimits,
    SpecimenProtect,
    StaleWatch,
    StrokeLimit,
    WatchdogConfig,
    limits_from_dict,
    load_limits,
)
from .monitor import LimitMonitor, Trip
from .watchdog import Watchdog

__all__ = [
    "ACTIONS",
    "MACHINE_OFF",
    "RANK",
    "Action",
    "Bounds",
    "BreakDetect",
    "DeadlineWatch",
    "FollowingError",
    "LimitMonitor",
    "LimitSet",
    "LimitsFile",
    "MachineLimits",
    "NonFiniteWatch",
    "RunLimits",
    "SpecimenProtect",
    "StaleWatch",
    "StrokeLimit",
    "Trip",
    "Watchdog",
    "WatchdogConfig",
    "limits_from_dict",
    "load_limits",
]
