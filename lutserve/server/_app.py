"""The HTTP app factory: a thin FastAPI shell over :class:`lutserve.Policy`.

:func:`create_app` puts the policy on ``app.state`` (loaded once in the
lifespan; no module globals), the endpoints of :mod:`lutserve.server._routes`, the
body-size limit of :mod:`lutserve.server._middleware` and an OpenAPI schema that
documents the request models of :mod:`lutserve.server._models`.
"""

from __future__ import annotations

import gc
import os
import signal
import time
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.openapi.utils import get_openapi
from fastapi.responses import JSONResponse

from lutgen import InputError, __version__

from ..policy._policy import TIME_SHIFT_CHOICES, LiveMode, Policy, _check_live, _check_time_shift
from ._metrics import Metrics, Observe, access_logger
from ._middleware import REQUEST_TIMEOUT, BodyLimit, check_timeout
from ._models import MAX_BATCH, BatchRequest, QueryRequest, error_list
from ._page import SimulateRequest, add_page
from ._reload import ServedTable, install_sighup, remove_sighup
from ._routes import build_router
from ._simpool import LimitError, SimulateLimits, SimulationPool, parse_simulate

__all__ = ["MAX_BATCH", "MAX_BODY_BYTES", "app_from_env", "create_app", "limits_to_env",
           "read_token"]

#: Largest request body by default [bytes]; larger ones get 413.
MAX_BODY_BYTES = 8 * 1024 * 1024


def create_app(table: str | Path | None = None, *, live: LiveMode = "sequential",
               policy: Policy | None = None, max_batch: int = MAX_BATCH,
               max_body_bytes: int = MAX_BODY_BYTES, token: str | None = None,
               access_log: bool = False, metrics: bool = True,
               time_shift: bool | None = None, simulate: SimulateLimits | None = None,
               request_timeout: float = REQUEST_TIMEOUT) -> FastAPI:
    """Build the HTTP app over a table (opened in the lifespan) or a policy.

    Parameters
    ----------
    table : path, optional
        The table to serve; opened once at start-up with ``live``.
    live : {"sequential", "holistic", None}
        The policy's live mode (with ``table``).
    policy : Policy, optional
        An already opened policy (instead of ``table``).
    max_batch : int
        Most states in one batch request (1 to ``MAX_BATCH``).
    max_body_bytes : int
        Largest request body; larger ones get 413.
    token : str, optional
        With a token, ``/v1/*`` and ``/metrics`` answer only requests with
        ``Authorization: Bearer <token>`` (401 otherwise); ``/healthz`` and
        ``/readyz`` stay open; ``POST /v1/admin/reload`` exists.
    access_log : bool
        One JSON line per request on stdout (request id, method, path,
        status, duration, client).
    metrics : bool
        Serve ``/metrics`` and count requests and plans (default); False:
        no ``/metrics`` (404) and no counting.
    time_shift : bool or None
        The policy's ``time_shift`` (with ``table``; :class:`Policy`): None
        is the table's default.
    simulate : SimulateLimits, optional
        How ``POST /v1/simulate`` runs: worker processes (0: off), queue,
        per-client limit, time limit (default: :class:`SimulateLimits`()).
        The workers open the served table from its path.
    request_timeout : float
        Seconds a request's body may take to arrive, from when its headers
        did; later, 408 and the connection closes (``lutserve serve``
        bounds the headers the same way).

    Raises
    ------
    lutgen.InputError
        Both or neither of ``table`` and ``policy``, a bad limit, live mode,
        token or flag (checked here, not at start-up).
    """
    if (table is None) == (policy is None):
        raise InputError("give exactly one of table and policy")
    if isinstance(max_batch, bool) or not isinstance(max_batch, int) or \
            not 1 <= max_batch <= MAX_BATCH:
        raise InputError(f"max_batch must be an integer in 1..{MAX_BATCH}, got {max_batch!r}")
    if isinstance(max_body_bytes, bool) or not isinstance(max_body_bytes, int) or \
            max_body_bytes < 1:
        raise InputError(f"max_body_bytes must be an integer >= 1, got {max_body_bytes!r}")
    if token is not None:
        _check_token(token)
    for name, flag in (("access_log", access_log), ("metrics", metrics)):
        if not isinstance(flag, bool):
            raise InputError(f"{name} must be True or False, got {flag!r}")
    _check_live(live)
    _check_time_shift(time_shift)
    if simulate is None:
        simulate = SimulateLimits()
    elif not isinstance(simulate, SimulateLimits):
        raise InputError(f"simulate must be a SimulateLimits, got {simulate!r}")
    check_timeout(request_timeout)

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        t0 = time.perf_counter()
        if policy is not None:
            app.state.policy = policy
        else:
            assert table is not None
            app.state.policy = Policy.open(table, live=live, time_shift=time_shift)
        served = ServedTable(path=str(app.state.policy.table.path), live=app.state.policy.live,
                             time_shift=time_shift if policy is None else policy.time_shift)
        served.loaded(app.state.policy, time.perf_counter() - t0)
        app.state.served = served
        if registry is not None:
            registry.loaded(served.table_hash, served.load_seconds, served.loaded_at)
        hup = install_sighup(app)  # SIGHUP re-opens the table (lutserve.server._reload)
        # Everything alive now (modules, the table) lives as long as the
        # server: moved out of the collector's view, a full collection no
        # longer walks it, which cut the tail latency of batch requests.
        gc.collect()
        gc.freeze()
        yield
        if hup:
            remove_sighup()
        pool.close()
        app.state.policy = None

    app = FastAPI(
        title="lutserve",
        summary="Step timing and foot placement for dynamic walking, from a policy table",
        description="Answers (T_s0, T_s1, p) for a CoM state: interpolated from the table "
        "where that is safe, solved live near the critical line x = -T_c xdot, the foothold "
        "bound edges, flagged cells, out of the grid, and where t_elapsed forbids the table's "
        f"T_s0. Batches hold at most {max_batch} states; bodies at most {max_body_bytes} bytes.",
        version=__version__,
        lifespan=lifespan,
        # served from local files by lutserve.server._page: they work offline
        docs_url=None,
        redoc_url=None,
    )
    app.state.policy = None
    app.state.max_batch = max_batch
    app.state.metrics = registry = Metrics() if metrics else None
    app.state.token_on = token is not None
    app.state.sim_pool = pool = SimulationPool(
        simulate, observe=registry.simulation if registry is not None else None)

    @app.exception_handler(RequestValidationError)
    async def _invalid(request: Request, exc: RequestValidationError) -> JSONResponse:
        return JSONResponse(status_code=422, content={"detail": error_list(exc)})

    app.include_router(build_router(max_batch=max_batch, max_body_bytes=max_body_bytes,
                                    admin=token is not None, metrics=metrics))
    add_page(app)

    def openapi() -> dict[str, Any]:
        if app.openapi_schema is None:
            spec = get_openapi(title=app.title, version=app.version, summary=app.summary,
                               description=app.description, routes=app.routes)
            schemas = spec.setdefault("components", {}).setdefault("schemas", {})
            for model in (QueryRequest, BatchRequest, SimulateRequest):
                schema = model.model_json_schema(ref_template="#/components/schemas/{model}")
                schemas.update(schema.pop("$defs", {}))
                schemas[model.__name__] = schema
            app.openapi_schema = spec
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]
    app.add_middleware(BodyLimit, limit=max_body_bytes, timeout=request_timeout)
    # the outermost: every response gets its id and is counted, 401s too,
    # and the token is checked before a body is read
    app.add_middleware(Observe, metrics=registry, log=access_logger() if access_log else None,
                       token=token)
    return app


