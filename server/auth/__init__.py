"""Users, roles, login tokens, API keys and rate limits (pure helpers; no HTTP, no SQL)."""

from .gate import Gate
from .identity import Identity
from .keys import hash_key, looks_like_key, new_key
from .passwords import hash_password, needs_rehash, verify_password
from .ratelimit import RateLimiter
from .roles import ORDER, Role
from .tokens import InvalidToken, TokenIssuer, load_secret

__all__ = [
    "ORDER",
    "Gate",
    "Identity",
    "InvalidToken",
    "RateLimiter",
    "Role",
    "TokenIssuer",
    "hash_key",
    "hash_password",
    "load_secret",
    "looks_like_key",
    "needs_rehash",
    "new_key",
    "verify_password",
]
