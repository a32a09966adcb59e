"""The ``lutserve`` command: serve a table over HTTP, evaluate a policy."""

from __future__ import annotations

import argparse
import errno
import ipaddress
import json
import math
import os
import shutil
import socket
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from lutgen import LutError
from lutgen.cli import positive_int as _positive_int
from lutgen.cli import run

__all__ = ["build_parser", "main"]

_DESCRIPTION = """\
The online policy over a lutgen table: interpolate where safe, solve live where not.

  lutserve serve TABLE             HTTP endpoint and web page (POST /v1/query, /v1/query/batch)
  lutserve evaluate TABLE          accuracy of the policy against the exact optimum
  lutserve simulate                push recovery on the LIP, with figures
  lutserve robot --table T         a Menagerie humanoid in MuJoCo walking with the plan
  lutserve robot-init NAME --out D a robot file and a table config from the model alone

Run 'lutserve COMMAND --help' for the options of each command.
"""


def _port(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a port number: {text!r}") from None
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"must be in 0..65535, got {value}")
    return value


def _live_list(text: str) -> list[str]:
    modes = [m.strip() for m in text.split(",") if m.strip()]
    bad = [m for m in modes if m not in ("holistic", "sequential", "none")]
    if bad or not modes:
        raise argparse.ArgumentTypeError(
            f"expected a comma list of holistic, sequential, none; got {text!r}")
    return modes


def _simulate_workers(text: str) -> int:
    from lutgen import InputError

    from .server._simpool import parse_simulate

    try:
        return parse_simulate(text)
    except InputError as exc:  # argparse's one line and exit 2
        raise argparse.ArgumentTypeError(str(exc).removeprefix("--simulate ")) from None


def _bounded_int(lo: int, hi: int) -> Any:
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"must be in {lo}..{hi}, got {value}")
        return value
    return parse


