"""Users and API keys."""

from __future__ import annotations

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from ..db.models import ApiKey, User


def get(s: Session, user_id: int) -> User | None:
    return s.get(User, user_id)


def by_name(s: Session, username: str) -> User | None:
    return s.scalars(select(User).where(User.username == username)).first()


def listing(s: Session, *, limit: int = 500, offset: int = 0) -> list[User]:
    return list(s.scalars(select(User).order_by(User.username).limit(limit).offset(offset)))


def count_active(s: Session, role: str) -> int:
    q = select(func.count()).select_from(User).where(User.role == role, User.active.is_(True))
    return int(s.scalar(q) or 0)


def key_by_hash(s: Session, key_hash: str) -> ApiKey | None:
    return s.scalars(select(ApiKey).where(ApiKey.key_hash == key_hash)).first()


def key(s: Session, key_id: int) -> ApiKey | None:
    return s.get(ApiKey, key_id)


def keys(
    s: Session, *, user_id: int | None = None, limit: int = 500, offset: int = 0
) -> list[ApiKey]:
    q = select(ApiKey)
    if user_id is not None:
        q = q.where(ApiKey.user_id == user_id)
    return list(s.scalars(q.order_by(ApiKey.id.desc()).limit(limit).offset(offset)))
