"""Swapping the served table without downtime.

The table at the served path is opened and validated in full (read, checked
complete, of a known schema, with finite values, warmed) on a worker thread
while the old policy keeps answering; only then is ``app.state.policy``
replaced, one attribute assignment. A request reads the policy once, at
its start, so requests in flight finish on the old table. A reload that
fails keeps the old table and says why (the log, ``/readyz``, ``/metrics``).
"""

from __future__ import annotations

import asyncio
import logging
import os
import signal
import sys
import time
from dataclasses import dataclass, field
from typing import Any

from ..policy._policy import LiveMode, Policy

__all__ = ["ServedTable", "install_sighup", "reload_table"]

log = logging.getLogger("lutserve")
# The interpreter's thread switch interval while a reload runs [s].
_RELOAD_SWITCH_INTERVAL = 0.0005


@dataclass
class ServedTable:
    """What a server serves, and how its reloads went.

    Attributes
    ----------
    path : str
        The served path, re-opened on every reload.
    live : {"sequential", "holistic", None}
        The live mode every opened policy gets.
    time_shift : bool or None
        The ``time_shift`` every opened policy gets (None: the table's default).
    table_hash : str or None
        The hash of the table being served.
    loaded_at : float
        When it was loaded (Unix time) [s].
    load_seconds : float
        How long opening it took [s].
    reloads_ok, reloads_failed : int
        Reloads that swapped the table in, and those that kept the old one.
    last_error : str or None
        Why the last reload failed (None once one succeeds).
    """

    path: str
    live: LiveMode
    time_shift: bool | None = None
    table_hash: str | None = None
    loaded_at: float = 0.0
    load_seconds: float = 0.0
    reloads_ok: int = 0
    reloads_failed: int = 0
    last_error: str | None = None
    lock: asyncio.Lock = field(default_factory=asyncio.Lock, repr=False)

    def loaded(self, policy: Policy, seconds: float) -> None:
        self.table_hash = policy.table.attrs.get("table_hash")
        self.loaded_at = time.time()
        self.load_seconds = seconds

    def detail(self) -> dict[str, Any]:
        """The ``/readyz`` detail."""
        return {"table_hash": self.table_hash,
                "loaded_at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(self.loaded_at)),
                "load_seconds": round(self.load_seconds, 4),
                "reloads": {"ok": self.reloads_ok, "failed": self.reloads_failed},
                "last_reload_error": self.last_error}


async def reload_table(app: Any) -> dict[str, Any]:
    """Re-open the served path and swap it in; ``{"ok": ...}`` with the hash
    served afterwards, the time it took and, on failure, why. Reloads run
    one at a time (a second waits for the first)."""
    served: ServedTable = app.state.served
    async with served.lock:
        t0 = time.perf_counter()
        old_policy: Policy | None = app.state.policy
        try:
            new = await asyncio.to_thread(_open, served.path, served.live, old_policy,
                                          served.time_shift)
        except Exception as exc:  # any failure keeps the old table
            served.reloads_failed += 1
            served.last_error = f"{type(exc).__name__}: {exc}"
            log.warning("reload of %s failed, still serving table %s: %s", served.path,
                        served.table_hash, served.last_error)
            metrics = getattr(app.state, "metrics", None)
            if metrics is not None:
                metrics.reloaded(False, served)
            return {"ok": False, "table_hash": served.table_hash, "error": served.last_error,
                    "seconds": time.perf_counter() - t0}
        old = served.table_hash
        app.state.policy = new  # the swap: requests from now on use the new table
        seconds = time.perf_counter() - t0
        served.loaded(new, seconds)
        served.reloads_ok += 1
        served.last_error = None
        log.warning("reloaded %s in %.3f s: table %s (was %s)", served.path, seconds,
                    served.table_hash, old)
        metrics = getattr(app.state, "metrics", None)
        if metrics is not None:
            metrics.reloaded(True, served, old)
        return {"ok": True, "table_hash": served.table_hash, "seconds": seconds}


def _open(path: str, live: LiveMode, old: Policy | None,
          time_shift: bool | None = None) -> Policy:
    """The new policy, warm: its kernels are the old one's when the table has
    the same axes (the same compiled specialisations, loaded already), so
    the warm-up, a third of an idle reload, runs only for another layout."""
    # zarr reads chunks on its own I/O thread: under load every hand-over
    # between threads waits for the event loop to yield the interpreter, up
    # to the switch interval (5 ms) each; shorter while the reload runs
    interval = sys.getswitchinterval()
    sys.setswitchinterval(min(interval, _RELOAD_SWITCH_INTERVAL))
    try:
        new = Policy.open(path, live=live, warm=False, time_shift=time_shift)
        if old is None or (new.table.axis_names, new.table.face_flag is None) != \
                (old.table.axis_names, old.table.face_flag is None):
            new.warm()
    finally:
        sys.setswitchinterval(interval)
    return new


def install_sighup(app: Any) -> bool:
    """Reload on SIGHUP (the running loop's handler); False where a loop
    cannot take signals (not the main thread: a server in a test thread)."""
    loop = asyncio.get_running_loop()

    def on_hup() -> None:
        app.state.reload_task = loop.create_task(reload_table(app))

    try:
        loop.add_signal_handler(signal.SIGHUP, on_hup)
    except (ValueError, RuntimeError, NotImplementedError, AttributeError):
        return False
    if getattr(app.state, "hup_pending", False):  # one came while starting
        app.state.hup_pending = False
        on_hup()
    return True


def remove_sighup() -> None:
    try:
        asyncio.get_running_loop().remove_signal_handler(signal.SIGHUP)
    except (ValueError, RuntimeError, NotImplementedError, AttributeError):
        pass


def supervised() -> bool:
    """Whether this process is one of several workers (``--workers N``):
    a reload is then signalled to the supervisor, which passes it to all."""
    return os.environ.get("LUTSERVE_SUPERVISED") == "1"
