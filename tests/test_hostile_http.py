"""Thousands of hostile requests against a real uvicorn server on loopback,
across every endpoint that takes input: random bytes, crafted ``.npy``
headers, extreme numbers, malformed JSON, odd paths. None may get a 5xx, and
the server answers a good request afterwards."""

import io
import json
import struct

import httpx
import numpy as np
import pytest
from _server import serving

from lutserve import create_app

# slow: deselected by `bash scripts/check --fast`
pytestmark = pytest.mark.slow

NPY = "application/x-npy"
EXTREME = [0.0, -0.0, 1e308, -1e308, 5e-324, -5e-324, 1e-300, 1e15, -1e15, 2.0**53, 3.0,
           -7.5, 0.04, -0.12]
JSON_EXTREME = ["1e400", "-1e400", "NaN", "Infinity", "-Infinity", "1" * 400, "-0", "0.0e0",
                "true", "null", '"0.1"', "[]", "{}", "1e-400"]


def _header(descr, fortran, shape, version=1, pad=None) -> bytes:
    text = repr({"descr": descr, "fortran_order": fortran, "shape": shape})
    if pad is not None:
        text += " " * pad
    raw = text.encode("latin1") + b"\n"
    if version == 1:
        return b"\x93NUMPY\x01\x00" + struct.pack("<H", len(raw)) + raw
    return b"\x93NUMPY" + bytes([version, 0]) + struct.pack("<I", len(raw)) + raw


def _npy(arr) -> bytes:
    buf = io.BytesIO()
    np.save(buf, arr, allow_pickle=False)
    return buf.getvalue()


def _binary_bodies(rng, n):
    shapes = [(99999999999, 2), (500000000, 2), (2**63 - 1, 2), (-1, 2), (3, -2), (3,),
              (3, 2, 1), (), (0, 2), (3, 2), (100001, 2), (2, 10**12), (1.5, 2), ("a", 2)]
    descrs = ["<f8", ">f8", "<f4", "|O", "<i8", "|u1", "<c16", "|V0", "<U3", "S0",
              [("x", "<f8"), ("xdot", "<f8")], [("x", "|O")], "nonsense", "<f8\x00",
              [("x", "<f8"), ("xdot", ("<f8", (10**9,)))]]
    for _ in range(n):
        kind = rng.integers(0, 6)
        if kind == 0:  # random bytes, with or without the magic
            body = rng.bytes(int(rng.integers(0, 400)))
            if rng.random() < 0.6:
                body = b"\x93NUMPY" + body
        elif kind == 1:  # a crafted header, a body of any length
            shape = shapes[rng.integers(len(shapes))]
            descr = descrs[rng.integers(len(descrs))]
            head = _header(descr, bool(rng.random() < 0.3), shape,
                           version=int(rng.choice([1, 2, 3, 7])))
            body = head + rng.bytes(int(rng.integers(0, 200)))
        elif kind == 2:  # a header of the wrong length, or a huge one
            head = _header("<f8", False, (3, 2), pad=int(rng.choice([0, 5000, 60000])),
                           version=int(rng.choice([1, 2])))
            cut = int(rng.integers(8, len(head) + 1))
            body = head[:cut] if rng.random() < 0.5 else head + b"\0" * 48
        elif kind == 3:  # real arrays of extreme numbers, any shape
            k = int(rng.integers(1, 40))
            cols = int(rng.choice([1, 2, 3, 4]))
            arr = rng.choice(EXTREME, size=(k, cols))
            if rng.random() < 0.2:
                arr[rng.integers(k), 0] = rng.choice([np.nan, np.inf, -np.inf])
            body = _npy(arr if rng.random() < 0.8 else np.asfortranarray(arr))
        elif kind == 4:  # structured arrays with extreme columns
            k = int(rng.integers(1, 30))
            fields = [("x", "<f8"), ("xdot", "<f8"), ("t_elapsed", "<f8"), ("v_d", "<f8"),
                      ("stance", "u1"), ("y", "<f8"), ("ydot", "<f8")]
            pick = [f for f in fields if rng.random() < 0.7]
            rec = np.zeros(k, dtype=pick or [("x", "<f8")])
            for name in rec.dtype.names:
                rec[name] = (rng.integers(0, 256, k) if name == "stance"
                             else rng.choice(EXTREME, size=k))
            body = _npy(rec)
        else:  # a real array, then truncated or extended
            body = _npy(rng.choice(EXTREME, size=(int(rng.integers(1, 50)), 2)))
            body = body[:int(rng.integers(0, len(body)))] if rng.random() < 0.5 else \
                body + rng.bytes(int(rng.integers(1, 64)))
        yield body


