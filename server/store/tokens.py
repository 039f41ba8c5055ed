"""Revoked login tokens (logout), by jti, kept until the token would have expired."""

from __future__ import annotations

from datetime import datetime

from sqlalchemy import delete
from sqlalchemy.orm import Session

from ..db.models import RevokedToken


def revoke(s: Session, jti: str, *, user_id: int, expires_at: datetime) -> None:
    """Revoke a token (revoking it twice is a no-op)."""
    if s.get(RevokedToken, jti) is None:
        s.add(RevokedToken(jti=jti, user_id=user_id, expires_at=expires_at))


def is_revoked(s: Session, jti: str) -> bool:
    return s.get(RevokedToken, jti) is not None


def prune(s: Session, now: datetime) -> int:
    """Forget revocations of tokens that have expired (the signature check refuses those)."""
    done = s.execute(delete(RevokedToken).where(RevokedToken.expires_at < now))
    return int(getattr(done, "rowcount", 0) or 0)
