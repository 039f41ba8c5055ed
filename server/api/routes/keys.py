"""API keys for automation clients (engineer: their own; admin: all). A key is shown once."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Path, Query, status

from ...auth import Role
from ...db.models import ApiKey
from ...services import users as service
from ..deps import EngineerDep, SessionDep
from ..schemas import KeyCreate, KeyCreated, KeyPublic

router = APIRouter(prefix="/api/keys", tags=["keys"])


@router.post("", response_model=KeyCreated, status_code=status.HTTP_201_CREATED)
def create_key(body: KeyCreate, s: SessionDep, who: EngineerDep) -> KeyCreated:
    """A new key; send it as ``Authorization: Bearer hx_...`` or ``X-API-Key: hx_...``."""
    made = service.create_key(
        s,
        who,
        name=body.name,
        role=Role(body.role) if body.role is not None else None,
        expires_in_days=body.expires_in_days,
    )
    s.commit()
    return KeyCreated(**KeyPublic.model_validate(made.row).model_dump(), key=made.key)


@router.get("", response_model=list[KeyPublic])
def list_keys(
    s: SessionDep,
    who: EngineerDep,
    limit: Annotated[int, Query(ge=1, le=500)] = 100,
    offset: Annotated[int, Query(ge=0, le=2**31 - 1)] = 0,
) -> list[ApiKey]:
    return service.list_keys(s, who, limit=limit, offset=offset)


@router.delete("/{key_id}", status_code=status.HTTP_204_NO_CONTENT)
def revoke_key(
    key_id: Annotated[int, Path(ge=1, le=2**31 - 1)], s: SessionDep, who: EngineerDep
) -> None:
    """Revoke a key at once (it stays listed, with ``revoked_at``)."""
    service.revoke_key(s, who, key_id)
    s.commit()
