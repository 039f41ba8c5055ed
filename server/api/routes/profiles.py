"""Test profiles: list, read, create, edit (a new version), version history, JSON Schema."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Path, status

from engine.profile import Profile

from ...db.models import Profile as ProfileRow
from ...db.models import ProfileVersion
from ...errors import NotFound
from ...services import profiles as service
from ...store import audit
from ...store import profiles as store
from ..deps import READ, ConsoleDep, EngineerDep, SessionDep
from ..schemas import ProfileDetail, ProfilePublic, ProfileVersionPublic, ProfileWrite

router = APIRouter(prefix="/api/profiles", tags=["profiles"], dependencies=READ)
ProfileName = Annotated[
    str, Path(min_length=1, max_length=80, pattern=r"^[a-z0-9]+(?:[-_][a-z0-9]+)*$")
]


def _public(row: ProfileRow, v: ProfileVersion, *, detail: bool = False) -> ProfilePublic:
    doc = v.document
    fields: dict[str, Any] = {
        "name": row.name,
        "builtin": row.builtin,
        "archived": row.archived,
        "version": v.version,
        "title": doc.get("title", ""),
        "variants": list(doc.get("variants", {})),
        "duration_s": doc.get("duration_s", 0.0),
        "controller": doc.get("controller"),
        "updated_at": v.created_at,
    }
    return ProfileDetail(**fields, document=doc) if detail else ProfilePublic(**fields)


def _row(s: SessionDep, name: str) -> ProfileRow:
    row = store.get(s, name)
    if row is None:
        raise NotFound(f"profile {name!r} not found")
    return row


@router.get("", response_model=list[ProfilePublic])
def list_profiles(s: SessionDep, include_archived: bool = False) -> list[ProfilePublic]:
    return [
        _public(p, store.latest(s, p))
        for p in store.all_profiles(s, include_archived=include_archived)
    ]


@router.get("/schema")
def profile_schema() -> dict[str, Any]:
    """JSON Schema of a profile document, for editors and the UI."""
    return Profile.json_schema()


@router.post("", response_model=ProfileDetail, status_code=status.HTTP_201_CREATED)
def create_profile(
    body: ProfileWrite, s: SessionDep, console: ConsoleDep, who: EngineerDep
) -> ProfilePublic:
    row, v = service.create(
        s,
        body.document,
        machine=console.machine,
        hexapod=console.hexapod,
        specimen_dirs=console.specimen_dirs(),
        actor=who.actor,
        reason=body.reason or "created",
    )
    s.commit()
    return _public(row, v, detail=True)


@router.get("/{name}", response_model=ProfileDetail)
def get_profile(name: ProfileName, s: SessionDep) -> ProfilePublic:
    row = _row(s, name)
    return _public(row, store.latest(s, row), detail=True)


@router.put("/{name}", response_model=ProfileDetail)
def edit_profile(
    name: ProfileName, body: ProfileWrite, s: SessionDep, console: ConsoleDep, who: EngineerDep
) -> ProfilePublic:
    """Save an edit as the next version (unchanged documents keep the present version).

    An edit that makes a version needs a ``reason`` (422 naming ``reason`` without one).
    """
    row, v, _created = service.update(
        s,
        name,
        body.document,
        machine=console.machine,
        hexapod=console.hexapod,
        specimen_dirs=console.specimen_dirs(),
        actor=who.actor,
        reason=body.reason,
    )
    s.commit()
    return _public(row, v, detail=True)


@router.delete("/{name}", status_code=status.HTTP_204_NO_CONTENT)
def archive_profile(name: ProfileName, s: SessionDep, who: EngineerDep) -> None:
    """Archive (hide) a profile; its versions stay, because runs point at them."""
    row = _row(s, name)
    row.archived = True
    audit.record(s, who.actor, "profile.archive", f"profile:{name}")
    s.commit()


@router.get("/{name}/versions", response_model=list[ProfileVersionPublic])
def list_versions(name: ProfileName, s: SessionDep) -> list[ProfileVersion]:
    return store.versions(s, _row(s, name))


@router.get("/{name}/versions/{version}", response_model=ProfileDetail)
def get_version(
    name: ProfileName, version: Annotated[int, Path(ge=1, le=2**31 - 1)], s: SessionDep
) -> ProfilePublic:
    row = _row(s, name)
    v = store.version(s, row, version)
    if v is None:
        raise NotFound(f"profile {name!r} has no version {version}")
    return _public(row, v, detail=True)
