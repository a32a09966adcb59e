"""Generator benchmark: wall time of `lutgen generate` by grid size and workers.

Run: python benchmarks/bench_generate.py [--sizes 101x201,201x401,401x801] [--workers 1,2]

Each run builds a fresh table of the paper's setup in a temporary folder,
in a new process as a user would run it (process start and compilation
cache load included), and prints states, seconds and states/s (each grid
point costs two holistic solves: the point and its cell's centre). Each
table is then scored against an independent reference: the stored cost of
--checked random grid points against the brute-force optimum of
tests/_reference.py.
"""

from __future__ import annotations

import argparse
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
[store]
chunks = [64, 64]
"""



def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", default="101x201,201x401,401x801")
    ap.add_argument("--workers", default="1,2")
    ap.add_argument("--checked", type=int, default=20,
                    help="grid points per table checked against the brute force (default 20)")
    args = ap.parse_args()
    print(describe())
    print(f"{'grid':>10s} {'states':>8s} {'workers':>7s} {'seconds':>8s} {'states/s':>9s} "
          f"{'worse than brute force':>23s}")
    rng = np.random.default_rng(0)
    for size in args.sizes.split(","):
        nx, nv = (int(v) for v in size.split("x"))
        for w in (int(v) for v in args.workers.split(",")):
            with tempfile.TemporaryDirectory() as tmp:
                cfg = Path(tmp) / "c.toml"
                cfg.write_text(CONFIG.format(nx=nx, nv=nv))
                t = time.perf_counter()
                subprocess.run([sys.executable, "-m", "lutgen.cli", "generate", str(cfg),
                                "--out", str(Path(tmp) / "t.zarr"), "--workers", str(w)],
                               check=True, capture_output=True)
                dt = time.perf_counter() - t
                worse = _check(Path(tmp) / "t.zarr", args.checked, rng)
            print(f"{size:>10s} {nx * nv:8d} {w:7d} {dt:8.2f} {nx * nv / dt:9.0f} "
                  f"{worse:>15d} of {args.checked}")


def _check(path: Path, k: int, rng: np.random.Generator) -> int:
    """Grid points whose stored cost is above the brute-force optimum."""
    t = read_table(path, ("x", "xdot", "cost"))
    P = LipParams.from_dict(t.attrs["params"])
    x, v, J = t.arrays["x"], t.arrays["xdot"], t.arrays["cost"]
    worse = 0
    for i, j in zip(rng.integers(0, x.size, k), rng.integers(0, v.size, k), strict=True):
        worse += bool(J[i, j] > brute_holistic(x[i], v[j], P, 0.0, n=801) * (1 + 1e-9) + 1e-12)
    return worse


if __name__ == "__main__":
    main()
