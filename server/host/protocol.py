"""What crosses the process boundary: plain, picklable values only."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

from engine.build import ControllerSettings
from engine.limits import RunLimits
from engine.machine_config import MachineConfig
from engine.specimens import SpecimenConfig

if TYPE_CHECKING:
    from engine.can import CanConfig  # python-can is imported only when a CAN kind runs

Pacing = Literal["realtime", "fast"]
LIVE_SAMPLE_HZ = 200.0  # the live view's sample rate (server.live.FrameBuilder's default)


def live_stride(control_rate_hz: float) -> int:
    """Every k-th row goes to the live view of a fatigue run (whose stored rows are sparse)."""
    return max(1, round(control_rate_hz / LIVE_SAMPLE_HZ))


# Messages out of the engine process: (kind, payload)
#   ("ready",   {"rate_hz": ...})
#   ("samples", ndarray rows × channels)          rows to store: a few ms of control ticks, or
#                                                 for a fatigue run the rows of logged cycles
#   ("live",    ndarray rows × channels)          fatigue runs: every k-th row, for the live view
#   ("cycles",  [CycleRecord as dict + "waveform"]) fatigue runs: the cycles completed since
#                                                 the last message (every cycle: the summary)
#   ("waveforms", [cycle, ...])                   fatigue runs: cycles kept as the final cycles
#   ("checkpoint", {"program_time_s", "state", "cycles_done", "loop": bytes, "log": bytes|None})
#                                                 runs with checkpoints: the state to resume
#                                                 from, after the rows and cycles it covers
#                                                 (or {"error": why} once, if it cannot be
#                                                 taken: engine.checkpoint)
#   ("event",   {"t", "kind", "message", "data"})
#   ("status",  {"state", "tick", "program_time_s", "lateness": {...}, "missed": n})
#   ("done",    {summary fields, "lateness": {...}})
#   ("error",   {"message": ...})                   the process could not build the run


@dataclass(frozen=True)
class RunSpec:
    """Everything the engine process needs to build and run one test."""

    machine_kind: str
    machine: MachineConfig
    specimen: SpecimenConfig
    profile: dict[str, Any]
    variant: str
    controller: ControllerSettings
    pacing: Pacing = "realtime"
    seed: int = 0
    block_rows: int = 10  # 10 ms at 1 kHz: live frames can go out at ≥ 30 Hz
    status_interval_s: float = 0.1
    unload_s: float = 0.1
    rt_priority: int = 50  # SCHED_FIFO priority of the paced engine process; 0: normal
    can: CanConfig | None = None  # the CAN file, for the CAN machine kinds
    limits: RunLimits | None = None  # the run's (inner) limit layer
    # fatigue runs: snapshots every this many seconds and on every state change (None: none)
    checkpoint_interval_s: float | None = None
    resume: Resume | None = None  # continue from this checkpoint instead of starting


@dataclass(frozen=True)
class Resume:
    """A stored checkpoint to continue a run from (the ``checkpoint`` message's blobs)."""

    loop: bytes
    log: bytes | None
