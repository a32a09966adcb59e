"""The service under abuse: /v1/query alone, beside a /v1/simulate flood,
and beside thousands of stalled connections, side by side in one run.

Run: .venv/bin/python benchmarks/load_abuse.py [TABLE] [--duration 10]
     [--flood-clients 16] [--stalled 2000] [-- SERVE-OPTIONS...]

Starts `lutserve serve TABLE` (one worker, its default limits unless
SERVE-OPTIONS say otherwise) on a free loopback port and drives
/v1/query with wrk (Debian package `wrk`) three times, each for
``--duration`` seconds:

1. alone;
2. beside ``--flood-clients`` clients, each from its own loopback address
   (127.0.0.2, 127.0.0.3, ...: distinct clients to the server), each
   looping on ``POST /v1/simulate`` (holistic, 10 s walks) as fast as it
   is answered;
3. beside ``--stalled`` connections that each send half a request (half of
   them part of the headers, half the headers and part of a body) and
   wait; a connection the server closes is opened again at once, so that
   as many are stalled for the whole load.

Prints each load's requests/s and p50/p99 against the first, the flood's
answers by status, how long the server kept each stalled connection
against its request timeout, every 5xx (the query load, the flood, the
stalled connections and the server's own /metrics), and the serving
process's RSS and open file descriptors (and its simulation workers') at
the start and after each load. The queries are checked first against an
independent reference: scipy's RegularGridInterpolator on the table's
arrays. Traffic only goes to 127.0.0.0/8; every load stops by itself.
"""

from __future__ import annotations

import argparse
import asyncio
import http.client
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
from pathlib import Path
from typing import Any

import numpy as np
from _machine import describe, start_server
from scipy.interpolate import RegularGridInterpolator

from lutserve import Policy

_FLOOD_BODY = json.dumps({"controller": "holistic", "t_end": 10.0}).encode()


def _wrk(url: str, body: str, duration: int, connections: int, tmp: Path) -> dict[str, Any]:
    script = tmp / "post.lua"
    (tmp / "body.json").write_text(body)
    script.write_text('wrk.method = "POST"\nwrk.headers["Content-Type"] = "application/json"\n'
                      f'local f = io.open("{tmp / "body.json"}", "r")\n'
                      'wrk.body = f:read("*a")\nf:close()\n')
    out = subprocess.run(["wrk", "-t1", f"-c{connections}", f"-d{duration}s", "--latency",
                          "-s", str(script), url], capture_output=True, text=True,
                         timeout=duration + 60).stdout

    def ms(key: str) -> float:
        m = re.search(key + r"\s+([\d.]+)(us|ms|s)\b", out)
        assert m, out
        v, unit = float(m.group(1)), m.group(2)
        return v / 1000 if unit == "us" else v * 1000 if unit == "s" else v

    non2xx = re.search(r"Non-2xx or 3xx responses: (\d+)", out)
    sock = re.search(r"Socket errors: connect (\d+), read (\d+), write (\d+), timeout (\d+)", out)
    return {"rps": float(re.search(r"Requests/sec:\s+([\d.]+)", out).group(1)),  # type: ignore[union-attr]
            "requests": int(re.search(r"(\d+) requests in", out).group(1)),  # type: ignore[union-attr]
            "p50_ms": ms("50%"), "p99_ms": ms("99%"),
            "non2xx": int(non2xx.group(1)) if non2xx else 0,
            "socket_errors": sum(int(g) for g in sock.groups()) if sock else 0}


# --- what the server process holds ------------------------------------------

