"""``POST /v1/simulate`` served from processes of its own.

A simulation is a thousand plans or more (tens of milliseconds to seconds of
CPU), a query a few microseconds. Run in the serving process, simulations
took the interpreter from the queries: 16 clients looping on the endpoint cut
the query rate 8.8x and raised its p99 20x. Here the serving process only
validates, queues and answers; the walks run in a :class:`SimulationPool` of
worker processes that

- run at a lower CPU priority (``nice`` 10), so that the queries win a
  contended core;
- take one job at a time each, from a queue of bounded length; past it, and
  past a client's own limit, a request is refused (429) after a short hold,
  so that a client looping on the endpoint makes a request a second per
  connection, not thousands;
- are killed and replaced when a job outlives its time limit (504);
- open the served table themselves (from its path, with the served live mode
  and time shift) and open it again when its hash changes (a reload).
"""

from __future__ import annotations

import asyncio
import math
import multiprocessing
import os
import signal
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import orjson
from pydantic import BaseModel, ConfigDict, Field

from lutgen import InputError

from ..policy._policy import Policy

__all__ = ["MAX_SIM_SECONDS", "LimitError", "RefusedError", "SimulateLimits", "SimulateRequest",
           "SimulationPool", "check_simulation", "parse_simulate", "simulate_answer"]

#: Longest simulated walk [s] (10 s at 1 ms: 10,000 plant samples, 1,000
#: plans; the answer is sampled every 10 ms).
MAX_SIM_SECONDS = 10.0
MAX_PUSH_ACCEL = 50.0
MAX_PUSH_SECONDS = 2.0
_SAMPLE_EVERY = 10  # plant samples (1 ms) per answered sample
#: Most simulation workers ``--simulate N`` takes.
MAX_WORKERS = 64
_NICE = 10
_OPEN_LIMIT = 300.0  # [s] for a worker to start and open the table


class SimulateRequest(BaseModel):
    """A push recovery to simulate (every field optional).

    The walk starts on the periodic gait; the push is a constant CoM
    acceleration from ``onset`` for ``duration``.
    """

    model_config = ConfigDict(extra="forbid")
    onset: float = Field(1.0, ge=0.0, le=MAX_SIM_SECONDS, description="push start [s]")
    duration: float = Field(0.1, gt=0.0, le=MAX_PUSH_SECONDS, description="push length [s]")
    accel: float = Field(8.0, ge=-MAX_PUSH_ACCEL, le=MAX_PUSH_ACCEL,
                         description="forward push acceleration [m/s^2]")
    accel_y: float = Field(0.0, ge=-MAX_PUSH_ACCEL, le=MAX_PUSH_ACCEL,
                           description="lateral push acceleration, positive to the left "
                           "[m/s^2] (3-D tables only)")
    t_end: float = Field(5.0, gt=0.0, le=MAX_SIM_SECONDS, description="simulated time [s]")
    controller: Literal["policy", "holistic", "sequential"] = Field(
        "policy", description="the served policy, or a live solver at every tick")


def check_simulation(policy: Policy, req: SimulateRequest) -> None:
    """:class:`lutgen.InputError` for a push the table cannot take
    (``accel_y`` on a 2-D table)."""
    if req.accel_y != 0.0 and not policy.is_3d:
        raise InputError("accel_y is for 3-D tables; this is a 2-D table (x, xdot)")


