"""The app factory: ``create_app(settings)``; the lifespan owns the console (and so the engine)."""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import Any

from fastapi import FastAPI, Request
from fastapi.middleware.cors import CORSMiddleware

from ..auth import Gate
from ..console import Console
from ..settings import Settings
from . import errors
from .routes import (
    audit,
    auth,
    keys,
    live,
    machine,
    ops,
    profiles,
    results,
    runs,
    specimens,
    ui,
    users,
)


def create_app(settings: Settings) -> FastAPI:
    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        console = Console.open(settings)
        app.state.console = console
        app.state.gate = Gate.from_settings(settings)  # token key, rate limits, origins
        try:
            yield
        finally:
            console.close()

    app = FastAPI(
        title="hexatest console",
        version="0.1.0",
        summary="Operator console and REST API of a 6-DOF Stewart-platform test machine",
        lifespan=lifespan,
    )
    errors.install(app)

    @app.middleware("http")
    async def no_store(request: Request, call_next: Any) -> Any:
        # Live state must never come from a browser's cache: Chromium served a stale
        # /api/machine (no run live) to the status bar while a run was running.
        response = await call_next(request)
        if request.url.path.startswith("/api/"):
            response.headers.setdefault("Cache-Control", "no-store")
        return response

    app.add_middleware(
        CORSMiddleware,
        allow_origins=list(settings.cors_origins),  # exact origins only; none by default
        allow_methods=["GET", "POST", "PUT", "PATCH", "DELETE"],
        allow_headers=["Authorization", "X-API-Key", "Content-Type"],
    )
    for r in (
        machine.router,
        auth.router,
        users.router,
        keys.router,
        audit.router,
        ops.router,
        profiles.router,
        specimens.router,
        runs.router,
        results.router,
        live.router,
        ui.router,
    ):
        app.include_router(r)
    ui.mount_static(app)
    return app
