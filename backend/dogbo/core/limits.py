"""Request bodies are capped before anything parses them: by Content-Length when one is sent, and by
counting the bytes as they stream in otherwise, so a 200 MB upload is refused after at most its cap and a
huge JSON body is never read whole."""

from __future__ import annotations

import json
from typing import Any

from starlette.types import ASGIApp, Message, Receive, Scope, Send

MAX_JSON_BYTES = 1024 * 1024
# A robot log's cap, every format alike (``trials.robot_logs.MAX_BYTES``, ``check_size``).
MAX_LOG_BYTES = 64 * 1024 * 1024
# A robot log and its replay frames (30 s at 100 Hz is about 1 MB of JSON) with room to spare.
MAX_UPLOAD_BYTES = MAX_LOG_BYTES + 16 * 1024 * 1024


class BodyLimit:
    """ASGI middleware: 413 for a body over its kind's cap (multipart uploads, anything else)."""

    def __init__(self, app: ASGIApp, json_limit: int = MAX_JSON_BYTES, upload_limit: int = MAX_UPLOAD_BYTES) -> None:
        self.app = app
        self.json_limit = json_limit
        self.upload_limit = upload_limit

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        headers = dict(scope["headers"])
        upload = headers.get(b"content-type", b"").startswith(b"multipart/")
        limit = self.upload_limit if upload else self.json_limit
        what = "an upload (robot log and replay)" if upload else "a request body"
        declared = headers.get(b"content-length")
        if declared is not None and (not declared.isdigit() or int(declared) > limit):
            await _refuse(send, 413 if declared.isdigit() else 400,
                          f"{what} may be at most {limit} bytes; this one declares {declared.decode(errors='replace')}")
            return
        received = 0
        refused = False

        async def counted() -> Message:
            # Past the cap: answer 413 at once and tell the app the client left, so that it stops reading
            # (an exception here would be turned into a 400 by the body parser).
            nonlocal received, refused
            if refused:
                return {"type": "http.disconnect"}
            message = await receive()
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > limit:
                    refused = True
                    await _refuse(send, 413, f"{what} may be at most {limit} bytes; this one sent more")
                    return {"type": "http.disconnect"}
            return message

        async def guarded(message: Message) -> None:
            if not refused:  # after a 413, whatever the app answers is dropped
                await send(message)

        await self.app(scope, counted, guarded)


async def _refuse(send: Send, status: int, message: str) -> None:
    body = json.dumps({"error": message}).encode()
    headers: list[Any] = [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode()),
                          (b"connection", b"close")]
    await send({"type": "http.response.start", "status": status, "headers": headers})
    await send({"type": "http.response.body", "body": body})
