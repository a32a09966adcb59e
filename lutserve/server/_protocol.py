"""The connection guards of ``lutserve serve``: uvicorn's httptools
protocol with a deadline on a request's headers and a cap on open
connections.

uvicorn times out idle keep-alive connections but not a request that has
begun: 1,000 connections holding half a request each stayed open past 60 s,
a file descriptor apiece for as long as the client liked. Here

- a request's headers must arrive within ``request_timeout`` of its first
  byte (of the connection, for its first request); else the server answers
  408 and closes (or just closes a connection that sent nothing). Its body
  has the same deadline from the headers, in
  :class:`lutserve.server._middleware.BodyLimit`, so that the 408 goes
  through the app's metrics and log;
- past ``max_connections`` open connections in the worker, a new one gets
  503 with ``Retry-After`` and is closed at once, before it can hold a
  descriptor.

The limits travel on uvicorn's ``Config`` as ``lutserve_guard`` (so that
``--workers N`` hands them to every worker); without it, the defaults.
"""

from __future__ import annotations

import asyncio
import resource
from dataclasses import dataclass, field
from typing import Any

from uvicorn.protocols.http.httptools_impl import HttpToolsProtocol

from ._middleware import REQUEST_TIMEOUT

__all__ = ["ConnectionGuard", "GuardedHttp", "default_max_connections", "guard_config"]


def default_max_connections() -> int:
    """4,096, or fewer when the process may open fewer files (its soft
    ``RLIMIT_NOFILE`` less 128 for the table, the logs and the workers'
    pipes)."""
    soft, _ = resource.getrlimit(resource.RLIMIT_NOFILE)
    if soft == resource.RLIM_INFINITY:
        return 4096
    return max(16, min(4096, soft - 128))


@dataclass(frozen=True)
class ConnectionGuard:
    """``request_timeout`` [s] for a request's headers; ``max_connections``
    open at once per worker."""

    request_timeout: float = REQUEST_TIMEOUT
    max_connections: int = field(default_factory=default_max_connections)


def _response(status: bytes, detail: bytes, extra: bytes = b"") -> bytes:
    body = b'{"detail":"' + detail + b'"}'
    return (b"HTTP/1.1 " + status + b"\r\ncontent-type: application/json\r\n"
            b"content-length: " + str(len(body)).encode() + b"\r\n" + extra +
            b"connection: close\r\n\r\n" + body)


_TIMEOUT = _response(b"408 Request Timeout",
                     b"the request did not arrive within the server's request timeout")
_FULL = _response(b"503 Service Unavailable",
                  b"too many open connections; try again", b"retry-after: 1\r\n")


class GuardedHttp(HttpToolsProtocol):
    """uvicorn's httptools protocol with :class:`ConnectionGuard`'s limits
    (see the module's doc)."""

    def __init__(self, config: Any, server_state: Any, app_state: dict[str, Any],
                 _loop: asyncio.AbstractEventLoop | None = None) -> None:
        super().__init__(config, server_state, app_state, _loop)
        guard = getattr(config, "lutserve_guard", None) or ConnectionGuard()
        self._timeout = guard.request_timeout
        self._cap = guard.max_connections
        self._deadline: asyncio.TimerHandle | None = None
        self._began = False  # a byte of the current request has arrived

    def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
        super().connection_made(transport)
        if len(self.connections) > self._cap:
            transport.write(_FULL)
            transport.close()
            return
        self._arm()

    def connection_lost(self, exc: Exception | None) -> None:
        self._disarm()
        super().connection_lost(exc)

    def on_message_begin(self) -> None:
        super().on_message_begin()
        self._began = True
        if self._deadline is None:  # a keep-alive connection's next request
            self._arm()

    def on_headers_complete(self) -> None:
        # the body's deadline is BodyLimit's, in the app, from here
        self._disarm()
        self._began = False
        super().on_headers_complete()

    def _arm(self) -> None:
        self._disarm()
        self._deadline = self.loop.call_later(self._timeout, self._expired)

    def _disarm(self) -> None:
        if self._deadline is not None:
            self._deadline.cancel()
            self._deadline = None

    def _expired(self) -> None:
        self._deadline = None
        if self.transport.is_closing():
            return
        if self._began:
            self.transport.write(_TIMEOUT)
        self.transport.close()


def guard_config(config: Any, guard: ConnectionGuard) -> Any:
    """``config`` (a uvicorn ``Config``) serving with :class:`GuardedHttp`
    and ``guard``."""
    config.http = "lutserve.server._protocol:GuardedHttp"
    config.lutserve_guard = guard
    return config

