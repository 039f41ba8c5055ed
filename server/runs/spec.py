"""From a run's database record to the engine's RunSpec and Program (and back to figures)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from engine.build import ControllerSettings
from engine.commands import Program
from engine.limits import RunLimits
from engine.machine_config import MachineConfig
from engine.profile import Profile, profile_from_dict
from engine.specimens import SpecimenConfig

from ..db.models import Run
from ..host.protocol import Resume, RunSpec

if TYPE_CHECKING:
    from engine.can import CanConfig  # python-can is imported only when a CAN kind runs


def program_of(document: dict[str, Any], variant: str) -> tuple[Profile, Program]:
    profile = profile_from_dict(document, "profile version")
    return profile, profile.program(variant)


def run_spec(
    run: Run,
    document: dict[str, Any],
    machine: MachineConfig,
    *,
    rt_priority: int = 50,
    can: CanConfig | None = None,
    checkpoint_interval_s: float | None = None,
    resume: Resume | None = None,
) -> RunSpec:
    return RunSpec(
        machine_kind=run.machine_kind,
        machine=machine,
        specimen=SpecimenConfig.model_validate(run.specimen_model),
        profile=document,
        variant=run.variant,
        controller=ControllerSettings.model_validate(run.controller),
        pacing="fast" if run.pacing == "fast" else "realtime",
        seed=run.seed,
        rt_priority=rt_priority,
        can=can,
        limits=RunLimits.model_validate(run.limits) if run.limits else None,
        checkpoint_interval_s=checkpoint_interval_s,
        resume=resume,
    )