def simulate_answer(policy: Policy, req: SimulateRequest) -> bytes:
    """The JSON answer of ``POST /v1/simulate``: the walk sampled every
    10 ms, its steps, whether and when it fell, when it settled, the share
    of live plans. :class:`lutgen.InputError` for a push the table cannot
    take (``accel_y`` on a 2-D table)."""
    from ..sim._simulate import Push, make_controller, simulate
    from ..sim._simulate3d import Push3D, make_controller_3d, simulate_3d

    out: dict[str, Any]
    s = slice(None, None, _SAMPLE_EVERY)
    if policy.is_3d:
        ctl3 = make_controller_3d(req.controller, policy.params,  # type: ignore[arg-type]
                                  policy)
        r3 = simulate_3d(policy.params, ctl3,  # type: ignore[arg-type]
                         push=Push3D(req.onset, req.duration, req.accel, req.accel_y),
                         t_end=req.t_end, name=req.controller)
        out = {"t": r3.t[s], "com_x": r3.com[s, 0], "com_y": r3.com[s, 1],
               "com_vx": r3.com_v[s, 0], "com_vy": r3.com_v[s, 1],
               "foot_x": r3.foot[s, 0], "foot_y": r3.foot[s, 1],
               "steps": [dict(st.items()) for st in r3.steps],
               "fell": r3.fell, "fall_t": r3.fall_t, "settle_time": r3.settle_time,
               "live_share": float(np.mean(np.asarray(r3.ticks["source"]) == "live"))}
    else:
        check_simulation(policy, req)
        ctl = make_controller(req.controller, policy.params, policy)
        r = simulate(policy.params, ctl, push=Push(req.onset, req.duration, req.accel),
                     t_end=req.t_end, name=req.controller)
        out = {"t": r.t[s], "com": r.com[s], "com_v": r.com_v[s], "foot": r.foot[s],
               "steps": r.steps, "fell": r.fell, "fall_t": r.fall_t,
               "settle_time": r.settle_time,
               "live_share": float(np.mean(np.asarray(r.ticks["source"]) == "live"))}
    out["n_steps"] = len(out["steps"])
    out["controller"] = req.controller
    for k, v in out.items():  # contiguous (the samples are strided views)
        if isinstance(v, np.ndarray):
            out[k] = np.ascontiguousarray(v, dtype=np.float64)
    for k in ("fall_t", "settle_time"):  # no NaN in JSON: None
        v = out.get(k)
        if v is not None and not math.isfinite(v):
            out[k] = None
    return orjson.dumps(out, option=orjson.OPT_SERIALIZE_NUMPY)


# --- the limits -------------------------------------------------------------

class LimitError(InputError):
    """A :class:`SimulateLimits` field that breaks its rule; ``field`` names it."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(message)
        self.field = field


def _is_int(v: object) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def default_workers() -> int:
    """Half the machine's cores, at least one: the other half serves the
    queries."""
    return max(1, (os.cpu_count() or 1) // 2)


@dataclass(frozen=True)
class SimulateLimits:
    """How ``POST /v1/simulate`` is served.

    Attributes
    ----------
    workers : int
        Simulation processes; 0 switches the endpoint off (404). Default:
        half the cores, at least one.
    queue : int
        Requests that may wait for a worker beyond the running ones; past
        that, 429. Default: 4 per worker.
    per_client : int
        Simulations one client may have queued or running at once; past
        that, 429. A client is its bearer token when tokens are on, else its
        address.
    time_limit : float
        Longest run of one simulation [s], after which its worker is killed
        and replaced and the request gets 504.
    hold : float
        How long a refused request waits for its 429 [s].
    """

    workers: int = field(default_factory=default_workers)
    queue: int = -1
    per_client: int = 2
    time_limit: float = 30.0
    hold: float = 1.0

    def __post_init__(self) -> None:
        if self.queue == -1:
            object.__setattr__(self, "queue", 4 * self.workers
                               if _is_int(self.workers) else self.queue)
        for name, lo, hi in (("workers", 0, MAX_WORKERS), ("queue", 0, 100_000),
                             ("per_client", 1, 10_000)):
            v = getattr(self, name)
            if not _is_int(v) or not lo <= v <= hi:
                raise LimitError(name, f"simulate {name} must be an integer in {lo}..{hi}, "
                                 f"got {v!r}")
        for name, lo_open, most in (("time_limit", True, 3600.0), ("hold", False, 60.0)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or \
                    not math.isfinite(v) or not (0.0 < v if lo_open else 0.0 <= v) or v > most:
                raise LimitError(name, f"simulate {name} must be a number of seconds in "
                                 f"{'(' if lo_open else '['}0, {most:g}], got {v!r}")

    @property
    def enabled(self) -> bool:
        return self.workers > 0

    def describe(self) -> dict[str, Any]:
        return {"enabled": self.enabled, "workers": self.workers, "queue": self.queue,
                "per_client": self.per_client, "time_limit": self.time_limit}


def parse_simulate(text: str) -> int:
    """``--simulate``'s value as a worker count: ``off`` 0, ``on`` the
    default, or N in 1..64."""
    t = text.strip().lower()
    if t == "off":
        return 0
    if t == "on":
        return default_workers()
    if not (t.isascii() and t.isdigit()) or not 1 <= int(t) <= MAX_WORKERS:
        raise InputError(f"--simulate must be off, on or a number of workers in "
                         f"1..{MAX_WORKERS}, got {text!r}")
    return int(t)


# --- the pool ---------------------------------------------------------------

class RefusedError(Exception):
    """A simulation not run: ``status`` and ``detail`` for the answer,
    ``reason`` for the metrics, ``hold`` [s] before answering."""

    def __init__(self, status: int, reason: str, detail: str, hold: float = 0.0) -> None:
        super().__init__(detail)
        self.status, self.reason, self.detail, self.hold = status, reason, detail, hold


#: What a worker needs to open the served table: path, live mode, time
#: shift and the table's hash (a new hash: open it again).
TableKey = tuple[str, Any, bool, Any]


def _worker_main(conn: Any, nice: int) -> None:
    """A simulation worker: one job at a time from ``conn``, the answer back."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the server's to handle
    try:
        os.nice(nice)
    except OSError:
        pass
    opened: tuple[TableKey, Policy] | None = None
    while True:
        try:
            job = conn.recv()
        except (EOFError, OSError):
            return
        if job is None:
            return
        key, body = job
        try:
            if opened is None or opened[0] != key:
                opened = None
                opened = (key, Policy.open(key[0], live=key[1], time_shift=key[2]))
            conn.send(("start", None))  # the time limit runs from here
            conn.send(("ok", simulate_answer(opened[1], SimulateRequest.model_validate(body))))
        except InputError as exc:
            conn.send(("invalid", str(exc)))
        except Exception as exc:  # a bug: said, and the worker goes on
            conn.send(("failed", f"{type(exc).__name__}: {exc}"))


