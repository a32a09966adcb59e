"""Generator benchmark: wall time of `lutgen generate` by grid size and workers.

Run: python benchmarks/bench_generate.py [--sizes 101x201,201x401,401x801] [--workers 1,2]

Each run builds a fresh table of the paper's setup in a temporary folder,
in a new process as a user would run it (process start and compilation
cache load included), and prints states, seconds and states/s (each grid
point costs two holistic solves: the point and its cell's centre).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# the script's folder is on sys.path when it is run as a script
from _machine import describe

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
    args = ap.parse_args()
    print(describe())
    print(f"{'grid':>10s} {'states':>8s} {'workers':>7s} {'seconds':>8s} {'states/s':>9s}")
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
            print(f"{size:>10s} {nx * nv:8d} {w:7d} {dt:8.2f} {nx * nv / dt:9.0f}")


if __name__ == "__main__":
    main()
