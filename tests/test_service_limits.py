"""The service under abuse (lutserve/server/_simpool.py, _protocol.py,
_middleware.py): simulations in worker processes of their own, their
limits, request deadlines and the connection cap. Real ``lutserve serve``
processes on loopback, real sockets, real worker processes."""

import asyncio
import http.client
import json
import math
import os
import socket
import threading
import time

import httpx
import pytest
from _server import served, serving

from lutgen import InputError
from lutserve import Policy
from lutserve.server import SimulateLimits, create_app
from lutserve.server._simpool import RefusedError, SimulationPool, simulate_answer

pytestmark = pytest.mark.slow

_LONG = {"controller": "holistic", "t_end": 10.0}


def _key(table, pol=None):
    pol = pol or Policy.open(table)
    return (str(table), pol.live, pol.time_shift, pol.table.attrs.get("table_hash"))


def _raw(port, data, wait=15.0):
    """Send ``data`` and read until the server closes: (seconds, bytes)."""
    s = socket.create_connection(("127.0.0.1", port))
    s.settimeout(wait)
    t0 = time.perf_counter()
    s.sendall(data)
    out = b""
    try:
        while chunk := s.recv(4096):
            out += chunk
    finally:
        s.close()
    return time.perf_counter() - t0, out


# --- the pool, in-process ----------------------------------------------------

def test_the_pool_answers_as_the_simulation_does_and_reopens_a_new_table(
        paper_small_table, phase_table):
    async def go():
        pool = SimulationPool(SimulateLimits(workers=1))
        try:
            a = await pool.run("c", _key(paper_small_table), _LONG)
            b = await pool.run("c", _key(phase_table), {"t_end": 3.0})
            return a, b, [w.proc.pid for w in pool._all]
        finally:
            pool.close()

    a, b, pids = asyncio.run(go())
    # the bytes the serving process would have answered itself
    from lutserve.server._simpool import SimulateRequest

    assert a == simulate_answer(Policy.open(paper_small_table),
                                SimulateRequest.model_validate(_LONG))
    assert b == simulate_answer(Policy.open(phase_table),
                                SimulateRequest.model_validate({"t_end": 3.0}))
    assert pids and os.getpid() not in pids


def test_a_client_over_its_limit_and_a_full_queue_are_refused():
    """Decided before the first await, so the order of the calls decides:
    client a's second request is over its limit of 1; with one worker and a
    queue of 1, the third client's request finds both taken."""
    events = []

    async def go():
        pool = SimulationPool(SimulateLimits(workers=1, queue=1, per_client=1, hold=0.0),
                              observe=lambda e, v: events.append((e, v)))
        key = ("/nonexistent.zarr", "sequential", False, "h")
        try:
            return await asyncio.gather(pool.run("a", key, {}), pool.run("a", key, {}),
                                        pool.run("b", key, {}), pool.run("c", key, {}),
                                        return_exceptions=True)
        finally:
            pool.close()

    got = asyncio.run(go())
    assert all(isinstance(g, RefusedError) for g in got), got
    # the table does not exist: the admitted ones fail in the worker, a 500
    # that names the error; the others never reach a worker
    assert [g.status for g in got] == [500, 429, 500, 429], [(g.status, g.detail) for g in got]
    assert got[1].reason == "client_limit" and got[3].reason == "busy"
    assert got[0].detail.startswith("the simulation failed: TableError"), got[0].detail
    assert ("result", "client_limit") in events and ("result", "busy") in events
    assert ("queued", 1) in events and ("running", 1) in events


def test_a_simulation_past_its_time_limit_is_504_and_its_worker_replaced(paper_small_table):
    async def go():
        pool = SimulationPool(SimulateLimits(workers=1, time_limit=0.005))
        try:
            pool._start()
            first = [w.proc for w in pool._all]
            try:
                await pool.run("c", _key(paper_small_table), _LONG)
            except RefusedError as exc:
                err = exc
            await asyncio.sleep(0.2)
            now = [w.proc for w in pool._all]
            return err, first, now, [p.is_alive() for p in first + now]
        finally:
            pool.close()

    err, first, now, alive = asyncio.run(go())
    assert err.status == 504 and "time limit of 0.005 s" in err.detail
    assert len(now) == 1 and now[0] is not first[0] and alive == [False, True]


