"""Live data: a WebSocket for the UI, Server-Sent Events for read-only automation clients.

Both need a viewer: the SSE stream takes the usual headers (or ``token=`` for EventSource);
the WebSocket takes ``token=`` or the subprotocols ``hexatest, bearer.<token>`` and checks its
Origin (the console's own page or an origin listed in the settings).

Both carry the same messages: ``frame`` (decimated samples since the last frame, run state and
progress), ``event`` (state changes, faults, trips) and ``done``. A client that reads too slowly
loses its oldest frames (``dropped`` counts them); it never slows the engine or other clients.
A WebSocket client that acknowledges (``window=``) keeps its backlog in that bounded queue, not
in the socket buffers: it always gets the newest frames (see :class:`_Credit`).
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
WINDOWED_QUEUE = 8  # a flow-controlled client's hub queue: ~0.27 s of frames at 30 Hz, + events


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


class _Credit:
    """Flow control of one WebSocket: at most ``window`` messages sent and not yet acknowledged.

    Without it a page whose main thread is slower than the stream (software WebGL beside it on
    a loaded host) has its frames queue in the loopback socket buffers, which hold megabytes:
    measured, a reconnected live view fell 25 s behind and kept falling. With a window the
    backlog stays in the hub's bounded queue, which drops the oldest, so the page gets the
    newest frames. ``window`` None: no flow control (clients that never acknowledge).
    """

    def __init__(self, window: int | None) -> None:
        self.window, self.sent, self.received, self.gone = window, 0, 0, False
        self._changed = asyncio.Event()

    def ack(self, received: int) -> None:
        self.received = max(self.received, received)
        self._changed.set()

    def close(self) -> None:
        self.gone = True
        self._changed.set()

    async def wait(self) -> None:
        """Until the window has room or the client is gone."""
        while self.window is not None and not self.gone:
            if self.sent - self.received < self.window:
                return
            self._changed.clear()
            await self._changed.wait()


async def _read_acks(websocket: WebSocket, credit: _Credit) -> None:
    """The client's messages: ``{"type": "ack", "received": n}``; the socket's close ends it."""
    try:
        while (message := await websocket.receive())["type"] != "websocket.disconnect":
            try:
                msg = json.loads(message.get("text") or "null")
            except ValueError:
                continue  # not an acknowledgement: ignored
            if isinstance(msg, dict) and msg.get("type") == "ack":
                received = msg.get("received")
                if isinstance(received, int):
                    credit.ack(received)
    except (WebSocketDisconnect, RuntimeError):
        pass
    finally:
        credit.close()


@router.websocket("/ws/live")
async def live_ws(
    websocket: WebSocket,
    run_id: Annotated[int | None, Query(ge=1, le=2**31 - 1)] = None,
    channels: Annotated[str | None, Query(max_length=2000)] = None,
    window: Annotated[
        int | None,
        Query(ge=1, le=10_000, description="messages in flight; the client acknowledges them"),
    ] = None,
) -> None:
    """Live messages; with ``window`` the client sends ``{"type": "ack", "received": n}`` (n:
    the messages it has received on this socket) and never has more than ``window`` unread;
    while it is behind, its oldest frames are dropped (events never), so it reads the newest."""
    console = websocket.app.state.console
    subprotocol = await _admit(websocket, console)
    if subprotocol is False:
        return
    await websocket.accept(subprotocol=subprotocol or None)
    sub = console.hub.subscribe(run_id, max_queue=WINDOWED_QUEUE if window else None)
    wanted = _channels(channels)
    credit = _Credit(window)
    reader = asyncio.create_task(_read_acks(websocket, credit))
    messages = _messages(sub, console, run_id)
    try:
        while True:
            await credit.wait()  # before taking a message: what waits is the hub's to drop
            if credit.gone:
                return
            try:
                msg = await anext(messages)
            except StopAsyncIteration:
                return
            credit.sent += 1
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
        reader.cancel()
        await messages.aclose()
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
