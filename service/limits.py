"""Request-body size limit as a pure ASGI middleware: checks Content-Length up front and
counts streamed bytes, answering 413 with a problem body either way."""

from __future__ import annotations

import json

from starlette.exceptions import HTTPException

UPLOAD_SUFFIXES = (":import",)
UPLOAD_PATHS = ("/v1/parts",)


class _TooLarge(HTTPException):
    """Raised from ``receive`` once the streamed body passes the limit. An HTTPException, so
    FastAPI's body reader re-raises it and the problem handler answers 413 (any other exception
    there becomes a 400 "error parsing the body")."""

    def __init__(self, limit: int) -> None:
        super().__init__(413, f"the request body exceeds the limit of {limit} bytes")


class BodySizeLimit:
    def __init__(self, app, default_limit: int, upload_limit: int) -> None:
        self.app = app
        self.default_limit = default_limit
        self.upload_limit = upload_limit

    def limit_for(self, path: str) -> int:
        if path.endswith(UPLOAD_SUFFIXES) or path.rstrip("/") in UPLOAD_PATHS:
            return self.upload_limit
        return self.default_limit

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        limit = self.limit_for(scope.get("path", ""))
        for name, value in scope.get("headers", []):
            if name == b"content-length":
                try:
                    declared = int(value)
                except ValueError:
                    declared = 0
                if declared > limit:
                    await self._reject(send, limit, declared)
                    return
        received = 0
        response_started = False

        async def limited_receive():
            nonlocal received
            message = await receive()
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > limit:
                    raise _TooLarge(limit)
            return message

        async def tracking_send(message):
            nonlocal response_started
            if message["type"] == "http.response.start":
                response_started = True
            await send(message)

        try:
            await self.app(scope, limited_receive, tracking_send)
        except _TooLarge:
            if not response_started:
                await self._reject(send, limit, received)

    @staticmethod
    async def _reject(send, limit: int, size: int) -> None:
        body = json.dumps({"type": "https://gripdb.dev/problems/payload-too-large", "title": "Payload too large",
                           "status": 413, "detail": f"the request body exceeds the limit of {limit} bytes",
                           "errors": [{"field": "body", "value": size, "limit": {"max_bytes": limit}}]}).encode()
        await send({"type": "http.response.start", "status": 413,
                    "headers": [(b"content-type", b"application/problem+json"),
                                (b"content-length", str(len(body)).encode())]})
        await send({"type": "http.response.body", "body": body})
