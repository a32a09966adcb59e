"""The HTTP endpoint over a 3-D table, on a real uvicorn server on loopback."""

import httpx
import numpy as np
import pytest
from _server import serving

from lutserve import Policy, create_app


@pytest.fixture(scope="module")
def server(table_3d):
    with serving(create_app(table_3d)) as url:
        with httpx.Client(base_url=url, timeout=30) as client:
            yield client


@pytest.fixture(scope="module")
def server_2d(paper_small_table):
    with serving(create_app(paper_small_table)) as url:
        with httpx.Client(base_url=url, timeout=30) as client:
            yield client


@pytest.fixture(scope="module")
def policy(table_3d):
    return Policy.open(table_3d)


def _states(n, seed):
    rng = np.random.default_rng(seed)
    lo, hi = np.array([-0.5, -1.9, -0.25, -1.3]), np.array([0.5, 1.9, 0.5, 1.3])
    return rng.uniform(lo, hi, (n, 4)), rng


def test_table_says_its_kind(server):
    info = server.get("/v1/table").json()
    assert info["kind"] == "3d" and info["schema_version"] == 3
    assert [a["name"] for a in info["axes"]] == ["x", "xdot", "y", "ydot"]
    assert info["fields"] == ["T_s0", "T_s1", "p_x", "p_y"]


def test_query_equals_policy_to_the_last_bit(server, policy):
    st, rng = _states(40, 0)
    for x, xd, y, yd in st:
        for stance in ("right", "left"):
            t_el = float(rng.uniform(0, 0.8))
            r = server.post("/v1/query", json={"x": x, "xdot": xd, "y": y, "ydot": yd,
                                               "t_elapsed": t_el, "stance": stance})
            assert r.status_code == 200, r.text
            q = policy.query(x, xd, t_el, y=y, ydot=yd, stance=stance)
            assert r.json() == q._asdict()
    # no stance is a right stance
    r = server.post("/v1/query", json={"x": 0.0, "xdot": 0.5, "y": 0.1, "ydot": -0.2})
    assert r.json() == policy.query(0.0, 0.5, y=0.1, ydot=-0.2)._asdict()


def test_batch_equals_policy(server, policy):
    st, rng = _states(400, 1)
    stance = np.where(rng.random(400) < 0.5, "right", "left")
    for kw in ({}, {"stance": "left"}, {"stance": stance.tolist(), "t_elapsed": 0.3}):
        r = server.post("/v1/query/batch", json={"states": st.tolist(), **kw})
        assert r.status_code == 200, r.text
        got = r.json()
        q = policy.query_batch(st, kw.get("t_elapsed"), stance=kw.get("stance", "right"))
        for k in ("T_s0", "T_s1", "p_x", "p_y"):
            assert got[k] == getattr(q, k).tolist(), k
        assert got["source"] == q.source.tolist() and got["reason"] == q.reason.tolist()
        assert "p" not in got


BAD_3D = [
    ({"x": 0.0, "xdot": 0.5}, "3-D table"),
    ({"x": 0.0, "xdot": 0.5, "y": 0.1}, "3-D table"),
    ({"x": 0.0, "xdot": 0.5, "y": 0.1, "ydot": 0.0, "stance": "up"}, None),
    ({"x": 0.0, "xdot": 0.5, "y": "0.1", "ydot": 0.0}, None),
    ({"x": 0.0, "xdot": 0.5, "y": 0.1, "ydot": [0.0]}, None),
    ({"x": 0.0, "xdot": 0.5, "y": 0.1, "ydot": 0.0, "stance": ["left"]}, None),
    ({"x": 0.0, "xdot": 0.5, "y": 0.1, "ydot": 0.0, "z": 1}, None),
]


@pytest.mark.parametrize("body, words", BAD_3D)
def test_bad_3d_queries_are_422(server, body, words):
    r = server.post("/v1/query", json=body)
    assert r.status_code == 422, r.text
    if words:
        assert words in r.json()["detail"]


def test_nan_lateral_state_is_422_and_not_echoed(server):
    for body in (b'{"x": 0, "xdot": 0, "y": NaN, "ydot": 0}',
                 b'{"x": 0, "xdot": 0, "y": 0, "ydot": Infinity}',
                 b'{"states": [[0, 0, 0, NaN]]}'):
        path = "/v1/query/batch" if b"states" in body else "/v1/query"
        r = server.post(path, content=body, headers={"content-type": "application/json"})
        assert r.status_code == 422 and "NaN" not in r.text and "Infinity" not in r.text


BAD_3D_BATCH = [
    ({"states": [[0.0, 0.5]]}, "this is a 3-D table"),
    ({"states": [[0.0, 0.5, 0.1, 0.0], [0.0, 0.5]]}, "mixed length"),
    ({"states": [[0.0, 0.5, 0.1]]}, None),
    ({"states": [[0.0, 0.5, 0.1, 0.0]] * 3, "stance": ["left"]}, "stance has 1 entries"),
    ({"states": [[0.0, 0.5, 0.1, 0.0]], "stance": "middle"}, None),
    ({"states": [[0.0, 0.5, 0.1, 0.0]], "stance": ["left", 1]}, None),
]


@pytest.mark.parametrize("body, words", BAD_3D_BATCH)
def test_bad_3d_batches_are_422(server, body, words):
    r = server.post("/v1/query/batch", json=body)
    assert r.status_code == 422, r.text
    if words:
        assert words in r.json()["detail"]


def test_2d_table_refuses_3d_requests_naming_its_kind(server_2d):
    r = server_2d.post("/v1/query", json={"x": 0.0, "xdot": 0.5, "y": 0.1, "ydot": 0.0})
    assert r.status_code == 422 and "2-D table" in r.json()["detail"]
    r = server_2d.post("/v1/query", json={"x": 0.0, "xdot": 0.5, "stance": "left"})
    assert r.status_code == 422 and "2-D table" in r.json()["detail"]
    r = server_2d.post("/v1/query/batch", json={"states": [[0.0, 0.5, 0.1, 0.0]]})
    assert r.status_code == 422 and "2-D table" in r.json()["detail"]
    r = server_2d.post("/v1/query/batch", json={"states": [[0.0, 0.5]], "stance": "right"})
    assert r.status_code == 422 and "takes no stance" in r.json()["detail"]
    assert server_2d.post("/v1/query", json={"x": 0.0, "xdot": 0.5}).status_code == 200


def test_openapi_documents_both_kinds(server):
    spec = server.get("/openapi.json").json()
    schemas = spec["components"]["schemas"]
    assert {"QueryResponse", "QueryResponse3D", "BatchResponse", "BatchResponse3D"} <= set(
        schemas)
    assert {"y", "ydot", "stance"} <= set(schemas["QueryRequest"]["properties"])
    assert "stance" in schemas["BatchRequest"]["properties"]
    ok = spec["paths"]["/v1/query"]["post"]["responses"]["200"]["content"]["application/json"]
    refs = {s["$ref"].rsplit("/", 1)[-1] for s in ok["schema"]["anyOf"]}
    assert refs == {"QueryResponse", "QueryResponse3D"}
