"""Creating a run: the exact profile version, the specimen and its model, the machine check."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from sqlalchemy.orm import Session

from engine import channels as ch
from engine.build import ControllerSettings, settings_for_rate
from engine.errors import ConfigError
from engine.kinematics import Hexapod
from engine.limits import RunLimits
from engine.machine_config import MachineConfig
from engine.specimens import SpecimenConfig

from ..db.models import Run
from ..errors import Invalid, NotFound
from ..store import audit
from ..store import profiles as profile_store
from ..store import specimens as specimen_store
from . import limits as limit_service
from . import profiles as profile_service


def create_run(
    s: Session,
    *,
    profile_name: str,
    version: int | None,
    variant: str | None,
    specimen_id: int | None,
    specimen_model: str | None,
    controller: ControllerSettings | None,
    operator: str,
    pacing: str,
    seed: int,
    station: str,
    machine_kind: str,
    machine: MachineConfig,
    hexapod: Hexapod,
    specimen_dirs: list[Path],
    limits: RunLimits | None = None,
    reason: str = "",
    actor: str = "",
) -> Run:
    """A new run (state ``created``); audited as ``actor`` (default: the operator).

    Run limits need a ``reason`` (Invalid naming it otherwise); they are audited as a change
    from none. Without a ``controller`` the run takes the profile version's (its
    ``controller:``, else the defaults); the run stores the one it runs.
    """
    who = actor or operator
    if limits is not None:
        reason = limit_service.require_reason(reason, "a run's limits")
    row = profile_store.get(s, profile_name)
    if row is None:
        raise NotFound(f"profile {profile_name!r} not found", field="profile")
    pv = profile_store.latest(s, row) if version is None else profile_store.version(s, row, version)
    if pv is None:
        raise NotFound(f"profile {profile_name!r} has no version {version}", field="version")
    profile = profile_service.validate(pv.document)
    try:
        vname = profile.default_variant if variant is None else variant
        profile.variant(vname)
    except ConfigError as err:
        raise Invalid(str(err), field="variant") from None

    record = None
    model: SpecimenConfig | None = None
    if specimen_id is not None:
        record = specimen_store.get(s, specimen_id)
        if record is None:
            raise NotFound(f"specimen {specimen_id} not found", field="specimen_id")
        if record.model is not None and specimen_model is None:
            model = SpecimenConfig.model_validate(record.model)
    if model is None:
        model = profile_service.specimen_model(
            specimen_model or profile.specimen_for(vname), specimen_dirs
        )
    single = profile.model_copy(
        update={"variants": {vname: profile.variant(vname)}, "default_variant": vname}
    )
    profile_service.check_machine(single, machine, hexapod, specimen_dirs, specimen=model)

    program = profile.program(vname)
    if controller is None:
        controller = profile.controller_settings()
    run = Run(
        station=station,
        machine_kind=machine_kind,
        machine_name=machine.name,
        control_rate_hz=machine.rates.control_rate_hz,
        profile_version_id=pv.id,
        variant=vname,
        specimen_id=record.id if record is not None else None,
        specimen_model=model.model_dump(mode="json"),
        # λ carried to this machine's rate (the CAN rate is ~510 Hz): stored as it ran
        controller=settings_for_rate(controller, machine.rates.control_rate_hz).model_dump(
            mode="json"
        ),
        limits=limit_service.as_document(limits),
        pacing=pacing,
        seed=seed,
        operator=operator,
        state="created",
        program_duration_s=program.duration_s,
        channels=list(ch.NAMES),
        summary={},
    )
    s.add(run)
    s.flush()
    detail: dict[str, Any] = {"profile": profile_name, "version": pv.version, "variant": vname}
    audit.record(s, who, "run.create", f"run:{run.id}", detail=detail)
    if run.limits is not None:
        limit_service.record(s, run.id, actor=who, reason=reason, old=None, new=run.limits)
    return run
