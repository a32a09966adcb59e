"""Table sub-commands of ``lutgen``: config, generate, info, plot and export."""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from ..table._store import grid_arrays, read_table
from ._args import positive_int


def _cmd_config(args: argparse.Namespace) -> int:
    from ..table._config import config_names, config_text

    if args.name is None:
        for name in config_names():
            print(name)
        return 0
    sys.stdout.write(config_text(args.name))
    return 0


def _cmd_generate(args: argparse.Namespace) -> int:
    from .. import __version__
    from ..table._config import load_config
    from ..table._generate import generate

    cfg = load_config(args.config)  # validated before anything is written
    summary = generate(cfg, args.out, workers=args.workers, scheduler=args.scheduler,
                       overwrite=args.overwrite, version=__version__)
    print(summary.line())
    return 0


def _cmd_info(args: argparse.Namespace) -> int:
    t = read_table(args.table, ("done",), complete=False)
    attrs, done = t.attrs, t.arrays["done"] == 1
    if args.json:
        print(json.dumps({**attrs, "chunks_done": int(done.sum()),
                          "chunks_total": int(done.size)}, indent=2))
        return 0
    P = attrs["params"]
    print(f"table {args.table}")
    print(f"  status: {'complete' if t.complete else 'INCOMPLETE'} "
          f"({int(done.sum())}/{done.size} chunks), schema {attrs['schema_version']}")
    print("  params: " + ", ".join(f"{k}={v}" for k, v in P.items()))
    for name, ax in attrs["grid"].items():
        step = (ax["max"] - ax["min"]) / (ax["num"] - 1)
        print(f"  grid {name}: {ax['num']} points from {ax['min']} to {ax['max']} (step {step:g})")
    print(f"  chunks: {attrs['chunks']}")
    if t.complete:
        bits = attrs["flag_rule"]["bits"]
        names = ["flag"] + (["face_flag"] if "t_elapsed" in attrs["grid"] else [])
        flags = read_table(args.table, names).arrays
        for name, label in (("flag", "cells flagged"),
                            ("face_flag", "face t_elapsed = T_min (queries without one)")):
            if name in flags:
                f = flags[name]
                shares = ", ".join(f"{k} {100 * np.mean(f & v > 0):.2f}%" for k, v in bits.items())
                print(f"  {label}: {100 * np.mean(f > 0):.2f}% ({shares})")
        if "probe" in attrs["flag_rule"]:  # the 3-D rule (docs/table.md)
            print(f"  flag rule: {attrs['flag_rule']['probe']}")
        if "touchdown" in attrs:  # answers at the elapsed-time bound (docs/table.md)
            a = read_table(args.table, ("elapsed_from", "touchdown_xdot", "touchdown_ydot",
                                        "touchdown_flag")).arrays
            vx, vy, beta = a["touchdown_xdot"], a["touchdown_ydot"], a["elapsed_from"]
            print(f"  touchdown table: {vx.size} x {vy.size} points over xdot_1 in "
                  f"[{vx[0]:.3g}, {vx[-1]:.3g}], ydot_1 in [{vy[0]:.3g}, {vy[-1]:.3g}] m/s, "
                  f"{100 * np.mean(a['touchdown_flag'] > 0):.2f}% of its cells flagged")
            cert = np.isfinite(beta)
            med = f", median elapsed_from {np.median(beta[cert]):.3g} s" if cert.any() else ""
            print(f"  cells answering at the elapsed-time bound: {100 * np.mean(cert):.2f}%"
                  f"{med}")
    prov = attrs.get("provenance", {})
    print("  provenance: " + ", ".join(f"{k} {v}" for k, v in prov.items()))
    print(f"  config_hash: {attrs['config_hash']}")
    return 0


def _cmd_plot(args: argparse.Namespace) -> int:
    from ..plotting import nominal_slice, table_maps
    from ..solvers._params import LipParams, LipParams3D

    names = list(read_table(args.table, ()).attrs["grid"])
    t = read_table(args.table, grid_arrays(names))  # a touchdown table is not drawn
    grid = {n: t.arrays.pop(n) for n in t.attrs["grid"]}
    three_d = "y" in grid
    params = (LipParams3D if three_d else LipParams).from_dict(t.attrs["params"])
    files = []
    # a 3-D table: both planes, each a slice through the nominal gait
    planes = [(("x", "xdot"), "")] + ([(("y", "ydot"), "lateral_")] if three_d else [])
    for plane, prefix in planes:
        arrays, P, where = nominal_slice(grid, t.arrays, params, plane)
        files += table_maps(arrays, P, args.out, where, plane, prefix)
    for f in files:
        print(f)
    return 0