class _Worker:
    def __init__(self, ctx: Any) -> None:
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(target=_worker_main, args=(child, _NICE), daemon=True,
                                name="lutserve-simulate")
        self.proc.start()
        child.close()

    def kill(self) -> None:
        if self.proc.is_alive():
            self.proc.kill()
        self.proc.join(timeout=1)
        self.conn.close()

    def stop(self) -> None:
        try:
            self.conn.send(None)
        except (OSError, ValueError):
            pass
        self.proc.join(timeout=2)
        self.kill()


class SimulationPool:
    """Worker processes for ``POST /v1/simulate`` (see the module's doc).

    Started on the first job (a server that is never asked to simulate
    spawns nothing); :meth:`close` stops them. ``observe`` gets
    ``(event, value)``: ``("queued", n)``, ``("running", n)``,
    ``("result", reason)`` and ``("seconds", s)``.
    """

    def __init__(self, limits: SimulateLimits,
                 observe: Callable[[str, Any], None] | None = None) -> None:
        self.limits = limits
        self.observe = observe or (lambda event, value: None)
        self.queued = 0
        self.running = 0
        self._clients: dict[str, int] = {}
        self._idle: asyncio.Queue[_Worker] | None = None
        self._all: list[_Worker] = []
        self._ctx = multiprocessing.get_context("spawn")  # no fork of a threaded server
        self._readers = ThreadPoolExecutor(max_workers=max(1, limits.workers),
                                           thread_name_prefix="lutserve-simulate")

    def _start(self) -> asyncio.Queue[_Worker]:
        idle: asyncio.Queue[_Worker] = asyncio.Queue()
        for _ in range(self.limits.workers):
            w = _Worker(self._ctx)
            self._all.append(w)
            idle.put_nowait(w)
        self._idle = idle
        return idle

    async def run(self, client: str, key: TableKey, body: dict[str, Any]) -> bytes:
        """Run one simulation for ``client``: its JSON answer, or
        :class:`RefusedError`."""
        lim = self.limits
        if not lim.enabled:
            raise RefusedError(404, "off", "simulations are switched off on this server "
                               "(lutserve serve --simulate off)")
        idle = self._idle if self._idle is not None else self._start()
        mine = self._clients.get(client, 0)
        if mine >= lim.per_client:
            self.observe("result", "client_limit")
            raise RefusedError(429, "client_limit", f"this client already has {mine} "
                               f"simulation(s) queued or running (the limit is "
                               f"{lim.per_client}); wait for an answer, then try again",
                               lim.hold)
        if idle.empty() and self.queued >= lim.queue:
            self.observe("result", "busy")
            raise RefusedError(429, "busy", "every simulation worker is busy and "
                               f"{self.queued} request(s) wait; try again", lim.hold)
        self._clients[client] = mine + 1
        self.queued += 1
        self.observe("queued", self.queued)
        try:
            w = await idle.get()
        except BaseException:
            self.queued -= 1
            self.observe("queued", self.queued)
            self._leave(client)
            raise
        self.queued -= 1
        self.observe("queued", self.queued)
        self.running += 1
        self.observe("running", self.running)
        t0 = time.perf_counter()
        healthy = False
        try:
            kind, value = await self._exchange(w, key, body)
            healthy = True
        finally:
            self.running -= 1
            self.observe("running", self.running)
            self._leave(client)
            if healthy:
                idle.put_nowait(w)
            else:  # timed out, died or cancelled: that worker is not trusted again
                self._retire(w, idle)
        self.observe("seconds", time.perf_counter() - t0)
        self.observe("result", kind)
        if kind == "ok":
            return bytes(value)
        if kind == "invalid":
            raise RefusedError(422, "invalid", str(value))
        raise RefusedError(500, "failed", f"the simulation failed: {value}")

    def _leave(self, client: str) -> None:
        n = self._clients.get(client, 1) - 1
        if n:
            self._clients[client] = n
        else:
            self._clients.pop(client, None)

    def _retire(self, dead: _Worker, idle: asyncio.Queue[_Worker]) -> None:
        dead.kill()
        if dead in self._all:
            self._all.remove(dead)
            if self._idle is idle:  # not closing: a fresh one in its place
                w = _Worker(self._ctx)
                self._all.append(w)
                idle.put_nowait(w)

    async def _exchange(self, w: _Worker, key: TableKey, body: dict[str, Any]) -> tuple[str, Any]:
        """Send a job and wait for its answer: the time limit runs from the
        moment the worker has the table open (opening it, the first time and
        after a reload, may take seconds and is bounded apart)."""
        try:
            w.conn.send((key, body))
        except OSError:  # it died while idle
            self.observe("result", "failed")
            raise RefusedError(500, "failed", "the simulation worker died; it was replaced, "
                               "try again") from None
        limit = _OPEN_LIMIT
        while True:
            try:
                kind, value = await asyncio.wait_for(self._recv(w), limit)
            except TimeoutError:
                self.observe("result", "timeout")
                raise RefusedError(504, "timeout", "the simulation ran past the server's time "
                                   f"limit of {limit:g} s; ask for a shorter walk (t_end)"
                                   if limit == self.limits.time_limit else "the simulation "
                                   f"worker did not open the table within {limit:g} s") from None
            if kind != "start":
                return kind, value
            limit = self.limits.time_limit

    async def _recv(self, w: _Worker) -> tuple[str, Any]:
        # read in a thread of its own: the event loop never waits on a worker
        # (a niced one may be descheduled in the middle of its answer)
        loop = asyncio.get_running_loop()
        try:
            return await loop.run_in_executor(self._readers, w.conn.recv)
        except (EOFError, OSError):
            self.observe("result", "failed")
            raise RefusedError(500, "failed", "the simulation worker died; it was replaced, "
                               "try again") from None

    def close(self) -> None:
        """Stop every worker (the server's shutdown)."""
        self._idle = None
        for w in self._all:
            w.stop()
        self._all = []
        self._readers.shutdown(wait=False, cancel_futures=True)
