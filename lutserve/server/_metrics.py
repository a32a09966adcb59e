"""Prometheus metrics, request ids and the access log of the HTTP service.

``/metrics`` answers in the Prometheus text format (prometheus-client):
requests by method, path and status, their latency, plans by source and
reason (the live share is what an operator watches), the served table's
hash and load time, reloads by result, and the simulations: queued,
running, their run time and their results (refusals among them). With several workers
(``--workers N``) every worker writes its numbers to files in
``PROMETHEUS_MULTIPROC_DIR`` (the CLI makes a fresh one) and ``/metrics``
sums them over the workers, whichever worker answers.
"""

from __future__ import annotations

import hmac
import itertools
import logging
import os
import re
import sys
import time
from collections.abc import Awaitable, Callable, MutableMapping
from typing import Any

import numpy as np
import orjson
from prometheus_client import (
    CONTENT_TYPE_LATEST,
    CollectorRegistry,
    Counter,
    Gauge,
    Histogram,
    generate_latest,
    multiprocess,
)

from ..policy._interp import REASON_CODES, SOURCE_CODES

__all__ = ["CONTENT_TYPE_LATEST", "PROTECTED_PREFIXES", "Metrics", "Observe", "access_logger"]

# Paths that get their own label; anything else (a 404 scan) is "other", so
# that strangers cannot grow the label set.
PATHS = ("/", "/healthz", "/readyz", "/metrics", "/v1/table", "/v1/query", "/v1/query/batch",
         "/v1/simulate", "/v1/admin/reload", "/docs", "/redoc", "/openapi.json")
_BUCKETS = (0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 10.0)
# a client's X-Request-ID is kept when it is this tame, replaced otherwise
_REQUEST_ID = re.compile(rb"^[A-Za-z0-9._:-]{1,128}$")


class Metrics:
    """The service's metrics, on their own registry (several apps in one
    process do not collide), or in multiprocess mode when
    ``PROMETHEUS_MULTIPROC_DIR`` is set."""

    def __init__(self) -> None:
        self.multiprocess = bool(os.environ.get("PROMETHEUS_MULTIPROC_DIR"))
        reg = None if self.multiprocess else CollectorRegistry()
        self.requests = Counter("lutserve_requests", "HTTP requests by method, path and status",
                                ["method", "path", "status"], registry=reg)
        self.latency = Histogram("lutserve_request_duration_seconds",
                                 "time from the request to the end of the response [s]",
                                 ["path"], buckets=_BUCKETS, registry=reg)
        self.plans = Counter("lutserve_plans", "plans answered, by source (table, live) and "
                             "reason (why live; empty for table answers)",
                             ["source", "reason"], registry=reg)
        self.reloads = Counter("lutserve_reloads", "table reloads by result (ok: swapped in; "
                               "failed: the old table kept)", ["result"], registry=reg)
        self.table_info = Gauge("lutserve_table_info", "1 for the table being served "
                                "(label table_hash), 0 for one served before",
                                ["table_hash"], registry=reg, multiprocess_mode="liveall")
        self.load_seconds = Gauge("lutserve_table_load_seconds", "how long opening the served "
                                  "table took [s]", registry=reg, multiprocess_mode="liveall")
        self.loaded_at = Gauge("lutserve_table_loaded_timestamp_seconds", "when the served "
                               "table was loaded (Unix time) [s]", registry=reg,
                               multiprocess_mode="liveall")
        self.sim_queued = Gauge("lutserve_simulations_queued", "simulations waiting for a "
                                "worker", registry=reg, multiprocess_mode="livesum")
        self.sim_running = Gauge("lutserve_simulations_running", "simulations running in the "
                                 "workers", registry=reg, multiprocess_mode="livesum")
        self.sim_seconds = Histogram("lutserve_simulation_seconds", "a simulation's run in its "
                                     "worker [s]", buckets=_BUCKETS, registry=reg)
        self.sims = Counter("lutserve_simulations", "simulations by result (ok, invalid, "
                            "failed, timeout; refused: busy, client_limit)", ["result"],
                            registry=reg)
        if self.multiprocess:
            self.registry = CollectorRegistry()
            multiprocess.MultiProcessCollector(self.registry)
        else:
            assert reg is not None
            self.registry = reg
        # label children resolved once: a 1 kHz client pays one increment
        self._by_code = [self.plans.labels(SOURCE_CODES[int(r != 0)], REASON_CODES[r])
                         for r in range(len(REASON_CODES))]
        self._by_name = {(SOURCE_CODES[int(r != 0)], REASON_CODES[r]): c
                         for r, c in enumerate(self._by_code)}
        self._routes: dict[tuple[str, str, int], Any] = {}
        self._latency = {p: self.latency.labels(p) for p in (*PATHS, "other")}

    def render(self) -> bytes:
        return generate_latest(self.registry)

    def plan(self, source: str, reason: str) -> None:
        """One plan answered."""
        self._by_name[(source, reason)].inc()

    def plan_codes(self, reason_code: np.ndarray) -> None:
        """The plans of a batch, by their reason codes (0: a table answer)."""
        counts = np.bincount(reason_code, minlength=len(REASON_CODES))
        for r, k in enumerate(counts.tolist()):
            if k:
                self._by_code[r].inc(k)

    def request(self, method: str, path: str, status: int, seconds: float) -> None:
        key = (method, path, status)
        child = self._routes.get(key)
        if child is None:
            child = self._routes[key] = self.requests.labels(method, path, str(status))
        child.inc()
        self._latency[path].observe(seconds)

    def simulation(self, event: str, value: Any) -> None:
        """An event of the simulation pool (lutserve.server._simpool)."""
        if event == "queued":
            self.sim_queued.set(value)
        elif event == "running":
            self.sim_running.set(value)
        elif event == "seconds":
            self.sim_seconds.observe(value)
        else:
            self.sims.labels(value).inc()

    def loaded(self, table_hash: str | None, load_seconds: float, loaded_at: float,
               old_hash: str | None = None) -> None:
        if old_hash is not None and old_hash != table_hash:
            self.table_info.labels(old_hash).set(0)
        self.table_info.labels(str(table_hash)).set(1)
        self.load_seconds.set(load_seconds)
        self.loaded_at.set(loaded_at)

    def reloaded(self, ok: bool, served: Any, old_hash: str | None = None) -> None:
        self.reloads.labels("ok" if ok else "failed").inc()
        if ok:
            self.loaded(served.table_hash, served.load_seconds, served.loaded_at, old_hash)


