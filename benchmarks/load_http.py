"""HTTP load benchmark: wrk against a running `lutserve serve` over loopback.

Run: python benchmarks/load_http.py [TABLE] [--duration 10] [--connections 16]

Starts `lutserve serve TABLE` (one worker) on a free loopback port, checks
each request body once, then drives it with wrk (Debian package `wrk`;
`apt-get install wrk`) for: single queries answered from the table, single
queries on the live path, and batches of 10,000 states (that server with
--no-metrics and no token); then single table answers against two servers
side by side, one plain and one with metrics (the default) and
--token-file (every request carrying the bearer token), in alternating
short rounds. Prints requests/s,
p50/p99 latency and errors. Every load is bounded in time and stops by
itself; traffic only goes to 127.0.0.1. The answers are checked first
against an independent reference: the batch's table rows against scipy's
RegularGridInterpolator on the table's arrays.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import secrets
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import tomllib
import urllib.request
from pathlib import Path
from typing import Any

import numpy as np
from _machine import start_server
from scipy.interpolate import RegularGridInterpolator

from lutgen import generate, parse_config
from lutserve import Policy

ROOT = Path(__file__).resolve().parents[1]


def _ms(text: str) -> float:
    m = re.match(r"([\d.]+)(us|ms|s)", text)
    if not m:
        return float("nan")
    value, unit = float(m.group(1)), m.group(2)
    return value / 1000 if unit == "us" else value * 1000 if unit == "s" else value


def _wrk_script(tmp: Path, body: str, token: str | None = None) -> Path:
    """A wrk script that POSTs ``body`` as JSON (with the bearer token)."""
    script = tmp / "post.lua"
    (tmp / "body.json").write_text(body)
    auth = f'wrk.headers["Authorization"] = "Bearer {token}"\n' if token else ""
    script.write_text(
        'wrk.method = "POST"\n'
        'wrk.headers["Content-Type"] = "application/json"\n' + auth +
        f'local f = io.open("{tmp / "body.json"}", "r")\n'
        "wrk.body = f:read(\"*a\")\nf:close()\n")
    return script


def _wrk_counts(out: str) -> tuple[int, int]:
    """Requests and failures (non-2xx responses and socket errors) of a wrk run."""
    total = int(re.search(r"(\d+) requests in", out).group(1))  # type: ignore[union-attr]
    non2xx = re.search(r"Non-2xx or 3xx responses: (\d+)", out)
    sock = re.search(r"Socket errors: connect (\d+), read (\d+), write (\d+), timeout (\d+)", out)
    errors = (int(non2xx.group(1)) if non2xx else 0) + (
        sum(int(g) for g in sock.groups()) if sock else 0)
    return total, errors


def _wrk(url: str, body: str, duration: int, connections: int, tmp: Path,
         token: str | None = None) -> dict[str, float]:
    script = _wrk_script(tmp, body, token)
    out = subprocess.run(["wrk", "-t1", f"-c{connections}", f"-d{duration}s", "--latency",
                          "-s", str(script), url], capture_output=True, text=True,
                         timeout=duration + 60).stdout
    rps = float(re.search(r"Requests/sec:\s+([\d.]+)", out).group(1))  # type: ignore[union-attr]
    p50 = _ms(re.search(r"50%\s+(\S+)", out).group(1))  # type: ignore[union-attr]
    p99 = _ms(re.search(r"99%\s+(\S+)", out).group(1))  # type: ignore[union-attr]
    total, errors = _wrk_counts(out)
    return {"rps": rps, "requests": total, "p50_ms": p50, "p99_ms": p99, "errors": errors}


def _end_to_end(base: str, pol: Policy, n: int) -> dict[str, float]:
    """One batch of ``n`` states as JSON and as .npy, timed as a client sees
    it (encoding, the request, decoding the answer); the answers compared."""
    import io

    rng = np.random.default_rng(5)
    axes = pol.table.axes[:pol.state_dims]
    st = rng.uniform([a[0] for a in axes], [a[-1] for a in axes], (n, pol.state_dims))
    url = base + "/v1/query/batch"
    fields = ("T_s0", "T_s1", "p_x", "p_y") if pol.is_3d else ("T_s0", "T_s1", "p")

    def as_json() -> np.ndarray:
        req = urllib.request.Request(url, data=json.dumps({"states": st.tolist()}).encode(),
                                     headers={"Content-Type": "application/json"})
        with urllib.request.urlopen(req, timeout=60) as r:
            a = json.loads(r.read())
        return np.column_stack([a[k] for k in fields])

    def as_npy() -> np.ndarray:
        buf = io.BytesIO()
        np.save(buf, st, allow_pickle=False)
        req = urllib.request.Request(url, data=buf.getvalue(),
                                     headers={"Content-Type": "application/x-npy"})
        with urllib.request.urlopen(req, timeout=60) as r:
            a = np.load(io.BytesIO(r.read()), allow_pickle=False)
        return np.column_stack([a[k] for k in fields])

    out = {}
    answers = {}
    for name, fn in (("json", as_json), ("npy", as_npy)):
        best = float("inf")
        for _ in range(5):
            t = time.perf_counter()
            answers[name] = fn()
            best = min(best, time.perf_counter() - t)
        out[f"{name}_ms"] = best * 1e3
    assert answers["json"].tobytes() == answers["npy"].tobytes(), "binary != JSON answers"
    return out


def _reloads(table: str, other: str, n: int, connections: int, tmp: Path,
             body: dict[str, float]) -> dict[str, Any]:
    """``n`` SIGHUP reloads under wrk load, the served symlink swapped
    between two tables each time: wrk's errors and each reload's latency
    (SIGHUP to /readyz reporting the new hash)."""
    link = tmp / "served.zarr"
    targets = [Path(table).resolve(), Path(other).resolve()]
    link.symlink_to(targets[0])
    hashes = [Policy.open(t, warm=False).table.attrs["table_hash"] for t in targets]
    server, base = start_server(str(link))
    script = _wrk_script(tmp, json.dumps(body))
    seconds = 3 + 2 * n
    wrk = subprocess.Popen(["wrk", "-t1", f"-c{connections}", f"-d{seconds}s", "-s", str(script),
                            base + "/v1/query"], stdout=subprocess.PIPE, text=True)
    latencies = []
    try:
        time.sleep(1.0)
        for k in range(n):
            new = (k + 1) % 2
            tmp_link = tmp / "served.new"
            tmp_link.symlink_to(targets[new])
            os.replace(tmp_link, link)
            t0 = time.perf_counter()
            server.send_signal(signal.SIGHUP)
            while True:
                with urllib.request.urlopen(f"{base}/readyz", timeout=5) as r:
                    if json.loads(r.read())["table_hash"] == hashes[new]:
                        break
                time.sleep(0.005)
            latencies.append(time.perf_counter() - t0)
            time.sleep(0.8)
        out = wrk.communicate(timeout=seconds + 60)[0]
    finally:
        server.terminate()
        server.wait(timeout=20)
    total, errors = _wrk_counts(out)
    return {"latencies": latencies, "requests": total, "errors": errors}


def _in_process(pol: Policy, body: dict[str, float], n: int, rounds: int) -> dict[str, float]:
    """Microseconds of server work per single query: the ASGI app called
    directly (no sockets, no HTTP parsing, no client), plain and with
    metrics and a token, in alternating rounds; the best round of each."""
    import asyncio

    from lutserve import create_app

    token = secrets.token_urlsafe(32)
    apps = {"plain": (create_app(policy=pol, metrics=False), []),
            "metrics + token": (create_app(policy=pol, token=token),
                                [(b"authorization", f"Bearer {token}".encode())])}
    payload = json.dumps(body).encode()

    async def call(app: Any, extra: list[tuple[bytes, bytes]]) -> int:
        scope = {"type": "http", "asgi": {"version": "3.0"}, "http_version": "1.1",
                 "method": "POST", "scheme": "http", "path": "/v1/query",
                 "raw_path": b"/v1/query", "query_string": b"", "root_path": "",
                 "headers": [(b"host", b"bench"), (b"content-type", b"application/json"),
                             (b"content-length", str(len(payload)).encode()), *extra],
                 "client": ("127.0.0.1", 1), "server": ("127.0.0.1", 80), "state": {}}
        sent = False
        status = 0

        async def receive() -> dict[str, Any]:
            nonlocal sent
            if not sent:
                sent = True
                return {"type": "http.request", "body": payload, "more_body": False}
            await asyncio.sleep(3600)
            return {"type": "http.disconnect"}

        async def send(message: dict[str, Any]) -> None:
            nonlocal status
            if message["type"] == "http.response.start":
                status = message["status"]

        await app(scope, receive, send)
        return status

    async def run() -> dict[str, float]:
        best = {k: float("inf") for k in apps}
        for app, _ in apps.values():
            await app.router.lifespan_context(app).__aenter__()
        for _ in range(rounds):
            for name, (app, extra) in apps.items():
                for _ in range(100):
                    assert await call(app, extra) == 200
                t0 = time.perf_counter()
                for _ in range(n):
                    await call(app, extra)
                best[name] = min(best[name], (time.perf_counter() - t0) / n * 1e6)
        return best

    return asyncio.run(run())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("table", nargs="?", default="tables/paper.zarr")
    ap.add_argument("--duration", type=int, default=10, help="seconds per load (default 10)")
    ap.add_argument("--connections", type=int, default=16)
    ap.add_argument("--ab-rounds", type=int, default=6,
                    help="alternating rounds of the metrics + token comparison (default 6)")
    ap.add_argument("--ab-seconds", type=int, default=3, help="seconds per round (default 3)")
    ap.add_argument("--reload-other", default=None, metavar="TABLE2",
                    help="the table swapped in and out by the reload test (default: "
                    "tables/paper.toml rebuilt with L_max = 0.45 m into a temporary folder)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    if shutil.which("wrk") is None:
        sys.exit("wrk is not installed: apt-get install wrk")

    pol = Policy.open(args.table)
    rng = np.random.default_rng(0)
    x, v = pol.table.axes
    st = np.column_stack([rng.uniform(x[0], x[-1], 50_000), rng.uniform(v[0], v[-1], 50_000)])
    plans = pol.query_batch(st)
    table_state = st[plans.source == "table"][0]
    live_state = st[plans.reason == "critical_line"][0]
    batch = st[:10_000]
    bodies = {
        "single, table answer": ("/v1/query", {"x": table_state[0], "xdot": table_state[1]}),
        "single, live (critical line)": ("/v1/query", {"x": live_state[0],
                                                        "xdot": live_state[1]}),
        "batch of 10,000 states": ("/v1/query/batch", {"states": batch.tolist()}),
    }
    server, base = start_server(args.table, "--no-metrics")
    results = {}
    try:
        with tempfile.TemporaryDirectory() as tmp:
            for name, (path, body) in bodies.items():
                text = json.dumps(body)
                req = urllib.request.Request(base + path, data=text.encode(),
                                             headers={"Content-Type": "application/json"})
                with urllib.request.urlopen(req, timeout=30) as r:
                    answer = json.loads(r.read())
                assert r.status == 200, name
                if path == "/v1/query":
                    assert answer["source"] == ("table" if "table" in name else "live"), answer
                else:
                    rows = np.array(answer["source"]) == "table"
                    got = np.column_stack([answer[k] for k in ("T_s0", "T_s1", "p")])[rows]
                    ref = RegularGridInterpolator(tuple(pol.table.axes),
                                                  pol.table.values)(batch[rows])
                    diff = float(np.max(np.abs(got - ref)))
                    assert diff < 1e-12, diff
                    print(f"batch answers: {rows.sum()} table rows within {diff:.2g} of RGI",
                          file=sys.stderr)
                # one batch at a time: the latency of a batch, not of a queue
                conns = args.connections if path == "/v1/query" else 1
                results[name] = _wrk(base + path, text, args.duration, conns, Path(tmp))
        big = _end_to_end(base, pol, 100_000)
    finally:
        server.terminate()
        server.wait(timeout=20)
    # the cost of metrics and a token: a plain server (today's configuration)
    # and one that counts every request and plan for /metrics and checks a
    # bearer token, loaded in turn, short rounds alternating, so that the
    # machine's drift hits both alike; the ratio of the medians
    token = secrets.token_urlsafe(32)
    path, body = bodies["single, table answer"]
    ab: dict[str, list[float]] = {"plain": [], "metrics + token": []}
    with tempfile.TemporaryDirectory() as tmp:
        (Path(tmp) / "token").write_text(token)
        plain, plain_url = start_server(args.table, "--no-metrics")
        guarded, guarded_url = start_server(args.table, "--token-file", str(Path(tmp) / "token"))
        try:
            for _ in range(args.ab_rounds):
                for name, url, tok in (("plain", plain_url, None),
                                       ("metrics + token", guarded_url, token)):
                    r = _wrk(url + path, json.dumps(body), args.ab_seconds, args.connections,
                             Path(tmp), tok)
                    assert r["errors"] == 0, (name, r)
                    ab[name].append(r["rps"])
        finally:
            for srv in (plain, guarded):
                srv.terminate()
                srv.wait(timeout=20)

    inproc = _in_process(pol, bodies["single, table answer"][1], 2000, 8)
    with tempfile.TemporaryDirectory() as tmp:
        other = args.reload_other
        if other is None:  # the table rebuilt for another robot: L_max 0.45 m
            other = str(Path(tmp) / "rebuilt.zarr")
            raw = tomllib.loads(Path(ROOT / "tables/paper.toml").read_text())
            raw["params"]["L_max"] = 0.45
            generate(parse_config(raw), other, progress=False)
        reload_stats = _reloads(args.table, other, 10, args.connections, Path(tmp),
                                bodies["single, table answer"][1])

    if args.json:
        print(json.dumps(results, indent=2))
        return
    print(f"lutserve serve {args.table}, 1 worker, wrk -t1 over loopback, {args.duration} s each, "
          f"{os.cpu_count()} cores shared by server and load generator")
    print(f"{'load':32s} {'req/s':>9s} {'p50 ms':>8s} {'p99 ms':>8s} {'requests':>9s} "
          f"{'errors':>7s}")
    for name, r in results.items():
        print(f"{name:32s} {r['rps']:9.0f} {r['p50_ms']:8.2f} {r['p99_ms']:8.2f} "
              f"{r['requests']:9d} {r['errors']:7d}")
    med = {k: float(np.median(v)) for k, v in ab.items()}
    rounds = [b / a for a, b in zip(ab["plain"], ab["metrics + token"], strict=True)]
    print(f"single table answers, {args.ab_rounds} alternating rounds of {args.ab_seconds} s: "
          f"plain (--no-metrics, no token) median {med['plain']:.0f} req/s, metrics + token "
          f"median {med['metrics + token']:.0f} req/s: {med['metrics + token'] / med['plain']:.0%}"
          f" (rounds {min(rounds):.0%} to {max(rounds):.0%}; goal >= 90%)")
    print(f"server work per single query (the ASGI app called directly; best of 8 rounds of "
          f"2000): plain {inproc['plain']:.1f} us, metrics + token "
          f"{inproc['metrics + token']:.1f} us (+{inproc['metrics + token'] - inproc['plain']:.1f}"
          f" us: {inproc['plain'] / inproc['metrics + token']:.0%} of the plain rate)")
    if reload_stats is not None:
        lat = np.array(reload_stats["latencies"]) * 1e3
        print(f"10 reloads (SIGHUP, {args.table} <-> {args.reload_other or 'its rebuild'}) "
              "under wrk load: "
              f"{reload_stats['errors']} failed of {reload_stats['requests']} requests; "
              f"SIGHUP to the new hash on /readyz: median {np.median(lat):.0f} ms, "
              f"max {lat.max():.0f} ms")
    print(f"one batch of 100,000 uniform states, end to end (encode, POST, decode; best of 5): "
          f"JSON {big['json_ms']:.1f} ms, binary .npy {big['npy_ms']:.1f} ms "
          f"({big['json_ms'] / big['npy_ms']:.1f}x), the same answers")


if __name__ == "__main__":
    main()
