"""The binary (.npy) form of /v1/query/batch, over a real uvicorn server."""

import io
import struct

import httpx
import numpy as np
import pytest
from _server import serving

from lutserve import Policy, create_app

NPY = "application/x-npy"


def _npy(arr) -> bytes:
    buf = io.BytesIO()
    np.save(buf, arr, allow_pickle=False)
    return buf.getvalue()


def _load(r) -> np.ndarray:
    assert r.status_code == 200, r.text
    assert r.headers["content-type"] == NPY
    return np.load(io.BytesIO(r.content), allow_pickle=False)


@pytest.fixture(scope="module")
def servers(paper_small_table, table_3d):
    with serving(create_app(paper_small_table, max_batch=50_000)) as a, \
            serving(create_app(table_3d)) as b:
        with httpx.Client(base_url=a, timeout=60) as c2, httpx.Client(base_url=b,
                                                                      timeout=60) as c3:
            yield {"2d": (c2, Policy.open(paper_small_table)),
                   "3d": (c3, Policy.open(table_3d))}


def test_plain_states_equal_the_policy_and_the_json_form(servers):
    client, pol = servers["2d"]
    rng = np.random.default_rng(0)
    st = np.column_stack([rng.uniform(-0.6, 0.6, 20_000), rng.uniform(-2.2, 2.2, 20_000)])
    got = _load(client.post("/v1/query/batch", content=_npy(st),
                            headers={"content-type": NPY}))
    q = pol.query_batch(st)
    assert got.dtype.names == ("T_s0", "T_s1", "p", "source_code", "reason_code")
    for f in ("T_s0", "T_s1", "p", "source_code", "reason_code"):
        assert got[f].tobytes() == getattr(q, f).tobytes(), f
    # a JSON request asking for the binary answer gets the same bytes
    again = _load(client.post("/v1/query/batch", json={"states": st[:500].tolist()},
                              headers={"accept": NPY}))
    assert again.tobytes() == got[:500].tobytes()
    # a Fortran-order array (numpy.save of a transposed one) means the same states
    fortran = _load(client.post("/v1/query/batch", content=_npy(np.asfortranarray(st[:500])),
                                headers={"content-type": NPY}))
    assert fortran.tobytes() == got[:500].tobytes()


def test_structured_batches_with_per_state_columns(servers):
    rng = np.random.default_rng(1)
    n = 3000
    client, pol = servers["3d"]
    rec = np.zeros(n, dtype=[("x", "<f8"), ("xdot", "<f8"), ("y", "<f8"), ("ydot", "<f8"),
                             ("t_elapsed", "<f8"), ("stance", "u1")])
    for k, (lo, hi) in zip(("x", "xdot", "y", "ydot"), ((-0.5, 0.5), (-1.9, 1.9),
                                                        (-0.3, 0.5), (-1.3, 1.3)), strict=True):
        rec[k] = rng.uniform(lo, hi, n)
    rec["t_elapsed"] = rng.uniform(0, 0.8, n)
    rec["stance"] = rng.integers(0, 2, n)
    got = _load(client.post("/v1/query/batch", content=_npy(rec),
                            headers={"content-type": NPY}))
    st = np.column_stack([rec[k] for k in ("x", "xdot", "y", "ydot")])
    q = pol.query_batch(st, rec["t_elapsed"],
                        stance=np.where(rec["stance"] == 1, "left", "right"))
    for f in ("T_s0", "T_s1", "p_x", "p_y", "source_code", "reason_code"):
        assert got[f].tobytes() == getattr(q, f).tobytes(), f


