"""The 3-D view on the service's own port: viser's page and its websocket, behind the UI's sign-in.

``GET /viewer/trials/{id}/{source}`` answers viser's page (the study page embeds it); the page opens a
websocket to the same path, which is relayed to the loopback scene server (``scene_server``), where the browser gets
a scene of its own. So the view needs no port of its own, works wherever the UI does (the lab network, TLS),
and nobody without a sign-in sees it.
"""

from __future__ import annotations

import asyncio
import contextlib
import html
from collections.abc import Callable
from pathlib import Path
from typing import Annotated
from urllib.parse import urlsplit

import anyio
import viser
import websockets
from fastapi import APIRouter, Request, WebSocket, WebSocketDisconnect
from fastapi import Path as PathParam
from fastapi.responses import FileResponse, HTMLResponse, Response
from starlette.datastructures import Headers
from websockets.asyncio.client import ClientConnection, connect
from websockets.typing import Subprotocol

from dogbo.auth.deps import authorize
from dogbo.auth.security import SESSION_COOKIE
from dogbo.core.errors import ServiceError
from dogbo.trials.replays import VIEWER_PATH, ReplaySource, replay_of

router = APIRouter(include_in_schema=False)
VISER_PAGE = Path(viser.__file__).parent / "client" / "build" / "index.html"
TrialId = Annotated[int, PathParam(ge=1)]
# A websocket close code of the application range: the sign-in or origin was refused.
REFUSED = 4403
RECHECK_S = 5.0  # how often an open view checks that its sign-in still holds


def _token(headers: Headers, cookies: dict[str, str]) -> tuple[str | None, bool]:
    """The caller's token, and whether it came from the browser's cookie."""
    auth = headers.get("authorization", "")
    if auth.lower().startswith("bearer "):
        return auth[7:].strip(), False
    return cookies.get(SESSION_COOKIE), True


_PAGE = """<!doctype html><html lang="en"><head><meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1"><title>DoG-BO: 3-D view</title>
<style>body{{font:15px/1.5 system-ui,sans-serif;margin:1.5rem;color:#222}}</style></head>
<body><p>{message}</p></body></html>"""


@router.get(VIEWER_PATH, response_model=None)
def scene_page(trial_id: TrialId, source: ReplaySource, request: Request) -> Response:
    token, _ = _token(request.headers, request.cookies)
    with request.app.state.db.session(write=False) as session:
        try:
            authorize(session, token, "read")
            replay_of(session, trial_id, source)
        except ServiceError as exc:
            message = exc.message if exc.http_status != 401 else (
                "Sign in first: open the sign-in link that 'dogbo serve' or 'dogbo login-url' printed, then this view.")
            return HTMLResponse(_PAGE.format(message=html.escape(message)), status_code=exc.http_status)
    return FileResponse(VISER_PAGE, headers={"Cache-Control": "no-cache"})


@router.websocket(VIEWER_PATH)
async def scene_socket(websocket: WebSocket, trial_id: TrialId, source: ReplaySource) -> None:
    token, from_cookie = _token(websocket.headers, websocket.cookies)
    if (refusal := _refusal(websocket, token)) is not None:
        await websocket.close(REFUSED, refusal)
        return
    # A page on another site must not open the view with this browser's cookie (cross-site websocket).
    sent = websocket.headers.get("origin")
    if from_cookie and (not sent or urlsplit(sent).netloc != websocket.headers.get("host")):
        await websocket.close(REFUSED, "the 3-D view opens from this server's own pages")
        return
    scenes = await anyio.to_thread.run_sync(websocket.app.state.viewer.get)
    protocols = [Subprotocol(p) for p in websocket.scope.get("subprotocols", [])]
    upstream_url = f"ws://127.0.0.1:{scenes.port}/trials/{trial_id}/{source}"
    async with connect(upstream_url, subprotocols=protocols or None, max_size=None, compression=None,
                       open_timeout=20) as upstream:
        await websocket.accept(subprotocol=upstream.subprotocol)
        await _relay(websocket, upstream, lambda: _refusal(websocket, token))


def _refusal(websocket: WebSocket, token: str | None) -> str | None:
    """Why this token may not watch (a close reason, within a websocket's 123 bytes), or None."""
    with websocket.app.state.db.session(write=False) as session:
        try:
            authorize(session, token, "read")
        except ServiceError as exc:
            return exc.message[:120]
    return None


async def _relay(browser: WebSocket, upstream: ClientConnection, refusal: Callable[[], str | None]) -> None:
    """Messages both ways until either side closes, or until the sign-in ends (signed out, revoked, lapsed:
    ``refusal`` is asked again every RECHECK_S); then both are closed."""

    async def signed_in() -> None:
        while True:
            await asyncio.sleep(RECHECK_S)
            if (reason := refusal()) is not None:
                with contextlib.suppress(RuntimeError, WebSocketDisconnect):
                    await browser.close(REFUSED, reason)
                return

    async def to_viser() -> None:
        try:
            while True:
                message = await browser.receive()
                if message["type"] == "websocket.disconnect":
                    return
                data = message.get("bytes")
                await upstream.send(data if data is not None else message.get("text", ""))
        except (WebSocketDisconnect, websockets.ConnectionClosed):
            return

    async def to_browser() -> None:
        try:
            async for data in upstream:
                if isinstance(data, bytes):
                    await browser.send_bytes(data)
                else:
                    await browser.send_text(data)
        except (WebSocketDisconnect, websockets.ConnectionClosed, RuntimeError):
            return  # RuntimeError: the browser's side closed while a message was on its way

    tasks = [asyncio.create_task(to_viser()), asyncio.create_task(to_browser()), asyncio.create_task(signed_in())]
    _, pending = await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
    for task in pending:
        task.cancel()
    await upstream.close()
    # The browser's side may be closed already (a closed tab: WebSocketDisconnect, which printed a traceback a tab).
    with contextlib.suppress(RuntimeError, WebSocketDisconnect):
        await browser.close()