def access_logger() -> logging.Logger:
    """The access log: one JSON object per line on stdout."""
    log = logging.getLogger("lutserve.access")
    if not log.handlers:
        h = logging.StreamHandler(sys.stdout)
        h.setFormatter(logging.Formatter("%(message)s"))
        log.addHandler(h)
        log.setLevel(logging.INFO)
        log.propagate = False
    return log


#: Paths that need the bearer token when one is configured; /healthz and
#: /readyz stay open for the orchestrator's probes.
PROTECTED_PREFIXES = ("/v1/", "/metrics")
_UNAUTHORIZED = orjson.dumps({"detail": "missing or wrong bearer token: send 'Authorization: "
                              "Bearer <token>' (the token of the server's --token-file)"})


class Observe:
    """ASGI middleware, outermost: a request id on every response
    (``X-Request-ID``: the client's if it is tame, else a new 32-digit hex
    id); with ``token``, requests to :data:`PROTECTED_PREFIXES` need
    ``Authorization: Bearer <token>``, else 401 (compared in constant time,
    never logged or echoed); the request and latency metrics; and with
    ``log`` one JSON line per request. One layer for all of it: each ASGI
    layer costs every request."""

    def __init__(self, app: Any, metrics: Metrics | None,
                 log: logging.Logger | None = None, token: str | None = None) -> None:
        self.app = app
        self.metrics = metrics
        self.log = log
        self._token = None if token is None else token.encode()
        # ids unique per server run: a random prefix and a counter (a fifth
        # of uuid4's cost on every request)
        self._prefix = os.urandom(8).hex()
        self._count = itertools.count()

    async def __call__(self, scope: MutableMapping[str, Any],
                       receive: Callable[[], Awaitable[MutableMapping[str, Any]]],
                       send: Callable[[MutableMapping[str, Any]], Awaitable[None]]) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        t0 = time.perf_counter()
        rid = b""
        auth = b""
        for name, value in scope.get("headers", ()):
            if name == b"x-request-id":
                rid = value
            elif name == b"authorization":
                auth = value
        if not _REQUEST_ID.match(rid):
            rid = f"{self._prefix}{next(self._count):016x}".encode()
        # an app that raises is a 500; one that returns without answering
        # saw the client go away: 499, as nginx counts it
        status, started = 500, False

        async def send_with_id(message: MutableMapping[str, Any]) -> None:
            nonlocal status, started
            if message["type"] == "http.response.start":
                status, started = message["status"], True
                message["headers"] = [*message.get("headers", ()), (b"x-request-id", rid)]
            await send(message)

        try:
            if self._token is None or not scope["path"].startswith(PROTECTED_PREFIXES) or \
                    self._authorized(auth):
                await self.app(scope, receive, send_with_id)
                if not started:
                    status = 499
            else:
                await send_with_id({"type": "http.response.start", "status": 401, "headers": [
                    (b"content-type", b"application/json"),
                    (b"www-authenticate", b'Bearer realm="lutserve"'),
                    (b"content-length", str(len(_UNAUTHORIZED)).encode())]})
                await send_with_id({"type": "http.response.body", "body": _UNAUTHORIZED})
        finally:
            seconds = time.perf_counter() - t0
            if self.metrics is not None:
                path = scope["path"] if scope["path"] in PATHS else "other"
                self.metrics.request(scope["method"], path, status, seconds)
            if self.log is not None:
                client = scope.get("client")
                self.log.info(orjson.dumps({
                    "ts": time.strftime("%Y-%m-%dT%H:%M:%S", time.gmtime()) + "Z",
                    "request_id": rid.decode(), "method": scope["method"],
                    "path": scope["path"], "status": status,
                    "duration_ms": round(seconds * 1e3, 3),
                    "client": client[0] if client else None}).decode())

    def _authorized(self, header: bytes) -> bool:
        assert self._token is not None
        scheme, _, cred = header.partition(b" ")
        # compare_digest's time depends on the lengths only, not on where
        # the bytes differ
        return scheme.lower() == b"bearer" and bool(cred.strip()) and \
            hmac.compare_digest(cred.strip(), self._token)
