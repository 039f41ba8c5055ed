"""Login (a password for a short-lived token), who am I, logout."""

from __future__ import annotations

import json
from typing import Any
from urllib.parse import parse_qs

from fastapi import APIRouter, Request, status
from fastapi.concurrency import run_in_threadpool
from fastapi.exceptions import RequestValidationError
from pydantic import ValidationError

from ...errors import ServiceError, TooLarge
from ...services import auth as service
from ..deps import ConsoleDep, GateDep, ViewerDep
from ..schemas import LoginBody, Me, TokenPublic, UserPublic

router = APIRouter(prefix="/api/auth", tags=["auth"])
MAX_BODY = 4096
_BODY_SCHEMA = LoginBody.model_json_schema()


class UnsupportedMedia(ServiceError):
    status = 415


def _parse(content_type: str, raw: bytes) -> LoginBody:
    """The login body, as JSON or as an HTML/OAuth2 form (``username``, ``password``)."""
    kind = content_type.split(";", maxsplit=1)[0].strip().lower()
    data: Any
    if kind == "application/x-www-form-urlencoded":
        form = parse_qs(raw.decode("utf-8", "replace"), keep_blank_values=True)
        data = {k: v[0] for k, v in form.items() if k in ("username", "password")}
    elif kind in ("application/json", ""):
        try:
            data = json.loads(raw or b"null")
        except (ValueError, UnicodeDecodeError):
            raise RequestValidationError(
                [{"type": "json_invalid", "loc": ("body",), "msg": "JSON decode error"}]
            ) from None
    else:
        raise UnsupportedMedia("send JSON or a form (application/x-www-form-urlencoded)")
    try:
        return LoginBody.model_validate(data)
    except ValidationError as err:
        errors = err.errors(include_url=False, include_context=False)
        raise RequestValidationError([{**e, "loc": ("body", *e["loc"])} for e in errors]) from None


@router.post(
    "/login",
    response_model=TokenPublic,
    responses={401: {}, 415: {}, 429: {}},
    openapi_extra={
        "requestBody": {
            "required": True,
            "content": {
                "application/json": {"schema": _BODY_SCHEMA},
                "application/x-www-form-urlencoded": {"schema": _BODY_SCHEMA},
            },
        }
    },
)
async def login(request: Request, console: ConsoleDep, gate: GateDep) -> TokenPublic:
    """A token for ``Authorization: Bearer``; it expires (``expires_in`` seconds)."""
    raw = await request.body()
    if len(raw) > MAX_BODY:
        raise TooLarge(f"the login body is over {MAX_BODY} bytes")
    body = _parse(request.headers.get("content-type", ""), raw)
    client = request.client.host if request.client else "unknown"

    def run() -> TokenPublic:
        with console.sessions() as s:
            done = service.login(s, gate, body.username, body.password, client=client)
            s.commit()
            return TokenPublic(
                access_token=done.token,
                expires_in=gate.issuer.ttl_s,
                expires_at=done.expires_at,
                user=UserPublic.model_validate(done.user),
            )

    return await run_in_threadpool(run)


@router.get("/me", response_model=Me)
def me(who: ViewerDep) -> Me:
    return Me(
        username=who.username,
        role=who.role.value,
        via=who.via,
        key_prefix=who.key_prefix,
        expires_at=who.expires_at,
    )


@router.post("/logout", status_code=status.HTTP_204_NO_CONTENT)
def logout(who: ViewerDep, console: ConsoleDep) -> None:
    """Revokes the token at once (REST, SSE and WebSocket refuse it from now on); audited."""
    with console.sessions() as s:
        service.logout(s, who)
        s.commit()
