"""The HTTP endpoint over a real uvicorn server on loopback."""

import json

import httpx
import numpy as np
import pytest
from _server import serving

from lutserve import Policy, create_app


@pytest.fixture(scope="module")
def server(paper_small_table):
    app = create_app(paper_small_table, max_body_bytes=2_000_000)
    with serving(app) as url:
        with httpx.Client(base_url=url, timeout=30) as client:
            yield client


@pytest.fixture(scope="module")
def policy(paper_small_table):
    return Policy.open(paper_small_table)


def test_health_ready_table(server, paper_small_table):
    assert server.get("/healthz").json() == {"status": "ok"}
    assert server.get("/readyz").status_code == 200
    info = server.get("/v1/table").json()
    assert info["schema_version"] == 1 and info["live"] == "sequential"
    assert info["grid"]["x"]["num"] == 41 and info["params"]["T_max"] == 2.0
    assert str(paper_small_table.parent) not in json.dumps(info)  # no server paths leak


@pytest.fixture(scope="module")
def server_3d(table_3d):
    with serving(create_app(table_3d)) as url:
        with httpx.Client(base_url=url, timeout=30) as client:
            yield client


@pytest.fixture(scope="module")
def policy_3d(table_3d):
    return Policy.open(table_3d)


@pytest.fixture(scope="module", params=["2d", "3d"])
def served(request):
    """A server and the policy over the same table, for each table kind."""
    suffix = "" if request.param == "2d" else "_3d"
    return request.getfixturevalue(f"server{suffix}"), request.getfixturevalue(f"policy{suffix}")


def _states(pol, n, seed):
    """Uniform states over the table's state axes and 20% past them; half left
    stances on a 3-D table."""
    rng = np.random.default_rng(seed)
    lo, hi = (np.array([a[i] for a in pol.table.axes[:pol.state_dims]]) for i in (0, -1))
    mid, half = (lo + hi) / 2, 0.6 * (hi - lo)
    st = rng.uniform(mid - half, mid + half, (n, pol.state_dims))
    stance = np.where(rng.random(n) < 0.5, "right", "left") if pol.is_3d else np.full(n, "right")
    return st, stance, rng


def test_query_equals_policy_to_the_last_bit(served):
    server, policy = served
    st, stance, rng = _states(policy, 60, 0)
    names = policy.walker.state_axes
    for row, side in zip(st.tolist(), stance.tolist(), strict=True):
        for t_el in (None, float(rng.uniform(0, policy.params.T_max))):
            body = dict(zip(names, row, strict=True)) | {"t_elapsed": t_el}
            kw = dict(zip(names[2:], row[2:], strict=True))
            if policy.is_3d:
                body["stance"] = kw["stance"] = side
            r = server.post("/v1/query", json=body)
            assert r.status_code == 200, r.text
            assert r.json() == policy.query(row[0], row[1], t_el, **kw)._asdict()
    if policy.is_3d:  # no stance is a right stance
        r = server.post("/v1/query", json={"x": 0.0, "xdot": 0.5, "y": 0.1, "ydot": -0.2})
        assert r.json() == policy.query(0.0, 0.5, y=0.1, ydot=-0.2)._asdict()


def test_batch_equals_policy(served):
    server, policy = served
    st, stance, rng = _states(policy, 500, 1)
    te = rng.uniform(0, policy.params.T_max, 500)
    cases = [{}, {"t_elapsed": 0.3}, {"t_elapsed": te.tolist()}]
    if policy.is_3d:
        cases += [{"stance": "left"}, {"stance": stance.tolist(), "t_elapsed": 0.3}]
    for kw in cases:
        r = server.post("/v1/query/batch", json={"states": st.tolist(), **kw})
        assert r.status_code == 200, r.text
        got = r.json()
        q = policy.query_batch(st, kw.get("t_elapsed"), **(
            {"stance": kw.get("stance", "right")} if policy.is_3d else {}))
        assert set(got) == {*policy.walker.fields, "source", "reason"}
        for k in policy.walker.fields:
            assert got[k] == getattr(q, k).tolist(), k
        assert got["source"] == q.source.tolist() and got["reason"] == q.reason.tolist()