# Fewest characters of a token (a guessable one protects nothing).
MIN_TOKEN_CHARS = 16


def _check_token(token: object) -> None:
    if not isinstance(token, str) or len(token) < MIN_TOKEN_CHARS or \
            any(c.isspace() or not c.isprintable() for c in token):
        raise InputError(f"the token must be at least {MIN_TOKEN_CHARS} printable characters "
                         "without spaces (e.g. from 'python -c \"import secrets; "
                         "print(secrets.token_urlsafe(32))\"')")


def read_token(path: str | Path) -> str:
    """The token in a file (surrounding whitespace stripped): an
    :class:`lutgen.InputError` that names the file, never the token, if it
    is missing, unreadable, or not a usable token."""
    try:
        token = Path(path).read_text().strip()
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read the token file {path}: "
                         f"{getattr(exc, 'strerror', None) or exc}") from None
    try:
        _check_token(token)
    except InputError as exc:
        raise InputError(f"token file {path}: {exc}") from None
    return token


def app_from_env() -> FastAPI:
    """Factory for ``uvicorn --factory`` (several workers): the table, live
    mode and time shift come from ``LUTSERVE_TABLE``, ``LUTSERVE_LIVE`` and
    ``LUTSERVE_TIME_SHIFT`` (``default``, ``on`` or ``off``), the token from
    the file ``LUTSERVE_TOKEN_FILE`` or else ``LUTSERVE_TOKEN``, the
    simulations' limits from ``LUTSERVE_SIMULATE`` (``off``, ``on`` or N),
    ``LUTSERVE_SIMULATE_PER_CLIENT``, ``LUTSERVE_SIMULATE_QUEUE`` and
    ``LUTSERVE_SIMULATE_TIME_LIMIT``, the body deadline from
    ``LUTSERVE_REQUEST_TIMEOUT`` [s] (:func:`limits_to_env` writes them)."""
    live_env = os.environ.get("LUTSERVE_LIVE", "sequential")
    live: LiveMode = None if live_env == "none" else live_env  # type: ignore[assignment]
    shift_env = os.environ.get("LUTSERVE_TIME_SHIFT", "default")
    if shift_env not in TIME_SHIFT_CHOICES:
        raise InputError(f"LUTSERVE_TIME_SHIFT must be one of {', '.join(TIME_SHIFT_CHOICES)}, "
                         f"got {shift_env!r}")
    app = create_app(os.environ["LUTSERVE_TABLE"], live=live, token=token_from_env(),
                     time_shift=TIME_SHIFT_CHOICES[shift_env],
                     access_log=os.environ.get("LUTSERVE_ACCESS_LOG") == "1",
                     metrics=os.environ.get("LUTSERVE_METRICS", "1") == "1",
                     simulate=_limits_from_env(),
                     request_timeout=check_timeout(
                         _env_number("LUTSERVE_REQUEST_TIMEOUT", REQUEST_TIMEOUT),
                         "LUTSERVE_REQUEST_TIMEOUT"))
    # a SIGHUP before the lifespan installs the reload handler must neither
    # kill a starting worker (the default action) nor be lost: noted, and
    # the lifespan reloads once it is up
    signal.signal(signal.SIGHUP, lambda *_: setattr(app.state, "hup_pending", True))
    return app


