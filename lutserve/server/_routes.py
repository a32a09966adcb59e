"""The HTTP endpoints, as a router over the policy on ``app.state``.

Every handler answers with the policy's numbers unchanged; every bad request
is a 4xx whose body never echoes the offending input (a NaN echoed back
would break the JSON encoder and turn the 422 into a 500).
"""

from __future__ import annotations

import os
import signal
from functools import partial
from typing import Annotated, Any

import numpy as np
import orjson
from fastapi import APIRouter, Depends, HTTPException, Request
from fastapi.responses import JSONResponse, Response
from pydantic import BaseModel, ValidationError
from starlette.concurrency import run_in_threadpool

from ..policy._policy import Policy
from ._metrics import CONTENT_TYPE_LATEST
from ._models import (
    COMMANDS,
    BatchRequest,
    BatchResponse,
    BatchResponse3D,
    QueryRequest,
    QueryResponse,
    QueryResponse3D,
    error_list,
)
from ._npy import NPY, NpyError, decode_batch, encode_plans
from ._reload import reload_table, supervised

__all__ = ["build_router"]


def _json(data: dict[str, Any]) -> Response:
    # orjson writes the shortest repr that round-trips, so clients read back
    # the policy's floats to the last bit; numpy arrays go in without a copy
    return Response(orjson.dumps(data, option=orjson.OPT_SERIALIZE_NUMPY),
                    media_type="application/json")


def _body_schema(model: type[BaseModel]) -> dict[str, Any]:
    return {"requestBody": {"required": True, "content": {"application/json": {
        "schema": {"$ref": f"#/components/schemas/{model.__name__}"}}}}}


def _batch_body_schema() -> dict[str, Any]:
    """The batch's two request forms: JSON, and the binary .npy form
    (lutserve/server/_npy.py; docs/http.md)."""
    out = _body_schema(BatchRequest)
    out["requestBody"]["content"][NPY] = {
        "schema": {"type": "string", "format": "binary",
                   "description": "a .npy array: float64 (n, 2) or (n, 4) states, or a "
                   "structured (n,) array with float64 fields x, xdot[, y, ydot][, t_elapsed]"
                   f"{''.join(f'[, {a.name}]' for a in COMMANDS)} and uint8 stance (0 right, "
                   "1 left). Answered in .npy: a "
                   "structured (n,) array of the plan's float64 fields and uint8 "
                   "source_code, reason_code"}}
    return out


def _commands(req: BaseModel) -> dict[str, Any] | None:
    """The command fields a request gives (None: none)."""
    given = {a.name: getattr(req, a.name) for a in COMMANDS if getattr(req, a.name) is not None}
    return given or None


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