def test_table_says_its_kind(served):
    server, policy = served
    info = server.get("/v1/table").json()
    assert info["kind"] == policy.walker.name
    assert info["schema_version"] == (3 if policy.is_3d else 1)
    assert [a["name"] for a in info["axes"]] == list(policy.walker.state_axes)
    assert info["fields"] == list(policy.walker.fields)


BAD_SINGLE = [
    b'{"x": NaN, "xdot": 0}',
    b'{"x": Infinity, "xdot": 0}',
    b'{"x": -Infinity, "xdot": 0}',
    b'{"x": 1e999, "xdot": 0}',
    b'{"x": "0.1", "xdot": 0}',
    b'{"x": [0.1], "xdot": 0}',
    b'{"x": true, "xdot": 0}',
    b'{"x": 0.1}',
    b'{"x": 0.1, "xdot": 0, "speed": 1}',
    b'{"x": 0.1, "xdot": 0, "t_elapsed": -0.1}',
    b'{"x": 0.1, "xdot": 0, "t_elapsed": NaN}',
    b'{"x": 0.1, "xdot": 0, "v_d": NaN}',
    b'{"x": 0.1, "xdot": 0, "v_d": "fast"}',
    b'{"x": 0.1, "xdot": 0, "v_d": [1.0]}',
    b'{"x": 0.1, "xdot": 0, "v_d": 1e999}',
    b'{"x": 0.1, "xdot": ',
    b'[0.1, 0.2]',
    b'',
    b'null',
    b'\xff\xfe',
]


@pytest.mark.parametrize("body", BAD_SINGLE)
def test_bad_single_queries_are_4xx_and_never_echo(server, body):
    r = server.post("/v1/query", content=body, headers={"content-type": "application/json"})
    assert 400 <= r.status_code < 500, (body, r.status_code, r.text)
    assert "NaN" not in r.text and "Infinity" not in r.text
    assert server.get("/healthz").status_code == 200  # keeps serving


BAD_BATCH = [
    {"states": []},
    {"states": [[0.0]]},
    {"states": [[0.0, 0.0, 0.0]]},
    {"states": [0.0, 0.0]},
    {"states": [["a", 0.0]]},
    {"states": [[0.0, 0.0]], "t_elapsed": [0.1, 0.2]},
    {"states": [[0.0, 0.0]], "t_elapsed": -1.0},
    {"states": [[0.0, 0.0]], "t_elapsed": [-1.0]},
    {"states": [[0.0, 0.0]], "extra": 1},
    {"states": [[0.0, 0.0]], "v_d": [1.0, 1.0]},
    {"states": [[0.0, 0.0]], "v_d": "fast"},
    {"states": [[0.0, 0.0]], "v_d": [None]},
    {"t_elapsed": 0.1},
]


@pytest.mark.parametrize("body", BAD_BATCH)
def test_bad_batches_are_422(server, body):
    r = server.post("/v1/query/batch", json=body)
    assert r.status_code == 422, (body, r.text)


def test_batch_with_nan_inside_is_422(server):
    body = b'{"states": [[0.0, 0.0], [NaN, 0.0]]}'
    r = server.post("/v1/query/batch", content=body, headers={"content-type": "application/json"})
    assert r.status_code == 422 and "NaN" not in r.text


def test_mismatched_t_elapsed_says_what_to_do(server):
    r = server.post("/v1/query/batch", json={"states": [[0.0, 0.0]] * 3, "t_elapsed": [0.1]})
    assert r.status_code == 422 and "1 entries for 3 states" in r.json()["detail"]
    r = server.post("/v1/query/batch", json={"states": [[0.0, 0.0]] * 3, "v_d": [1.0, 1.1]})
    assert r.status_code == 422 and r.json()["detail"].startswith("v_d has 2 entries")


