"""The operator console in the browser: the page, its static files and the 3-D view's address.

``web/`` is plain HTML, ES modules and CSS (no build step); this router serves ``/`` (the single
page) and ``/api/viz`` (where the viser scene listens, so the page can iframe it on the same host
at its own port). :func:`mount_static` mounts ``web/`` under ``/static``.
"""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, FastAPI
from fastapi.responses import FileResponse, RedirectResponse
from fastapi.staticfiles import StaticFiles

from ...paths import REPO_ROOT
from ..deps import READ, ConsoleDep

WEB_DIR = REPO_ROOT / "web"
router = APIRouter(tags=["ui"])


@router.get("/", include_in_schema=False)
def index() -> FileResponse:
    return FileResponse(WEB_DIR / "index.html", headers={"Cache-Control": "no-cache"})


@router.get("/ui", include_in_schema=False)
def ui() -> RedirectResponse:
    return RedirectResponse("/")


@router.get("/api/viz", dependencies=READ)
def viz(console: ConsoleDep) -> dict[str, Any]:
    """The live 3-D view: enabled, its port (same host as this API) and its counters."""
    scene = console.scene
    if scene is None:
        return {"enabled": False}
    return {"enabled": True, **scene.stats()}


def mount_static(app: FastAPI) -> None:
    app.mount("/static", StaticFiles(directory=WEB_DIR), name="static")
