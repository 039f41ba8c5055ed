"""Exceptions → HTTP: service errors keep their status; engine config errors and values the
database cannot store are 422."""

from __future__ import annotations

from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse
from sqlalchemy.exc import DataError

from engine.errors import ConfigError, EngineError

from ..errors import ServiceError


def install(app: FastAPI) -> None:
    @app.exception_handler(ServiceError)
    async def _service(_: Request, err: ServiceError) -> JSONResponse:
        return JSONResponse({"detail": err.detail()}, status_code=err.status, headers=err.headers())

    @app.exception_handler(ConfigError)
    async def _config(_: Request, err: ConfigError) -> JSONResponse:
        return JSONResponse({"detail": {"message": str(err)}}, status_code=422)

    @app.exception_handler(DataError)
    async def _data(_: Request, err: DataError) -> JSONResponse:
        # a value the database cannot hold (PostgreSQL: a NUL character in text, a number out
        # of range): the request's fault, not the server's
        return JSONResponse(
            {"detail": {"message": f"a value the database cannot store: {err.orig}"}},
            status_code=422,
        )

    @app.exception_handler(EngineError)
    async def _engine(_: Request, err: EngineError) -> JSONResponse:
        return JSONResponse({"detail": {"message": str(err)}}, status_code=409)