def test_a_worker_that_dies_is_a_500_and_replaced(paper_small_table):
    events = []

    async def go():
        pool = SimulationPool(SimulateLimits(workers=1),
                              observe=lambda e, v: events.append((e, v)))
        try:
            pool._start()
            first = pool._all[0].proc
            job = asyncio.ensure_future(pool.run("c", _key(paper_small_table), _LONG))
            await asyncio.sleep(0.3)  # the worker still opening the table
            first.kill()
            try:
                await job
            except RefusedError as exc:
                err = exc
            second = pool._all[0].proc
            second.kill()  # and one that dies while idle
            second.join()
            try:
                await pool.run("c", _key(paper_small_table), _LONG)
            except RefusedError as exc:
                err2 = exc
            return err, err2, [first, second], pool._all[0].proc, pool._all[0].proc.is_alive()
        finally:
            pool.close()

    err, err2, dead, now, alive = asyncio.run(go())
    assert err.status == 500 and "died" in err.detail
    assert err2.status == 500 and "died" in err2.detail
    assert now not in dead and alive and events.count(("result", "failed")) == 2


@pytest.mark.parametrize("kw", [
    {"workers": -1}, {"workers": 65}, {"workers": True}, {"workers": "2"}, {"workers": 1.0},
    {"queue": -2}, {"queue": 100_001}, {"queue": 0.5}, {"per_client": 0}, {"per_client": None},
    {"time_limit": 0}, {"time_limit": -1.0}, {"time_limit": math.nan}, {"time_limit": math.inf},
    {"time_limit": "30"}, {"time_limit": 3601}, {"hold": -0.1}, {"hold": math.nan},
    {"hold": 61}])
def test_bad_limits_are_refused(kw):
    with pytest.raises(InputError, match=next(iter(kw))):
        SimulateLimits(**kw)


@pytest.mark.parametrize("kw", [{"simulate": "on"}, {"simulate": 2},
                                {"request_timeout": 0}, {"request_timeout": math.nan},
                                {"request_timeout": True}, {"request_timeout": "10"},
                                {"request_timeout": 4000}])
def test_bad_service_limits_in_create_app_are_refused(paper_small_table, kw):
    with pytest.raises(InputError):
        create_app(paper_small_table, **kw)


@pytest.mark.parametrize("name,value", [
    ("LUTSERVE_SIMULATE", "many"), ("LUTSERVE_SIMULATE", "-1"), ("LUTSERVE_SIMULATE", "65"),
    ("LUTSERVE_SIMULATE_PER_CLIENT", "0"), ("LUTSERVE_SIMULATE_PER_CLIENT", "x"),
    ("LUTSERVE_SIMULATE_QUEUE", "-3"), ("LUTSERVE_SIMULATE_TIME_LIMIT", "nan"),
    ("LUTSERVE_SIMULATE_TIME_LIMIT", "soon"), ("LUTSERVE_REQUEST_TIMEOUT", "0"),
    ("LUTSERVE_REQUEST_TIMEOUT", "later")])
def test_bad_limits_in_the_workers_environment_are_refused(paper_small_table, monkeypatch,
                                                           name, value):
    from lutserve.server import app_from_env

    monkeypatch.setenv("LUTSERVE_TABLE", str(paper_small_table))
    monkeypatch.setenv(name, value)
    with pytest.raises(InputError, match=name):
        app_from_env()


@pytest.mark.parametrize("argv", [
    ["--simulate", "some"], ["--simulate", "0"], ["--simulate", "-2"], ["--simulate", "65"],
    ["--simulate"], ["--simulate-per-client", "0"], ["--simulate-per-client", "two"],
    ["--simulate-queue", "-1"], ["--simulate-time-limit", "0"],
    ["--simulate-time-limit", "nan"], ["--simulate-time-limit", "inf"],
    ["--request-timeout", "0"], ["--request-timeout", "-5"], ["--request-timeout", "soon"],
    ["--max-connections", "0"], ["--max-connections", "lots"]])
def test_bad_serve_limits_are_one_line_and_exit_2(paper_small_table, argv, capsys):
    from lutserve.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["serve", str(paper_small_table), *argv])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and "error:" in err and argv[0] in err