def _children(pid: int) -> list[int]:
    out = []
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                stat = Path(f"/proc/{d}/stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(d))
    return out


def _held(pid: int) -> dict[str, float]:
    """RSS [MiB] and open descriptors of the serving process, and the RSS of
    its children (the simulation workers, multiprocessing's tracker)."""
    def rss(p: int) -> float:
        for line in Path(f"/proc/{p}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
        return float("nan")

    kids = _children(pid)
    return {"rss": rss(pid), "fds": len(os.listdir(f"/proc/{pid}/fd")),
            "workers_rss": sum(rss(k) for k in kids), "workers": len(kids)}


# --- the flood --------------------------------------------------------------

class Flood:
    """``n`` clients from 127.0.0.2, 127.0.0.3, ..., each looping on
    POST /v1/simulate on its own keep-alive connection."""

    def __init__(self, port: int, n: int) -> None:
        self.port, self.n = port, n
        self.stop = threading.Event()
        self.status: dict[int, int] = {}
        self.seconds: dict[int, list[float]] = {}
        self.lock = threading.Lock()
        self.threads = [threading.Thread(target=self._client, args=(i,), daemon=True)
                        for i in range(n)]

    def _client(self, i: int) -> None:
        conn = None
        while not self.stop.is_set():
            try:
                if conn is None:
                    conn = http.client.HTTPConnection("127.0.0.1", self.port, timeout=120,
                                                      source_address=(f"127.0.0.{2 + i}", 0))
                t = time.perf_counter()
                conn.request("POST", "/v1/simulate", body=_FLOOD_BODY,
                             headers={"Content-Type": "application/json"})
                r = conn.getresponse()
                r.read()
                code, dt = r.status, time.perf_counter() - t
                if r.getheader("connection", "").lower() == "close":
                    conn.close()
                    conn = None
            except OSError:
                code, dt = -1, 0.0
                conn = None
            with self.lock:
                self.status[code] = self.status.get(code, 0) + 1
                self.seconds.setdefault(code, []).append(dt)
        if conn is not None:
            conn.close()

    def __enter__(self) -> Flood:
        for t in self.threads:
            t.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop.set()
        for t in self.threads:
            t.join(timeout=130)


# --- the stalled connections ------------------------------------------------

class Stalled:
    """``n`` connections that send half a request and wait, each opened again
    as soon as the server closes it, in an event loop of their own."""

    def __init__(self, port: int, n: int) -> None:
        self.port, self.n = port, n
        self.held: list[float] = []     # how long the server kept each one [s]
        self.first: dict[str, int] = {}  # the status line each got (or "closed")
        self.connected = threading.Event()
        self._stop: asyncio.Event | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self.thread = threading.Thread(target=lambda: asyncio.run(self._main()), daemon=True)

    async def _one(self, k: int, opened: list[int]) -> None:
        half = (b"POST /v1/query HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                b"Content-Length: 64\r\n\r\n{\"x\": 0.0," if k % 2 else
                b"POST /v1/query HTTP/1.1\r\nHost: x\r\nContent-Le")
        first = True
        assert self._stop is not None
        while not self._stop.is_set():
            try:
                reader, writer = await asyncio.open_connection("127.0.0.1", self.port)
            except OSError:
                self.first["connect failed"] = self.first.get("connect failed", 0) + 1
                await asyncio.sleep(0.1)
                continue
            writer.write(half)
            await writer.drain()
            if first:
                opened[0] += 1
                if opened[0] == self.n:
                    self.connected.set()
                first = False
            t = time.perf_counter()
            read = asyncio.ensure_future(reader.read())
            stop = asyncio.ensure_future(self._stop.wait())
            done, _ = await asyncio.wait({read, stop}, return_when=asyncio.FIRST_COMPLETED)
            if read in done:
                self.held.append(time.perf_counter() - t)
                data = read.result()
                line = data.split(b"\r\n", 1)[0].decode(errors="replace") if data else "closed"
                self.first[line] = self.first.get(line, 0) + 1
                stop.cancel()
            else:
                read.cancel()
            writer.close()

    async def _main(self) -> None:
        self._loop = asyncio.get_running_loop()
        self._stop = asyncio.Event()
        opened = [0]
        await asyncio.gather(*(self._one(k, opened) for k in range(self.n)))

    def __enter__(self) -> Stalled:
        self.thread.start()
        if not self.connected.wait(timeout=60):
            raise RuntimeError("the stalled connections did not all open")
        return self

    def __exit__(self, *exc: object) -> None:
        assert self._loop is not None and self._stop is not None
        self._loop.call_soon_threadsafe(self._stop.set)
        self.thread.join(timeout=60)


def _server_5xx(port: int) -> int:
    with urllib.request.urlopen(f"http://127.0.0.1:{port}/metrics", timeout=10) as r:
        text = r.read().decode()
    return int(sum(float(m.group(1)) for m in re.finditer(
        r'^lutserve_requests_total\{[^}]*status="5\d\d"[^}]*\} ([\d.e+]+)$', text, re.M)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("table", nargs="?", default="tables/paper.zarr")
    ap.add_argument("--duration", type=int, default=10, help="seconds per load (default 10)")
    ap.add_argument("--connections", type=int, default=16, help="wrk's (default 16)")
    ap.add_argument("--flood-clients", type=int, default=16)
    ap.add_argument("--stalled", type=int, default=2000)
    ap.add_argument("--request-timeout", type=float, default=10.0,
                    help="the server's --request-timeout (default 10, its default)")
    ap.add_argument("serve", nargs=argparse.REMAINDER,
                    help="after --: more options for lutserve serve")
    ap.add_argument("--json", default=None, metavar="OUT.json")
    args = ap.parse_args()
    for name in ("duration", "connections", "flood_clients", "stalled"):
        if getattr(args, name) < 1:
            ap.error(f"--{name.replace('_', '-')} must be at least 1")
    if args.flood_clients > 250:
        ap.error("--flood-clients must be at most 250 (one loopback address each)")
    if not 0 < args.request_timeout <= 3600:  # NaN too
        ap.error("--request-timeout must be in (0, 3600] seconds")
    extra = [a for a in args.serve if a != "--"]

    pol = Policy.open(args.table)
    if shutil.which("wrk") is None:
        sys.exit("wrk is not installed: apt-get install wrk")
    x, v = pol.table.axes[:2]
    rng = np.random.default_rng(0)
    st = np.column_stack([rng.uniform(x[0], x[-1], 20_000), rng.uniform(v[0], v[-1], 20_000)])
    plans = pol.query_batch(st) if not pol.is_3d else None
    if plans is None:
        sys.exit("a 2-D table, please (the query body is x, xdot)")
    state = st[plans.source == "table"][0]
    body = json.dumps({"x": state[0], "xdot": state[1]})

    server, base = start_server(args.table, "--request-timeout", str(args.request_timeout),
                                *extra)
    port = int(base.rsplit(":", 1)[1])
    rows: dict[str, dict[str, Any]] = {}
    held: dict[str, dict[str, float]] = {}
    try:
        req = urllib.request.Request(base + "/v1/query", data=body.encode(),
                                     headers={"Content-Type": "application/json"})
        with urllib.request.urlopen(req, timeout=30) as r:
            ans = json.loads(r.read())
        ref = RegularGridInterpolator(tuple(pol.table.axes), pol.table.values)(state[None])[0]
        got = np.array([ans["T_s0"], ans["T_s1"], ans["p"]])
        assert ans["source"] == "table" and np.max(np.abs(got - ref)) < 1e-12, (ans, ref)
        with urllib.request.urlopen(base + "/v1/simulate", timeout=30) as r:
            limits = json.loads(r.read())
        with tempfile.TemporaryDirectory() as tmp:
            _wrk(base + "/v1/query", body, 2, args.connections, Path(tmp))  # warm
            time.sleep(1)
            held["start"] = _held(server.pid)
            rows["queries alone"] = _wrk(base + "/v1/query", body, args.duration,
                                         args.connections, Path(tmp))
            with Flood(port, args.flood_clients) as flood:
                time.sleep(3)  # the workers busy, the queue full
                rows[f"+ {args.flood_clients} clients flooding /v1/simulate"] = _wrk(
                    base + "/v1/query", body, args.duration, args.connections, Path(tmp))
            time.sleep(3)
            held["after the flood"] = _held(server.pid)
            with Stalled(port, args.stalled) as stalled:
                t0 = time.perf_counter()
                rows[f"+ {args.stalled} stalled connections"] = _wrk(
                    base + "/v1/query", body, args.duration, args.connections, Path(tmp))
                # until the first of them have been closed and opened again
                time.sleep(max(0.0, t0 + args.request_timeout + 2 - time.perf_counter()))
            time.sleep(3)
            held["after the stall"] = _held(server.pid)
        metrics_5xx = _server_5xx(port)
    finally:
        server.terminate()
        server.wait(timeout=30)

    alone = rows["queries alone"]
    print(describe())
    print(f"lutserve serve {args.table} --workers 1 {' '.join(extra)} (simulate: "
          f"{limits['workers']} worker(s), queue {limits['queue']}, {limits['per_client']} per "
          f"client; request timeout {args.request_timeout:g} s); wrk -t1 -c{args.connections} "
          f"on /v1/query, {args.duration} s a load, over loopback")
    print(f"{'load':44s} {'req/s':>8s} {'rate':>6s} {'p50 ms':>7s} {'p99 ms':>7s} {'p99':>6s} "
          f"{'non-2xx':>8s}")
    for name, r in rows.items():
        print(f"{name:44s} {r['rps']:8.0f} {r['rps'] / alone['rps']:6.0%} {r['p50_ms']:7.2f} "
              f"{r['p99_ms']:7.2f} {r['p99_ms'] / alone['p99_ms']:5.1f}x "
              f"{r['non2xx'] + r['socket_errors']:8d}")
    codes = ", ".join(f"{n} x {c}" for c, n in sorted(flood.status.items()))
    ok = flood.seconds.get(200, [])
    print(f"flood: {sum(flood.status.values())} answers: {codes} (status x count; -1: a socket "
          f"error); the 200s took median {np.median(ok) if ok else float('nan'):.2f} s")
    h = np.array(stalled.held)
    lines = ", ".join(f"{n} '{line}'" for line, n in sorted(stalled.first.items()))
    print(f"stalled: {len(h)} closed by the server after min {h.min():.2f} / median "
          f"{np.median(h):.2f} / max {h.max():.2f} s (request timeout {args.request_timeout:g} "
          f"s): {lines}" if len(h) else "stalled: none closed by the server")
    fivexx = (sum(n for c, n in flood.status.items() if c >= 500) +
              sum(n for line, n in stalled.first.items() if re.match(r"HTTP/1\.1 5", line)))
    print(f"5xx: {fivexx} seen by the clients; {metrics_5xx} in the server's /metrics; "
          f"the query loads' non-2xx above")
    print(f"{'server process':20s} {'RSS MiB':>8s} {'fds':>6s} {'children':>9s} "
          f"{'their RSS MiB':>14s}")
    for name, s in held.items():
        print(f"{name:20s} {s['rss']:8.1f} {s['fds']:6d} {s['workers']:9d} "
              f"{s['workers_rss']:14.1f}")
    if args.json:
        Path(args.json).write_text(json.dumps({
            "rows": rows, "flood": {str(k): v for k, v in flood.status.items()},
            "stalled_held_s": [float(h.min()), float(np.median(h)), float(h.max())] if len(h)
            else None, "stalled_first": stalled.first, "held": held, "5xx": fivexx,
            "metrics_5xx": metrics_5xx, "limits": limits}, indent=2))


if __name__ == "__main__":
    main()