def _bad_bodies():
    ok = np.zeros((3, 2))
    nan = ok.copy()
    nan[1, 0] = np.nan
    yield b"", "not a .npy array"
    yield b"\x93NUMPY garbage", "not a readable .npy"
    yield _npy(ok)[:-8], "the body has 168 bytes"
    yield _npy(ok) + b"\0" * 8, "the body has 184 bytes"
    yield _npy(ok.astype(np.float32)), "float64 of shape"
    yield _npy(np.zeros((3, 3))), "float64 of shape"
    yield _npy(np.zeros(3)), "float64 of shape"
    yield _npy(np.zeros((3, 4))), "this is a 2-D table"
    yield _npy(nan), "states must be finite; bad rows: [1]"
    yield _npy(np.zeros((0, 2))), "1 to 50000 states"
    yield _npy(np.zeros((50_001, 2))), "1 to 50000 states"
    yield _npy(np.array([b"x", b"y"])), "float64 of shape"
    rec = np.zeros(2, dtype=[("x", "<f8"), ("xdot", "<f8"), ("t_elapsed", "<f8")])
    rec["t_elapsed"] = [-1.0, 0.0]
    yield _npy(rec), "t_elapsed must be >= 0; bad rows: [0]"
    yield _npy(np.zeros(2, dtype=[("x", "<f8")])), "missing xdot"
    yield _npy(np.zeros(2, dtype=[("x", "<f8"), ("xdot", "<f8"), ("speed", "<f8")])), \
        "unknown fields ['speed']"
    yield _npy(np.zeros(2, dtype=[("x", "<f8"), ("xdot", "<i8")])), "field xdot must be"
    yield _npy(np.zeros(2, dtype=[("x", "<f8"), ("xdot", "<f8"), ("stance", "u1")])), \
        "unknown fields ['stance']"
    obj = io.BytesIO()
    np.save(obj, np.array([{"a": 1}], dtype=object), allow_pickle=True)
    yield obj.getvalue(), "Python objects (a pickle)"
    # headers that declare more than the body holds are refused before any allocation
    for shape in ("(99999999999, 2)", "(500000000, 2)", "(2, 99999999999)"):
        head = ("{'descr': '<f8', 'fortran_order': False, 'shape': " + shape + ", }").encode()
        head += b" " * (117 - len(head)) + b"\n"
        yield b"\x93NUMPY\x01\x00" + struct.pack("<H", len(head)) + head + b"\0" * 12, \
            "the header declares shape"
    head = b"{'descr': '<f8', 'fortran_order': False, 'shape': (-1, 2), }"
    yield b"\x93NUMPY\x01\x00" + struct.pack("<H", len(head) + 1) + head + b"\n", \
        "is not that of a batch"


@pytest.mark.parametrize("body, words", list(_bad_bodies()))
def test_bad_binary_batches_are_422(servers, body, words):
    client, _ = servers["2d"]
    r = client.post("/v1/query/batch", content=body, headers={"content-type": NPY})
    assert r.status_code == 422, (words, r.text)
    assert words in r.json()["detail"]
    assert client.get("/healthz").status_code == 200


def test_bad_3d_binary_batches_are_422(servers):
    client, _ = servers["3d"]
    r = client.post("/v1/query/batch", content=_npy(np.zeros((2, 2))),
                    headers={"content-type": NPY})
    assert r.status_code == 422 and "this is a 3-D table" in r.json()["detail"]
    rec = np.zeros(2, dtype=[("x", "<f8"), ("xdot", "<f8"), ("y", "<f8"), ("ydot", "<f8"),
                             ("stance", "u1")])
    r = client.post("/v1/query/batch", content=_npy(rec), headers={"content-type": NPY})
    assert r.status_code == 200  # a stance column is a 3-D table's
    rec["stance"] = [0, 2]
    r = client.post("/v1/query/batch", content=_npy(rec), headers={"content-type": NPY})
    assert r.status_code == 422 and "stance must be 0 (right) or 1 (left)" in r.json()["detail"]


def test_openapi_documents_the_binary_form(servers):
    client, _ = servers["2d"]
    spec = client.get("/openapi.json").json()["paths"]["/v1/query/batch"]["post"]
    assert set(spec["requestBody"]["content"]) == {"application/json", NPY}
    assert NPY in spec["responses"]["200"]["content"]