def _seconds(text: str) -> float:
    from lutgen import InputError

    from .server._middleware import check_timeout

    try:
        return check_timeout(_positive_float(text), "a time")
    except InputError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _is_loopback(host: str) -> bool:
    """Whether binding ``host`` serves this machine only."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False  # a host name: it may resolve to anything


def _cmd_serve(args: argparse.Namespace) -> int:
    import uvicorn

    from lutgen import InputError

    from .policy._policy import TIME_SHIFT_CHOICES
    from .policy._table import open_table
    from .server._app import create_app, limits_to_env, read_token, token_from_env
    from .server._protocol import ConnectionGuard, guard_config
    from .server._simpool import SimulateLimits

    # the token before the table: both are checked before anything binds
    token = read_token(args.token_file) if args.token_file else token_from_env()
    if token is None and not args.insecure and not _is_loopback(args.host):
        raise InputError(
            f"--host {args.host} is not a loopback address and no token is set: anyone who "
            "reaches the port could query the service. Give --token-file FILE (clients then "
            "send 'Authorization: Bearer <token>'), or --insecure to serve without one")
    open_table(args.table)  # fail here, with the message, not in a worker
    live = None if args.live == "none" else args.live
    # bound before it says it serves: a port in use is one line, not a banner
    # followed by uvicorn's log
    sock = _bind(args.host, args.port)
    print(f"serving {args.table} on http://{args.host}:{sock.getsockname()[1]} (live: {args.live}, "
          f"workers: {args.workers}, {'bearer token required' if token else 'no token'}); "
          "API docs at /docs; Ctrl-C stops", flush=True)
    limits = SimulateLimits(workers=args.simulate, per_client=args.simulate_per_client,
                            time_limit=args.simulate_time_limit,
                            **({} if args.simulate_queue is None
                               else {"queue": args.simulate_queue}))
    guard = ConnectionGuard(request_timeout=args.request_timeout,
                            **({} if args.max_connections is None
                               else {"max_connections": args.max_connections}))
    if args.workers == 1:
        app = create_app(args.table, live=live, token=token, access_log=args.access_log,
                         metrics=not args.no_metrics,
                         time_shift=TIME_SHIFT_CHOICES[args.time_shift], simulate=limits,
                         request_timeout=args.request_timeout)
        config = guard_config(uvicorn.Config(app, host=args.host, port=args.port,
                                             log_level=args.log_level,
                                             access_log=not args.access_log), guard)
        try:
            uvicorn.Server(config).run(sockets=[sock])
        except KeyboardInterrupt:
            pass
        finally:
            sock.close()
    else:
        if args.access_log:
            os.environ["LUTSERVE_ACCESS_LOG"] = "1"
        os.environ["LUTSERVE_METRICS"] = "0" if args.no_metrics else "1"
        # the workers' metrics in files that /metrics sums, whichever worker
        # answers: a fresh folder per run (old files would add old counts)
        own_dir = None
        if not os.environ.get("PROMETHEUS_MULTIPROC_DIR"):
            own_dir = tempfile.mkdtemp(prefix="lutserve-metrics-")
            os.environ["PROMETHEUS_MULTIPROC_DIR"] = own_dir
        # absolute, not resolved: a symlink at the path is what a reload re-reads
        os.environ["LUTSERVE_TABLE"] = str(Path(args.table).absolute())
        os.environ["LUTSERVE_LIVE"] = args.live
        os.environ["LUTSERVE_TIME_SHIFT"] = args.time_shift
        if args.token_file:  # each worker reads the file: the token stays out of the env
            os.environ["LUTSERVE_TOKEN_FILE"] = str(Path(args.token_file).resolve())
        os.environ["LUTSERVE_SUPERVISED"] = "1"
        os.environ.update(limits_to_env(limits, args.request_timeout))
        try:
            _run_workers(guard_config(uvicorn.Config(
                "lutserve.server._app:app_from_env", factory=True, host=args.host,
                port=args.port, workers=args.workers, log_level=args.log_level,
                access_log=not args.access_log), guard), sock)
        finally:
            if own_dir is not None:
                shutil.rmtree(own_dir, ignore_errors=True)
    return 0


class _BindError(LutError):
    """The address cannot be served (exit 1: the resource, not the call)."""


def _bind(host: str, port: int) -> socket.socket:
    """A listening TCP socket on ``host:port`` (as uvicorn binds one), or a
    one-line :class:`LutError` saying why not."""
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)
    except socket.gaierror as exc:
        raise _BindError(f"cannot serve on {host}:{port}: {exc.strerror}; give an address of "
                         "this machine with --host") from None
    family, _, _, _, addr = infos[0]
    sock = socket.socket(family, socket.SOCK_STREAM)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind(addr)
        sock.listen(2048)
    except OSError as exc:
        sock.close()
        hint = ("another process serves it; choose another --port" if exc.errno == errno.EADDRINUSE
                else "give an address of this machine with --host" if exc.errno ==
                errno.EADDRNOTAVAIL else "choose a port above 1023, or run with the right "
                "to bind it" if exc.errno == errno.EACCES else "choose another --host or --port")
        raise _BindError(f"cannot serve on {host}:{port}: {exc.strerror}; {hint}") from None
    sock.set_inheritable(True)
    return sock


def _run_workers(config: Any, sock: socket.socket) -> None:
    """uvicorn's worker supervisor, but SIGHUP goes to every worker, which
    re-opens the table in place (lutserve.server._reload): uvicorn's own SIGHUP
    replaces the workers, and a worker that fails to open a broken table
    would stop the supervisor."""
    import signal

    from uvicorn.supervisors import Multiprocess

    class Supervisor(Multiprocess):
        def handle_hup(self) -> None:
            for p in self.processes:
                if p.pid is not None and p.exitcode is None:
                    os.kill(p.pid, signal.SIGHUP)

    try:
        Supervisor(config, sockets=[sock]).run()
    except KeyboardInterrupt:
        pass
    finally:
        sock.close()


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from .policy._policy import TIME_SHIFT_CHOICES
    from .policy._table import open_table
    from .sim._evaluate import evaluate

    table = open_table(args.table)
    modes = tuple(None if m == "none" else m for m in args.live)
    scores = evaluate(table, samples=args.samples, seed=args.seed, modes=modes,
                      time_shift=TIME_SHIFT_CHOICES[args.time_shift])
    if args.json:
        print(json.dumps([s.to_dict() for s in scores], indent=2))
    else:
        n = args.samples
        speed = "".join(f", {c} ~ U over the {c} axis" for c in ("v_d", "v_y", "mu")
                        if c in table.axis_names)
        cone = math.isfinite(table.params.mu)
        over = "(x, xdot, y, ydot), half of them left stances" if table.is_3d else "(x, xdot)"
        print(f"table {args.table} (axes {', '.join(table.axis_names)}): {n} random states "
              f"over {over}, the second half with t_elapsed ~ U(0, T_min){speed}")
        print(f"{'policy':18s} {'within 1%':>10s} {'(no t_el)':>10s} {'(t_el)':>9s} "
              f"{'worst regret':>13s} {'p99.9 regret':>13s} "
              f"{'fallback':>9s} {'fb (t_el)':>10s} {'elapsed':>8s} {'violations':>10s}"
              + (f" {'cone':>6s}" if cone else ""))
        for s in scores:
            name = {"holistic": "holistic-live", "sequential": "sequential-live",
                    "none": "plain interp."}[s.live]
            print(f"{name:18s} {100 * s.within:9.3f}% {100 * s.within_without_t_elapsed:9.3f}% "
                  f"{100 * s.within_with_t_elapsed:8.3f}% {s.worst_regret:13.4g} "
                  f"{s.p999_regret:13.4g} {100 * s.fallback_rate:8.2f}% "
                  f"{100 * s.elapsed_fallback_rate:9.2f}% {100 * s.elapsed_bound_rate:7.2f}% "
                  f"{s.violations:10d}" + (f" {s.cone_violations:6d}" if cone else ""))
        for s in scores:
            if s.live == "none":
                continue  # plain interpolation never goes live
            by_t = "  ".join(f"[{a:.2f},{b:.2f}) {100 * r:.1f}%"
                             for a, b, r in s.fallback_by_t_elapsed)
            print(f"fallback by t_elapsed ({s.live}-live): {by_t}")
            if s.fallback_by_v_d:
                by_v = "  ".join(f"[{a:.2f},{b:.2f}] {100 * r:.1f}%"
                                 for a, b, r in s.fallback_by_v_d)
                print(f"fallback by v_d ({s.live}-live): {by_v}")
            if s.fallback_by_mu:
                by_m = "  ".join(f"[{a:.2f},{b:.2f}] {100 * r:.1f}%"
                                 for a, b, r in s.fallback_by_mu)
                print(f"fallback by mu ({s.live}-live): {by_m}")
    if args.map is not None:
        from .sim._figures import live_map

        for f in live_map(table, args.map):
            print(f"map of where the policy goes live: {f}")
    return 0


def _push(text: str) -> tuple[float, ...]:
    parts = text.split(",")
    if len(parts) not in (3, 4):
        raise argparse.ArgumentTypeError(
            f"expected ONSET,DURATION,ACCEL (2-D) or ONSET,DURATION,AX,AY (3-D), got {text!r}")
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {len(parts)} numbers, got {text!r}") from None
    return values


def _controllers(text: str) -> list[str]:
    names = [c.strip() for c in text.split(",") if c.strip()]
    bad = [c for c in names if c not in ("policy", "holistic", "sequential")]
    if bad or not names or len(set(names)) != len(names):
        raise argparse.ArgumentTypeError(
            f"expected a comma list of policy, holistic, sequential; got {text!r}")
    return names


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text!r}")
    return value


def _cmd_simulate(args: argparse.Namespace) -> int:
    from lutgen import InputError, read_table

    from .sim._simulate import PRESETS, SPEED_PRESETS, Push
    from .sim._simulate3d import PRESETS_3D

    # the kind of table decides the model; its attributes say which
    three_d = "y" in read_table(args.table, []).attrs.get("grid", {})
    if three_d:
        return _simulate_3d(args)
    if args.push is not None and len(args.push) == 4:
        if args.push[3] != 0.0:
            raise InputError(f"a lateral push (AY = {args.push[3]:g}) needs a 3-D table; "
                             f"{args.table} is a 2-D one (x, xdot)")
        args.push = args.push[:3]
    if args.preset in PRESETS_3D and args.preset not in PRESETS and args.push is None:
        raise InputError(f"preset {args.preset} is a 3-D push; give a 3-D table "
                         "(--table tables/walk3d.zarr)")
    speed = None
    if args.push is not None:
        push = Push(*args.push)
        label = f"push {args.push[0]:g} s, {args.push[1]:g} s, {args.push[2]:g} m/s^2"
    elif args.preset == "none":
        push, label = None, "no push"
    elif args.preset in SPEED_PRESETS:
        push, speed = None, SPEED_PRESETS[args.preset]
        label = (f"{args.preset}: v_d {speed.v_from:g} -> {speed.v_to:g} m/s at "
                 f"{speed.at:g} s")
    else:
        push, label = PRESETS[args.preset], args.preset
    return _run_simulations(args, push, label, speed)


def _run_simulations(args: argparse.Namespace, push: Any, label: str, speed: Any) -> int:
    from .sim._report import run_simulations

    summary = run_simulations(
        table=args.table, controllers=args.controller, push=push,
        label=label, out=args.out, t_end=args.t_end, tick=args.tick, dt=args.dt,
        fall_x=args.fall_x, fall_y=args.fall_y, with_recoverability=args.recoverability,
        figures=not args.no_figures, speed=speed)
    for line in summary:
        print(line)
    return 0


def _simulate_3d(args: argparse.Namespace) -> int:
    from lutgen import InputError

    from .sim._simulate3d import PRESETS_3D, Push3D

    if args.push is not None:
        values = (*args.push, 0.0) if len(args.push) == 3 else args.push
        push: Push3D | None = Push3D(*values)
        label = (f"push {values[0]:g} s, {values[1]:g} s, ({values[2]:g}, {values[3]:g}) "
                 "m/s^2")
    elif args.preset == "none":
        push, label = None, "no push"
    elif args.preset in PRESETS_3D:
        push, label = PRESETS_3D[args.preset], args.preset
    else:
        raise InputError(f"preset {args.preset} is for 2-D tables; a 3-D table takes "
                         f"{', '.join(PRESETS_3D)} or none")
    return _run_simulations(args, push, label, None)


def _add_time_shift(p: argparse.ArgumentParser) -> None:
    # the words of lutserve.policy._policy.TIME_SHIFT_CHOICES, written out: --help
    # should not import the numerics
    p.add_argument("--time-shift", choices=["default", "on", "off"], default="default",
                   help="answer queries with a t_elapsed from the table's plan that much "
                   "later (Policy's time_shift, docs/policy.md; default: on for phase and "
                   "3-D tables, off for 2-D tables without a phase axis)")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="lutserve", description=_DESCRIPTION,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    s = sub.add_parser("serve", help="serve a table over HTTP",
                       description="Serve a table over HTTP with uvicorn: the web page at /, "
                       "GET /healthz, /readyz, /metrics, /v1/table, /v1/table/field/NAME, "
                       "/v1/simulate; "
                       "POST /v1/query, /v1/query/batch, /v1/simulate; OpenAPI at /docs, "
                       "/redoc and /openapi.json. SIGHUP re-opens the table at the path "
                       "without dropping a request (docs/http.md). A --host other than "
                       "loopback needs --token-file (or LUTSERVE_TOKEN), or --insecure.")
    s.add_argument("table", metavar="PATH.zarr")
    s.add_argument("--host", default="127.0.0.1", help="address to bind (default: loopback)")
    s.add_argument("--port", type=_port, default=8000, help="port (default 8000)")
    s.add_argument("--workers", type=_positive_int, default=1, help="uvicorn worker processes")
    s.add_argument("--live", choices=["sequential", "holistic", "none"], default="sequential",
                   help="live solver where the table cannot be trusted (default sequential; "
                   "none: plain interpolation, out-of-domain is a 422)")
    _add_time_shift(s)
    s.add_argument("--token-file", default=None, metavar="FILE",
                   help="require 'Authorization: Bearer <token>' on /v1/* and /metrics, the "
                   "token being this file's content (at least 16 characters; /healthz and "
                   "/readyz stay open). Without it the token comes from the environment "
                   "variable LUTSERVE_TOKEN, if set")
    s.add_argument("--insecure", action="store_true",
                   help="allow a non-loopback --host without a token (anyone who reaches "
                   "the port can query)")
    s.add_argument("--access-log", action="store_true",
                   help="one JSON line per request on stdout (request id, method, path, "
                   "status, duration_ms, client)")
    s.add_argument("--no-metrics", action="store_true",
                   help="no /metrics and no counting (by default /metrics serves the "
                   "Prometheus text format)")
    s.add_argument("--simulate", type=_simulate_workers, default="on", metavar="off|on|N",
                   help="POST /v1/simulate: off (404, and the page says so), on (half the "
                   "cores, at least one, worker processes at a lower CPU priority than the "
                   "queries; the default) or N worker processes, per serving worker")
    s.add_argument("--simulate-per-client", type=_bounded_int(1, 10_000), default=2,
                   metavar="K", help="simulations one client (its token when tokens are on, "
                   "else its address) may have queued or running; past it, 429 (default 2)")
    s.add_argument("--simulate-queue", type=_bounded_int(0, 100_000), default=None,
                   metavar="Q", help="simulations that may wait for a worker; past it, 429 "
                   "(default 4 per worker)")
    s.add_argument("--simulate-time-limit", type=_seconds, default=30.0, metavar="S",
                   help="longest run of one simulation [s]; its worker is then replaced and "
                   "the request gets 504 (default 30)")
    s.add_argument("--request-timeout", type=_seconds, default=10.0, metavar="S",
                   help="a request's headers, then its body, must arrive within S seconds, "
                   "else 408 and the connection closes (default 10)")
    s.add_argument("--max-connections", type=_bounded_int(1, 1_000_000), default=None,
                   metavar="N", help="open connections per serving worker; past it a new "
                   "one gets 503 and is closed (default 4096, or the open-files limit less 128)")
    s.add_argument("--log-level", default="warning",
                   choices=["critical", "error", "warning", "info", "debug"])
    s.set_defaults(func=_cmd_serve)

    e = sub.add_parser("evaluate", help="accuracy of the policy against the exact optimum",
                       description="Sample random states over the table's state domain "
                       "(half with a random t_elapsed in [0, T_min]; with command axes, v_d, v_y "
                       "or mu, each with a random command over each), solve each exactly with "
                       "the holistic solver, and report per policy: the share within 1% (+1e-3) "
                       "of the optimal cost (all, and each half), the worst and 99.9th-"
                       "percentile regret, the fallback rates (by t_elapsed, by v_d and by mu "
                       "too) and the bound violations; on a table with a friction cone also the "
                       "plans that leave it by more than 1 mm past the optimum's own excess, "
                       "which count as not within.")
    e.add_argument("table", metavar="PATH.zarr")
    e.add_argument("--samples", type=_positive_int, default=100_000,
                   help="random states (default 100000)")
    e.add_argument("--live", type=_live_list, default=["holistic", "sequential", "none"],
                   metavar="MODES", help="comma list of holistic, sequential, none "
                   "(default: all three)")
    e.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    _add_time_shift(e)
    e.add_argument("--map", default=None, metavar="FILE.png",
                   help="also draw where the policy goes live")
    e.add_argument("--json", action="store_true", help="print the figures as JSON")
    e.set_defaults(func=_cmd_evaluate)

    m = sub.add_parser(
        "simulate", help="push-recovery simulation with figures",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Simulate the LIP walking from the nominal gait under a push, re-planning "
        "every control tick,\nand write the trajectory (CSV), the steps and a summary (JSON) "
        "and figures like the paper's.\n\npresets (the paper's pushes, and a speed command):\n"
        "  paper-backward  3.0 m/s^2 backward at 3.0 s for 0.3 s\n"
        "  paper-forward   2.5 m/s^2 forward at 3.3 s for 0.3 s\n"
        "  speed-change    no push; the speed command v_d steps from 0.6 to 1.2 m/s at 4.2 s\n"
        "                  (give a table with a v_d axis: --table tables/speed.zarr)\n\n"
        "With a 3-D table (--table tables/walk3d.zarr) the walk is in both planes, the stance\n"
        "alternating from a right stance; pushes are ONSET,DURATION,AX,AY (AY > 0: to the left)\n"
        "and the presets are paper-backward, paper-forward (sagittal), and\n"
        "  lateral-outward 1.5 m/s^2 to the right at 2.6 s for 0.3 s (a left stance: outward)\n"
        "  diagonal        (2.0, -1.0) m/s^2 at 2.6 s for 0.3 s")
    m.add_argument("--table", default="tables/paper.zarr", metavar="PATH",
                   help="table of the policy controller (default tables/paper.zarr); its "
                   "parameters are used for every controller")
    m.add_argument("--controller", type=_controllers, default=["policy"], metavar="NAMES",
                   help="policy, holistic or sequential; a comma list overlays several "
                   "(default policy)")
    g = m.add_mutually_exclusive_group()
    g.add_argument("--preset", choices=["paper-backward", "paper-forward", "speed-change",
                                        "lateral-outward", "diagonal", "none"],
                   default="paper-backward", help="a paper push, the speed change, or a 3-D "
                   "push (default paper-backward)")
    g.add_argument("--push", type=_push, default=None, metavar="ONSET,DURATION,ACCEL[,AY]",
                   help="a push of ACCEL m/s^2 (negative: backward) at ONSET s for DURATION s; "
                   "on a 3-D table ONSET,DURATION,AX,AY (AY > 0: to the left)")
    m.add_argument("--out", default="out/simulate", metavar="DIR",
                   help="folder for the files (default out/simulate)")
    m.add_argument("--t-end", type=_positive_float, default=8.0, help="seconds (default 8)")
    m.add_argument("--tick", type=_positive_float, default=0.01,
                   help="control period [s] (default 0.01)")
    m.add_argument("--dt", type=_positive_float, default=0.001,
                   help="plant integration step [s] (default 0.001; exact LIP propagation)")
    m.add_argument("--fall-x", type=_positive_float, default=1.0,
                   help="fall when |x| relative to the stance foot exceeds this [m] (default 1)")
    m.add_argument("--fall-y", type=_positive_float, default=1.0,
                   help="3-D: fall when |y| relative to the stance foot exceeds this [m] "
                   "(default 1)")
    m.add_argument("--recoverability", action="store_true",
                   help="also map the largest survivable push against onset and direction "
                   "for each controller (takes a minute or two)")
    m.add_argument("--no-figures", action="store_true", help="write data files only")
    m.set_defaults(func=_cmd_simulate)

    r = sub.add_parser(
        "robot", help="a multibody robot in MuJoCo walking with the plan (docs/robot.md)",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Walk a Menagerie robot (MuJoCo) from standing with a step-timing plan: "
        "the table\n(policy), a live holistic solve every tick, or fixed step times, on "
        "the same whole-body\nlayer (swing-foot retiming, an inverse-dynamics QP "
        "that makes the CoM fall as the LIP,\ntorques to the motors, stance switched on "
        "contact). The model comes from\nmujoco-menagerie (MENAGERIE_ROOT for a local copy). "
        "A fall is reported in the JSON, not\nraised."
        "\n\n  lutserve robot --robot unitree_g1 --table tables/g1.zarr --seconds 10 "
        "--json run.json\n  lutserve robot --robot booster_t1 --table tables/t1.zarr"
        "\n  lutserve robot --table tables/g1-steer.zarr --seconds 12 --command 0,0.3,0,0 "
        "\\\n      --command 5,0.2,0,0.4 --command 9,0,0,0 --trace walk.csv")
    r.add_argument("--robot", default="unitree_g1",
                   help="a shipped robot file's name (unitree_g1, booster_t1) or a path to "
                   "NAME.toml, as `lutserve robot-init` writes one (default unitree_g1)")
    r.add_argument("--table", default=None, metavar="T.zarr",
                   help="a 3-D table built for the robot (its [params] are the robot file's "
                   "[gait]); required by --controller policy, and the LIP of the others")
    r.add_argument("--controller", choices=["policy", "holistic", "fixed-timing"],
                   default="policy", help="the planner (default policy)")
    r.add_argument("--seconds", type=_positive_float, default=10.0,
                   help="simulated time [s] (default 10)")
    r.add_argument("--push", action="append", default=[], metavar="ONSET,DURATION,FX,FY",
                   help="a force on the pelvis [s, s, N, N], world frame, x forward, y left; "
                   "repeatable")
    r.add_argument("--command", action="append", default=[], metavar="T,VX,VY,WZ",
                   help="steer: from time T [s] on, walk at VX forward and VY to the left "
                   "[m/s] (means, in the robot's heading frame) turning at WZ [rad/s], "
                   "left positive; repeatable. With any, the robot steps in place until "
                   "the first. The policy's table must cover each command (its v_d and "
                   "v_y axes: tables/g1-steer.toml); a turn is clamped to the robot's "
                   "turn limit per step and a speed to the LIP gait's limit (docs/robot.md)")
    r.add_argument("--accel", type=_positive_float, default=None, metavar="A",
                   help="with --command: take a change of commanded speed at most A "
                   "[m/s^2] per second, step by step (default: each command at once; the "
                   "T1 walks random schedules at 0.15: docs/robot.md)")
    r.add_argument("--floor-friction", type=_positive_float, default=None, metavar="MU",
                   help="the floor's sliding friction (default: the scene's; ice is about "
                   "0.1, a dry floor 0.8-1)")
    r.add_argument("--patch", action="append", default=[], metavar="X0,X1,MU",
                   help="a strip across the floor from X0 to X1 [m, world x] with friction "
                   "MU; repeatable, apart from one another")
    r.add_argument("--no-cone", dest="cone", action="store_false",
                   help="plan without the friction cone (the paper's plan). By default, on "
                   "a floor given by --floor-friction or --patch, the policy and the "
                   "holistic planner keep the CoM within mu z_c of the stance foot, mu 0.8 "
                   "of the floor's friction (the share the QP may use); on the scene's own "
                   "floor they plan as the paper, and fixed timing knows no friction either "
                   "way")
    r.add_argument("--push-model", type=_positive_float, default=None, metavar="D",
                   help="tell the policy and the holistic planner of a push while it acts: "
                   "the force from the CoM's measured acceleration against the one asked "
                   "for, lasting D [s] from when it is seen; they plan from its end and land "
                   "no sooner (lutgen.Push, docs/robot.md). Fixed timing is never told")
    r.add_argument("--seed", type=int, default=0, help="seeds the start posture (default 0)")
    r.add_argument("--json", default=None, metavar="OUT.json", help="write the summary here")
    r.add_argument("--video", default=None, metavar="OUT.gif",
                   help="render offscreen (MUJOCO_GL=egl) 1 s before to 2 s after each push, "
                   "or the whole walk without pushes, as a GIF")
    r.add_argument("--video-fps", type=_positive_float, default=25.0, metavar="FPS",
                   help="frames per second of --video (default 25, at most 100)")
    r.add_argument("--trace", default=None, metavar="OUT.csv",
                   help="one row per control tick: t, com_x, com_y, com_z, vx, vy (world "
                   "frame), yaw (the pelvis heading, rad), stance, T_s0, T_s1, source "
                   "(table, live, fixed), cmd_vx, cmd_vy, cmd_wz (the command in force, "
                   "nan: none)")
    r.add_argument("--figures", default=None, metavar="DIR",
                   help="write DIR/robot_CONTROLLER.png: CoM and footholds from above, "
                   "planned against landed; CoM velocity; step times (needs matplotlib)")
    r.set_defaults(func=_cmd_robot)

    ri = sub.add_parser(
        "robot-init", help="a robot file and its table config from a MuJoCo model alone",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Read a humanoid's MuJoCo model and write what `lutserve robot` needs: "
        "DIR/NAME.toml,\nthe robot file (floating base, torso, feet, sole, a knees-bent "
        "posture, the gait in\nthe robot's own scale), and DIR/NAME.table.toml, a table "
        "config whose [params] match it.\nEach derived number is printed with where it "
        "came from. Then:\n\n  lutgen generate DIR/NAME.table.toml --out NAME.zarr\n"
        "  lutserve robot --robot DIR/NAME.toml --table NAME.zarr --seconds 10\n\n"
        "  lutserve robot-init booster_t1 --out robots/")
    ri.add_argument("name", metavar="NAME",
                    help="a Menagerie model's name (MENAGERIE_ROOT for a local copy), or an "
                    "MJCF scene with a floor (.xml)")
    ri.add_argument("--out", required=True, metavar="DIR", help="the folder to write to")
    ri.add_argument("--scene", default="scene",
                    help="the Menagerie entry point with a floor (default scene)")
    ri.add_argument("--v-d", type=_positive_float, default=None, metavar="V",
                    help="the table's forward speed [m/s] (default 0.125 sqrt(g x leg "
                    "length), to 0.05)")
    ri.set_defaults(func=_cmd_robot_init)
    return parser


def _cmd_robot_init(args: argparse.Namespace) -> int:
    from .sim.robot import robot_init

    res = robot_init(args.name, scene=args.scene, v_d=args.v_d)
    rf, tf = res.write(args.out)
    for k, v in res.values.items():
        print(f"{k:15s} {v!s:28s} {res.sources[k]}" if not isinstance(v, dict) else
              f"{k:15s} {res.sources[k]}:\n" + "\n".join(f"  {j} = {q}" for j, q in v.items()))
    print(f"wrote {rf} and {tf}; next:\n  lutgen generate {tf} --out {res.name}.zarr\n"
          f"  lutserve robot --robot {rf} --table {res.name}.zarr --seconds 10")
    return 0


def _cmd_robot(args: argparse.Namespace) -> int:
    from lutgen import InputError

    from .policy._table import open_table
    from .sim.robot import (
        Floor,
        check_table,
        load_robot,
        parse_command,
        parse_patch,
        parse_push,
        simulate_robot,
        write_gif,
    )

    spec = load_robot(args.robot)
    pushes = tuple(parse_push(p) for p in args.push)
    commands = tuple(parse_command(c) for c in args.command)
    floor = Floor(args.floor_friction, tuple(parse_patch(p) for p in args.patch))
    if args.video is not None:
        if not args.video.endswith(".gif"):
            raise InputError(f"--video writes a GIF: give OUT.gif, got {args.video!r}")
        # no display here: MuJoCo renders through EGL unless told otherwise
        os.environ.setdefault("MUJOCO_GL", "egl")
    if args.trace is not None:
        if not args.trace.endswith(".csv"):
            raise InputError(f"--trace writes CSV: give OUT.csv, got {args.trace!r}")
        if not Path(args.trace).absolute().parent.is_dir():
            raise InputError(f"--trace {args.trace}: no such folder "
                             f"{Path(args.trace).absolute().parent}; create it first")
    if args.table is None:
        raise InputError("--table T.zarr is required: a 3-D table built for the robot "
                         "(lutgen generate tables/g1.toml --out tables/g1.zarr; lutserve "
                         "robot-init writes a new robot's config)")
    table = open_table(args.table)
    check_table(spec, table.params)  # type: ignore[arg-type]
    policy = None
    if args.controller == "policy":
        from .policy._policy import Policy

        policy = Policy(table)
    run = simulate_robot(spec, args.controller, params=table.params,  # type: ignore[arg-type]
                         policy=policy, seconds=args.seconds, pushes=pushes, seed=args.seed,
                         video_fps=args.video_fps if args.video is not None else None,
                         commands=commands, accel=args.accel, floor=floor, cone=args.cone,
                         push_model=args.push_model)
    out = run.summary()
    if args.video is not None:
        out["video"] = str(write_gif(run.frames, args.video))
    if args.trace is not None:
        out["trace"] = str(run.write_trace(args.trace))
    if args.figures:
        from .sim._figures import robot_figure

        out["figure"] = str(robot_figure(run, Path(args.figures) /
                                         f"robot_{args.controller}.png"))
    text = json.dumps(out, indent=2)
    if args.json:
        Path(args.json).write_text(text + "\n")
    print(text)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    return run(build_parser(), argv)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
