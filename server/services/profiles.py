"""Profile use cases: validation, the machine check, versioning and the audit trail."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

from pydantic import ValidationError
from sqlalchemy.orm import Session

from engine.errors import ConfigError
from engine.feasibility import check_program
from engine.kinematics import Hexapod
from engine.machine_config import MachineConfig
from engine.profile import Profile, available_profiles, find_profile, load_profile
from engine.specimens import SpecimenConfig, find_specimen, load_specimen

from ..db.models import Profile as ProfileRow
from ..db.models import ProfileVersion
from ..errors import Conflict, Invalid, NotFound
from ..store import audit
from ..store import profiles as store

log = logging.getLogger(__name__)
DEFAULT_SPECIMEN = "paper-steel"


def validate(document: dict[str, Any]) -> Profile:
    """The engine's profile model, or Invalid listing every field with its problem."""
    try:
        return Profile.model_validate(document)
    except ValidationError as err:
        errors = [
            {"field": ".".join(str(p) for p in e["loc"]) or "(root)", "message": e["msg"]}
            for e in err.errors(include_url=False)
        ]
        first = errors[0]
        raise Invalid(
            f"invalid profile: {first['field']}: {first['message']}",
            field=str(first["field"]),
            errors=errors,
        ) from None


def specimen_model(name: str | None, dirs: list[Path]) -> SpecimenConfig:
    try:
        return load_specimen(find_specimen(name or DEFAULT_SPECIMEN, dirs))
    except ConfigError as err:
        raise Invalid(str(err), field="specimen") from None


def check_machine(
    profile: Profile,
    machine: MachineConfig,
    hexapod: Hexapod,
    specimen_dirs: list[Path],
    *,
    specimen: SpecimenConfig | None = None,
) -> None:
    """Refuse (422) a profile whose loads or motions exceed the machine, naming field and limit."""
    errors: list[dict[str, object]] = []
    for vname in profile.variant_names:
        spec = specimen or specimen_model(profile.specimen_for(vname), specimen_dirs)
        for v in check_program(machine, hexapod, profile.program(vname), spec):
            errors.append(
                {
                    "field": f"variants.{vname}.{v.field}",
                    "message": v.message,
                    "value": v.value,
                    "limit": v.limit,
                }
            )
    if errors:
        first = errors[0]
        raise Invalid(
            f"{first['field']}: {first['message']}",
            field=str(first["field"]),
            limit=first["limit"],
            errors=errors,
        )


def canonical(profile: Profile) -> dict[str, Any]:
    return profile.model_dump(mode="json")


def create(
    s: Session,
    document: dict[str, Any],
    *,
    machine: MachineConfig,
    hexapod: Hexapod,
    specimen_dirs: list[Path],
    actor: str,
    reason: str,
) -> tuple[ProfileRow, ProfileVersion]:
    profile = validate(document)
    check_machine(profile, machine, hexapod, specimen_dirs)
    if store.get(s, profile.name) is not None:
        raise Conflict(
            f"profile {profile.name!r} exists; PUT /api/profiles/{profile.name}", field="name"
        )
    row, v = store.create(
        s, profile.name, canonical(profile), builtin=False, author=actor, reason=reason
    )
    audit.record(
        s,
        actor,
        "profile.create",
        f"profile:{profile.name}",
        reason=reason,
        detail={"version": v.version},
    )
    return row, v


def update(
    s: Session,
    name: str,
    document: dict[str, Any],
    *,
    machine: MachineConfig,
    hexapod: Hexapod,
    specimen_dirs: list[Path],
    actor: str,
    reason: str,
) -> tuple[ProfileRow, ProfileVersion, bool]:
    """A new version when the document changed; (row, version, created?)."""
    row = store.get(s, name)
    if row is None:
        raise NotFound(f"profile {name!r} not found")
    profile = validate(document)
    if profile.name != name:
        raise Invalid(
            f"name: the document is named {profile.name!r}, the URL {name!r}; "
            "a profile cannot be renamed (create a new one)",
            field="name",
        )
    check_machine(profile, machine, hexapod, specimen_dirs)
    doc = canonical(profile)
    last = store.latest(s, row)
    if last.content_hash == store.content_hash(doc):
        return row, last, False
    if not reason.strip():
        raise Invalid("reason: an edit needs a reason (the audit trail keeps it)", field="reason")
    v = store.add_version(s, row, doc, author=actor, reason=reason)
    audit.record(
        s,
        actor,
        "profile.edit",
        f"profile:{name}",
        reason=reason,
        detail={"version": v.version, "previous": last.version},
    )
    return row, v, True


def sync_builtins(s: Session, dirs: list[Path]) -> None:
    """Load the YAML profiles as built-ins: new ones get v1, changed files a new version."""
    for name in available_profiles(dirs):
        try:
            doc = canonical(load_profile(find_profile(name, dirs)))
        except ConfigError as err:
            log.error("built-in profile %s not loaded: %s", name, err)
            continue
        row = store.get(s, name)
        if row is None:
            store.create(s, name, doc, builtin=True, author="console", reason="built-in profile")
            audit.record(s, "console", "profile.builtin", f"profile:{name}", reason="loaded")
        elif row.builtin and store.latest(s, row).content_hash != store.content_hash(doc):
            v = store.add_version(s, row, doc, author="console", reason="built-in file changed")
            audit.record(
                s,
                "console",
                "profile.builtin",
                f"profile:{name}",
                reason="built-in file changed",
                detail={"version": v.version},
            )
