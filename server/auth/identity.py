"""Who is asking: a user by login token or by one of their API keys."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from .roles import Role


@dataclass(frozen=True)
class Identity:
    user_id: int
    username: str
    role: Role
    via: Literal["token", "key"]
    key_prefix: str = ""
    expires_at: int | None = None  # Unix seconds (tokens; keys: their expiry if any)
    token_id: str = ""  # a login token's jti (what logout revokes)

    @property
    def actor(self) -> str:
        """The name the audit trail records: the user, and the key when one was used."""
        return self.username if self.via == "token" else f"{self.username} [{self.key_prefix}]"
