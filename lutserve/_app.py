"""The HTTP endpoint: a thin FastAPI shell over :class:`lutserve.Policy`.

Built by :func:`create_app`; the policy lives on ``app.state``, loaded once
in the lifespan. Every bad request is a 4xx whose body never echoes the
offending input (a NaN echoed back would break the JSON encoder and turn the
422 into a 500).
"""

from __future__ import annotations

import gc
import json
import os
from collections.abc import AsyncIterator, Awaitable, Callable, MutableMapping
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import orjson
from fastapi import Depends, FastAPI, HTTPException, Request
from fastapi.exceptions import RequestValidationError
from fastapi.openapi.utils import get_openapi
from fastapi.responses import JSONResponse, Response
from pydantic import BaseModel, ConfigDict, Field, ValidationError
from starlette.concurrency import run_in_threadpool

from ._policy import LiveMode, Policy, _check_live

__all__ = ["create_app", "MAX_BATCH", "MAX_BODY_BYTES"]

MAX_BATCH = 100_000
MAX_BODY_BYTES = 8 * 1024 * 1024

FiniteFloat = Annotated[float, Field(strict=True, allow_inf_nan=False)]
NonNegFloat = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0.0)]


class QueryRequest(BaseModel):
    """One CoM state."""

    model_config = ConfigDict(extra="forbid")
    x: FiniteFloat = Field(description="CoM position relative to the stance foot [m]")
    xdot: FiniteFloat = Field(description="CoM velocity [m/s]")
    t_elapsed: NonNegFloat | None = Field(
        default=None, description="time already spent in the current step [s]; null: the "
        "table's own bound T_s0 >= 0")


class QueryResponse(BaseModel):
    """The policy's plan, the same numbers as ``Policy.query``."""

    T_s0: float = Field(description="remaining duration of the current step [s]")
    T_s1: float = Field(description="duration of the next step [s]")
    p: float = Field(description="next foothold relative to the CoM at touchdown [m]")
    source: str = Field(description='"table" (interpolated) or "live" (solved for this query)')
    reason: str = Field(description='why it went live: "out_of_domain", "critical_line", '
                        '"foothold_bound", "flagged_cell", "elapsed_bound"; "" for table answers')


class BatchRequest(BaseModel):
    """Many CoM states."""

    model_config = ConfigDict(extra="forbid")
    states: list[tuple[FiniteFloat, FiniteFloat]] = Field(
        min_length=1, max_length=MAX_BATCH,
        description=f"[[x, xdot], ...], 1 to {MAX_BATCH} states [m, m/s]")
    t_elapsed: NonNegFloat | list[NonNegFloat] | None = Field(
        default=None, description="null, one number for all states, or one per state [s]")


class BatchResponse(BaseModel):
    """Arrays of the same length as ``states``."""

    T_s0: list[float]
    T_s1: list[float]
    p: list[float]
    source: list[str]
    reason: list[str]


def _errors(exc: RequestValidationError | ValidationError) -> list[dict[str, Any]]:
    # loc, msg and type only: never the input (it may be NaN or huge)
    out = []
    for e in list(exc.errors())[:20]:
        out.append({"loc": [str(v) for v in e.get("loc", ())], "msg": str(e.get("msg", "")),
                    "type": str(e.get("type", ""))})
    return out


class _BodyLimit:
    """ASGI middleware: bodies over ``limit`` bytes get 413 before any parsing."""

    def __init__(self, app: Any, limit: int) -> None:
        self.app = app
        self.limit = limit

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


def _json(data: dict[str, Any]) -> Response:
    # orjson writes the shortest repr that round-trips, so clients read back
    # the policy's floats to the last bit; numpy arrays go in without a copy
    return Response(orjson.dumps(data, option=orjson.OPT_SERIALIZE_NUMPY),
                    media_type="application/json")


