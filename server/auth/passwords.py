"""Password hashes: argon2id (RFC 9106) through argon2-cffi, parameters in the PHC string."""

from __future__ import annotations

from functools import cache

from argon2 import PasswordHasher
from argon2.exceptions import InvalidHashError, VerificationError

_HASHER = PasswordHasher()  # argon2-cffi's defaults: RFC 9106 low-memory profile (64 MiB, t=3)


@cache
def _dummy() -> str:
    """Verified against when the user does not exist: a wrong name costs a wrong password's time."""
    return _HASHER.hash("not a password: equalises the time of unknown users")


def hash_password(password: str) -> str:
    return _HASHER.hash(password)


def verify_password(stored: str | None, password: str) -> bool:
    """True if ``password`` matches ``stored`` (None: no such user, still takes the time)."""
    try:
        return _HASHER.verify(stored or _dummy(), password) and stored is not None
    except (VerificationError, InvalidHashError):
        return False


def needs_rehash(stored: str) -> bool:
    """True when ``stored`` was made with older parameters (rehash at the next login)."""
    return _HASHER.check_needs_rehash(stored)