def test_v_d_over_http_equals_the_policy(speed_table):
    pol = Policy.open(speed_table)
    rng = np.random.default_rng(3)
    st = np.column_stack([rng.uniform(-0.6, 0.6, 200), rng.uniform(-2.2, 2.2, 200)])
    v = rng.uniform(0.4, 1.6, 200)
    with serving(create_app(speed_table)) as url, httpx.Client(base_url=url) as c:
        info = c.get("/v1/table").json()
        assert [a["name"] for a in info["axes"]] == ["x", "xdot", "t_elapsed", "v_d"]
        assert info["axes"][3] == {"name": "v_d", "min": 0.6, "max": 1.4, "num": 3,
                                   "units": "m/s", "role": "command"}
        assert [a["role"] for a in info["axes"][:3]] == ["state", "state", "phase"]
        assert info["schema_version"] == 2
        for i in range(0, 200, 10):
            got = c.post("/v1/query", json={"x": st[i, 0], "xdot": st[i, 1], "t_elapsed": 0.2,
                                            "v_d": v[i]}).json()
            q = pol.query(*st[i], t_elapsed=0.2, v_d=v[i])
            assert (got["T_s0"], got["T_s1"], got["p"], got["reason"]) == \
                (q.T_s0, q.T_s1, q.p, q.reason)
        for v_arg in (v.tolist(), 1.1, None):
            got = c.post("/v1/query/batch", json={"states": st.tolist(), "v_d": v_arg}).json()
            q = pol.query_batch(st, v_d=v_arg)
            assert got["T_s0"] == q.T_s0.tolist() and got["reason"] == q.reason.tolist()


def test_oversized_batch_and_body(server):
    r = server.post("/v1/query/batch", json={"states": [[0.0, 0.0]] * 100_001})
    assert r.status_code in (413, 422)
    big = b'{"states": [' + b"[0.0, 0.0]," * 300_000 + b"[0.0, 0.0]]}"
    r = server.post("/v1/query/batch", content=big, headers={"content-type": "application/json"})
    assert r.status_code == 413 and "too large" in r.json()["detail"]
    assert server.get("/healthz").status_code == 200


def test_max_batch_setting(paper_small_table):
    app = create_app(paper_small_table, max_batch=5)
    with serving(app) as url, httpx.Client(base_url=url) as c:
        assert c.post("/v1/query/batch", json={"states": [[0, 0]] * 5}).status_code == 200
        r = c.post("/v1/query/batch", json={"states": [[0, 0]] * 6})
        assert r.status_code == 422 and "at most 5" in r.json()["detail"]


def test_plain_interpolation_out_of_domain_is_422(paper_small_table):
    app = create_app(paper_small_table, live=None)
    with serving(app) as url, httpx.Client(base_url=url) as c:
        r = c.post("/v1/query", json={"x": 5.0, "xdot": 0.0})
        assert r.status_code == 422 and "outside the table's domain" in r.json()["detail"]


def test_openapi_documents_the_models(server):
    spec = server.get("/openapi.json").json()
    schemas = spec["components"]["schemas"]
    assert {"QueryRequest", "QueryResponse", "BatchRequest", "BatchResponse"} <= set(schemas)
    assert "CoM position" in schemas["QueryRequest"]["properties"]["x"]["description"]
    assert server.get("/docs").status_code == 200


def test_readyz_is_503_before_the_table_loads(paper_small_table):
    from starlette.testclient import TestClient

    app = create_app(paper_small_table)
    client = TestClient(app)  # without the context manager the lifespan has not run
    assert client.get("/readyz").status_code == 503
    assert client.post("/v1/query", json={"x": 0.0, "xdot": 0.0}).status_code == 503
    with TestClient(app) as started:
        assert started.get("/readyz").status_code == 200


def test_app_factory_arguments():
    with pytest.raises(ValueError, match="exactly one"):
        create_app()
    for bad in (0, 100_001, 2.5, True):
        with pytest.raises(ValueError, match="max_batch"):
            create_app("t.zarr", max_batch=bad)
    for bad in (0, -1, 1.5, None):
        with pytest.raises(ValueError, match="max_body_bytes"):
            create_app("t.zarr", max_body_bytes=bad)
    with pytest.raises(ValueError, match="live must be"):
        create_app("t.zarr", live="fast")
    for bad in ("on", 1, 0.0):
        with pytest.raises(ValueError, match="time_shift must be"):
            create_app("t.zarr", time_shift=bad)


def test_time_shift_from_the_environment(paper_small_table, monkeypatch):
    from lutserve.server._app import app_from_env

    monkeypatch.setenv("LUTSERVE_TABLE", str(paper_small_table))
    monkeypatch.setenv("LUTSERVE_TIME_SHIFT", "sometimes")
    with pytest.raises(ValueError, match="LUTSERVE_TIME_SHIFT must be one of default, on, off"):
        app_from_env()


def test_incomplete_table_fails_at_startup(tmp_path):
    from lutserve import TableError

    app = create_app(tmp_path / "none.zarr")
    from starlette.testclient import TestClient

    with pytest.raises(TableError, match="no such table"), TestClient(app):
        pass