def _json_bodies(rng, n, keys):
    for _ in range(n):
        kind = rng.integers(0, 4)
        if kind == 0:
            yield rng.bytes(int(rng.integers(0, 300)))
        elif kind == 1:  # valid JSON shapes with extreme literals spliced in
            parts = []
            for k in keys:
                if rng.random() < 0.8:
                    v = JSON_EXTREME[rng.integers(len(JSON_EXTREME))] if rng.random() < 0.5 \
                        else repr(float(rng.choice(EXTREME)))
                    parts.append(f'"{k}": {v}')
            yield ("{" + ", ".join(parts) + "}").encode()
        elif kind == 2:  # nesting and wrong containers
            depth = int(rng.integers(1, 3000))
            yield ("[" * depth + "]" * depth).encode() if rng.random() < 0.5 else \
                ('{"states": ' + "[" * depth + "1" + "]" * depth + "}").encode()
        else:  # numbers in valid places
            vals = {k: float(rng.choice(EXTREME)) for k in keys if rng.random() < 0.8}
            yield json.dumps(vals).encode()


def _batch_json_bodies(rng, n):
    for _ in range(n):
        k = int(rng.integers(1, 20))
        width = int(rng.choice([1, 2, 3, 4, 5]))
        states = [[JSON_EXTREME[rng.integers(len(JSON_EXTREME))] if rng.random() < 0.1
                   else repr(float(rng.choice(EXTREME))) for _ in range(width)]
                  for _ in range(k)]
        text = "[" + ",".join("[" + ",".join(r) + "]" for r in states) + "]"
        extra = ""
        if rng.random() < 0.5:
            extra += ', "t_elapsed": ' + (JSON_EXTREME[rng.integers(len(JSON_EXTREME))]
                                          if rng.random() < 0.5 else
                                          json.dumps(rng.choice(EXTREME, k).tolist()))
        if rng.random() < 0.3:
            extra += ', "stance": ' + json.dumps(rng.choice(["left", "right", "up"], k).tolist())
        yield ('{"states": ' + text + extra + "}").encode()


def _field_paths(rng, n):
    names = ["T_s0", "T_s1", "p", "p_x", "p_y", "cost", "reason", "flag", "..", "%00",
             "a" * 300, "T_s0;drop", "\u00e9", "source"]
    ints = ["0", "1", "-1", "7", str(10**30), "1e3", "x", "", "2147483648", "-0"]
    for _ in range(n):
        params = {k: ints[rng.integers(len(ints))]
                  for k in ("x", "xdot", "y", "ydot", "t_elapsed", "v_d") if rng.random() < 0.3}
        if rng.random() < 0.5:
            params["plane"] = str(rng.choice(["sagittal", "lateral", "frontal", "", "0"]))
        yield names[rng.integers(len(names))], params


@pytest.fixture(scope="module")
def servers(paper_small_table, table_3d):
    with serving(create_app(paper_small_table)) as a, serving(create_app(table_3d)) as b:
        yield {"2d": a, "3d": b}


def test_no_hostile_request_gets_a_server_error(servers):
    rng = np.random.default_rng(26)
    sent = 0
    bad: list[tuple[str, int, bytes]] = []

    def check(r, what, body=b""):
        nonlocal sent
        sent += 1
        if r.status_code >= 500:
            bad.append((what, r.status_code, body[:200]))

    for kind, url in servers.items():
        with httpx.Client(base_url=url, timeout=60) as c:
            for body in _binary_bodies(rng, 1400):
                check(c.post("/v1/query/batch", content=body, headers={"content-type": NPY}),
                      f"{kind} npy", body)
            for body in _batch_json_bodies(rng, 350):
                check(c.post("/v1/query/batch", content=body,
                             headers={"content-type": "application/json"}),
                      f"{kind} batch json", body)
            for body in _json_bodies(rng, 350, ("x", "xdot", "y", "ydot", "t_elapsed", "v_d",
                                                "stance")):
                check(c.post("/v1/query", content=body,
                             headers={"content-type": "application/json"}),
                      f"{kind} query", body)
            for body in _json_bodies(rng, 120, ("onset", "duration", "accel", "accel_y",
                                                "t_end", "controller")):
                check(c.post("/v1/simulate", content=body,
                             headers={"content-type": "application/json"}),
                      f"{kind} simulate", body)
            for name, params in _field_paths(rng, 300):
                check(c.get(f"/v1/table/field/{name}", params=params),
                      f"{kind} field {name} {params}")
            assert c.get("/healthz").status_code == 200
            ok = c.post("/v1/query", json={"x": 0.04, "xdot": -0.12} if kind == "2d" else
                        {"x": 0.0, "xdot": 0.5, "y": 0.05, "ydot": 0.1})
            assert ok.status_code == 200, ok.text
    assert sent >= 5000
    assert not bad, f"{len(bad)} of {sent} hostile requests got a 5xx: {bad[:5]}"
