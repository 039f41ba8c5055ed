"""Login and identification: a password gives a token; a token or an API key gives an Identity.

Every login is audited (success and failure); refusals raise Unauthorized / RateLimited, which
the API turns into 401 / 429.
"""

from __future__ import annotations

from dataclasses import dataclass
from datetime import UTC, datetime, timedelta

from sqlalchemy.orm import Session

from ..auth import (
    Gate,
    Identity,
    InvalidToken,
    Role,
    hash_key,
    hash_password,
    looks_like_key,
    needs_rehash,
    verify_password,
)
from ..db.models import User
from ..errors import RateLimited, Unauthorized
from ..store import audit, tokens
from ..store import users as store

KEY_TOUCH_S = 60.0  # last_used_at is written at most once a minute per key


def aware(dt: datetime | None) -> datetime | None:
    """SQLite gives naive datetimes back; everything here is UTC."""
    return dt if dt is None or dt.tzinfo is not None else dt.replace(tzinfo=UTC)


@dataclass(frozen=True)
class Login:
    token: str
    expires_at: int
    user: User


def login(s: Session, gate: Gate, username: str, password: str, *, client: str) -> Login:
    """Check the password and issue a token; audits the attempt.

    Commits the failure's audit entry itself, because the refusal raises.
    """
    wait = max(gate.login_by_client.hit(client), gate.login_by_user.hit(username.lower()))
    if wait > 0:
        raise RateLimited("too many login attempts; try again later", retry_after_s=wait)
    user = store.by_name(s, username)
    ok = verify_password(user.password_hash if user is not None else None, password)
    if user is None or not ok or not user.active:
        why = "unknown user" if user is None else "disabled" if ok else "wrong password"
        audit.record(
            s,
            username[:80],
            "login.failure",
            f"user:{username}"[:120],
            detail={"client": client, "why": why},
        )
        s.commit()
        raise Unauthorized("wrong username or password")
    if needs_rehash(user.password_hash):
        user.password_hash = hash_password(password)
    user.last_login_at = datetime.now(UTC)
    token, exp = gate.issuer.issue(user_id=user.id, username=user.username)
    audit.record(
        s, user.username, "login.success", f"user:{user.username}", detail={"client": client}
    )
    return Login(token, exp, user)


def identify(s: Session, gate: Gate, credential: str) -> Identity:
    """The identity behind a bearer token or an API key; raises Unauthorized."""
    if looks_like_key(credential):
        return _by_key(s, credential)
    try:
        claims = gate.issuer.verify(credential)
    except InvalidToken:
        raise Unauthorized("the token is invalid or expired: log in again") from None
    if tokens.is_revoked(s, claims["jti"]):
        raise Unauthorized("the token was revoked (logged out): log in again")
    user = store.get(s, claims["uid"])
    if user is None or not user.active or user.username != claims["sub"]:
        raise Unauthorized("the token's user is unknown or disabled")
    return Identity(
        user.id,
        user.username,
        Role(user.role),
        "token",
        expires_at=claims["exp"],
        token_id=claims["jti"],
    )


def logout(s: Session, who: Identity) -> None:
    """Revoke the login token at once (an API key stays: DELETE /api/keys revokes keys); audited.

    Revocations of tokens that have expired since are pruned here (no scheduler needed).
    """
    now = datetime.now(UTC)
    if who.via == "token" and who.token_id:
        exp = datetime.fromtimestamp(who.expires_at or now.timestamp(), UTC)
        tokens.revoke(s, who.token_id, user_id=who.user_id, expires_at=exp)
    tokens.prune(s, now)
    audit.record(s, who.actor, "logout", f"user:{who.username}", detail={"via": who.via})


def _by_key(s: Session, key: str) -> Identity:
    row = store.key_by_hash(s, hash_key(key))
    now = datetime.now(UTC)
    if row is None or row.revoked_at is not None:
        raise Unauthorized("unknown or revoked API key")
    expires = aware(row.expires_at)
    if expires is not None and expires <= now:
        raise Unauthorized("the API key has expired")
    user = store.get(s, row.user_id)
    if user is None or not user.active:
        raise Unauthorized("the API key's user is disabled")
    role = min(Role(row.role), Role(user.role), key=lambda r: r.rank)
    last = aware(row.last_used_at)
    if last is None or now - last > timedelta(seconds=KEY_TOUCH_S):
        row.last_used_at = now
        s.commit()
    exp = int(expires.timestamp()) if expires is not None else None
    return Identity(user.id, user.username, role, "key", key_prefix=row.prefix, expires_at=exp)
