"""Dependencies as Annotated aliases (the FastAPI full-stack template's deps.py)."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Annotated

from fastapi import Depends, Header, Request
from sqlalchemy.orm import Session

from ..console import Console


def get_console(request: Request) -> Console:
    console: Console = request.app.state.console
    return console


ConsoleDep = Annotated[Console, Depends(get_console)]


def get_session(console: ConsoleDep) -> Iterator[Session]:
    with console.sessions() as session:
        yield session


SessionDep = Annotated[Session, Depends(get_session)]


def get_actor(
    x_operator: Annotated[str | None, Header(max_length=80, description="who is acting")] = None,
) -> str:
    """Who is acting. The roles issue replaces this header by an authenticated identity."""
    return x_operator or "anonymous"


ActorDep = Annotated[str, Depends(get_actor)]
