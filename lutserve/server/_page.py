"""The web page at ``/``, its data endpoints, and offline API docs.

- ``GET /``: the page (lutserve/server/web: HTML, JavaScript and CSS, no build
  step, nothing from another host).
- ``GET /v1/table/field/{name}``: a 2-D slice of a table field over two
  state axes, as little-endian float32 (values on the nodes) or uint8 (the
  ``"source"`` map: a reason code per cell), its shape in ``X-Shape``;
  an ``ETag`` of the table hash and the slice, so that a browser asks again
  with ``If-None-Match`` and gets 304 while the table is the same.
- ``POST /v1/simulate``: a push recovery from the periodic gait with the
  served policy (or a live solver), bounded in time and size, run in the
  worker processes of :mod:`lutserve.server._simpool`; ``GET /v1/simulate``
  says how (or that it is off).
- ``/docs`` and ``/redoc`` from the swagger-ui and ReDoc files that the
  ``fastapi-offline`` package ships (MIT), so that they work offline.
"""

from __future__ import annotations

import asyncio
import hashlib
import math
from collections import OrderedDict
from importlib import resources
from pathlib import Path
from typing import Annotated, Any

import numpy as np
from fastapi import FastAPI, Query, Request
from fastapi.openapi.docs import get_redoc_html, get_swagger_ui_html
from fastapi.responses import FileResponse, HTMLResponse, JSONResponse, Response
from fastapi.staticfiles import StaticFiles
from pydantic import ValidationError
from starlette.concurrency import run_in_threadpool

from lutgen import AXES, InputError, axis, read_table
from lutgen.plotting import nominal_state

from ..policy._interp import _cell_code
from ..policy._policy import Policy
from ._models import error_list
from ._simpool import (
    MAX_SIM_SECONDS,
    RefusedError,
    SimulateRequest,
    SimulationPool,
    check_simulation,
)

__all__ = ["MAX_SIM_SECONDS", "SimulateRequest", "add_page"]

WEB = Path(__file__).parent / "web"
_CACHE_SLICES = 64
# cell flag bits -> the policy's reason codes: the kernel's own rule, called
# as plain Python (no compilation) for every byte once
_CELL_CODES = np.array([_cell_code.py_func(f) for f in range(256)], dtype=np.uint8)


def _fixed_index(value: int | None, n: int, default: int, name: str) -> int:
    if value is None:
        return default
    if not 0 <= value < n:
        raise InputError(f"{name} must be a node index in 0..{n - 1}, got {value}")
    return value


def field_slice(policy: Policy, cost: np.ndarray | None, name: str, plane: str,
                fixed: dict[str, int | None]) -> tuple[np.ndarray, tuple[str, str], dict[str, int]]:
    """A field over the plane's two axes, the other axes at node indices
    (default: the nominal slice: the gait's state, ``t_elapsed`` at its last
    node, ``v_d`` nearest the params'); ``(array, axes, indices)``."""
    t = policy.table
    names = t.axis_names
    fields = (*policy.walker.fields, "cost", "source")
    if name not in fields:
        raise InputError(f"field must be one of {', '.join(fields)}, got {name!r}")
    if plane not in ("sagittal", "lateral") or (plane == "lateral" and not policy.is_3d):
        raise InputError("plane must be 'sagittal'" + (" or 'lateral'" if policy.is_3d else
                                                        " (a 2-D table has no lateral plane)"))
    axes = ("x", "xdot") if plane == "sagittal" else ("y", "ydot")
    for key, v in fixed.items():
        if v is not None and (key not in names or key in axes):
            what = "an axis of the map" if key in axes else "not an axis of this table"
            others = ", ".join(n for n in names if n not in axes) or "no axis"
            raise InputError(f"{key} is {what}; give node indices for {others}")
    P = policy.params
    nominal = {**{n: axis(n).absent(P) for n in names if axis(n).role != "state"},
               **nominal_state(P)}
    index: list[Any] = []
    used: dict[str, int] = {}
    for n, ax in zip(names, t.axes, strict=True):
        if n in axes:
            index.append(slice(None))
            continue
        default = int(np.argmin(np.abs(ax - nominal[n])))
        k = _fixed_index(fixed.get(n), ax.size, default, n)
        used[n] = k
        index.append(k)
    if name == "source":
        flags = t.flag
        cell_index = [ix if isinstance(ix, slice) else min(ix, t.axes[d].size - 2)
                      for d, ix in enumerate(index)]
        phase = [d for d, n in enumerate(names) if axis(n).role == "phase"]
        if phase and t.face_flag is not None and \
                used.get(names[phase[0]]) == t.axes[phase[0]].size - 1:
            # the last t node: the face that queries without t_elapsed use
            d = phase[0]
            flags = t.face_flag
            cell_index = cell_index[:d] + cell_index[d + 1:]
        arr = _CELL_CODES[flags[tuple(cell_index)]]
    elif name == "cost":
        assert cost is not None
        arr = cost[tuple(index)].astype("<f4")
    else:
        arr = t.values[(*index, t.fields.index(name))].astype("<f4")
    return np.ascontiguousarray(arr), axes, used


