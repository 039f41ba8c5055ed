"""Login tokens: HS256 JWTs (PyJWT) with a short life, and where their key comes from.

A token names the user (``sub``, ``uid``), expires (``exp``) and has an id (``jti``) that
logout revokes (the revoked_tokens table, until the token would have expired anyway). The role
is read from the database on every request, so a demoted or disabled user loses access at once,
not at expiry.
"""

from __future__ import annotations

import os
import secrets
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import jwt

ISSUER = "hexatest"
ALGORITHM = "HS256"
SECRET_FILE = "auth-secret"
JTI_MAX = 64  # the revoked_tokens key's length


class InvalidToken(Exception):
    """The token is malformed, forged, expired or not ours."""


@dataclass(frozen=True)
class TokenIssuer:
    secret: bytes
    ttl_s: int

    def issue(self, *, user_id: int, username: str, now: float | None = None) -> tuple[str, int]:
        """A token for the user and its expiry (Unix seconds)."""
        iat = int(time.time() if now is None else now)
        exp = iat + self.ttl_s
        claims = {
            "iss": ISSUER,
            "sub": username,
            "uid": user_id,
            "iat": iat,
            "exp": exp,
            "jti": secrets.token_urlsafe(16),
        }
        return jwt.encode(claims, self.secret, algorithm=ALGORITHM), exp

    def verify(self, token: str) -> dict[str, Any]:
        """The claims of a valid, unexpired token; raises InvalidToken otherwise."""
        try:
            claims: dict[str, Any] = jwt.decode(
                token,
                self.secret,
                algorithms=[ALGORITHM],
                issuer=ISSUER,
                options={"require": ["exp", "iat", "sub", "uid", "jti"]},
            )
        except jwt.PyJWTError as err:
            raise InvalidToken(str(err)) from None
        if not isinstance(claims.get("uid"), int):
            raise InvalidToken("uid is not an integer")
        jti = claims.get("jti")
        if not isinstance(jti, str) or not 0 < len(jti) <= JTI_MAX:
            raise InvalidToken("jti is not a short string")
        return claims


def load_secret(configured: str, data_dir: Path) -> bytes:
    """The signing key: the configured one, else ``<data_dir>/auth-secret`` (made once, 0600).

    Consoles that must accept each other's tokens share a configured secret.
    """
    if configured:
        if len(configured) < 32:
            raise ValueError("auth_secret: at least 32 characters")
        return configured.encode()
    path = data_dir / SECRET_FILE
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except FileExistsError:
        value = path.read_text().strip()
        if len(value) < 32:
            raise ValueError(f"{path}: the secret is shorter than 32 characters") from None
        return value.encode()
    with os.fdopen(fd, "w") as f:
        value = secrets.token_urlsafe(48)
        f.write(value + "\n")
    return value.encode()
