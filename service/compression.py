"""gzip content coding of responses (RFC 9110 §8.4), when the request's ``Accept-Encoding`` asks.

Starlette's :class:`~starlette.middleware.gzip.GZipMiddleware` compresses with two changes:

- a response carrying an ``ETag`` is sent as it is, never gzip-encoded. The ETags of this service
  (``"v3"`` of a data row, an ejector curve's tag) are strong validators of the row's one JSON
  representation and come back in ``If-Match`` (strong comparison, RFC 9110 §13.1.1). A gzip-encoded
  body is another representation (§8.8.3: a strong ETag names one representation's bytes), so it would
  need a tag of its own (``"v3-gzip"``) that every ``If-Match`` then has to accept as well. Those
  responses are single rows, a few hundred bytes to a few kB, which compression would not shorten much.
- ``Accept-Encoding`` is read by its q-values: ``gzip;q=0`` refuses gzip (the stock middleware
  compressed for any header containing "gzip"), and ``*`` with q > 0 accepts it.

The event stream (``text/event-stream``) and already-compressed images (PNG) are left alone, as by
the stock middleware. Large results are what this is for: a finished example job's JSON shrinks about
thirtyfold (``tests/api/test_big_results.py``).
"""

from __future__ import annotations

from starlette.datastructures import Headers
from starlette.middleware.gzip import GZipMiddleware, GZipResponder, IdentityResponder
from starlette.types import ASGIApp, Message, Receive, Scope, Send

#: zlib's own default level. On the example door's 4.3 MB job result (default pressure grid, 10
#: configurations × 4 ejectors): level 6 gives 139 kB in 36 ms, Starlette's default 9 gives 133 kB in
#: 61 ms, level 1 gives 163 kB in 18 ms (one core of the development machine)
COMPRESS_LEVEL = 6
#: bodies shorter than this are sent as they are (the gzip header and trailer are 18 bytes)
MINIMUM_SIZE = 1000


def accepts_gzip(accept_encoding: str) -> bool:
    """Whether an ``Accept-Encoding`` field value (RFC 9110 §12.5.3) accepts gzip: gzip (or its
    alias x-gzip) listed with q > 0, or not listed and ``*`` with q > 0."""
    listed: dict[str, float] = {}
    for item in accept_encoding.split(","):
        name, *params = [part.strip() for part in item.split(";")]
        if not name:
            continue
        q = 1.0
        for param in params:
            key, _, value = param.partition("=")
            if key.strip().lower() == "q":
                try:
                    q = float(value)
                except ValueError:
                    q = 0.0
        listed[name.lower()] = q
    for name in ("gzip", "x-gzip"):
        if name in listed:
            return listed[name] > 0
    return listed.get("*", 0.0) > 0


class _ETagAwareGZipResponder(GZipResponder):
    """Starlette's responder, passing a response with an ``ETag`` through unencoded."""

    async def send_with_compression(self, message: Message) -> None:
        if message["type"] == "http.response.start" and "etag" in Headers(raw=message.get("headers", [])):
            # handled as an excluded content type: headers and body go out unchanged
            self.content_type_is_excluded = True
            self.initial_message = message
            await self.send(message)
            return
        await super().send_with_compression(message)


class GZip(GZipMiddleware):
    """gzip for responses of at least :data:`MINIMUM_SIZE` bytes when the client accepts it, except
    those with an ``ETag`` (see the module's docstring)."""

    def __init__(self, app: ASGIApp) -> None:
        super().__init__(app, minimum_size=MINIMUM_SIZE, compresslevel=COMPRESS_LEVEL)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        responder: ASGIApp
        if accepts_gzip(Headers(scope=scope).get("Accept-Encoding", "")):
            responder = _ETagAwareGZipResponder(self.app, self.minimum_size, compresslevel=self.compresslevel,
                                                thread_minimum_size=self.thread_minimum_size,
                                                exclude_content_types=self.exclude_content_types)
        else:
            responder = IdentityResponder(self.app, self.minimum_size, exclude_content_types=self.exclude_content_types)
        await responder(scope, receive, send)
