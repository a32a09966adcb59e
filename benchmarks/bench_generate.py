"""Generator benchmark: wall time of `lutgen generate` by grid size and workers.

Run: python benchmarks/bench_generate.py [--sizes 101x201,201x401x13,...] [--workers 1,2]

Each run builds a fresh table of the paper's setup in a temporary folder,
in a new process as a user would run it (process start and compilation
cache load included), and prints states, seconds and states/s (each grid
point costs two holistic solves: the point and its cell's centre), and the
peak memory of the largest process. Grids with a t_elapsed and a v_d axis
measure the N-D tables. Each
table is then scored against an independent reference: the stored cost of
--checked random grid points against the brute-force optimum of
tests/_reference.py.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

# the script's folder is on sys.path when it is run as a script
from _machine import describe

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from _reference import brute_holistic  # noqa: E402

from lutgen import LipParams, read_table  # noqa: E402

CONFIG = """
[grid.x]
min = -0.5
max = 0.5
num = {nx}
[grid.xdot]
min = -2.0
max = 2.0
num = {nv}
"""
PHASE = """
[grid.t_elapsed]
min = 0.0
max = 0.6
num = {nt}
"""
SPEED = """
[grid.v_d]
min = 0.4
max = 1.4
num = {nd}
"""


def _config(dims: list[int]) -> str:
    """The paper's setup on the grid ``dims``: x, xdot, then t_elapsed, v_d."""
    text = CONFIG.format(nx=dims[0], nv=dims[1])
    if len(dims) > 2:
        text += PHASE.format(nt=dims[2])
    if len(dims) > 3:
        text += SPEED.format(nd=dims[3])
    chunks = [64, 64, *dims[2:]]  # the short axes whole: no halo along them
    return text + f"[store]\nchunks = {chunks}\n"


def _run(cmd: list[str]) -> tuple[float, float]:
    """Wall seconds and peak resident memory [MB] of the largest process."""
    t = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    dt = time.perf_counter() - t
    if status != 0:
        sys.exit(f"generate failed: {proc.stderr.read().decode() if proc.stderr else ''}")
    return dt, usage.ru_maxrss / 1024


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", default="101x201,201x401,401x801,201x401x13,101x201x13x11",
                    help="grids, comma separated: NXxNV, with xNT for a t_elapsed axis "
                    "(0 to T_min) and then xND for a v_d axis (0.4 to 1.4 m/s)")
    ap.add_argument("--workers", default="1,2")
    ap.add_argument("--checked", type=int, default=20,
                    help="grid points per table checked against the brute force (default 20)")
    args = ap.parse_args()
    print(describe())
    print(f"{'grid':>14s} {'states':>9s} {'workers':>7s} {'seconds':>8s} {'states/s':>9s} "
          f"{'per worker':>10s} {'peak MB':>8s} {'worse than brute force':>23s}")
    rng = np.random.default_rng(0)
    for size in args.sizes.split(","):
        dims = [int(v) for v in size.split("x")]
        states = int(np.prod(dims))
        for w in (int(v) for v in args.workers.split(",")):
            with tempfile.TemporaryDirectory() as tmp:
                cfg = Path(tmp) / "c.toml"
                cfg.write_text(_config(dims))
                dt, peak = _run([sys.executable, "-m", "lutgen.cli", "generate", str(cfg),
                                 "--out", str(Path(tmp) / "t.zarr"), "--workers", str(w)])
                worse = _check(Path(tmp) / "t.zarr", args.checked, rng)
            print(f"{size:>14s} {states:9d} {w:7d} {dt:8.2f} {states / dt:9.0f} "
                  f"{states / dt / w:10.0f} {peak:8.0f} {worse:>15d} of {args.checked}")


def _check(path: Path, k: int, rng: np.random.Generator) -> int:
    """Grid points whose stored cost is above the brute-force optimum (each
    with its own t_elapsed and v_d)."""
    t = read_table(path)
    names = list(t.attrs["grid"])
    P = LipParams.from_dict(t.attrs["params"])
    J = t.arrays["cost"]
    worse = 0
    for _ in range(k):
        idx = tuple(int(rng.integers(0, n)) for n in J.shape)
        node = {n: float(t.arrays[n][i]) for n, i in zip(names, idx, strict=True)}
        Pn = P if "v_d" not in node else LipParams(v_d=node["v_d"])
        lo0 = max(P.T_min - node["t_elapsed"], 0.0) if "t_elapsed" in node else 0.0
        ref = brute_holistic(node["x"], node["xdot"], Pn, lo0, n=801)
        worse += bool(J[idx] > ref * (1 + 1e-9) + 1e-12)
    return worse


if __name__ == "__main__":
    main()
