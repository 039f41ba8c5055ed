"""Users and API keys: create, change, revoke, all audited. Admins manage users; a key never
carries more than its creator's role."""

from __future__ import annotations

from dataclasses import dataclass
from datetime import UTC, datetime, timedelta

from sqlalchemy.orm import Session

from ..auth import Identity, Role, hash_password, new_key
from ..db.models import ApiKey, User
from ..errors import Conflict, Forbidden, NotFound
from ..store import audit
from ..store import users as store


def create_user(s: Session, username: str, password: str, role: Role, *, actor: str) -> User:
    if store.by_name(s, username) is not None:
        raise Conflict(f"user {username!r} exists", field="username")
    user = User(
        username=username,
        password_hash=hash_password(password),
        role=role.value,
        active=True,
        created_by=actor,
    )
    s.add(user)
    s.flush()
    audit.record(s, actor, "user.create", f"user:{username}", detail={"role": role.value})
    return user


def update_user(
    s: Session,
    username: str,
    *,
    actor: str,
    role: Role | None = None,
    active: bool | None = None,
    password: str | None = None,
) -> User:
    """Change a user's role, active flag or password; the last active admin stays one."""
    user = store.by_name(s, username)
    if user is None:
        raise NotFound(f"user {username!r} not found")
    changes: dict[str, object] = {}
    if role is not None and role.value != user.role:
        changes["role"] = [user.role, role.value]
    if active is not None and active != user.active:
        changes["active"] = [user.active, active]
    loses_admin = user.role == Role.admin and user.active and ("role" in changes or active is False)
    if loses_admin and store.count_active(s, Role.admin) <= 1:
        raise Conflict("the last active admin cannot be demoted or disabled", field="role")
    if role is not None:
        user.role = role.value
    if active is not None:
        user.active = active
    if password is not None:
        user.password_hash = hash_password(password)
        changes["password"] = "changed"
    if changes:
        audit.record(s, actor, "user.update", f"user:{username}", detail=changes)
    return user


@dataclass(frozen=True)
class NewKey:
    row: ApiKey
    key: str  # shown once, never stored


def create_key(
    s: Session, who: Identity, *, name: str, role: Role | None, expires_in_days: int | None
) -> NewKey:
    scope = role or who.role
    if not who.role.allows(scope):
        raise Forbidden(f"a {who.role} cannot make a key with role {scope}", field="role")
    key, prefix, digest = new_key()
    expires = None
    if expires_in_days is not None:
        expires = datetime.now(UTC) + timedelta(days=expires_in_days)
    row = ApiKey(
        name=name,
        prefix=prefix,
        key_hash=digest,
        role=scope.value,
        user_id=who.user_id,
        created_by=who.actor,
        expires_at=expires,
    )
    s.add(row)
    s.flush()
    audit.record(
        s, who.actor, "key.create", f"key:{row.id}", detail={"prefix": prefix, "role": scope.value}
    )
    return NewKey(row, key)


def list_keys(s: Session, who: Identity, *, limit: int, offset: int) -> list[ApiKey]:
    """Admins see every key; others see their own."""
    owner = None if who.role is Role.admin else who.user_id
    return store.keys(s, user_id=owner, limit=limit, offset=offset)


def revoke_key(s: Session, who: Identity, key_id: int) -> ApiKey:
    row = store.key(s, key_id)
    if row is None or (who.role is not Role.admin and row.user_id != who.user_id):
        raise NotFound(f"API key {key_id} not found")
    if row.revoked_at is None:
        row.revoked_at = datetime.now(UTC)
        audit.record(s, who.actor, "key.revoke", f"key:{row.id}", detail={"prefix": row.prefix})
    return row