BAD_3D = [
    ("/v1/query", {"x": 0.0, "xdot": 0.5}, "3-D table"),
    ("/v1/query", {"x": 0.0, "xdot": 0.5, "y": 0.1}, "3-D table"),
    ("/v1/query", {"x": 0.0, "xdot": 0.5, "y": 0.1, "ydot": 0.0, "stance": "up"}, None),
    ("/v1/query", {"x": 0.0, "xdot": 0.5, "y": "0.1", "ydot": 0.0}, None),
    ("/v1/query", {"x": 0.0, "xdot": 0.5, "y": 0.1, "ydot": [0.0]}, None),
    ("/v1/query", {"x": 0.0, "xdot": 0.5, "y": 0.1, "ydot": 0.0, "stance": ["left"]}, None),
    ("/v1/query", {"x": 0.0, "xdot": 0.5, "y": 0.1, "ydot": 0.0, "z": 1}, None),
    ("/v1/query/batch", {"states": [[0.0, 0.5]]}, "this is a 3-D table"),
    ("/v1/query/batch", {"states": [[0.0, 0.5, 0.1, 0.0], [0.0, 0.5]]}, "mixed length"),
    ("/v1/query/batch", {"states": [[0.0, 0.5, 0.1]]}, None),
    ("/v1/query/batch", {"states": [[0.0, 0.5, 0.1, 0.0]] * 3, "stance": ["left"]},
     "stance has 1 entries"),
    ("/v1/query/batch", {"states": [[0.0, 0.5, 0.1, 0.0]], "stance": "middle"}, None),
    ("/v1/query/batch", {"states": [[0.0, 0.5, 0.1, 0.0]], "stance": ["left", 1]}, None),
]


@pytest.mark.parametrize("path, body, words", BAD_3D)
def test_bad_3d_queries_are_422(server_3d, path, body, words):
    r = server_3d.post(path, json=body)
    assert r.status_code == 422, r.text
    if words:
        assert words in r.json()["detail"]


def test_nan_lateral_state_is_422_and_not_echoed(server_3d):
    for body in (b'{"x": 0, "xdot": 0, "y": NaN, "ydot": 0}',
                 b'{"x": 0, "xdot": 0, "y": 0, "ydot": Infinity}',
                 b'{"states": [[0, 0, 0, NaN]]}'):
        path = "/v1/query/batch" if b"states" in body else "/v1/query"
        r = server_3d.post(path, content=body, headers={"content-type": "application/json"})
        assert r.status_code == 422 and "NaN" not in r.text and "Infinity" not in r.text


def test_2d_table_refuses_3d_requests_naming_its_kind(server):
    r = server.post("/v1/query", json={"x": 0.0, "xdot": 0.5, "y": 0.1, "ydot": 0.0})
    assert r.status_code == 422 and "2-D table" in r.json()["detail"]
    r = server.post("/v1/query", json={"x": 0.0, "xdot": 0.5, "stance": "left"})
    assert r.status_code == 422 and "2-D table" in r.json()["detail"]
    r = server.post("/v1/query/batch", json={"states": [[0.0, 0.5, 0.1, 0.0]]})
    assert r.status_code == 422 and "2-D table" in r.json()["detail"]
    r = server.post("/v1/query/batch", json={"states": [[0.0, 0.5]], "stance": "right"})
    assert r.status_code == 422 and "takes no stance" in r.json()["detail"]
    assert server.post("/v1/query", json={"x": 0.0, "xdot": 0.5}).status_code == 200


def test_openapi_documents_both_kinds(server_3d):
    spec = server_3d.get("/openapi.json").json()
    schemas = spec["components"]["schemas"]
    assert {"QueryResponse", "QueryResponse3D", "BatchResponse", "BatchResponse3D"} <= set(
        schemas)
    assert {"y", "ydot", "stance"} <= set(schemas["QueryRequest"]["properties"])
    assert "stance" in schemas["BatchRequest"]["properties"]
    ok = spec["paths"]["/v1/query"]["post"]["responses"]["200"]["content"]["application/json"]
    refs = {s["$ref"].rsplit("/", 1)[-1] for s in ok["schema"]["anyOf"]}
    assert refs == {"QueryResponse", "QueryResponse3D"}