# --- a real server -----------------------------------------------------------

def _flood(port, n, stop, statuses):
    """``n`` clients, each from its own loopback address, looping on
    POST /v1/simulate until ``stop``."""
    def client(i):
        conn = http.client.HTTPConnection("127.0.0.1", port, timeout=60,
                                          source_address=(f"127.0.0.{2 + i}", 0))
        while not stop.is_set():
            conn.request("POST", "/v1/simulate", body=json.dumps(_LONG),
                         headers={"Content-Type": "application/json"})
            r = conn.getresponse()
            r.read()
            statuses.append(r.status)
        conn.close()

    threads = [threading.Thread(target=client, args=(i,), daemon=True) for i in range(n)]
    for t in threads:
        t.start()
    return threads


def _latencies(url, n):
    out = []
    with httpx.Client() as c:
        for _ in range(n):
            t = time.perf_counter()
            r = c.post(f"{url}/v1/query", json={"x": 0.03, "xdot": 0.3})
            out.append(time.perf_counter() - t)
            assert r.status_code == 200, r.text
    return sorted(out)


def test_queries_are_answered_within_a_bound_under_a_simulate_flood(paper_small_table, env):
    """16 clients looping on 10 s holistic walks beside 300 sequential
    queries: every query answered, the 90th percentile within 5x its value
    alone plus 10 ms (in the serving process the walks made it 20x), and
    no flood answer other than 200 or a held 429."""
    with served(paper_small_table, env) as (url, port):
        alone = _latencies(url, 300)
        stop, statuses = threading.Event(), []
        threads = _flood(port, 16, stop, statuses)
        time.sleep(2.5)  # the worker spawned and busy, the queue full
        loaded = _latencies(url, 300)
        stop.set()
        for t in threads:
            t.join(timeout=60)
        p90 = (alone[269], loaded[269])
        assert p90[1] <= 5 * p90[0] + 0.010, p90
        assert set(statuses) <= {200, 429} and statuses.count(200) >= 5, statuses
        metrics = httpx.get(f"{url}/metrics").text
        assert 'lutserve_simulations_total{result="ok"}' in metrics
        assert 'lutserve_simulations_total{result="busy"}' in metrics
        assert "lutserve_simulation_seconds_count" in metrics
        assert 'status="5' not in metrics


