"""The service's exceptions. Routers map them to HTTP; services never raise HTTPException."""

from __future__ import annotations


class ServiceError(Exception):
    """Base: a request the service refuses, with the HTTP status the API should answer."""

    status = 400

    def __init__(self, message: str, *, field: str | None = None, limit: object = None) -> None:
        super().__init__(message)
        self.message = message
        self.field = field
        self.limit = limit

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
