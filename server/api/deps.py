"""Dependencies as Annotated aliases (the FastAPI full-stack template's deps.py).

Identity: a login token or an API key, as ``Authorization: Bearer ...`` or ``X-API-Key``;
``ViewerDep`` … ``AdminDep`` also check the role (403 below it, 401 without an identity).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Annotated

from fastapi import Depends, Query, Request
from fastapi.security import APIKeyHeader, HTTPAuthorizationCredentials, HTTPBearer
from sqlalchemy.orm import Session

from ..auth import Gate, Identity, Role
from ..console import Console
from ..errors import Forbidden, RateLimited, Unauthorized
from ..services import auth as auth_service


def get_console(request: Request) -> Console:
    console: Console = request.app.state.console
    return console


ConsoleDep = Annotated[Console, Depends(get_console)]


def get_gate(request: Request) -> Gate:
    gate: Gate = request.app.state.gate
    return gate


GateDep = Annotated[Gate, Depends(get_gate)]


def get_session(console: ConsoleDep) -> Iterator[Session]:
    with console.sessions() as session:
        yield session


SessionDep = Annotated[Session, Depends(get_session)]

_bearer = HTTPBearer(
    auto_error=False,
    scheme_name="token",
    description="a login token (POST /api/auth/login) or an API key (hx_...)",
)
_api_key = APIKeyHeader(name="X-API-Key", auto_error=False, scheme_name="apiKey")
BearerDep = Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)]
ApiKeyDep = Annotated[str | None, Depends(_api_key)]


def authenticate(console: Console, gate: Gate, credential: str | None) -> Identity:
    """The identity behind a credential, in a short session of its own (a stream holds none)."""
    if not credential:
        raise Unauthorized("log in (POST /api/auth/login) or send an API key")
    with console.sessions() as s:
        return auth_service.identify(s, gate, credential)


def get_identity(console: ConsoleDep, gate: GateDep, bearer: BearerDep, key: ApiKeyDep) -> Identity:
    return authenticate(console, gate, key or (bearer.credentials if bearer else None))


IdentityDep = Annotated[Identity, Depends(get_identity)]


def get_stream_identity(
    console: ConsoleDep,
    gate: GateDep,
    bearer: BearerDep,
    key: ApiKeyDep,
    token: Annotated[
        str | None, Query(max_length=4096, description="token or key (EventSource sets no headers)")
    ] = None,
) -> Identity:
    return authenticate(console, gate, key or (bearer.credentials if bearer else None) or token)


def _require(role: Role, source: Callable[..., Identity]) -> Callable[[Identity], Identity]:
    # a default, not Annotated: under postponed annotations FastAPI cannot see the local ``source``
    def check(who: Identity = Depends(source)) -> Identity:  # noqa: B008
        if not who.role.allows(role):
            raise Forbidden(f"this needs the {role} role; {who.username} is {who.role}")
        return who

    check.__name__ = f"require_{role}"
    return check


viewer = _require(Role.viewer, get_identity)
operator = _require(Role.operator, get_identity)
engineer = _require(Role.engineer, get_identity)
admin = _require(Role.admin, get_identity)
stream_viewer = _require(Role.viewer, get_stream_identity)

ViewerDep = Annotated[Identity, Depends(viewer)]
OperatorDep = Annotated[Identity, Depends(operator)]
EngineerDep = Annotated[Identity, Depends(engineer)]
AdminDep = Annotated[Identity, Depends(admin)]
StreamViewerDep = Annotated[Identity, Depends(stream_viewer)]
READ = [Depends(viewer)]  # a router's reads: at least viewer


def export_quota(who: ViewerDep, gate: GateDep) -> None:
    """Heavy exports (data, report): a few a minute per user (stop and abort are never limited)."""
    wait = gate.exports.hit(who.username)
    if wait > 0:
        raise RateLimited("too many exports; try again later", retry_after_s=wait)


ExportQuota = Depends(export_quota)
