"""What one console needs to let requests in: the token issuer, rate limits, allowed origins."""

from __future__ import annotations

from dataclasses import dataclass

from ..settings import Settings
from .ratelimit import RateLimiter
from .tokens import TokenIssuer, load_secret


@dataclass
class Gate:
    issuer: TokenIssuer
    login_by_client: RateLimiter
    login_by_user: RateLimiter
    exports: RateLimiter
    origins: frozenset[str]

    @classmethod
    def from_settings(cls, settings: Settings) -> Gate:
        secret = load_secret(settings.auth_secret.get_secret_value(), settings.data_dir)
        per_login = settings.login_rate_per_min
        return cls(
            issuer=TokenIssuer(secret, settings.token_ttl_s),
            login_by_client=RateLimiter(per_login),
            login_by_user=RateLimiter(per_login),
            exports=RateLimiter(settings.export_rate_per_min),
            origins=frozenset(
                o.rstrip("/") for o in (*settings.cors_origins, *settings.ws_origins)
            ),
        )

    def origin_allowed(self, origin: str | None, *, host: str | None, secure: bool) -> bool:
        """The WebSocket's Origin is the console's own page or listed in the settings.

        Browsers always send Origin on a WebSocket (cross-site WebSocket hijacking is a browser
        attack); a client without one is a program, and it still needs a token.
        """
        if origin is None:
            return True
        origin = origin.rstrip("/")
        if host and origin in (f"http://{host}", f"https://{host}"):
            return origin.startswith("https://") or not secure
        return origin in self.origins