def _cmd_export(args: argparse.Namespace) -> int:
    from ..export._export import export_table

    summary = export_table(args.table, args.out)
    print(summary.line())
    print(f"build: cc -std=c99 -O2 -ffp-contract=off -c {summary.files[1]} "
          "(link with -lm); see docs/export.md")
    return 0


def add_commands(sub: argparse._SubParsersAction) -> None:
    """Register the table commands on the ``lutgen`` parser."""
    c = sub.add_parser(
        "config", help="list or print the configs installed with lutgen",
        description="Without NAME, list the table configs installed with lutgen; with NAME, "
        "print that config (TOML) to stdout, e.g. 'lutgen config paper > my.toml' to start a "
        "config of your own. 'lutgen generate NAME --out T.zarr' builds one directly.")
    c.add_argument("name", nargs="?", default=None, metavar="NAME")
    c.set_defaults(func=_cmd_config)

    g = sub.add_parser(
        "generate", help="build a policy table (zarr store) from a TOML config",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Run the holistic solver over the config's grid of CoM states and store "
        "T_s0, T_s1, p, the cost and per-cell interpolation-safety flags in a chunked zarr "
        "store.\n\nKilled runs resume: run the same command again and finished chunks are "
        "kept;\nthe result is bit-identical to an uninterrupted run.\n\nCONFIG is a TOML file "
        "or the name of an installed config ('lutgen config' lists them;\n'lutgen config paper' "
        "prints the paper's setup, a commented example of the schema).",
    )
    g.add_argument("config", metavar="CONFIG", help="a TOML file ([params], [grid.x], "
                   "[grid.xdot], optional [grid.t_elapsed] and [grid.v_d], [store]) or an "
                   "installed config's name")
    g.add_argument("--out", required=True, metavar="PATH.zarr", help="the store to write")
    g.add_argument("--workers", type=positive_int, default=None, metavar="N",
                   help="local worker processes (default: the machine's cores)")
    g.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on an existing Dask cluster, e.g. tcp://127.0.0.1:8786 "
                   "(the store path must be visible to the workers)")
    g.add_argument("--overwrite", action="store_true",
                   help="replace an existing store made from a different config")
    g.set_defaults(func=_cmd_generate)

    i = sub.add_parser("info", help="parameters, grid, status and provenance of a table",
                       description="Print a table's parameters, grid, status and provenance.")
    i.add_argument("table", metavar="PATH.zarr")
    i.add_argument("--json", action="store_true", help="print the attributes as JSON")
    i.set_defaults(func=_cmd_info)

    pl = sub.add_parser("plot", help="state-space maps of a table",
                        description="Maps of T_s0, T_s1 and p over (x, xdot) with the critical "
                        "line, the holistic and sequential cost maps and their difference "
                        "(the paper's Fig. of cost differences), and the cells where the "
                        "policy goes live. Writes PNG files to --out. A table with more axes "
                        "is drawn on its slice through the nominal gait: t_elapsed at its last "
                        "node (T_min, no bound) and v_d at the node nearest [params] v_d.")
    pl.add_argument("table", metavar="PATH.zarr")
    pl.add_argument("--out", required=True, metavar="DIR", help="folder for the PNG files")
    pl.set_defaults(func=_cmd_plot)

    ex = sub.add_parser(
        "export", help="a C99 library over a table, for embedded controllers",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Write DIR/steptiming.h, DIR/steptiming.c and DIR/table.bin: the policy "
        "of lutserve's\nPolicy(live='sequential') in C99 (libm only, no allocation after "
        "st_open),\nand the table's arrays, flags, axes and parameters in a checksummed "
        "file that\nst_open validates. Any complete table, 2-D or 3-D, over the state axes and\n"
        "any of t_elapsed, v_d, v_y and mu, with a friction cone of its own or without.\n\n"
        "  st_table *t = st_open(\"DIR/table.bin\");\n"
        "  st_plan plan; double s[2] = {0.04, -0.12};\n"
        "  st_query(t, s, /*t_elapsed*/ 0.1, /*v_d*/ NAN, /*stance*/ 0, &plan);\n"
        "  /* on a floor of friction 0.3: the plan inside its friction cone */\n"
        "  st_query_mu(t, s, 0.1, NAN, /*v_y*/ NAN, /*mu*/ 0.3, 0, &plan);\n\n"
        "On a table with a cone of its own (params.mu, a mu axis) a NaN mu is the\n"
        "table's own. docs/export.md has the API, the file format and a complete\n"
        "example.")
    ex.add_argument("table", metavar="TABLE.zarr", help="a complete table")
    ex.add_argument("--out", required=True, metavar="DIR",
                    help="folder for the three files (created if missing; existing files "
                    "of those names are replaced)")
    ex.set_defaults(func=_cmd_export)