def test_a_second_simulation_of_one_client_is_held_then_429(paper_small_table, env):
    with served(paper_small_table, env, "--simulate-per-client", "1") as (url, port):
        with httpx.Client(timeout=60) as c:
            assert c.get(f"{url}/v1/simulate").json() == {
                "enabled": True, "workers": max(1, (os.cpu_count() or 1) // 2),
                "queue": 4 * max(1, (os.cpu_count() or 1) // 2), "per_client": 1,
                "time_limit": 30.0}
            first = threading.Thread(target=lambda: c.post(f"{url}/v1/simulate", json=_LONG))
            first.start()  # the first one also spawns the worker: seconds
            time.sleep(0.3)
            t = time.perf_counter()
            with httpx.Client(timeout=60) as c2:
                r = c2.post(f"{url}/v1/simulate", json={})
            held = time.perf_counter() - t
            first.join()
            assert r.status_code == 429 and r.headers["retry-after"] == "1", r.text
            assert "the limit is 1" in r.json()["detail"] and held >= 0.95
            assert c.post(f"{url}/v1/simulate", json={}).status_code == 200


def test_simulate_off_is_404_and_said(paper_small_table, env):
    with served(paper_small_table, env, "--simulate", "off") as (url, port):
        assert httpx.get(f"{url}/v1/simulate").json()["enabled"] is False
        r = httpx.post(f"{url}/v1/simulate", json={})
        assert r.status_code == 404 and "switched off" in r.json()["detail"]
        assert httpx.post(f"{url}/v1/query", json={"x": 0.0, "xdot": 0.3}).status_code == 200


def test_stalled_requests_get_408_within_the_deadline_and_close(paper_small_table, env):
    with served(paper_small_table, env, "--request-timeout", "1") as (url, port):
        body = (b"POST /v1/query HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                b"Content-Length: 40\r\n\r\n{\"x\": 0.0,")
        for data in (body, b"POST /v1/query HTTP/1.1\r\nHost: x\r\nContent-Le"):
            dt, out = _raw(port, data)
            assert out.startswith(b"HTTP/1.1 408 "), out
            assert b"connection: close" in out.lower() and 0.9 <= dt <= 3.0, (dt, out)
        # a connection that sends nothing is closed without an answer
        dt, out = _raw(port, b"")
        assert out == b"" and 0.9 <= dt <= 3.0
        # a whole request is answered, however close to the deadline
        dt, out = _raw(port, b"POST /v1/query HTTP/1.1\r\nHost: x\r\nContent-Length: 25\r\n"
                             b"Connection: close\r\n\r\n{\"x\": 0.0, \"xdot\": 0.3}  ")
        assert out.startswith(b"HTTP/1.1 200 "), out
        metrics = httpx.get(f"{url}/metrics").text
        assert 'path="/v1/query",status="408"' in metrics and 'status="5' not in metrics


def test_connections_past_the_cap_are_refused_at_once(paper_small_table, env):
    with served(paper_small_table, env, "--max-connections", "4",
                "--request-timeout", "30") as (url, port):
        held = [socket.create_connection(("127.0.0.1", port)) for _ in range(4)]
        try:
            for s in held:
                s.sendall(b"GET /healthz HTTP/1.1\r\nHost: x\r\n")  # half a request each
            time.sleep(0.3)
            dt, out = _raw(port, b"")
            assert out.startswith(b"HTTP/1.1 503 ") and b"retry-after: 1" in out, out
            assert dt < 1.0
        finally:
            for s in held:
                s.close()
        time.sleep(0.3)
        assert httpx.get(f"{url}/healthz").status_code == 200


def test_the_app_factory_takes_the_limits_in_process(paper_small_table):
    """create_app(simulate=...) over a plain uvicorn (tests/_server.py): the
    pool is the app's, the body deadline the middleware's."""
    app = create_app(paper_small_table, simulate=SimulateLimits(workers=0),
                     request_timeout=0.5)
    with serving(app) as url:
        assert httpx.post(f"{url}/v1/simulate", json={}).status_code == 404
        port = int(url.rsplit(":", 1)[1])
        dt, out = _raw(port, b"POST /v1/query HTTP/1.1\r\nHost: x\r\nContent-Length: 40\r\n"
                             b"\r\n{")
        assert out.startswith(b"HTTP/1.1 408 ") and dt < 3.0, out


def test_with_a_token_the_limit_is_the_tokens_whatever_the_address(paper_small_table, env,
                                                                   tmp_path):
    token = "t" * 32
    (tmp_path / "token").write_text(token)
    auth = {"Authorization": f"Bearer {token}", "Content-Type": "application/json"}

    def post(port, address):
        conn = http.client.HTTPConnection("127.0.0.1", port, timeout=60,
                                          source_address=(address, 0))
        conn.request("POST", "/v1/simulate", body=json.dumps(_LONG), headers=auth)
        r = conn.getresponse()
        out = (r.status, r.read())
        conn.close()
        return out

    with served(paper_small_table, env, "--simulate-per-client", "1",
                "--token-file", str(tmp_path / "token")) as (url, port):
        got = {}
        first = threading.Thread(target=lambda: got.setdefault("a", post(port, "127.0.0.2")))
        first.start()  # spawns the worker: seconds
        time.sleep(0.3)
        got["b"] = post(port, "127.0.0.3")
        first.join()
        assert got["a"][0] == 200 and got["b"][0] == 429, got["b"]


def test_several_serving_workers_take_the_limits(paper_small_table, env):
    """--workers 2: the limits reach each worker (the environment and
    uvicorn's config), the request deadline too."""
    with served(paper_small_table, env, "--workers", "2", "--simulate", "off",
                "--request-timeout", "1") as (url, port):
        for _ in range(6):  # either worker may answer
            with httpx.Client() as c:
                assert c.get(f"{url}/v1/simulate").json()["enabled"] is False
        for _ in range(2):
            dt, out = _raw(port, b"GET /healthz HTTP/1.1\r\nHost: x\r\n")
            assert out.startswith(b"HTTP/1.1 408 ") and 0.9 <= dt <= 3.0, (dt, out)
