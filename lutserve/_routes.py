"""The HTTP endpoints, as a router over the policy on ``app.state``.

Every handler answers with the policy's numbers unchanged; every bad request
is a 4xx whose body never echoes the offending input (a NaN echoed back
would break the JSON encoder and turn the 422 into a 500).
"""

from __future__ import annotations

from functools import partial
from typing import Annotated, Any

import numpy as np
import orjson
from fastapi import APIRouter, Depends, HTTPException, Request
from fastapi.responses import JSONResponse, Response
from pydantic import BaseModel, ValidationError
from starlette.concurrency import run_in_threadpool

from ._models import BatchRequest, BatchResponse, QueryRequest, QueryResponse, error_list
from ._policy import Policy

__all__ = ["build_router"]


def _json(data: dict[str, Any]) -> Response:
    # orjson writes the shortest repr that round-trips, so clients read back
    # the policy's floats to the last bit; numpy arrays go in without a copy
    return Response(orjson.dumps(data, option=orjson.OPT_SERIALIZE_NUMPY),
                    media_type="application/json")


def _body_schema(model: type[BaseModel]) -> dict[str, Any]:
    return {"requestBody": {"required": True, "content": {"application/json": {
        "schema": {"$ref": f"#/components/schemas/{model.__name__}"}}}}}


def _unprocessable(detail: Any) -> JSONResponse:
    return JSONResponse(status_code=422, content={"detail": detail})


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


def build_router(*, max_batch: int, max_body_bytes: int) -> APIRouter:
    """The endpoints; the limits only go into their documentation (the
    handlers read them from ``app.state``)."""
    router = APIRouter()
    not_loaded: dict[int | str, dict[str, Any]] = {
        503: {"description": "the table is not loaded yet"}}
    post_errors: dict[int | str, dict[str, Any]] = {
        **not_loaded, 413: {"description": f"body larger than {max_body_bytes} bytes"}}

    @router.get("/healthz", summary="alive")
    async def healthz() -> dict[str, str]:
        return {"status": "ok"}

    @router.get("/readyz", summary="200 once the table is loaded, 503 before",
                responses=not_loaded)
    async def readyz(request: Request) -> JSONResponse:
        if _policy(request) is None:
            return JSONResponse(status_code=503, content={"status": "loading"})
        return JSONResponse(content={"status": "ready"})

    @router.get("/v1/table", summary="parameters, grid, schema version, provenance, live mode",
                responses=not_loaded)
    async def table_info(pol: Annotated[Policy, Depends(_ready)]) -> JSONResponse:
        return JSONResponse(content=pol.describe())

    # The bodies are validated from the raw bytes by pydantic-core (JSON
    # parsing in Rust, several times faster than json.loads + validation on a
    # 10,000-state batch); openapi_extra keeps the request models documented.
    @router.post("/v1/query", response_model=QueryResponse, summary="the plan for one state",
                 openapi_extra=_body_schema(QueryRequest),
                 responses={**post_errors,
                            422: {"description": "a body that is not a valid state, or a "
                                  "state outside the table with live=none"}})
    async def query(request: Request, pol: Annotated[Policy, Depends(_ready)]) -> Response:
        try:
            req = QueryRequest.model_validate_json(await request.body())
        except ValidationError as exc:
            return _unprocessable(error_list(exc))
        # one query is a few microseconds (tens for a live solve): answered on
        # the event loop, without a thread hop
        try:
            plan = pol.query(req.x, req.xdot, t_elapsed=req.t_elapsed, v_d=req.v_d)
        except ValueError as exc:
            return _unprocessable(str(exc))
        return _json({"T_s0": plan.T_s0, "T_s1": plan.T_s1, "p": plan.p,
                      "source": plan.source, "reason": plan.reason})

    @router.post("/v1/query/batch", response_model=BatchResponse,
                 summary=f"plans for up to {max_batch} states",
                 openapi_extra=_body_schema(BatchRequest),
                 responses={**post_errors,
                            422: {"description": "a body that is not valid states, more "
                                  f"than {max_batch} states, a t_elapsed or v_d list whose "
                                  "length is not the number of states, or states outside the "
                                  "table with live=none"}})
    async def query_batch(request: Request,
                          pol: Annotated[Policy, Depends(_ready)]) -> Response:
        try:
            req = BatchRequest.model_validate_json(await request.body())
        except ValidationError as exc:
            return _unprocessable(error_list(exc))
        n = len(req.states)
        limit = request.app.state.max_batch
        if n > limit:
            return _unprocessable(f"at most {limit} states per batch, got {n}")
        for name in ("t_elapsed", "v_d"):
            value = getattr(req, name)
            if isinstance(value, list) and len(value) != n:
                return _unprocessable(f"{name} has {len(value)} entries for {n} states; give "
                                      "one per state, one number, or null")
        states = np.asarray(req.states, dtype=np.float64)
        t_el: Any = req.t_elapsed
        v_d: Any = req.v_d
        try:
            # live solves can take milliseconds here: off the event loop
            plans = await run_in_threadpool(partial(pol.query_batch, states, t_el, v_d=v_d))
        except ValueError as exc:
            return _unprocessable(str(exc))
        return _json({"T_s0": plans.T_s0, "T_s1": plans.T_s1, "p": plans.p,
                      "source": plans.source.tolist(), "reason": plans.reason.tolist()})

    return router
