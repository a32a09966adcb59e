"""The machine line every benchmark prints, a timer, and a free loopback port.

Importing it also makes a ``lutgen.LutError`` that ends a benchmark (a
missing table, a bad argument) one line on stderr, as the commands print
it, instead of a traceback; anything else keeps its traceback.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import socket
import sys
import time
from collections.abc import Callable
from types import TracebackType
from typing import Any

import numpy as np


def _one_line(kind: type[BaseException], exc: BaseException,
              tb: TracebackType | None) -> None:
    from lutgen import LutError

    if isinstance(exc, LutError):
        print(f"error: {exc}", file=sys.stderr)
        return
    sys.__excepthook__(kind, exc, tb)


sys.excepthook = _one_line


def describe() -> str:
    """CPU model, cores, Python and numpy versions."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return (f"machine: {cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, "
            f"numpy {np.__version__}")


def timed(fn: Callable[[], Any], repeat: int = 1) -> tuple[Any, float]:
    """``fn()`` and its best wall time over ``repeat`` runs [s] (the best: a
    shared machine only ever adds time)."""
    best = float("inf")
    out = None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return out, best


def robot_parser(doc: str | None) -> argparse.ArgumentParser:
    """The robot benchmarks' parser: ``doc`` as its help, ``--robot`` and
    ``--table`` (the G1 and tables/g1.zarr by default)."""
    ap = argparse.ArgumentParser(description=doc,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--robot", default="unitree_g1",
                    help="a shipped robot file's name or a path to NAME.toml")
    ap.add_argument("--table", default="tables/g1.zarr")
    return ap


def accel_argument(ap: argparse.ArgumentParser, what: str) -> None:
    """``--accel A``: smooth the commands of ``what`` (lutserve robot
    --accel); checked by :func:`check_accel`."""
    ap.add_argument("--accel", type=float, default=None, metavar="A",
                    help=f"smooth {what} to at most A m/s^2 (lutserve robot --accel; "
                    "default: none)")


def check_accel(ap: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    if args.accel is not None and not (math.isfinite(args.accel) and args.accel > 0):
        ap.error(f"--accel must be a finite number > 0 [m/s^2], got {args.accel}")


def push_model_argument(ap: argparse.ArgumentParser) -> None:
    """``--push-model D``: also walk the policy and the holistic plan told of
    the push (lutserve robot --push-model); checked by
    :func:`check_push_model`."""
    ap.add_argument("--push-model", type=float, default=None, metavar="D",
                    help="also walk the policy and the holistic plan told of the push "
                    "while it acts, lasting D s from when it is seen (lutserve robot "
                    "--push-model)")


def check_push_model(ap: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    if args.push_model is not None and not 0 < args.push_model <= 1.0:
        ap.error(f"--push-model must be in (0, 1] s, got {args.push_model}")


def open_robot(args: argparse.Namespace) -> tuple[Any, Any, float]:
    """A robot benchmark's robot and table (``--robot``, ``--table``),
    checked against each other, and the robot's mass [kg] (the floating
    base's subtree): ``(spec, policy, mass)``."""
    from lutserve import Policy
    from lutserve.sim.robot import check_table, load_robot
    from lutserve.sim.robot._model import model_of

    spec = load_robot(args.robot)
    pol = Policy.open(args.table)
    check_table(spec, pol.params)
    m = model_of(spec)
    return spec, pol, float(m.body_subtreemass[m.jnt_bodyid[0]])


def start_server(table: str, *extra: str) -> tuple[Any, str]:
    """`lutserve serve TABLE --workers 1 EXTRA...` on a free loopback port,
    once ``/readyz`` answers: ``(process, base URL)``; its stderr in the
    exit message if it does not get there."""
    import subprocess
    import tempfile
    import urllib.request

    port = free_port()
    err = tempfile.TemporaryFile()
    server = subprocess.Popen([sys.executable, "-m", "lutserve.cli", "serve", table,
                               "--port", str(port), "--workers", "1", *extra],
                              stdout=subprocess.DEVNULL, stderr=err)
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
            err.seek(0)
            sys.exit("the server did not become ready: " + err.read().decode(errors="replace"))
        time.sleep(0.2)


def free_port() -> int:
    """A TCP port free on 127.0.0.1 now (for a server a benchmark starts)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])
