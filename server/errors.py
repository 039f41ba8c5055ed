"""The service's exceptions. Routers map them to HTTP; services never raise HTTPException."""

from __future__ import annotations

import math


class ServiceError(Exception):
    """Base: a request the service refuses, with the HTTP status the API should answer."""

    status = 400

    def __init__(self, message: str, *, field: str | None = None, limit: object = None) -> None:
        super().__init__(message)
        self.message = message
        self.field = field
        self.limit = limit

    def headers(self) -> dict[str, str]:
        """HTTP headers the answer carries (``WWW-Authenticate``, ``Retry-After``)."""
        return {}

    def detail(self) -> dict[str, object]:
        d: dict[str, object] = {"message": self.message}
        if self.field is not None:
            d["field"] = self.field
        if self.limit is not None:
            d["limit"] = self.limit
        return d


class NotFound(ServiceError):
    status = 404


class Conflict(ServiceError):
    status = 409


class Invalid(ServiceError):
    status = 422

    def __init__(
        self, message: str, *, errors: list[dict[str, object]] | None = None, **kw: object
    ) -> None:
        super().__init__(message, **kw)  # type: ignore[arg-type]
        self.errors = errors or []

    def detail(self) -> dict[str, object]:
        d = super().detail()
        if self.errors:
            d["errors"] = self.errors
        return d


class TooLarge(ServiceError):
    status = 413


class Unavailable(ServiceError):
    status = 503


class Unauthorized(ServiceError):
    """No identity, or one that is not (or no longer) valid: log in or send a key."""

    status = 401

    def headers(self) -> dict[str, str]:
        return {"WWW-Authenticate": "Bearer"}


class Forbidden(ServiceError):
    """An identity whose role does not allow the request."""

    status = 403


class RateLimited(ServiceError):
    status = 429

    def __init__(self, message: str, *, retry_after_s: float) -> None:
        super().__init__(message)
        self.retry_after_s = retry_after_s

    def headers(self) -> dict[str, str]:
        return {"Retry-After": str(max(1, math.ceil(self.retry_after_s)))}
