"""Live data: a WebSocket for the UI, Server-Sent Events for read-only automation clients.

Both need a viewer: the SSE stream takes the usual headers (or ``token=`` for EventSource);
the WebSocket takes ``token=`` or the subprotocols ``hexatest, bearer.<token>`` and checks its
Origin (the console's own page or an origin listed in the settings).

Both carry the same messages: ``frame`` (decimated samples since the last frame, run state and
progress), ``event`` (state changes, faults, trips) and ``done``. A client that reads too slowly
loses its oldest frames (``dropped`` counts them); it never slows the engine or other clients.
"""

from __future__ import annotations

import asyncio
import json
from collections.abc import AsyncIterator
from typing import Annotated, Any

from fastapi import APIRouter, Query, WebSocket, WebSocketDisconnect, status
from fastapi.sse import EventSourceResponse, ServerSentEvent

from ...errors import ServiceError
from ...live import LIVE_CHANNELS, Message, Subscriber
from ...store import runs as run_store
from ..deps import ConsoleDep, StreamViewerDep, authenticate

router = APIRouter(tags=["live"])
KEEPALIVE_S = 5.0


def _text(message: Message, channels: set[str] | None, sub: Subscriber) -> str:
    """The message as JSON for one subscriber: the shared text unless it selected channels."""
    data = message.data
    if data.get("type") != "frame" or (channels is None and not sub.dropped):
        return message.text
    samples = data["samples"]
    if channels is not None:
        samples = {k: v for k, v in samples.items() if k in channels or k == "t"}
    return json.dumps({**data, "samples": samples, "dropped": sub.dropped}, separators=(",", ":"))


def _channels(value: str | None) -> set[str] | None:
    return None if not value else {c.strip() for c in value.split(",") if c.strip()}


def _ended(console: Any, run_id: int | None) -> dict[str, Any] | None:
    """The ``done`` message of a run that has already ended (subscribers arriving late get it)."""
    if run_id is None:
        return None
    with console.sessions() as s:
        run = run_store.get(s, run_id)
        if run is None:
            return {"type": "done", "run_id": run_id, "state": None, "end_reason": "no such run"}
        if run.state in run_store.ENDED:
            return {
                "type": "done",
                "run_id": run_id,
                "state": run.state,
                "end_reason": run.end_reason,
            }
    return None


async def _messages(
    sub: Subscriber, console: Any, run_id: int | None
) -> AsyncIterator[Message | None]:
    # subscribed first, then checked: a run ending in between still delivers its done message
    ended = await asyncio.to_thread(_ended, console, run_id)
    if ended is not None:
        yield Message(ended, json.dumps(ended))
        return
    while True:
        try:
            yield await asyncio.wait_for(sub.queue.get(), KEEPALIVE_S)
        except TimeoutError:
            yield None


@router.get("/api/live", response_class=EventSourceResponse)
async def live_sse(
    console: ConsoleDep,
    _: StreamViewerDep,
    run_id: Annotated[int | None, Query(ge=1, le=2**31 - 1, description="only this run")] = None,
    channels: Annotated[
        str | None, Query(max_length=2000, description=f"comma-separated of {len(LIVE_CHANNELS)}")
    ] = None,
) -> AsyncIterator[ServerSentEvent]:
    """Server-Sent Events of the live run (``event:`` frame / event / done)."""
    sub = console.hub.subscribe(run_id)
    wanted = _channels(channels)
    try:
        async for msg in _messages(sub, console, run_id):
            if msg is None:
                yield ServerSentEvent(comment="keep-alive")
                continue
            kind = msg.data.get("type")
            yield ServerSentEvent(raw_data=_text(msg, wanted, sub), event=kind)
            if kind == "done" and run_id is not None:
                return
    finally:
        console.hub.unsubscribe(sub)


@router.websocket("/ws/live")
async def live_ws(
    websocket: WebSocket,
    run_id: Annotated[int | None, Query(ge=1, le=2**31 - 1)] = None,
    channels: Annotated[str | None, Query(max_length=2000)] = None,
) -> None:
    console = websocket.app.state.console
    subprotocol = await _admit(websocket, console)
    if subprotocol is False:
        return
    await websocket.accept(subprotocol=subprotocol or None)
    sub = console.hub.subscribe(run_id)
    wanted = _channels(channels)
    try:
        async for msg in _messages(sub, console, run_id):
            if msg is None:
                await websocket.send_json({"type": "keepalive"})
                continue
            await websocket.send_text(_text(msg, wanted, sub))
            if msg.data.get("type") == "done" and run_id is not None:
                await websocket.close()
                return
    except WebSocketDisconnect:
        pass
    finally:
        console.hub.unsubscribe(sub)


SUBPROTOCOL = "hexatest"
BEARER = "bearer."


async def _admit(websocket: WebSocket, console: Any) -> str | bool:
    """Check Origin and credential before accepting; refuses the handshake (1008) otherwise.

    Returns the subprotocol to answer with ("" for none), or False when refused.
    """
    gate = websocket.app.state.gate
    origin = websocket.headers.get("origin")
    host = websocket.headers.get("host")
    if not gate.origin_allowed(origin, host=host, secure=websocket.url.scheme == "wss"):
        await websocket.close(code=status.WS_1008_POLICY_VIOLATION, reason="origin not allowed")
        return False
    offered = websocket.scope.get("subprotocols") or []
    credential = websocket.query_params.get("token") or websocket.headers.get("x-api-key")
    auth = websocket.headers.get("authorization", "")
    if not credential and auth.lower().startswith("bearer "):
        credential = auth[7:].strip()
    for p in offered:
        if not credential and p.startswith(BEARER):
            credential = p[len(BEARER) :]
    try:
        await asyncio.to_thread(authenticate, console, gate, credential)
    except ServiceError as err:
        await websocket.close(code=status.WS_1008_POLICY_VIOLATION, reason=err.message[:120])
        return False
    return SUBPROTOCOL if SUBPROTOCOL in offered else ""