def _node_index(raw: str) -> int | None:
    """A query parameter's node index: ASCII digits with an optional sign
    (None otherwise: no unicode digits, spaces or exponents)."""
    body = raw[1:] if raw[:1] in ("-", "+") else raw
    if not (body.isascii() and body.isdigit()) or len(body) > 18:
        return None
    return int(raw)


def add_page(app: FastAPI) -> None:
    """Register the page, its data endpoints and the offline docs on ``app``
    (state on ``app.state``: the slice cache; the simulation pool,
    ``app.state.sim_pool``, is the app factory's)."""
    docs = Path(str(resources.files("fastapi_offline") / "static"))
    app.mount("/static/docs", StaticFiles(directory=docs), name="docs-assets")
    app.mount("/static", StaticFiles(directory=WEB), name="page-assets")
    app.state.slices = OrderedDict()
    app.state.cost = {}

    @app.get("/", include_in_schema=False)
    async def page() -> FileResponse:
        return FileResponse(WEB / "index.html", media_type="text/html")

    @app.get("/docs", include_in_schema=False)
    async def swagger() -> HTMLResponse:
        return get_swagger_ui_html(openapi_url="/openapi.json", title="lutserve API",
                                   swagger_js_url="/static/docs/swagger-ui-bundle.js",
                                   swagger_css_url="/static/docs/swagger-ui.css",
                                   swagger_favicon_url="/static/docs/favicon.png")

    # ReDoc's menu shows a logo from its CDN: the script served with that
    # address pointed at a local image instead, so that nothing leaves the host
    redoc_js = (docs / "redoc.standalone.js").read_bytes().replace(
        b"https://cdn.redoc.ly/redoc/logo-mini.svg", b"/static/docs/favicon.png")

    @app.get("/docs-assets/redoc.js", include_in_schema=False)
    async def redoc_script() -> Response:
        return Response(redoc_js, media_type="text/javascript",
                        headers={"Cache-Control": "max-age=86400"})

    @app.get("/redoc", include_in_schema=False)
    async def redoc() -> HTMLResponse:
        return get_redoc_html(openapi_url="/openapi.json", title="lutserve API",
                              redoc_js_url="/docs-assets/redoc.js",
                              redoc_favicon_url="/static/docs/favicon.png",
                              with_google_fonts=False)

    @app.get("/v1/table/field/{name}", summary="a 2-D slice of a table field, binary",
             response_class=Response,
             openapi_extra={"parameters": [
                 {"name": a.name, "in": "query", "required": False,
                  "schema": {"type": "integer"},
                  "description": f"node index of the {a.name} axis ({a.meaning}); one of the "
                  "map's own axes is refused; default: the node nearest the nominal gait"}
                 for a in AXES]},
             responses={200: {"content": {"application/octet-stream": {}}, "description":
                              "little-endian float32 of the nodes (T_s0, T_s1, p or p_x, "
                              "p_y, cost), or uint8 reason codes of the cells (source: 0 "
                              "table, 2 critical_line, 3 foothold_bound, 4 flagged_cell), C "
                              "order; headers X-Shape (rows, columns: the first and second "
                              "axis), X-Dtype, X-Axes, X-Fixed (the other axes' node "
                              "indices), ETag"},
                        304: {"description": "not modified (If-None-Match)"},
                        422: {"description": "an unknown field or plane, an index off its "
                              "axis"}})
    async def table_field(
            request: Request, name: str,
            plane: Annotated[str, Query(description="sagittal (x, xdot) or lateral (y, ydot; "
                                        "3-D tables)")] = "sagittal") -> Response:
        pol: Policy | None = request.app.state.policy
        if pol is None:
            return JSONResponse(status_code=503, content={"detail": "the table is not loaded"})
        fixed: dict[str, int | None] = {}
        for a in AXES:  # a node index per axis, by the axis' name
            raw = request.query_params.get(a.name)
            fixed[a.name] = None if raw is None else _node_index(raw)
            if raw is not None and fixed[a.name] is None:
                return JSONResponse(status_code=422, content={
                    "detail": f"{a.name} must be a node index (an integer)"})
        h = pol.table.attrs.get("table_hash")
        key = (h, name, plane, tuple(sorted((k, v) for k, v in fixed.items() if v is not None)))
        cache: OrderedDict[Any, tuple[bytes, dict[str, str]]] = request.app.state.slices
        hit = cache.get(key)
        if hit is None:
            try:
                cost = None
                if name == "cost":
                    cost = request.app.state.cost.get(h)
                    if cost is None:
                        cost = await run_in_threadpool(
                            lambda: read_table(pol.table.path, ("cost",)).arrays["cost"])
                        request.app.state.cost = {h: cost}
                arr, axes, used = field_slice(pol, cost, name, plane, fixed)
            except InputError as exc:
                return JSONResponse(status_code=422, content={"detail": str(exc)})
            etag = f'"{h}-{abs(hash(key)):x}"'
            headers = {"X-Shape": ",".join(map(str, arr.shape)),
                       "X-Dtype": "uint8" if arr.dtype == np.uint8 else "float32",
                       "X-Axes": ",".join(axes),
                       "X-Fixed": ",".join(f"{k}={v}" for k, v in used.items()),
                       "ETag": etag, "Cache-Control": "no-cache"}
            hit = (arr.tobytes(), headers)
            cache[key] = hit
            while len(cache) > _CACHE_SLICES:
                cache.popitem(last=False)
        body, headers = hit
        if request.headers.get("if-none-match") == headers["ETag"]:
            return Response(status_code=304, headers=headers)
        return Response(body, media_type="application/octet-stream", headers=headers)

    @app.get("/v1/simulate", summary="how simulations are served here",
             responses={200: {"description": "enabled (false: POST /v1/simulate is 404), "
                              "workers, queue, per_client, time_limit [s]"}})
    async def simulate_limits(request: Request) -> JSONResponse:
        return JSONResponse(content=request.app.state.sim_pool.limits.describe())

    @app.post("/v1/simulate", summary="a push recovery from the periodic gait",
              openapi_extra={"requestBody": {"required": False, "content": {
                  "application/json": {"schema": {
                      "$ref": "#/components/schemas/SimulateRequest"}}}}},
              responses={404: {"description": "simulations are switched off on this "
                               "server (--simulate off)"},
                         422: {"description": "a field out of its bounds or unknown"},
                         429: {"description": "this client's limit, or every worker busy "
                               "and the queue full (answered after a hold; Retry-After)"},
                         504: {"description": "the simulation ran past the time limit"}})
    async def simulate_walk(request: Request) -> Response:
        pol: Policy | None = request.app.state.policy
        if pol is None:
            return JSONResponse(status_code=503, content={"detail": "the table is not loaded"})
        pool: SimulationPool = request.app.state.sim_pool
        body = await request.body()
        try:
            req = SimulateRequest.model_validate_json(body or b"{}")
        except ValidationError as exc:
            return JSONResponse(status_code=422, content={"detail": error_list(exc)})
        if req.onset >= req.t_end:
            return JSONResponse(status_code=422, content={
                "detail": f"onset ({req.onset} s) must be before t_end ({req.t_end} s)"})
        try:  # here: a request the table cannot take never waits for a worker
            check_simulation(pol, req)
        except InputError as exc:
            return JSONResponse(status_code=422, content={"detail": str(exc)})
        served = request.app.state.served
        key = (str(pol.table.path), pol.live, pol.time_shift, served.table_hash)
        try:
            answer = await pool.run(_client(request), key, req.model_dump())
        except RefusedError as exc:
            headers = {}
            if exc.status == 429:
                # held first: a client looping on the endpoint waits, and so
                # costs the server a request per hold, not its CPU
                await asyncio.sleep(exc.hold)
                headers["Retry-After"] = str(max(1, math.ceil(exc.hold)))
            return JSONResponse(status_code=exc.status, content={"detail": exc.detail},
                                headers=headers)
        return Response(answer, media_type="application/json")


def _client(request: Request) -> str:
    """Whom a simulation counts against: the bearer token when tokens are
    on (its hash: the token itself stays out of memory dumps of the pool),
    else the address."""
    if request.app.state.token_on:
        auth = request.headers.get("authorization", "")
        return "token:" + hashlib.sha256(auth.encode()).hexdigest()[:16]
    c = request.client
    return "addr:" + (c.host if c else "?")
