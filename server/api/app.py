"""The app factory: ``create_app(settings)``; the lifespan owns the console (and so the engine)."""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import FastAPI

from ..console import Console
from ..settings import Settings
from . import errors
from .routes import live, machine, profiles, results, runs, specimens, ui


def create_app(settings: Settings) -> FastAPI:
    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        console = Console.open(settings)
        app.state.console = console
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
    for r in (
        machine.router,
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
