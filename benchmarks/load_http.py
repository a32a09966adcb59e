"""HTTP load benchmark: wrk against a running `lutserve serve` over loopback.

Run: python benchmarks/load_http.py [TABLE] [--duration 10] [--connections 16]

Starts `lutserve serve TABLE` (one worker) on a free loopback port, checks
each request body once, then drives it with wrk (Debian package `wrk`;
`apt-get install wrk`) for: single queries answered from the table, single
queries on the live path, and batches of 10,000 states (that server with
--no-metrics and no token); then the single table-answer load again against
a second server with metrics (the default) and --token-file, every request
carrying the bearer token. Prints requests/s,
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
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

import numpy as np
from scipy.interpolate import RegularGridInterpolator

from lutserve import Policy


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _ms(text: str) -> float:
    m = re.match(r"([\d.]+)(us|ms|s)", text)
    if not m:
        return float("nan")
    value, unit = float(m.group(1)), m.group(2)
    return value / 1000 if unit == "us" else value * 1000 if unit == "s" else value


def _wrk(url: str, body: str, duration: int, connections: int, tmp: Path,
         token: str | None = None) -> dict[str, float]:
    script = tmp / "post.lua"
    (tmp / "body.json").write_text(body)
    auth = f'wrk.headers["Authorization"] = "Bearer {token}"\n' if token else ""
    script.write_text(
        'wrk.method = "POST"\n'
        'wrk.headers["Content-Type"] = "application/json"\n' + auth +
        f'local f = io.open("{tmp / "body.json"}", "r")\n'
        "wrk.body = f:read(\"*a\")\nf:close()\n")
    out = subprocess.run(["wrk", "-t1", f"-c{connections}", f"-d{duration}s", "--latency",
                          "-s", str(script), url], capture_output=True, text=True,
                         timeout=duration + 60).stdout
    rps = float(re.search(r"Requests/sec:\s+([\d.]+)", out).group(1))  # type: ignore[union-attr]
    total = int(re.search(r"(\d+) requests in", out).group(1))  # type: ignore[union-attr]
    p50 = _ms(re.search(r"50%\s+(\S+)", out).group(1))  # type: ignore[union-attr]
    p99 = _ms(re.search(r"99%\s+(\S+)", out).group(1))  # type: ignore[union-attr]
    non2xx = re.search(r"Non-2xx or 3xx responses: (\d+)", out)
    sock = re.search(r"Socket errors: connect (\d+), read (\d+), write (\d+), timeout (\d+)", out)
    errors = (int(non2xx.group(1)) if non2xx else 0) + (
        sum(int(g) for g in sock.groups()) if sock else 0)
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


def _start(table: str, *extra: str) -> tuple[subprocess.Popen[bytes], str]:
    """`lutserve serve TABLE` (one worker) on a free loopback port, once ready."""
    port = _free_port()
    server = subprocess.Popen([sys.executable, "-m", "lutserve.cli", "serve", table,
                               "--port", str(port), "--workers", "1", *extra],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    base = f"http://127.0.0.1:{port}"
    deadline = time.time() + 60
    while True:
        try:
            with urllib.request.urlopen(f"{base}/readyz", timeout=2) as r:
                if r.status == 200:
                    return server, base
        except OSError:
            pass
        if time.time() > deadline or server.poll() is not None:
            server.kill()
            sys.exit("the server did not become ready")
        time.sleep(0.2)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("table", nargs="?", default="tables/paper.zarr")
    ap.add_argument("--duration", type=int, default=10, help="seconds per load (default 10)")
    ap.add_argument("--connections", type=int, default=16)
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
    # today's configuration first: no metrics, no token
    server, base = _start(args.table, "--no-metrics")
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
    # the same single-query load against a server that counts every request
    # and plan for /metrics and requires a bearer token
    token = secrets.token_urlsafe(32)
    with tempfile.TemporaryDirectory() as tmp:
        (Path(tmp) / "token").write_text(token)
        server, base = _start(args.table, "--token-file", str(Path(tmp) / "token"))
        try:
            path, body = bodies["single, table answer"]
            results["single, table answer, metrics + token"] = _wrk(
                base + path, json.dumps(body), args.duration, args.connections, Path(tmp), token)
        finally:
            server.terminate()
            server.wait(timeout=20)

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
    a, b = results["single, table answer"], results["single, table answer, metrics + token"]
    print(f"with /metrics and a bearer token (--token-file): {b['rps'] / a['rps']:.0%} of the "
          "single-query rate without (--no-metrics, no token; goal >= 90%)")
    print(f"one batch of 100,000 uniform states, end to end (encode, POST, decode; best of 5): "
          f"JSON {big['json_ms']:.1f} ms, binary .npy {big['npy_ms']:.1f} ms "
          f"({big['json_ms'] / big['npy_ms']:.1f}x), the same answers")


if __name__ == "__main__":
    main()
