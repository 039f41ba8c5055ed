"""API keys: ``hx_`` and 32 random bytes (base64url). Stored as SHA-256: the key has 256 bits of
entropy, so a fast hash is enough (a slow one protects guessable passwords, not random keys)."""

from __future__ import annotations

import hashlib
import secrets

KEY_PREFIX = "hx_"
SHOWN = 11  # "hx_" and 8 characters: enough to tell keys apart in a list, useless to an attacker


def new_key() -> tuple[str, str, str]:
    """A fresh key: (the key, its shown prefix, its hash)."""
    key = KEY_PREFIX + secrets.token_urlsafe(32)
    return key, key[:SHOWN], hash_key(key)


def hash_key(key: str) -> str:
    return hashlib.sha256(key.encode()).hexdigest()


def looks_like_key(value: str) -> bool:
    return value.startswith(KEY_PREFIX)
