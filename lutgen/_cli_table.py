"""Table sub-commands of ``lutgen``: generate and info."""

from __future__ import annotations

import argparse
import json

from ._cliutil import positive_int as _positive_int
from ._store import StoreError


def _cmd_generate(args: argparse.Namespace) -> int:
    from . import __version__
    from ._config import load_config
    from ._generate import generate

    cfg = load_config(args.config)  # validated before anything is written
    summary = generate(cfg, args.out, workers=args.workers, scheduler=args.scheduler,
                       overwrite=args.overwrite, version=__version__)
    print(summary.line())
    return 0


def _cmd_info(args: argparse.Namespace) -> int:
    import numpy as np
    import zarr

    from ._store import array, read_attrs

    attrs = read_attrs(args.table)
    group = zarr.open_group(store=str(args.table), mode="r")
    done = np.asarray(array(group, "done")[...]) == 1 if "done" in group else np.zeros(0, bool)
    if args.json:
        print(json.dumps({**attrs, "chunks_done": int(done.sum()),
                          "chunks_total": int(done.size)}, indent=2))
        return 0
    P = attrs["params"]
    print(f"table {args.table}")
    print(f"  status: {'complete' if attrs.get('complete') else 'INCOMPLETE'} "
          f"({int(done.sum())}/{done.size} chunks), schema {attrs['schema_version']}")
    print("  params: " + ", ".join(f"{k}={v}" for k, v in P.items()))
    for name, ax in attrs["grid"].items():
        step = (ax["max"] - ax["min"]) / (ax["num"] - 1)
        print(f"  grid {name}: {ax['num']} points from {ax['min']} to {ax['max']} (step {step:g})")
    print(f"  chunks: {attrs['chunks']}")
    if "flag" in group and attrs.get("complete"):
        flag = np.asarray(array(group, "flag")[...])
        bits = attrs["flag_rule"]["bits"]
        shares = ", ".join(f"{k} {100 * np.mean(flag & v > 0):.2f}%" for k, v in bits.items())
        print(f"  cells flagged: {100 * np.mean(flag > 0):.2f}% ({shares})")
    prov = attrs.get("provenance", {})
    print("  provenance: " + ", ".join(f"{k} {v}" for k, v in prov.items()))
    print(f"  config_hash: {attrs['config_hash']}")
    return 0


def _cmd_plot(args: argparse.Namespace) -> int:
    import numpy as np
    import zarr

    from ._params import LipParams
    from ._plot import table_maps
    from ._store import array, read_attrs

    attrs = read_attrs(args.table)
    if attrs.get("complete") is not True:
        raise StoreError(f"{args.table} is incomplete; finish it with 'lutgen generate' first")
    group = zarr.open_group(store=str(args.table), mode="r")
    arrays = {k: np.asarray(array(group, k)[...])
              for k in ("x", "xdot", "T_s0", "T_s1", "p", "cost", "flag")}
    files = table_maps(arrays, LipParams.from_dict(attrs["params"]), args.out)
    for f in files:
        print(f)
    return 0


def add_commands(sub: argparse._SubParsersAction) -> None:
    """Register the table commands on the ``lutgen`` parser."""
    g = sub.add_parser(
        "generate", help="build a policy table (zarr store) from a TOML config",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Run the holistic solver over the config's grid of CoM states and store "
        "T_s0, T_s1, p, the cost and per-cell interpolation-safety flags in a chunked zarr "
        "store.\n\nKilled runs resume: run the same command again and finished chunks are "
        "kept;\nthe result is bit-identical to an uninterrupted run. See tables/paper.toml for "
        "the config schema.",
    )
    g.add_argument("config", metavar="CONFIG.toml", help="table config ([params], [grid.x], "
                   "[grid.xdot], [store])")
    g.add_argument("--out", required=True, metavar="PATH.zarr", help="the store to write")
    g.add_argument("--workers", type=_positive_int, default=None, metavar="N",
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
                        "policy goes live. Writes PNG files to --out.")
    pl.add_argument("table", metavar="PATH.zarr")
    pl.add_argument("--out", required=True, metavar="DIR", help="folder for the PNG files")
    pl.set_defaults(func=_cmd_plot)
