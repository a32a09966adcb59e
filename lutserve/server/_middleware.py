"""ASGI middleware of the HTTP app."""

from __future__ import annotations

import asyncio
import json
import math
from collections.abc import Awaitable, Callable, MutableMapping
from typing import Any

from lutgen import InputError

__all__ = ["REQUEST_TIMEOUT", "BodyLimit", "check_timeout"]

#: Seconds a request's headers, and then its body, may take to arrive.
REQUEST_TIMEOUT = 10.0
_TIMED_OUT = json.dumps({"detail": "the request body did not arrive within the server's "
                         "request timeout"}).encode()


def check_timeout(value: object, name: str = "request_timeout") -> float:
    """A timeout in seconds, in (0, 3600]."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or \
            not math.isfinite(value) or not 0 < value <= 3600:
        raise InputError(f"{name} must be a number of seconds in (0, 3600], got {value!r}")
    return float(value)

class BodyLimit:
    """ASGI middleware: bodies over ``limit`` bytes get 413 before any
    parsing; a body that has not arrived ``timeout`` seconds after its
    headers gets 408, and the connection closes."""

    def __init__(self, app: Any, limit: int, timeout: float = REQUEST_TIMEOUT) -> None:
        self.app = app
        self.limit = limit
        self.timeout = timeout

    async def __call__(self, scope: MutableMapping[str, Any],
                       receive: Callable[[], Awaitable[MutableMapping[str, Any]]],
                       send: Callable[[MutableMapping[str, Any]], Awaitable[None]]) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        for name, value in scope.get("headers", ()):
            if name == b"content-length":
                try:
                    declared = int(value)
                except ValueError:
                    declared = -1
                if declared > self.limit or declared < 0:
                    await self._reject(send, declared)
                    return
        chunks: list[bytes] = []
        size = 0
        more = True
        try:
            async with asyncio.timeout(self.timeout):
                while more:
                    message = await receive()
                    if message["type"] == "http.disconnect":
                        return
                    body = message.get("body", b"")
                    size += len(body)
                    if size > self.limit:
                        await self._reject(send, size)
                        return
                    chunks.append(body)
                    more = message.get("more_body", False)
        except TimeoutError:
            await send({"type": "http.response.start", "status": 408,
                        "headers": [(b"content-type", b"application/json"),
                                    (b"content-length", str(len(_TIMED_OUT)).encode()),
                                    (b"connection", b"close")]})
            await send({"type": "http.response.body", "body": _TIMED_OUT})
            return
        body = b"".join(chunks)
        sent = False

        async def replay() -> MutableMapping[str, Any]:
            nonlocal sent
            if not sent:
                sent = True
                return {"type": "http.request", "body": body, "more_body": False}
            return await receive()

        await self.app(scope, replay, send)

    async def _reject(self, send: Callable[[MutableMapping[str, Any]], Awaitable[None]],
                      size: int) -> None:
        payload = json.dumps({"detail": f"request body too large: the limit is {self.limit} "
                              "bytes; split the batch"}).encode()
        await send({"type": "http.response.start", "status": 413,
                    "headers": [(b"content-type", b"application/json"),
                                (b"content-length", str(len(payload)).encode())]})
        await send({"type": "http.response.body", "body": payload})