def build_router(*, max_batch: int, max_body_bytes: int, admin: bool = False,
                 metrics: bool = True) -> APIRouter:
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

    @router.get("/readyz", summary="200 once the table is loaded (and its kernels warm), 503 "
                "before; the table's hash and how its reloads went", responses=not_loaded)
    async def readyz(request: Request) -> JSONResponse:
        if _policy(request) is None:
            return JSONResponse(status_code=503, content={"status": "loading"})
        return JSONResponse(content={"status": "ready", **request.app.state.served.detail()})

    @router.get("/v1/table", summary="parameters, grid, schema version, provenance, live mode",
                responses=not_loaded)
    async def table_info(pol: Annotated[Policy, Depends(_ready)]) -> JSONResponse:
        return JSONResponse(content=pol.describe())

    # The bodies are validated from the raw bytes by pydantic-core (JSON
    # parsing in Rust, several times faster than json.loads + validation on a
    # 10,000-state batch); openapi_extra keeps the request models documented.
    @router.post("/v1/query", response_model=QueryResponse | QueryResponse3D,
                 summary="the plan for one state (2-D table: p; 3-D table: p_x, p_y)",
                 openapi_extra=_body_schema(QueryRequest),
                 responses={**post_errors,
                            422: {"description": "a body that is not a valid state, a state "
                                  "of the other kind of table (y, ydot, stance on a 2-D table "
                                  "or missing on a 3-D one: the message names the table's "
                                  "kind), or a state outside the table with live=none"}})
    async def query(request: Request, pol: Annotated[Policy, Depends(_ready)]) -> Response:
        try:
            req = QueryRequest.model_validate_json(await request.body())
        except ValidationError as exc:
            return _unprocessable(error_list(exc))
        # one query is a few microseconds (tens for a live solve): answered on
        # the event loop, without a thread hop
        commands = _commands(req)
        try:
            if req.y is None and req.ydot is None and req.stance is None:
                plan = pol.query(req.x, req.xdot, t_elapsed=req.t_elapsed, commands=commands)
            elif not pol.is_3d:
                given = [k for k in ("y", "ydot", "stance") if getattr(req, k) is not None]
                return _unprocessable(f"this is a 2-D table (x, xdot): it takes no "
                                      f"{', '.join(given)}; those are for 3-D tables")
            else:
                plan = pol.query(req.x, req.xdot, t_elapsed=req.t_elapsed, y=req.y,
                                 ydot=req.ydot, stance=req.stance or "right",
                                 commands=commands)
        except ValueError as exc:
            return _unprocessable(str(exc))
        m = request.app.state.metrics
        if m is not None:
            m.plan(plan.source, plan.reason)
        return _json(plan._asdict())

    @router.post("/v1/query/batch", response_model=BatchResponse | BatchResponse3D,
                 summary=f"plans for up to {max_batch} states (2-D table: [x, xdot] rows; "
                 "3-D table: [x, xdot, y, ydot] rows)",
                 openapi_extra=_batch_body_schema(),
                 responses={**post_errors,
                            200: {"content": {NPY: {"schema": {
                                "type": "string", "format": "binary",
                                "description": "with a .npy request or Accept: "
                                "application/x-npy: a structured (n,) array of the plan's "
                                "float64 fields and uint8 source_code, reason_code"}}}},
                            422: {"description": "a body that is not valid states (JSON, or "
                                  "a .npy array of another dtype or shape), more "
                                  f"than {max_batch} states, rows of mixed length or of the "
                                  "other kind of table (the message names the table's kind), a "
                                  "t_elapsed, v_d or stance list whose length is not the "
                                  "number of states, or states outside the table with "
                                  "live=none"}})
    async def query_batch(request: Request,
                          pol: Annotated[Policy, Depends(_ready)]) -> Response:
        limit = request.app.state.max_batch
        body = await request.body()
        binary_in = request.headers.get("content-type", "").split(";")[0].strip() == NPY
        binary_out = binary_in or NPY in request.headers.get("accept", "")
        kind = pol.walker.description
        kwargs: dict[str, Any] = {}
        if binary_in:
            try:
                batch = decode_batch(body, pol.state_dims, limit)
            except NpyError as exc:
                return _unprocessable(str(exc))
            states = batch.states
            t_el: Any = batch.t_elapsed
            kwargs["commands"] = batch.commands or None
            if batch.stance is not None:
                kwargs["stance"] = np.where(batch.stance == 1, "left", "right")
        else:
            try:
                req = BatchRequest.model_validate_json(body)
            except ValidationError as exc:
                return _unprocessable(error_list(exc))
            n = len(req.states)
            if n > limit:
                return _unprocessable(f"at most {limit} states per batch, got {n}")
            for name in ("t_elapsed", *(a.name for a in COMMANDS), "stance"):
                value = getattr(req, name)
                if isinstance(value, list) and len(value) != n:
                    return _unprocessable(f"{name} has {len(value)} entries for {n} states; "
                                          "give one per state, one value, or null")
            width = len(req.states[0])
            if any(len(row) != width for row in req.states):
                return _unprocessable("states: rows of mixed length; all [x, xdot] (2-D "
                                      "table) or all [x, xdot, y, ydot] (3-D table)")
            if width != pol.state_dims:
                return _unprocessable(f"this is {kind}: states must be rows of "
                                      f"{pol.state_dims} numbers, got {width}")
            if req.stance is not None and not pol.is_3d:
                return _unprocessable(f"this is {kind}: it takes no stance; stance is for "
                                      "3-D tables")
            states = np.asarray(req.states, dtype=np.float64)
            t_el = req.t_elapsed
            kwargs["commands"] = _commands(req)
            if req.stance is not None:
                kwargs["stance"] = req.stance
        try:
            # live solves can take milliseconds here: off the event loop
            plans = await run_in_threadpool(partial(pol.query_batch, states, t_el, **kwargs))
        except ValueError as exc:
            return _unprocessable(str(exc))
        m = request.app.state.metrics
        if m is not None:
            m.plan_codes(plans.reason_code)
        fields = pol.walker.fields
        if binary_out:
            return Response(encode_plans(plans, fields), media_type=NPY)
        out: dict[str, Any] = {k: getattr(plans, k) for k in fields}
        out["source"] = plans.source.tolist()
        out["reason"] = plans.reason.tolist()
        return _json(out)

    # after the query routes: a query matches its route first
    if metrics:
        @router.get("/metrics", summary="Prometheus metrics (text format): requests, latency, "
                    "plans by source and reason, the served table, reloads",
                    response_class=Response,
                    responses={200: {"content": {CONTENT_TYPE_LATEST: {}}}})
        async def metrics_page(request: Request) -> Response:
            return Response(request.app.state.metrics.render(), media_type=CONTENT_TYPE_LATEST)

    if admin:
        @router.post("/v1/admin/reload", summary="re-open the table at the served path (as "
                     "SIGHUP does); needs the bearer token",
                     responses={202: {"description": "several workers: the reload was "
                                      "signalled to all of them; each one's /readyz shows "
                                      "its result"},
                                409: {"description": "the new table failed to open: the old "
                                      "one is still served (the message says why)"}})
        async def admin_reload(request: Request) -> JSONResponse:
            if supervised():
                os.kill(os.getppid(), signal.SIGHUP)  # the supervisor signals every worker
                return JSONResponse(status_code=202, content={
                    "status": "signalled", "detail": "every worker re-opens the table; "
                    "/readyz shows each one's table_hash and reloads"})
            r = await reload_table(request.app)
            if not r["ok"]:
                return JSONResponse(status_code=409, content={
                    "detail": f"reload failed, still serving table {r['table_hash']}: "
                    f"{r['error']}"})
            return JSONResponse(content={"status": "reloaded", "table_hash": r["table_hash"],
                                         "seconds": r["seconds"]})

    return router
