"""Limits of what one request may cost: the request-body size (a pure ASGI middleware that
checks Content-Length up front and counts streamed bytes, answering 413 with a problem body
either way), the per-key rate and concurrency of compute requests (:class:`ComputeLimiter`,
429) and the budget of a synchronous placement."""

from __future__ import annotations

import json
import math
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

from starlette.exceptions import HTTPException

#: GA fitness evaluations one synchronous placement may run: population × (generations + 1) ×
#: variants; about 2 s of one core on the example part at the slowest cup counts (1 M ran 19.7 s;
#: ``bench/bench_limits.py``, docs/benchmarks.md § Compute limits). The default request,
#: 80 × 151 × 4 = 48 320, is within it. A larger search is a dimensioning job, which runs on the
#: Dask workers.
MAX_SYNC_GA_EVALUATIONS = 100_000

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


class LimitExceeded(Exception):
    """A compute request over its key's rate or concurrency limit (answered 429)."""

    def __init__(self, detail: str, error: dict[str, Any], retry_after_s: int) -> None:
        super().__init__(detail)
        self.detail, self.error, self.retry_after_s = detail, error, retry_after_s


@dataclass
class _KeyState:
    tokens: float
    refilled_at: float
    running: int = 0


@dataclass
class ComputeLimiter:
    """Per-key token bucket and concurrency count, in process (one API process: README).

    A key's bucket holds up to ``rate_per_min`` tokens (a minute's worth, so a burst of that
    many is accepted) and refills at ``rate_per_min / 60`` tokens a second; each compute request
    takes one. At most ``concurrency`` requests of one key run at once; one more is refused at
    once (429), never queued: a queued request would still hold a connection and a thread. Keys
    are the service's own (bounded), and ``None`` stands for every keyless caller together.
    """

    rate_per_min: int
    concurrency: int
    clock: Callable[[], float] = time.monotonic
    _states: dict[str | None, _KeyState] = field(default_factory=dict)
    _lock: threading.Lock = field(default_factory=threading.Lock)

    def _state(self, key: str | None, now: float) -> _KeyState:
        state = self._states.get(key)
        if state is None:
            state = self._states[key] = _KeyState(tokens=float(self.rate_per_min), refilled_at=now)
        state.tokens = min(float(self.rate_per_min), state.tokens + (now - state.refilled_at) * self.rate_per_min / 60.0)
        state.refilled_at = now
        return state

    def acquire(self, key: str | None) -> None:
        """Take a token and a slot of ``key``, or raise :class:`LimitExceeded` taking neither."""
        with self._lock:
            state = self._state(key, self.clock())
            if state.running >= self.concurrency:
                raise LimitExceeded(
                    f"{state.running} compute request(s) of this key are running, the limit is {self.concurrency} "
                    "at once (GRIPDB_COMPUTE_CONCURRENCY); retry when one has finished",
                    {"field": "X-API-Key", "problem": "concurrency limit", "value": state.running + 1,
                     "limit": {"concurrent_requests": self.concurrency}}, retry_after_s=1)
            if state.tokens < 1.0:
                wait_s = math.ceil((1.0 - state.tokens) * 60.0 / self.rate_per_min)
                raise LimitExceeded(
                    f"more than {self.rate_per_min} compute requests a minute with this key "
                    f"(GRIPDB_COMPUTE_RATE_PER_MIN); retry in {wait_s} s",
                    {"field": "X-API-Key", "problem": "rate limit", "retry_after_s": wait_s,
                     "limit": {"requests_per_minute": self.rate_per_min}}, retry_after_s=wait_s)
            state.tokens -= 1.0
            state.running += 1

    def release(self, key: str | None) -> None:
        with self._lock:
            self._states[key].running -= 1

    @contextmanager
    def slot(self, key: str | None) -> Iterator[None]:
        """Hold one of ``key``'s compute slots for the duration of the block."""
        self.acquire(key)
        try:
            yield
        finally:
            self.release(key)
