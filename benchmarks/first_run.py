"""What a new user waits for: a cold ``Policy.open`` (numba's cache empty)
against a warm one, each in a fresh process, and a fresh clone's ``bash
scripts/run`` until it answers.

Run: python benchmarks/first_run.py [TABLE ...] [--runs N] [--clone]

For each table, ``--runs`` cold opens (each with a new, empty
``NUMBA_CACHE_DIR``) and as many warm ones (the cache the last cold open
left): the time ``Policy.open`` takes, import excluded. ``--clone`` clones
this repository's HEAD into a temporary folder and runs ``bash
scripts/run`` there (pip's own cache as it is on this machine), polling
``/readyz`` until it answers 200: the time to each line it prints (the
install's end is the line that starts the build) and to the first answer.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
from pathlib import Path

from _machine import describe, free_port

ROOT = Path(__file__).resolve().parents[1]
OPEN = ("import sys, time\nfrom lutserve import Policy\nt = time.perf_counter()\n"
        "Policy.open(sys.argv[1])\nprint(time.perf_counter() - t)\n")


def _open_s(table: str, cache: Path) -> float:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache), "PYTHONPATH": str(ROOT)}
    out = subprocess.run([sys.executable, "-c", OPEN, table], capture_output=True, text=True,
                         env=env, check=True).stdout
    return float(out.strip().splitlines()[-1])


def opens(tables: list[str], runs: int) -> None:
    print("| table | cold open, s | warm open, s |\n|---|---:|---:|")
    for table in tables:
        cold, warm = [], []
        with tempfile.TemporaryDirectory() as tmp:
            for k in range(runs):
                cache = Path(tmp) / f"cache{k}"
                cold.append(_open_s(table, cache))
            for _ in range(runs):
                warm.append(_open_s(table, cache))
        print(f"| {table} | {' / '.join(f'{t:.1f}' for t in cold)} | "
              f"{' / '.join(f'{t:.2f}' for t in warm)} |")


def first_run() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        clone = Path(tmp) / "clone"
        subprocess.run(["git", "clone", "-q", str(ROOT), str(clone)], check=True)
        port = free_port()
        env = {k: v for k, v in os.environ.items() if k not in ("VIRTUAL_ENV", "PYTHONPATH")}
        t0 = time.perf_counter()
        proc = subprocess.Popen(["bash", "scripts/run", "--port", str(port)], cwd=clone,
                                env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                text=True, start_new_session=True)
        lines: list[tuple[float, str]] = []

        def read() -> None:
            assert proc.stdout is not None
            for line in proc.stdout:
                lines.append((time.perf_counter() - t0, line.rstrip()))

        threading.Thread(target=read, daemon=True).start()
        try:
            while True:
                if proc.poll() is not None:
                    raise SystemExit(f"scripts/run exited {proc.returncode}: "
                                     + "\n".join(x for _, x in lines[-5:]))
                try:
                    urllib.request.urlopen(f"http://127.0.0.1:{port}/readyz", timeout=1)
                    break
                except OSError:
                    time.sleep(0.2)
            ready = time.perf_counter() - t0
        finally:
            os.killpg(proc.pid, 15)
            proc.wait()
        for t, line in lines:
            if not line.startswith((" ", "!!")) and line:
                print(f"{t:6.1f} s  {line[:100]}")
        built = next((t for t, x in lines if x.startswith("building")), None)
        print(f"\nready after {ready:.1f} s"
              + (f"; {ready - built:.1f} s after the install" if built is not None else ""))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("tables", nargs="*", help="tables to open cold and warm")
    ap.add_argument("--runs", type=int, default=2, help="opens of each kind (default 2)")
    ap.add_argument("--clone", action="store_true",
                    help="also time scripts/run on a fresh clone of HEAD")
    a = ap.parse_args()
    if a.runs < 1:
        ap.error("--runs must be >= 1")
    if not a.tables and not a.clone:
        ap.error("give tables to open, --clone, or both")
    print(describe())
    if a.tables:
        opens(a.tables, a.runs)
    if a.clone:
        first_run()


if __name__ == "__main__":
    main()
