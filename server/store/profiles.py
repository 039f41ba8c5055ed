"""Profiles and their versions. Editing never changes a version: it adds the next one."""

from __future__ import annotations

import hashlib
import json
from typing import Any

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from ..db.models import Profile, ProfileVersion


def content_hash(document: dict[str, Any]) -> str:
    return hashlib.sha256(json.dumps(document, sort_keys=True).encode()).hexdigest()


def get(session: Session, name: str) -> Profile | None:
    return session.scalar(select(Profile).where(Profile.name == name))


def latest(session: Session, profile: Profile) -> ProfileVersion:
    v = session.scalar(
        select(ProfileVersion)
        .where(ProfileVersion.profile_id == profile.id)
        .order_by(ProfileVersion.version.desc())
        .limit(1)
    )
    assert v is not None, "a profile always has a version"
    return v


def version(session: Session, profile: Profile, number: int) -> ProfileVersion | None:
    return session.scalar(
        select(ProfileVersion).where(
            ProfileVersion.profile_id == profile.id, ProfileVersion.version == number
        )
    )


def by_id(session: Session, version_id: int) -> tuple[Profile, ProfileVersion] | None:
    v = session.get(ProfileVersion, version_id)
    if v is None:
        return None
    p = session.get(Profile, v.profile_id)
    assert p is not None
    return p, v


def versions(session: Session, profile: Profile) -> list[ProfileVersion]:
    return list(
        session.scalars(
            select(ProfileVersion)
            .where(ProfileVersion.profile_id == profile.id)
            .order_by(ProfileVersion.version)
        )
    )


def all_profiles(session: Session, *, include_archived: bool = False) -> list[Profile]:
    q = select(Profile).order_by(Profile.name)
    if not include_archived:
        q = q.where(Profile.archived.is_(False))
    return list(session.scalars(q))


def create(
    session: Session,
    name: str,
    document: dict[str, Any],
    *,
    builtin: bool,
    author: str,
    reason: str,
) -> tuple[Profile, ProfileVersion]:
    p = Profile(name=name, builtin=builtin)
    session.add(p)
    session.flush()
    return p, add_version(session, p, document, author=author, reason=reason)


def add_version(
    session: Session, profile: Profile, document: dict[str, Any], *, author: str, reason: str
) -> ProfileVersion:
    n = session.scalar(
        select(func.coalesce(func.max(ProfileVersion.version), 0)).where(
            ProfileVersion.profile_id == profile.id
        )
    )
    v = ProfileVersion(
        profile_id=profile.id,
        version=int(n or 0) + 1,
        document=document,
        content_hash=content_hash(document),
        author=author,
        reason=reason,
    )
    session.add(v)
    session.flush()
    return v