def _body_schema(model: type[BaseModel]) -> dict[str, Any]:
    return {"requestBody": {"required": True, "content": {"application/json": {
        "schema": {"$ref": f"#/components/schemas/{model.__name__}"}}}}}


def _invalid_body(exc: ValidationError) -> JSONResponse:
    return JSONResponse(status_code=422, content={"detail": _errors(exc)})


def _policy(request: Request) -> Policy | None:
    pol: Policy | None = request.app.state.policy
    return pol


async def _ready(request: Request) -> Policy:
    """The loaded policy, or 503: a dependency of the table's endpoints
    (module level, so that FastAPI can resolve it from the annotations; async,
    so that it is not sent to the thread pool: that halved the request rate)."""
    pol = _policy(request)
    if pol is None:
        raise HTTPException(status_code=503, detail="the table is not loaded")
    return pol


def create_app(table: str | Path | None = None, *, live: LiveMode = "sequential",
               policy: Policy | None = None, max_batch: int = MAX_BATCH,
               max_body_bytes: int = MAX_BODY_BYTES) -> FastAPI:
    """Build the HTTP app over a table (opened in the lifespan) or a policy.

    Parameters
    ----------
    table : path, optional
        The table to serve; opened once at start-up with ``live``.
    policy : Policy, optional
        An already opened policy (instead of ``table``).
    max_batch : int
        Most states in one batch request.
    max_body_bytes : int
        Largest request body; larger ones get 413.
    """
    if (table is None) == (policy is None):
        raise ValueError("give exactly one of table and policy")
    if isinstance(max_batch, bool) or not isinstance(max_batch, int) or \
            not 1 <= max_batch <= MAX_BATCH:
        raise ValueError(f"max_batch must be an integer in 1..{MAX_BATCH}, got {max_batch!r}")
    if isinstance(max_body_bytes, bool) or not isinstance(max_body_bytes, int) or \
            max_body_bytes < 1:
        raise ValueError(f"max_body_bytes must be an integer >= 1, got {max_body_bytes!r}")
    _check_live(live)  # here, not at start-up

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        if policy is not None:
            app.state.policy = policy
        else:
            assert table is not None
            app.state.policy = Policy.open(table, live=live)
        # Everything alive now (modules, the table) lives as long as the
        # server: moved out of the collector's view, a full collection no
        # longer walks it, which cut the tail latency of batch requests.
        gc.collect()
        gc.freeze()
        yield
        app.state.policy = None

    app = FastAPI(
        title="lutserve",
        summary="Step timing and foot placement for dynamic walking, from a policy table",
        description="Answers (T_s0, T_s1, p) for a CoM state: interpolated from the table "
        "where that is safe, solved live near the critical line x = -T_c xdot, the foothold "
        "bound edges, flagged cells, out of the grid, and where t_elapsed forbids the table's "
        f"T_s0. Batches hold at most {max_batch} states; bodies at most {max_body_bytes} bytes.",
        version=_version(),
        lifespan=lifespan,
    )
    app.state.policy = None
    app.state.max_batch = max_batch

    errors: dict[int | str, dict[str, Any]] = {
        400: {"description": "the body is not decodable"},
        413: {"description": f"body larger than {max_body_bytes} bytes"},
        503: {"description": "the table is not loaded yet"},
    }

    @app.exception_handler(RequestValidationError)
    async def _invalid(request: Request, exc: RequestValidationError) -> JSONResponse:
        return JSONResponse(status_code=422, content={"detail": _errors(exc)})


    @app.get("/healthz", summary="alive")
    async def healthz() -> dict[str, str]:
        return {"status": "ok"}

    @app.get("/readyz", summary="200 once the table is loaded, 503 before",
             responses={503: {"description": "the table is not loaded yet"}})
    async def readyz(request: Request) -> JSONResponse:
        if _policy(request) is None:
            return JSONResponse(status_code=503, content={"status": "loading"})
        return JSONResponse(content={"status": "ready"})

    @app.get("/v1/table", summary="parameters, grid, schema version, provenance, live mode",
             responses={503: errors[503]})
    async def table_info(pol: Annotated[Policy, Depends(_ready)]) -> JSONResponse:
        return JSONResponse(content=pol.describe())

    # The bodies are validated from the raw bytes by pydantic-core (JSON
    # parsing in Rust, several times faster than json.loads + validation on a
    # 10,000-state batch); openapi_extra keeps the request models documented.
    @app.post("/v1/query", response_model=QueryResponse, summary="the plan for one state",
              openapi_extra=_body_schema(QueryRequest),
              responses={**errors, 422: {"description": "invalid state"}})
    async def query(request: Request, pol: Annotated[Policy, Depends(_ready)]) -> Response:
        try:
            req = QueryRequest.model_validate_json(await request.body())
        except ValidationError as exc:
            return _invalid_body(exc)
        # one query is a few microseconds (tens for a live solve): answered on
        # the event loop, without a thread hop
        try:
            plan = pol.query(req.x, req.xdot, t_elapsed=req.t_elapsed)
        except ValueError as exc:
            return JSONResponse(status_code=422, content={"detail": str(exc)})
        return _json({"T_s0": plan.T_s0, "T_s1": plan.T_s1, "p": plan.p,
                      "source": plan.source, "reason": plan.reason})

    @app.post("/v1/query/batch", response_model=BatchResponse,
              summary=f"plans for up to {max_batch} states",
              openapi_extra=_body_schema(BatchRequest),
              responses={**errors, 422: {"description": "invalid states, or t_elapsed "
                                              "whose length is not the number of states"}})
    async def query_batch(request: Request,
                          pol: Annotated[Policy, Depends(_ready)]) -> Response:
        try:
            req = BatchRequest.model_validate_json(await request.body())
        except ValidationError as exc:
            return _invalid_body(exc)
        n = len(req.states)
        if n > request.app.state.max_batch:
            return JSONResponse(status_code=422, content={
                "detail": f"at most {request.app.state.max_batch} states per batch, got {n}"})
        t_el: Any = req.t_elapsed
        if isinstance(t_el, list) and len(t_el) != n:
            return JSONResponse(status_code=422, content={
                "detail": f"t_elapsed has {len(t_el)} entries for {n} states; give one per "
                "state, one number, or null"})
        states = np.asarray(req.states, dtype=np.float64)
        try:
            # live solves can take milliseconds here: off the event loop
            plans = await run_in_threadpool(pol.query_batch, states, t_el)
        except ValueError as exc:
            return JSONResponse(status_code=422, content={"detail": str(exc)})
        return _json({"T_s0": plans.T_s0, "T_s1": plans.T_s1, "p": plans.p,
                      "source": plans.source.tolist(), "reason": plans.reason.tolist()})

    def openapi() -> dict[str, Any]:
        if app.openapi_schema is None:
            spec = get_openapi(title=app.title, version=app.version, summary=app.summary,
                               description=app.description, routes=app.routes)
            schemas = spec.setdefault("components", {}).setdefault("schemas", {})
            for model in (QueryRequest, BatchRequest):
                schema = model.model_json_schema(ref_template="#/components/schemas/{model}")
                schemas.update(schema.pop("$defs", {}))
                schemas[model.__name__] = schema
            app.openapi_schema = spec
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]
    app.add_middleware(_BodyLimit, limit=max_body_bytes)
    return app


def _version() -> str:
    from lutgen import __version__

    return __version__


def app_from_env() -> FastAPI:
    """Factory for ``uvicorn --factory`` (several workers): the table and
    live mode come from ``LUTSERVE_TABLE`` and ``LUTSERVE_LIVE``."""
    live_env = os.environ.get("LUTSERVE_LIVE", "sequential")
    live: LiveMode = None if live_env == "none" else live_env  # type: ignore[assignment]
    return create_app(os.environ["LUTSERVE_TABLE"], live=live)