#: The environment variable of each SimulateLimits field app_from_env reads.
_LIMIT_ENV = {"workers": "LUTSERVE_SIMULATE", "per_client": "LUTSERVE_SIMULATE_PER_CLIENT",
              "queue": "LUTSERVE_SIMULATE_QUEUE", "time_limit": "LUTSERVE_SIMULATE_TIME_LIMIT"}


def limits_to_env(limits: SimulateLimits, request_timeout: float) -> dict[str, str]:
    """The environment that gives :func:`app_from_env` these limits."""
    return {_LIMIT_ENV["workers"]: str(limits.workers) if limits.enabled else "off",
            _LIMIT_ENV["per_client"]: str(limits.per_client),
            _LIMIT_ENV["queue"]: str(limits.queue),
            _LIMIT_ENV["time_limit"]: repr(limits.time_limit),
            "LUTSERVE_REQUEST_TIMEOUT": repr(request_timeout)}


def _env_number(name: str, default: float) -> float:
    raw = os.environ.get(name)
    if raw is None:
        return default
    try:
        return float(raw)
    except ValueError:
        raise InputError(f"{name} must be a number of seconds, got {raw!r}") from None


def _env_int(name: str) -> int | None:
    raw = os.environ.get(name)
    if raw is None:
        return None
    if not raw.strip().isdigit():
        raise InputError(f"{name} must be a whole number, got {raw!r}")
    return int(raw)


def _limits_from_env() -> SimulateLimits:
    kw: dict[str, Any] = {}
    raw = os.environ.get("LUTSERVE_SIMULATE")
    if raw is not None:
        try:
            kw["workers"] = parse_simulate(raw)
        except InputError as exc:
            raise InputError(f"LUTSERVE_SIMULATE: {exc}") from None
    for key in ("per_client", "queue"):
        v = _env_int(_LIMIT_ENV[key])
        if v is not None:
            kw[key] = v
    if _LIMIT_ENV["time_limit"] in os.environ:
        kw["time_limit"] = _env_number(_LIMIT_ENV["time_limit"], 0.0)
    try:
        return SimulateLimits(**kw)
    except LimitError as exc:
        raise InputError(f"{_LIMIT_ENV.get(exc.field, 'LUTSERVE_SIMULATE')}: {exc}") from None


def token_from_env() -> str | None:
    """The token of ``LUTSERVE_TOKEN_FILE`` (a path) or ``LUTSERVE_TOKEN``, or None."""
    path = os.environ.get("LUTSERVE_TOKEN_FILE")
    if path:
        return read_token(path)
    token = os.environ.get("LUTSERVE_TOKEN")
    if token is None:
        return None
    try:
        _check_token(token.strip())
    except InputError as exc:
        raise InputError(f"LUTSERVE_TOKEN: {exc}") from None
    return token.strip()
