"""Users (admin): list, create, read, change role / active / password. Users are never deleted
(the audit trail names them): disable them."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Path, Query, status

from ...auth import Role
from ...db.models import User
from ...errors import NotFound
from ...services import users as service
from ...store import users as store
from ..deps import AdminDep, SessionDep
from ..schemas import UserCreate, UserPublic, UserUpdate

router = APIRouter(prefix="/api/users", tags=["users"])
Username = Annotated[str, Path(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9._@-]+$")]


@router.get("", response_model=list[UserPublic])
def list_users(
    s: SessionDep,
    _: AdminDep,
    limit: Annotated[int, Query(ge=1, le=500)] = 100,
    offset: Annotated[int, Query(ge=0, le=2**31 - 1)] = 0,
) -> list[User]:
    return store.listing(s, limit=limit, offset=offset)


@router.post("", response_model=UserPublic, status_code=status.HTTP_201_CREATED)
def create_user(body: UserCreate, s: SessionDep, who: AdminDep) -> User:
    user = service.create_user(s, body.username, body.password, Role(body.role), actor=who.actor)
    s.commit()
    return user


@router.get("/{username}", response_model=UserPublic)
def get_user(username: Username, s: SessionDep, _: AdminDep) -> User:
    user = store.by_name(s, username)
    if user is None:
        raise NotFound(f"user {username!r} not found")
    return user


@router.patch("/{username}", response_model=UserPublic)
def update_user(username: Username, body: UserUpdate, s: SessionDep, who: AdminDep) -> User:
    user = service.update_user(
        s,
        username,
        actor=who.actor,
        role=Role(body.role) if body.role is not None else None,
        active=body.active,
        password=body.password,
    )
    s.commit()
    return user
